"""The probe shaft against the drogue's mouth (docs/physics.md §10.2): pure functions on
floats, the shaft detector's hot path (compiled, docksim_drake/core/jit.py).

The shaft is a capsule of radius r_s about the segment from the probe base Pb to the
back of the tip hemisphere, P − R_p x̂ (the tip itself is the cone detector's).  The
drogue's mouth is the annulus of the front face, x_D = L_cyl + L_cone, between the mouth
radius R_mouth and the face radius R_face: its inner edge is the mouth lip (a ring, the
torus of zero minor radius at the profile's lip vertex), its inside the face.

The closest point of a point p to the annulus is closed-form: in the mouth plane, at the
radius ρ(p) clamped to [R_mouth, R_face].  Along the shaft, the squared distance to the
annulus is minimised over the segment parameter t ∈ [0, 1]: the smallest of
`SHAFT_SAMPLES` + 1 evenly spaced points, then a golden-section search in the bracket
around it, to `SHAFT_TOLERANCE` in t.
"""

from __future__ import annotations

import math

import numpy as np

from docksim_drake.core.jit import njit
from docksim_drake.physics.relative_kinematics import CONTACT_GEOMETRY
from docksim_drake.physics.vectors import VectorLayout, quaternion_product, rotation_rows

# Zone codes of the shaft detector (after geometry.ZONE_NAMES's 0–6).
ZONE_SHAFT_MOUTH_LIP = 7
ZONE_SHAFT_FACE = 8
SHAFT_ZONE_NAMES = ("shaft_mouth_lip", "shaft_face")

SHAFT_SAMPLES = 32  # Coarse samples along the shaft before the bracketed search.
SHAFT_TOLERANCE = 1e-12  # Of the search, in the segment parameter t [-].
_GOLDEN = 0.5 * (math.sqrt(5.0) - 1.0)


@njit
def annulus_point(R_mouth, R_face, x0, px, py, pz):
    """(c_x, c_y, c_z, zone): the closest point of the annulus {x = x0, R_mouth ≤ ρ ≤
    R_face} to p, and its zone (the lip when p is inside the ring's radius)."""
    rho = math.sqrt(py * py + pz * pz)
    if rho > 0.0:
        uy, uz = py / rho, pz / rho
    else:
        uy, uz = 1.0, 0.0  # On the axis every lip point is as close: take +y.
    if rho < R_mouth:
        return x0, R_mouth * uy, R_mouth * uz, ZONE_SHAFT_MOUTH_LIP
    r = min(rho, R_face)
    return x0, r * uy, r * uz, ZONE_SHAFT_FACE


@njit
def _distance2(R_mouth, R_face, x0, ax, ay, az, dx, dy, dz, t):
    px, py, pz = ax + t * dx, ay + t * dy, az + t * dz
    cx, cy, cz, _ = annulus_point(R_mouth, R_face, x0, px, py, pz)
    return (px - cx) ** 2 + (py - cy) ** 2 + (pz - cz) ** 2


@njit
def shaft_closest_floats(R_mouth, R_face, x0, ax, ay, az, bx, by, bz, r_s):
    """The shaft segment a → b (in D) against the mouth annulus.

    Returns (distance of the shaft axis from the annulus, penetration r_s − distance,
    c_x, c_y, c_z (the closest annulus point), n_x, n_y, n_z (unit normal, annulus →
    shaft axis), zone, t (the closest shaft-axis point's parameter), s_x, s_y, s_z
    (that point))."""
    dx, dy, dz = bx - ax, by - ay, bz - az
    best_t, best = 0.0, math.inf
    for k in range(SHAFT_SAMPLES + 1):
        t = k / SHAFT_SAMPLES
        f = _distance2(R_mouth, R_face, x0, ax, ay, az, dx, dy, dz, t)
        if f < best:
            best, best_t = f, t
    lo = max(best_t - 1.0 / SHAFT_SAMPLES, 0.0)
    hi = min(best_t + 1.0 / SHAFT_SAMPLES, 1.0)
    # Golden-section search on [lo, hi]; the sampled best stays a candidate.
    c = hi - _GOLDEN * (hi - lo)
    d = lo + _GOLDEN * (hi - lo)
    fc = _distance2(R_mouth, R_face, x0, ax, ay, az, dx, dy, dz, c)
    fd = _distance2(R_mouth, R_face, x0, ax, ay, az, dx, dy, dz, d)
    while hi - lo > SHAFT_TOLERANCE:
        if fc < fd:
            hi, d, fd = d, c, fc
            c = hi - _GOLDEN * (hi - lo)
            fc = _distance2(R_mouth, R_face, x0, ax, ay, az, dx, dy, dz, c)
        else:
            lo, c, fc = c, d, fd
            d = lo + _GOLDEN * (hi - lo)
            fd = _distance2(R_mouth, R_face, x0, ax, ay, az, dx, dy, dz, d)
    t = 0.5 * (lo + hi)
    f = _distance2(R_mouth, R_face, x0, ax, ay, az, dx, dy, dz, t)
    if best < f:
        t = best_t
    sx, sy, sz = ax + t * dx, ay + t * dy, az + t * dz
    cx, cy, cz, zone = annulus_point(R_mouth, R_face, x0, sx, sy, sz)
    ex, ey, ez = sx - cx, sy - cy, sz - cz
    distance = math.sqrt(ex * ex + ey * ey + ez * ez)
    if distance > 0.0:
        nx, ny, nz = ex / distance, ey / distance, ez / distance
    else:
        nx, ny, nz = 1.0, 0.0, 0.0  # On the annulus itself: out of the mouth plane.
    return distance, r_s - distance, cx, cy, cz, nx, ny, nz, zone, t, sx, sy, sz


SHAFT_PARAMETERS = VectorLayout(
    "ShaftDetectorParameters",
    [
        ("mouth_radius", 1),  # R_mouth [m].
        ("face_radius", 1),  # R_face [m].
        ("depth", 1),  # The mouth plane's x_D, L_cyl + L_cone [m].
        ("shaft_radius", 1),  # r_s [m].
        ("p_APb", 3),  # The shaft's base end (the probe base Pb) in the probe's carrier A [m].
        ("p_APs", 3),  # Its tip end (the back of the tip hemisphere) in A [m].
        ("X_BD", 7),  # The drogue frame D in its carrier B (a PoseVector).
    ],
)


def shaft_geometry(parameters, probe, drogue) -> np.ndarray:
    """The CONTACT_GEOMETRY vector of the shaft against the mouth annulus (its p_DP_D
    is the closest shaft-axis point S; captured and docked are 0).  `parameters` is a
    SHAFT_PARAMETERS sequence; `probe`, `drogue` the FRAME_KINEMATICS of A and B in W."""
    out = np.empty(CONTACT_GEOMETRY.size)
    shaft_geometry_into(out, np.asarray(parameters, dtype=float), np.asarray(probe, dtype=float), np.asarray(drogue, dtype=float))
    return out


@njit
def shaft_geometry_into(out, parameters, probe, drogue) -> None:
    """`shaft_geometry` written into `out` (float64 arrays; compiled)."""
    R_mouth, R_face, x0, r_s = parameters[0], parameters[1], parameters[2], parameters[3]
    q_BDw, q_BDx, q_BDy, q_BDz = parameters[10], parameters[11], parameters[12], parameters[13]
    dbx, dby, dbz = parameters[14], parameters[15], parameters[16]
    aw, aqx, aqy, aqz, pax, pay, paz = probe[0], probe[1], probe[2], probe[3], probe[4], probe[5], probe[6]
    wax, way, waz, vax, vay, vaz = probe[7], probe[8], probe[9], probe[10], probe[11], probe[12]
    bw, bqx, bqy, bqz, pbx, pby, pbz = drogue[0], drogue[1], drogue[2], drogue[3], drogue[4], drogue[5], drogue[6]
    wbx, wby, wbz, vbx, vby, vbz = drogue[7], drogue[8], drogue[9], drogue[10], drogue[11], drogue[12]
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = rotation_rows(aw, aqx, aqy, aqz)
    b00, b01, b02, b10, b11, b12, b20, b21, b22 = rotation_rows(bw, bqx, bqy, bqz)
    # X_WD = X_WB X_BD.
    dx = pbx + b00 * dbx + b01 * dby + b02 * dbz
    dy = pby + b10 * dbx + b11 * dby + b12 * dbz
    dz = pbz + b20 * dbx + b21 * dby + b22 * dbz
    qw, qx, qy, qz = quaternion_product(bw, bqx, bqy, bqz, q_BDw, q_BDx, q_BDy, q_BDz)
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation_rows(qw, qx, qy, qz)
    ends = np.empty(6)
    for k in range(2):
        ux, uy, uz = parameters[4 + 3 * k], parameters[5 + 3 * k], parameters[6 + 3 * k]
        # p_WE = p_WAo + R_WA p_AE, then p_DE = R_WDᵀ (p_WE − p_WD).
        ex = pax + a00 * ux + a01 * uy + a02 * uz - dx
        ey = pay + a10 * ux + a11 * uy + a12 * uz - dy
        ez = paz + a20 * ux + a21 * uy + a22 * uz - dz
        ends[3 * k] = r00 * ex + r10 * ey + r20 * ez
        ends[3 * k + 1] = r01 * ex + r11 * ey + r21 * ez
        ends[3 * k + 2] = r02 * ex + r12 * ey + r22 * ez
    distance, penetration, cx, cy, cz, nx, ny, nz, zone, _, sx, sy, sz = shaft_closest_floats(
        R_mouth, R_face, x0, ends[0], ends[1], ends[2], ends[3], ends[4], ends[5], r_s
    )
    p_WCx = r00 * cx + r01 * cy + r02 * cz + dx
    p_WCy = r10 * cx + r11 * cy + r12 * cz + dy
    p_WCz = r20 * cx + r21 * cy + r22 * cz + dz
    n_Wx = r00 * nx + r01 * ny + r02 * nz
    n_Wy = r10 * nx + r11 * ny + r12 * nz
    n_Wz = r20 * nx + r21 * ny + r22 * nz
    rax, ray, raz = p_WCx - pax, p_WCy - pay, p_WCz - paz
    rbx, rby, rbz = p_WCx - pbx, p_WCy - pby, p_WCz - pbz
    vrx = (vax + way * raz - waz * ray) - (vbx + wby * rbz - wbz * rby)
    vry = (vay + waz * rax - wax * raz) - (vby + wbz * rbx - wbx * rbz)
    vrz = (vaz + wax * ray - way * rax) - (vbz + wbx * rby - wby * rbx)
    out[0], out[1] = distance, penetration
    out[2], out[3], out[4] = cx, cy, cz
    out[5], out[6], out[7] = nx, ny, nz
    out[8], out[9], out[10] = zone, 0.0, 0.0
    out[11], out[12], out[13] = sx, sy, sz
    out[14], out[15], out[16] = p_WCx, p_WCy, p_WCz
    out[17], out[18], out[19] = n_Wx, n_Wy, n_Wz
    out[20], out[21], out[22] = vrx, vry, vrz
    out[23] = -(vrx * n_Wx + vry * n_Wy + vrz * n_Wz)
    out[24], out[25], out[26] = rax, ray, raz
    out[27], out[28], out[29] = rbx, rby, rbz
