"""What the HIL comparison says happened (docs/hil_rig.md, "The verdict"): the presets'
verdicts, a comparison of two runs that never touch, the warnings given before a run
whose loads its rig cannot take, and the spacecraft's restitution beside the
hardware's."""

import json

import pytest

from docksim_drake.cli.main import main
from docksim_drake.report.hil_report import verdict_text
from docksim_drake.run.hil_results import compare, summarize_hil
from docksim_drake.run.hil_run import HilSim
from docksim_drake.run.reference import load_warnings, reference_from_run
from docksim_drake.model.hil_scenario import DEFAULT_HIL_FILE, HilScenario, numerical_part
from docksim_drake.run.runner import simulate
from docksim_drake.model.scenario import load_scenario


def run(name, overrides=()):
    scenario = load_scenario(DEFAULT_HIL_FILE, name, list(overrides), schema=HilScenario)
    sim = HilSim(scenario)
    sim.reset(scenario, name)
    hil = sim.run()
    reference = reference_from_run(simulate(numerical_part(scenario), name))
    summary = summarize_hil(hil, reference)
    return hil, summary, compare(summary, hil, reference), reference


def test_ideal_head_on_through_the_base_is_reproduced_with_friction_on():
    hil, summary, comparison, reference = run("IdealHeadOn")
    assert hil.scenario.contact.friction != "none"
    assert summary["impacts"] == 1 and "base" in summary["zones_touched"]
    assert summary["peak_force_N"]["chaser"]["axial"] == pytest.approx(6993.0, rel=0.01)  # docs/physics.md §7.
    assert comparison["verdict"]["verdict"] == "reproduced", verdict_text(comparison)
    shear, ref_shear = summary["peak_force_N"]["chaser"]["shear"], reference.summary["peak_force_N"]["chaser"]["shear"]
    assert abs(shear - ref_shear) <= max(0.05 * ref_shear, 10.0)
    assert summary["hil"]["friction_chatter"]["rms_N"] < 1.0


def test_ideal_off_nominal_is_reproduced():
    _, summary, comparison, _ = run("IdealOffNominal")
    assert summary["impacts"] >= 1
    assert comparison["verdict"]["verdict"] == "reproduced", verdict_text(comparison)


def test_a_run_that_never_touches_is_reproduced_not_failed_on_zero_against_zero():
    _, summary, comparison, reference = run("IdealHeadOn", [("duration", 0.05)])
    assert summary["impacts"] == 0 and reference.summary["impacts"] == 0
    assert comparison["check_details"]["peak_chaser_axial"]["hil"] == 0.0
    assert comparison["check_details"]["peak_chaser_axial"]["passed"] is True
    assert comparison["verdict"] == {"verdict": "reproduced", "interlock": None, "failed": []}


def test_default_head_on_warns_first_and_is_stopped_by_its_force_interlock(tmp_path, capsys):
    scenario = load_scenario(DEFAULT_HIL_FILE, "DefaultHeadOn", schema=HilScenario)
    reference = reference_from_run(simulate(numerical_part(scenario), "DefaultHeadOn"))
    warnings = load_warnings(scenario, reference)
    assert any(w.startswith("rig.interlocks.contact_force_limit:") for w in warnings)
    assert any(w.startswith("rig.sensor.range:") and "fx" in w for w in warnings)
    out = tmp_path / "run"
    code = main(["hil", "--scenario", "DefaultHeadOn", "--out", str(out), "--no-report", "--no-progress", "--no-recording"])
    assert code == 4
    captured = capsys.readouterr()
    assert "docksim hil: warning: rig.interlocks.contact_force_limit:" in captured.err
    assert "verdict" in captured.out and "stopped: contact_force interlock" in captured.out
    comparison = json.loads((out / "comparison.json").read_text())
    stopped = comparison["verdict"]["interlock"]
    assert comparison["verdict"]["verdict"] == "stopped" and comparison["passed"] is False
    assert stopped["reason"] == "contact_force" and stopped["value"] > stopped["limit"] == 4500.0
    assert stopped["reference_impact_peak"] == pytest.approx(6986.0, rel=0.01)
    assert json.loads((out / "summary.json").read_text())["hil"]["warnings"] == warnings


def test_a_lagging_rig_s_spacecraft_gain_more_than_its_hardware_shows():
    """With 100 Hz legs the simulated spacecraft leave the impact faster than the
    hardware's penetration rate says: the hardware figure understates the injected energy."""
    overrides = [("initial.axial_gap", -0.19), ("stop_on_docking", False), ("duration", 0.16), ("contact.friction", "none"),
                 ("rig.hexapod.ideal", False), ("rig.hexapod.acceleration_limit", 1e6), ("rig.interlocks.contact_force_limit", None),
                 ("rig.interlocks.following_error", False), ("rig.hexapod.velocity_limit", 100.0)]  # fmt: skip
    _, summary, _, reference = run("IdealHeadOn", overrides)
    r = summary["hil"]["restitution"]
    assert r["hil"][0] > r["hardware"][0] * 1.1 > reference.restitution[0]
