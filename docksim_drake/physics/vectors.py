"""Named layouts of the vector ports that carry poses, spatial velocities and wrenches.

Every diagram in docksim passes frames' kinematics and wrenches as plain vectors (cheap
to evaluate from Python, accepted by Drake's C++ primitives such as `Demultiplexer`,
`DiscreteTimeDelay` and `ZeroOrderHold`), laid out as Drake lays out the same objects:

- a pose X_AB is a 7-vector ``[qw, qx, qy, qz, x, y, z]``: the unit quaternion of R_AB
  and the position p_AB_A, the order of a free body's generalized positions;
- a spatial velocity V_AB_A is a 6-vector ``[wx, wy, wz, vx, vy, vz]`` (angular, then
  translational velocity of B's origin), the order of `SpatialVelocity.get_coeffs()`
  and of a free body's generalized velocities;
- a wrench (spatial force) F_Bo_A is a 6-vector ``[tx, ty, tz, fx, fy, fz]`` (torque
  about the point, then force), the order of `SpatialForce.get_coeffs()` and of a free
  body's generalized forces.

The `namedview`s below name the elements, so that no consumer indexes by number.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.containers import namedview
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RotationMatrix

from docksim_drake.core.jit import njit

PoseVector = namedview("PoseVector", ("qw", "qx", "qy", "qz", "x", "y", "z"))
SpatialVelocityVector = namedview("SpatialVelocityVector", ("wx", "wy", "wz", "vx", "vy", "vz"))
WrenchVector = namedview("WrenchVector", ("tx", "ty", "tz", "fx", "fy", "fz"))

POSE_SIZE = 7
VELOCITY_SIZE = 6
WRENCH_SIZE = 6
IDENTITY_POSE = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])


def pose_vector(X_AB: RigidTransform) -> np.ndarray:
    """The 7-vector [qw, qx, qy, qz, x, y, z] of X_AB (qw ≥ 0)."""
    q = X_AB.rotation().ToQuaternion().wxyz()
    if q[0] < 0.0:
        q = -q
    return np.concatenate((q, X_AB.translation()))


def rigid_transform(pose: np.ndarray) -> RigidTransform:
    """The RigidTransform of a pose 7-vector; the quaternion is normalised."""
    q = np.asarray(pose[:4], dtype=float)
    q = q / np.linalg.norm(q)
    return RigidTransform(RotationMatrix(Quaternion(q)), np.asarray(pose[4:7], dtype=float))


@njit
def rotation_rows(qw: float, qx: float, qy: float, qz: float) -> tuple:
    """R (row major, 9 floats) of the quaternion (w, x, y, z), normalised here: the
    hot-path form, with no numpy or Drake objects (compiled: docksim_drake/core/jit.py)."""
    s = 2.0 / (qw * qw + qx * qx + qy * qy + qz * qz)
    xx, yy, zz = s * qx * qx, s * qy * qy, s * qz * qz
    xy, xz, yz = s * qx * qy, s * qx * qz, s * qy * qz
    wx, wy, wz = s * qw * qx, s * qw * qy, s * qw * qz
    return (
        1.0 - yy - zz, xy - wz, xz + wy,
        xy + wz, 1.0 - xx - zz, yz - wx,
        xz - wy, yz + wx, 1.0 - xx - yy,
    )  # fmt: skip


@njit
def quaternion_product(aw, ax, ay, az, bw, bx, by, bz) -> tuple[float, float, float, float]:
    """The Hamilton product a ⊗ b of two quaternions (w, x, y, z): the rotation b, then a."""
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


@njit
def unit_quaternion_product(aw, ax, ay, az, bw, bx, by, bz) -> tuple[float, float, float, float]:
    """a ⊗ b normalised, with w ≥ 0 (the sign the poses of docksim_drake keep)."""
    w, x, y, z = quaternion_product(aw, ax, ay, az, bw, bx, by, bz)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if w < 0.0:
        n = -n
    return w / n, x / n, y / n, z / n


def quaternion_from_rows(r: tuple) -> tuple[float, float, float, float]:
    """The unit quaternion (w, x, y, z), w ≥ 0, of a row-major rotation matrix
    (Shepperd's method: no division by a small number)."""
    return quaternion_from_matrix(*(float(v) for v in r))


@njit
def quaternion_from_matrix(r00, r01, r02, r10, r11, r12, r20, r21, r22) -> tuple[float, float, float, float]:
    """`quaternion_from_rows` on the nine floats, for compiled callers."""
    trace = r00 + r11 + r22
    if trace >= max(r00, r11, r22):
        w = 0.5 * math.sqrt(max(0.0, 1.0 + trace))
        k = 0.25 / w
        q = (w, (r21 - r12) * k, (r02 - r20) * k, (r10 - r01) * k)
    elif r00 >= r11 and r00 >= r22:
        x = 0.5 * math.sqrt(max(0.0, 1.0 + r00 - r11 - r22))
        k = 0.25 / x
        q = ((r21 - r12) * k, x, (r01 + r10) * k, (r02 + r20) * k)
    elif r11 >= r22:
        y = 0.5 * math.sqrt(max(0.0, 1.0 - r00 + r11 - r22))
        k = 0.25 / y
        q = ((r02 - r20) * k, (r01 + r10) * k, y, (r12 + r21) * k)
    else:
        z = 0.5 * math.sqrt(max(0.0, 1.0 - r00 - r11 + r22))
        k = 0.25 / z
        q = ((r10 - r01) * k, (r02 + r20) * k, (r12 + r21) * k, z)
    return q if q[0] >= 0.0 else (-q[0], -q[1], -q[2], -q[3])


class VectorLayout:
    """The named layout of a vector port built of named groups, e.g.
    ``[("penetration", 1), ("p_WC", 3)]``.

    ``layout.View`` is the `namedview` of its elements (a group of size 3 named
    ``p_WC`` has the elements ``p_WC_x``, ``p_WC_y``, ``p_WC_z``; of size 4,
    ``_w, _x, _y, _z``; of size 6, ``_0`` … ``_5``); ``layout["p_WC"]`` is the group's
    index (an int for a size-1 group, else a slice), for logged arrays:
    ``log[:, layout["p_WC"]]``."""

    _SUFFIXES = {3: ("x", "y", "z"), 4: ("w", "x", "y", "z")}

    def __init__(self, name: str, groups):
        self.name = name
        self.groups = tuple((str(g), int(n)) for g, n in groups)
        self._index = {}
        fields = []
        start = 0
        for group, n in self.groups:
            if group in self._index:
                raise ValueError(f"{name}: duplicate group {group!r}")
            self._index[group] = start if n == 1 else slice(start, start + n)
            if n == 1:
                fields.append(group)
            else:
                suffixes = self._SUFFIXES.get(n, tuple(str(i) for i in range(n)))
                fields.extend(f"{group}_{s}" for s in suffixes)
            start += n
        self.size = start
        self.View = namedview(name, fields)

    def __getitem__(self, group: str):
        return self._index[group]

    def __contains__(self, group: str) -> bool:
        return group in self._index

    def names(self) -> tuple[str, ...]:
        return tuple(g for g, _ in self.groups)


FRAME_KINEMATICS = VectorLayout("FrameKinematics", [("quaternion", 4), ("position", 3), ("w", 3), ("v", 3)])
"""Pose and spatial velocity of a frame A in W, 13 numbers: X_WA as a PoseVector
(quaternion (w, x, y, z), then p_WA), then V_WA as a SpatialVelocityVector (w_WA, then
v_WA of A's origin), all in W: the layout of a free body's (q, v) in a
MultibodyPlant's state."""
