"""Contact force laws (docs/physics.md §4): Hertz stiffness, damping laws and friction laws.

Pure functions on floats.  Sign conventions: δ > 0 is penetration, δ̇ = −v_r · n is
the penetration rate (> 0 while approaching), the normal n points from the drogue
surface toward the probe tip, and the forces returned act on the chaser.

The laws are compiled (docksim_drake/core/jit.py): the `*_code` forms take the laws as
integer codes (DAMPING_*, FRICTION_*), for compiled callers; the forms that take the
laws' names are the same functions for Python callers.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from docksim_drake.core.jit import njit

DAMPING_LAWS = ("thesis", "hunt_crossley", "lankarani_nikravesh", "flores", "none")
FRICTION_LAWS = ("adams_step", "thesis_sine", "none")
# Integer codes of the laws (their index in the tuples above), for the compiled functions.
DAMPING_THESIS, DAMPING_HUNT_CROSSLEY, DAMPING_LANKARANI_NIKRAVESH, DAMPING_FLORES, DAMPING_NONE = range(5)
FRICTION_ADAMS_STEP, FRICTION_THESIS_SINE, FRICTION_NONE = range(3)

# Restitution-based laws divide by the latched impact speed; below this the impact is
# treated as this slow (a resting contact), which keeps the damping finite [m/s].
MIN_IMPACT_SPEED = 1e-6


def damping_code(damping_law: str) -> int:
    """The integer code of a damping law's name."""
    if damping_law not in DAMPING_LAWS:
        raise ValueError(f"unknown damping law {damping_law!r}")
    return DAMPING_LAWS.index(damping_law)


def friction_code(friction_law: str) -> int:
    """The integer code of a friction law's name."""
    if friction_law not in FRICTION_LAWS:
        raise ValueError(f"unknown friction law {friction_law!r}")
    return FRICTION_LAWS.index(friction_law)


def effective_modulus(E_p: float, nu_p: float, E_d: float, nu_d: float) -> float:
    """E* from 1/E* = (1−ν_p²)/E_p + (1−ν_d²)/E_d [Pa]."""
    return 1.0 / ((1.0 - nu_p**2) / E_p + (1.0 - nu_d**2) / E_d)


def hertz_stiffness(E_p: float, nu_p: float, E_d: float, nu_d: float, R_p: float) -> float:
    """K_c = (4/3) E* sqrt(R_p) for a sphere of radius R_p on a plane [N/m^1.5]."""
    return 4.0 / 3.0 * effective_modulus(E_p, nu_p, E_d, nu_d) * math.sqrt(R_p)


def uses_impact_speed(damping_law: str) -> bool:
    """True for the laws whose damping depends on the latched impact speed v_i."""
    return damping_law in ("hunt_crossley", "lankarani_nikravesh", "flores")


def normal_force(
    delta: float,
    delta_dot: float,
    K_c: float,
    exponent: float,
    damping_law: str,
    *,
    damping_ratio: float = 0.01,
    damping_exponent: float = 1.4,
    restitution: float = 1.0,
    impact_speed: float = 0.0,
) -> float:
    """f_n = max(0, K_c δ^n + D) [N]; zero when δ ≤ 0."""
    return normal_force_code(
        float(delta), float(delta_dot), float(K_c), float(exponent), damping_code(damping_law),
        float(damping_ratio), float(damping_exponent), float(restitution), float(impact_speed),
    )  # fmt: skip


@njit
def normal_force_code(delta, delta_dot, K_c, exponent, law, damping_ratio, damping_exponent, restitution, impact_speed):
    """`normal_force` with the law as its code (DAMPING_*), for compiled callers."""
    if delta <= 0.0:
        return 0.0
    elastic = K_c * delta**exponent
    if law == DAMPING_THESIS:
        D = damping_ratio * K_c * delta**damping_exponent * delta_dot
    elif law == DAMPING_NONE:
        D = 0.0
    else:
        e = restitution
        v_i = max(impact_speed, MIN_IMPACT_SPEED)
        if law == DAMPING_HUNT_CROSSLEY:
            c = 3.0 * (1.0 - e) / (2.0 * v_i)
        elif law == DAMPING_LANKARANI_NIKRAVESH:
            c = 3.0 * (1.0 - e * e) / (4.0 * v_i)
        else:  # DAMPING_FLORES
            c = 8.0 * (1.0 - e) / (5.0 * e * v_i)
        D = elastic * c * delta_dot
    return max(0.0, elastic + D)


@njit
def _smoothstep(x: float) -> float:
    """h(x) = 3x² − 2x³ (the ADAMS STEP cubic on [0, 1])."""
    return x * x * (3.0 - 2.0 * x)


def friction_coefficient(
    slip_speed: float,
    friction_law: str,
    mu_static: float,
    mu_dynamic: float,
    stiction_velocity: float,
    transition_velocity: float,
) -> float:
    """μ(s) for a slip speed s ≥ 0 [m/s]; the force opposes the slip."""
    return friction_coefficient_code(
        float(slip_speed), friction_code(friction_law),
        float(mu_static), float(mu_dynamic), float(stiction_velocity), float(transition_velocity),
    )  # fmt: skip


@njit
def friction_coefficient_code(s, law, mu_static, mu_dynamic, stiction_velocity, transition_velocity):
    """`friction_coefficient` with the law as its code (FRICTION_*), for compiled callers."""
    if law == FRICTION_ADAMS_STEP:
        v_s, v_d = stiction_velocity, transition_velocity
        if s <= v_s:
            return mu_static * (-1.0 + 2.0 * _smoothstep((s + v_s) / (2.0 * v_s)))
        if s <= v_d:
            return mu_static + (mu_dynamic - mu_static) * _smoothstep((s - v_s) / (v_d - v_s))
        return mu_dynamic
    if law == FRICTION_THESIS_SINE:
        if s < transition_velocity:
            return mu_static * math.sin(0.75 * math.pi * s / transition_velocity)
        return mu_dynamic
    return 0.0  # FRICTION_NONE


def hertz_potential(delta: float, K_c: float, exponent: float = 1.5) -> float:
    """Elastic energy stored at penetration δ: K_c δ^(n+1)/(n+1) [J] (2/5 K_c δ^2.5)."""
    if delta <= 0.0:
        return 0.0
    return K_c * delta ** (exponent + 1.0) / (exponent + 1.0)


class ContactLaws(NamedTuple):
    """Which damping and friction laws: construction-time choices (they decide which
    state and events the contact system declares)."""

    damping: str = "thesis"  # One of DAMPING_LAWS.
    friction: str = "adams_step"  # One of FRICTION_LAWS.

    def check(self) -> "ContactLaws":
        damping_code(self.damping)
        friction_code(self.friction)
        return self


class ContactCoefficients(NamedTuple):
    """The numbers the contact law needs (SI units), in the order of the contact
    system's numeric parameter vector: a sweep changes them in the Context."""

    stiffness: float  # K_c [N/m^n].
    exponent: float = 1.5  # Hertz exponent n [-].
    damping_ratio: float = 0.01  # `thesis` law: β = damping_ratio · K_c [s·m^(n−γ−1)]: s·m^−0.9 for n = 1.5, γ = 1.4.
    damping_exponent: float = 1.4  # `thesis` law: γ [-].
    restitution: float = 1.0  # e for the restitution-based laws [-].
    mu_static: float = 0.15  # [-].
    mu_dynamic: float = 0.10  # [-].
    stiction_velocity: float = 2.5e-4  # v_s [m/s].
    transition_velocity: float = 5e-4  # v_d [m/s].
    # The Hertz law holds for δ ≪ R_p.  Beyond this penetration the force is evaluated
    # at it, so that a trial stage of a step the integrator will reject cannot overflow
    # (seen with runge_kutta5 at accuracy 1e-8: a trial stage overflowed to inf and NaN,
    # and the retries of the rejected step never ended).  The diagrams set R_p.
    max_penetration: float = math.inf  # [m].
    # The largest friction force per unit slip speed, f_t ≤ c_max·s: the stiction slope
    # a sampled loop can resolve (docs/physics.md §6.7).  The continuous numerical model
    # resolves any slope and leaves it infinite; the HIL rig's hardware contact sets it to
    # 1/(T·w_max), the force that stops the simulated pair's slip within one loop period.
    friction_damping_limit: float = math.inf  # [N s/m].
    # The quasi-static flexible probe's tip compliances in series with the contact
    # (physics/probe_compliance.py, docs/physics.md §10.1); 0: the rigid probe.
    probe_lateral_compliance: float = 0.0  # c_lat = L³/(3EI) [m/N].
    probe_axial_compliance: float = 0.0  # c_ax = L/(EA) [m/N].


# `contact_force_code` and `contact_force_into` read the coefficients by index, in this order.
assert ContactCoefficients._fields == (
    "stiffness", "exponent", "damping_ratio", "damping_exponent", "restitution",
    "mu_static", "mu_dynamic", "stiction_velocity", "transition_velocity", "max_penetration",
    "friction_damping_limit", "probe_lateral_compliance", "probe_axial_compliance",
)  # fmt: skip


def contact_force(
    laws: ContactLaws,
    c: ContactCoefficients,
    delta: float,
    n: tuple[float, float, float],
    v_r: tuple[float, float, float],
    impact_speed: float = 0.0,
) -> tuple[tuple[float, float, float], float, float]:
    """Total contact force on the chaser, in the frame of n and v_r.

    v_r is the velocity of the chaser's material point at the contact point minus the
    target's.  Returns (F, f_n, f_t): the force, its normal magnitude and the friction
    magnitude [N].  Zero when δ ≤ 0.
    """
    Fx, Fy, Fz, f_n, f_t = contact_force_code(
        damping_code(laws.damping), friction_code(laws.friction), np.asarray(c, dtype=float), float(delta),
        float(n[0]), float(n[1]), float(n[2]), float(v_r[0]), float(v_r[1]), float(v_r[2]), float(impact_speed),
    )  # fmt: skip
    return (Fx, Fy, Fz), f_n, f_t


@njit
def contact_force_code(damping, friction, c, delta, nx, ny, nz, vx, vy, vz, impact_speed):
    """`contact_force` for compiled callers: the laws as their codes, the coefficients
    `c` as a float64 array in ContactCoefficients order; returns (Fx, Fy, Fz, f_n, f_t)."""
    if delta <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    stiffness, exponent, damping_ratio, damping_exponent, restitution = c[0], c[1], c[2], c[3], c[4]
    mu_static, mu_dynamic, stiction_velocity, transition_velocity, max_penetration = c[5], c[6], c[7], c[8], c[9]
    friction_damping_limit = c[10]
    delta = min(delta, max_penetration)
    vn = vx * nx + vy * ny + vz * nz
    f_n = normal_force_code(
        delta, -vn, stiffness, exponent, damping, damping_ratio, damping_exponent, restitution, impact_speed
    )
    Fx, Fy, Fz = f_n * nx, f_n * ny, f_n * nz
    f_t = 0.0
    if friction != FRICTION_NONE and f_n > 0.0:
        tx, ty, tz = vx - vn * nx, vy - vn * ny, vz - vn * nz
        s = math.sqrt(tx * tx + ty * ty + tz * tz)
        if s > 0.0:
            mu = friction_coefficient_code(s, friction, mu_static, mu_dynamic, stiction_velocity, transition_velocity)
            f_t = min(mu * f_n, friction_damping_limit * s)  # inf · s > 0: the law itself.
            k = -f_t / s
            Fx, Fy, Fz = Fx + k * tx, Fy + k * ty, Fz + k * tz
    return Fx, Fy, Fz, f_n, f_t
