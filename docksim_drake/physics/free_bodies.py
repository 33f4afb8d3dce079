"""The HIL rig's simulated spacecraft, stepped inside the fused rig loop (docs/physics.md
§6.6, "The fused loop's plant"): pure functions on floats, compiled
(docksim_drake/core/jit.py).

Each spacecraft is a free rigid body with its centre of mass at its body origin, its
principal moments I_B about it, no gravity and no contact of its own: what the HIL
diagrams' discrete MultibodyPlant holds (hil_diagram.AddSpacecraftPlant).  Its state is
the plant's, in the plant's order (per body the quaternion q_WB = (w, x, y, z), the
position p_WB, then the angular velocity ω_WB and the velocity v_WB, both in W); one step
of h is the plant's discrete step with TAMSI and no contact, which is its free motion
(semi-explicit Euler):

    I_W = R I_B Rᵀ   (R of the normalised quaternion)
    ω⁺ = ω + h I_W⁻¹ (τ − ω × I_W ω),      v⁺ = v + h f / m,
    q⁺ = q + h ½ E(q) ω⁺,                    p⁺ = p + h v⁺,

E(q) the 4×3 map of ω in W to q̇ (the quaternion is not normalised, as the plant's is
not).  τ and f are the applied generalized forces of the body (its torque in W and its
force in W).  One step agrees with the plant's to round-off (tests/test_fused_loop.py
holds the two loops' trajectories together to 1e-12).
"""

from __future__ import annotations

from docksim_drake.core.jit import njit
from docksim_drake.physics.vectors import rotation_rows


@njit
def free_body_step_into(out, x, tau, q0, v0, f0, mass, Ixx, Iyy, Izz, h) -> None:
    """One step of h of the free body whose quaternion starts at x[q0] and spatial
    velocity at x[v0], under the generalized force tau[f0 : f0 + 6] (torque, force, in
    W), written into `out` at the same places."""
    qw, qx, qy, qz = x[q0], x[q0 + 1], x[q0 + 2], x[q0 + 3]
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation_rows(qw, qx, qy, qz)
    wx, wy, wz = x[v0], x[v0 + 1], x[v0 + 2]
    # I_W ω = R I_B Rᵀ ω, then the gyroscopic torque ω × I_W ω.
    bx, by, bz = r00 * wx + r10 * wy + r20 * wz, r01 * wx + r11 * wy + r21 * wz, r02 * wx + r12 * wy + r22 * wz
    hx, hy, hz = Ixx * bx, Iyy * by, Izz * bz
    Lx, Ly, Lz = r00 * hx + r01 * hy + r02 * hz, r10 * hx + r11 * hy + r12 * hz, r20 * hx + r21 * hy + r22 * hz
    mx = tau[f0] - (wy * Lz - wz * Ly)
    my = tau[f0 + 1] - (wz * Lx - wx * Lz)
    mz = tau[f0 + 2] - (wx * Ly - wy * Lx)
    # I_W⁻¹ m = R I_B⁻¹ Rᵀ m.
    cx, cy, cz = r00 * mx + r10 * my + r20 * mz, r01 * mx + r11 * my + r21 * mz, r02 * mx + r12 * my + r22 * mz
    cx, cy, cz = cx / Ixx, cy / Iyy, cz / Izz
    ax, ay, az = r00 * cx + r01 * cy + r02 * cz, r10 * cx + r11 * cy + r12 * cz, r20 * cx + r21 * cy + r22 * cz
    wx, wy, wz = wx + h * ax, wy + h * ay, wz + h * az
    vx = x[v0 + 3] + h * (tau[f0 + 3] / mass)
    vy = x[v0 + 4] + h * (tau[f0 + 4] / mass)
    vz = x[v0 + 5] + h * (tau[f0 + 5] / mass)
    out[v0], out[v0 + 1], out[v0 + 2], out[v0 + 3], out[v0 + 4], out[v0 + 5] = wx, wy, wz, vx, vy, vz
    # q̇ = ½ E(q) ω⁺ (ω in W), ṗ = v⁺.
    out[q0] = qw + h * (0.5 * (-qx * wx - qy * wy - qz * wz))
    out[q0 + 1] = qx + h * (0.5 * (qw * wx + qz * wy - qy * wz))
    out[q0 + 2] = qy + h * (0.5 * (-qz * wx + qw * wy + qx * wz))
    out[q0 + 3] = qz + h * (0.5 * (qy * wx - qx * wy + qw * wz))
    out[q0 + 4] = x[q0 + 4] + h * vx
    out[q0 + 5] = x[q0 + 5] + h * vy
    out[q0 + 6] = x[q0 + 6] + h * vz


# The pair's layout in the plant's state and generalized forces, as the kernel takes it:
# each body's first position in x, then its first velocity in x (the chaser's, the
# target's), then each body's first generalized force.
PAIR_LAYOUT = ("q_chaser", "v_chaser", "q_target", "v_target", "f_chaser", "f_target")
# Their numbers: each body's mass and principal moments, the chaser's first.
PAIR_PROPERTIES = ("m_chaser", "Ixx_chaser", "Iyy_chaser", "Izz_chaser", "m_target", "Ixx_target", "Iyy_target", "Izz_target")


@njit
def free_bodies_step_into(out, x, tau, layout, properties, h) -> None:
    """One step of h of the pair (PAIR_LAYOUT ints, PAIR_PROPERTIES numbers) from the
    state x under the generalized forces tau, into `out` (x's size; what is not the
    pair's is copied)."""
    out[:] = x
    for b in range(2):
        q0, v0, f0 = layout[2 * b], layout[2 * b + 1], layout[4 + b]
        m, Ixx, Iyy, Izz = properties[4 * b], properties[4 * b + 1], properties[4 * b + 2], properties[4 * b + 3]
        free_body_step_into(out, x, tau, q0, v0, f0, m, Ixx, Iyy, Izz, h)
