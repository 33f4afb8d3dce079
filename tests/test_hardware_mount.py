"""The HIL rig's compliant drogue mount (docs/physics.md §10.4, "On the rig"), measured in
the assembled HIL diagram through both loops: the mount rings at √(K/m_d) (the sensor
is fixed in the lab), the sensor carries the mount's force and not the contact's, the
difference being the drogue's momentum, and a mount with the unexpected-force interlock
on is refused."""

import math

import numpy as np
import pytest

from docksim_drake.core.typed_yaml import ScenarioError
from docksim_drake.model.hil_scenario import load_hil_scenario
from docksim_drake.model.scenario import parse_set
from docksim_drake.physics.relative_kinematics import CONTACT_GEOMETRY
from docksim_drake.run.hil_run import HilSim

LOOPS = ("modular", "fused")
MOUNT = ("drogue.mount={}", "rig.interlocks.unexpected_force=false")


def mount_state_of(sim):
    """(get, set) of the HardwareMount's state [u, θ, u̇, θ̇] in the sim's Context."""
    if sim.fused:
        loop = sim.built.rig_loop
        L = loop.layout
        segment = slice(L.output["state"].start + L.state["mount"].start, L.output["state"].start + L.state["mount"].stop)
        hold_context = sim.built.loop_state.GetMyMutableContextFromRoot(sim.context)

        def get():  # The held state: the last step's output, the state now (before this step's update).
            return hold_context.get_discrete_state_vector().CopyToVector()[segment]

        def put(state):
            held = hold_context.get_discrete_state_vector().CopyToVector()
            held[segment] = state
            hold_context.SetDiscreteState(held)

        return get, put
    mount = sim.built.mount
    context = mount.GetMyMutableContextFromRoot(sim.context)
    return (lambda: context.get_discrete_state_vector().CopyToVector()), (lambda state: mount.SetInitialState(context, state))


@pytest.mark.parametrize("loop", LOOPS)
def test_the_mount_rings_at_its_natural_frequency_on_the_sensor(loop):
    """Undamped, the probe far from the drogue, the drogue let go 0.1 mm off along y_D:
    the sensor's reading oscillates at √(K_y/m_d)/2π (the sensor is fixed: no reduced
    mass), to 0.5 %, with the amplitude K_y·0.1 mm."""
    sets = (*MOUNT, f"rig.loop={loop}", "duration=0.2", "drogue.mount.damping=[0,0,0]", "drogue.mount.torsional_damping=[0,0,0]",
            "initial.axial_gap=0.02", "initial.closing_speed=0.01")  # fmt: skip
    scenario = load_hil_scenario(None, "IdealHeadOn", [parse_set(s) for s in sets])
    sim = HilSim(scenario)
    sim.reset(scenario)
    _, put = mount_state_of(sim)
    put(np.array([0.0, 1e-4, 0.0, *([0.0] * 9)]))
    hil = sim.run()
    assert hil.run.geometry_step[:, CONTACT_GEOMETRY["penetration"]].max() < 0.0  # Never in contact.
    mount = scenario.drogue.mount
    R_SL = sim.parameters.lab_to_sensor[3:, 3:]
    R_LD = sim.parameters.frames.X_LD.rotation().matrix()
    y = (hil.rig["true_wrench_S"][:, 3:] @ R_SL @ R_LD)[:, 1]  # The reading's force along y_D.
    assert np.max(np.abs(y)) == pytest.approx(mount.stiffness[1] * 1e-4, rel=2e-3)
    t = hil.run.t_step
    s = np.sign(y)
    k = np.nonzero(s[:-1] * s[1:] < 0)[0]
    crossings = t[k] - y[k] * (t[k + 1] - t[k]) / (y[k + 1] - y[k])  # Linear interpolation of each zero.
    period = 2.0 * np.mean(np.diff(crossings))
    expected = 2.0 * math.pi / math.sqrt(mount.stiffness[1] / mount.mass)
    assert len(crossings) >= 15 and period == pytest.approx(expected, rel=5e-3)


@pytest.mark.parametrize("loop", LOOPS)
def test_the_sensor_carries_the_mounts_force_and_the_difference_is_the_drogues_momentum(loop):
    """Through a real contact (the cone at 0.12 s): the sensor's force is not the
    contact's, and the impulse between them is the drogue's momentum, m_d Δu̇, at every
    step (momentum balance of the drogue, in L)."""
    sets = (*MOUNT, f"rig.loop={loop}", "duration=0.16")
    approach = ("initial.axial_gap=0.002", "initial.lateral_offset=[0.1,0.0]", "initial.misalignment_deg=[0,0,0]",
                "initial.closing_speed=0.1", "initial.lateral_velocity=[0,0]", "initial.angular_velocity=[0,0,0]")  # fmt: skip
    scenario = load_hil_scenario(None, "IdealOffNominal", [parse_set(s) for s in (*sets, *approach)])
    sim = HilSim(scenario)
    sim.reset(scenario)
    get, _ = mount_state_of(sim)
    hil = sim.run()
    h = sim.built.period
    contact = hil.rig["contact_force"][:, 9:12]  # The contact's force on the drogue, in L.
    R_LS = sim.parameters.lab_to_sensor[3:, 3:].T
    mount_force = hil.rig["true_wrench_S"][:, 3:] @ R_LS.T  # The reading (ideal sensor) back in L.
    assert np.abs(contact).max() > 100.0
    assert np.abs(contact - mount_force).max() > 0.01 * np.abs(contact).max()  # Not the contact's force.
    # Over the steps whose updates are in the state now: all but the last sample's.
    impulse = h * np.sum((contact - mount_force)[:-1], axis=0)
    R_LD = sim.parameters.frames.X_LD.rotation().matrix()
    momentum = scenario.drogue.mount.mass * (R_LD @ get()[6:9])  # m_d u̇ at the end (it started at rest), in L.
    np.testing.assert_allclose(impulse, momentum, rtol=1e-9, atol=1e-9 * np.abs(contact).max() * h)


def test_a_mount_with_the_unexpected_force_interlock_is_refused():
    with pytest.raises(ScenarioError, match="rig.interlocks.unexpected_force"):
        load_hil_scenario(None, "DefaultThesis", [parse_set("drogue.mount={}")])
