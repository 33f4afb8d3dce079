"""The HIL rig stops safely (docs/hil_rig.md, "Interlocks" and "Fault injection"): one
run per interlock and per injected fault through `docksim hil`.  Each trips, ends with
status `interlock` and the exit code the README documents, names its reason and time
in summary.json, ends its time series at the trip, and leaves a complete run folder."""

import json
import re
from pathlib import Path

import numpy as np
import pytest

from docksim_drake.cli.main import EXIT_INTERLOCK, main
from docksim_drake.model.hil_scenario import HilScenario, numerical_part
from docksim_drake.run.numerical_run import write_run
from docksim_drake.run.runner import simulate
from docksim_drake.model.scenario import load_scenario

QUICK_RIG = (Path(__file__).parent / "data" / "quick_rig.yaml").read_text()  # Quick, *quick and *quick_rig.

ROOT = Path(__file__).resolve().parent.parent

# The quick first contact (tests/data/quick_rig.yaml), and one entry per fault, each
# injected at 0.02 s while the probe is in free flight.
SCENARIOS = QUICK_RIG + """
QuickDropout:
  <<: *quick
  rig: {<<: *quick_rig, faults: [!SensorDropout {start_s: 0.02}]}
QuickNan:
  <<: *quick
  rig: {<<: *quick_rig, faults: [!NanSample {time_s: 0.02}]}
QuickBias:  # On the axis: the probe is clear of the drogue when the bias steps.
  <<: *quick
  initial: !Approach {axial_gap: 0.002, lateral_offset: [0.0, 0.0], closing_speed: 0.1}
  rig: {<<: *quick_rig, faults: [!BiasStep {start_s: 0.02, bias: [0, 0, 0, 100, 0, 0]}]}
QuickStuck:
  <<: *quick
  rig: {<<: *quick_rig, faults: [!LegStuck {leg: 2, start_s: 0.02}]}
QuickSpike:
  <<: *quick
  rig: {<<: *quick_rig, faults: [!LatencySpike {start_s: 0.02, end_s: 0.03, samples: 20}]}
QuickStroke:  # The reaction table 0.2 m higher: the legs start 134.5 mm long, 5.5 mm short of a 140 mm stroke.
  <<: *quick
  rig:
    <<: *quick_rig
    lab:
      X_LS: {translation: [0.0, 0.0, 1.485], rotation: !Rpy {deg: [0.0, 90.0, 0.0]}}
    hexapod: {ideal: false, stroke: 0.14}
"""

RUN_FILES = ("summary.json", "comparison.json", "timeseries.npz", "timeseries.csv", "scenario.yaml", "report.html", "requirements.json")


@pytest.fixture(scope="module")
def scenario_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("hil_safety") / "trips.yaml"
    path.write_text(SCENARIOS)
    return path


def run_hil(scenario_file, name, out, *args, recording=False):
    argv = ["hil", "--scenario-file", str(scenario_file), "--scenario", name, "--out", str(out), "--no-progress", "--no-preview"]
    if not recording:
        argv.append("--no-recording")
    return main(argv + list(args))


def assert_tripped(out: Path, reason: str, code: int, after: float = 0.0, before: float = 1.0) -> dict:
    """The run folder of a trip: complete, and everything in it ends at the trip."""
    assert code == EXIT_INTERLOCK
    for name in RUN_FILES:
        assert (out / name).is_file(), name
    assert (out / "plots" / "hil_legs.png").is_file() and (out / "plots" / "contact_trajectory.png").is_file()
    assert not list(out.glob(".*.tmp"))
    summary = json.loads((out / "summary.json").read_text())
    trip = summary["hil"]["interlock"]
    assert summary["status"] == "interlock" and trip["reason"] == reason
    assert after <= trip["time_s"] <= before
    with np.load(out / "timeseries.npz") as data:
        t = data["t"]
    assert t[-1] == pytest.approx(trip["time_s"], abs=1e-9)  # The time series ends at the trip.
    assert summary["sim_time_s"] == pytest.approx(trip["time_s"], abs=1e-9)
    assert reason in (out / "report.html").read_text()  # The report shows the event.
    return summary


def test_the_readme_documents_the_interlock_exit_code():
    text = (ROOT / "README.md").read_text()
    assert re.search(rf"\b{EXIT_INTERLOCK} for a HIL run stopped by an interlock", text)


def test_contact_force_limit(scenario_file, tmp_path):
    code = run_hil(scenario_file, "Quick", tmp_path, "--set", "rig.interlocks.contact_force_limit=50")
    s = assert_tripped(tmp_path, "contact_force", code, after=0.122, before=0.13)
    assert s["hil"]["interlock"]["value"] > 50.0 == s["hil"]["interlock"]["limit"]


def test_leg_velocity_limit(scenario_file, tmp_path):
    # Free flight needs ≤ 0.1 m/s per leg; the first impact asks more.
    assert_tripped(tmp_path, "leg_velocity", run_hil(scenario_file, "Quick", tmp_path, "--set", "rig.hexapod.velocity_limit=0.12"), 0.122, 0.14)


def test_sensor_saturation(scenario_file, tmp_path):
    code = run_hil(scenario_file, "Quick", tmp_path, "--set", "rig.sensor.range=[2000,2000,2000,60,60,60]")
    assert_tripped(tmp_path, "sensor_saturation", code, 0.122, 0.13)


def test_forward_kinematics_not_converged(scenario_file, tmp_path):
    code = run_hil(scenario_file, "Quick", tmp_path, "--set", "rig.hexapod.fk_max_iterations=1", "rig.hexapod.fk_tolerance=1e-16")
    assert_tripped(tmp_path, "fk_not_converged", code, 0.0, 1e-3)


def test_leg_stroke(scenario_file, tmp_path):
    # The numerical reference of the first 2 ms (inside the workspace): only the closed
    # loop's later motion reaches the stroke, so the run starts and the interlock stops it.
    scenario = load_scenario(scenario_file, "QuickStroke", [("duration", 0.002)], schema=HilScenario)
    write_run(simulate(numerical_part(scenario), "QuickStroke"), tmp_path / "reference")
    code = run_hil(scenario_file, "QuickStroke", tmp_path / "run", "--reference", str(tmp_path / "reference"))
    assert_tripped(tmp_path / "run", "leg_stroke", code, 0.02, 0.1)


@pytest.mark.parametrize(
    "name, kind, reason, latest",
    [
        ("QuickDropout", "sensor_dropout", "stale_sensor", 0.0212),  # The watchdog: 10 samples, 1 ms.
        ("QuickNan", "nan_sample", "non_finite", 0.0200),
        ("QuickBias", "bias_step", "unexpected_force", 0.0200),
        ("QuickStuck", "leg_stuck", "following_error", 0.06),  # 2 mm behind at ≈ 0.09 m/s.
        ("QuickSpike", "latency_spike", "stale_sensor", 0.0200),  # 20 samples late: 2 ms old.
    ],
)
def test_each_fault_is_caught_by_the_check_a_real_rig_has(scenario_file, tmp_path, name, kind, reason, latest):
    code = run_hil(scenario_file, name, tmp_path, recording=name == "QuickNan")
    summary = assert_tripped(tmp_path, reason, code, 0.02, latest)
    (fault,) = summary["hil"]["faults"]
    assert fault["kind"] == kind and fault["caught"]["reason"] == reason
    assert fault["caught"]["after_s"] == pytest.approx(summary["hil"]["interlock"]["time_s"] - 0.02)
    with np.load(tmp_path / "timeseries.npz") as data:
        active = data["fault_active"]
        t = data["t"]
        assert np.all(active[t < 0.02 - 1e-9] == 0) and active[-1] != 0  # Logged: when the fault was active.
        if name in ("QuickDropout", "QuickSpike"):
            assert data["sensor_sample_age"][-1] > 1e-3  # What the watchdog read.
    if name == "QuickNan":  # The recording shows the run up to the trip, NaN sample included.
        assert (tmp_path / "recording.html").is_file()
        measured = np.load(tmp_path / "timeseries.npz")["measured_wrench_S"]
        assert np.isnan(measured[-1]).all() and np.isfinite(measured[:-1]).all()
