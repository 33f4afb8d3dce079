"""Calc-level tests of the StewartPlatform LeafSystem: CreateDefaultContext → FixValue →
one discrete update at a time (or a Simulator) → Eval."""

import math

import numpy as np
import pytest
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.math import SpatialVelocity
from pydrake.systems.analysis import Simulator

from docksim_drake.physics import stewart as st
from docksim_drake.systems.stewart_platform import (
    LEG_STATE,
    StewartLimitFlags,
    StewartParameters,
    StewartParametersVector,
    StewartPlatform,
)
from docksim_drake.physics.vectors import pose_vector, rigid_transform

GEOMETRY = st.StewartGeometry()
PERIOD = 1e-4
# The hexapod base turned and moved in the lab, so that no frame change is the identity.
X_LH = RigidTransform(RollPitchYaw(0.02, -0.01, 0.7), [1.5, -0.4, 0.2])
R_LH = X_LH.rotation().matrix()
EXACT = StewartParameters(encoder_resolution=0.0, velocity_limit=math.inf, acceleration_limit=math.inf)


def lab_pose(X_HPl: RigidTransform) -> np.ndarray:
    return pose_vector(X_LH @ X_HPl)


def lab_velocity(V_HPl) -> np.ndarray:
    V_HPl = np.asarray(V_HPl, dtype=float)
    return np.concatenate((R_LH @ V_HPl[:3], R_LH @ V_HPl[3:]))


def make(ideal=False, parameters=EXACT):
    system = StewartPlatform(GEOMETRY, PERIOD, X_LH, ideal=ideal, parameters=parameters)
    context = system.CreateDefaultContext()
    return system, context


def command(system, context, X_HPl, V_HPl=(0.0,) * 6):
    system.get_platform_command_input_port().FixValue(context, np.concatenate((lab_pose(X_HPl), lab_velocity(V_HPl))))


def step(system, context, n=1):
    for _ in range(n):
        context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))


def state(system, context, group) -> np.ndarray:
    """A state group (`StewartStateGroups`), or a named part of one."""
    g = system.state_groups
    if group in g._fields:
        return context.get_discrete_state(getattr(g, group)).get_value().copy()
    if group in ("platform_pose", "platform_velocity"):
        kinematics = context.get_discrete_state(g.kinematics).get_value()
        return (kinematics[:7] if group == "platform_pose" else kinematics[7:]).copy()
    return np.atleast_1d(context.get_discrete_state(g.legs).get_value()[LEG_STATE[group]]).copy()


def legs(system, context) -> tuple[np.ndarray, np.ndarray]:
    """The servo state: true leg lengths (before the encoders) and rates."""
    return state(system, context, "true_leg_lengths"), state(system, context, "leg_velocities")


def out(system, context, name) -> np.ndarray:
    return np.array(system.GetOutputPort(name).Eval(context))


def step_command(dz=1e-3):
    return RigidTransform(RotationMatrix.MakeZRotation(2e-3), [0.0, 0.0, GEOMETRY.neutral_height + dz])


# -- Ports and structure ------------------------------------------------------------------------

OUTPUTS = {
    "platform_kinematics": 13,
    "leg_state": LEG_STATE.size,
    "platform_pose": 7,
    "platform_velocity": 6,
    "leg_lengths": 6,
    "leg_velocities": 6,
    "leg_length_commands": 6,
    "fk_iterations": 1,
    "limit_flags": 4,
}


@pytest.mark.parametrize("ideal", [False, True])
def test_ports_and_direct_feedthrough(ideal):
    system, _ = make(ideal)
    assert [system.get_input_port(i).get_name() for i in range(system.num_input_ports())] == ["platform_command"]
    n = system.num_output_ports()
    assert {system.get_output_port(i).get_name(): system.get_output_port(i).size() for i in range(n)} == OUTPUTS
    feedthrough = {name: system.HasDirectFeedthrough(0, system.GetOutputPort(name).get_index()) for name in OUTPUTS}
    if ideal:  # Everything follows the command at once.
        assert feedthrough == {name: True for name in OUTPUTS}
    else:  # Only the IK of the command passes through; the hexapod breaks algebraic loops.
        assert feedthrough == {name: name == "leg_length_commands" for name in OUTPUTS}


def test_default_context_is_at_home_at_rest():
    system, context = make(parameters=StewartParameters())
    np.testing.assert_allclose(out(system, context, "platform_pose"), lab_pose(GEOMETRY.home_pose), atol=1e-15)
    np.testing.assert_array_equal(out(system, context, "platform_velocity"), np.zeros(6))
    np.testing.assert_allclose(
        out(system, context, "leg_lengths"), GEOMETRY.neutral_leg_length, atol=0.5e-6
    )  # The default 1 µm encoders.
    np.testing.assert_array_equal(out(system, context, "limit_flags"), np.zeros(4))
    assert system.GetParams(context) == StewartParameters()


# -- Servo step response ---------------------------------------------------------------------


def analytic_step(t, zeta, w):
    """Unit step response (position, rate) of l̈ = ω²(1 − l) − 2ζω l̇ from rest, ζ < 1."""
    wd = w * math.sqrt(1 - zeta * zeta)
    e = np.exp(-zeta * w * t)
    return 1 - e * (np.cos(wd * t) + zeta * w / wd * np.sin(wd * t)), e * w * w / wd * np.sin(wd * t)


@pytest.mark.parametrize("f_n, zeta", [(100.0, 0.7), (40.0, 0.2)])
def test_servo_step_response_is_the_analytic_second_order_response(f_n, zeta):
    system, context = make(parameters=StewartParameters(
        servo_frequency=f_n, damping_ratio=zeta, encoder_resolution=0.0,
        velocity_limit=math.inf, acceleration_limit=math.inf))  # fmt: skip
    X_cmd = step_command()
    command(system, context, X_cmd)
    l0 = GEOMETRY.neutral_leg_length
    l_cmd = st.inverse_kinematics(GEOMETRY, X_cmd)[1]
    np.testing.assert_allclose(out(system, context, "leg_length_commands"), l_cmd, rtol=1e-15)
    delta = l_cmd - l0
    n = 600
    lengths, rates = [legs(system, context)[0]], [legs(system, context)[1]]
    for _ in range(n):
        step(system, context)
        lengths.append(legs(system, context)[0])
        rates.append(legs(system, context)[1])
    lengths, rates = np.array(lengths), np.array(rates)
    w = 2 * math.pi * f_n
    t = PERIOD * np.arange(n + 1)
    y, y_dot = analytic_step(t, zeta, w)
    # The samples themselves: the discretisation is exact.
    np.testing.assert_allclose(lengths, l0 + np.outer(y, delta), rtol=0, atol=1e-12)
    np.testing.assert_allclose(rates, np.outer(y_dot, delta), rtol=0, atol=1e-10 * w * abs(delta).max())
    # Rise time (0 → 100 %) and overshoot of leg 0 against the textbook formulas.
    response = (lengths[:, 0] - l0) / delta[0]
    wd = w * math.sqrt(1 - zeta**2)
    k = int(np.argmax(response >= 1.0))
    rise = t[k - 1] + (1.0 - response[k - 1]) / (response[k] - response[k - 1]) * PERIOD
    assert rise == pytest.approx((math.pi - math.acos(zeta)) / wd, abs=PERIOD * 0.01)
    overshoot = response.max() - 1.0
    assert overshoot == pytest.approx(math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)), rel=2e-3)
    assert t[np.argmax(response)] == pytest.approx(math.pi / wd, abs=PERIOD)


def test_simulator_steps_match_single_updates():
    system, context = make()
    command(system, context, step_command())
    step(system, context, 50)
    expected = np.concatenate([state(system, context, name) for name in system.state_groups._fields])
    simulator = Simulator(system)
    sim_context = simulator.get_mutable_context()
    command(system, sim_context, step_command())
    simulator.AdvanceTo(50 * PERIOD)  # Updates at t = 0, T, ..., 49 T.
    got = np.concatenate([state(system, sim_context, name) for name in system.state_groups._fields])
    np.testing.assert_array_equal(got, expected)


def test_changed_parameters_take_effect_without_a_rebuild():
    system, context = make()
    command(system, context, step_command())
    step(system, context, 20)
    slow = legs(system, context)[0]
    fast_parameters = StewartParameters(servo_frequency=300.0, encoder_resolution=0.0,
                                        velocity_limit=math.inf, acceleration_limit=math.inf)  # fmt: skip
    context = system.CreateDefaultContext()
    system.SetParams(context, fast_parameters)
    assert system.GetParams(context) == fast_parameters
    command(system, context, step_command())
    step(system, context, 20)
    fast = legs(system, context)[0]
    delta = st.inverse_kinematics(GEOMETRY, step_command())[1] - GEOMETRY.neutral_leg_length
    y_fast, _ = analytic_step(20 * PERIOD, 0.7, 2 * math.pi * 300.0)
    y_slow, _ = analytic_step(20 * PERIOD, 0.7, 2 * math.pi * 100.0)
    np.testing.assert_allclose(fast - GEOMETRY.neutral_leg_length, y_fast * delta, atol=1e-12)
    np.testing.assert_allclose(slow - GEOMETRY.neutral_leg_length, y_slow * delta, atol=1e-12)
    # The vector layout is the named one.
    p = StewartParametersVector(context.get_numeric_parameter(0).get_value())
    assert p.servo_frequency == 300.0 and p.stroke == 0.15


@pytest.mark.parametrize(
    "field, value",
    [("servo_frequency", 0.0), ("damping_ratio", -0.5), ("velocity_limit", 0.0), ("stroke", math.inf),
     ("encoder_resolution", -1e-6), ("fk_tolerance", 0.0), ("fk_max_iterations", 0), ("fk_max_iterations", 2.5)],
)  # fmt: skip
def test_invalid_parameters_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        StewartParameters(**{field: value})


# -- Limits and encoders --------------------------------------------------------------------------


def run_legs(system, context, n):
    lengths, rates, flags = [], [], []
    for _ in range(n):
        step(system, context)
        lengths.append(legs(system, context)[0])
        rates.append(legs(system, context)[1])
        flags.append(out(system, context, "limit_flags"))
    return np.array(lengths), np.array(rates), np.array(flags)


def test_velocity_limit_is_honoured():
    v_max = 0.05
    system, context = make(parameters=StewartParameters(
        velocity_limit=v_max, acceleration_limit=math.inf, encoder_resolution=0.0))  # fmt: skip
    X_cmd = RigidTransform([0.0, 0.0, GEOMETRY.neutral_height + 0.01])
    command(system, context, X_cmd)
    lengths, rates, flags = run_legs(system, context, 3000)
    assert np.abs(rates).max() == pytest.approx(v_max, rel=1e-15)
    assert np.all(np.abs(rates) <= v_max)
    limited = np.any(np.abs(rates) >= v_max, axis=1)
    assert limited.sum() > 1000  # The ≈ 9.4 mm leg move takes ≈ 0.19 s at 0.05 m/s.
    np.testing.assert_array_equal(flags[:, StewartLimitFlags(np.arange(4)).velocity] == 1.0, limited)
    # A leg at the limit moves at exactly the limit: l advances by v_max T.
    k = int(np.argmax(limited[1:])) + 2
    np.testing.assert_allclose(np.diff(lengths[k : k + 10], axis=0), v_max * PERIOD, rtol=1e-9)
    # It still gets there.
    np.testing.assert_allclose(lengths[-1], st.inverse_kinematics(GEOMETRY, X_cmd)[1], atol=1e-9)
    assert np.all(flags[-1] == 0.0)


def test_acceleration_limit_is_honoured():
    a_max = 2.0
    system, context = make(parameters=StewartParameters(
        velocity_limit=math.inf, acceleration_limit=a_max, encoder_resolution=0.0))  # fmt: skip
    command(system, context, RigidTransform([0.01, 0.0, GEOMETRY.neutral_height + 0.01]))
    lengths, rates, flags = run_legs(system, context, 2000)
    dv = np.diff(np.vstack((np.zeros(6), rates)), axis=0)
    assert np.all(np.abs(dv) <= a_max * PERIOD * (1 + 1e-12))
    assert np.abs(dv).max() == pytest.approx(a_max * PERIOD, rel=1e-12)
    limited = np.any(np.abs(dv) >= a_max * PERIOD * (1 - 1e-12), axis=1)
    np.testing.assert_array_equal(flags[:, 2] == 1.0, limited)
    # Clipped legs move at constant acceleration over the step: the trapezoid of the rates.
    k = 0  # The first step is clipped (the step command asks for ≈ ω² Δ ≈ 4e3 m/s²).
    assert limited[k]
    np.testing.assert_allclose(lengths[0] - GEOMETRY.neutral_leg_length, 0.5 * PERIOD * rates[0], atol=1e-15)


def test_a_leg_at_its_stroke_stops_there():
    system, context = make(parameters=StewartParameters(encoder_resolution=0.0, velocity_limit=math.inf,
                                                         acceleration_limit=math.inf))  # fmt: skip
    hi = GEOMETRY.neutral_leg_length + 0.15
    # 0.25 m up: every leg is asked for more than its stroke.
    X_cmd = RigidTransform([0.0, 0.0, GEOMETRY.neutral_height + 0.25])
    assert np.all(st.inverse_kinematics(GEOMETRY, X_cmd)[1] > hi)
    command(system, context, X_cmd)
    lengths, rates, flags = run_legs(system, context, 400)
    assert np.all(lengths <= hi)
    at_stop = lengths == hi
    assert at_stop[-1].all()
    assert np.all(rates[at_stop] == 0.0)  # Stopped, not bouncing.
    first = int(np.argmax(at_stop.any(axis=1)))
    assert np.all(flags[first:, 0] == 1.0) and np.all(flags[:first, 0] == 0.0)
    # The platform pose is the forward kinematics of the legs at their stops.
    X_HPl = X_LH.inverse() @ rigid_transform(out(system, context, "platform_pose"))
    np.testing.assert_allclose(st.inverse_kinematics(GEOMETRY, X_HPl)[1], hi, atol=1e-9)
    assert out(system, context, "limit_flags")[3] == 0.0  # FK still converged.


def test_encoder_quantisation_is_exact_and_feeds_the_forward_kinematics():
    resolution = 1e-5
    system, context = make(parameters=StewartParameters(encoder_resolution=resolution, fk_tolerance=1e-12))
    command(system, context, step_command(dz=3.3e-3))
    step(system, context, 37)
    true_lengths = legs(system, context)[0]
    read = out(system, context, "leg_lengths")
    np.testing.assert_array_equal(read, resolution * np.floor(true_lengths / resolution + 0.5))
    assert np.all(np.abs(read - true_lengths) <= resolution / 2)
    assert np.all(np.abs(read / resolution - np.round(read / resolution)) < 1e-9)
    assert np.abs(read - true_lengths).max() > 1e-7  # The test is not vacuous.
    # The achieved pose is the FK of what the encoders read, not of the true legs.
    X_HPl = X_LH.inverse() @ rigid_transform(out(system, context, "platform_pose"))
    np.testing.assert_allclose(st.inverse_kinematics(GEOMETRY, X_HPl)[1], read, atol=1e-11)


# -- Forward kinematics in the loop ---------------------------------------------------------------


@pytest.mark.parametrize("resolution", [1e-6, 0.0])  # The default 1 µm encoders, and exact ones.
def test_forward_kinematics_along_a_smooth_commanded_path(resolution):
    # The thesis's speeds at the loop rate: 0.1 m/s and 5°/s, from a moving start.
    system, context = make(parameters=StewartParameters(encoder_resolution=resolution))
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    direction = np.array([0.6, -0.5, 0.6]) / np.linalg.norm([0.6, -0.5, 0.6])
    w, v = math.radians(5.0) * axis, 0.1 * direction
    p0 = np.array([0.0, 0.0, GEOMETRY.neutral_height]) - 0.05 * direction

    def X(t):
        return RigidTransform(RotationMatrix(AngleAxis(math.radians(5.0) * t, axis)), p0 + v * t)

    system.SetInitialState(context, X_LH @ X(0.0), SpatialVelocity(R_LH @ w, R_LH @ v))
    iterations, poses, velocities = [], [], []
    for k in range(1000):
        command(system, context, X(k * PERIOD), np.concatenate((w, v)))
        step(system, context)
        iterations.append(out(system, context, "fk_iterations")[0])
        assert out(system, context, "limit_flags")[3] == 0.0
        poses.append(out(system, context, "platform_pose"))
        velocities.append(out(system, context, "platform_velocity"))
    assert 1 <= max(iterations) <= 3
    # Servo lag, for the record: a ramp lags by 2ζ v/ω_n (≈ 0.22 mm at 0.1 m/s, 100 Hz, 0.7).
    p_HPl = X_LH.inverse().multiply(rigid_transform(poses[-1]).translation())
    lag = np.linalg.norm(p_HPl - X(999 * PERIOD).translation())
    assert lag == pytest.approx(2 * 0.7 * 0.1 / (2 * math.pi * 100.0), rel=0.1)
    if resolution > 0.0:
        return  # The encoders' 1 µm steps make a 0.2 ms finite difference meaningless.
    # platform_velocity is V_LPl in L: the central difference of the achieved poses.
    for k in range(500, 510):
        X_prev, X_next = rigid_transform(poses[k - 1]), rigid_transform(poses[k + 1])
        v_fd = (X_next.translation() - X_prev.translation()) / (2 * PERIOD)
        aa = (X_next.rotation() @ X_prev.rotation().inverse()).ToAngleAxis()
        w_fd = aa.angle() * aa.axis() / (2 * PERIOD)
        # The command's steps at every sample kink the legs' acceleration (by ω² Δl_cmd):
        # the difference is good to ≈ T ω² |l̇| T / 4 ≈ 1e-4 m/s, a frame mix-up is ≈ 0.05.
        np.testing.assert_allclose(velocities[k][3:], v_fd, atol=1e-4)
        np.testing.assert_allclose(velocities[k][:3], w_fd, atol=1e-4)
    # Exactly: V_LPl = R_LH J⁻¹ l̇ at the achieved pose.
    X_HPl = X_LH.inverse() @ rigid_transform(out(system, context, "platform_pose"))
    V_HPl = np.linalg.solve(st.jacobian(GEOMETRY, X_HPl), legs(system, context)[1])
    np.testing.assert_allclose(out(system, context, "platform_velocity"), lab_velocity(V_HPl), atol=1e-12)


def test_set_initial_state_starts_with_no_transient():
    system, context = make()
    X0 = RigidTransform(RollPitchYaw(0.05, -0.03, 0.1), [0.04, -0.02, 0.83])
    V0 = np.array([0.02, -0.03, 0.05, 0.1, -0.05, 0.02])  # [w; v] in H.
    system.SetInitialState(context, X_LH @ X0, lab_velocity(V0))
    lengths, rates = legs(system, context)
    np.testing.assert_allclose(lengths, st.inverse_kinematics(GEOMETRY, X0)[1], rtol=1e-15)
    np.testing.assert_allclose(rates, st.jacobian(GEOMETRY, X0) @ V0, atol=1e-15)
    np.testing.assert_allclose(out(system, context, "platform_pose"), lab_pose(X0), atol=1e-15)
    np.testing.assert_allclose(out(system, context, "platform_velocity"), lab_velocity(V0), atol=1e-14)
    assert np.all(out(system, context, "limit_flags") == 0.0)
    # At rest on a held command, nothing moves.
    system.SetInitialState(context, X_LH @ X0)
    command(system, context, X0)
    before = out(system, context, "platform_pose")
    step(system, context, 100)
    np.testing.assert_allclose(legs(system, context)[0], st.inverse_kinematics(GEOMETRY, X0)[1],
                               atol=1e-15)  # fmt: skip
    np.testing.assert_allclose(out(system, context, "platform_pose"), before, atol=1e-12)
    np.testing.assert_allclose(out(system, context, "platform_velocity"), 0.0, atol=1e-12)
    assert out(system, context, "fk_iterations")[0] == 0.0


def test_set_initial_state_flags_a_start_beyond_the_stroke():
    system, context = make()
    system.SetInitialState(context, X_LH @ RigidTransform([0.0, 0.0, GEOMETRY.neutral_height + 0.2]))
    assert out(system, context, "limit_flags")[0] == 1.0


def test_a_fresh_context_has_no_memory_of_a_run():
    system, context = make()
    command(system, context, step_command())
    step(system, context, 30)
    fresh = system.CreateDefaultContext()
    np.testing.assert_allclose(out(system, fresh, "platform_pose"), lab_pose(GEOMETRY.home_pose), atol=1e-15)
    np.testing.assert_array_equal(legs(system, fresh)[1], np.zeros(6))


# -- Ideal mode ---------------------------------------------------------------------------------


def test_ideal_mode_reproduces_the_command_with_no_lag():
    system, context = make(ideal=True, parameters=StewartParameters())
    for X_HPl, V_HPl in (
        (RigidTransform(RollPitchYaw(0.05, -0.03, 0.1), [0.04, -0.02, 0.83]), [0.02, -0.03, 0.05, 0.1, -0.05, 0.02]),
        (RigidTransform(RollPitchYaw(-0.1, 0.02, 0.0), [-0.05, 0.03, 0.78]), [0.0, 0.01, 0.0, -0.02, 0.0, 0.03]),
    ):
        command(system, context, X_HPl, V_HPl)  # No update in between: the outputs follow at once.
        np.testing.assert_array_equal(out(system, context, "platform_pose"), lab_pose(X_HPl))
        np.testing.assert_array_equal(out(system, context, "platform_velocity"), lab_velocity(V_HPl))
        lengths = st.inverse_kinematics(GEOMETRY, X_HPl)[1]
        np.testing.assert_allclose(out(system, context, "leg_lengths"), lengths, rtol=1e-15)  # No encoders.
        np.testing.assert_allclose(out(system, context, "leg_length_commands"), lengths, rtol=1e-15)
        np.testing.assert_allclose(
            out(system, context, "leg_velocities"), st.jacobian(GEOMETRY, X_HPl) @ V_HPl, atol=1e-15
        )
        assert out(system, context, "fk_iterations")[0] == 0.0
    # No state at all: nothing happens per step unless an output is read.
    assert context.num_discrete_state_groups() == 0 and system.state_groups.kinematics is None


def test_ideal_mode_still_flags_the_limits():
    system, context = make(ideal=True, parameters=StewartParameters(velocity_limit=0.2, acceleration_limit=20.0))
    command(system, context, GEOMETRY.home_pose)
    assert np.all(out(system, context, "limit_flags") == 0.0)
    # Beyond the stroke: flagged, and followed anyway (an ideal rig has no stops).
    X_high = RigidTransform([0.0, 0.0, GEOMETRY.neutral_height + 0.2])
    command(system, context, X_high)
    assert list(out(system, context, "limit_flags")) == [1.0, 0.0, 0.0, 0.0]
    np.testing.assert_array_equal(out(system, context, "platform_pose"), lab_pose(X_high))
    # Faster than the legs may go (an ideal rig has no rate memory: no acceleration flag).
    command(system, context, GEOMETRY.home_pose, [0.0, 0.0, 0.0, 0.0, 0.0, 0.3])
    assert list(out(system, context, "limit_flags")) == [0.0, 1.0, 0.0, 0.0]


@pytest.mark.parametrize(
    "path, value",
    [
        ("rig.hexapod.servo.natural_frequency_hz", 0.0),
        ("rig.hexapod.servo.damping_ratio", -0.1),
        ("rig.hexapod.velocity_limit", 0.0),
        ("rig.hexapod.acceleration_limit", -1.0),
        ("rig.hexapod.encoder_resolution", -1e-6),
        ("rig.hexapod.fk_tolerance", 0.0),
        ("rig.hexapod.fk_max_iterations", 0),
    ],
)
def test_a_bad_hexapod_parameter_is_named_by_its_scenario_field(path, value):
    """StewartParameterError names the parameter (its `field`), and the scenario's check
    maps it to its own field without reading the message."""
    from docksim_drake.core.typed_yaml import ScenarioError
    from docksim_drake.model.hil_scenario import load_hil_scenario

    with pytest.raises(ScenarioError) as e:
        load_hil_scenario(name="DefaultThesis", overrides=[(path, value)])
    assert str(e.value).startswith(f"{path}: must be "), str(e.value)
