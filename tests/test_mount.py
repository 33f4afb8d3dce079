"""The compliant drogue mount (docs/physics.md §10.4): its frequencies against √(k/m),
the thesis case with it, and nothing changed without it."""

import math

import numpy as np
import pytest

from docksim_drake.run.numerical_run import summarize
from docksim_drake.run.runner import DockingSim, StructureError, simulate
from docksim_drake.model.scenario import DrogueMount, load_scenario
from docksim_drake.systems.hunt_crossley_contact import CONTACT_FORCE as F
from docksim_drake.core.typed_yaml import ScenarioError
from docksim_drake.report.verification import mount as case

SHORT = [("duration", 1.2)]  # Past the first impact (1.09 s).


def test_defaults_are_a_50_hz_mount_5_percent_damped():
    m = DrogueMount()
    assert math.sqrt(m.stiffness[0] / m.mass) / (2 * math.pi) == pytest.approx(50.0, rel=1e-3)
    assert m.damping[0] / (2 * math.sqrt(m.stiffness[0] * m.mass)) == pytest.approx(0.05, rel=1e-3)
    assert math.sqrt(m.torsional_stiffness[0] / m.inertia[0]) / (2 * math.pi) == pytest.approx(50.0, rel=1e-3)


@pytest.mark.parametrize("mode", ["axial", "torsion"])
def test_free_vibration_is_a_spring_between_two_masses(mode):
    measured, expected, _, _ = case.free_vibration(mode)
    # Written here: the reduced mass (moment) of the 5 kg drogue and the 759 kg target.
    if mode == "axial":
        independent = math.sqrt(4.935e5 * (1 / 5.0 + 1 / 759.0))
    else:
        independent = math.sqrt(4935.0 * (1 / 0.05 + 1 / 720.0))
    assert expected == pytest.approx(independent, rel=1e-12)
    assert measured == pytest.approx(independent, rel=5e-3)


def test_the_mount_softens_the_first_impact_and_keeps_momentum():
    mounted = summarize(simulate(load_scenario(name="CompliantMountThesis", overrides=SHORT)))
    rigid = summarize(simulate(load_scenario(name="ThesisWorstCase", overrides=SHORT)))
    assert mounted["momentum_drift"]["linear_Ns"] < 1e-9 and mounted["momentum_drift"]["angular_Nms"] < 1e-9
    assert mounted["impacts"] >= 1
    assert mounted["peak_force_N"]["chaser"]["norm"] < 0.8 * rigid["peak_force_N"]["chaser"]["norm"]


def test_target_torque_is_about_its_centre_of_mass():
    run = simulate(load_scenario(name="CompliantMountThesis", overrides=SHORT))
    k = int(np.argmax(np.linalg.norm(run.force_step[:, F["F_W"]], axis=1)))
    q0 = run.body_layout["target"][0]
    tau_W = np.cross(run.force_step[k, F["p_WC"]] - run.x_step[k, q0 + 4 : q0 + 7], -run.force_step[k, F["F_W"]])
    assert np.linalg.norm(run.loads_step["tau_T"][k]) == pytest.approx(np.linalg.norm(tau_W), rel=1e-12)


def test_reset_writes_the_mount_numbers_and_the_mount_is_structure():
    base = load_scenario(name="CompliantMountThesis", overrides=SHORT)
    stiffer = load_scenario(name="CompliantMountThesis", overrides=SHORT + [("drogue.mount.stiffness", [1e6, 1e6, 1e6])])
    sim = DockingSim(base)
    sim.reset(stiffer)
    reused = sim.run()
    fresh = simulate(stiffer)
    assert reused.steps == fresh.steps
    np.testing.assert_array_equal(reused.x_step, fresh.x_step)
    with pytest.raises(StructureError, match="drogue.mount"):
        DockingSim(load_scenario(name="ThesisWorstCase")).reset(base)


@pytest.mark.parametrize(
    "path, value",
    [
        ("drogue.mount.mass", 0.0),
        ("drogue.mount.stiffness", [1e5, 0.0, 1e5]),
        ("drogue.mount.damping", [-1.0, 0.0, 0.0]),
        ("drogue.mount.inertia", [1.0, 1.0, 5.0]),
        ("drogue.mount.torsional_stiffness", [1.0, 1.0]),
    ],
)
def test_bad_mount_fields_are_named(path, value):
    with pytest.raises(ScenarioError) as error:
        load_scenario(name="CompliantMountThesis", overrides=[(path, value)])
    assert str(error.value).startswith(path)


def _forces_in_W(run):
    """Every contact's load on the chaser and on the target in W, at every integrator
    step (the time series leave the latches' force out while the tip is apart)."""
    from docksim_drake.run.numerical_run import body_columns, rotation_matrices

    x = body_columns(run.x_step, run.body_layout)
    F_C = np.einsum("nij,nj->ni", rotation_matrices(x["chaser_quaternion_W"]), run.loads_step["F_C"])
    F_T = np.einsum("nij,nj->ni", rotation_matrices(x["target_quaternion_W"]), run.loads_step["F_T"])
    return F_C, F_T


def test_with_the_shaft_the_mounted_drogue_takes_the_lip_strikes_and_momentum_is_kept():
    """ShaftStrike on the mount: the shaft strikes the mounted drogue's lip (its
    detector's drogue carrier is the drogue body), the summary's loads on the target are
    every contact's reaction, equal and opposite to the chaser's at every sample, and
    the momentum of the three bodies is kept."""
    run = simulate(load_scenario(name="ShaftStrike", overrides=[("drogue.mount", {}), ("duration", 2.6)]))
    s = summarize(run)
    assert s["shaft_contacts"]["impacts"] > 0 and "shaft_mouth_lip" in s["zones_touched"]
    F_C, F_T = _forces_in_W(run)
    peak = np.abs(F_C).max()
    assert peak > 500.0 and np.abs(F_C + F_T).max() < 1e-6 * peak
    assert s["momentum_drift"]["linear_Ns"] < 1e-9 and s["momentum_drift"]["angular_Nms"] < 1e-7


def test_with_the_latches_the_mounted_drogue_is_captured_and_carries_their_force_to_the_target():
    """HeadOnCapture on the mount: captured (the latch's drogue carrier is the drogue
    body), and the target's load is the latches' reaction."""
    run = simulate(load_scenario(name="HeadOnCapture", overrides=[("drogue.mount", {})]))
    s = summarize(run)
    assert s["status"] == "captured" and s["capture"]["captured"]
    assert s["peak_force_N"]["target"]["axial"] == pytest.approx(s["peak_force_N"]["chaser"]["axial"], rel=1e-9)
    assert s["peak_force_N"]["chaser"]["axial"] > 20.0
    F_C, F_T = _forces_in_W(run)
    assert np.abs(F_C + F_T).max() < 1e-9 * np.abs(F_C).max()


def test_the_mount_with_the_segmented_probe_is_refused_and_with_the_quasi_static_one_runs():
    with pytest.raises(ScenarioError, match="segmented probe"):
        load_scenario(name="FlexibleThesis", overrides=[("drogue.mount", {})])
    # The quasi-static probe is the rigid probe's bodies: its tube in series with the tip's
    # contact, against the mounted drogue (docs/physics.md §10.1, §10.4); the three bodies
    # keep their momentum, and the mount's compliance in series lowers the first impact.
    quasi = summarize(simulate(load_scenario(name="QuasiStaticThesis", overrides=[("duration", 1.2)])))
    mounted = summarize(simulate(load_scenario(name="QuasiStaticThesis", overrides=[("drogue.mount", {}), ("duration", 1.2)])))
    assert mounted["impacts"] >= 1 and mounted["momentum_drift"]["linear_Ns"] < 1e-9 and mounted["momentum_drift"]["angular_Nms"] < 1e-7
    assert mounted["peak_force_N"]["chaser"]["norm"] < quasi["peak_force_N"]["chaser"]["norm"]
