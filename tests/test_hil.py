"""The HIL diagram end to end (README "The HIL rig"): the presets, the rig section's
validation, the ideal rig against the numerical model, a servo hexapod along the thesis
run, the build-once runner, and `docksim hil`'s outputs and exit codes."""

import json

import numpy as np
import pytest

from docksim_drake.cli.main import main
from docksim_drake.run.hil_results import compare, summarize_hil
from docksim_drake.run.hil_run import HilSim
from docksim_drake.run.reference import reference_from_run
from docksim_drake.model.hil_scenario import DEFAULT_HIL_FILE, HilScenario, numerical_part
from docksim_drake.run.runner import simulate
from docksim_drake.model.scenario import ScenarioError, load_scenario, scenario_names

PRESETS = ("IdealThesis", "DefaultThesis", "CompensatedThesis", "IdealHeadOn", "DefaultHeadOn", "IdealOffNominal", "DefaultOffNominal")


def hil_scenario(name, overrides=()):
    return load_scenario(DEFAULT_HIL_FILE, name, list(overrides), schema=HilScenario)


def test_every_preset_loads_and_names_itself():
    assert set(PRESETS) <= set(scenario_names(DEFAULT_HIL_FILE))
    for name in PRESETS:
        s = hil_scenario(name)
        assert s.rig.name == name
        assert s.rig.hexapod.ideal == s.rig.sensor.ideal == name.startswith("Ideal")
    default = hil_scenario("DefaultThesis")
    assert default.rig.latency.command_samples == default.rig.latency.measurement_samples == 1
    assert default.rig.sensor.sample_rate_hz == 7000.0 and default.rig.hexapod.servo.natural_frequency_hz == 100.0


@pytest.mark.parametrize(
    "overrides, field",
    [
        ([("rig.rate_hz", 0.0)], "rig.rate_hz"),
        ([("rig.latency.command_samples", -1)], "rig.latency.command_samples"),
        ([("rig.hexapod.servo.natural_frequency_hz", 6000.0)], "rig.hexapod.servo.natural_frequency_hz"),
        ([("rig.hexapod.servo.damping_ratio", -0.1)], "rig.hexapod.servo.damping_ratio"),
        ([("rig.hexapod.geometry.base_radius", -0.6)], "rig.hexapod.geometry"),
        ([("rig.sensor.cutoff_hz", 9000.0)], "rig.sensor.cutoff_hz"),
        ([("rig.sensor.noise_std", [1.0, 1.0])], "rig.sensor.noise_std"),
        ([("rig.interlocks.contact_force_limit", 0.0)], "rig.interlocks.contact_force_limit"),
        ([("rig.contact_gate_N", -1.0)], "rig.contact_gate_N"),
        ([("log_period", 1.5e-4)], "log_period"),
        ([("rig.lab.X_LS.translation", [0.0, 0.0, 1.6])], "rig.lab"),  # The start beyond the stroke.
        ([("rig.hexapod.strok", 0.1)], "rig.hexapod.strok"),
    ],
)
def test_bad_rig_values_name_the_field(overrides, field):
    with pytest.raises(ScenarioError) as e:
        hil_scenario("DefaultThesis", overrides)
    assert str(e.value).startswith(f"{field}:"), str(e.value)
    assert "\n" not in str(e.value)


def run_with_reference(scenario, name):
    sim = HilSim(scenario)
    sim.reset(scenario, name)
    hil = sim.run()
    reference = reference_from_run(simulate(numerical_part(scenario), name))
    summary = summarize_hil(hil, reference)
    return hil, summary, compare(summary, hil, reference)


@pytest.fixture(scope="module")
def ideal_thesis():
    return run_with_reference(hil_scenario("IdealThesis"), "IdealThesis")


def test_ideal_thesis_reproduces_the_numerical_model(ideal_thesis):
    hil, summary, comparison = ideal_thesis
    d = comparison["deltas"]
    assert summary["status"] == "docked" and comparison["reference"]["status"] == "docked"
    assert abs(d["docking_time_s"]["relative"]) < 0.01
    assert abs(d["peak_force_N"]["chaser"]["axial"]["relative"]) < 0.05
    assert abs(d["peak_force_N"]["chaser"]["shear"]["relative"]) < 0.05
    assert d["probe_tip_in_drogue_m"]["rms"] < 1e-3
    assert comparison["passed"] is True and comparison["verdict"]["verdict"] == "reproduced"
    # Tighter than the tolerances, for the record (docs/physics.md §6: the loop's own
    # sampling, with every rig part ideal).
    assert abs(d["docking_time_s"]["relative"]) < 1e-4
    assert d["probe_tip_in_drogue_m"]["rms"] < 1e-5
    r = summary["hil"]["restitution"]
    assert len(r["hil"]) == len(r["reference"]) == summary["impacts"] == 4
    np.testing.assert_allclose(r["hil"], r["reference"], atol=1e-3)
    np.testing.assert_allclose(r["hardware"], r["reference"], atol=1e-3)
    assert abs(summary["hil"]["loop_energy_J"]["final"]) < 1e-5  # A perfect loop injects nothing.
    assert summary["momentum_drift"]["linear_Ns"] < 1e-9 and summary["momentum_drift"]["angular_Nms"] < 1e-9
    assert summary["hil"]["tracking_error_m"]["max"] < 1e-12  # Ideal legs: the command exactly.


def test_a_servo_hexapod_along_the_thesis_run():
    """A fast non-ideal hexapod (2 kHz legs, exact sensor, no latency, the force
    interlock off): its warm-started forward kinematics takes at most 3 Newton steps per
    loop step all the way, and the loop injects energy (restitution above the
    reference at every impact: a lag is negative damping, docs/physics.md §6).  The
    legs' lag alone (≈ one loop sample) is enough to grow the impacts until a leg reaches
    its velocity limit, and the verdict names that interlock."""
    scenario = hil_scenario(
        "DefaultThesis",
        [
            ("rig.hexapod.servo.natural_frequency_hz", 2000.0),
            ("rig.latency.command_samples", 0),
            ("rig.latency.measurement_samples", 0),
            ("rig.sensor.ideal", True),
            ("rig.interlocks.contact_force_limit", None),
        ],
    )
    hil, summary, comparison = run_with_reference(scenario, "fast servo")
    assert comparison["verdict"]["verdict"] == "stopped"
    assert comparison["verdict"]["interlock"]["reason"] == "leg_velocity"
    assert summary["impacts"] > 4  # More than the reference's four: the impacts grew.
    assert 1 <= summary["hil"]["fk_iterations"]["max"] <= 3
    assert summary["hil"]["tracking_error_m"]["max"] < 1e-3  # The legs' lag at the grown impacts' speeds.
    r = summary["hil"]["restitution"]
    assert all(h > ref for h, ref in zip(r["hil"], r["reference"]) if h is not None)
    assert summary["hil"]["loop_energy_J"]["max"] > 1e-3


def test_the_hil_runner_resets_bit_identically():
    ideal = hil_scenario("IdealHeadOn", [("duration", 0.05)])
    other = hil_scenario("IdealHeadOn", [("duration", 0.05), ("chaser.mass", 300.0), ("contact.stiffness", 5e8)])
    sim = HilSim(ideal)
    sim.reset(ideal, "a")
    first = sim.run()
    sim.reset(other, "b")
    changed = sim.run()
    sim.reset(ideal, "a")
    again = sim.run()
    for key in first.rig:
        np.testing.assert_array_equal(first.rig[key], again.rig[key], err_msg=key)
    fresh = HilSim(other)
    fresh.reset(other, "b")
    rebuilt = fresh.run()
    for key in rebuilt.rig:
        np.testing.assert_array_equal(changed.rig[key], rebuilt.rig[key], err_msg=key)


def test_docksim_hil_writes_the_run_folder(tmp_path, capsys):
    reference = tmp_path / "reference"
    assert main(["numerical", "--out", str(reference), "--no-progress", "--no-report", "--no-preview",
                 "--set", "duration=0.5"]) == 0  # fmt: skip
    out = tmp_path / "hil"
    code = main(["hil", "--scenario", "IdealThesis", "--out", str(out), "--reference", str(reference),
                 "--set", "duration=0.5", "--no-progress", "--no-report", "--no-recording"])  # fmt: skip
    assert code == 0, capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    numerical = json.loads((reference / "summary.json").read_text())
    assert set(numerical) < set(summary) and set(summary) - set(numerical) == {"hil"}
    assert {"rig", "fk_iterations", "tracking_error_m", "restitution", "loop_energy_J", "interlock"} <= set(summary["hil"])
    comparison = json.loads((out / "comparison.json").read_text())
    assert {"reference", "deltas", "tolerances", "passed"} <= set(comparison)
    assert comparison["reference"]["scenario"] == numerical["scenario"]
    series = np.load(out / "timeseries.npz")
    n = len(series["t"])
    for name, width in (("probe_tip_in_drogue_cmd", 3), ("leg_length_cmd", 6), ("leg_length", 6), ("leg_velocity", 6),
                        ("true_wrench_S", 6), ("measured_wrench_S", 6)):  # fmt: skip
        assert series[name].shape == (n, width), name
    assert series["loop_energy"].shape == (n,)
    np.testing.assert_allclose(series["t"][1:10], np.arange(1, 10) * 1e-4)
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert "measured_wrench_S_fx" in header and "leg_length_5" in header
    assert "(scenario)" not in capsys.readouterr().out


def test_docksim_hil_reports_an_interlock_trip(tmp_path, capsys):
    out = tmp_path / "tripped"
    # Head on, 5 mm above the base and on past docking, with a 200 N force limit.
    code = main(["hil", "--scenario", "DefaultHeadOn", "--out", str(out), "--set", "rig.interlocks.contact_force_limit=200",
                 "initial.axial_gap=-0.195", "stop_on_docking=false", "--no-progress", "--no-report", "--no-recording"])  # fmt: skip
    assert code == 4
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interlock"
    trip = summary["hil"]["interlock"]
    assert trip["reason"] == "contact_force" and trip["limit"] == 200.0 and trip["value"] > 200.0
    series = np.load(out / "timeseries.npz")
    assert series["t"][-1] == pytest.approx(trip["time_s"])  # The data ends at the trip.
    assert "interlock" in capsys.readouterr().out


def test_docksim_hil_refuses_bad_input_with_one_line(tmp_path, capsys):
    assert main(["hil", "--out", str(tmp_path / "x"), "--set", "rig.rate_hz=-1"]) == 2
    err = capsys.readouterr().err
    assert err.strip().splitlines() == [err.strip()] and "rig.rate_hz" in err
    assert not (tmp_path / "x").exists()
    assert main(["hil", "--out", str(tmp_path / "y"), "--reference", str(tmp_path)]) == 2
    assert "--reference" in capsys.readouterr().err
