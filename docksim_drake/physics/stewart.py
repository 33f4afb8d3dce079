"""Kinematics of the HIL rig's 6-6 Stewart platform (hexapod): pure functions, no Drake systems.

Frames of the HIL rig (vector layouts as in `docksim_drake/physics/vectors.py`):

- ``H`` the hexapod base: z up, origin at the centre of the base-joint circle;
- ``Pl`` the moving platform: z up (at home), origin at the centre of the
  platform-joint circle.  The home pose is X_HPl = translation (0, 0, neutral_height).

Joint layout (rotary symmetric, the usual "crossed" 6-6 arrangement).  Angles are
measured about z from +x.  The base joints sit on a circle of radius ``base_radius`` in
three pairs centred at 0°, 120° and 240°, each pair at ±``base_half_angle`` about its
centre.  The platform joints sit on a circle of radius ``platform_radius`` in three
pairs centred at 60°, 180° and 300° (rotated 60° from the base pairs), at
±``platform_half_angle``.  Leg ``2k`` joins the base joint at 120°k − α_b to the
platform joint at 120°k − 60° + α_p; leg ``2k + 1`` joins the base joint at
120°k + α_b to the platform joint at 120°k + 60° − α_p.  So the two legs of a base
pair diverge to two different platform pairs, and every platform pair is reached from
two neighbouring base pairs: the legs, seen from above, form the familiar zig-zag
("crossed") pattern.  With the default geometry (below) the leg order, by base-joint
angle, is

    leg   base joint   platform joint
     0      −20°           −40°
     1      +20°           +40°
     2     100°            80°
     3     140°           160°
     4     220°           200°
     5     260°           280°

Each leg goes to the *nearest* joint of the neighbouring platform pair (20° away with
the defaults), the zig-zag of industrial hexapods.  Its Jacobian at home is well
conditioned (`scaled_condition_number` ≈ 5.7 for the defaults, below 8 over the
workspace).  The other pairings are no good: each base joint to the *far* joint of the
neighbouring pair makes legs 2k+1 and 2k+2 mirror images about the plane between them,
so they intersect; platform pairs not rotated from the base pairs put every leg in a
radial plane, and nothing resists a turn about z: singular.

Default geometry (`StewartGeometry()`, and `DEFAULT_STROKE`): public figures of a
mid-size hexapod of the class the thesis's Table 5.1 asks for (Bondoky 2014, §5.2.3:
300 mm travel per axis, a 30° rotation range): base radius 0.60 m, platform radius
0.35 m, joint pairs at ±20°, neutral height 0.80 m, leg stroke ±0.15 m about the
neutral leg length (0.853 m).

Velocities.  V_HPl = [w; v] is the platform's spatial velocity in H, expressed in H, at
the origin of Pl (Drake's order, `SpatialVelocityVector`).  A leg's rate is
l̇_i = u_i · (v + w × r_i) = (r_i × u_i) · w + u_i · v, with r_i = R_HPl p_PlA_i the
platform joint from the platform origin and u_i the leg's unit vector (base joint to
platform joint), both in H: the 6×6 Jacobian row i is [(r_i × u_i)ᵀ, u_iᵀ].

Hot path.  The `StewartPlatform` LeafSystem calls these kinematics 10 000 times per
simulated second, so the functions that take a ``pose`` work on plain floats, compiled
(docksim_drake/core/jit.py): a pose is the 7-tuple ``(qw, qx, qy, qz, x, y, z)`` of X_HPl (the
`PoseVector` layout) and a Jacobian is a row-major list (or float64 array) of 36 floats.
The `RigidTransform` functions (`inverse_kinematics`, `jacobian`, `forward_kinematics`)
wrap the same code, as do the servo's `servo_discretization` and `encoder_reading`.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import NamedTuple, Sequence

import numpy as np
from pydrake.math import RigidTransform

from docksim_drake.core.jit import njit
from docksim_drake.physics.vectors import pose_vector, rigid_transform, rotation_rows, unit_quaternion_product

DEFAULT_STROKE = 0.15  # [m] ± about the neutral leg length (default geometry's legs).


class StewartGeometryError(ValueError):
    """A StewartGeometry that cannot be built (the message names the field)."""


class WorkspaceError(ValueError):
    """A commanded platform path leaves the hexapod's workspace (the message says where)."""


@dataclass(frozen=True)
class StewartGeometry:
    """A 6-6 rotary-symmetric hexapod (see the module docstring for the joint layout)."""

    base_radius: float = 0.60  # [m] radius of the base-joint circle.
    platform_radius: float = 0.35  # [m] radius of the platform-joint circle.
    base_half_angle: float = math.radians(20.0)  # [rad] half the angle between a base pair's joints.
    platform_half_angle: float = math.radians(20.0)  # [rad] same for a platform pair.
    neutral_height: float = 0.80  # [m] height of Pl's origin above H's at home.

    def __post_init__(self):
        for name in ("base_radius", "platform_radius", "neutral_height"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise StewartGeometryError(f"{name} must be a positive length, got {value!r}")
        for name in ("base_half_angle", "platform_half_angle"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.0 < value < math.pi / 3.0):
                raise StewartGeometryError(
                    f"{name} must be in (0, 60°) so that the joint pairs do not overlap, got {value!r} rad"
                )

    @functools.cached_property
    def base_joints(self) -> np.ndarray:
        """p_HB_i: the six base joints in H, (6, 3) [m], in leg order."""
        return _circle_points(self.base_radius, _base_angles(self.base_half_angle))

    @functools.cached_property
    def platform_joints(self) -> np.ndarray:
        """p_PlA_i: the six platform joints in Pl, (6, 3) [m], in leg order."""
        return _circle_points(self.platform_radius, _platform_angles(self.platform_half_angle))

    @functools.cached_property
    def joints(self) -> tuple[tuple[float, float, float, float], ...]:
        """Per leg, (ax, ay, bx, by): the x, y of p_PlA_i and of p_HB_i as floats, the hot
        path's form (both joint circles lie in their frame's z = 0 plane)."""
        return tuple(
            (float(a[0]), float(a[1]), float(b[0]), float(b[1]))
            for a, b in zip(self.platform_joints, self.base_joints)
        )

    @functools.cached_property
    def joint_array(self) -> np.ndarray:
        """`joints` as a read-only (6, 4) float64 array, for the compiled kinematics."""
        array = np.array(self.joints, dtype=float)
        array.setflags(write=False)
        return array

    @property
    def home_pose(self) -> RigidTransform:
        """X_HPl at home: the platform level, neutral_height above the base."""
        return RigidTransform([0.0, 0.0, self.neutral_height])

    @functools.cached_property
    def neutral_leg_length(self) -> float:
        """The legs' length at home [m] (all six are equal by symmetry)."""
        return float(pose_leg_lengths(self.joints, tuple(pose_vector(self.home_pose).tolist()))[0])


def _base_angles(half_angle: float) -> list[float]:
    angles = []
    for k in range(3):
        c = 2.0 * math.pi * k / 3.0
        angles += [c - half_angle, c + half_angle]
    return angles


def _platform_angles(half_angle: float) -> list[float]:
    # Leg 2k to the pair centred 60° before base pair k, leg 2k+1 to the one 60° after.
    angles = []
    for k in range(3):
        c = 2.0 * math.pi * k / 3.0
        angles += [c - math.pi / 3.0 + half_angle, c + math.pi / 3.0 - half_angle]
    return angles


def _circle_points(radius: float, angles: Sequence[float]) -> np.ndarray:
    points = np.array([(radius * math.cos(a), radius * math.sin(a), 0.0) for a in angles])
    points.setflags(write=False)  # Cached on a frozen geometry: not to be edited.
    return points


# ---------------------------------------------------------------------------------------
# Hot-path kinematics, compiled (docksim_drake/core/jit.py).  The `*_into` and tuple forms
# are what the StewartPlatform's compiled update calls: `joints` a (6, 4) float64 array
# (`StewartGeometry.joint_array`), a pose a 7-tuple of floats, the Jacobian a float64
# array of 36, row-major.  The list-returning functions are the same code for Python
# callers, with `joints` as `StewartGeometry.joints` (or the array).


def _joint_array(joints) -> np.ndarray:
    return np.asarray(joints, dtype=float).reshape(6, 4)


def _pose_tuple(pose) -> tuple:
    return tuple(float(pose[i]) for i in range(7))


def pose_leg_lengths(joints, pose) -> list[float]:
    """Inverse kinematics: the six leg lengths [m] for the pose 7-tuple of X_HPl.

    ``joints`` is `StewartGeometry.joints`; the quaternion is normalised here.
    """
    lengths = np.empty(6)
    leg_lengths_into(lengths, _joint_array(joints), _pose_tuple(pose))
    return lengths.tolist()


@njit
def leg_lengths_into(lengths, joints, pose) -> None:
    """`pose_leg_lengths` into `lengths` (6)."""
    r00, r01, _, r10, r11, _, r20, r21, _ = rotation_rows(pose[0], pose[1], pose[2], pose[3])
    px, py, pz = pose[4], pose[5], pose[6]
    for i in range(6):  # Joints at z = 0 in Pl and in H.
        ax, ay, bx, by = joints[i, 0], joints[i, 1], joints[i, 2], joints[i, 3]
        sx = r00 * ax + r01 * ay + px - bx
        sy = r10 * ax + r11 * ay + py - by
        sz = r20 * ax + r21 * ay + pz
        lengths[i] = math.sqrt(sx * sx + sy * sy + sz * sz)


def pose_legs_and_jacobian(joints, pose) -> tuple[list[float], list[float]]:
    """The six leg lengths [m] and the Jacobian (row-major, 36 floats) at the pose 7-tuple
    of X_HPl: l̇ = J · V_HPl with V_HPl = [w; v] in H at the Pl origin."""
    lengths, J = np.empty(6), np.empty(36)
    legs_and_jacobian_into(lengths, J, _joint_array(joints), _pose_tuple(pose))
    return lengths.tolist(), J.tolist()


@njit
def legs_and_jacobian_into(lengths, J, joints, pose) -> None:
    """`pose_legs_and_jacobian` into `lengths` (6) and `J` (36)."""
    r00, r01, _, r10, r11, _, r20, r21, _ = rotation_rows(pose[0], pose[1], pose[2], pose[3])
    px, py, pz = pose[4], pose[5], pose[6]
    for i in range(6):  # Joints at z = 0 in Pl and in H.
        ax, ay, bx, by = joints[i, 0], joints[i, 1], joints[i, 2], joints[i, 3]
        rx = r00 * ax + r01 * ay
        ry = r10 * ax + r11 * ay
        rz = r20 * ax + r21 * ay
        sx, sy, sz = rx + px - bx, ry + py - by, rz + pz
        length = math.sqrt(sx * sx + sy * sy + sz * sz)
        k = 1.0 / length
        ux, uy, uz = sx * k, sy * k, sz * k
        lengths[i] = length
        j = 6 * i
        J[j], J[j + 1], J[j + 2] = ry * uz - rz * uy, rz * ux - rx * uz, rx * uy - ry * ux
        J[j + 3], J[j + 4], J[j + 5] = ux, uy, uz


def jacobian_times(J, V) -> list[float]:
    """J · V for a row-major 6×6 Jacobian (36 floats) and a 6-vector V: the legs' rates
    for the twist V."""
    v0, v1, v2, v3, v4, v5 = V
    return [
        J[i] * v0 + J[i + 1] * v1 + J[i + 2] * v2 + J[i + 3] * v3 + J[i + 4] * v4 + J[i + 5] * v5
        for i in range(0, 36, 6)
    ]


def solve6(J, b) -> np.ndarray:
    """x with J x = b for a row-major 6×6 J (36 floats or an array): LU with partial
    pivoting.  A singular J gives non-finite entries, never an exception."""
    x = np.empty(6)
    solve6_into(x, np.asarray(J, dtype=float).reshape(36), np.asarray(b, dtype=float))
    return x


@njit(error_model="numpy")
def solve6_into(x, J, b) -> None:
    """`solve6` into `x` (6): Gaussian elimination with partial pivoting on a copy of J
    (36, row-major); NaN when a pivot is exactly zero or not finite."""
    A = J.copy()
    for i in range(6):
        x[i] = b[i]
    for k in range(6):
        p = k
        big = abs(A[6 * k + k])
        for i in range(k + 1, 6):
            if abs(A[6 * i + k]) > big:
                p, big = i, abs(A[6 * i + k])
        if not (big > 0.0 and big < math.inf):
            x[:] = math.nan
            return
        if p != k:
            for j in range(6):
                A[6 * k + j], A[6 * p + j] = A[6 * p + j], A[6 * k + j]
            x[k], x[p] = x[p], x[k]
        pivot = A[6 * k + k]
        for i in range(k + 1, 6):
            m = A[6 * i + k] / pivot
            if m != 0.0:
                for j in range(k + 1, 6):
                    A[6 * i + j] -= m * A[6 * k + j]
                x[i] -= m * x[k]
    for k in range(5, -1, -1):
        total = x[k]
        for j in range(k + 1, 6):
            total -= A[6 * k + j] * x[j]
        x[k] = total / A[6 * k + k]


def apply_twist(pose, delta) -> tuple[float, ...]:
    """The pose 7-tuple of X_HPl moved by the twist increment ``delta`` = [Δθ; Δp] (in H, at
    the Pl origin): R ← exp(Δθ×) R (a rotation by the angle-axis vector Δθ, no Euler
    angles, no singularity), p ← p + Δp.  The quaternion is renormalised, with qw ≥ 0."""
    return apply_twist_tuple(_pose_tuple(pose), *(float(delta[i]) for i in range(6)))


@njit
def apply_twist_tuple(pose, tx, ty, tz, dpx, dpy, dpz) -> tuple:
    """`apply_twist` with the increment as six floats."""
    theta2 = tx * tx + ty * ty + tz * tz
    if theta2 < 1e-8:  # sin(θ/2)/θ by its series: exact to double precision here.
        c = 1.0 - theta2 / 8.0 + theta2 * theta2 / 384.0
        s = 0.5 - theta2 / 48.0 + theta2 * theta2 / 3840.0
    else:
        theta = math.sqrt(theta2)
        c = math.cos(0.5 * theta)
        s = math.sin(0.5 * theta) / theta
    dw, dx, dy, dz = c, s * tx, s * ty, s * tz
    qw, qx, qy, qz = pose[0], pose[1], pose[2], pose[3]
    # q ← q_Δ ⊗ q (the increment is expressed in H, so it multiplies from the left).
    w, x, y, z = unit_quaternion_product(dw, dx, dy, dz, qw, qx, qy, qz)
    return (w, x, y, z, pose[4] + dpx, pose[5] + dpy, pose[6] + dpz)


class PoseSolution(NamedTuple):
    """Forward kinematics on the hot path's floats (see `forward_kinematics_pose`)."""

    pose: tuple  # (qw, qx, qy, qz, x, y, z) of X_HPl.
    iterations: int  # Newton steps taken (0: the warm start already fitted).
    converged: bool  # max |l(pose) − l_measured| ≤ tolerance.
    residual: float  # max |l(pose) − l_measured| [m] at the returned pose.
    jacobian: list  # J at the returned pose (row-major, 36 floats): for the twist.


def forward_kinematics_pose(joints, lengths, pose, tolerance: float, max_iterations: int) -> PoseSolution:
    """Forward kinematics: the pose whose leg lengths are ``lengths``, by Newton-Raphson on
    the Jacobian, warm-started from the pose 7-tuple ``pose``.

    Each step solves J Δ = l_measured − l(pose) and moves the pose by the twist Δ
    (`apply_twist`).  It stops when the largest leg-length residual is ≤ ``tolerance``
    [m] (converged) or after ``max_iterations`` steps, or when J is singular (not
    converged; the last finite pose is returned).  The Jacobian at the returned pose
    comes with it, so that a caller gets the twist from the legs' rates with one solve.
    """
    J = np.empty(36)
    pose, iterations, converged, residual = forward_kinematics_into(
        J, _joint_array(joints), np.asarray(lengths, dtype=float), _pose_tuple(pose), float(tolerance), int(max_iterations)
    )
    return PoseSolution(pose, iterations, converged, residual, J.tolist())


@njit
def forward_kinematics_into(J, joints, lengths, pose, tolerance, max_iterations):
    """`forward_kinematics_pose`, the Jacobian at the returned pose into `J` (36):
    returns (pose, iterations, converged, residual)."""
    fitted = np.empty(6)
    e = np.empty(6)
    delta = np.empty(6)
    iterations = 0
    while True:
        legs_and_jacobian_into(fitted, J, joints, pose)
        residual = 0.0
        for i in range(6):
            e[i] = lengths[i] - fitted[i]
            a = abs(e[i])
            if a > residual or a != a:  # A NaN residual stays NaN (not converged).
                residual = a
        if residual <= tolerance:
            return pose, iterations, True, residual
        if iterations >= max_iterations:
            return pose, iterations, False, residual
        solve6_into(delta, J, e)
        if not math.isfinite(delta[0] + delta[1] + delta[2] + delta[3] + delta[4] + delta[5]):
            return pose, iterations, False, residual
        pose = apply_twist_tuple(pose, delta[0], delta[1], delta[2], delta[3], delta[4], delta[5])
        iterations += 1


# ---------------------------------------------------------------------------------------
# The same kinematics on Drake types, for callers off the hot path.


def inverse_kinematics(geometry: StewartGeometry, X_HPl: RigidTransform) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form inverse kinematics: the leg vectors s_i = p_HA_i − p_HB_i, (6, 3) in H
    [m] (from each base joint to its platform joint), and the leg lengths |s_i|, (6,) [m]."""
    p_HA = X_HPl.multiply(geometry.platform_joints.T).T
    s_H = p_HA - geometry.base_joints
    return s_H, np.linalg.norm(s_H, axis=1)


def jacobian(geometry: StewartGeometry, X_HPl: RigidTransform) -> np.ndarray:
    """The 6×6 Jacobian J at X_HPl: l̇ = J · V_HPl, V_HPl = [w; v] in H at the Pl origin."""
    return np.array(pose_legs_and_jacobian(geometry.joints, tuple(pose_vector(X_HPl).tolist()))[1]).reshape(6, 6)


def scaled_condition_number(geometry: StewartGeometry, X_HPl: RigidTransform) -> float:
    """Condition number of J with its angular columns multiplied by 1/platform_radius, so
    that rotations and translations are compared in one unit (a rotation of
    1/platform_radius rad moves the platform joints by about 1 m).  Infinite at a
    singular pose; the default geometry has ≈ 5.7 at home."""
    J = jacobian(geometry, X_HPl).copy()
    J[:, :3] /= geometry.platform_radius
    s = np.linalg.svd(J, compute_uv=False)
    return math.inf if s[-1] == 0.0 else float(s[0] / s[-1])


class ForwardKinematicsResult(NamedTuple):
    X_HPl: RigidTransform  # The platform pose found.
    iterations: int  # Newton steps taken.
    converged: bool  # Largest leg-length residual ≤ tolerance.
    residual: float  # Largest leg-length residual at X_HPl [m].


def forward_kinematics(
    geometry: StewartGeometry,
    lengths: Sequence[float],
    X_HPl_guess: RigidTransform,
    tolerance: float = 1e-9,
    max_iterations: int = 20,
) -> ForwardKinematicsResult:
    """Forward kinematics by warm-started Newton-Raphson (`forward_kinematics_pose`):
    the platform pose X_HPl whose legs have the lengths ``lengths`` [m], starting
    from ``X_HPl_guess``; ``tolerance`` [m] on the largest leg-length residual."""
    solution = forward_kinematics_pose(
        geometry.joints,
        [float(x) for x in lengths],
        tuple(pose_vector(X_HPl_guess).tolist()),
        tolerance,
        max_iterations,
    )
    return ForwardKinematicsResult(
        rigid_transform(np.array(solution.pose)), solution.iterations, solution.converged, solution.residual
    )


# ---------------------------------------------------------------------------------------
# Workspace.


def leg_length_limits(geometry: StewartGeometry, stroke: float) -> tuple[float, float]:
    """(l_min, l_max) [m]: the legs' stops at ± ``stroke`` about the neutral leg length."""
    if not stroke > 0.0:
        raise ValueError(f"stroke must be positive, got {stroke!r}")
    l0 = geometry.neutral_leg_length
    return l0 - stroke, l0 + stroke


def within_stroke(geometry: StewartGeometry, lengths: Sequence[float], stroke: float) -> bool:
    """True when every leg length is within the stroke (stops included)."""
    lo, hi = leg_length_limits(geometry, stroke)
    lengths = np.asarray(lengths, dtype=float)
    return bool(np.all((lengths >= lo) & (lengths <= hi)))


@dataclass(frozen=True)
class PathCheck:
    """What `check_path` found along a sampled platform path (SI units)."""

    ok: bool  # Every sample within every limit checked.
    min_stroke_margin: float  # [m] smallest distance of a leg from its stop (< 0: beyond it).
    worst_sample: int  # Sample index of min_stroke_margin.
    worst_leg: int  # Leg index of min_stroke_margin.
    leg_length_range: tuple[float, float]  # [m] shortest and longest leg length along the path.
    max_leg_speed: float  # [m/s] largest |l̇| (J · V) over the path; nan when no velocities.
    max_condition_number: float  # Largest `scaled_condition_number` along the path.
    message: str  # Empty when ok; otherwise the first violation, in words.

    def raise_if_outside(self) -> None:
        """Raise WorkspaceError with `message` unless ok."""
        if not self.ok:
            raise WorkspaceError(self.message)


def check_path(
    geometry: StewartGeometry,
    X_HPl_path: Sequence[RigidTransform],
    stroke: float,
    *,
    V_HPl_path: Sequence[Sequence[float]] | None = None,
    velocity_limit: float | None = None,
    max_condition_number: float | None = None,
    times: Sequence[float] | None = None,
) -> PathCheck:
    """Checks a sampled commanded path X_HPl(t) against the hexapod's workspace before a
    run: every leg within its stroke; with ``V_HPl_path`` (6-vectors [w; v] in H at the Pl
    origin) and ``velocity_limit`` [m/s], every leg rate J·V within the limit; with
    ``max_condition_number``, the path kept away from singular poses
    (`scaled_condition_number`).  ``times`` [s] only labels the first violation in the
    message.  Returns a PathCheck; call ``raise_if_outside()`` to refuse the path."""
    if len(X_HPl_path) == 0:
        raise ValueError("the path has no samples")
    if V_HPl_path is not None and len(V_HPl_path) != len(X_HPl_path):
        raise ValueError("V_HPl_path must have one velocity per pose")
    lo, hi = leg_length_limits(geometry, stroke)
    joints = geometry.joints

    def where(k: int) -> str:
        return f"sample {k}" + (f" (t = {float(times[k]):.6g} s)" if times is not None else "")

    message = ""
    min_margin, worst_sample, worst_leg = math.inf, -1, -1
    shortest, longest = math.inf, -math.inf
    max_speed = math.nan if V_HPl_path is None else 0.0
    max_cond = 0.0
    for k, X_HPl in enumerate(X_HPl_path):
        pose = tuple(pose_vector(X_HPl).tolist())
        lengths, J = pose_legs_and_jacobian(joints, pose)
        for i, length in enumerate(lengths):
            margin = min(length - lo, hi - length)
            if margin < min_margin:
                min_margin, worst_sample, worst_leg = margin, k, i
            if not message and margin < 0.0:
                message = (
                    f"leg {i} would be {length:.6f} m long at {where(k)}, outside its stroke "
                    f"[{lo:.6f}, {hi:.6f}] m by {-margin * 1e3:.3f} mm"
                )
        shortest, longest = min(shortest, min(lengths)), max(longest, max(lengths))
        if V_HPl_path is not None:
            rates = jacobian_times(J, [float(v) for v in V_HPl_path[k]])
            speed = max(abs(r) for r in rates)
            max_speed = max(max_speed, speed)
            if not message and velocity_limit is not None and speed > velocity_limit:
                i = max(range(6), key=lambda j: abs(rates[j]))
                message = (
                    f"leg {i} would move at {rates[i]:.6g} m/s at {where(k)}, beyond the leg "
                    f"velocity limit {velocity_limit:.6g} m/s"
                )
        if max_condition_number is not None:
            cond = scaled_condition_number(geometry, X_HPl)
            max_cond = max(max_cond, cond)
            if not message and not cond <= max_condition_number:
                message = (
                    f"the platform would pass near a singular pose at {where(k)}: scaled "
                    f"Jacobian condition number {cond:.4g} > {max_condition_number:.4g}"
                )
    if max_condition_number is None:
        max_cond = max(scaled_condition_number(geometry, X) for X in X_HPl_path)
    return PathCheck(
        ok=not message,
        min_stroke_margin=float(min_margin),
        worst_sample=worst_sample,
        worst_leg=worst_leg,
        leg_length_range=(float(shortest), float(longest)),
        max_leg_speed=float(max_speed),
        max_condition_number=float(max_cond),
        message=message,
    )


# ---------------------------------------------------------------------------------------
# The legs' servo and encoders.


def encoder_reading(lengths, resolution: float) -> list[float]:
    """What a leg encoder of step ``resolution`` [m] reads for the true ``lengths`` [m]: the
    nearest multiple of the step (halves round up); ``resolution`` 0 = exact."""
    resolution = float(resolution)
    return [encoder_value(float(x), resolution) for x in lengths]


@njit
def encoder_value(length: float, resolution: float) -> float:
    """`encoder_reading` of one length."""
    if resolution > 0.0:
        return resolution * math.floor(length / resolution + 0.5)
    return length


def servo_discretization(natural_frequency: float, damping_ratio: float, period: float) -> tuple[float, ...]:
    """Exact zero-order-hold discretisation of one leg's closed loop

        l̈ = ω_n² (l_cmd − l) − 2 ζ ω_n l̇,   ω_n = 2π · natural_frequency [Hz],

    at ``period`` [s]: x = (l, l̇), x_{k+1} = A_d x_k + B_d l_cmd,k with A_d = exp(A T)
    and B_d = (I − A_d)(1, 0)ᵀ (the input is held over the step; (l_cmd, 0) is the
    equilibrium).  Returns (a00, a01, a10, a11, b0, b1).

    The exponential is closed form: with σ = −ζ ω_n and N = A − σ I, N² = μ² I,
    μ² = (ζ² − 1) ω_n², so exp(A T) = e^{σT} (c I + s N), where c = cosh(μT) and
    s = sinh(μT)/μ (cos and sin for ζ < 1; their series near ζ = 1, so critical damping
    is not a special case).
    """
    if not natural_frequency > 0.0:
        raise ValueError(f"the servo natural frequency must be positive, got {natural_frequency!r} Hz")
    if not damping_ratio >= 0.0:
        raise ValueError(f"the servo damping ratio must be non-negative, got {damping_ratio!r}")
    if not period > 0.0:
        raise ValueError(f"the period must be positive, got {period!r} s")
    return servo_constants(float(natural_frequency), float(damping_ratio), float(period))


@njit
def servo_constants(natural_frequency: float, damping_ratio: float, period: float) -> tuple:
    """`servo_discretization` without the argument checks, for compiled callers."""
    w = 2.0 * math.pi * natural_frequency
    T = period
    q = (damping_ratio * damping_ratio - 1.0) * (w * T) ** 2  # (μT)², signed.
    if abs(q) < 1e-3:  # Series of cosh(√q) and sinh(√q)/√q: truncation < 1e-16.
        c = 1.0 + q / 2.0 + q * q / 24.0 + q**3 / 720.0 + q**4 / 40320.0
        s = T * (1.0 + q / 6.0 + q * q / 120.0 + q**3 / 5040.0 + q**4 / 362880.0)
    elif q > 0.0:
        x = math.sqrt(q)
        c, s = math.cosh(x), T * math.sinh(x) / x
    else:
        x = math.sqrt(-q)
        c, s = math.cos(x), T * math.sin(x) / x
    e = math.exp(-damping_ratio * w * T)
    zw = damping_ratio * w
    # N = A − σI = [[ζω, 1], [−ω², −ζω]].
    a00 = e * (c + s * zw)
    a01 = e * s
    a10 = -e * s * w * w
    a11 = e * (c - s * zw)
    return a00, a01, a10, a11, 1.0 - a00, -a10
