"""Calc-level tests of the two systems of `docksim verify`'s friction case:
DrivenSlide (the prescribed slide round the docking-cylinder wall) and ContactWork
(the work the contact force removes)."""

import math

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from docksim_drake.systems.contact_work import ContactWork, removed_power
from docksim_drake.systems.driven_slide import SLIDE_PARAMETERS, DrivenSlide, slide_angle, slide_speed
from docksim_drake.systems.hunt_crossley_contact import CONTACT_FORCE as F
from docksim_drake.physics.vectors import FRAME_KINEMATICS as K
from docksim_drake.physics.vectors import pose_vector, rigid_transform

X_WT = RigidTransform(RollPitchYaw(0.0, math.pi, 0.0), [0.3, -0.2, 0.1])
X_TD = RigidTransform([0.860, 0.0, 0.0])
R_WC = (X_WT @ X_TD).rotation() @ RotationMatrix.MakeYRotation(math.pi)
P_CP = np.array([1.977, 0.0, 0.0])
PARAMETERS = [0.0225, 0.0100, 1.25e-3, 1.0]  # x_D, ρ, s_max, t_ramp.


def _probe_at(slide, context, t):
    context.SetTime(t)
    k = slide.get_probe_kinematics_output_port().Eval(context)
    X_WC = rigid_transform(k[K["quaternion"].start : K["position"].stop])
    X_WD = X_WT @ X_TD
    return X_WD.inverse() @ (X_WC @ P_CP), X_WD.rotation().inverse() @ k[K["v"]], k


def test_slide_speed_and_angle_are_the_ramp_and_its_integral():
    s_max, t_ramp, rho = 2.0e-3, 0.5, 0.01
    t = np.linspace(0.0, 1.5, 301)
    np.testing.assert_allclose(slide_speed(t, s_max, t_ramp), s_max * np.clip(t / t_ramp, 0.0, 1.0), rtol=0, atol=1e-18)
    phi = np.array([slide_angle(tt, rho, s_max, t_ramp) for tt in t])
    # dφ/dt = s/ρ everywhere, the two pieces meeting at t_ramp.
    mid = 0.5 * (t[1:] + t[:-1])
    np.testing.assert_allclose(np.diff(phi) / np.diff(t), slide_speed(mid, s_max, t_ramp) / rho, rtol=1e-9, atol=1e-12)
    assert slide_angle(t_ramp, rho, s_max, t_ramp) == pytest.approx(0.5 * s_max * t_ramp / rho, rel=1e-15)


def test_driven_slide_puts_the_tip_on_its_circle_at_the_slip_speed():
    slide = DrivenSlide(X_WT, X_TD, R_WC, P_CP, PARAMETERS)
    context = slide.CreateDefaultContext()
    x_D, rho, s_max, t_ramp = PARAMETERS
    for t in (0.0, 0.3, 1.0, 1.7):
        p_DP, v_D, k = _probe_at(slide, context, t)
        phi = slide_angle(t, rho, s_max, t_ramp)
        np.testing.assert_allclose(p_DP, [x_D, rho * math.cos(phi), rho * math.sin(phi)], atol=1e-12)
        np.testing.assert_array_equal(k[K["w"]], np.zeros(3))  # No rotation: P moves with v_WC.
        s = slide_speed(t, s_max, t_ramp)
        assert np.linalg.norm(v_D) == pytest.approx(s, abs=1e-15)
        assert v_D[0] == 0.0 and abs(v_D[1:] @ p_DP[1:]) < 1e-15  # Tangential to the circle.
        if s > 0.0:
            assert p_DP[1] * v_D[2] - p_DP[2] * v_D[1] > 0.0  # Counter-clockwise about +x_D: φ grows.
        np.testing.assert_allclose(k[K["quaternion"]], pose_vector(RigidTransform(R_WC, [0, 0, 0]))[:4], atol=1e-15)
    drogue = slide.get_drogue_kinematics_output_port().Eval(context)
    np.testing.assert_array_equal(drogue, np.concatenate((pose_vector(X_WT), np.zeros(6))))


def test_driven_slide_reads_its_path_from_the_context():
    slide = DrivenSlide(X_WT, X_TD, R_WC, P_CP, PARAMETERS)
    context = slide.CreateDefaultContext()
    np.testing.assert_array_equal(slide.GetParams(context), PARAMETERS)
    wider = list(PARAMETERS)
    wider[SLIDE_PARAMETERS["rho"]] = 0.02
    wider[SLIDE_PARAMETERS["x_D"]] = 0.1
    slide.SetParams(context, wider)
    p_DP, _, _ = _probe_at(slide, context, 0.0)
    np.testing.assert_allclose(p_DP, [0.1, 0.02, 0.0], atol=1e-12)
    p_DP, _, _ = _probe_at(slide, slide.CreateDefaultContext(), 0.0)  # A fresh context has the defaults.
    np.testing.assert_allclose(p_DP, [0.0225, 0.01, 0.0], atol=1e-12)
    with pytest.raises(ValueError):
        DrivenSlide(X_WT, X_TD, R_WC, P_CP, PARAMETERS[:3])
    with pytest.raises(ValueError):
        DrivenSlide(X_WT, X_TD, R_WC, P_CP, [0.0225, 0.0, 1e-3, 1.0])


def _kinematics(p, w, v):
    k = np.zeros(K.size)
    k[K["quaternion"]] = [1.0, 0.0, 0.0, 0.0]
    k[K["position"]], k[K["w"]], k[K["v"]] = p, w, v
    return k


def test_removed_power_is_minus_force_dot_relative_velocity_at_the_contact_point():
    p_WC = np.array([1.0, 2.0, 3.0])
    F_W = np.array([0.5, -2.0, 4.0])
    probe = _kinematics([0.0, 2.0, 3.0], [0.0, 0.0, 0.3], [0.1, 0.0, 0.0])  # w × (1, 0, 0) = (0, 0.3, 0).
    drogue = _kinematics([1.0, 2.0, 0.0], [0.2, 0.0, 0.0], [0.0, 0.0, -0.05])  # w × (0, 0, 3) = (0, -0.6, 0).
    v_r = np.array([0.1, 0.3, 0.0]) - np.array([0.0, -0.6, -0.05])
    assert removed_power(F_W, p_WC, probe, drogue) == pytest.approx(-F_W @ v_r, rel=1e-15)
    # Friction opposing the slip removes energy; the same force with the slip reversed adds it.
    assert removed_power(-v_r, p_WC, probe, drogue) == pytest.approx(v_r @ v_r) and v_r @ v_r > 0.0
    assert removed_power(v_r, p_WC, probe, drogue) < 0.0


def test_contact_work_integrates_the_removed_power_from_zero():
    work = ContactWork()
    context = work.CreateDefaultContext()
    assert work.get_work_output_port().Eval(context)[0] == 0.0  # A fresh context has done no work.
    force = np.zeros(F.size)
    force[F["F_W"]] = [0.0, -3.0, 0.0]
    force[F["p_WC"]] = [1.0, 0.0, 0.0]
    probe = _kinematics([0.0, 0.0, 0.0], [0.0, 0.0, 0.5], [0.0, 0.0, 0.0])  # P at C moves at (0, 0.5, 0).
    drogue = _kinematics([5.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.1, 0.0])
    work.get_input_port(0).FixValue(context, force)
    work.GetInputPort("probe_kinematics").FixValue(context, probe)
    work.GetInputPort("drogue_kinematics").FixValue(context, drogue)
    derivatives = work.EvalTimeDerivatives(context).CopyToVector()
    assert derivatives[0] == pytest.approx(3.0 * (0.5 - 0.1), rel=1e-15)
    context.SetContinuousState([0.25])
    assert work.get_work_output_port().Eval(context)[0] == 0.25
