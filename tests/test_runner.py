"""The build-once runner (docs/architecture.md, "The runner"): a diagram built once and
reset per scenario gives exactly what a freshly built one gives, keeps its memory, and
the visualization never changes a result."""

import json

import numpy as np
import pytest

from docksim_drake.cli.main import main
from docksim_drake.run.numerical_run import summarize
from docksim_drake.run.runner import DockingSim, StructureError, simulate
from docksim_drake.model.scenario import load_scenario

# A short run that still has an impact: the tip starts 0.5 mm above the base, on the
# axis, closing at 0.02 m/s, and bounces.
SHORT = [
    ("initial.axial_gap", -0.1995),
    ("initial.closing_speed", 0.02),
    ("duration", 0.03),
    ("stop_on_docking", False),
]


def run_arrays(run):
    return run.t_step, run.x_step, run.geometry_step, run.force_step


def assert_identical(a, b):
    assert a.steps == b.steps and a.status == b.status
    for x, y in zip(run_arrays(a), run_arrays(b)):
        np.testing.assert_array_equal(x, y)
    sa, sb = summarize(a), summarize(b)
    for key in sa:
        if key not in ("wall_time_s", "realtime_factor", "compile_time_s"):  # Measured, not simulated.
            assert sa[key] == sb[key], key


def test_reset_gives_bit_identical_runs_a_b_a():
    a = load_scenario(name="ThesisWorstCase")
    b = load_scenario(name="OffNominal", overrides=[("duration", 1.5)])
    sim = DockingSim(a)
    sim.reset(a, "A")
    first = sim.run()
    sim.reset(b, "B")
    other = sim.run()
    sim.reset(a, "A")
    again = sim.run()
    assert_identical(first, again)
    assert other.steps != first.steps
    # The logs were cleared: the second A run holds only its own steps.
    assert again.t_step[0] == 0.0 and np.all(np.diff(again.t_step) > 0)
    # And the thesis numbers themselves, as the model gave them before the contact unit
    # and the runner existed (to 1e-6; they agree to 1.2e-8).
    s = summarize(first)
    assert s["steps"] == 452
    assert s["docking_time_s"] == pytest.approx(2.382577737098248, rel=1e-6)
    assert s["capture_time_s"] == pytest.approx(2.338029530002693, rel=1e-6)
    assert s["first_contact_time_s"] == pytest.approx(1.0885122880567355, rel=1e-6)
    assert s["max_penetration_m"] == pytest.approx(0.00028874142132323186, rel=1e-6)
    assert s["peak_force_N"]["chaser"]["axial"] == pytest.approx(1581.722465146925, rel=1e-6)
    assert s["peak_force_N"]["chaser"]["shear"] == pytest.approx(3765.4551243847527, rel=1e-6)
    assert s["peak_torque_Nm"]["chaser"]["z"] == pytest.approx(7434.735881606033, rel=1e-6)
    assert s["peak_torque_Nm"]["target"]["z"] == pytest.approx(3459.034788501104, rel=1e-6)
    assert s["energy_J"]["dissipated"] == pytest.approx(0.22258367452524164, rel=1e-6)
    # Momentum: linear drift below 1e-12 N s (|P| = 35 N s); angular, about the W
    # origin, below 1e-11 N m s (|H| = 2.44 N m s; 2.5e-12 measured, as before).
    assert s["momentum_drift"]["linear_Ns"] < 1e-12
    assert s["momentum_drift"]["angular_Nms"] < 1e-11


def test_numbers_changed_in_the_context_equal_a_rebuild():
    """Every number of a scenario lives in the Context: a diagram built for one scenario
    and reset to another (other stiffness, mouth radius, masses, inertias, probe
    length, damping coefficients, docking tolerance) runs exactly as one built for it."""
    base = load_scenario(name="ThesisWorstCase")
    changed = load_scenario(
        name="ThesisWorstCase",
        overrides=[
            ("contact.stiffness", 5e8),
            ("contact.damping_ratio", 0.02),
            ("contact.mu_dynamic", 0.12),
            ("contact.docking_tolerance", 2e-3),
            ("drogue.mouth_radius", 0.128),
            ("drogue.base_offset", 0.85),
            ("chaser.mass", 320.0),
            ("target.inertia", [700.0, 800.0, 1000.0]),
            ("probe.length", 0.235),
            ("escape_distance", 0.04),
        ],
    )
    sim = DockingSim(base)
    sim.reset(base, "base")
    sim.run()
    sim.reset(changed, "changed")
    reused = sim.run()
    rebuilt = simulate(changed, "changed")
    assert_identical(reused, rebuilt)
    assert reused.mass["chaser"] == 320.0  # Read back from the plant's Context.
    np.testing.assert_array_equal(reused.inertia["target"], [700.0, 800.0, 1000.0])


def test_a_law_change_needs_another_runner():
    base = load_scenario(name="ThesisWorstCase")
    sim = DockingSim(base)
    with pytest.raises(StructureError, match="contact laws"):
        sim.reset(load_scenario(name="ThesisWorstCase", overrides=[("contact.damping", "none")]))


def resident_kib() -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise RuntimeError("no VmRSS")


def test_memory_stays_flat_over_300_reset_and_run_cycles():
    scenario = load_scenario(name="Defaults", overrides=SHORT)
    sim = DockingSim(scenario)
    for _ in range(20):  # Warm up: allocator pools, first-call caches.
        sim.reset(scenario)
        run = sim.run()
    assert summarize(run)["impacts"] >= 1
    before = resident_kib()
    for _ in range(300):
        sim.reset(scenario)
        sim.run()
    grown_mib = (resident_kib() - before) / 1024.0
    assert grown_mib < 20.0, f"resident memory grew {grown_mib:.1f} MiB over 300 cycles"


def test_numerical_and_bench_agree_exactly(tmp_path, capsys):
    """`docksim numerical` records and draws the run (the replay happens after it);
    `docksim bench` does not: the two take the same steps to the same numbers."""
    out = tmp_path / "run"
    assert main(["numerical", "--out", str(out), "--no-progress", "--no-report", "--no-preview"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert (out / "recording.html").is_file()
    bench_file = tmp_path / "bench.json"
    assert main(["bench", "--repeat", "1", "--out", str(bench_file)]) == 0
    bench = json.loads(bench_file.read_text())["numerical"]
    assert bench["steps"] == summary["steps"] == 452
    assert bench["docking_time_s"] == summary["docking_time_s"]
    assert bench["sim_time_s"] == summary["sim_time_s"]
    # Where the time went: the detector and the contact law once per derivative
    # evaluation and once per step (the loggers and the monitor read them after it).
    systems = {(row["system"], row["callback"]): row for row in bench["systems"]}
    steps, evaluations = bench["steps"], bench["derivative_evaluations"]
    for system in ("docking_contact::cone_collision_detector", "docking_contact::hunt_crossley_contact"):
        calls = [row["calls_per_run"] for (name, _), row in systems.items() if name == system]
        assert calls == [evaluations + steps + 1]  # + 1: the publish at initialization.
    assert systems[("plant", "time derivatives (C++)")]["calls_per_run"] == evaluations
    capsys.readouterr()
