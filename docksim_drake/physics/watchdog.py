"""The physics watchdog's arithmetic (README, "When things go wrong"): pure functions
on floats, the hot path of `systems/physics_watchdog.py`, and the contact time scale
that bounds fixed-step integration.

The docking model is passive (docs/physics.md, "Contact force"): the Hertz force is
conservative, every damping law and every friction law dissipates, and the force
acts on the two bodies equal and opposite at one point.  So the total energy

    E = ½ m_c |v_c|² + ½ ω_Cᵀ I_c ω_C + ½ m_t |v_t|² + ½ ω_Tᵀ I_t ω_T + K_c δ^(n+1)/(n+1)

(kinetic energy of both bodies about their centres of mass, plus the Hertz potential at
the penetration δ > 0) can only fall.  A rise beyond round-off and integration error is
an integrator that injects energy (fixed steps too long for the contact, a loose
accuracy); a penetration of a sizeable fraction of the tip radius is outside Hertz's
law (δ ≪ R_p) and has never been seen in a converged run (0.29 mm of 25 mm in the
thesis worst case); a non-finite state never recovers.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from docksim_drake.physics.vectors import rotation_rows

# Codes of the watchdog's breach.
OK, ENERGY, PENETRATION, NON_FINITE = 0, 1, 2, 3
BREACH_NAMES = ("ok", "energy", "penetration", "non_finite")

# Fixed steps must resolve the contact: at most this fraction of its natural period.
STEPS_PER_CONTACT_PERIOD = 100


class WatchdogLimits(NamedTuple):
    energy_tolerance: float  # E may exceed E0 by this fraction of E0 [-] ...
    energy_floor: float  # ... plus this [J].
    max_penetration_fraction: float  # δ may not exceed this fraction of R_p [-].


def kinetic_energy(kinematics, mass: float, inertia) -> float:
    """½ m |v|² + ½ Σ I_i ω_B,i² [J] of a body from its FRAME_KINEMATICS (13 floats: the
    pose of its CoM frame B in W, then ω_WB and v_WBo in W) and its principal moments
    about the CoM in B's axes."""
    qw, qx, qy, qz, _, _, _, wx, wy, wz, vx, vy, vz = kinematics
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation_rows(qw, qx, qy, qz)
    # ω in B: R_WBᵀ ω_W.
    bx = r00 * wx + r10 * wy + r20 * wz
    by = r01 * wx + r11 * wy + r21 * wz
    bz = r02 * wx + r12 * wy + r22 * wz
    Ixx, Iyy, Izz = inertia
    return 0.5 * (mass * (vx * vx + vy * vy + vz * vz) + Ixx * bx * bx + Iyy * by * by + Izz * bz * bz)


def hertz_potential(penetration: float, stiffness: float, exponent: float) -> float:
    """K_c δ^(n+1)/(n+1) for δ > 0, else 0 [J]."""
    if not penetration > 0.0:
        return 0.0
    return stiffness * penetration ** (exponent + 1.0) / (exponent + 1.0)


def energy_limit(initial_energy: float, limits: WatchdogLimits) -> float:
    """The largest total energy the watchdog lets pass [J]."""
    return initial_energy * (1.0 + limits.energy_tolerance) + limits.energy_floor


def breach(energy: float, initial_energy: float, penetration: float, tip_radius: float, finite: bool, limits: WatchdogLimits) -> int:
    """OK, or the first limit broken: NON_FINITE, ENERGY, PENETRATION."""
    if not (finite and math.isfinite(energy) and math.isfinite(initial_energy) and math.isfinite(penetration)):
        return NON_FINITE
    if energy > energy_limit(initial_energy, limits):
        return ENERGY
    if penetration > limits.max_penetration_fraction * tip_radius:
        return PENETRATION
    return OK


def breach_reason(code: int, time: float, energy: float, initial_energy: float, penetration: float, tip_radius: float, limits: WatchdogLimits) -> str:
    """One line saying which limit broke, when, and by how much."""
    at = f"at t = {time:.6g} s"
    if code == NON_FINITE:
        return f"physics watchdog: the state is no longer finite {at}"
    if code == ENERGY:
        rise = (energy - initial_energy) / initial_energy if initial_energy > 0 else math.inf
        return (
            f"physics watchdog: the total energy rose from {initial_energy:.6g} J to {energy:.6g} J {at} "
            f"(+{rise:.3g} of the initial energy; a passive model allows +{limits.energy_tolerance:g} "
            f"+ {limits.energy_floor:g} J): the integrator injected energy"
        )
    if code == PENETRATION:
        return (
            f"physics watchdog: the penetration reached {penetration * 1e3:.4g} mm {at}, beyond "
            f"{limits.max_penetration_fraction:g} of the tip radius ({limits.max_penetration_fraction * tip_radius * 1e3:.4g} mm), "
            "where the Hertz law no longer holds"
        )
    return ""


class ContactTimescale(NamedTuple):
    penetration: float  # δ at which the contact is linearised [m].
    stiffness: float  # k = dF/dδ = n K_c δ^(n−1) there [N/m].
    reduced_mass: float  # m = m_c m_t / (m_c + m_t) [kg].
    omega: float  # √(k/m) [rad/s].
    period: float  # 2π/ω [s].
    max_fixed_step: float  # period / STEPS_PER_CONTACT_PERIOD [s].


def contact_timescale(stiffness: float, exponent: float, mass_a: float, mass_b: float, penetration: float) -> ContactTimescale:
    """The natural period of the contact linearised at `penetration`, and the longest
    fixed step that resolves it (STEPS_PER_CONTACT_PERIOD steps per period)."""
    k = exponent * stiffness * penetration ** (exponent - 1.0)
    m = mass_a * mass_b / (mass_a + mass_b)
    omega = math.sqrt(k / m)
    period = 2.0 * math.pi / omega
    return ContactTimescale(penetration, k, m, omega, period, period / STEPS_PER_CONTACT_PERIOD)
