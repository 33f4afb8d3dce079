"""Calc-level tests of the HIL rig's safety and compensation systems (docs/hil_rig.md):
RigInterlock, SensorLink, the stuck leg of StewartPlatform, ContactPointEstimator and
its geometry, PassivityController and `passivity_step`, the prediction of
PlatformCommand and its leads, and the lateness of a paced run."""

import math

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw

from docksim_drake.physics import stewart as st
from docksim_drake.physics.compensation import extrapolate, passivity_step, prediction_leads
from docksim_drake.physics.contact_point import ESTIMATED_CONTACT, estimate_contact_point, line_of_action
from docksim_drake.physics.geometry import ZONE_NAMES, DrogueProfile, detect
from docksim_drake.run.pacing import LatenessMonitor, timing_summary
from docksim_drake.systems.contact_point_estimator import ContactPointEstimator, estimate_rows, estimator_parameters
from docksim_drake.systems.hunt_crossley_contact import CONTACT_FORCE
from docksim_drake.systems.passivity_controller import PASSIVITY_STATE, PassivityController
from docksim_drake.systems.rig_interlock import INTERLOCK_PARAMETERS, REASON_CODE, RigInterlock, interlock_check
from docksim_drake.systems.sensor_link import BIAS_STEP, DROPOUT, LATENCY_SPIKE, NAN_SAMPLE, SensorLink, fault_vector, sample_time
from docksim_drake.systems.stewart_platform import LEG_STATE, StewartParameters, StewartPlatform
from docksim_drake.physics.vectors import pose_vector, rigid_transform

T = 1e-4
PROFILE = DrogueProfile(0.035, 0.030, 0.195, 0.133, 0.86)


# ---------------------------------------------------------------------------
# RigInterlock.

LIMITS = dict(
    contact_force_limit=4500.0, leg_stroke=1.0, leg_velocity=1.0, sensor_saturation=1.0, fk_not_converged=1.0,
    stale_sensor_age=1e-3, following_error_limit=2e-3, unexpected_force=50.0, unexpected_torque=20.0, clearance=5e-3,
)


def parameters(**changes):
    values = {**LIMITS, **changes}
    return [values[name] for name in INTERLOCK_PARAMETERS.names()]


def contact_force(force=(0.0, 0.0, 0.0), penetration=-0.02):
    f = np.zeros(CONTACT_FORCE.size)
    f[CONTACT_FORCE["F_W"]] = force
    f[CONTACT_FORCE["penetration"]] = penetration
    return f


def check(force=(0.0, 0.0, 0.0), penetration=-0.02, legs=(0.0, 0.0, 0.0, 0.0, 0.0), saturated=0.0, wrench=(0.0,) * 6, age=0.0, finite=True, **limits):
    code, value, limit = interlock_check(parameters(**limits), contact_force(force, penetration).tolist(), list(legs), saturated, list(wrench), age, finite)
    return [name for name, c in REASON_CODE.items() if c == code][0], value, limit


def test_interlock_holds_while_every_limit_holds():
    assert check(force=(3000.0, 2000.0, 0.0), penetration=2e-4, legs=(0, 0, 1, 0, 1e-3), wrench=(5, 5, 5, 3000, 2000, 0), age=5e-4) == ("none", 0.0, 0.0)


@pytest.mark.parametrize(
    "kwargs, reason, value, limit",
    [
        (dict(finite=False, force=(1e4, 0, 0)), "non_finite", 1.0, 1.0),  # Checked first.
        (dict(force=(3000.0, 4000.0, 0.0), penetration=3e-4), "contact_force", 5000.0, 4500.0),
        (dict(legs=(1, 1, 0, 0, 0)), "leg_stroke", 1.0, 1.0),
        (dict(legs=(0, 1, 0, 0, 0)), "leg_velocity", 1.0, 1.0),
        (dict(saturated=1.0), "sensor_saturation", 1.0, 1.0),
        (dict(legs=(0, 0, 0, 1, 0)), "fk_not_converged", 1.0, 1.0),
        (dict(age=1.5e-3), "stale_sensor", 1.5e-3, 1e-3),
        (dict(legs=(0, 0, 0, 0, 2.5e-3)), "following_error", 2.5e-3, 2e-3),
        (dict(wrench=(0, 0, 0, 60.0, 80.0, 0.0)), "unexpected_force", 100.0, 50.0),
        (dict(wrench=(30.0, 0, 0, 0, 0, 0)), "unexpected_force", 30.0, 20.0),
    ],
)
def test_interlock_trips_on_each_limit(kwargs, reason, value, limit):
    got = check(**kwargs)
    assert got[0] == reason and got[1] == pytest.approx(value) and got[2] == pytest.approx(limit)


def test_unexpected_force_is_armed_only_while_the_probe_is_clear_of_the_drogue():
    load = (0.0, 0.0, 0.0, 300.0, 0.0, 0.0)
    assert check(wrench=load, penetration=-0.006)[0] == "unexpected_force"  # 6 mm clear.
    assert check(wrench=load, penetration=-0.004)[0] == "none"  # Within 5 mm of the wall: a contact may be near.
    assert check(wrench=load, penetration=1e-4)[0] == "none"  # In contact.


def test_disabled_checks_do_not_trip():
    assert check(legs=(1, 1, 0, 1, 0), saturated=1.0, leg_stroke=0.0, leg_velocity=0.0, sensor_saturation=0.0, fk_not_converged=0.0)[0] == "none"
    assert check(age=1.0, stale_sensor_age=math.inf, legs=(0, 0, 0, 0, 1.0), following_error_limit=math.inf)[0] == "none"


def test_interlock_system_reads_its_ports_and_stops_the_simulation():
    system = RigInterlock(parameters(), leg_state_size=LEG_STATE.size, flags_slice=LEG_STATE["limit_flags"], state_size=4, with_link=True)
    context = system.CreateDefaultContext()
    legs = np.zeros(LEG_STATE.size)
    system.GetInputPort("contact_force").FixValue(context, contact_force())
    system.GetInputPort("leg_state").FixValue(context, legs)
    system.GetInputPort("sensor_saturated").FixValue(context, [0.0])
    system.GetInputPort("plant_state").FixValue(context, np.zeros(4))
    system.GetInputPort("measured_wrench_S").FixValue(context, np.zeros(6))
    system.GetInputPort("sensor_sample_age").FixValue(context, [2e-4])
    assert system.status(context) == ("none", 0.0, 0.0)
    legs[LEG_STATE["following_error"]] = 3e-3
    system.GetInputPort("leg_state").FixValue(context, legs)
    assert system.status(context) == ("following_error", 3e-3, 2e-3)
    system.GetInputPort("sensor_sample_age").FixValue(context, [math.nan])
    assert system.status(context)[0] == "non_finite"


# ---------------------------------------------------------------------------
# SensorLink.


def link_run(faults, readings, *, sensor_period=None, latency=0, history=1):
    """Steps a SensorLink through `readings` (one per loop sample): [(wrench, age)]."""
    link = SensorLink(T, sensor_period=sensor_period, latency_samples=latency, num_faults=len(faults), history=history)
    context = link.CreateDefaultContext()
    link.SetParams(context, fault_vector(faults))
    link.SetInitialState(context, readings[0])
    out = []
    for k, reading in enumerate(readings):
        context.SetTime(k * T)
        link.get_reading_input_port().FixValue(context, reading)
        out.append((np.array(link.get_measured_wrench_output_port().Eval(context)), link.get_sample_age_output_port().Eval(context)[0]))
        context.SetDiscreteState(link.EvalUniquePeriodicDiscreteUpdate(context))
    return out


READINGS = [np.arange(6.0) + 10.0 * k for k in range(12)]


def test_sensor_link_passes_readings_on_with_their_age():
    for k, (wrench, age) in enumerate(link_run([], READINGS, latency=2)):
        np.testing.assert_array_equal(wrench, READINGS[k])
        assert age == pytest.approx(2 * T)  # The measurement latency: two loop samples.
    # A 7 kHz sensor: its last own sample before the loop sample.
    assert sample_time(7 * T, T, 1.0 / 7000.0, 0) == pytest.approx(4 / 7000.0)
    assert sample_time(1.0 / 1000.0, T, 1.0 / 7000.0, 0) == pytest.approx(6 / 7000.0)  # Coincident: the one before.


def test_sensor_dropout_holds_the_last_sample_and_its_age_grows():
    out = link_run([(DROPOUT, 4, 8, [])], READINGS)
    for k in range(4, 8):
        np.testing.assert_array_equal(out[k][0], READINGS[3])
        assert out[k][1] == pytest.approx((k - 3) * T)
    np.testing.assert_array_equal(out[8][0], READINGS[8])
    assert out[8][1] == pytest.approx(0.0)


def test_nan_sample_is_one_sample():
    out = link_run([(NAN_SAMPLE, 5, 6, [])], READINGS)
    assert np.all(np.isnan(out[5][0])) and np.all(np.isfinite([w for k, (w, _) in enumerate(out) if k != 5]))


def test_bias_step_adds_its_wrench_over_its_window():
    bias = [0.0, 0.0, 0.0, 100.0, -50.0, 0.0]
    out = link_run([(BIAS_STEP, 3, 7, bias)], READINGS)
    for k, (wrench, _) in enumerate(out):
        np.testing.assert_allclose(wrench, READINGS[k] + (np.array(bias) if 3 <= k < 7 else 0.0))


def test_latency_spike_delivers_older_samples():
    out = link_run([(LATENCY_SPIKE, 6, 9, [4.0])], READINGS, history=5)
    for k in range(6, 9):
        np.testing.assert_array_equal(out[k][0], READINGS[k - 4])
        assert out[k][1] == pytest.approx(4 * T)
    np.testing.assert_array_equal(out[9][0], READINGS[9])


def test_dropout_over_a_bias_step_does_not_add_the_bias_twice():
    bias = [0.0, 0.0, 0.0, 10.0, 0.0, 0.0]
    out = link_run([(BIAS_STEP, 2, 12, bias), (DROPOUT, 4, 8, [])], READINGS)
    for k in range(4, 8):
        np.testing.assert_allclose(out[k][0], READINGS[3] + bias)


# ---------------------------------------------------------------------------
# A stuck leg and the following error (StewartPlatform).


def test_a_stuck_leg_holds_its_length_and_its_following_error_grows():
    system = StewartPlatform(st.StewartGeometry(), T, RigidTransform(), parameters=StewartParameters(encoder_resolution=0.0))
    context = system.CreateDefaultContext()
    system.SetStuckLeg(context, 2, 10, 10**9)
    g = st.StewartGeometry()
    v = 0.05  # [m/s] the platform rising.
    lengths = []
    for k in range(60):
        context.SetTime(k * T)
        X = RigidTransform([0.0, 0.0, g.neutral_height + v * k * T])
        system.get_platform_command_input_port().FixValue(context, np.concatenate((pose_vector(X), [0, 0, 0, 0, 0, v])))
        context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))
        legs = context.get_discrete_state(system.state_groups.legs).get_value()
        lengths.append(legs[LEG_STATE["true_leg_lengths"]].copy())
        commanded = st.pose_leg_lengths(g.joints, tuple(pose_vector(X)))
        assert legs[LEG_STATE["following_error"]] == pytest.approx(max(abs(np.array(commanded) - lengths[-1])))
    lengths = np.array(lengths)
    assert np.all(lengths[10:, 2] == lengths[9, 2])  # Stuck from sample 10 on.
    assert np.all(np.diff(lengths[10:, 0]) > 0.0)  # The others carry on.
    # Stuck for 50 samples while its command moves on at ≈ 0.047 m/s.
    assert context.get_discrete_state(system.state_groups.legs).get_value()[LEG_STATE["following_error"]] > 0.04 * 50 * T
    with pytest.raises(ValueError, match="ideal"):
        ideal = StewartPlatform(ideal=True)
        ideal.SetStuckLeg(ideal.CreateDefaultContext(), 0, 0, 1)


# ---------------------------------------------------------------------------
# Contact-point estimation.

X_SD = RigidTransform(RollPitchYaw(0.3, -0.2, 1.0), [0.05, 0.01, -0.02])


def contacts(seed=2, n=4000, mu_max=0.15):
    """(true contact point in D, zone, wrench on the drogue at S in S axes) of random
    contacts of the tip on every zone, each force inside its friction cone."""
    rng = np.random.default_rng(seed)
    V = PROFILE.vertices()
    out = []
    while len(out) < n:
        seg = rng.integers(0, 4)
        q = V[seg] + np.clip(rng.uniform(-0.05, 1.05), 0.0, 1.0) * (V[seg + 1] - V[seg])
        angle = rng.uniform(0.0, 2.0 * math.pi)
        m = q + (0.025 - rng.uniform(1e-6, 1e-3)) * np.array([math.cos(angle), math.sin(angle)])
        if m[1] < 0.0:
            continue
        th = rng.uniform(0.0, 2.0 * math.pi)
        c = detect(PROFILE, [m[0], m[1] * math.cos(th), m[1] * math.sin(th)], 0.025)
        if not (c.penetration > 0.0 and c.distance > 0.0):
            continue
        n_D = np.array(c.n_D)
        t = rng.normal(size=3)
        t -= t.dot(n_D) * n_D
        t /= np.linalg.norm(t)
        fn = rng.uniform(20.0, 4000.0)
        F_D = -(fn * n_D + rng.uniform(0.0, mu_max) * fn * t)  # On the drogue.
        C_S = X_SD.multiply(np.array(c.p_DC))
        F_S = X_SD.rotation().multiply(F_D)
        out.append((np.array(c.p_DC), c.zone, np.concatenate((np.cross(C_S, F_S), F_S))))
    return out


def test_line_of_action_passes_through_the_point_of_a_pure_force():
    F = np.array([3.0, -4.0, 12.0])
    C = np.array([0.2, 0.1, -0.3])
    p0, u, f, free = line_of_action(np.concatenate((np.cross(C, F), F)))
    assert f == pytest.approx(13.0) and free == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(np.cross(C - np.array(p0), u), 0.0, atol=1e-15)
    assert np.dot(p0, u) == pytest.approx(0.0, abs=1e-15)  # The line's point closest to S.


def test_estimate_recovers_the_contact_point_on_every_zone_with_friction():
    X = tuple(pose_vector(X_SD))
    zones = set()
    for C, zone, wrench in contacts():
        e = estimate_contact_point(PROFILE, X, wrench, 10.0)
        assert e.valid, (ZONE_NAMES[zone], C)
        assert np.linalg.norm(np.array(e.p_DC) - C) < 1e-9, (ZONE_NAMES[zone], C, e)
        assert e.zone == zone
        zones.add(ZONE_NAMES[zone])
    assert zones == {"cone", "cylinder_lip", "cylinder", "base", "mouth_lip", "face"}


def test_estimate_is_not_valid_below_the_threshold_or_for_a_force_pulling_the_drogue_inward():
    X = tuple(pose_vector(X_SD))
    C, _, wrench = contacts(n=1)[0]
    assert not estimate_contact_point(PROFILE, X, wrench / np.linalg.norm(wrench[3:]) * 9.0, 10.0).valid
    # The same line of action with the force reversed pulls the drogue toward the cavity:
    # no intersection where a contact could push it that way... except a far one on the
    # opposite wall, which must then be the one reported, not C.
    e = estimate_contact_point(PROFILE, X, -wrench, 10.0)
    assert not e.valid or np.linalg.norm(np.array(e.p_DC) - C) > 1e-3


def test_estimator_system_is_the_function_row_by_row():
    params = estimator_parameters(PROFILE, X_SD, 10.0)
    system = ContactPointEstimator(params)
    context = system.CreateDefaultContext()
    rows = np.array([w for _, _, w in contacts(n=20)] + [np.zeros(6), np.array([0, 0, 0, 5.0, 0, 0])])
    expected = estimate_rows(params, rows)
    for row, want in zip(rows, expected):
        system.get_measured_wrench_input_port().FixValue(context, row)
        got = np.array(system.get_estimated_contact_output_port().Eval(context))
        np.testing.assert_array_equal(np.isnan(got), np.isnan(want))
        np.testing.assert_allclose(np.nan_to_num(got), np.nan_to_num(want), rtol=0, atol=0)
    assert expected[-1, ESTIMATED_CONTACT["valid"]] == 0.0 and expected[0, ESTIMATED_CONTACT["valid"]] == 1.0


# ---------------------------------------------------------------------------
# Passivity observer and controller.

X_LS = pose_vector(RigidTransform(RollPitchYaw(0.0, math.pi / 2, 0.0), [0.0, 0.0, 1.285]))


def kinematics(p, w, v):
    return np.concatenate(([1.0, 0.0, 0.0, 0.0], p, w, v))


def test_a_perfect_loop_is_passive_and_left_alone():
    wrench = [1.0, -2.0, 0.5, 300.0, 40.0, -10.0]
    V = kinematics([0.1, 0.0, 0.9], [0.01, 0.0, -0.02], [0.0, 0.02, 0.1])
    out, energy, dissipated, alpha = passivity_step(wrench, V, V, X_LS, 0.0, T, 1e6)
    assert energy == pytest.approx(0.0, abs=1e-15) and dissipated == 0.0 and alpha == 0.0
    assert list(out) == wrench


def test_observed_excess_is_dissipated_along_the_line_of_action():
    # The force on the drogue along −x_S (up in L), the hardware lagging the command.
    wrench = np.array([0.0, 0.0, 0.0, -500.0, 0.0, 0.0])
    command = kinematics([0.0, 0.0, 0.9], [0.0, 0.0, 0.0], [0.0, 0.0, -0.05])  # Leaving the drogue.
    hardware = kinematics([0.0, 0.0, 0.9], [0.0, 0.0, 0.0], [0.0, 0.0, -0.04])
    out, energy, dissipated, alpha = passivity_step(wrench, command, hardware, X_LS, 2e-3, T, 1e9)
    # Observed: 2 mJ before plus T (W·V_hw − W·V_cmd) = 500 N × 0.01 m/s × T.
    assert dissipated == pytest.approx(2e-3 + 500.0 * 0.01 * T)
    assert energy == pytest.approx(0.0, abs=1e-15)
    added = np.array(out) - wrench
    # Along the force (x_S), and it takes exactly that energy from the simulated pair.
    assert added[0:3] == pytest.approx([0.0, 0.0, 0.0], abs=1e-9) and added[4:6] == pytest.approx([0.0, 0.0], abs=1e-9)
    R_LS = rigid_transform(X_LS).rotation().matrix()
    f_L = R_LS @ added[3:6]
    assert T * f_L @ command[10:13] == pytest.approx(dissipated)  # −(power into the pair) × T.
    # Capped: the damping limit bounds α and leaves the rest observed.
    out, energy, dissipated, alpha = passivity_step(wrench, command, hardware, X_LS, 2e-3, T, 1e3)
    assert alpha == 1e3 and dissipated == pytest.approx(1e3 * 0.05**2 * T) and energy > 0.0


def test_passivity_controller_accumulates_its_energy():
    system = PassivityController(np.concatenate((X_LS, [1e9])), T)
    context = system.CreateDefaultContext()
    command = kinematics([0.0, 0.0, 0.9], [0, 0, 0], [0.0, 0.0, 0.05])
    hardware = kinematics([0.0, 0.0, 0.9], [0, 0, 0], [0.0, 0.0, 0.06])  # Toward the drogue, ahead: it injects.
    system.get_measured_wrench_input_port().FixValue(context, [0, 0, 0, -500.0, 0, 0])
    system.get_platform_command_input_port().FixValue(context, command)
    system.get_hardware_kinematics_input_port().FixValue(context, hardware)
    total = 0.0
    for _ in range(5):
        out = np.array(system.get_wrench_output_port().Eval(context))
        context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))
        total += 500.0 * 0.01 * T
        energy = context.get_discrete_state(0).get_value()
        assert energy[PASSIVITY_STATE["observed_energy"]] == pytest.approx(0.0, abs=1e-15)
        assert energy[PASSIVITY_STATE["dissipated_energy"]] == pytest.approx(total)
    assert out[3] < -500.0  # More push on the drogue while the probe closes: it brakes the closing pair.


# ---------------------------------------------------------------------------
# Prediction.


def test_extrapolate_carries_a_screw_motion_ahead():
    X = RigidTransform(RollPitchYaw(0.1, -0.2, 0.3), [0.1, 0.2, 0.9])
    w = np.array([0.3, -0.1, 0.2])
    v = np.array([0.01, -0.02, 0.05])
    h = 3e-3
    out = extrapolate(np.concatenate((pose_vector(X), w, v)), [0.0] * 6, [0.0] * 6, (h, 0.0, 0.0))
    from pydrake.common.eigen_geometry import AngleAxis
    from pydrake.math import RotationMatrix

    R = RotationMatrix(AngleAxis(np.linalg.norm(w) * h, w / np.linalg.norm(w))) @ X.rotation()
    np.testing.assert_allclose(rigid_transform(out[:7]).rotation().matrix(), R.matrix(), atol=1e-15)
    np.testing.assert_allclose(out[4:7], X.translation() + v * h, atol=1e-15)
    np.testing.assert_array_equal(out[7:], np.concatenate((w, v)))


def test_prediction_leads_make_the_servo_output_the_path_ahead():
    """A leg servo driven by the led command of a cubic path outputs the path `h` ahead,
    once its start-up transient has died away."""
    f_n, zeta, h, dt = 100.0, 0.7, 4e-4, 1e-5
    c1, c2, c3 = prediction_leads(h, 2 * math.pi * f_n, zeta)
    a00, a01, a10, a11, b0, b1 = st.servo_discretization(f_n, zeta, dt)

    def x(t, d=0):
        p = (0.01, 0.1, -20.0, 3000.0)  # Cubic coefficients [m, m/s, m/s², m/s³].
        return sum(p[i] * math.factorial(i) / math.factorial(i - d) * t ** (i - d) for i in range(d, 4))

    l, dl = x(0.0), x(0.0, 1)
    errors, naive = [], []
    for k in range(6000):
        t = k * dt
        c = x(t) + x(t, 1) * c1 + x(t, 2) * c2 + x(t, 3) * c3
        # The command is held over the step: centre it on the step (the exact discretisation's lag of dt/2).
        c += 0.5 * dt * (x(t, 1) + x(t, 2) * c1 + x(t, 3) * c2)
        l, dl = a00 * l + a01 * dl + b0 * c, a10 * l + a11 * dl + b1 * c
        if k > 3000:
            errors.append(abs(l - x(t + dt + h)))
            naive.append(abs(l - x(t + dt)))
    assert max(errors) < 5e-6 * max(naive)  # Exact for a cubic but for the hold's O(dt²) and rounding.


# ---------------------------------------------------------------------------
# Real-time pacing.


def test_timing_summary_counts_overruns_and_percentiles():
    lateness = np.array([-80e-6] * 97 + [10e-6, 250e-6, 900e-6])
    s = timing_summary(lateness)
    assert s["steps"] == 100 and s["overruns"] == 3
    assert s["p50_us"] == pytest.approx(-80.0) and s["max_us"] == pytest.approx(900.0)
    assert sum(s["histogram"]["counts"]) == 100


def test_a_paced_run_cannot_finish_before_its_deadlines():
    from docksim_drake.run.hil_run import HilSim
    from docksim_drake.model.hil_scenario import DEFAULT_HIL_FILE, HilScenario
    from docksim_drake.model.scenario import load_scenario

    scenario = load_scenario(DEFAULT_HIL_FILE, "IdealThesis", [("duration", 0.01)], schema=HilScenario)
    sim = HilSim(scenario)
    sim.reset(scenario, "IdealThesis")
    hil = sim.run(realtime_rate=0.05)  # Paced at 1/20 of the wall clock: 0.2 s for 0.01 s simulated.
    timing = hil.timing
    assert timing["steps"] == len(hil.lateness) == len(hil.run.t_step) - 1
    assert hil.run.wall_time_s >= 0.01 / 0.05 - T / 0.05  # Drake sleeps until each step's start time.
    assert timing["overruns"] == int(np.count_nonzero(hil.lateness > 0.0))
    assert sim.simulator.get_target_realtime_rate() == 0.0  # Unpaced again after the run.
    with pytest.raises(ValueError):
        LatenessMonitor(sim.simulator, 0.0)
