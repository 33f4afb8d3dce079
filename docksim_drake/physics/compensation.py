"""The HIL loop's delay compensations (docs/hil_rig.md, "Compensation"; docs/physics.md
§6.4–6.5), as pure functions on floats (the 10 kHz loop's hot path):

- `extrapolate` and `prediction_leads`: the `prediction` compensation: the platform
  command carried ahead over the loop's pure delays and led by the inverse of the leg
  servo's dynamics, so that the hardware is where the simulation will be when the force
  it causes arrives;
- `passivity_step`: one step of the `passivity` compensation, a time-domain passivity
  observer and controller (Hannaford & Ryu 2002) on the wrench fed to the simulation.

Frames: L the lab, S the sensor frame (fixed in L at X_LS), Pl the hexapod's platform.
A platform's kinematics is FRAME_KINEMATICS in L (pose, then [w; v] at the Pl origin);
a wrench is a WrenchVector ([τ; f]).
"""

from __future__ import annotations

import math

import numpy as np

from docksim_drake.core.jit import njit
from docksim_drake.physics.vectors import rotation_rows, unit_quaternion_product


def extrapolate(kinematics, acceleration, jerk, leads) -> tuple:
    """FRAME_KINEMATICS (13 floats) of the `prediction` command: the pose led by its twist
    V = [w; v], its acceleration A and its jerk J (6-vectors like V, in L, at the frame's
    origin) with the leads (c₁ [s], c₂ [s²], c₃ [s³]) of `prediction_leads`: the position
    p + v c₁ + a c₂ + j c₃, and R turned by exp([w c₁ + α c₂ + α̇ c₃]) in L (the rotation
    vector composed to first order, exact for a rotation about a fixed axis); the twist
    is kept.  (`extrapolate_into` on sequences.)"""
    out = np.empty(13)
    extrapolate_into(
        out,
        np.asarray(kinematics, dtype=float),
        np.asarray(acceleration, dtype=float),
        np.asarray(jerk, dtype=float),
        np.asarray(leads, dtype=float),
    )
    return tuple(out.tolist())


@njit
def extrapolate_into(out, kinematics, acceleration, jerk, leads) -> None:
    """`extrapolate` into `out` (13), on float64 arrays: the one implementation the
    PlatformCommand and the fused rig loop (systems/rig_loop.py) both run."""
    k = kinematics
    qw, qx, qy, qz, x, y, z = k[0], k[1], k[2], k[3], k[4], k[5], k[6]
    wx, wy, wz, vx, vy, vz = k[7], k[8], k[9], k[10], k[11], k[12]
    c1, c2, c3 = leads[0], leads[1], leads[2]
    ax = wx * c1 + acceleration[0] * c2 + jerk[0] * c3
    ay = wy * c1 + acceleration[1] * c2 + jerk[1] * c3
    az = wz * c1 + acceleration[2] * c2 + jerk[2] * c3
    angle = math.sqrt(ax * ax + ay * ay + az * az)
    if angle > 1e-12:
        s = math.sin(0.5 * angle) / angle
        dw, dx, dy, dz = math.cos(0.5 * angle), ax * s, ay * s, az * s
    else:
        dw, dx, dy, dz = 1.0, 0.5 * ax, 0.5 * ay, 0.5 * az
    # q' = dq ⊗ q: the turn about the lab's axes.
    w, i, j, kk = unit_quaternion_product(dw, dx, dy, dz, qw, qx, qy, qz)
    out[0], out[1], out[2], out[3] = w, i, j, kk
    out[4] = x + vx * c1 + acceleration[3] * c2 + jerk[3] * c3
    out[5] = y + vy * c1 + acceleration[4] * c2 + jerk[4] * c3
    out[6] = z + vz * c1 + acceleration[5] * c2 + jerk[5] * c3
    out[7], out[8], out[9], out[10], out[11], out[12] = wx, wy, wz, vx, vy, vz


@njit
def predicted_command_into(out, command, history, leads, period) -> None:
    """The `prediction` command into `out` (13) from the simulated command `command`
    (13) and the simulated twists of the last two loop periods `history` (12): the
    acceleration and the jerk as backward differences, the acceleration carried on by
    half a period with the jerk (PlatformCommand's docstring), then `extrapolate_into`."""
    rate = 1.0 / period
    half = 0.5 * period
    jerk = np.empty(6)
    acceleration = np.empty(6)
    for n in range(6):
        v, p, q = command[7 + n], history[n], history[6 + n]
        jerk[n] = (v - 2.0 * p + q) * rate * rate
        acceleration[n] = (v - p) * rate + jerk[n] * half
    extrapolate_into(out, command, acceleration, jerk, leads)


def prediction_leads(horizon: float, natural_frequency: float = math.inf, damping_ratio: float = 0.0) -> tuple[float, float, float]:
    """(c₁ [s], c₂ [s²], c₃ [s³]) of `extrapolate`: the command
    c = x_d + (2ζ/ω_n) ẋ_d + ẍ_d / ω_n² that makes a second-order servo (natural frequency
    ω_n [rad/s], damping ζ; inf: an ideal hexapod) output x_d, the pose `horizon` h ahead
    (the loop's pure delays), with x_d = x + v h + a h²/2 + j h³/6 to third order
    (docs/hil_rig.md, "Prediction")."""
    lag = 2.0 * damping_ratio / natural_frequency if math.isfinite(natural_frequency) else 0.0
    inverse = 1.0 / natural_frequency**2 if math.isfinite(natural_frequency) else 0.0
    h = horizon
    return h + lag, 0.5 * h * h + lag * h + inverse, h**3 / 6.0 + lag * h * h / 2.0 + inverse * h


def passivity_step(wrench_S, command, hardware, X_LS, energy: float, period: float, damping_limit: float) -> tuple:
    """One loop step of the passivity observer and controller (`passivity_step_into` on
    sequences).

    `wrench_S` is the measured wrench on the drogue at S, in S axes, as the simulation
    would receive it; `command` the platform command (FRAME_KINEMATICS in L): the
    simulation's relative motion of the probe w.r.t. the drogue, carried into the lab;
    `hardware` the achieved platform kinematics of the time the measured wrench was
    produced (delayed by the measurement latency); `X_LS` the sensor's pose in L (a
    PoseVector); `energy` the observer's energy so far [J].

    The observer: the energy the loop has injected grows by
    T · (P_sim + P_hw), with P_sim = −W · V_cmd the power the wrench puts into the
    simulated pair and P_hw = W · V_hw the power the hardware's motion puts into the
    contact (both about the platform origins, in L): a perfect loop (V_hw = V_cmd at the
    same wrench) keeps it at zero (docs/physics.md §6.4).  The controller: while the
    observed energy is positive, a damper of coefficient α along the measured force's line
    of action, f_d = α (v · f̂) f̂ on the drogue's side (v the simulated relative velocity
    on that line), dissipates α (v · f̂)² T of it this step; α is the smaller of what
    dissipates all of it and `damping_limit` [N s/m].

    Returns (wrench fed to the simulation, at S in S axes (6), the observer's energy after
    this step [J], the energy the controller dissipated this step [J], α [N s/m])."""
    out = np.empty(6)
    energy, dissipated, alpha = passivity_step_into(
        out,
        np.asarray(wrench_S, dtype=float),
        np.asarray(command, dtype=float),
        np.asarray(hardware, dtype=float),
        np.asarray(X_LS, dtype=float),
        float(energy),
        float(period),
        float(damping_limit),
    )
    return tuple(out.tolist()), energy, dissipated, alpha


@njit
def _power(kinematics, sx, sy, sz, FX, FY, FZ, TX, TY, TZ) -> float:
    """W · V about the kinematics' origin p: (τ_S + (p_S − p) × F) · w + F · v."""
    k = kinematics
    px, py, pz, wx, wy, wz, vx, vy, vz = k[4], k[5], k[6], k[7], k[8], k[9], k[10], k[11], k[12]
    rx, ry, rz = sx - px, sy - py, sz - pz
    mx = TX + ry * FZ - rz * FY
    my = TY + rz * FX - rx * FZ
    mz = TZ + rx * FY - ry * FX
    return mx * wx + my * wy + mz * wz + FX * vx + FY * vy + FZ * vz


@njit
def passivity_step_into(out, wrench_S, command, hardware, X_LS, energy, period, damping_limit) -> tuple:
    """`passivity_step` on float64 arrays, the wrench into `out` (6); returns (energy
    after, dissipated, α): the one implementation the PassivityController and the fused
    rig loop (systems/rig_loop.py) both run."""
    tx, ty, tz, fx, fy, fz = wrench_S[0], wrench_S[1], wrench_S[2], wrench_S[3], wrench_S[4], wrench_S[5]
    R = rotation_rows(X_LS[0], X_LS[1], X_LS[2], X_LS[3])
    sx, sy, sz = X_LS[4], X_LS[5], X_LS[6]
    # The wrench in L: the force, and the torque about S.
    FX = R[0] * fx + R[1] * fy + R[2] * fz
    FY = R[3] * fx + R[4] * fy + R[5] * fz
    FZ = R[6] * fx + R[7] * fy + R[8] * fz
    TX = R[0] * tx + R[1] * ty + R[2] * tz
    TY = R[3] * tx + R[4] * ty + R[5] * tz
    TZ = R[6] * tx + R[7] * ty + R[8] * tz
    energy = energy + period * (
        _power(hardware, sx, sy, sz, FX, FY, FZ, TX, TY, TZ) - _power(command, sx, sy, sz, FX, FY, FZ, TX, TY, TZ)
    )
    for n in range(6):
        out[n] = wrench_S[n]
    f2 = FX * FX + FY * FY + FZ * FZ
    if not (energy > 0.0 and f2 > 0.0):
        return energy, 0.0, 0.0
    # The line of action: p0 = p_S + (F × τ_S) / |F|², direction f̂.
    ox = (FY * TZ - FZ * TY) / f2
    oy = (FZ * TX - FX * TZ) / f2
    oz = (FX * TY - FY * TX) / f2
    c = command
    px, py, pz, wx, wy, wz, vx, vy, vz = c[4], c[5], c[6], c[7], c[8], c[9], c[10], c[11], c[12]
    rx, ry, rz = sx + ox - px, sy + oy - py, sz + oz - pz
    norm = math.sqrt(f2)
    ux, uy, uz = FX / norm, FY / norm, FZ / norm
    vn = (vx + wy * rz - wz * ry) * ux + (vy + wz * rx - wx * rz) * uy + (vz + wx * ry - wy * rx) * uz
    if vn == 0.0:
        return energy, 0.0, 0.0
    alpha = min(energy / (period * vn * vn), damping_limit)
    dissipated = alpha * vn * vn * period
    d = alpha * vn  # f_d = d f̂, in L, on the line through p0.
    dX, dY, dZ = d * ux, d * uy, d * uz
    # Back to S axes (Rᵀ), with its moment about S: (p0 − p_S) × f_d.
    mX, mY, mZ = oy * dZ - oz * dY, oz * dX - ox * dZ, ox * dY - oy * dX
    out[0] = tx + R[0] * mX + R[3] * mY + R[6] * mZ
    out[1] = ty + R[1] * mX + R[4] * mY + R[7] * mZ
    out[2] = tz + R[2] * mX + R[5] * mY + R[8] * mZ
    out[3] = fx + R[0] * dX + R[3] * dY + R[6] * dZ
    out[4] = fy + R[1] * dX + R[4] * dY + R[7] * dZ
    out[5] = fz + R[2] * dX + R[5] * dY + R[8] * dZ
    return energy - dissipated, dissipated, alpha
