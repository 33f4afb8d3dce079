"""`docksim rig-design` (docs/rig_design.md): on a small spec (two head-on cases, leg
bandwidth × command latency, no compensation) the search finds the boundary a dense
grid over the same lattice finds, within one step, with fewer rigs run; it resumes
after SIGINT without duplicates; a rig on the reported boundary passes every case and
one step cheaper fails one; a bad spec is one line, exit code 2, nothing created."""

import itertools
import json
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from docksim_drake.cli.main import main
from docksim_drake.sweep.rig_design import (
    BASE_NAME,
    RigEvaluator,
    RigStore,
    evaluation_document,
    load_evaluation,
    load_rig_design_spec,
    rig_id,
    rig_params,
    run_rig_design,
    stored_outcomes,
)
from docksim_drake.sweep.rig_design_report import make_rig_design_report

ROOT = Path(__file__).resolve().parent.parent
HIL = ROOT / "diagrams" / "hil.yaml"

# Head-on impacts through the drogue's base (diagrams/hil.yaml IdealHeadOn: the tip
# 10 mm from the base), cut 17 ms after the impact: about half a second each.  The legs
# are real (a second-order servo, docs/physics.md §6.3); the sensor ideal; the peak-force
# tolerance 20 % so that the boundary lies inside the range (docs/hil_rig.md, "The verdict").
SPEC = f"""
description: two head-on impacts, leg bandwidth × command latency
cases:
  - label: HeadOnFast
    file: {HIL}
    name: IdealHeadOn
    set: {{duration: 0.13, initial.closing_speed: 0.12}}
    tolerances: {{peak_force_rel: 0.2}}
  - label: HeadOn
    file: {HIL}
    name: IdealHeadOn
    set: {{duration: 0.13}}
    tolerances: {{peak_force_rel: 0.2}}
rig:
  rig.hexapod.ideal: false
  rig.hexapod.acceleration_limit: 300.0
dimensions:
  rig.hexapod.servo.natural_frequency_hz: {{min: 200.0, max: 1800.0, cheap: low}}
  rig.latency.command_samples: {{min: 0, max: 4, cheap: high}}
modes: [none]
search: {{grid: 3, refine: 1}}
compare:
  rigs: [{{file: {HIL}, name: DefaultThesis}}]
  table: {ROOT / "models" / "rig_thesis_table_5_1.yaml"}
"""


def _evaluate(evaluator_box: list, spec, mode, point) -> bool:
    """A fresh evaluation of one rig, in this process."""
    from docksim_drake.core.outputs import write_text

    doc = Path(evaluator_box[1]) / "evaluation.json"
    write_text(doc, evaluation_document(spec))
    evaluation = load_evaluation(doc, BASE_NAME, rig_params(spec, mode, point))
    if evaluator_box[0] is None:
        evaluator_box[0] = RigEvaluator(evaluation)
    evaluator_box[0].reset(evaluation)
    return evaluator_box[0].run().status == "passed"


@pytest.fixture(scope="module")
def searched(tmp_path_factory):
    """The search, interrupted by SIGINT in a CLI process and resumed in this one."""
    tmp = tmp_path_factory.mktemp("rig_design")
    spec_file = tmp / "small.yaml"
    spec_file.write_text(SPEC)
    db = tmp / "out" / "rig_design.sqlite"
    command = [sys.executable, "-m", "docksim_drake.cli.main", "rig-design", str(spec_file), "--workers", "1", "--db", str(db), "--no-progress"]
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if db.exists():
            try:
                with sqlite3.connect(db) as con:
                    if con.execute("SELECT COUNT(*) FROM rigs").fetchone()[0] >= 3:
                        break
            except sqlite3.OperationalError:
                pass
        time.sleep(0.05)
    assert proc.poll() is None, "the search ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    with sqlite3.connect(db) as con:
        first = [r[0] for r in con.execute("SELECT rig_id FROM rigs")]
    spec = load_rig_design_spec(spec_file)
    result = run_rig_design(spec, db, workers=1, progress=False)
    report = make_rig_design_report(spec, db, db.parent)
    return spec, db, first, result, report, tmp


def test_the_search_resumes_after_sigint_without_duplicates(searched):
    spec, db, first, result, report, _ = searched
    assert result.status == "finished"
    store = RigStore(db, spec.paths)
    rows, sweeps = store.rows(), store.sweeps()
    store.close()
    ids = [r["rig_id"] for r in rows]
    assert len(ids) == len(set(ids)) and set(first) < set(ids)
    assert [s["status"] for s in sweeps] == ["interrupted", "finished"]
    assert sweeps[1]["cases_run"] == len(ids) - len(first)  # The rerun ran only the missing rigs.
    # A third run has nothing to do.
    again = run_rig_design(spec, db, workers=1, progress=False)
    assert again.rigs_run == 0 and again.rigs_total == len(ids)
    assert report.json.is_file() and report.html.is_file() and report.plots


def test_the_search_finds_the_dense_grids_boundary_within_one_step_with_fewer_rigs(searched):
    spec, db, _, _, report, tmp = searched
    mode = spec.modes[0]
    store = RigStore(db, spec.paths)
    rows = store.rows()
    store.close()
    outcomes = stored_outcomes(spec, rows)[mode.name]
    by_id = {r["rig_id"]: bool(r["passed"]) for r in rows}
    na, nb = spec.steps
    box = [None, tmp]
    dense = {}
    for p in itertools.product(range(na + 1), range(nb + 1)):
        rid = rig_id(rig_params(spec, mode, p))
        dense[p] = by_id[rid] if rid in by_id else _evaluate(box, spec, mode, p)  # A rig the search ran is the same rig.
    assert len(rows) < len(dense)
    assert any(dense.values()) and not all(dense.values())
    for i in range(na + 1):  # Along the latency axis at each bandwidth: the last passing index.
        def last(passes):
            ok = [j for j in range(nb + 1) if passes(j)]
            return max(ok) if ok else -1

        d = last(lambda j: dense[(i, j)])
        s = last(lambda j: outcomes.outcome((i, j)) is True)
        assert abs(d - s) <= 1, (i, d, s)
    # Where the search's inference says pass or fail, the dense grid agrees.
    known = {p: outcomes.outcome(p) for p in dense}
    assert all(dense[p] == v for p, v in known.items() if v is not None)


def test_a_rig_on_the_boundary_passes_and_one_step_cheaper_fails(searched):
    spec, _, _, _, report, tmp = searched
    mode = spec.modes[0]
    recommended = report.requirements["modes"][mode.name]["recommended"]
    point = tuple(recommended["point"])
    box = [None, tmp]
    assert _evaluate(box, spec, mode, point)
    cheaper = []
    for i, n in enumerate(spec.steps):
        if point[i] < n:
            q = list(point)
            q[i] += 1
            cheaper.append(_evaluate(box, spec, mode, tuple(q)))
    assert cheaper and not all(cheaper)
    req = report.requirements["modes"][mode.name]["requirements"]
    assert req["rig.hexapod.servo.natural_frequency_hz"]["value"] == recommended["values"]["rig.hexapod.servo.natural_frequency_hz"]
    assert req["leg_stroke_m"]["value"] > 0 and req["loop_delay_s"]["value"] > 0
    assert json.loads(report.json.read_text())["modes"][mode.name]["recommended"]["rig_id"] == recommended["rig_id"]


def test_a_cost_recommends_its_least_costly_boundary_rig_from_the_same_database(searched):
    """The spec's `cost` orders the least demanding rigs (it changes no evaluation: the
    database of the search serves); two opposite costs pick the boundary's two ends."""
    spec, db, _, _, report, tmp = searched
    boundary = report.requirements["modes"]["none"]["least_demanding"]
    assert len(boundary) >= 2
    f, c = "rig.hexapod.servo.natural_frequency_hz", "rig.latency.command_samples"
    costs = {
        "bandwidth": (f"{f} / 100 + 0.01 * (4 - {c})", lambda v: v[f] / 100 + 0.01 * (4 - v[c])),
        "latency": (f"0.01 * {f} / 100 + 4 - {c}", lambda v: 0.01 * v[f] / 100 + 4 - v[c]),
    }
    picked = {}
    for name, (expression, cost) in costs.items():
        spec_file = tmp / f"cost_{name}.yaml"
        spec_file.write_text(SPEC + f"cost: {expression}\n")
        costed = load_rig_design_spec(spec_file)
        out = tmp / f"cost_{name}"
        result = run_rig_design(costed, db, workers=1, progress=False)  # The same spec to the database: nothing to run.
        assert result.status == "finished" and result.rigs_run == 0
        m = make_rig_design_report(costed, db, out).requirements["modes"]["none"]
        assert [e["rig_id"] for e in m["least_demanding"]] != [] and {e["rig_id"] for e in m["least_demanding"]} == {e["rig_id"] for e in boundary}
        best = min(boundary, key=lambda e: cost(e["values"]))
        assert m["recommended"]["rig_id"] == best["rig_id"]
        assert m["recommended"]["cost"] == pytest.approx(cost(best["values"]), rel=1e-12)
        picked[name] = best["values"]
    assert picked["bandwidth"][f] < picked["latency"][f] and picked["bandwidth"][c] < picked["latency"][c]


def test_a_dask_local_cluster_runs_the_rigs_the_local_worker_ran_with_the_same_outcomes(searched):
    """The rig design on a dask.distributed LocalCluster on loopback: the coarse search
    (its rigs are rigs of the fine lattice too) gives each rig the outcome, worst error
    and status the in-process search gave it."""
    distributed = pytest.importorskip("distributed")
    _, db, _, _, _, tmp = searched
    spec_file = tmp / "coarse.yaml"
    spec_file.write_text(SPEC.replace("search: {grid: 3, refine: 1}", "search: {grid: 2, refine: 0}"))
    coarse = load_rig_design_spec(spec_file)
    dask_db = tmp / "dask" / "rig_design.sqlite"
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None, silence_logs=40) as cluster:
        result = run_rig_design(coarse, dask_db, scheduler=cluster.scheduler_address, progress=False)
    assert result.status == "finished" and result.executor.startswith("dask scheduler tcp://127.0.0.1") and result.rigs_run >= 2
    stores = RigStore(db, coarse.paths), RigStore(dask_db, coarse.paths)
    try:
        local, rows = {r["rig_id"]: r for r in stores[0].rows()}, stores[1].rows()
    finally:
        for store in stores:
            store.close()
    shared = [r for r in rows if r["rig_id"] in local]
    assert shared  # At least the two corners.
    for r in shared:
        mine = local[r["rig_id"]]
        assert (r["passed"], r["status"]) == (mine["passed"], mine["status"]), r["rig_id"]
        assert r["worst_relative_error"] == pytest.approx(mine["worst_relative_error"], rel=1e-9, nan_ok=True)


def test_the_drogue_mount_is_a_rig_dimension_and_each_mount_has_its_own_reference(tmp_path):
    """The compliant mount is the rig's hardware (docs/physics.md §10.4): a spec may put it
    on every case and search its stiffness; each rig's cases are compared with a
    reference run with that rig's mount."""
    spec_file = tmp_path / "mount.yaml"
    spec_file.write_text(f"""
cases:
  - {{label: HeadOn, file: {HIL}, name: IdealHeadOn, set: {{duration: 0.13}}, tolerances: {{peak_force_rel: 0.2}}}}
rig:
  drogue.mount: {{}}
  rig.interlocks.unexpected_force: false
dimensions:
  drogue.mount.stiffness[0]: {{min: 2.0e5, max: 8.0e5, cheap: low}}
modes: [none]
search: {{grid: 2, refine: 0}}
""")
    spec = load_rig_design_spec(spec_file)
    mode = spec.modes[0]
    doc = tmp_path / "evaluation.json"
    from docksim_drake.core.outputs import write_text

    write_text(doc, evaluation_document(spec))
    evaluator, peaks = None, []
    for point in ((0,), (1,)):
        evaluation = load_evaluation(doc, BASE_NAME, rig_params(spec, mode, point))
        (_, scenario), = evaluation.cases
        assert scenario.drogue.mount.stiffness[0] == (8.0e5, 2.0e5)[point[0]]
        evaluator = evaluator or RigEvaluator(evaluation)
        evaluator.reset(evaluation)
        evaluator.run()
        reference = evaluator._reference(scenario)
        peaks.append(reference.summary["peak_force_N"]["chaser"]["axial"])
    assert len(evaluator._references) == 2 and peaks[0] != pytest.approx(peaks[1], rel=1e-3)


@pytest.mark.parametrize(
    "edit, field",
    [
        (("cheap: low}", "cheap: lower}"), "dimensions.rig.hexapod.servo.natural_frequency_hz.cheap"),
        (("modes: [none]", "modes: [none, brakes]"), "modes.brakes"),
        (("search: {grid: 3", "search: {gird: 3"), "search.gird"),
        (("rig.latency.command_samples: {min: 0, max: 4", "rig.latency.command_samples: {min: 0, max: 3"), "dimensions.rig.latency.command_samples"),
        (("rig.latency.command_samples:", "rig.latency.command_sample:"), "dimensions.rig.latency.command_sample"),
        (("modes: [none]", "modes: [none]\ncost: rig.hexapod.mass"), "cost"),  # Not a searched dimension.
        (("modes: [none]", "modes: [none]\ncost: __import__('os')"), "cost"),
        (("modes: [none]", "modes: [none]\ncost: 1 / rig.latency.command_samples"), "cost"),  # 1/0 at the demanding corner.
        (("modes: [none]", "modes: [none]\ncost: -rig.hexapod.servo.natural_frequency_hz"), "cost"),  # Dearer toward cheap.
    ],
)
def test_a_bad_spec_names_its_field_exits_2_and_creates_nothing(tmp_path, capsys, edit, field):
    spec_file = tmp_path / "bad.yaml"
    assert edit[0] in SPEC
    spec_file.write_text(SPEC.replace(*edit, 1))
    out = tmp_path / "out"
    assert main(["rig-design", str(spec_file), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"docksim: error: {field}:"), err
    assert not out.exists()


def test_report_checks_a_datasheets_dynamic_fields_against_a_reproduced_hil_run(tmp_path, capsys):
    # A reproduced HIL run shows its own rig's leg bandwidth, measured loop delay and
    # sensor rate sufficient (requirements.dynamic_requirements).
    run = tmp_path / "run"
    sets = ["duration=0.13", "rig.hexapod.ideal=false", "rig.hexapod.servo.natural_frequency_hz=1800.0",
            "rig.hexapod.acceleration_limit=300.0", "rig.tolerances.peak_force_rel=0.2"]
    args = ["hil", "--scenario", "IdealHeadOn", "--out", str(run), "--no-report", "--no-recording", "--no-preview", "--no-progress"]
    assert main(args + [a for s in sets for a in ("--set", s)]) == 0
    assert json.loads((run / "comparison.json").read_text())["verdict"]["verdict"] == "reproduced"
    delay = json.loads((run / "summary.json").read_text())["hil"]["loop_delay"]["total_s"]
    vendor = tmp_path / "vendor.yaml"
    vendor.write_text(f"name: vendor\nleg_bandwidth_hz: 2000.0\nloop_delay_s: {0.9 * delay}\nsensor_rate_hz: 10000.0\n")
    assert main(["report", str(run), "--rig", str(vendor)]) == 0
    req = json.loads((run / "requirements.json").read_text())["requirements"]
    assert req["leg_bandwidth"]["value"] == 1800.0 and req["leg_bandwidth"]["pass"] is True
    assert req["loop_delay"]["value"] == pytest.approx(delay * 1e3) and req["loop_delay"]["pass"] is True
    assert req["sensor_rate"]["value"] == 10000.0 and req["sensor_rate"]["pass"] is True
    slow = tmp_path / "slow.yaml"
    slow.write_text(f"leg_bandwidth_hz: 1000.0\nloop_delay_s: {1.5 * delay}\n")
    assert main(["report", str(run), "--rig", str(slow)]) == 0
    req = json.loads((run / "requirements.json").read_text())["requirements"]
    assert req["leg_bandwidth"]["pass"] is False and req["loop_delay"]["pass"] is False and req["sensor_rate"]["pass"] is None


@pytest.mark.parametrize("case", ["foreign-db", "workers-overflow"])
def test_a_refused_db_or_worker_count_leaves_everything_as_it_was(tmp_path, capsys, case):
    """As docksim sweep (README "When things go wrong"): one line, exit 2, no folder
    created, and a refused --db byte for byte unchanged (it is read in SQLite's immutable
    mode, never switched to WAL)."""
    import hashlib

    spec = Path(__file__).resolve().parent.parent / "diagrams" / "rig_design" / "thesis.yaml"
    db = tmp_path / "foreign.sqlite"
    connection = sqlite3.connect(str(db))
    connection.execute("CREATE TABLE x (a)")
    connection.commit()
    connection.close()
    before = hashlib.sha256(db.read_bytes()).hexdigest()
    out = tmp_path / "out"
    args = ["rig-design", str(spec), "--out", str(out), "--no-progress"]
    args += ["--db", str(db)] if case == "foreign-db" else ["--workers", "100000000000"]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("docksim: error: ") and ("--db" in err[0] if case == "foreign-db" else "--workers" in err[0])
    assert not out.exists()
    assert hashlib.sha256(db.read_bytes()).hexdigest() == before and sorted(p.name for p in tmp_path.iterdir()) == ["foreign.sqlite"]
