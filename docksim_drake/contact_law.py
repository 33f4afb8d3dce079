"""Contact force laws (docs/physics.md §4): Hertz stiffness, damping laws and friction laws.

Pure functions on floats.  Sign conventions: δ > 0 is penetration, δ̇ = −v_r · n is
the penetration rate (> 0 while approaching), the normal n points from the drogue
surface toward the probe tip, and the forces returned act on the chaser.
"""

from __future__ import annotations

import math
from typing import NamedTuple

DAMPING_LAWS = ("thesis", "hunt_crossley", "lankarani_nikravesh", "flores", "none")
FRICTION_LAWS = ("adams_step", "thesis_sine", "none")

# Restitution-based laws divide by the latched impact speed; below this the impact is
# treated as this slow (a resting contact), which keeps the damping finite [m/s].
MIN_IMPACT_SPEED = 1e-6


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
    if delta <= 0.0:
        return 0.0
    elastic = K_c * delta**exponent
    if damping_law == "thesis":
        D = damping_ratio * K_c * delta**damping_exponent * delta_dot
    elif damping_law == "none":
        D = 0.0
    else:
        e = restitution
        v_i = max(impact_speed, MIN_IMPACT_SPEED)
        if damping_law == "hunt_crossley":
            c = 3.0 * (1.0 - e) / (2.0 * v_i)
        elif damping_law == "lankarani_nikravesh":
            c = 3.0 * (1.0 - e * e) / (4.0 * v_i)
        elif damping_law == "flores":
            c = 8.0 * (1.0 - e) / (5.0 * e * v_i)
        else:
            raise ValueError(f"unknown damping law {damping_law!r}")
        D = elastic * c * delta_dot
    return max(0.0, elastic + D)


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
    s = slip_speed
    if friction_law == "adams_step":
        v_s, v_d = stiction_velocity, transition_velocity
        if s <= v_s:
            return mu_static * (-1.0 + 2.0 * _smoothstep((s + v_s) / (2.0 * v_s)))
        if s <= v_d:
            return mu_static + (mu_dynamic - mu_static) * _smoothstep((s - v_s) / (v_d - v_s))
        return mu_dynamic
    if friction_law == "thesis_sine":
        if s < transition_velocity:
            return mu_static * math.sin(0.75 * math.pi * s / transition_velocity)
        return mu_dynamic
    if friction_law == "none":
        return 0.0
    raise ValueError(f"unknown friction law {friction_law!r}")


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
        if self.damping not in DAMPING_LAWS:
            raise ValueError(f"unknown damping law {self.damping!r}")
        if self.friction not in FRICTION_LAWS:
            raise ValueError(f"unknown friction law {self.friction!r}")
        return self


class ContactCoefficients(NamedTuple):
    """The numbers the contact law needs (SI units), in the order of the contact
    system's numeric parameter vector: a sweep changes them in the Context."""

    stiffness: float  # K_c [N/m^n].
    exponent: float = 1.5  # Hertz exponent n [-].
    damping_ratio: float = 0.01  # `thesis` law: β = damping_ratio · K_c [s/m].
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
    if delta <= 0.0:
        return (0.0, 0.0, 0.0), 0.0, 0.0
    delta = min(delta, c.max_penetration)
    nx, ny, nz = n
    vx, vy, vz = v_r
    vn = vx * nx + vy * ny + vz * nz
    f_n = normal_force(
        delta,
        -vn,
        c.stiffness,
        c.exponent,
        laws.damping,
        damping_ratio=c.damping_ratio,
        damping_exponent=c.damping_exponent,
        restitution=c.restitution,
        impact_speed=impact_speed,
    )
    Fx, Fy, Fz = f_n * nx, f_n * ny, f_n * nz
    f_t = 0.0
    if laws.friction != "none" and f_n > 0.0:
        tx, ty, tz = vx - vn * nx, vy - vn * ny, vz - vn * nz
        s = math.sqrt(tx * tx + ty * ty + tz * tz)
        if s > 0.0:
            mu = friction_coefficient(
                s,
                laws.friction,
                c.mu_static,
                c.mu_dynamic,
                c.stiction_velocity,
                c.transition_velocity,
            )
            f_t = mu * f_n
            k = -f_t / s
            Fx, Fy, Fz = Fx + k * tx, Fy + k * ty, Fz + k * tz
    return (Fx, Fy, Fz), f_n, f_t
