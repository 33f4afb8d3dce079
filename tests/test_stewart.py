"""The hexapod's kinematics, workspace and servo discretisation (docksim_drake/physics/stewart.py)."""

import math
import warnings

import numpy as np
import pytest
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from docksim_drake.physics import stewart as st
from docksim_drake.physics.vectors import pose_vector, rigid_transform

GEOMETRY = st.StewartGeometry()  # Base 0.60 m, platform 0.35 m, pairs ±20°, neutral height 0.80 m.
STROKE = st.DEFAULT_STROKE  # ±0.15 m.


def pose7(X: RigidTransform) -> tuple:
    return tuple(pose_vector(X).tolist())


def random_pose(rng, max_translation=0.12, max_angle=math.radians(15.0)) -> RigidTransform:
    axis = rng.normal(size=3)
    R = RotationMatrix(AngleAxis(rng.uniform(0.0, max_angle), axis / np.linalg.norm(axis)))
    return RigidTransform(R, [0.0, 0.0, GEOMETRY.neutral_height] + rng.uniform(-max_translation, max_translation, 3))


def random_workspace_poses(n, seed=0):
    rng = np.random.default_rng(seed)
    poses = []
    while len(poses) < n:
        X = random_pose(rng)
        if st.within_stroke(GEOMETRY, st.inverse_kinematics(GEOMETRY, X)[1], STROKE):
            poses.append(X)
    return poses


def rotation_angle(R_AB: RotationMatrix) -> float:
    return abs(R_AB.ToAngleAxis().angle())


# -- Geometry ------------------------------------------------------------------------------


def test_joint_layout_is_the_documented_crossed_pattern():
    base = np.degrees(np.arctan2(GEOMETRY.base_joints[:, 1], GEOMETRY.base_joints[:, 0]))
    platform = np.degrees(np.arctan2(GEOMETRY.platform_joints[:, 1], GEOMETRY.platform_joints[:, 0]))
    np.testing.assert_allclose(np.mod(base, 360.0), [340, 20, 100, 140, 220, 260], atol=1e-12)
    np.testing.assert_allclose(np.mod(platform, 360.0), [320, 40, 80, 160, 200, 280], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(GEOMETRY.base_joints, axis=1), 0.60, atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(GEOMETRY.platform_joints, axis=1), 0.35, atol=1e-15)
    assert np.all(GEOMETRY.base_joints[:, 2] == 0.0) and np.all(GEOMETRY.platform_joints[:, 2] == 0.0)
    # Each leg goes to the nearest joint of the neighbouring platform pair: 60° − α_b − α_p.
    separation = np.mod(platform - base + 180.0, 360.0) - 180.0
    np.testing.assert_allclose(np.abs(separation), 20.0, atol=1e-12)
    # The two legs of a base pair go to different platform pairs (centred at 60°, 180°, 300°).
    pairs = np.round(np.mod(platform - 60.0, 360.0) / 120.0) % 3
    assert [int(c) for c in pairs] == [2, 0, 0, 1, 1, 2]


def test_neutral_leg_length_matches_the_closed_form():
    g = GEOMETRY
    angle = math.pi / 3.0 - g.base_half_angle - g.platform_half_angle
    expected = math.sqrt(
        g.base_radius**2 + g.platform_radius**2 - 2 * g.base_radius * g.platform_radius * math.cos(angle)
        + g.neutral_height**2
    )
    assert g.neutral_leg_length == pytest.approx(expected, rel=1e-15)
    _, lengths = st.inverse_kinematics(g, g.home_pose)
    np.testing.assert_allclose(lengths, expected, rtol=1e-15)


@pytest.mark.parametrize(
    "field, value",
    [("base_radius", 0.0), ("platform_radius", -0.1), ("neutral_height", math.nan),
     ("base_half_angle", 0.0), ("platform_half_angle", math.radians(60.0))],
)  # fmt: skip
def test_invalid_geometry_names_the_field(field, value):
    with pytest.raises(st.StewartGeometryError, match=field):
        st.StewartGeometry(**{field: value})


def test_jacobian_is_well_conditioned_at_home_and_over_the_workspace():
    assert st.scaled_condition_number(GEOMETRY, GEOMETRY.home_pose) == pytest.approx(5.72, abs=0.01)
    worst = max(st.scaled_condition_number(GEOMETRY, X) for X in random_workspace_poses(200, seed=3))
    assert worst < 10.0


def test_workspace_covers_the_thesis_table_5_1_envelope_at_home_attitude():
    # Thesis Table 5.1: 300 mm of travel along each axis, a 30° rotation range.
    for axis in range(3):
        for sign in (-1.0, 1.0):
            p = np.array([0.0, 0.0, GEOMETRY.neutral_height])
            p[axis] += sign * 0.150
            assert st.within_stroke(GEOMETRY, st.inverse_kinematics(GEOMETRY, RigidTransform(p))[1], STROKE)
            rpy = np.zeros(3)
            rpy[axis] = sign * math.radians(15.0)
            X = RigidTransform(RollPitchYaw(rpy), [0.0, 0.0, GEOMETRY.neutral_height])
            assert st.within_stroke(GEOMETRY, st.inverse_kinematics(GEOMETRY, X)[1], STROKE)


# -- Inverse kinematics and Jacobian ----------------------------------------------------------


def test_inverse_kinematics_leg_vectors_join_the_joints():
    X = RigidTransform(RollPitchYaw(0.1, -0.05, 0.2), [0.05, -0.03, 0.85])
    s_H, lengths = st.inverse_kinematics(GEOMETRY, X)
    for i in range(6):
        p_HA = X @ GEOMETRY.platform_joints[i]
        np.testing.assert_allclose(s_H[i], p_HA - GEOMETRY.base_joints[i], atol=1e-15)
        assert lengths[i] == pytest.approx(np.linalg.norm(p_HA - GEOMETRY.base_joints[i]), rel=1e-15)
    # The float hot path agrees with the RigidTransform form.
    np.testing.assert_allclose(st.pose_leg_lengths(GEOMETRY.joints, pose7(X)), lengths, rtol=1e-15)


def test_jacobian_matches_finite_differences():
    rng = np.random.default_rng(1)
    for X in random_workspace_poses(20, seed=1):
        J = st.jacobian(GEOMETRY, X)
        V = rng.normal(size=6)  # [w; v] in H at the Pl origin.
        w, v = V[:3], V[3:]
        h = 1e-6

        def moved(eps):
            # Rotate about H's axes (w is in H), translate the Pl origin: an independent
            # construction with Drake types, not st.apply_twist.
            R = RotationMatrix(AngleAxis(eps * np.linalg.norm(w), w / np.linalg.norm(w))) @ X.rotation()
            return RigidTransform(R, X.translation() + eps * v)

        l_dot = (st.inverse_kinematics(GEOMETRY, moved(h))[1] - st.inverse_kinematics(GEOMETRY, moved(-h))[1]) / (2 * h)
        np.testing.assert_allclose(J @ V, l_dot, atol=1e-8 * np.linalg.norm(V))
        np.testing.assert_allclose(st.jacobian_times(J.ravel().tolist(), V.tolist()), J @ V, atol=1e-15)


def test_apply_twist_is_a_rotation_about_h_and_a_translation():
    X = RigidTransform(RollPitchYaw(0.3, -0.2, 0.1), [0.1, 0.2, 0.9])
    for delta in ([0.2, -0.1, 0.3, 0.01, 0.02, -0.03], [3e-5, 2e-5, -4e-5, 1e-6, 0.0, 0.0], [0.0] * 6):
        w = np.array(delta[:3])
        angle = np.linalg.norm(w)
        R_delta = RotationMatrix(AngleAxis(angle, w / angle)) if angle > 0 else RotationMatrix()
        expected = RigidTransform(R_delta @ X.rotation(), X.translation() + delta[3:])
        got = st.apply_twist(pose7(X), delta)
        np.testing.assert_allclose(got, pose_vector(expected), atol=1e-15)
        assert got[0] >= 0.0 and math.isclose(np.linalg.norm(got[:4]), 1.0, abs_tol=1e-15)
    # The small-angle series and the closed form meet at the switch (θ² = 1e-8).
    below, above = (1e-4 * (1 - 1e-9), 0.0, 0.0, 0, 0, 0), (1e-4 * (1 + 1e-9), 0.0, 0.0, 0, 0, 0)
    np.testing.assert_allclose(st.apply_twist(pose7(X), below), st.apply_twist(pose7(X), above), atol=1e-12)


# -- Forward kinematics -------------------------------------------------------------------------


def test_forward_kinematics_round_trip_over_1000_workspace_poses():
    worst_p = worst_angle = 0.0
    for X in random_workspace_poses(1000, seed=2):
        _, lengths = st.inverse_kinematics(GEOMETRY, X)
        result = st.forward_kinematics(GEOMETRY, lengths, GEOMETRY.home_pose, tolerance=1e-12, max_iterations=50)
        assert result.converged and result.residual <= 1e-12
        worst_p = max(worst_p, np.linalg.norm(result.X_HPl.translation() - X.translation()))
        worst_angle = max(worst_angle, rotation_angle(result.X_HPl.rotation().inverse() @ X.rotation()))
    assert worst_p < 1e-9
    assert worst_angle < 1e-9


def smooth_path(duration, rate_hz=10_000.0):
    """X_HPl(t): 0.1 m/s along a tilted line (the thesis's approach speed) and 5°/s about a
    tilted axis, plus a slow 2 cm, 3° weave; sampled at the HIL loop rate."""
    t = np.arange(0.0, duration, 1.0 / rate_hz)
    direction = np.array([0.6, -0.5, 0.6]) / np.linalg.norm([0.6, -0.5, 0.6])
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    for tk in t:
        p = [0.0, 0.0, GEOMETRY.neutral_height] + 0.1 * (tk - duration / 2) * direction
        p[1] += 0.02 * math.sin(2.0 * tk)
        R = RotationMatrix(AngleAxis(math.radians(5.0) * tk, axis)) @ RotationMatrix.MakeXRotation(
            math.radians(3.0) * math.sin(3.0 * tk)
        )
        yield RigidTransform(R, p)


def test_warm_started_forward_kinematics_needs_at_most_three_iterations_on_a_smooth_path():
    joints = GEOMETRY.joints
    path = smooth_path(1.0)
    X0 = next(path)
    pose = pose7(X0)
    iterations = []
    for X in path:
        lengths = st.pose_leg_lengths(joints, pose7(X))
        solution = st.forward_kinematics_pose(joints, lengths, pose, 1e-9, 10)
        assert solution.converged
        iterations.append(solution.iterations)
        pose = solution.pose
    assert max(iterations) <= 3
    assert len(iterations) == 9999
    # The Jacobian comes at the returned pose (for the twist from the legs' rates).
    np.testing.assert_allclose(
        np.reshape(solution.jacobian, (6, 6)), st.jacobian(GEOMETRY, rigid_transform(np.array(pose))), atol=1e-15
    )


def test_forward_kinematics_reports_non_convergence():
    X = RigidTransform(RollPitchYaw(0.1, 0.1, 0.1), [0.1, 0.0, 0.85])
    _, lengths = st.inverse_kinematics(GEOMETRY, X)
    capped = st.forward_kinematics(GEOMETRY, lengths, GEOMETRY.home_pose, tolerance=1e-12, max_iterations=1)
    assert not capped.converged and capped.iterations == 1 and capped.residual > 1e-12
    bad = st.forward_kinematics(GEOMETRY, [math.nan] * 6, GEOMETRY.home_pose)
    assert not bad.converged and np.all(np.isfinite(bad.X_HPl.GetAsMatrix34()))


def test_solve6_agrees_with_numpy():
    rng = np.random.default_rng(4)
    A = rng.normal(size=(6, 6))
    b = rng.normal(size=6)
    np.testing.assert_allclose(st.solve6(A.ravel().tolist(), b.tolist()), np.linalg.solve(A, b), rtol=1e-12)
    with warnings.catch_warnings():  # numpy may warn of the invalid value.
        warnings.simplefilter("ignore", RuntimeWarning)
        assert not np.all(np.isfinite(st.solve6(np.zeros(36), b)))  # Singular: non-finite, no exception.


# -- Workspace ---------------------------------------------------------------------------------


def test_leg_length_limits_and_within_stroke():
    lo, hi = st.leg_length_limits(GEOMETRY, STROKE)
    assert (lo, hi) == (GEOMETRY.neutral_leg_length - 0.15, GEOMETRY.neutral_leg_length + 0.15)
    assert st.within_stroke(GEOMETRY, [lo, hi, lo, hi, lo, hi], STROKE)
    assert not st.within_stroke(GEOMETRY, [lo] * 5 + [hi + 1e-9], STROKE)
    with pytest.raises(ValueError, match="stroke"):
        st.leg_length_limits(GEOMETRY, 0.0)


def test_check_path_accepts_a_path_inside_and_refuses_one_that_leaves():
    inside = list(smooth_path(0.5, rate_hz=100.0))
    check = st.check_path(GEOMETRY, inside, STROKE)
    assert check.ok and check.message == "" and check.min_stroke_margin > 0.0
    assert 5.0 < check.max_condition_number < 10.0 and math.isnan(check.max_leg_speed)
    check.raise_if_outside()  # No error.

    # Rising 0.2 m in 1 s: the legs pass their upper stop (neutral + 0.15 m) part way.
    times = np.linspace(0.0, 1.0, 101)
    rising = [RigidTransform([0.0, 0.0, GEOMETRY.neutral_height + 0.2 * t]) for t in times]
    check = st.check_path(GEOMETRY, rising, STROKE, times=times)
    assert not check.ok and check.min_stroke_margin < 0.0 and check.worst_sample == 100
    first = next(
        k for k, X in enumerate(rising) if not st.within_stroke(GEOMETRY, st.inverse_kinematics(GEOMETRY, X)[1], STROKE)
    )
    assert f"sample {first} (t = {times[first]:.6g} s)" in check.message and "outside its stroke" in check.message
    with pytest.raises(st.WorkspaceError, match="outside its stroke"):
        check.raise_if_outside()


def test_check_path_leg_velocity_and_conditioning():
    X = [GEOMETRY.home_pose] * 3
    V = [[0.0, 0.0, 0.0, 0.0, 0.0, 0.3]] * 3  # 0.3 m/s straight up.
    check = st.check_path(GEOMETRY, X, STROKE, V_HPl_path=V, velocity_limit=0.2)
    expected_speed = 0.3 * GEOMETRY.neutral_height / GEOMETRY.neutral_leg_length
    assert check.max_leg_speed == pytest.approx(expected_speed, rel=1e-12)
    assert not check.ok and "velocity limit" in check.message
    assert st.check_path(GEOMETRY, X, STROKE, V_HPl_path=V, velocity_limit=0.3).ok
    tight = st.check_path(GEOMETRY, X, STROKE, max_condition_number=5.0)
    assert not tight.ok and "singular" in tight.message


# -- Servo discretisation ----------------------------------------------------------------------


def expm_taylor(A, terms=30):
    """exp(A) by its Taylor series (fine for the small ‖A T‖ of one period): an
    independent check of the closed form."""
    result = np.eye(2)
    term = np.eye(2)
    for k in range(1, terms):
        term = term @ A / k
        result = result + term
    return result


@pytest.mark.parametrize("zeta", [0.0, 0.3, 0.7, 1.0 - 1e-7, 1.0, 1.0 + 1e-7, 1.02, 2.0])
@pytest.mark.parametrize("f_n", [20.0, 100.0, 400.0])
def test_servo_discretization_is_the_matrix_exponential(zeta, f_n):
    T = 1e-4
    w = 2 * math.pi * f_n
    A = np.array([[0.0, 1.0], [-w * w, -2.0 * zeta * w]])
    a00, a01, a10, a11, b0, b1 = st.servo_discretization(f_n, zeta, T)
    expected = expm_taylor(A * T)
    np.testing.assert_allclose([[a00, a01], [a10, a11]], expected, rtol=1e-13, atol=1e-16 * w * w)
    # Zero-order hold: B_d = ∫ exp(Aτ) dτ B = A⁻¹ (A_d − I) B.
    B_d = np.linalg.solve(A, (expected - np.eye(2)) @ [0.0, w * w])
    np.testing.assert_allclose([b0, b1], B_d, rtol=1e-9, atol=1e-15)


def test_servo_discretization_rejects_bad_values():
    with pytest.raises(ValueError, match="natural frequency"):
        st.servo_discretization(0.0, 0.7, 1e-4)
    with pytest.raises(ValueError, match="damping"):
        st.servo_discretization(100.0, -0.1, 1e-4)
    with pytest.raises(ValueError, match="period"):
        st.servo_discretization(100.0, 0.7, 0.0)


def test_encoder_reading_is_the_nearest_step():
    resolution = 1e-6
    rng = np.random.default_rng(5)
    lengths = 0.85 + rng.uniform(-0.1, 0.1, 1000)
    read = np.array(st.encoder_reading(lengths, resolution))
    steps = read / resolution
    np.testing.assert_allclose(steps, np.round(steps), rtol=0, atol=1e-6)  # Whole steps.
    assert np.all(np.abs(read - lengths) <= resolution / 2 * (1 + 1e-9))
    assert st.encoder_reading([1.25, -1.25], 0.5) == [1.5, -1.0]  # Halves round up.
    assert st.encoder_reading(list(lengths), 0.0) == list(lengths)  # 0 = exact.
