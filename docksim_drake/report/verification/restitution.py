"""Verification case ``restitution``: the restitution-based damping laws
(hunt_crossley, lankarani_nikravesh, flores) over e and v0, the measured restitution
against the exact solution of each law's equation and, where the law is meant to
hold, against its nominal e (docs/physics.md §7)."""

from __future__ import annotations

import math

import numpy as np

from docksim_drake.physics.events import contact_intervals
from docksim_drake.report.html_report import SERIES_COLORS, new_figure, png
from docksim_drake.physics.relative_kinematics import CONTACT_GEOMETRY as G_
from docksim_drake.report.verification.measure import head_on_impact, normal_relative_velocity, run_scenario
from docksim_drake.report.verification.rows import CaseResult, make_row

KEY, TITLE = "restitution", "Restitution laws"

# The gates (docs/physics.md §7).
LAW_TOLERANCE = 1e-3  # Measured e against the exact solution of the law: 0.1 %.
NOMINAL_E_TOLERANCE = 3e-2  # Measured e against the law's nominal e: 3 %.
# Smallest nominal e at which each law is gated against its nominal e.  Hunt-Crossley
# (1975) and Lankarani-Nikravesh (1990) are derived for weakly dissipative impacts,
# e close to 1; Flores et al. (2011) propose their law for the whole range, but its
# closed form is an approximation too: the exact solution of the law (below) is 14.6 %
# below the nominal e at e = 0.3 and 5.9 % at 0.5, 2.4 % at 0.7.  The thresholds are the
# nominal e from which each law's own exact solution is within the 3 % tolerance, so
# that the gate tests the simulation against what the law can deliver.
RESTITUTION_GATED_FROM = {"hunt_crossley": 0.9, "lankarani_nikravesh": 0.9, "flores": 0.7}
RESTITUTION_LAWS = ("hunt_crossley", "lankarani_nikravesh", "flores")
RESTITUTION_VALUES = (0.3, 0.5, 0.7, 0.9)


# ---------------------------------------------------------------------------
# Independent references (docs/physics.md §4.3 and §7).


def damping_coefficient(law: str, e: float) -> float:
    """λ = c v_i of the restitution-based laws of docs/physics.md §4.3 (D = K δ^n · λ δ̇ / v_i)."""
    if law == "hunt_crossley":
        return 1.5 * (1.0 - e)
    if law == "lankarani_nikravesh":
        return 0.75 * (1.0 - e * e)
    if law == "flores":
        return 1.6 * (1.0 - e) / e
    raise ValueError(f"not a restitution law: {law!r}")


def exact_restitution(lam: float) -> float:
    """The restitution that a force K δ^n (1 + λ δ̇/v_i) really produces.

    With u = δ̇/v_i, m v_i² u du/dδ = −K δ^n (1 + λu) separates; integrating from
    entry (δ = 0, u = 1) to exit (δ = 0, u = −e) gives the phase-plane result
    (Marhefka & Orin 1999)  λ(1 + e) = ln((1 + λ)/(1 − λe)),  independent of n, K, m
    and v_i.  Solved for e by bisection.  Valid while 1 − λe > 0 (no tensile force to
    clip), which holds for every root."""
    if lam <= 0.0:
        return 1.0
    f = lambda e: math.log((1.0 + lam) / (1.0 - lam * e)) - lam * (1.0 + e)  # noqa: E731
    lo, hi = 0.0, min(1.0, (1.0 - 1e-15) / lam)  # f(0) < 0 < f(hi).
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if f(mid) < 0.0 else (lo, mid)
    return 0.5 * (lo + hi)


# ---------------------------------------------------------------------------
# The case.


def case_restitution(quick: bool) -> CaseResult:
    key = KEY
    speeds = (0.1,) if quick else (0.05, 0.1, 0.2)
    rows, points = [], []
    for law in RESTITUTION_LAWS:
        for e in RESTITUTION_VALUES:
            e_law = exact_restitution(damping_coefficient(law, e))
            for v0 in speeds:
                sc = head_on_impact(v0, **{"contact.damping": law, "contact.restitution": e})
                run = run_scenario(sc, f"HeadOn {law} e={e} v0={v0}")
                pen = run.geometry_step[:, G_["penetration"]]
                intervals = contact_intervals(pen)
                if len(intervals) != 1 or intervals[0][1] == len(pen) - 1:
                    raise RuntimeError(f"{law} e={e} v0={v0}: expected one complete impact, got {len(intervals)}")
                k0, k1 = intervals[0]
                n_W = run.geometry_step[k0, G_["n_W"]]
                measured = -normal_relative_velocity(run, k1 + 1, n_W) / normal_relative_velocity(run, k0 - 1, n_W)
                label = f"{law}, e = {e:g}, v0 = {v0:g} m/s"
                rows.append(
                    make_row(key, f"e against the law's exact solution: {label}", e_law, measured, LAW_TOLERANCE,
                             reference="phase-plane solution λ(1+e) = ln((1+λ)/(1−λe))")
                )
                gated = e >= RESTITUTION_GATED_FROM[law] - 1e-12
                rows.append(
                    make_row(key, f"e against the nominal e: {label}", e, measured, NOMINAL_E_TOLERANCE if gated else None,
                             reference="the law's parameter e", gated=gated,
                             note="" if gated else f"reported, not gated: {law} is gated for e ≥ {RESTITUTION_GATED_FROM[law]:g}")
                )
                points.append((law, e, v0, measured, gated))

    fig, (ax1, ax2) = new_figure(11.0, 4.2, cols=2)
    e_line = np.linspace(0.2, 1.0, 161)
    ax1.fill_between(e_line, e_line * (1 - NOMINAL_E_TOLERANCE), e_line * (1 + NOMINAL_E_TOLERANCE), color="0.85",
                     label="nominal e ± 3 %")
    ax1.plot(e_line, e_line, "k-", lw=0.8)
    for i, law in enumerate(RESTITUTION_LAWS):
        c = SERIES_COLORS[i]
        ax1.plot(e_line, [exact_restitution(damping_coefficient(law, x)) for x in e_line], "-", color=c, lw=1.0,
                 alpha=0.7, label=f"{law}: exact solution of the law")
        for (lw, e, v0, measured, gated) in points:
            if lw == law:
                ax1.plot(e, measured, "o", ms=6, color=c, mfc=c if gated else "white")
                ax2.plot(e, measured / exact_restitution(damping_coefficient(law, e)) - 1.0, "o", ms=5, color=c,
                         mfc=c if gated else "white")
        ax2.plot([], [], "o", color=c, label=law)
    ax1.plot([], [], "ko", ms=6, label="simulated (filled: gated)")
    ax1.set(xlabel="nominal e (law parameter)", ylabel="measured e = −v_out/v_in", title="Restitution versus target")
    ax1.legend(fontsize=7, loc="upper left")
    ax2.axhspan(-LAW_TOLERANCE, LAW_TOLERANCE, color="0.9", label="±0.1 %")
    ax2.set(xlabel="nominal e", ylabel="measured / exact − 1", title="Simulation against the exact solution of each law")
    ax2.legend(fontsize=7)
    gates = ", ".join(f"{law} for e ≥ {v:g}" for law, v in RESTITUTION_GATED_FROM.items())
    return CaseResult(
        key,
        TITLE,
        "Each restitution-based damping law produces, through the diagram, exactly the coefficient of restitution its "
        "equation implies (at every e and approach speed: the latched impact speed makes e independent of v0), and "
        "the nominal e within 3 % where the law is meant to hold.",
        [
            f"HeadOn as in the Hertz case, friction none, e ∈ {{{', '.join(f'{x:g}' for x in RESTITUTION_VALUES)}}}, "
            f"v0 ∈ {{{', '.join(f'{v:g}' for v in speeds)}}} m/s; measured e = −v_out/v_in from the normal relative "
            "velocity at the free-flight steps around the impact.",
            "Exact reference: for any force K δ^n (1 + λ δ̇/v_i) the phase-plane integral gives λ(1+e) = "
            "ln((1+λ)/(1−λe)) (Marhefka & Orin 1999), with λ = 3(1−e)/2 (Hunt-Crossley), 3(1−e²)/4 "
            "(Lankarani-Nikravesh), 8(1−e)/(5e) (Flores). Gated at 0.1 % for every point.",
            f"Nominal e, gated at 3 %: {gates}. Hunt-Crossley and Lankarani-Nikravesh are derived for weakly "
            "dissipative impacts (e → 1); at e = 0.7 their exact solutions are already 9.7 % and 13.7 % above the "
            "nominal e. Flores et al. (2011) propose their law for the whole range, yet its exact solution is 14.6 % "
            "low at e = 0.3, 5.9 % at 0.5 and 2.4 % at 0.7: a property of the closed form, not of the simulation "
            "(which matches the exact solution to ~1e-4 there too). The other points are reported, not gated "
            "(hollow markers).",
        ],
        rows,
        png(fig),
    )

