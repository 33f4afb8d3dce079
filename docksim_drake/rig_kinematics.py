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
"""

from __future__ import annotations

from docksim_drake.vectors import FRAME_KINEMATICS, VectorLayout, quaternion_from_rows, rotation_rows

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


def _mul(a, b) -> tuple:
    """a · b of two row-major 3×3 matrices."""
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = a
    b00, b01, b02, b10, b11, b12, b20, b21, b22 = b
    return (
        a00 * b00 + a01 * b10 + a02 * b20, a00 * b01 + a01 * b11 + a02 * b21, a00 * b02 + a01 * b12 + a02 * b22,
        a10 * b00 + a11 * b10 + a12 * b20, a10 * b01 + a11 * b11 + a12 * b21, a10 * b02 + a11 * b12 + a12 * b22,
        a20 * b00 + a21 * b10 + a22 * b20, a20 * b01 + a21 * b11 + a22 * b21, a20 * b02 + a21 * b12 + a22 * b22,
    )  # fmt: skip


def _mul_t(a, b) -> tuple:
    """aᵀ · b of two row-major 3×3 matrices."""
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = a
    return _mul((a00, a10, a20, a01, a11, a21, a02, a12, a22), b)


def _apply(r, x, y, z) -> tuple[float, float, float]:
    return (r[0] * x + r[1] * y + r[2] * z, r[3] * x + r[4] * y + r[5] * z, r[6] * x + r[7] * y + r[8] * z)


def _apply_t(r, x, y, z) -> tuple[float, float, float]:
    return (r[0] * x + r[3] * y + r[6] * z, r[1] * x + r[4] * y + r[7] * z, r[2] * x + r[5] * y + r[8] * z)


def platform_command(parameters, state, chaser: tuple[int, int], target: tuple[int, int]) -> tuple:
    """The PLATFORM_COMMAND (a tuple of 13) for the plant `state` (a sequence), whose
    chaser and target start at the (position, velocity) indices `chaser` and `target`;
    `parameters` is a PLATFORM_COMMAND_PARAMETERS sequence."""
    cpx, cpy, cpz, *rest = parameters
    q_TD, p_TD, q_LD, p_LD, q_PlP, p_PlP = rest[0:4], rest[4:7], rest[7:11], rest[11:14], rest[14:18], rest[18:21]
    qc, vc0 = chaser
    qt, vt0 = target
    R_WC = rotation_rows(*state[qc : qc + 4])
    R_WT = rotation_rows(*state[qt : qt + 4])
    pcx, pcy, pcz = state[qc + 4 : qc + 7]
    ptx, pty, ptz = state[qt + 4 : qt + 7]
    wcx, wcy, wcz, vcx, vcy, vcz = state[vc0 : vc0 + 6]
    wtx, wty, wtz, vtx, vty, vtz = state[vt0 : vt0 + 6]
    # The tip P and the drogue base D in W, and their velocities (material points).
    rcx, rcy, rcz = _apply(R_WC, cpx, cpy, cpz)
    rtx, rty, rtz = _apply(R_WT, *p_TD)
    R_WD = _mul(R_WT, rotation_rows(*q_TD))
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
    R_PlP = rotation_rows(*q_PlP)
    R_DPl = _mul(R_DP, (R_PlP[0], R_PlP[3], R_PlP[6], R_PlP[1], R_PlP[4], R_PlP[7], R_PlP[2], R_PlP[5], R_PlP[8]))
    ox, oy, oz = _apply(R_DPl, -p_PlP[0], -p_PlP[1], -p_PlP[2])  # P → Pl origin, in D.
    R_LD = rotation_rows(*q_LD)
    R_LPl = _mul(R_LD, R_DPl)
    p_LPl = _apply(R_LD, p_DP[0] + ox, p_DP[1] + oy, p_DP[2] + oz)
    # V_LPl: Pl moves rigidly with P relative to D (D is fixed in L).
    w_L = _apply(R_LD, *w_DP)
    vx = v_DP[0] + w_DP[1] * oz - w_DP[2] * oy
    vy = v_DP[1] + w_DP[2] * ox - w_DP[0] * oz
    vz = v_DP[2] + w_DP[0] * oy - w_DP[1] * ox
    v_L = _apply(R_LD, vx, vy, vz)
    return (
        *quaternion_from_rows(R_LPl),
        p_LPl[0] + p_LD[0], p_LPl[1] + p_LD[1], p_LPl[2] + p_LD[2],
        *w_L,
        *v_L,
    )  # fmt: skip


def sensor_wrench_to_bodies(X_TS, wrench_S, state, chaser: tuple[int, int], target: tuple[int, int]) -> tuple:
    """The two bodies' generalized forces (12 numbers: [τ, f] about the chaser's origin in
    W, then the same for the target; put them in the plant's velocity order) from the
    measured wrench on the drogue at S, in S axes (`wrench_S`, a WrenchVector), S being
    fixed in the target at `X_TS` (a PoseVector)."""
    qc, _ = chaser
    qt, _ = target
    R_WT = rotation_rows(*state[qt : qt + 4])
    pcx, pcy, pcz = state[qc + 4 : qc + 7]
    ptx, pty, ptz = state[qt + 4 : qt + 7]
    R_WS = _mul(R_WT, rotation_rows(*X_TS[0:4]))
    sx, sy, sz = _apply(R_WT, *X_TS[4:7])  # T origin → S, in W.
    tx, ty, tz = _apply(R_WS, *wrench_S[0:3])
    fx, fy, fz = _apply(R_WS, *wrench_S[3:6])
    # Target: the wrench about S shifted to its origin; chaser: minus the same about its own.
    Tx = tx + sy * fz - sz * fy
    Ty = ty + sz * fx - sx * fz
    Tz = tz + sx * fy - sy * fx
    cx, cy, cz = ptx + sx - pcx, pty + sy - pcy, ptz + sz - pcz  # C origin → S, in W.
    Cx = -(tx + cy * fz - cz * fy)
    Cy = -(ty + cz * fx - cx * fz)
    Cz = -(tz + cx * fy - cy * fx)
    return (Cx, Cy, Cz, -fx, -fy, -fz, Tx, Ty, Tz, fx, fy, fz)
