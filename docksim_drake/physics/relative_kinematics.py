"""The relative kinematics of the probe tip and the drogue (docs/physics.md, "Frames"
and "Contact force"): pure functions on floats, the detector's hot path.

The probe-tip centre P is fixed in a frame A (the chaser body in the numerical model,
the hexapod's moving platform in the HIL rig) at p_AP; the drogue base D is fixed in a
frame B (the target body, or the rig's force/torque sensor frame) at X_BD.  Given the
pose and spatial velocity of A and of B in an inertial frame W (the world, or the lab),
`contact_geometry` finds the closest drogue point C to P and the relative velocity of
the two frames' material points at C.  Nothing here knows about spacecraft or plants.
The detector's system calls the compiled `contact_geometry_into` (docksim_drake/core/jit.py).
"""

from __future__ import annotations

import numpy as np

from docksim_drake.physics.geometry import detect_floats
from docksim_drake.core.jit import njit
from docksim_drake.physics.vectors import VectorLayout, quaternion_product, rotation_rows

CONTACT_GEOMETRY = VectorLayout(
    "ContactGeometry",
    [
        ("distance", 1),  # Signed distance of the tip centre from the drogue surface [m].
        ("penetration", 1),  # δ = R_p − distance [m]; contact iff > 0.
        ("p_DC_D", 3),  # Closest point C on the drogue (the contact point), in D [m].
        ("n_D", 3),  # Unit normal, surface → tip centre, in D.
        ("zone", 1),  # Closest feature, a geometry.ZONE_* code.
        ("captured", 1),  # 1.0 when the tip centre is inside the docking cylinder.
        ("docked", 1),  # 1.0 when docked.
        ("p_DP_D", 3),  # Tip centre P in D [m].
        ("p_WC", 3),  # C in W [m].
        ("n_W", 3),  # The normal in W.
        ("v_r_W", 3),  # Velocity of A's material point at C minus B's, in W [m/s].
        ("penetration_rate", 1),  # δ̇ = −v_r · n [m/s] (> 0 while closing).
        ("p_AoC_W", 3),  # C from A's origin, in W [m] (the lever arm of the force on A).
        ("p_BoC_W", 3),  # C from B's origin, in W [m].
    ],
)

# `contact_geometry_into` writes the vector by index, in this order.
assert CONTACT_GEOMETRY.groups == (
    ("distance", 1), ("penetration", 1), ("p_DC_D", 3), ("n_D", 3), ("zone", 1), ("captured", 1), ("docked", 1),
    ("p_DP_D", 3), ("p_WC", 3), ("n_W", 3), ("v_r_W", 3), ("penetration_rate", 1), ("p_AoC_W", 3), ("p_BoC_W", 3),
)  # fmt: skip

DETECTOR_PARAMETERS = VectorLayout(
    "DetectorParameters",
    [
        ("cylinder_radius", 1),  # R_cyl [m].
        ("cylinder_length", 1),  # L_cyl [m].
        ("cone_length", 1),  # L_cone [m].
        ("mouth_radius", 1),  # R_mouth [m].
        ("face_radius", 1),  # R_face [m].
        ("tip_radius", 1),  # R_p [m].
        ("docking_tolerance", 1),  # Docked within R_p + this of the base [m].
        ("p_AP", 3),  # The tip centre P in its carrier frame A [m].
        ("X_BD", 7),  # The drogue frame D in its carrier frame B (a PoseVector).
    ],
)


def contact_geometry(parameters, probe, drogue) -> np.ndarray:
    """The CONTACT_GEOMETRY vector.

    `parameters` is a DETECTOR_PARAMETERS sequence; `probe` and `drogue` are the
    FRAME_KINEMATICS (pose, then spatial velocity, in W) of the carrier frames A and B.
    """
    out = np.empty(CONTACT_GEOMETRY.size)
    contact_geometry_into(
        out, np.asarray(parameters, dtype=float), np.asarray(probe, dtype=float), np.asarray(drogue, dtype=float)
    )
    return out


@njit
def contact_geometry_into(out, parameters, probe, drogue) -> None:
    """`contact_geometry` written into `out` (float64 arrays; compiled, the detector's hot
    path: docksim_drake/core/jit.py)."""
    R_cyl, L_cyl, L_cone, R_mouth, R_face = parameters[0], parameters[1], parameters[2], parameters[3], parameters[4]
    R_p, tol = parameters[5], parameters[6]
    ax_, ay_, az_ = parameters[7], parameters[8], parameters[9]
    q_BDw, q_BDx, q_BDy, q_BDz = parameters[10], parameters[11], parameters[12], parameters[13]
    dbx, dby, dbz = parameters[14], parameters[15], parameters[16]
    aw, aqx, aqy, aqz, pax, pay, paz = probe[0], probe[1], probe[2], probe[3], probe[4], probe[5], probe[6]
    wax, way, waz, vax, vay, vaz = probe[7], probe[8], probe[9], probe[10], probe[11], probe[12]
    bw, bqx, bqy, bqz, pbx, pby, pbz = drogue[0], drogue[1], drogue[2], drogue[3], drogue[4], drogue[5], drogue[6]
    wbx, wby, wbz, vbx, vby, vbz = drogue[7], drogue[8], drogue[9], drogue[10], drogue[11], drogue[12]
    # p_WP = p_WAo + R_WA p_AP (the tip is a sphere: its orientation does not matter).
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = rotation_rows(aw, aqx, aqy, aqz)
    px = pax + a00 * ax_ + a01 * ay_ + a02 * az_
    py = pay + a10 * ax_ + a11 * ay_ + a12 * az_
    pz = paz + a20 * ax_ + a21 * ay_ + a22 * az_
    # X_WD = X_WB X_BD.
    b00, b01, b02, b10, b11, b12, b20, b21, b22 = rotation_rows(bw, bqx, bqy, bqz)
    dx = pbx + b00 * dbx + b01 * dby + b02 * dbz
    dy = pby + b10 * dbx + b11 * dby + b12 * dbz
    dz = pbz + b20 * dbx + b21 * dby + b22 * dbz
    qw, qx, qy, qz = quaternion_product(bw, bqx, bqy, bqz, q_BDw, q_BDx, q_BDy, q_BDz)
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation_rows(qw, qx, qy, qz)
    # p_DP = R_WDᵀ (p_WP − p_WD).
    ex, ey, ez = px - dx, py - dy, pz - dz
    p_DPx = r00 * ex + r10 * ey + r20 * ez
    p_DPy = r01 * ex + r11 * ey + r21 * ez
    p_DPz = r02 * ex + r12 * ey + r22 * ez
    distance, penetration, cx, cy, cz, nx, ny, nz, zone, captured, docked = detect_floats(
        R_cyl, L_cyl, L_cone, R_mouth, R_face, p_DPx, p_DPy, p_DPz, R_p, tol
    )
    p_WCx = r00 * cx + r01 * cy + r02 * cz + dx
    p_WCy = r10 * cx + r11 * cy + r12 * cz + dy
    p_WCz = r20 * cx + r21 * cy + r22 * cz + dz
    n_Wx = r00 * nx + r01 * ny + r02 * nz
    n_Wy = r10 * nx + r11 * ny + r12 * nz
    n_Wz = r20 * nx + r21 * ny + r22 * nz
    # The two frames' material points at C: v_WAo + w_WA × p_AoC, and the same for B.
    rax, ray, raz = p_WCx - pax, p_WCy - pay, p_WCz - paz
    rbx, rby, rbz = p_WCx - pbx, p_WCy - pby, p_WCz - pbz
    vrx = (vax + way * raz - waz * ray) - (vbx + wby * rbz - wbz * rby)
    vry = (vay + waz * rax - wax * raz) - (vby + wbz * rbx - wbx * rbz)
    vrz = (vaz + wax * ray - way * rax) - (vbz + wbx * rby - wby * rbx)
    out[0], out[1] = distance, penetration
    out[2], out[3], out[4] = cx, cy, cz
    out[5], out[6], out[7] = nx, ny, nz
    out[8], out[9], out[10] = zone, 1.0 if captured else 0.0, 1.0 if docked else 0.0
    out[11], out[12], out[13] = p_DPx, p_DPy, p_DPz
    out[14], out[15], out[16] = p_WCx, p_WCy, p_WCz
    out[17], out[18], out[19] = n_Wx, n_Wy, n_Wz
    out[20], out[21], out[22] = vrx, vry, vrz
    out[23] = -(vrx * n_Wx + vry * n_Wy + vrz * n_Wz)
    out[24], out[25], out[26] = rax, ray, raz
    out[27], out[28], out[29] = rbx, rby, rbz
