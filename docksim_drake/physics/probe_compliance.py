"""The quasi-static flexible probe (docs/physics.md §10.1, "The quasi-static probe"): the
probe tube's static tip compliance in series with the Hertz contact, without the tube's
inertia.

A cantilever tube of length L, Young's modulus E, second moment I and section A gives
at its tip the compliances c_lat = L³/(3EI) across its axis and c_ax = L/(EA) along it.
Along the contact normal n (the probe's axis a, both unit vectors in W) the tip gives
c_n = c_lat + (c_ax − c_lat)(n·a)².  In series with the Hertz contact the rigid
probe's penetration δ splits into the contact's δ_c and the tip's deflection along n,

    K_c δ_c^n = (δ − δ_c) / c_n,

the same force through both springs.  The elastic energy stored is the contact's and
the tube's, K_c δ_c^(n+1)/(n+1) + (δ − δ_c)²/(2 c_n).  The contact law takes δ_c for its
penetration and the share ds = dδ_c/dδ = 1/(1 + c_n K_c n δ_c^(n−1)) of the penetration
rate (the rate the same split gives); the friction and the lever arms are the rigid
probe's (the tip's deflection, a fraction of a millimetre, moves them by as much).
"""

from __future__ import annotations

import math

from docksim_drake.core.jit import njit


def tube_compliances(length: float, outer_diameter: float, inner_diameter: float, youngs_modulus: float) -> tuple[float, float]:
    """(c_lat, c_ax) [m/N] of a cantilever tube's tip: L³/(3EI) across, L/(EA) along."""
    I = math.pi * (outer_diameter**4 - inner_diameter**4) / 64.0
    A = math.pi * (outer_diameter**2 - inner_diameter**2) / 4.0
    return length**3 / (3.0 * youngs_modulus * I), length / (youngs_modulus * A)


@njit
def normal_compliance(distance, nx, ny, nz, rx, ry, rz, c_lat, c_ax) -> float:
    """c_n [m/N] along the contact normal n (W), the probe's axis from its carrier's
    origin to the tip centre: the contact point's lever arm r = p_AoC plus `distance`
    (R_p − δ) along n (the carrier's origin is on the probe's axis)."""
    ax, ay, az = rx + distance * nx, ry + distance * ny, rz + distance * nz
    norm = math.sqrt(ax * ax + ay * ay + az * az)
    if not norm > 0.0:
        return c_lat
    cos = (nx * ax + ny * ay + nz * az) / norm
    return c_lat + (c_ax - c_lat) * cos * cos


@njit
def series_penetration(delta, stiffness, exponent, c_n) -> float:
    """δ_c in (0, δ] with K_c δ_c^n = (δ − δ_c)/c_n (module docstring): Newton's method
    kept inside a shrinking bracket, to a relative 1e-14 of δ."""
    if not delta > 0.0:
        return delta
    if not c_n > 0.0:
        return delta
    lo, hi = 0.0, delta
    x = delta
    for _ in range(100):
        h = stiffness * x**exponent - (delta - x) / c_n
        if h > 0.0:
            hi = x
        else:
            lo = x
        dh = stiffness * exponent * x ** (exponent - 1.0) + 1.0 / c_n
        step = x - h / dh
        x = step if lo < step < hi else 0.5 * (lo + hi)
        if hi - lo <= 1e-14 * delta or abs(h) * c_n <= 1e-15 * delta:
            break
    return x


@njit
def series_share(delta_c, stiffness, exponent, c_n) -> float:
    """dδ_c/dδ = 1/(1 + c_n K_c n δ_c^(n−1)): the contact's share of the penetration rate."""
    if not delta_c > 0.0:
        return 1.0
    return 1.0 / (1.0 + c_n * stiffness * exponent * delta_c ** (exponent - 1.0))


@njit
def series_potential(delta, stiffness, exponent, c_n) -> float:
    """The elastic energy of the contact and the tube in series at the rigid
    penetration δ [J]: K_c δ_c^(n+1)/(n+1) + (δ − δ_c)²/(2 c_n); the Hertz potential
    when c_n = 0."""
    if not delta > 0.0:
        return 0.0
    if not c_n > 0.0:
        return stiffness * delta ** (exponent + 1.0) / (exponent + 1.0)
    x = series_penetration(delta, stiffness, exponent, c_n)
    return stiffness * x ** (exponent + 1.0) / (exponent + 1.0) + (delta - x) ** 2 / (2.0 * c_n)


@njit
def contact_potential(delta, distance, nx, ny, nz, rx, ry, rz, stiffness, exponent, c_lat, c_ax) -> float:
    """`series_potential` at a contact's geometry (its penetration, distance, normal and
    lever arm, as `normal_compliance` takes them) [J]: the Hertz potential for a rigid
    probe (c_lat = c_ax = 0)."""
    if not delta > 0.0:
        return 0.0
    c_n = normal_compliance(distance, nx, ny, nz, rx, ry, rz, c_lat, c_ax) if c_lat > 0.0 or c_ax > 0.0 else 0.0
    return series_potential(delta, stiffness, exponent, c_n)
