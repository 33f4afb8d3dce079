"""The soft-capture latches (docs/physics.md §10.3): pure functions on floats, the hot
path of `systems/capture_latch.py` (compiled, docksim_drake/core/jit.py).

Spring-loaded latches on the probe head, at the tip centre P, reach out to the radius
R_l.  A capture ring inside the docking cylinder, its back face at x_D = x_r from the
drogue base, has the bore radius R_r < R_l and an entry chamfer at the angle α from the
drogue axis.  Coming in (x decreasing), the latches meet the chamfer at
x_r + Δ/tan α (Δ = R_l − R_r) and are pushed in by

    d(x) = clamp((x_r + Δ/tan α − x) tan α, 0, Δ);

the latch springs (preload F₀, stiffness k, all latches together) push back with
F_s = F₀ + k d.  The massless latches, sliding on the chamfer with friction μ
(φ = atan μ), hold the probe back along the axis with

    F_x = F_s tan(α + φ)   moving in,      F_x = F_s tan(α − φ)   moving out,

blended by tanh(ẋ / v_f) (v_f the friction's transition velocity).  The largest, at
d = Δ, is the pass-through force (F₀ + k Δ) tan(α + φ).  Once P is past the back face
(x < x_r), the latches spring out behind the ring: latched.  Latched, the ring's back
face holds them: a retention spring k_r (x − x_r) for x > x_r.
"""

from __future__ import annotations

import math

from docksim_drake.core.jit import njit
from docksim_drake.physics.vectors import VectorLayout, quaternion_product, rotation_rows


@njit
def latch_deflection(x, ring_depth, ring_radius, latch_radius, ramp_angle):
    """d(x), the latches' inward deflection with P at x_D = x, unlatched [m]."""
    reach = latch_radius - ring_radius
    tan_a = math.tan(ramp_angle)
    d = (ring_depth + reach / tan_a - x) * tan_a
    return min(max(d, 0.0), reach)


@njit
def latch_axial_force(x, x_dot, latched, ring_depth, ring_radius, latch_radius, ramp_angle, preload, stiffness, mu,
                      friction_velocity, retention_stiffness):
    """The force the latches put on the probe along +x_D (out of the drogue) [N], with
    P at x_D = x moving at ẋ [m/s]; `latched` 1.0 once P has passed the ring."""
    if latched > 0.5:
        return -retention_stiffness * (x - ring_depth) if x > ring_depth else 0.0
    if x < ring_depth:
        return 0.0
    d = latch_deflection(x, ring_depth, ring_radius, latch_radius, ramp_angle)
    if not d > 0.0:
        return 0.0
    phi = math.atan(mu)
    spring = preload + stiffness * d
    inward = 0.5 * (1.0 - math.tanh(x_dot / friction_velocity))  # 1 moving in (ẋ < 0), 0 moving out.
    return spring * (inward * math.tan(ramp_angle + phi) + (1.0 - inward) * math.tan(ramp_angle - phi))


LATCH_PARAMETERS = VectorLayout(
    "LatchParameters",
    [
        ("ring_depth", 1),  # x_r, the capture ring's back face from the drogue base [m].
        ("ring_radius", 1),  # R_r, its bore [m].
        ("latch_radius", 1),  # R_l, the latches' reach, relaxed [m].
        ("ramp_angle", 1),  # α, the ring's entry chamfer from the axis [rad].
        ("preload", 1),  # F₀ [N].
        ("stiffness", 1),  # k [N/m].
        ("friction", 1),  # μ on the chamfer [-].
        ("friction_velocity", 1),  # v_f [m/s].
        ("retention_stiffness", 1),  # k_r [N/m].
        ("stop_on_capture", 1),  # 1.0: end the run when the latches close.
        ("p_AP", 3),  # The tip centre P in the probe's carrier A [m].
        ("X_BD", 7),  # The drogue frame D in its carrier B (a PoseVector).
    ],
)

LATCH_OUTPUT = VectorLayout(
    "LatchOutput",
    [
        ("probe_wrench", 6),  # On the probe's carrier A about its origin, in W [N m, N].
        ("drogue_wrench", 6),  # On the drogue's carrier B about its origin, in W.
        ("axial_force", 1),  # F_x on the probe along +x_D [N].
        ("deflection", 1),  # d, the latches' inward deflection [m].
        ("latched", 1),  # 1.0 once latched.
        ("x_DP", 1),  # P's axial position in D [m].
    ],
)


@njit
def latch_into(out, parameters, latched, probe, drogue) -> None:
    """The LATCH_OUTPUT vector into `out` from a LATCH_PARAMETERS vector, the latched
    flag and the FRAME_KINEMATICS of the carriers A and B in W (compiled)."""
    ax_, ay_, az_ = parameters[10], parameters[11], parameters[12]
    q_BDw, q_BDx, q_BDy, q_BDz = parameters[13], parameters[14], parameters[15], parameters[16]
    dbx, dby, dbz = parameters[17], parameters[18], parameters[19]
    aw, aqx, aqy, aqz, pax, pay, paz = probe[0], probe[1], probe[2], probe[3], probe[4], probe[5], probe[6]
    wax, way, waz, vax, vay, vaz = probe[7], probe[8], probe[9], probe[10], probe[11], probe[12]
    bw, bqx, bqy, bqz, pbx, pby, pbz = drogue[0], drogue[1], drogue[2], drogue[3], drogue[4], drogue[5], drogue[6]
    wbx, wby, wbz, vbx, vby, vbz = drogue[7], drogue[8], drogue[9], drogue[10], drogue[11], drogue[12]
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = rotation_rows(aw, aqx, aqy, aqz)
    rax, ray, raz = a00 * ax_ + a01 * ay_ + a02 * az_, a10 * ax_ + a11 * ay_ + a12 * az_, a20 * ax_ + a21 * ay_ + a22 * az_
    px, py, pz = pax + rax, pay + ray, paz + raz
    b00, b01, b02, b10, b11, b12, b20, b21, b22 = rotation_rows(bw, bqx, bqy, bqz)
    dx = pbx + b00 * dbx + b01 * dby + b02 * dbz
    dy = pby + b10 * dbx + b11 * dby + b12 * dbz
    dz = pbz + b20 * dbx + b21 * dby + b22 * dbz
    qw, qx, qy, qz = quaternion_product(bw, bqx, bqy, bqz, q_BDw, q_BDx, q_BDy, q_BDz)
    r00, _, _, r10, _, _, r20, _, _ = rotation_rows(qw, qx, qy, qz)
    ux, uy, uz = r00, r10, r20  # x_D in W.
    x = (px - dx) * ux + (py - dy) * uy + (pz - dz) * uz
    # ẋ: P's velocity on A minus the velocity of B's material point at P, along x_D.
    rbx, rby, rbz = px - pbx, py - pby, pz - pbz
    vx = (vax + way * raz - waz * ray) - (vbx + wby * rbz - wbz * rby)
    vy = (vay + waz * rax - wax * raz) - (vby + wbz * rbx - wbx * rbz)
    vz = (vaz + wax * ray - way * rax) - (vbz + wbx * rby - wby * rbx)
    x_dot = vx * ux + vy * uy + vz * uz
    f = latch_axial_force(x, x_dot, latched, parameters[0], parameters[1], parameters[2], parameters[3], parameters[4],
                          parameters[5], parameters[6], parameters[7], parameters[8])
    Fx, Fy, Fz = f * ux, f * uy, f * uz
    out[0], out[1], out[2] = ray * Fz - raz * Fy, raz * Fx - rax * Fz, rax * Fy - ray * Fx
    out[3], out[4], out[5] = Fx, Fy, Fz
    out[6], out[7], out[8] = rbz * Fy - rby * Fz, rbx * Fz - rbz * Fx, rby * Fx - rbx * Fy
    out[9], out[10], out[11] = -Fx, -Fy, -Fz
    out[12] = f
    out[13] = 0.0 if latched > 0.5 else latch_deflection(x, parameters[0], parameters[1], parameters[2], parameters[3])
    out[14] = latched
    out[15] = x
