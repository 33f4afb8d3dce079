"""Every writer of a one-scenario file (README, "Scenario files"): a run folder's
scenario.yaml (numerical and HIL), a sweep's base scenario, its worst case, a rig
design's cases.  All of them write through `scenario.scenario_file_text`, and a name
YAML would misread unquoted (`a: b`, a `#`, a leading `!`, quotes, `yes`) reads back
under the same name with the schema's loader."""

import json
from pathlib import Path

import pytest
from pydrake.common.yaml import yaml_dump_typed

from docksim_drake.model.hil_scenario import DEFAULT_HIL_FILE, load_hil_scenario, numerical_part
from docksim_drake.model.scenario import load_scenario, scenario_file_text, scenario_key, scenario_names

NAMES = ["a: b", "# not a comment", "!NotATag", "it's \"quoted\"", "yes", "Thesis-1.2_b", "ü ß"]
ROOT = Path(__file__).resolve().parent.parent


def reads_back(path: Path, name: str, loader=load_scenario):
    assert scenario_names(path) == [name], path.read_text()[:200]
    return loader(path, name)


@pytest.mark.parametrize("name", NAMES)
def test_a_scenario_file_reads_back_under_its_name(tmp_path, name):
    scenario = load_scenario(name="ThesisWorstCase")
    path = tmp_path / "one.yaml"
    path.write_text(scenario_file_text(name, scenario))
    assert yaml_dump_typed(reads_back(path, name)) == yaml_dump_typed(scenario)


def test_plain_names_stay_plain():
    """A name YAML reads as itself is written as it is (the files of earlier runs and
    the sweep databases' base scenarios keep their text)."""
    assert scenario_key("ThesisWorstCase") == "ThesisWorstCase" and scenario_key("a.b-c_1") == "a.b-c_1"
    assert scenario_key("yes") == '"yes"' and scenario_key("1e3") == '"1e3"'


def test_the_run_folders_scenario_yaml(tmp_path):
    from docksim_drake.run.hil_results import write_hil_run
    from docksim_drake.run.hil_run import HilSim
    from docksim_drake.run.reference import reference_from_run
    from docksim_drake.run.numerical_run import write_run
    from docksim_drake.run.runner import simulate

    hil_scenario = load_hil_scenario(DEFAULT_HIL_FILE, "IdealThesis", [("duration", 0.01)])
    numerical = simulate(numerical_part(hil_scenario), "reference")
    sim = HilSim(hil_scenario)
    sim.reset(hil_scenario, "x")
    hil = sim.run()
    reference = reference_from_run(numerical)
    for i, name in enumerate(NAMES):
        numerical.scenario_name = hil.scenario_name = name
        write_run(numerical, tmp_path / f"n{i}")
        reads_back(tmp_path / f"n{i}" / "scenario.yaml", name)
        write_hil_run(hil, reference, tmp_path / f"h{i}")
        reads_back(tmp_path / f"h{i}" / "scenario.yaml", name, load_hil_scenario)


def test_a_sweeps_base_scenario_and_worst_case(tmp_path):
    from docksim_drake.sweep.campaign import load_sweep_spec
    from docksim_drake.sweep.report import WORST_CASE_NAME, _worst_case_text

    base = tmp_path / "base.yaml"
    base.write_text("".join(f"{json.dumps(n)}: {{duration: 0.05}}\n" for n in NAMES))
    for i, name in enumerate(NAMES):
        spec_file = tmp_path / f"spec{i}.yaml"
        spec_file.write_text(f"base: {{file: {base}, name: {json.dumps(name)}}}\ngrid:\n  contact.mu_static: [0.1, 0.2]\n")
        _, scenario, text = load_sweep_spec(spec_file)
        written = tmp_path / f"base{i}.yaml"
        written.write_text(text)
        assert reads_back(written, name).duration == 0.05
        worst = tmp_path / f"worst{i}.yaml"
        worst.write_text(_worst_case_text("numerical", name, text, {"contact.mu_static": 0.2}))
        assert reads_back(worst, WORST_CASE_NAME).contact.mu_static == 0.2


def test_a_rig_designs_cases(tmp_path):
    from docksim_drake.sweep.rig_design import BASE_NAME, evaluation_document, load_evaluation, parse_rig_design_spec, prepare_rig_design

    cases = tmp_path / "cases.yaml"
    cases.write_text("".join(f"{json.dumps(n)}: {{duration: 0.05}}\n" for n in NAMES))
    listed = "".join(f"  - label: c{i}\n    file: {cases}\n    name: {json.dumps(n)}\n" for i, n in enumerate(NAMES))
    spec = parse_rig_design_spec(
        f"cases:\n{listed}dimensions:\n  rig.latency.command_samples: {{min: 0, max: 4, cheap: high}}\n"
        "modes: [none]\nsearch: {grid: 3, refine: 1}\n"
    )
    spec = prepare_rig_design(spec)
    doc = tmp_path / "evaluation.json"
    doc.write_text(evaluation_document(spec))
    evaluation = load_evaluation(doc, BASE_NAME)
    assert [c.name for c in spec.cases] == NAMES
    assert len(evaluation.cases) == len(NAMES)
