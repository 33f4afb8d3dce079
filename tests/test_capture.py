"""The soft-capture latches (docs/physics.md §10.3): the latch law against closed forms
written here, captured / docked-not-captured runs, and nothing changed without them."""

import math

import numpy as np
import pytest

from docksim_drake.physics.latch import LATCH_OUTPUT, latch_axial_force, latch_deflection
from docksim_drake.run.numerical_run import summarize
from docksim_drake.run.run_schema import check_summary
from docksim_drake.run.runner import DockingSim, StructureError, simulate
from docksim_drake.model.scenario import Capture, load_scenario
from docksim_drake.core.typed_yaml import ScenarioError
from docksim_drake.report.verification import capture as case

C = Capture()
A = math.radians(C.ramp_angle_deg)
REACH = C.latch_radius - C.ring_radius


def force(x, x_dot, latched=0.0):
    return latch_axial_force(x, x_dot, latched, C.ring_depth, C.ring_radius, C.latch_radius, A, C.preload, C.stiffness,
                             C.friction, 5e-4, C.retention_stiffness)


def test_deflection_is_linear_down_the_chamfer():
    start = C.ring_depth + REACH / math.tan(A)
    assert latch_deflection(start + 1e-3, C.ring_depth, C.ring_radius, C.latch_radius, A) == 0.0
    x = start - 1e-3
    assert latch_deflection(x, C.ring_depth, C.ring_radius, C.latch_radius, A) == pytest.approx(1e-3 * math.tan(A), rel=1e-12)
    assert latch_deflection(C.ring_depth, C.ring_radius, C.ring_radius, C.latch_radius, A) == pytest.approx(REACH, rel=1e-12)


def test_force_is_a_latch_on_a_chamfer_with_friction():
    # Quasi-static massless latch: radial balance N (cos α − μ sin α) = F_s, axial force
    # N (sin α + μ cos α) moving in; friction reverses moving out.
    x = C.ring_depth + 1e-3
    d = REACH - 1e-3 * math.tan(A)
    Fs = C.preload + C.stiffness * d
    N_in = Fs / (math.cos(A) - C.friction * math.sin(A))
    assert force(x, -0.1) == pytest.approx(N_in * (math.sin(A) + C.friction * math.cos(A)), rel=1e-12)
    N_out = Fs / (math.cos(A) + C.friction * math.sin(A))
    assert force(x, 0.1) == pytest.approx(N_out * (math.sin(A) - C.friction * math.cos(A)), rel=1e-12)
    assert force(C.ring_depth - 1e-4, -0.1) == 0.0  # Past the ring, before the latch state is set.
    assert force(C.ring_depth + 2e-4, 0.1, latched=1.0) == pytest.approx(-C.retention_stiffness * 2e-4, rel=1e-12)


def test_verification_case_passes():
    result = case.case_capture(quick=True)
    gated = [r for r in result.rows if r["passed"] is not None]
    assert gated and all(r["passed"] for r in gated)


def test_thesis_case_is_captured_and_says_so():
    summary = summarize(simulate(load_scenario(name="ThesisWorstCase", overrides=[("capture", {})]), "ThesisWorstCase"))
    check_summary(summary)
    assert summary["status"] == "captured"
    assert summary["capture"]["captured"] and not summary["capture"]["docked_not_captured"]
    assert summary["capture"]["latch_time_s"] > summary["first_contact_time_s"]
    assert summary["momentum_drift"]["linear_Ns"] < 1e-9 and summary["momentum_drift"]["angular_Nms"] < 1e-9


def test_a_slow_arrival_docks_but_is_not_captured():
    # Between the docking and the capture speeds (docs/physics.md §10.3): 28.5 mm/s.
    summary = summarize(simulate(load_scenario(name="HeadOn", overrides=[
        ("capture", {}), ("initial.closing_speed", 0.0285), ("duration", 15.0)])))
    assert summary["status"] == "docked" and summary["docked"]
    assert summary["capture"] == pytest.approx(
        {"captured": False, "latch_time_s": None, "docked_not_captured": True, "peak_latch_force_N": summary["capture"]["peak_latch_force_N"]})
    assert 0.0 < summary["capture"]["peak_latch_force_N"] < 25.16


def test_without_latches_nothing_changes_and_capture_is_structure():
    scenario = load_scenario(name="ThesisWorstCase")
    assert scenario.capture is None
    sim = DockingSim(scenario)
    with pytest.raises(StructureError, match="capture"):
        sim.reset(load_scenario(name="ThesisWorstCase", overrides=[("capture", {})]))


@pytest.mark.parametrize(
    "path, value",
    [
        ("capture.ring_depth", 0.02),
        ("capture.ring_radius", 0.036),
        ("capture.latch_radius", 0.030),
        ("capture.ramp_angle_deg", 89.0),
        ("capture.preload", -1.0),
    ],
)
def test_bad_capture_fields_are_named(path, value):
    with pytest.raises(ScenarioError) as error:
        load_scenario(name="HeadOn", overrides=[("capture", {}), (path, value)])
    assert str(error.value).startswith(path)


def test_the_quasi_static_probe_is_captured_with_the_rigid_probes_latches():
    """The latches on the quasi-static probe's head (docs/physics.md §10.1, §10.3): the
    segmented probe is refused; the quasi-static one runs step for step as without
    latches until the integrator's steps first reach into the ring's chamfer (a step
    into it is refused and shortened: a few steps before the first logged touch), then
    is captured, after docking."""
    with pytest.raises(ScenarioError, match="capture"):
        load_scenario(name="FlexibleThesis", overrides=[("capture", {})])
    free = simulate(load_scenario(name="QuasiStaticThesis", overrides=[("stop_on_docking", False), ("duration", 2.6)]))
    latched = simulate(load_scenario(name="QuasiStaticThesis", overrides=[("capture", {}), ("duration", 2.6)]))
    s = summarize(latched)
    assert s["status"] == "captured" and s["capture"]["captured"] and s["capture"]["latch_time_s"] > s["docking_time_s"]
    touched = int(np.argmax(latched.latch_step[:, LATCH_OUTPUT["deflection"]] > 0.0))  # First step with the latches on the chamfer.
    n = min(len(free.t_step), len(latched.t_step))
    first = int(np.argmax((latched.t_step[:n] != free.t_step[:n]) | np.any(latched.x_step[:n] != free.x_step[:n], axis=1)))
    assert touched - 10 <= first <= touched
    np.testing.assert_array_equal(latched.x_step[:first], free.x_step[:first])
