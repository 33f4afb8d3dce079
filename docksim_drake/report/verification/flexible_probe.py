"""Verification case ``flexible_probe``: the segmented probe's static tip deflection
and first bending frequency against the Euler-Bernoulli cantilever, converging with
the number of segments N (docs/physics.md §7 and §10).

The chain is built by the product's own `numerical_diagram.add_flexible_probe`,
clamped in the world, in a MultibodyPlant.  Its linearisation at the straight probe is
read from the plant: the mass matrix M from `CalcMassMatrix`, the stiffness matrix K
by central differences of the plant's force elements (its RevoluteSprings), the tip
Jacobian from `CalcJacobianTranslationalVelocity`.  The static deflection under a tip
force F is J K⁻¹ Jᵀ F; the first bending frequency the smallest ω of det(K − ω² M) = 0.
The references are the closed forms of a uniform clamped-free beam, with the root of
its frequency equation found here by bisection (independent of the product's
constant)."""

from __future__ import annotations

import math

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable, MultibodyForces

from docksim_drake.report.html_report import SERIES_COLORS, new_figure, png
from docksim_drake.model.numerical_diagram import add_flexible_probe
from docksim_drake.physics.flexible_probe import probe_chain
from docksim_drake.report.verification.measure import named_scenario
from docksim_drake.report.verification.rows import CaseResult, make_row

KEY, TITLE = "flexible_probe", "Flexible probe"

SCENARIO = "FlexibleThesis"
SEGMENTS = (1, 2, 4, 8, 16, 32)
GATED_FROM = 8  # Gated at N ≥ 8 (docs/physics.md §10).
DEFLECTION_TOLERANCE = 1e-2  # Static tip deflection against Euler-Bernoulli: 1 %.
FREQUENCY_TOLERANCE = 2e-2  # First bending frequency: 2 %.
TIP_FORCE = 100.0  # Transverse tip force of the static case [N] (the answer is linear in it).


def cantilever_root() -> float:
    """β₁L, the first root of the clamped-free frequency equation 1 + cos x cosh x = 0,
    by bisection on [1.5, 2.5] (where it has exactly one root)."""
    f = lambda x: 1.0 + math.cos(x) * math.cosh(x)  # noqa: E731
    lo, hi = 1.5, 2.5
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if f(lo) * f(mid) > 0.0 else (lo, mid)
    return 0.5 * (lo + hi)


def euler_bernoulli(length: float, youngs_modulus: float, outer_diameter: float, inner_diameter: float, density: float):
    """(tip deflection per unit tip force F L³/(3 E I) [m/N], first bending frequency
    (β₁L)² √(E I/(ρ A L⁴)) [rad/s]) of a uniform tube cantilever."""
    I = math.pi * (outer_diameter**4 - inner_diameter**4) / 64.0
    A = math.pi * (outer_diameter**2 - inner_diameter**2) / 4.0
    EI = youngs_modulus * I
    return length**3 / (3.0 * EI), cantilever_root() ** 2 * math.sqrt(EI / (density * A * length**4))


def chain_linearisation(scenario, segments: int) -> tuple[float, float]:
    """(static tip deflection per unit transverse tip force [m/N], first bending
    frequency [rad/s]) of the product's chain with `segments` pieces, clamped in W."""
    f = scenario.probe.flexible
    chain = probe_chain(
        scenario.probe.length, segments, f.outer_diameter, f.inner_diameter, f.youngs_modulus, f.density, f.damping_ratio
    )
    plant = MultibodyPlant(time_step=0.0)
    tip = add_flexible_probe(
        plant, plant.world_body(), chain, RigidTransform([chain.first_joint_offset, 0.0, 0.0]), plant.AddModelInstance("probe")
    )
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
    plant.Finalize()
    context = plant.CreateDefaultContext()
    nq = plant.num_positions()
    M = plant.CalcMassMatrix(context)

    def spring_forces(q):
        plant.SetPositions(context, q)
        forces = MultibodyForces(plant)
        plant.CalcForceElementsContribution(context, forces)
        return forces.generalized_forces().copy()

    K = np.zeros((nq, nq))
    eps = 1e-7
    for j in range(nq):
        dq = np.zeros(nq)
        dq[j] = eps
        K[:, j] = -(spring_forces(dq) - spring_forces(-dq)) / (2.0 * eps)
    plant.SetPositions(context, np.zeros(nq))
    J = plant.CalcJacobianTranslationalVelocity(
        context, JacobianWrtVariable.kV, tip.body_frame(), [chain.tip_offset, 0.0, 0.0], plant.world_frame(), plant.world_frame()
    )
    F = np.array([0.0, TIP_FORCE, 0.0])
    deflection = float((J @ np.linalg.solve(K, J.T @ F))[1]) / TIP_FORCE
    omega2 = np.linalg.eigvals(np.linalg.solve(M, K)).real
    return deflection, float(math.sqrt(min(omega2)))


def case_flexible_probe(quick: bool) -> CaseResult:
    key = KEY
    scenario = named_scenario(SCENARIO)
    p, f = scenario.probe, scenario.probe.flexible
    d_ref, w_ref = euler_bernoulli(p.length, f.youngs_modulus, f.outer_diameter, f.inner_diameter, f.density)
    segments = SEGMENTS[:-1] if quick else SEGMENTS
    rows, results = [], []
    for n in segments:
        d, w = chain_linearisation(scenario, n)
        gated = n >= GATED_FROM
        note = "" if gated else f"reported, not gated: gated for N ≥ {GATED_FROM}"
        rows.append(make_row(key, f"static tip deflection, N = {n}", d_ref * TIP_FORCE, d * TIP_FORCE,
                             DEFLECTION_TOLERANCE if gated else None, unit="m", gated=gated, note=note,
                             reference=f"Euler-Bernoulli cantilever F L³/(3 E I), F = {TIP_FORCE:g} N"))
        rows.append(make_row(key, f"first bending frequency, N = {n}", w_ref / (2 * math.pi), w / (2 * math.pi),
                             FREQUENCY_TOLERANCE if gated else None, unit="Hz", gated=gated, note=note,
                             reference="Euler-Bernoulli cantilever (β₁L)² √(E I/(ρ A L⁴)) / 2π"))
        results.append((n, abs(d / d_ref - 1.0), abs(w / w_ref - 1.0), w))
    # Convergence.  The deflection error must shrink with each doubling of N (by 4: it is
    # 1/(4N²), docs/physics.md §10).  The frequency converges to the beam *with* the
    # rotary inertia of its cross-section (a Rayleigh beam), which Euler-Bernoulli
    # neglects, slightly below ω₁: each doubling must shrink its change.
    for (n0, d0, _, w0), (n1, d1, _, w1) in zip(results, results[1:]):
        rows.append(make_row(key, f"deflection error shrinks, N = {n0} → {n1}", 1.0, float(d1 < d0), 0.0, kind="absolute",
                             reference="monotone convergence", note=f"error ratio {d0 / d1:.3g}"))
    for (n0, _, _, w0), (n1, _, _, w1), (n2, _, _, w2) in zip(results, results[1:], results[2:]):
        rows.append(make_row(key, f"frequency change shrinks, N = {n0} → {n1} → {n2}", 1.0,
                             float(abs(w2 - w1) < abs(w1 - w0)), 0.0, kind="absolute", reference="Cauchy convergence",
                             note=f"|Δω| {abs(w1 - w0) / (2 * math.pi):.3g} Hz → {abs(w2 - w1) / (2 * math.pi):.3g} Hz"))
    (_, _, _, wa), (_, _, _, wb) = results[-2], results[-1]
    limit = wb + (wb - wa) / 3.0  # Richardson, second order.
    rows.append(make_row(key, "first bending frequency, N → ∞ (Richardson)", w_ref / (2 * math.pi), limit / (2 * math.pi),
                         None, unit="Hz", gated=False, reference="Euler-Bernoulli cantilever",
                         note="reported: the chain's pieces carry the rotary inertia of the tube's cross-section, which "
                              "Euler-Bernoulli neglects (a Rayleigh beam is slightly softer in frequency)"))

    fig, (ax,) = new_figure(6.4, 4.2)
    ns = [r[0] for r in results]
    ax.loglog(ns, [r[1] for r in results], "o-", color=SERIES_COLORS[0], label="static tip deflection")
    ax.loglog(ns, [r[2] for r in results], "s-", color=SERIES_COLORS[1], label="first bending frequency")
    ax.loglog(ns, [0.25 / n**2 for n in ns], "k--", lw=0.8, label="1/(4N²)")
    ax.axhline(DEFLECTION_TOLERANCE, color="0.6", lw=0.8, ls=":")
    ax.axhline(FREQUENCY_TOLERANCE, color="0.6", lw=0.8, ls="-.")
    ax.set(xlabel="segments N", ylabel="|chain / Euler-Bernoulli − 1|", title="Segmented probe against Euler-Bernoulli")
    ax.legend(fontsize=7)
    return CaseResult(
        key,
        TITLE,
        "The flexible probe's chain of rigid segments, built by the product's own builder in a MultibodyPlant, "
        "deflects under a tip force and vibrates as the Euler-Bernoulli cantilever it stands for, and converges to it "
        "as the number of segments grows.",
        [
            f"{SCENARIO}'s probe: L = {p.length:g} m, tube {f.outer_diameter * 1e3:g}/{f.inner_diameter * 1e3:g} mm, "
            f"E = {f.youngs_modulus:g} Pa, ρ = {f.density:g} kg/m³, clamped at its base; N ∈ {{{', '.join(map(str, segments))}}}.",
            "Linearised at the straight probe from the plant: M from CalcMassMatrix, K by central differences of the "
            "plant's force elements, the tip Jacobian; deflection J K⁻¹ Jᵀ F, frequency the smallest root of "
            "det(K − ω² M).",
            f"Gated at N ≥ {GATED_FROM}: deflection within {DEFLECTION_TOLERANCE:.0%}, frequency within "
            f"{FREQUENCY_TOLERANCE:.0%}; each doubling of N must shrink the deflection error (by 4) and the change "
            "of the frequency. The frequency's limit (Richardson) is reported: it is the beam with the rotary inertia "
            "of its cross-section, slightly below Euler-Bernoulli.",
        ],
        rows,
        png(fig),
    )
