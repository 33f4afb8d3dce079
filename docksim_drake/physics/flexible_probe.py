"""The flexible probe as a chain of rigid segments (docs/physics.md §10): the numbers
of the discretisation, pure functions on floats.  The plant side (bodies, joints,
springs) is `numerical_diagram.add_flexible_probe`.

The probe is a tube of outer and inner diameter D_o, D_i, Young's modulus E and density
ρ, clamped in the chaser at the probe base Pb and of length L to the tip centre P.  It
is cut into N segments of length h = L/N; a bending joint sits at the middle of each
(the rigid-finite-element split): a stub of h/2 stays rigid on the chaser, then N − 1
rigid pieces of length h, then a tip piece of h/2 that carries the tip centre P at its
end.  Each joint is a pair of revolute joints (bending about the probe's two
transverse axes) with a spring k = E I / h, the bending stiffness of the segment the
joint replaces, and a damper c = 2 ζ k / ω₁ (stiffness-proportional, so that the first
bending mode has the damping ratio ζ).  With a tip force F the tip deflects

    δ = F h³/(E I) Σ_{m=0}^{N−1} (m + ½)² = F L³/(3 E I) · (1 − 1/(4 N²)),

within 0.4 % of Euler-Bernoulli at N = 8, converging as 1/N².
"""

from __future__ import annotations

import math
from typing import NamedTuple

# β₁ L of a clamped-free Euler-Bernoulli beam: the first root of 1 + cos x cosh x = 0.
CANTILEVER_ROOT_1 = 1.8751040687119611


class TubeSection(NamedTuple):
    area: float  # A [m²].
    second_moment: float  # I about a diameter [m⁴].
    outer_radius: float  # [m].
    inner_radius: float  # [m].


def tube_section(outer_diameter: float, inner_diameter: float) -> TubeSection:
    """The cross-section of a round tube (inner_diameter 0: a solid rod)."""
    ro, ri = 0.5 * outer_diameter, 0.5 * inner_diameter
    return TubeSection(math.pi * (ro * ro - ri * ri), 0.25 * math.pi * (ro**4 - ri**4), ro, ri)


class SegmentPiece(NamedTuple):
    """One moving rigid piece of the chain, from its joint (its body origin) along +x."""

    length: float  # [m].
    mass: float  # [kg].
    axial_inertia: float  # About its own axis (x), through its centre of mass [kg m²].
    transverse_inertia: float  # About y or z through its centre of mass [kg m²].


class ProbeChain(NamedTuple):
    """The numbers of an N-segment probe chain (SI units)."""

    segments: int  # N [-].
    segment_length: float  # h = L/N [m].
    first_joint_offset: float  # From the probe base Pb to the first joint, h/2 [m].
    pieces: tuple[SegmentPiece, ...]  # The N moving pieces, base to tip.
    tip_offset: float  # The tip centre P from the last joint, h/2 [m].
    stiffness: float  # k = E I / h of every joint, about each transverse axis [N m/rad].
    damping: float  # c = 2 ζ k / ω₁ [N m s/rad].
    bending_stiffness: float  # E I [N m²].
    mass_per_length: float  # ρ A [kg/m].
    first_frequency: float  # ω₁ of the Euler-Bernoulli cantilever the chain stands for [rad/s].


def cantilever_first_frequency(bending_stiffness: float, mass_per_length: float, length: float) -> float:
    """ω₁ = (β₁L)² √(E I / (ρ A L⁴)) of a uniform clamped-free beam [rad/s]."""
    return CANTILEVER_ROOT_1**2 * math.sqrt(bending_stiffness / (mass_per_length * length**4))


def piece(length: float, mass_per_length: float, section: TubeSection) -> SegmentPiece:
    """A rigid piece of tube: mass and central inertia of a thick-walled cylinder."""
    m = mass_per_length * length
    r2 = section.outer_radius**2 + section.inner_radius**2
    return SegmentPiece(length, m, 0.5 * m * r2, m * (r2 / 4.0 + length * length / 12.0))


def probe_chain(
    length: float, segments: int, outer_diameter: float, inner_diameter: float, youngs_modulus: float,
    density: float, damping_ratio: float,
) -> ProbeChain:
    """The chain that stands for a tube probe of `length` (base to tip centre) [m]."""
    section = tube_section(outer_diameter, inner_diameter)
    EI = youngs_modulus * section.second_moment
    mu = density * section.area
    h = length / segments
    w1 = cantilever_first_frequency(EI, mu, length)
    k = EI / h
    pieces = tuple(piece(h if i < segments - 1 else 0.5 * h, mu, section) for i in range(segments))
    return ProbeChain(segments, h, 0.5 * h, pieces, 0.5 * h, k, 2.0 * damping_ratio * k / w1, EI, mu, w1)


def chain_mass(chain: ProbeChain) -> float:
    """The mass of the moving pieces [kg] (the stub of h/2 on the chaser is not one)."""
    return sum(p.mass for p in chain.pieces)
