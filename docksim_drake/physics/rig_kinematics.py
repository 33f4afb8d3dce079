"""The HIL rig's two couplings to the simulated spacecraft (docs/physics.md §6), as pure
functions on floats (the 10 kHz loop's hot path):

- `platform_command`: from the two bodies' state to the hexapod's platform command,
  X_LPl = X_LD · X_DP · X_PlP⁻¹ and its twist V_LPl, the rig realising the simulated
  probe-tip pose in the drogue frame X_DP;
- `sensor_wrench_to_bodies`: from the wrench the sensor measures at S (the wrench on the
  drogue, in S axes) to the generalized forces of the two bodies: the wrench on the
  target at S, its negative on the chaser at the same point (exactly −F at the contact
  point on the chaser, +F on the target: momentum is conserved).

A body's state is its 7 positions (quaternion w, x, y, z; position) and 6 velocities
(angular, then translational, both in W), as in a MultibodyPlant's state vector.

Both are compiled (docksim_drake/core/jit.py); the rig's systems call the `*_into` forms,
which write into their output vectors, and the tuple-returning forms are the same
functions for Python callers.
"""

from __future__ import annotations

import numpy as np

from docksim_drake.core.jit import njit
from docksim_drake.physics.vectors import FRAME_KINEMATICS, VectorLayout, quaternion_from_matrix, rotation_rows

PLATFORM_COMMAND_PARAMETERS = VectorLayout(
    "PlatformCommandParameters",
    [
        ("p_CP", 3),  # The probe tip P in the chaser C [m] (P is parallel to C).
        ("X_TD", 7),  # The drogue frame D in the target T (PoseVector).
        ("X_LD", 7),  # The drogue frame D in the lab L: X_LS · X_SD (PoseVector).
        ("X_PlP", 7),  # The probe tip P on the platform Pl (PoseVector).
    ],
)

# The platform command: X_LPl, the commanded platform pose in L (a PoseVector), then its
# spatial velocity V_LPl in L at the Pl origin [rad/s, m/s]: the platform's FRAME_KINEMATICS.
PLATFORM_COMMAND = FRAME_KINEMATICS


@njit
def _mul(a, b) -> tuple:
    """a · b of two row-major 3×3 matrices."""
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = a
    b00, b01, b02, b10, b11, b12, b20, b21, b22 = b
    return (
        a00 * b00 + a01 * b10 + a02 * b20, a00 * b01 + a01 * b11 + a02 * b21, a00 * b02 + a01 * b12 + a02 * b22,
        a10 * b00 + a11 * b10 + a12 * b20, a10 * b01 + a11 * b11 + a12 * b21, a10 * b02 + a11 * b12 + a12 * b22,
        a20 * b00 + a21 * b10 + a22 * b20, a20 * b01 + a21 * b11 + a22 * b21, a20 * b02 + a21 * b12 + a22 * b22,
    )  # fmt: skip


@njit
def _mul_t(a, b) -> tuple:
    """aᵀ · b of two row-major 3×3 matrices."""
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = a
    return _mul((a00, a10, a20, a01, a11, a21, a02, a12, a22), b)


@njit
def _apply(r, x, y, z) -> tuple[float, float, float]:
    return (r[0] * x + r[1] * y + r[2] * z, r[3] * x + r[4] * y + r[5] * z, r[6] * x + r[7] * y + r[8] * z)


@njit
def _apply_t(r, x, y, z) -> tuple[float, float, float]:
    return (r[0] * x + r[3] * y + r[6] * z, r[1] * x + r[4] * y + r[7] * z, r[2] * x + r[5] * y + r[8] * z)


def platform_command(parameters, state, chaser: tuple[int, int], target: tuple[int, int]) -> tuple:
    """The PLATFORM_COMMAND (a tuple of 13) for the plant `state` (a sequence), whose
    chaser and target start at the (position, velocity) indices `chaser` and `target`;
    `parameters` is a PLATFORM_COMMAND_PARAMETERS sequence."""
    out = np.empty(PLATFORM_COMMAND.size)
    platform_command_into(
        out, np.asarray(parameters, dtype=float), np.asarray(state, dtype=float), chaser[0], chaser[1], target[0], target[1]
    )
    return tuple(out.tolist())


@njit
def platform_command_into(out, parameters, state, qc, vc0, qt, vt0) -> None:
    """`platform_command` into `out` (float64 arrays; the chaser's and target's position
    and velocity start indices as four ints)."""
    p = parameters
    cpx, cpy, cpz = p[0], p[1], p[2]
    q_TD, p_TD = (p[3], p[4], p[5], p[6]), (p[7], p[8], p[9])
    q_LD, p_LD = (p[10], p[11], p[12], p[13]), (p[14], p[15], p[16])
    q_PlP, p_PlP = (p[17], p[18], p[19], p[20]), (p[21], p[22], p[23])
    R_WC = rotation_rows(state[qc], state[qc + 1], state[qc + 2], state[qc + 3])
    R_WT = rotation_rows(state[qt], state[qt + 1], state[qt + 2], state[qt + 3])
    pcx, pcy, pcz = state[qc + 4], state[qc + 5], state[qc + 6]
    ptx, pty, ptz = state[qt + 4], state[qt + 5], state[qt + 6]
    wcx, wcy, wcz, vcx, vcy, vcz = state[vc0], state[vc0 + 1], state[vc0 + 2], state[vc0 + 3], state[vc0 + 4], state[vc0 + 5]
    wtx, wty, wtz, vtx, vty, vtz = state[vt0], state[vt0 + 1], state[vt0 + 2], state[vt0 + 3], state[vt0 + 4], state[vt0 + 5]
    # The tip P and the drogue base D in W, and their velocities (material points).
    rcx, rcy, rcz = _apply(R_WC, cpx, cpy, cpz)
    rtx, rty, rtz = _apply(R_WT, p_TD[0], p_TD[1], p_TD[2])
    R_WD = _mul(R_WT, rotation_rows(q_TD[0], q_TD[1], q_TD[2], q_TD[3]))
    ex, ey, ez = pcx + rcx - ptx - rtx, pcy + rcy - pty - rty, pcz + rcz - ptz - rtz  # p_WP − p_WD.
    vPx = vcx + wcy * rcz - wcz * rcy
    vPy = vcy + wcz * rcx - wcx * rcz
    vPz = vcz + wcx * rcy - wcy * rcx
    vDx = vtx + wty * rtz - wtz * rty
    vDy = vty + wtz * rtx - wtx * rtz
    vDz = vtz + wtx * rty - wty * rtx
    # Observed in D: p_DP, its rate, the relative angular velocity, and R_DP (P ∥ C).
    p_DP = _apply_t(R_WD, ex, ey, ez)
    dx = vPx - vDx - (wty * ez - wtz * ey)
    dy = vPy - vDy - (wtz * ex - wtx * ez)
    dz = vPz - vDz - (wtx * ey - wty * ex)
    v_DP = _apply_t(R_WD, dx, dy, dz)
    w_DP = _apply_t(R_WD, wcx - wtx, wcy - wty, wcz - wtz)
    R_DP = _mul_t(R_WD, R_WC)
    # The platform: X_DPl = X_DP · X_PlP⁻¹, then X_LPl = X_LD · X_DPl.
    R_PlP = rotation_rows(q_PlP[0], q_PlP[1], q_PlP[2], q_PlP[3])
    R_DPl = _mul(R_DP, (R_PlP[0], R_PlP[3], R_PlP[6], R_PlP[1], R_PlP[4], R_PlP[7], R_PlP[2], R_PlP[5], R_PlP[8]))
    ox, oy, oz = _apply(R_DPl, -p_PlP[0], -p_PlP[1], -p_PlP[2])  # P → Pl origin, in D.
    R_LD = rotation_rows(q_LD[0], q_LD[1], q_LD[2], q_LD[3])
    R_LPl = _mul(R_LD, R_DPl)
    p_LPl = _apply(R_LD, p_DP[0] + ox, p_DP[1] + oy, p_DP[2] + oz)
    # V_LPl: Pl moves rigidly with P relative to D (D is fixed in L).
    w_L = _apply(R_LD, w_DP[0], w_DP[1], w_DP[2])
    vx = v_DP[0] + w_DP[1] * oz - w_DP[2] * oy
    vy = v_DP[1] + w_DP[2] * ox - w_DP[0] * oz
    vz = v_DP[2] + w_DP[0] * oy - w_DP[1] * ox
    v_L = _apply(R_LD, vx, vy, vz)
    q = quaternion_from_matrix(R_LPl[0], R_LPl[1], R_LPl[2], R_LPl[3], R_LPl[4], R_LPl[5], R_LPl[6], R_LPl[7], R_LPl[8])
    out[0], out[1], out[2], out[3] = q[0], q[1], q[2], q[3]
    out[4], out[5], out[6] = p_LPl[0] + p_LD[0], p_LPl[1] + p_LD[1], p_LPl[2] + p_LD[2]
    out[7], out[8], out[9] = w_L[0], w_L[1], w_L[2]
    out[10], out[11], out[12] = v_L[0], v_L[1], v_L[2]


def sensor_wrench_to_bodies(X_TS, wrench_S, state, chaser: tuple[int, int], target: tuple[int, int]) -> tuple:
    """The two bodies' generalized forces (12 numbers: [τ, f] about the chaser's origin in
    W, then the same for the target; put them in the plant's velocity order) from the
    measured wrench on the drogue at S, in S axes (`wrench_S`, a WrenchVector), S being
    fixed in the target at `X_TS` (a PoseVector)."""
    out = np.empty(12)
    sensor_wrench_into(
        out, np.asarray(X_TS, dtype=float), np.asarray(wrench_S, dtype=float), np.asarray(state, dtype=float),
        chaser[0], target[0], 0, 6,
    )  # fmt: skip
    return tuple(out.tolist())


@njit
def sensor_wrench_into(out, X_TS, wrench_S, state, qc, qt, v_chaser, v_target) -> None:
    """`sensor_wrench_to_bodies` into `out`: the chaser's six generalized forces from
    index `v_chaser`, the target's from `v_target` (the plant's velocity order; the
    chaser's and target's positions start at `qc` and `qt` in `state`; any other entry
    of `out` is zero)."""
    out[:] = 0.0
    R_WT = rotation_rows(state[qt], state[qt + 1], state[qt + 2], state[qt + 3])
    pcx, pcy, pcz = state[qc + 4], state[qc + 5], state[qc + 6]
    ptx, pty, ptz = state[qt + 4], state[qt + 5], state[qt + 6]
    R_WS = _mul(R_WT, rotation_rows(X_TS[0], X_TS[1], X_TS[2], X_TS[3]))
    sx, sy, sz = _apply(R_WT, X_TS[4], X_TS[5], X_TS[6])  # T origin → S, in W.
    tx, ty, tz = _apply(R_WS, wrench_S[0], wrench_S[1], wrench_S[2])
    fx, fy, fz = _apply(R_WS, wrench_S[3], wrench_S[4], wrench_S[5])
    # Target: the wrench about S shifted to its origin; chaser: minus the same about its own.
    Tx = tx + sy * fz - sz * fy
    Ty = ty + sz * fx - sx * fz
    Tz = tz + sx * fy - sy * fx
    cx, cy, cz = ptx + sx - pcx, pty + sy - pcy, ptz + sz - pcz  # C origin → S, in W.
    Cx = -(tx + cy * fz - cz * fy)
    Cy = -(ty + cz * fx - cx * fz)
    Cz = -(tz + cx * fy - cy * fx)
    c, t = v_chaser, v_target
    out[c], out[c + 1], out[c + 2], out[c + 3], out[c + 4], out[c + 5] = Cx, Cy, Cz, -fx, -fy, -fz
    out[t], out[t + 1], out[t + 2], out[t + 3], out[t + 4], out[t + 5] = Tx, Ty, Tz, fx, fy, fz
