"""Calc-level tests of the LeafSystems: CreateDefaultContext → FixValue → Eval."""

import math

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.analysis import Simulator, SimulatorStatus

from docksim_drake.contact_law import ContactParameters, hertz_stiffness
from docksim_drake.geometry import (
    ZONE_BASE,
    ZONE_CONE,
    ZONE_CYLINDER,
    ZONE_CYLINDER_LIP,
    ZONE_FACE,
    ZONE_MOUTH_LIP,
    ZONE_NONE,
    DrogueProfile,
    detect,
)
from docksim_drake.systems.cone_collision_detector import GEOMETRY, ConeCollisionDetector
from docksim_drake.systems.docking_monitor import DOCKED, ESCAPED, RUNNING, DockingMonitor
from docksim_drake.systems.hunt_crossley_contact import INFO, HuntCrossleyContact

PROFILE = DrogueProfile(0.035, 0.030, 0.195, 0.133, 0.86)
R_P = 0.025
X_CP = RigidTransform([1.977, 0.0, 0.0])
X_TD = RigidTransform([0.860, 0.0, 0.0])
CHASER, TARGET = BodyIndex(1), BodyIndex(2)
# The target as in the thesis: turned 180° about y, and moved off the origin so that
# no transform is accidentally the identity.
X_WT = RigidTransform(RollPitchYaw(0.0, math.pi, 0.0), [0.3, -0.2, 0.1])
R_DC_ALIGNED = RotationMatrix.MakeYRotation(math.pi)
K_C = hertz_stiffness(3.275e9, 0.41, 68e9, 0.33, R_P)


def poses_for_tip(p_DP, misalignment_rpy=(0.0, 0.0, 0.0)):
    """Body poses [world, chaser, target] that put the probe tip at p_DP in D."""
    R_DC = R_DC_ALIGNED @ RotationMatrix(RollPitchYaw(misalignment_rpy))
    X_WC = X_WT @ X_TD @ RigidTransform(R_DC, p_DP) @ X_CP.inverse()
    return [RigidTransform(), X_WC, X_WT]


def make_detector(tolerance=1e-3):
    return ConeCollisionDetector(PROFILE, R_P, tolerance, CHASER, X_CP, TARGET, X_TD)


def eval_geometry(p_DP, rpy=(0.0, 0.0, 0.0)):
    det = make_detector()
    ctx = det.CreateDefaultContext()
    det.get_body_poses_input_port().FixValue(ctx, poses_for_tip(p_DP, rpy))
    return np.array(det.get_contact_geometry_output_port().Eval(ctx))


@pytest.mark.parametrize(
    "p_DP, zone",
    [
        ((0.150, 0.075, 0.0), ZONE_CONE),
        ((0.031, 0.0, -0.031), ZONE_CYLINDER_LIP),
        ((0.028, 0.020, 0.020), ZONE_CYLINDER),
        ((0.024, 0.001, 0.0), ZONE_BASE),
        ((0.235, -0.128, 0.0), ZONE_MOUTH_LIP),
        ((0.240, 0.0, 0.300), ZONE_FACE),
    ],
)
def test_detector_every_zone_matches_the_pure_function(p_DP, zone):
    g = eval_geometry(p_DP, rpy=(0.1, -0.05, 0.2))  # The probe's attitude must not matter.
    expected = detect(PROFILE, p_DP, R_P, 1e-3)
    assert g[GEOMETRY.zone] == zone == expected.zone
    np.testing.assert_allclose(g[GEOMETRY.p_DP_D], p_DP, atol=1e-12)
    assert g[GEOMETRY.distance] == pytest.approx(expected.distance, abs=1e-12)
    assert g[GEOMETRY.penetration] == pytest.approx(R_P - expected.distance, abs=1e-12)
    np.testing.assert_allclose(g[GEOMETRY.p_DC_D], expected.p_DC, atol=1e-12)
    np.testing.assert_allclose(g[GEOMETRY.n_D], expected.n_D, atol=1e-12)
    # World quantities are the D quantities moved by X_WD.
    X_WD = X_WT @ X_TD
    np.testing.assert_allclose(g[GEOMETRY.p_WC], X_WD @ np.array(expected.p_DC), atol=1e-12)
    np.testing.assert_allclose(g[GEOMETRY.n_W], X_WD.rotation() @ np.array(expected.n_D), atol=1e-12)
    assert g[GEOMETRY.captured] == float(expected.captured)
    assert g[GEOMETRY.docked] == float(expected.docked)


def test_detector_captured_and_docked_flags():
    g = eval_geometry((0.0255, 0.0, 0.0))
    assert g[GEOMETRY.captured] == 1.0 and g[GEOMETRY.docked] == 1.0
    g = eval_geometry((0.028, 0.0, 0.0))
    assert g[GEOMETRY.captured] == 1.0 and g[GEOMETRY.docked] == 0.0
    g = eval_geometry((0.060, 0.0, 0.0))
    assert g[GEOMETRY.captured] == 0.0


def contact_context(system, p_DP, V_WC=SpatialVelocity.Zero(), V_WT=SpatialVelocity.Zero(), rpy=(0.0, 0.0, 0.0)):
    poses = poses_for_tip(p_DP, rpy)
    g = eval_geometry(p_DP, rpy)
    ctx = system.CreateDefaultContext()
    system.get_contact_geometry_input_port().FixValue(ctx, g)
    system.get_body_poses_input_port().FixValue(ctx, poses)
    system.get_body_spatial_velocities_input_port().FixValue(ctx, [SpatialVelocity.Zero(), V_WC, V_WT])
    return ctx, g, poses


def test_contact_forces_are_equal_and_opposite_at_one_point():
    system = HuntCrossleyContact(ContactParameters(stiffness=K_C), CHASER, TARGET)
    # 0.2 mm into the cone wall on the −y side, chaser sliding and spinning.
    wall = 0.035 + (0.150 - 0.030) * 98 / 195
    n_rho = 195 / math.hypot(195, 98)
    p_DP = (0.150, -(wall - (R_P - 2e-4) / n_rho * 1.0), 0.0)
    g0 = detect(PROFILE, p_DP, R_P)
    assert g0.zone == ZONE_CONE and g0.penetration > 0
    V_WC = SpatialVelocity(w=[0.0, 0.0, 0.02], v=[0.05, 0.01, -0.003])
    V_WT = SpatialVelocity(w=[0.001, 0.0, 0.0], v=[-0.01, 0.0, 0.0])
    ctx, g, poses = contact_context(system, p_DP, V_WC, V_WT)
    info = system.get_contact_info_output_port().Eval(ctx)
    forces = system.get_spatial_forces_output_port().Eval(ctx)
    assert [int(f.body_index) for f in forces] == [int(CHASER), int(TARGET)]
    F_c = forces[0].F_Bq_W.translational()
    F_t = forces[1].F_Bq_W.translational()
    np.testing.assert_allclose(F_c, -F_t, atol=0)
    np.testing.assert_allclose(forces[0].F_Bq_W.rotational(), 0.0)
    p_W_c = poses[1] @ forces[0].p_BoBq_B
    p_W_t = poses[2] @ forces[1].p_BoBq_B
    np.testing.assert_allclose(p_W_c, g[GEOMETRY.p_WC], atol=1e-12)
    np.testing.assert_allclose(p_W_t, g[GEOMETRY.p_WC], atol=1e-12)
    # The force is f_n n plus friction against the slip of the chaser's material point.
    n_W = g[GEOMETRY.n_W]
    v_c = V_WC.Shift(g[GEOMETRY.p_WC] - poses[1].translation()).translational()
    v_t = V_WT.Shift(g[GEOMETRY.p_WC] - poses[2].translation()).translational()
    v_r = v_c - v_t
    v_slip = v_r - (v_r @ n_W) * n_W
    f_n = info[INFO.normal_force]
    assert F_c @ n_W == pytest.approx(f_n)
    friction = F_c - f_n * n_W
    assert np.linalg.norm(friction) == pytest.approx(0.10 * f_n)  # Slip ≫ v_d: μ_d.
    np.testing.assert_allclose(friction / np.linalg.norm(friction), -v_slip / np.linalg.norm(v_slip), atol=1e-12)
    assert f_n == pytest.approx(K_C * g0.penetration**1.5 * (1 + 0.01 * g0.penetration**-0.1 * -(v_r @ n_W)), rel=1e-9)
    # Body-axis forces and torques about each CoM.
    R_CW = poses[1].rotation().inverse()
    R_TW = poses[2].rotation().inverse()
    np.testing.assert_allclose(info[INFO.F_C], R_CW @ F_c, atol=1e-9)
    np.testing.assert_allclose(info[INFO.F_T], R_TW @ F_t, atol=1e-9)
    r_c = g[GEOMETRY.p_WC] - poses[1].translation()
    r_t = g[GEOMETRY.p_WC] - poses[2].translation()
    np.testing.assert_allclose(info[INFO.tau_C], R_CW @ np.cross(r_c, F_c), atol=1e-9)
    np.testing.assert_allclose(info[INFO.tau_T], R_TW @ np.cross(r_t, F_t), atol=1e-9)


def test_no_contact_no_forces():
    system = HuntCrossleyContact(ContactParameters(stiffness=K_C), CHASER, TARGET)
    ctx, g, _ = contact_context(system, (0.150, 0.0, 0.0))
    assert g[GEOMETRY.penetration] < 0
    assert system.get_spatial_forces_output_port().Eval(ctx) == []
    info = system.get_contact_info_output_port().Eval(ctx)
    assert np.all(info[INFO.F_W] == 0.0) and info[INFO.zone] == ZONE_NONE


def test_restitution_law_latches_the_impact_speed_in_the_context():
    params = ContactParameters(stiffness=K_C, damping_law="hunt_crossley", restitution=0.5, friction_law="none")
    system = HuntCrossleyContact(params, CHASER, TARGET)
    R_WD = (X_WT @ X_TD).rotation()

    def moving_along_axis(speed):  # Chaser moving toward the base (−x_D) at `speed`.
        return SpatialVelocity(w=[0.0, 0.0, 0.0], v=R_WD @ np.array([-speed, 0.0, 0.0]))

    # Apart, 1 mm above the base, closing at 0.08 m/s: each step follows the approach speed.
    ctx, _, _ = contact_context(system, (R_P + 1e-3, 0.0, 0.0), V_WC=moving_along_axis(0.08))
    simulator = Simulator(system, ctx)
    simulator.Initialize()
    simulator.AdvanceTo(1e-3)
    assert ctx.get_discrete_state_vector().GetAtIndex(0) == pytest.approx(0.08)
    # In contact (0.1 mm into the base) and slower: the damping uses the held v_i.
    system.get_contact_geometry_input_port().FixValue(ctx, eval_geometry((R_P - 1e-4, 0.0, 0.0)))
    system.get_body_poses_input_port().FixValue(ctx, poses_for_tip((R_P - 1e-4, 0.0, 0.0)))
    system.get_body_spatial_velocities_input_port().FixValue(
        ctx, [SpatialVelocity.Zero(), moving_along_axis(0.02), SpatialVelocity.Zero()]
    )
    simulator.AdvanceTo(2e-3)
    assert ctx.get_discrete_state_vector().GetAtIndex(0) == pytest.approx(0.08)
    info = system.get_contact_info_output_port().Eval(ctx)
    assert info[INFO.impact_speed] == pytest.approx(0.08)
    assert info[INFO.penetration_rate] == pytest.approx(0.02)
    elastic = K_C * 1e-4**1.5
    assert info[INFO.normal_force] == pytest.approx(elastic * (1 + 3 * 0.5 / (2 * 0.08) * 0.02))
    # Apart again and receding: the held speed is released (floored at MIN_IMPACT_SPEED).
    system.get_contact_geometry_input_port().FixValue(ctx, eval_geometry((0.1, 0.0, 0.0)))
    system.get_body_poses_input_port().FixValue(ctx, poses_for_tip((0.1, 0.0, 0.0)))
    system.get_body_spatial_velocities_input_port().FixValue(
        ctx, [SpatialVelocity.Zero(), moving_along_axis(-0.05), SpatialVelocity.Zero()]
    )
    simulator.AdvanceTo(3e-3)
    assert ctx.get_discrete_state_vector().GetAtIndex(0) < 1e-5


def monitor_context(monitor, p_DP):
    ctx = monitor.CreateDefaultContext()
    monitor.get_contact_geometry_input_port().FixValue(ctx, eval_geometry(p_DP))
    return ctx


def test_monitor_outcomes():
    monitor = DockingMonitor(mouth_x=0.225, escape_distance=0.05)
    assert monitor.outcome(monitor_context(monitor, (0.245, 0.0, 0.0))) == RUNNING
    assert monitor.outcome(monitor_context(monitor, (0.0255, 0.0, 0.0))) == DOCKED
    # Far out but never touched: still running (a run may start far away).
    assert monitor.outcome(monitor_context(monitor, (0.3, 0.0, 0.0))) == RUNNING


def test_monitor_stops_the_simulator_on_docking():
    monitor = DockingMonitor(mouth_x=0.225, escape_distance=0.05, stop_on_docking=True)
    simulator = Simulator(monitor, monitor_context(monitor, (0.0255, 0.0, 0.0)))
    status = simulator.AdvanceTo(1.0)
    assert status.reason() == SimulatorStatus.ReturnReason.kReachedTerminationCondition
    assert simulator.get_context().get_time() < 1.0
    keep_going = DockingMonitor(mouth_x=0.225, escape_distance=0.05, stop_on_docking=False)
    simulator = Simulator(keep_going, monitor_context(keep_going, (0.0255, 0.0, 0.0)))
    assert simulator.AdvanceTo(1.0).reason() == SimulatorStatus.ReturnReason.kReachedBoundaryTime


def test_monitor_escape_needs_a_contact_first_held_in_the_context():
    monitor = DockingMonitor(mouth_x=0.225, escape_distance=0.05)
    ctx = monitor_context(monitor, (0.150, 0.0, -0.0826))  # Touching the cone wall.
    assert eval_geometry((0.150, 0.0, -0.0826))[GEOMETRY.penetration] > 0
    simulator = Simulator(monitor, ctx)
    simulator.AdvanceTo(1e-3)
    monitor.get_contact_geometry_input_port().FixValue(ctx, eval_geometry((0.3, 0.0, 0.0)))
    assert monitor.outcome(ctx) == ESCAPED
    status = simulator.AdvanceTo(1.0)
    assert status.reason() == SimulatorStatus.ReturnReason.kReachedTerminationCondition
    # A fresh context has no memory of the contact.
    assert monitor.outcome(monitor_context(monitor, (0.3, 0.0, 0.0))) == RUNNING


def test_monitor_fails_the_step_on_a_non_finite_state():
    monitor = DockingMonitor(mouth_x=0.225, escape_distance=0.05)
    ctx = monitor.CreateDefaultContext()
    g = eval_geometry((0.1, 0.0, 0.0))
    g[GEOMETRY.penetration] = math.nan
    monitor.get_contact_geometry_input_port().FixValue(ctx, g)
    with pytest.raises(RuntimeError, match="diverged"):
        Simulator(monitor, ctx).AdvanceTo(1.0)


@pytest.mark.parametrize("damping", ["thesis", "hunt_crossley", "lankarani_nikravesh", "flores", "none"])
@pytest.mark.parametrize("friction", ["adams_step", "thesis_sine", "none"])
def test_contact_system_applies_each_law(damping, friction):
    from docksim_drake.contact_law import contact_force

    params = ContactParameters(stiffness=K_C, damping_law=damping, friction_law=friction, restitution=0.7)
    system = HuntCrossleyContact(params, CHASER, TARGET)
    p_DP = (0.150, 0.0, -0.0826)  # Just into the cone wall on the −z side.
    V_WC = SpatialVelocity(w=[0.0, 0.003, 0.0], v=[0.06, 0.0, 0.0004])
    ctx, g, poses = contact_context(system, p_DP, V_WC=V_WC)
    ctx.SetDiscreteState([0.07])  # The latched impact speed [m/s] (unused by the other laws).
    info = system.get_contact_info_output_port().Eval(ctx)
    assert g[GEOMETRY.penetration] > 0
    n_W = g[GEOMETRY.n_W]
    v_r = V_WC.Shift(g[GEOMETRY.p_WC] - poses[1].translation()).translational()
    expected_F, expected_fn, expected_ft = contact_force(
        params, g[GEOMETRY.penetration], tuple(n_W), tuple(v_r), impact_speed=0.07
    )
    np.testing.assert_allclose(info[INFO.F_W], expected_F, rtol=1e-12, atol=1e-9)
    assert info[INFO.normal_force] == pytest.approx(expected_fn, rel=1e-12)
    assert info[INFO.friction_force] == pytest.approx(expected_ft, rel=1e-12, abs=1e-12)
    if friction == "none":
        assert info[INFO.friction_force] == 0.0
    if damping == "none":
        assert info[INFO.normal_force] == pytest.approx(K_C * g[GEOMETRY.penetration] ** 1.5)
