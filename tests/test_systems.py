"""Calc-level tests of the LeafSystems and of the contact unit: CreateDefaultContext →
FixValue → Eval (docs/architecture.md, "The contact unit")."""

import math

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.math import SpatialVelocity
from pydrake.systems.analysis import Simulator, SimulatorStatus

from docksim_drake.physics.contact_law import ContactCoefficients, ContactLaws, contact_force, hertz_stiffness
from docksim_drake.model.docking_contact import DockingContact, DockingContactParameters
from docksim_drake.physics.geometry import (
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
from docksim_drake.physics.relative_kinematics import CONTACT_GEOMETRY as G
from docksim_drake.systems.cone_collision_detector import ConeCollisionDetector
from docksim_drake.systems.docking_monitor import DOCKED, ESCAPED, RUNNING, DockingMonitor, MonitorParameters
from docksim_drake.systems.hunt_crossley_contact import CONTACT_FORCE as F
from docksim_drake.systems.hunt_crossley_contact import HuntCrossleyContact
from docksim_drake.physics.vectors import pose_vector

PROFILE = DrogueProfile(0.035, 0.030, 0.195, 0.133, 0.86)
R_P = 0.025
X_CP = RigidTransform([1.977, 0.0, 0.0])
X_TD = RigidTransform([0.860, 0.0, 0.0])
# The target as in the thesis: turned 180° about y, and moved off the origin so that
# no transform is accidentally the identity.
X_WT = RigidTransform(RollPitchYaw(0.0, math.pi, 0.0), [0.3, -0.2, 0.1])
R_DC_ALIGNED = RotationMatrix.MakeYRotation(math.pi)
K_C = hertz_stiffness(3.275e9, 0.41, 68e9, 0.33, R_P)
COEFFICIENTS = ContactCoefficients(stiffness=K_C, max_penetration=R_P)


def unit_parameters(coefficients=COEFFICIENTS, tolerance=1e-3):
    return DockingContactParameters(PROFILE, R_P, tolerance, tuple(X_CP.translation()), X_TD, coefficients)


def chaser_pose(p_DP, misalignment_rpy=(0.0, 0.0, 0.0)):
    """X_WC that puts the probe tip at p_DP in D."""
    R_DC = R_DC_ALIGNED @ RotationMatrix(RollPitchYaw(misalignment_rpy))
    return X_WT @ X_TD @ RigidTransform(R_DC, p_DP) @ X_CP.inverse()


def kinematics(X_WB, V_WB=SpatialVelocity.Zero()):
    """FRAME_KINEMATICS of a body frame."""
    return np.concatenate((pose_vector(X_WB), V_WB.get_coeffs()))


def make_detector(tolerance=1e-3):
    return ConeCollisionDetector(unit_parameters(tolerance=tolerance).detector_vector())


def eval_geometry(p_DP, rpy=(0.0, 0.0, 0.0), V_WC=SpatialVelocity.Zero(), V_WT=SpatialVelocity.Zero()):
    det = make_detector()
    ctx = det.CreateDefaultContext()
    det.get_probe_kinematics_input_port().FixValue(ctx, kinematics(chaser_pose(p_DP, rpy), V_WC))
    det.get_drogue_kinematics_input_port().FixValue(ctx, kinematics(X_WT, V_WT))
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
    assert g[G["zone"]] == zone == expected.zone
    np.testing.assert_allclose(g[G["p_DP_D"]], p_DP, atol=1e-12)
    assert g[G["distance"]] == pytest.approx(expected.distance, abs=1e-12)
    assert g[G["penetration"]] == pytest.approx(R_P - expected.distance, abs=1e-12)
    np.testing.assert_allclose(g[G["p_DC_D"]], expected.p_DC, atol=1e-12)
    np.testing.assert_allclose(g[G["n_D"]], expected.n_D, atol=1e-12)
    # World quantities are the D quantities moved by X_WD.
    X_WD = X_WT @ X_TD
    np.testing.assert_allclose(g[G["p_WC"]], X_WD @ np.array(expected.p_DC), atol=1e-12)
    np.testing.assert_allclose(g[G["n_W"]], X_WD.rotation() @ np.array(expected.n_D), atol=1e-12)
    assert g[G["captured"]] == float(expected.captured)
    assert g[G["docked"]] == float(expected.docked)
    # The lever arms from each carrier's origin to the contact point.
    np.testing.assert_allclose(g[G["p_AoC_W"]], g[G["p_WC"]] - chaser_pose(p_DP, (0.1, -0.05, 0.2)).translation(), atol=1e-12)
    np.testing.assert_allclose(g[G["p_BoC_W"]], g[G["p_WC"]] - X_WT.translation(), atol=1e-12)


def test_detector_relative_velocity_is_that_of_the_material_points_at_the_contact_point():
    p_DP = (0.150, 0.0, -0.0826)
    V_WC = SpatialVelocity(w=[0.01, 0.003, -0.02], v=[0.06, -0.01, 0.0004])
    V_WT = SpatialVelocity(w=[0.002, -0.001, 0.004], v=[-0.01, 0.003, 0.0])
    g = eval_geometry(p_DP, V_WC=V_WC, V_WT=V_WT)
    p_WC = g[G["p_WC"]]
    v_c = V_WC.Shift(p_WC - chaser_pose(p_DP).translation()).translational()
    v_t = V_WT.Shift(p_WC - X_WT.translation()).translational()
    np.testing.assert_allclose(g[G["v_r_W"]], v_c - v_t, atol=1e-15)
    assert g[G["penetration_rate"]] == pytest.approx(-(v_c - v_t) @ g[G["n_W"]], abs=1e-15)


def test_detector_parameters_live_in_the_context():
    det = make_detector()
    ctx = det.CreateDefaultContext()
    p_DP = (0.100, 0.050, 0.0)
    det.get_probe_kinematics_input_port().FixValue(ctx, kinematics(chaser_pose(p_DP)))
    det.get_drogue_kinematics_input_port().FixValue(ctx, kinematics(X_WT))
    before = det.get_contact_geometry_output_port().Eval(ctx)[G["distance"]]
    wider = DrogueProfile(0.035, 0.030, 0.195, 0.160, 0.86)
    det.SetParams(ctx, unit_parameters()._replace(profile=wider).detector_vector())
    after = det.get_contact_geometry_output_port().Eval(ctx)[G["distance"]]
    assert after == pytest.approx(detect(wider, p_DP, R_P).distance, abs=1e-12)
    assert after > before
    assert det.CreateDefaultContext().get_numeric_parameter(0).get_value()[3] == 0.133  # Defaults untouched.


def test_detector_captured_and_docked_flags():
    g = eval_geometry((0.0255, 0.0, 0.0))
    assert g[G["captured"]] == 1.0 and g[G["docked"]] == 1.0
    g = eval_geometry((0.028, 0.0, 0.0))
    assert g[G["captured"]] == 1.0 and g[G["docked"]] == 0.0
    g = eval_geometry((0.060, 0.0, 0.0))
    assert g[G["captured"]] == 0.0


def unit_context(unit, p_DP, V_WC=SpatialVelocity.Zero(), V_WT=SpatialVelocity.Zero(), rpy=(0.0, 0.0, 0.0)):
    ctx = unit.CreateDefaultContext()
    unit.GetInputPort("probe_kinematics").FixValue(ctx, kinematics(chaser_pose(p_DP, rpy), V_WC))
    unit.GetInputPort("drogue_kinematics").FixValue(ctx, kinematics(X_WT, V_WT))
    return ctx


def test_contact_unit_wrenches_are_equal_and_opposite_forces_at_one_point():
    unit = DockingContact(ContactLaws(), unit_parameters())
    # 0.2 mm into the cone wall on the −y side, chaser sliding and spinning.
    wall = 0.035 + (0.150 - 0.030) * 98 / 195
    n_rho = 195 / math.hypot(195, 98)
    p_DP = (0.150, -(wall - (R_P - 2e-4) / n_rho * 1.0), 0.0)
    g0 = detect(PROFILE, p_DP, R_P)
    assert g0.zone == ZONE_CONE and g0.penetration > 0
    V_WC = SpatialVelocity(w=[0.0, 0.0, 0.02], v=[0.05, 0.01, -0.003])
    V_WT = SpatialVelocity(w=[0.001, 0.0, 0.0], v=[-0.01, 0.0, 0.0])
    ctx = unit_context(unit, p_DP, V_WC, V_WT)
    g = unit.GetOutputPort("contact_geometry").Eval(ctx)
    f = unit.GetOutputPort("contact_force").Eval(ctx)
    probe, drogue = unit.GetOutputPort("probe_wrench").Eval(ctx), unit.GetOutputPort("drogue_wrench").Eval(ctx)
    np.testing.assert_allclose(probe[3:], -drogue[3:], atol=0)
    np.testing.assert_allclose(probe[3:], f[F["F_W"]], atol=0)
    np.testing.assert_allclose(f[F["p_WC"]], g[G["p_WC"]], atol=0)
    # Each torque is the force's moment about the carrier's origin: one point of application.
    X_WC = chaser_pose(p_DP)
    np.testing.assert_allclose(probe[:3], np.cross(g[G["p_WC"]] - X_WC.translation(), probe[3:]), rtol=1e-12)
    np.testing.assert_allclose(drogue[:3], np.cross(g[G["p_WC"]] - X_WT.translation(), drogue[3:]), rtol=1e-12)
    # The force is f_n n plus friction against the slip of the chaser's material point.
    F_c = probe[3:]
    n_W = g[G["n_W"]]
    v_c = V_WC.Shift(g[G["p_WC"]] - X_WC.translation()).translational()
    v_t = V_WT.Shift(g[G["p_WC"]] - X_WT.translation()).translational()
    v_r = v_c - v_t
    v_slip = v_r - (v_r @ n_W) * n_W
    f_n = f[F["normal_force"]]
    assert F_c @ n_W == pytest.approx(f_n)
    friction = F_c - f_n * n_W
    assert np.linalg.norm(friction) == pytest.approx(0.10 * f_n)  # Slip ≫ v_d: μ_d.
    np.testing.assert_allclose(friction / np.linalg.norm(friction), -v_slip / np.linalg.norm(v_slip), atol=1e-12)
    assert f_n == pytest.approx(K_C * g0.penetration**1.5 * (1 + 0.01 * g0.penetration**-0.1 * -(v_r @ n_W)), rel=1e-9)
    assert f[F["slip_speed"]] == pytest.approx(np.linalg.norm(v_slip), rel=1e-12)


def test_no_contact_no_forces():
    unit = DockingContact(ContactLaws(), unit_parameters())
    ctx = unit_context(unit, (0.150, 0.0, 0.0))
    assert unit.GetOutputPort("contact_geometry").Eval(ctx)[G["penetration"]] < 0
    for port in ("probe_wrench", "drogue_wrench"):
        assert np.all(unit.GetOutputPort(port).Eval(ctx) == 0.0)
    f = unit.GetOutputPort("contact_force").Eval(ctx)
    assert np.all(f[F["F_W"]] == 0.0) and f[F["zone"]] == ZONE_NONE


def test_contact_unit_parameters_change_in_the_context_not_the_defaults():
    unit = DockingContact(ContactLaws("none", "none"), unit_parameters())
    p_DP = (R_P - 1e-4, 0.0, 0.0)  # 0.1 mm into the base.
    ctx = unit_context(unit, p_DP)
    f0 = unit.GetOutputPort("contact_force").Eval(ctx)[F["normal_force"]]
    assert f0 == pytest.approx(K_C * 1e-4**1.5)
    unit.SetParams(ctx, unit_parameters(COEFFICIENTS._replace(stiffness=2.0 * K_C)))
    assert unit.GetOutputPort("contact_force").Eval(ctx)[F["normal_force"]] == pytest.approx(2.0 * f0)
    assert unit.GetParams(unit.GetMyContextFromRoot(ctx)).coefficients.stiffness == 2.0 * K_C
    fresh = unit_context(unit, p_DP)
    assert unit.GetOutputPort("contact_force").Eval(fresh)[F["normal_force"]] == pytest.approx(f0)


def test_restitution_law_latches_the_impact_speed_in_the_context():
    coefficients = COEFFICIENTS._replace(restitution=0.5)
    law = HuntCrossleyContact(ContactLaws("hunt_crossley", "none"), coefficients)
    R_WD = (X_WT @ X_TD).rotation()

    def moving_along_axis(speed):  # Chaser moving toward the base (−x_D) at `speed`.
        return SpatialVelocity(w=[0.0, 0.0, 0.0], v=R_WD @ np.array([-speed, 0.0, 0.0]))

    def fix(ctx, p_DP, speed):
        law.get_contact_geometry_input_port().FixValue(ctx, eval_geometry(p_DP, V_WC=moving_along_axis(speed)))

    # Apart, 1 mm above the base, closing at 0.08 m/s: each step follows the approach speed.
    ctx = law.CreateDefaultContext()
    fix(ctx, (R_P + 1e-3, 0.0, 0.0), 0.08)
    simulator = Simulator(law, ctx)
    simulator.Initialize()
    simulator.AdvanceTo(1e-3)
    assert ctx.get_discrete_state_vector().GetAtIndex(0) == pytest.approx(0.08)
    # In contact (0.1 mm into the base) and slower: the damping uses the held v_i.
    fix(ctx, (R_P - 1e-4, 0.0, 0.0), 0.02)
    simulator.AdvanceTo(2e-3)
    assert ctx.get_discrete_state_vector().GetAtIndex(0) == pytest.approx(0.08)
    f = law.get_contact_force_output_port().Eval(ctx)
    assert f[F["impact_speed"]] == pytest.approx(0.08)
    assert f[F["penetration_rate"]] == pytest.approx(0.02)
    elastic = K_C * 1e-4**1.5
    assert f[F["normal_force"]] == pytest.approx(elastic * (1 + 3 * 0.5 / (2 * 0.08) * 0.02))
    # Apart again and receding: the held speed is released (floored at MIN_IMPACT_SPEED).
    fix(ctx, (0.1, 0.0, 0.0), -0.05)
    simulator.AdvanceTo(3e-3)
    assert ctx.get_discrete_state_vector().GetAtIndex(0) < 1e-5
    # A fresh context has no memory of the impact.
    assert law.CreateDefaultContext().get_discrete_state_vector().GetAtIndex(0) == 0.0


def monitor_context(monitor, p_DP):
    ctx = monitor.CreateDefaultContext()
    monitor.get_contact_geometry_input_port().FixValue(ctx, eval_geometry(p_DP))
    return ctx


def test_monitor_outcomes():
    monitor = DockingMonitor(MonitorParameters(escape_x=0.275, stop_on_docking=True))
    assert monitor.outcome(monitor_context(monitor, (0.245, 0.0, 0.0))) == RUNNING
    assert monitor.outcome(monitor_context(monitor, (0.0255, 0.0, 0.0))) == DOCKED
    # Far out but never touched: still running (a run may start far away).
    assert monitor.outcome(monitor_context(monitor, (0.3, 0.0, 0.0))) == RUNNING


def test_monitor_stops_the_simulator_on_docking():
    monitor = DockingMonitor(MonitorParameters(escape_x=0.275, stop_on_docking=True))
    simulator = Simulator(monitor, monitor_context(monitor, (0.0255, 0.0, 0.0)))
    status = simulator.AdvanceTo(1.0)
    assert status.reason() == SimulatorStatus.ReturnReason.kReachedTerminationCondition
    assert simulator.get_context().get_time() < 1.0
    keep_going = DockingMonitor(MonitorParameters(escape_x=0.275, stop_on_docking=False))
    simulator = Simulator(keep_going, monitor_context(keep_going, (0.0255, 0.0, 0.0)))
    assert simulator.AdvanceTo(1.0).reason() == SimulatorStatus.ReturnReason.kReachedBoundaryTime
    # The same choice as a numeric parameter of the Context.
    ctx = monitor_context(monitor, (0.0255, 0.0, 0.0))
    monitor.SetParams(ctx, MonitorParameters(escape_x=0.275, stop_on_docking=False))
    assert monitor.GetParams(ctx) == MonitorParameters(0.275, False)
    assert Simulator(monitor, ctx).AdvanceTo(1.0).reason() == SimulatorStatus.ReturnReason.kReachedBoundaryTime


def test_monitor_escape_needs_a_contact_first_held_in_the_context():
    monitor = DockingMonitor(MonitorParameters(escape_x=0.275, stop_on_docking=True))
    ctx = monitor_context(monitor, (0.150, 0.0, -0.0826))  # Touching the cone wall.
    assert eval_geometry((0.150, 0.0, -0.0826))[G["penetration"]] > 0
    simulator = Simulator(monitor, ctx)
    simulator.AdvanceTo(1e-3)
    monitor.get_contact_geometry_input_port().FixValue(ctx, eval_geometry((0.3, 0.0, 0.0)))
    assert monitor.outcome(ctx) == ESCAPED
    status = simulator.AdvanceTo(1.0)
    assert status.reason() == SimulatorStatus.ReturnReason.kReachedTerminationCondition
    # A fresh context has no memory of the contact.
    assert monitor.outcome(monitor_context(monitor, (0.3, 0.0, 0.0))) == RUNNING


def test_monitor_fails_the_step_on_a_non_finite_state():
    monitor = DockingMonitor(MonitorParameters(escape_x=0.275, stop_on_docking=True))
    ctx = monitor.CreateDefaultContext()
    g = eval_geometry((0.1, 0.0, 0.0))
    g[G["penetration"]] = math.nan
    monitor.get_contact_geometry_input_port().FixValue(ctx, g)
    with pytest.raises(RuntimeError, match="diverged"):
        Simulator(monitor, ctx).AdvanceTo(1.0)


@pytest.mark.parametrize("damping", ["thesis", "hunt_crossley", "lankarani_nikravesh", "flores", "none"])
@pytest.mark.parametrize("friction", ["adams_step", "thesis_sine", "none"])
def test_contact_system_applies_each_law(damping, friction):
    laws, coefficients = ContactLaws(damping, friction), COEFFICIENTS._replace(restitution=0.7)
    system = HuntCrossleyContact(laws, coefficients)
    p_DP = (0.150, 0.0, -0.0826)  # Just into the cone wall on the −z side.
    V_WC = SpatialVelocity(w=[0.0, 0.003, 0.0], v=[0.06, 0.0, 0.0004])
    g = eval_geometry(p_DP, V_WC=V_WC)
    ctx = system.CreateDefaultContext()
    system.get_contact_geometry_input_port().FixValue(ctx, g)
    ctx.SetDiscreteState([0.07])  # The latched impact speed [m/s] (unused by the other laws).
    f = system.get_contact_force_output_port().Eval(ctx)
    assert g[G["penetration"]] > 0
    n_W = g[G["n_W"]]
    v_r = V_WC.Shift(g[G["p_WC"]] - chaser_pose(p_DP).translation()).translational()
    expected_F, expected_fn, expected_ft = contact_force(
        laws, coefficients, g[G["penetration"]], tuple(n_W), tuple(v_r), impact_speed=0.07
    )
    np.testing.assert_allclose(f[F["F_W"]], expected_F, rtol=1e-12, atol=1e-9)
    assert f[F["normal_force"]] == pytest.approx(expected_fn, rel=1e-12)
    assert f[F["friction_force"]] == pytest.approx(expected_ft, rel=1e-12, abs=1e-12)
    if friction == "none":
        assert f[F["friction_force"]] == 0.0
    if damping == "none":
        assert f[F["normal_force"]] == pytest.approx(K_C * g[G["penetration"]] ** 1.5)
