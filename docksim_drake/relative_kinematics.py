"""The relative kinematics of the probe tip and the drogue (docs/physics.md, "Frames"
and "Contact force"): pure functions on floats, the detector's hot path.

The probe-tip centre P is fixed in a frame A (the chaser body in the numerical model,
the hexapod's moving platform in the HIL rig) at p_AP; the drogue base D is fixed in a
frame B (the target body, or the rig's force/torque sensor frame) at X_BD.  Given the
pose and spatial velocity of A and of B in an inertial frame W (the world, or the lab),
`contact_geometry` finds the closest drogue point C to P and the relative velocity of
the two frames' material points at C.  Nothing here knows about spacecraft or plants.
"""

from __future__ import annotations

from docksim_drake.geometry import DrogueProfile, detect
from docksim_drake.vectors import VectorLayout, rotation_rows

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


def quaternion_product(a, b) -> tuple[float, float, float, float]:
    """a ⊗ b for quaternions (w, x, y, z): the rotation R_a · R_b."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def contact_geometry(parameters, probe, drogue) -> tuple:
    """The CONTACT_GEOMETRY vector (a tuple of floats).

    `parameters` is a DETECTOR_PARAMETERS sequence; `probe` and `drogue` are the
    FRAME_KINEMATICS (pose, then spatial velocity, in W) of the carrier frames A and B.
    """
    R_cyl, L_cyl, L_cone, R_mouth, R_face, R_p, tol, ax_, ay_, az_, *q_BD_p_BD = parameters
    profile = DrogueProfile(R_cyl, L_cyl, L_cone, R_mouth, R_face)
    (aw, aqx, aqy, aqz, pax, pay, paz, wax, way, waz, vax, vay, vaz) = probe
    (bw, bqx, bqy, bqz, pbx, pby, pbz, wbx, wby, wbz, vbx, vby, vbz) = drogue
    # p_WP = p_WAo + R_WA p_AP (the tip is a sphere: its orientation does not matter).
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = rotation_rows(aw, aqx, aqy, aqz)
    px = pax + a00 * ax_ + a01 * ay_ + a02 * az_
    py = pay + a10 * ax_ + a11 * ay_ + a12 * az_
    pz = paz + a20 * ax_ + a21 * ay_ + a22 * az_
    # X_WD = X_WB X_BD.
    q_BD, p_BD = q_BD_p_BD[:4], q_BD_p_BD[4:]
    b00, b01, b02, b10, b11, b12, b20, b21, b22 = rotation_rows(bw, bqx, bqy, bqz)
    dbx, dby, dbz = p_BD
    dx = pbx + b00 * dbx + b01 * dby + b02 * dbz
    dy = pby + b10 * dbx + b11 * dby + b12 * dbz
    dz = pbz + b20 * dbx + b21 * dby + b22 * dbz
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation_rows(*quaternion_product((bw, bqx, bqy, bqz), q_BD))
    # p_DP = R_WDᵀ (p_WP − p_WD).
    ex, ey, ez = px - dx, py - dy, pz - dz
    p_DP = (
        r00 * ex + r10 * ey + r20 * ez,
        r01 * ex + r11 * ey + r21 * ez,
        r02 * ex + r12 * ey + r22 * ez,
    )
    c = detect(profile, p_DP, R_p, tol)
    cx, cy, cz = c.p_DC
    nx, ny, nz = c.n_D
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
    return (
        c.distance, c.penetration,
        cx, cy, cz,
        nx, ny, nz,
        c.zone, float(c.captured), float(c.docked),
        p_DP[0], p_DP[1], p_DP[2],
        p_WCx, p_WCy, p_WCz,
        n_Wx, n_Wy, n_Wz,
        vrx, vry, vrz,
        -(vrx * n_Wx + vry * n_Wy + vrz * n_Wz),
        rax, ray, raz,
        rbx, rby, rbz,
    )  # fmt: skip
