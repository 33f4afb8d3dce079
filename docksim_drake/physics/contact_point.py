"""Where on the drogue the probe touched, from the F/T sensor's wrench alone
(docs/hil_rig.md, "Contact-point estimation"): pure functions on floats.

The sensor measures the wrench on the drogue at S: a force F and a torque τ_S about S.
A contact at one point C puts a pure force on the drogue there, so τ_S = p_SC × F and C
lies on the force's line of action

    p(λ) = p0 + λ F̂,    p0 = (F × τ_S) / |F|²  (the line's point closest to S).

Intersected with the drogue's surface (the surfaces of revolution of the profile's four
segments: base disc, docking-cylinder wall, cone wall, front face), the line meets the
surface at a few points; the contact is the one where the force pushes the drogue
outward (into its material: F̂ · n < 0 for the surface normal n toward the free side)
and, among those, where the force lies closest to the inward normal (a contact force
lies inside its friction cone about the normal).  Nothing assumes the force is normal
to the surface, so friction does not bias the estimate (the thesis's method assumed a
frictionless force on the cone, docs/physics.md §8).  At a lip (a ring edge of the
profile) the line passes through the edge; an intersection within `VERTEX_TOLERANCE` of
a vertex is that vertex.

The torque's component along F, F̂ · τ_S, is zero for a point contact; the estimate
reports it (`free_moment`) as a check of the measurement.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from docksim_drake.physics.geometry import (
    ZONE_BASE,
    ZONE_CONE,
    ZONE_CYLINDER,
    ZONE_CYLINDER_LIP,
    ZONE_FACE,
    ZONE_MOUTH_LIP,
    ZONE_NONE,
    DrogueProfile,
)
from docksim_drake.physics.vectors import VectorLayout, rotation_rows

VERTEX_TOLERANCE = 1e-9  # An intersection this close to a profile vertex is the vertex [m].

ESTIMATED_CONTACT = VectorLayout(
    "EstimatedContact",
    [
        ("p_DC_D", 3),  # The estimated contact point, in D [m] (NaN when not valid).
        ("zone", 1),  # Its zone (geometry.ZONE_*), ZONE_NONE when not valid.
        ("valid", 1),  # 1.0 when |F| exceeds the threshold and a consistent intersection exists.
        ("free_moment", 1),  # F̂ · τ_S, zero for a point contact [N m].
    ],
)

ESTIMATOR_PARAMETERS = VectorLayout(
    "ContactPointEstimatorParameters",
    [
        ("profile", 5),  # The DrogueProfile (R_cyl, L_cyl, L_cone, R_mouth, R_face) [m].
        ("X_SD", 7),  # The drogue frame D on the sensor S (PoseVector).
        ("threshold", 1),  # The least |F| for a valid estimate [N].
    ],
)

# The profile's segments (vertex i to vertex i + 1), their zones and the zones of their
# end vertices (geometry.py's conventions).
_SEGMENT_ZONES = (ZONE_BASE, ZONE_CYLINDER, ZONE_CONE, ZONE_FACE)
_VERTEX_ZONES = (ZONE_BASE, ZONE_BASE, ZONE_CYLINDER_LIP, ZONE_MOUTH_LIP, ZONE_FACE)

_NAN3 = (math.nan, math.nan, math.nan)


class ContactEstimate(NamedTuple):
    p_DC: tuple[float, float, float]  # In D [m]; NaN when not valid.
    zone: int
    valid: bool
    free_moment: float  # [N m].


def line_of_action(wrench_S) -> tuple[tuple[float, float, float], tuple[float, float, float], float, float]:
    """(p0, F̂, |F|, F̂ · τ) of a WrenchVector [τ; F] about S: the point of the force's line
    of action closest to S, its unit direction, the force's magnitude and the free
    moment.  p0 and F̂ are NaN for a zero force."""
    tx, ty, tz, fx, fy, fz = wrench_S
    f2 = fx * fx + fy * fy + fz * fz
    if not f2 > 0.0:
        return _NAN3, _NAN3, 0.0, 0.0
    f = math.sqrt(f2)
    p0 = ((fy * tz - fz * ty) / f2, (fz * tx - fx * tz) / f2, (fx * ty - fy * tx) / f2)
    u = (fx / f, fy / f, fz / f)
    return p0, u, f, u[0] * tx + u[1] * ty + u[2] * tz


def _segments(profile: DrogueProfile):
    """(x_a, ρ_a, x_b, ρ_b, n_x, n_ρ) of the four segments, with the free-side normal."""
    R_cyl, L_cyl, L_cone, R_mouth, R_face = profile
    L = L_cyl + L_cone
    dr = R_mouth - R_cyl
    h = math.hypot(L_cone, dr)
    return (
        (0.0, 0.0, 0.0, R_cyl, 1.0, 0.0),
        (0.0, R_cyl, L_cyl, R_cyl, 0.0, -1.0),
        (L_cyl, R_cyl, L, R_mouth, dr / h, -L_cone / h),
        (L, R_mouth, L, R_face, 1.0, 0.0),
    )


def line_surface_points(profile: DrogueProfile, p, u) -> list[tuple[float, tuple[float, float, float], int, float]]:
    """Every point where the line p + λ u (in D) meets the drogue surface, as
    (λ, point, zone, u · n) with n the surface's free-side normal there (at a vertex, the
    smaller u · n of its two segments)."""
    px, py, pz = p
    ux, uy, uz = u
    segments = _segments(profile)
    found = []
    for i, (xa, ra, xb, rb, nx, nr) in enumerate(segments):
        roots = []
        if xb == xa:  # A disc or an annulus in the plane x = x_a.
            if ux != 0.0:
                roots.append((xa - px) / ux)
        else:  # A cylinder or a cone: ρ = c + k x, c + k x ≥ 0.
            k = (rb - ra) / (xb - xa)
            c = ra - k * xa
            g = c + k * px
            a = uy * uy + uz * uz - k * k * ux * ux
            b = 2.0 * (py * uy + pz * uz - k * ux * g)
            c0 = py * py + pz * pz - g * g
            if abs(a) > 1e-14:
                disc = b * b - 4.0 * a * c0
                if disc >= 0.0:
                    sq = math.sqrt(disc)
                    q = -0.5 * (b + math.copysign(sq, b))  # Numerically stable roots.
                    roots.append(q / a)
                    if q != 0.0:
                        roots.append(c0 / q)
            elif b != 0.0:
                roots.append(-c0 / b)
        length = math.hypot(xb - xa, rb - ra)
        for lam in roots:
            x, y, z = px + lam * ux, py + lam * uy, pz + lam * uz
            rho = math.hypot(y, z)
            if xb == xa:
                s = (rho - ra) / (rb - ra)
            else:
                if (ra + (x - xa) * (rb - ra) / (xb - xa)) < -VERTEX_TOLERANCE:
                    continue  # The cone's other nappe.
                s = (x - xa) / (xb - xa)
            slack = VERTEX_TOLERANCE / length
            if not -slack <= s <= 1.0 + slack:
                continue
            if rho > 1e-100:
                ey, ez = y / rho, z / rho
            else:
                ey, ez = 1.0, 0.0
            score = ux * nx + (uy * ey + uz * ez) * nr
            vertex = None
            if s * length <= VERTEX_TOLERANCE:
                vertex = i
            elif (1.0 - s) * length <= VERTEX_TOLERANCE:
                vertex = i + 1
            if vertex is None:
                found.append((lam, (x, y, z), _SEGMENT_ZONES[i], score))
                continue
            # At a vertex (a ring edge): the vertex itself, the better of its segments' normals.
            vx, vr = (xa, ra) if vertex == i else (xb, rb)
            for j in (vertex - 1, vertex):
                if 0 <= j < len(segments):
                    score = min(score, ux * segments[j][4] + (uy * ey + uz * ez) * segments[j][5])
            if vertex == len(segments):  # The face's outer rim: beyond it, the target's side (normal +ρ).
                score = min(score, uy * ey + uz * ez)
            found.append((lam, (vx, vr * ey, vr * ez), _VERTEX_ZONES[vertex], score))
    return found


def estimate_contact_point(profile: DrogueProfile, X_SD, wrench_S, threshold: float) -> ContactEstimate:
    """The contact point on the drogue (in D) of the wrench on the drogue at S, S axes
    (`wrench_S`, a WrenchVector), the drogue frame D being on the sensor at `X_SD` (a
    PoseVector); not valid when |F| ≤ `threshold` [N] or no intersection of its line of
    action has the force pushing the drogue outward."""
    p0, u, f, free = line_of_action(wrench_S)
    if not f > threshold:
        return ContactEstimate(_NAN3, ZONE_NONE, False, free)
    r = rotation_rows(*X_SD[0:4])
    dx, dy, dz = p0[0] - X_SD[4], p0[1] - X_SD[5], p0[2] - X_SD[6]
    p_D = (r[0] * dx + r[3] * dy + r[6] * dz, r[1] * dx + r[4] * dy + r[7] * dz, r[2] * dx + r[5] * dy + r[8] * dz)
    u_D = (
        r[0] * u[0] + r[3] * u[1] + r[6] * u[2],
        r[1] * u[0] + r[4] * u[1] + r[7] * u[2],
        r[2] * u[0] + r[5] * u[1] + r[8] * u[2],
    )
    best = None
    for _, point, zone, score in line_surface_points(profile, p_D, u_D):
        if score < 0.0 and (best is None or score < best[2]):
            best = (point, zone, score)
    if best is None:
        return ContactEstimate(_NAN3, ZONE_NONE, False, free)
    return ContactEstimate(best[0], best[1], True, free)
