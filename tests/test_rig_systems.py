"""Calc-level tests of the HIL rig's couplings to the spacecraft (docs/physics.md §6):
the pure functions of rig_kinematics, PlatformCommand, MeasuredWrenchApplier, FixedFrame
and RigInterlock — CreateDefaultContext → FixValue → Eval (or a discrete plant run)."""

import math

import numpy as np
import pytest
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import FixedOffsetFrame
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig, SimulatorStatus
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from docksim_drake.model.numerical_diagram import add_spacecraft_pair, body_layout, set_spacecraft
from docksim_drake.run.numerical_run import body_columns, momentum
from docksim_drake.physics.rig_kinematics import PLATFORM_COMMAND as PC
from docksim_drake.physics.rig_kinematics import platform_command, sensor_wrench_to_bodies
from docksim_drake.model.scenario import initial_state, load_scenario
from docksim_drake.systems.fixed_frame import FixedFrame
from docksim_drake.systems.hunt_crossley_contact import CONTACT_FORCE
from docksim_drake.systems.measured_wrench_applier import MeasuredWrenchApplier
from docksim_drake.systems.platform_command import PlatformCommand
from docksim_drake.systems.rig_interlock import REASONS, RigInterlock, interlock_check
from docksim_drake.systems.stewart_platform import LEG_STATE
from docksim_drake.physics.vectors import pose_vector, rigid_transform

RNG = np.random.default_rng(20140301)
CHASER, TARGET = (0, 14), (7, 20)  # (position, velocity) starts in a two-free-body state.


def random_pose(scale=1.0):
    return RigidTransform(RollPitchYaw(RNG.uniform(-np.pi, np.pi, 3)), scale * RNG.normal(size=3))


def random_velocity():
    return SpatialVelocity(RNG.normal(size=3), RNG.normal(size=3))


def state_of(X_WC, X_WT, V_WC, V_WT):
    return np.concatenate((pose_vector(X_WC), pose_vector(X_WT), V_WC.get_coeffs(), V_WT.get_coeffs()))


def moved(X, V, dt):
    """X after moving with the constant spatial velocity V (in W) for dt."""
    w = V.rotational()
    angle = np.linalg.norm(w) * dt
    R = RotationMatrix(AngleAxis(angle, w / np.linalg.norm(w))) if angle != 0 else RotationMatrix()
    return RigidTransform(R @ X.rotation(), X.translation() + V.translational() * dt)


@pytest.mark.parametrize("trial", range(5))
def test_platform_command_realises_the_probe_pose_and_its_twist(trial):
    X_WC, X_WT = random_pose(), random_pose()
    V_WC, V_WT = random_velocity(), random_velocity()
    p_CP = RNG.normal(size=3)
    X_TD, X_LD, X_PlP = random_pose(0.3), random_pose(), random_pose(0.3)
    parameters = np.concatenate((p_CP, pose_vector(X_TD), pose_vector(X_LD), pose_vector(X_PlP)))

    def command(dt):
        x = state_of(moved(X_WC, V_WC, dt), moved(X_WT, V_WT, dt), V_WC, V_WT)
        return np.array(platform_command(parameters.tolist(), x.tolist(), CHASER, TARGET))

    c = command(0.0)
    X_DP = (X_WT @ X_TD).inverse() @ X_WC @ RigidTransform(p_CP)  # P parallel to C.
    X_LPl = X_LD @ X_DP @ X_PlP.inverse()
    assert rigid_transform(c[:7]).IsNearlyEqualTo(X_LPl, 1e-13)
    # The twist is the derivative of the pose (central difference).
    h = 1e-6
    X_plus, X_minus = rigid_transform(command(h)[:7]), rigid_transform(command(-h)[:7])
    v = (X_plus.translation() - X_minus.translation()) / (2 * h)
    dR = (X_plus.rotation().matrix() - X_minus.rotation().matrix()) / (2 * h) @ X_LPl.rotation().matrix().T
    np.testing.assert_allclose(c[PC["v"]], v, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(c[PC["w"]], [dR[2, 1], dR[0, 2], dR[1, 0]], rtol=1e-6, atol=1e-8)


def test_platform_command_system_reads_the_plant_state_and_its_parameters():
    X_WC, X_WT = random_pose(), random_pose()
    x = state_of(X_WC, X_WT, random_velocity(), random_velocity())
    parameters = np.concatenate(([1.977, 0.0, 0.0], pose_vector(RigidTransform([0.86, 0, 0])), pose_vector(random_pose()),
                                 pose_vector(random_pose(0.3))))  # fmt: skip
    system = PlatformCommand(parameters, CHASER, TARGET, 26)
    context = system.CreateDefaultContext()
    system.get_plant_state_input_port().FixValue(context, x)
    np.testing.assert_array_equal(
        system.get_platform_command_output_port().Eval(context), platform_command(parameters.tolist(), x.tolist(), CHASER, TARGET)
    )
    other = parameters.copy()
    other[0] = 2.1  # A longer probe, set in the Context.
    system.SetParams(context, other)
    np.testing.assert_array_equal(
        system.get_platform_command_output_port().Eval(context), platform_command(other.tolist(), x.tolist(), CHASER, TARGET)
    )


def test_sensor_wrench_is_minus_f_on_the_chaser_and_f_on_the_target_at_one_point():
    X_WC, X_WT, X_TS = random_pose(), random_pose(), random_pose(0.5)
    x = state_of(X_WC, X_WT, random_velocity(), random_velocity())
    # A pure force f at a point C (in W) acting on the drogue: its wrench about S, in S axes.
    p_WC, f_W = RNG.normal(size=3), RNG.normal(size=3) * 100
    X_WS = X_WT @ X_TS
    R_SW = X_WS.rotation().inverse()
    wrench_S = np.concatenate((R_SW @ np.cross(p_WC - X_WS.translation(), f_W), R_SW @ f_W))
    g = sensor_wrench_to_bodies(pose_vector(X_TS).tolist(), wrench_S.tolist(), x.tolist(), CHASER, TARGET)
    np.testing.assert_allclose(g[9:12], f_W, rtol=1e-12)
    np.testing.assert_allclose(g[6:9], np.cross(p_WC - X_WT.translation(), f_W), rtol=1e-10)
    np.testing.assert_allclose(g[3:6], -f_W, rtol=1e-12)
    np.testing.assert_allclose(g[0:3], np.cross(p_WC - X_WC.translation(), -f_W), rtol=1e-10)


def test_fixed_frame_is_at_rest_and_independent_of_time():
    X = random_pose()
    system = FixedFrame(pose_vector(X))
    context = system.CreateDefaultContext()
    out = system.get_frame_kinematics_output_port().Eval(context)
    np.testing.assert_array_equal(out[:7], pose_vector(X))
    np.testing.assert_array_equal(out[7:], np.zeros(6))
    assert not system.HasAnyDirectFeedthrough()
    other = random_pose()
    system.SetParams(context, pose_vector(other))
    np.testing.assert_array_equal(system.get_frame_kinematics_output_port().Eval(context)[:7], pose_vector(other))


def wrench_driven_pair(time_step: float):
    """The HIL diagram's spacecraft plant (at `time_step`; 0: continuous) driven through
    the MeasuredWrenchApplier by a constant wrench at S."""
    scenario = load_scenario(name="ThesisWorstCase")
    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(time_step=time_step))
    chaser, target = add_spacecraft_pair(plant, scenario)
    X_TS = RigidTransform(RollPitchYaw(0.1, -0.2, 0.3), [0.91, 0.02, -0.01])
    plant.AddFrame(FixedOffsetFrame("sensor", target.body_frame(), X_TS))
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
    plant.Finalize()
    layout = body_layout(plant)
    applier = builder.AddSystem(MeasuredWrenchApplier(pose_vector(X_TS), layout["chaser"], layout["target"], 14, 12))
    wrench = builder.AddSystem(ConstantVectorSource(np.array([3.0, -2.0, 5.0, 400.0, -900.0, 250.0])))
    builder.Connect(wrench.get_output_port(), applier.get_measured_wrench_input_port())
    builder.Connect(plant.get_state_output_port(), applier.get_plant_state_input_port())
    builder.Connect(applier.get_generalized_force_output_port(), plant.get_applied_generalized_force_input_port())
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    set_spacecraft(plant, plant_context, scenario, initial_state(scenario))
    simulator = Simulator(diagram, context)
    if time_step == 0.0:
        ApplySimulatorConfig(SimulatorConfig(integration_scheme="runge_kutta3", accuracy=1e-12, max_step_size=1e-3), simulator)
    states = [plant.GetPositionsAndVelocities(plant_context)]
    for k in range(1, 11):
        simulator.AdvanceTo(0.05 * k)
        states.append(plant.GetPositionsAndVelocities(plant_context))
    series = body_columns(np.array(states), layout)
    mass = {"chaser": scenario.chaser.mass, "target": scenario.target.mass}
    inertia = {"chaser": scenario.chaser.inertia, "target": scenario.target.inertia}
    P, H = momentum(series, mass, inertia)
    g = applier.get_generalized_force_output_port().Eval(applier.GetMyContextFromRoot(context))
    return series, P, H, g, plant.GetPositionsAndVelocities(plant_context)


def test_the_measured_wrench_is_equal_and_opposite_at_one_point():
    """Applied on the target at S and its negative on the chaser at the same point: the
    pair's momentum is conserved exactly; integrated continuously (accuracy 1e-12), to
    1e-9, while the wrench spins both bodies up."""
    series, P, H, g, x = wrench_driven_pair(0.0)
    assert np.abs(series["chaser_angular_velocity_W"][-1]).max() > 1.0  # Not vacuous.
    assert np.linalg.norm(P - P[0], axis=1).max() < 1e-9
    assert np.linalg.norm(H - H[0], axis=1).max() < 1e-9
    # And at one instant: zero net force, zero net moment about the W origin.
    p_C, p_T = x[4:7], x[11:14]
    np.testing.assert_allclose(g[3:6] + g[9:12], 0.0, atol=1e-12 * np.abs(g).max())
    moment = g[0:3] + np.cross(p_C, g[3:6]) + g[6:9] + np.cross(p_T, g[9:12])
    np.testing.assert_allclose(moment, 0.0, atol=1e-12 * np.abs(g).max())


def test_the_discrete_plant_conserves_linear_momentum_and_angular_momentum_to_its_order():
    """At the HIL's loop period the discrete plant keeps the linear momentum to 1e-9;
    its angular momentum drifts by its own O(Δt) discretisation of the moving lever arms
    (measured: a tenth of the period, a tenth of the drift), not by the wrench."""
    drifts = []
    for time_step in (1e-4, 1e-5):
        _, P, H, _, _ = wrench_driven_pair(time_step)
        assert np.linalg.norm(P - P[0], axis=1).max() < 1e-9
        drifts.append(np.linalg.norm(H - H[0], axis=1).max())
    assert drifts[1] == pytest.approx(drifts[0] / 10.0, rel=0.05)


def contact_force_vector(F_W):
    out = np.zeros(CONTACT_FORCE.size)
    out[CONTACT_FORCE["F_W"]] = F_W
    return out


# INTERLOCK_PARAMETERS: the force limit and the four flag checks on; the stale-sensor,
# following-error and unexpected-force checks off here (tests/test_hil_systems.py has them).
LIMITS = [4500.0, 1.0, 1.0, 1.0, 1.0, math.inf, math.inf, math.inf, math.inf, 5e-3]


@pytest.mark.parametrize(
    "force, flags, saturated, finite, reason",
    [
        ([100.0, 0, 0], [0, 0, 0, 0], 0.0, True, "none"),
        ([3000.0, 3500.0, 0], [0, 0, 0, 0], 0.0, True, "contact_force"),
        ([0.0, 0, 0], [1, 0, 0, 0], 0.0, True, "leg_stroke"),
        ([0.0, 0, 0], [0, 1, 0, 0], 0.0, True, "leg_velocity"),
        ([0.0, 0, 0], [0, 0, 1, 0], 0.0, True, "none"),  # The acceleration flag is no interlock.
        ([0.0, 0, 0], [0, 0, 0, 0], 1.0, True, "sensor_saturation"),
        ([0.0, 0, 0], [0, 0, 0, 1], 0.0, True, "fk_not_converged"),
        ([0.0, 0, 0], [0, 0, 0, 0], 0.0, False, "non_finite"),
    ],
)
def test_interlock_check_names_the_first_limit_crossed(force, flags, saturated, finite, reason):
    code, value, limit = interlock_check(LIMITS, contact_force_vector(force).tolist(), flags + [0.0], saturated, [0.0] * 6, None, finite)
    assert REASONS[code] == reason
    if reason == "contact_force":
        assert value == pytest.approx(math.hypot(*force)) and limit == 4500.0


def test_interlock_stops_the_simulator_and_honours_disabled_checks():
    system = RigInterlock(LIMITS, leg_state_size=LEG_STATE.size, flags_slice=LEG_STATE["limit_flags"], state_size=26)
    context = system.CreateDefaultContext()
    system.GetInputPort("contact_force").FixValue(context, contact_force_vector([100.0, 0, 0]))
    system.GetInputPort("leg_state").FixValue(context, np.zeros(LEG_STATE.size))
    system.GetInputPort("sensor_saturated").FixValue(context, [0.0])
    system.GetInputPort("plant_state").FixValue(context, np.zeros(26))
    system.GetInputPort("measured_wrench_S").FixValue(context, np.zeros(6))
    assert system.status(context) == ("none", 0.0, 0.0)
    simulator = Simulator(system, context)
    assert simulator.AdvanceTo(0.01).reason() == SimulatorStatus.ReturnReason.kReachedBoundaryTime
    system.GetInputPort("plant_state").FixValue(context, np.full(26, math.nan))
    assert system.status(context)[0] == "non_finite"
    assert simulator.AdvanceTo(0.02).reason() == SimulatorStatus.ReturnReason.kReachedTerminationCondition
    # The stroke check off (a parameter in the Context): a leg at its stroke does not trip.
    system.GetInputPort("plant_state").FixValue(context, np.zeros(26))
    legs = np.zeros(LEG_STATE.size)
    legs[LEG_STATE["limit_flags"].start] = 1.0
    system.GetInputPort("leg_state").FixValue(context, legs)
    assert system.status(context)[0] == "leg_stroke"
    system.SetParams(context, [4500.0, 0.0] + LIMITS[2:])
    assert system.status(context)[0] == "none"
