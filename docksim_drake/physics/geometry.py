"""Drogue geometry and the analytic closest-point collision detector (docs/physics.md §3).

The drogue is a surface of revolution about the drogue axis x_D.  In the meridian
half-plane (axial coordinate x, radius ρ) its cavity is the polyline

    (0, 0) → (0, R_cyl) → (L_cyl, R_cyl) → (L_cyl + L_cone, R_mouth) → (L_cyl + L_cone, R_face)

i.e. the base disc, the docking-cylinder wall, the cone wall and the target's front face
outside the mouth.  The free region is the cavity plus the half-space in front of the
face.  Everything here is a pure function of floats: no Drake, no state.  The
detector's functions are compiled (`docksim_drake/core/jit.py`): `detect_floats` is what the
compiled hot path calls, `detect` and `closest_point_meridian` are the same functions
for Python callers, with the profile as a `DrogueProfile`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from docksim_drake.core.jit import njit

# Zone codes.  The index is what the detector outputs and what `timeseries.npz`
# stores in `zone`; `ZONE_NAMES[code]` is its name.
ZONE_NONE = 0  # No feature is within reach of the tip (reported when apart).
ZONE_CONE = 1
ZONE_CYLINDER_LIP = 2
ZONE_CYLINDER = 3
ZONE_BASE = 4
ZONE_MOUTH_LIP = 5
ZONE_FACE = 6
ZONE_NAMES = ("none", "cone", "cylinder_lip", "cylinder", "base", "mouth_lip", "face")


class DrogueProfile(NamedTuple):
    """Dimensions of the drogue cavity [m].

    A NamedTuple: cheap to make from a Context's numeric parameters on every
    evaluation (the detector's hot path), and hashable."""

    cylinder_radius: float
    cylinder_length: float
    cone_length: float
    mouth_radius: float
    face_radius: float

    @property
    def depth(self) -> float:
        """Axial position of the mouth plane, L_cyl + L_cone [m]."""
        return self.cylinder_length + self.cone_length

    def vertices(self) -> np.ndarray:
        """The profile polyline as a (5, 2) array of (x, ρ) [m]."""
        return np.array(_polyline(self))

    def cavity_radius(self, x: float) -> float:
        """Radius of the cavity wall at axial position 0 ≤ x ≤ depth [m]."""
        return _cavity_radius(
            float(self.cylinder_radius), float(self.cylinder_length), float(self.cone_length), float(self.mouth_radius), float(x)
        )


def _polyline(profile: DrogueProfile) -> tuple[tuple[float, float], ...]:
    """The five profile vertices (x, ρ) as plain floats [m]."""
    R_cyl, L_cyl, L_cone, R_mouth, R_face = profile
    L = L_cyl + L_cone
    return ((0.0, 0.0), (0.0, R_cyl), (L_cyl, R_cyl), (L, R_mouth), (L, R_face))


class DrogueContact(NamedTuple):
    """What the detector knows about the tip centre P against the drogue."""

    distance: float  # Signed distance of P from the surface, > 0 in the free region [m].
    penetration: float  # δ = R_p − distance; contact iff δ > 0 [m].
    p_DC: tuple[float, float, float]  # Closest surface point, in D [m].
    n_D: tuple[float, float, float]  # Unit normal, surface → tip centre (free side), in D.
    zone: int  # The closest feature (ZONE_*); ZONE_NONE only for a non-finite p_DP.
    captured: bool  # Tip centre inside the docking cylinder.
    docked: bool  # Tip centre within R_p + tolerance of the base.


# Segment i joins vertex i and vertex i+1; its zone (its unit normal toward the free
# side in the (x, ρ) half-plane is in `_closest_point_meridian`).
_SEGMENT_ZONES = (ZONE_BASE, ZONE_CYLINDER, ZONE_CONE, ZONE_FACE)
# Vertex zones: the convex ring edges are their own features; the concave base corner
# and the axis point belong to the base, the outer rim of the face to the face.
_VERTEX_ZONES = (ZONE_BASE, ZONE_BASE, ZONE_CYLINDER_LIP, ZONE_MOUTH_LIP, ZONE_FACE)


def is_free(profile: DrogueProfile, x: float, rho: float) -> bool:
    """True when (x, ρ) lies in the free region: cavity or in front of the face."""
    R_cyl, L_cyl, L_cone, R_mouth, _ = profile
    return _is_free(float(R_cyl), float(L_cyl), float(L_cone), float(R_mouth), float(x), float(rho))


@njit
def _cavity_radius(R_cyl, L_cyl, L_cone, R_mouth, x):
    if x <= L_cyl:
        return R_cyl
    s = (x - L_cyl) / L_cone
    return R_cyl + s * (R_mouth - R_cyl)


@njit
def _is_free(R_cyl, L_cyl, L_cone, R_mouth, x, rho):
    if x >= L_cyl + L_cone:
        return True
    if x < 0.0:
        return False
    return rho <= _cavity_radius(R_cyl, L_cyl, L_cone, R_mouth, x)


def closest_point_meridian(
    profile: DrogueProfile, x: float, rho: float
) -> tuple[float, float, float, float, float, int]:
    """Closest point of the profile to (x, ρ).

    Returns (x_c, ρ_c, signed distance, n_x, n_ρ, zone) with (n_x, n_ρ) the unit
    normal from the surface toward (x, ρ) on the free side.
    """
    return _closest_point_meridian(*(float(v) for v in profile), float(x), float(rho))


@njit
def _closest_point_meridian(R_cyl, L_cyl, L_cone, R_mouth, R_face, x, rho):
    # The profile's five vertices (`_polyline`), compiled (docksim_drake/core/jit.py).
    L = L_cyl + L_cone
    Vx = (0.0, 0.0, L_cyl, L, L)
    Vr = (0.0, R_cyl, R_cyl, R_mouth, R_face)
    best_d2 = math.inf
    bcx = bcr = bdx = bdr = 0.0
    bseg = 0
    bzone = ZONE_NONE
    bvertex = True
    for i in range(4):
        ax, ar = Vx[i], Vr[i]
        bx, br = Vx[i + 1], Vr[i + 1]
        ex, er = bx - ax, br - ar
        len2 = ex * ex + er * er
        t = ((x - ax) * ex + (rho - ar) * er) / len2
        if t <= 0.0:
            cx, cr, zone = ax, ar, _VERTEX_ZONES[i]
            on_vertex = True
        elif t >= 1.0:
            cx, cr, zone = bx, br, _VERTEX_ZONES[i + 1]
            on_vertex = True
        else:
            cx, cr, zone = ax + t * ex, ar + t * er, _SEGMENT_ZONES[i]
            on_vertex = False
        dx, dr = x - cx, rho - cr
        d2 = dx * dx + dr * dr
        # Prefer a segment interior over a vertex at an equal distance, so that a
        # point exactly on a wall is reported with that wall's zone and normal.
        if d2 < best_d2 or (d2 == best_d2 and not on_vertex and bvertex):
            best_d2 = d2
            bcx, bcr, bdx, bdr, bseg, bvertex, bzone = cx, cr, dx, dr, i, on_vertex, zone
    dist = math.hypot(bdx, bdr)  # Not sqrt(best_d2): the squares of tiny offsets underflow.
    sign = 1.0 if _is_free(R_cyl, L_cyl, L_cone, R_mouth, x, rho) else -1.0
    if bvertex and dist > 0.0:
        # Scaled first, so that the direction stays a unit vector even for subnormal
        # offsets, whose quotient by their (rounded) norm is not.
        m = max(abs(bdx), abs(bdr))
        ux, ur = bdx / m, bdr / m
        h = math.hypot(ux, ur)
        nx, nr = sign * ux / h, sign * ur / h
    elif bseg == 2:
        # On a wall the normal is the wall's own: exact, and defined at d = 0.  (Inside
        # the material, q − c points away from the free side and `sign` flips it back.)
        # Cone wall: direction (L_cone, ΔR); the free side is toward the axis.
        dR = R_mouth - R_cyl
        h = math.hypot(L_cone, dR)
        nx, nr = dR / h, -L_cone / h
    elif bseg == 1:
        nx, nr = 0.0, -1.0
    else:
        nx, nr = 1.0, 0.0
    return bcx, bcr, sign * dist, nx, nr, bzone


def signed_distance_meridian(profile: DrogueProfile, x, rho) -> np.ndarray:
    """Signed distance of meridian points (x, ρ) from the profile, > 0 in the free
    region: the distance `closest_point_meridian` returns, vectorised over arrays of
    any (broadcastable) shape [m].

    The same projections onto the four segments, the clamped ends taken as the
    vertices themselves, and the sign of `is_free`; for plots and whole grids of
    points, where a Python call per point would cost too much."""
    x = np.asarray(x, dtype=float)
    rho = np.asarray(rho, dtype=float)
    V = _polyline(profile)
    d2 = np.full(np.broadcast(x, rho).shape, np.inf)
    for (ax, ar), (bx, br) in zip(V[:-1], V[1:]):
        ex, er = bx - ax, br - ar
        t = ((x - ax) * ex + (rho - ar) * er) / (ex * ex + er * er)
        cx = np.where(t <= 0.0, ax, np.where(t >= 1.0, bx, ax + t * ex))
        cr = np.where(t <= 0.0, ar, np.where(t >= 1.0, br, ar + t * er))
        d2 = np.minimum(d2, (x - cx) ** 2 + (rho - cr) ** 2)
    wall = np.where(
        x <= profile.cylinder_length,
        profile.cylinder_radius,
        profile.cylinder_radius
        + (x - profile.cylinder_length) / profile.cone_length * (profile.mouth_radius - profile.cylinder_radius),
    )
    free = (x >= profile.depth) | ((x >= 0.0) & (rho <= wall))
    return np.where(free, 1.0, -1.0) * np.sqrt(d2)


def detect(
    profile: DrogueProfile,
    p_DP: tuple[float, float, float] | np.ndarray,
    tip_radius: float,
    docking_tolerance: float = 0.0,
) -> DrogueContact:
    """The closest drogue point to the probe tip centre p_DP (in D, [m])."""
    d, penetration, cx, cy, cz, nx, ny, nz, zone, captured, docked = detect_floats(
        *(float(v) for v in profile),
        float(p_DP[0]), float(p_DP[1]), float(p_DP[2]),
        float(tip_radius), float(docking_tolerance),
    )  # fmt: skip
    return DrogueContact(d, penetration, (cx, cy, cz), (nx, ny, nz), int(zone), bool(captured), bool(docked))


@njit
def detect_floats(R_cyl, L_cyl, L_cone, R_mouth, R_face, x, y, z, tip_radius, docking_tolerance):
    """`detect` on floats, for compiled callers: (distance, penetration, p_DC (3), n_D
    (3), zone, captured, docked)."""
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        nan = math.nan
        return nan, nan, nan, nan, nan, nan, nan, nan, ZONE_NONE, False, False
    rho = math.hypot(y, z)
    if rho > 1e-100:  # Beyond subnormals, where y / ρ loses its precision.
        ey, ez = y / rho, z / rho
    else:
        ey, ez = 1.0, 0.0  # Any fixed radial direction on the axis.
    cx, cr, d, nx, nr, zone = _closest_point_meridian(R_cyl, L_cyl, L_cone, R_mouth, R_face, x, rho)
    captured = 0.0 <= x <= L_cyl and rho <= R_cyl
    docked = captured and x <= tip_radius + docking_tolerance
    return d, tip_radius - d, cx, cr * ey, cr * ez, nx, nr * ey, nr * ez, zone, captured, docked


def sample_surface(profile: DrogueProfile, spacing: float) -> np.ndarray:
    """Points (x, ρ) along the profile polyline, at most `spacing` apart [m].

    Used by the property tests and `docksim verify` as the brute-force reference.
    """
    V = profile.vertices()
    pts = []
    for a, b in zip(V[:-1], V[1:]):
        n = max(2, int(math.ceil(np.linalg.norm(b - a) / spacing)) + 1)
        s = np.linspace(0.0, 1.0, n)[:, None]
        pts.append(a + s * (b - a))
    return np.concatenate(pts)
