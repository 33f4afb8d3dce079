"""The HIL rig's compliant drogue mount (docs/physics.md §10.4, "On the rig"): the
hardware drogue, of mass m_d and principal moments I about D, on a 6-DOF spring-damper
to the sensor, which is fixed in the lab.

The mount's deflection is the drogue frame D' relative to its rest pose D (X_LD, fixed
in the lab): a translation u and small rotation angles θ (roll-pitch-yaw about D's axes),
both in D's axes.  The drogue is driven by the contact's wrench on it and held by the
mount, axis by axis,

    m_d ü = F_c − K u − C u̇,        I θ̈ = τ_c − K_θ θ − C_θ θ̇,

(F_c, τ_c the contact's force and its moment about D' in D's axes, the gyroscopic and
second-order terms of the angles left out), and the sensor carries the mount's reaction
K u + C u̇, K_θ θ + C_θ θ̇ at D.  One loop period h is a semi-implicit (symplectic) Euler
step with the contact's wrench of the step held: u̇ ← u̇ + h ü, u ← u + h u̇.  At 10 kHz
a 50 Hz mount is resolved to (ωh)²/24 ≈ 4·10⁻⁵ in frequency, a 200 Hz contact to 7·10⁻⁴.

The pure functions here are the mount's one implementation: the modular diagram's
HardwareMount system (systems/hardware_mount.py) and the fused rig loop both call them.
"""

from __future__ import annotations

import math

import numpy as np

from docksim_drake.core.jit import njit
from docksim_drake.physics.vectors import VectorLayout, quaternion_product, rotation_rows

MOUNT_PARAMETERS = VectorLayout(
    "HardwareMountParameters",
    [
        ("mass", 1),  # m_d [kg].
        ("inertia", 3),  # Principal moments about D, D's axes [kg m²].
        ("stiffness", 3),  # K along x_D, y_D, z_D [N/m].
        ("damping", 3),  # C [N s/m].
        ("torsional_stiffness", 3),  # K_θ about x_D, y_D, z_D [N m/rad].
        ("torsional_damping", 3),  # C_θ [N m s/rad].
        ("X_LD", 7),  # The drogue's rest pose in the lab, a PoseVector.
        ("p_LS", 3),  # The sensor frame's origin in the lab [m].
    ],
)
MOUNT_STATE = VectorLayout("HardwareMountState", [("u", 3), ("theta", 3), ("u_dot", 3), ("theta_dot", 3)])

_M = MOUNT_PARAMETERS
_Q = _M["X_LD"].start
_P = _Q + 4
_S = _M["p_LS"].start
_I = _M["inertia"].start
_K = _M["stiffness"].start
_C = _M["damping"].start
_KT = _M["torsional_stiffness"].start
_CT = _M["torsional_damping"].start


def mount_parameters(mount, X_LD_pose, p_LS) -> np.ndarray:
    """MOUNT_PARAMETERS of a scenario's `drogue.mount` (scenario.DrogueMount) with the
    drogue's rest pose in the lab (a PoseVector) and the sensor's origin."""
    return np.concatenate(
        (
            [mount.mass], mount.inertia, mount.stiffness, mount.damping, mount.torsional_stiffness, mount.torsional_damping,
            np.asarray(X_LD_pose, dtype=float), np.asarray(p_LS, dtype=float),
        )
    ).astype(float)  # fmt: skip


@njit
def _rpy_quaternion(roll, pitch, yaw) -> tuple[float, float, float, float]:
    """The quaternion of R = Rz(yaw) Ry(pitch) Rx(roll) (Drake's RollPitchYaw)."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (
        cy * cp * cr + sy * sp * sr,
        cy * cp * sr - sy * sp * cr,
        cy * sp * cr + sy * cp * sr,
        sy * cp * cr - cy * sp * sr,
    )


@njit
def mount_drogue_kinematics_into(out, state, p) -> None:
    """The deflected drogue D' in the lab as FRAME_KINEMATICS (its pose, and its angular
    velocity and its origin's velocity in L) from the mount's `state`."""
    r = rotation_rows(p[_Q], p[_Q + 1], p[_Q + 2], p[_Q + 3])
    qw, qx, qy, qz = _rpy_quaternion(state[3], state[4], state[5])
    q = quaternion_product(p[_Q], p[_Q + 1], p[_Q + 2], p[_Q + 3], qw, qx, qy, qz)
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    for i in range(4):
        out[i] = q[i] / n
    for i in range(3):
        r0, r1, r2 = r[3 * i], r[3 * i + 1], r[3 * i + 2]
        out[4 + i] = p[_P + i] + r0 * state[0] + r1 * state[1] + r2 * state[2]
        out[7 + i] = r0 * state[9] + r1 * state[10] + r2 * state[11]
        out[10 + i] = r0 * state[6] + r1 * state[7] + r2 * state[8]


@njit
def mount_wrench_into(out, state, p) -> None:
    """The mount's wrench on the sensor about S's origin, in L: [τ, f] (as the contact
    unit's drogue wrench is on a rigid drogue's carrier)."""
    r = rotation_rows(p[_Q], p[_Q + 1], p[_Q + 2], p[_Q + 3])
    f_D = np.empty(3)
    t_D = np.empty(3)
    for i in range(3):
        f_D[i] = p[_K + i] * state[i] + p[_C + i] * state[6 + i]
        t_D[i] = p[_KT + i] * state[3 + i] + p[_CT + i] * state[9 + i]
    f = np.empty(3)
    for i in range(3):
        r0, r1, r2 = r[3 * i], r[3 * i + 1], r[3 * i + 2]
        f[i] = r0 * f_D[0] + r1 * f_D[1] + r2 * f_D[2]
        out[i] = r0 * t_D[0] + r1 * t_D[1] + r2 * t_D[2]
    d0, d1, d2 = p[_P] - p[_S], p[_P + 1] - p[_S + 1], p[_P + 2] - p[_S + 2]  # p_SD, in L.
    out[0] += d1 * f[2] - d2 * f[1]
    out[1] += d2 * f[0] - d0 * f[2]
    out[2] += d0 * f[1] - d1 * f[0]
    out[3], out[4], out[5] = f[0], f[1], f[2]


@njit
def mount_update_into(new, state, drogue_wrench, p, h) -> None:
    """The mount's state one loop period h later, the contact's wrench on the drogue
    (`drogue_wrench`: [τ about D', f], in L) held over the period."""
    r = rotation_rows(p[_Q], p[_Q + 1], p[_Q + 2], p[_Q + 3])
    m = p[0]
    for i in range(3):  # R_LDᵀ: D's axes.
        f = r[i] * drogue_wrench[3] + r[3 + i] * drogue_wrench[4] + r[6 + i] * drogue_wrench[5]
        t = r[i] * drogue_wrench[0] + r[3 + i] * drogue_wrench[1] + r[6 + i] * drogue_wrench[2]
        a = (f - p[_K + i] * state[i] - p[_C + i] * state[6 + i]) / m
        alpha = (t - p[_KT + i] * state[3 + i] - p[_CT + i] * state[9 + i]) / p[_I + i]
        new[6 + i] = state[6 + i] + h * a
        new[9 + i] = state[9 + i] + h * alpha
        new[i] = state[i] + h * new[6 + i]
        new[3 + i] = state[3 + i] + h * new[9 + i]
