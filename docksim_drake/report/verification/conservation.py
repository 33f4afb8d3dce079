"""Verification case ``conservation``: the thesis scenario without damping and
friction conserves the total energy (kinetic plus Hertz potential) and the linear
and angular momentum of the pair (docs/physics.md §4.5 and §7)."""

from __future__ import annotations

import numpy as np

from docksim_drake.physics.events import contact_intervals
from docksim_drake.report.html_report import SERIES_COLORS, new_figure, png
from docksim_drake.run.numerical_run import momentum
from docksim_drake.physics.relative_kinematics import CONTACT_GEOMETRY as G_
from docksim_drake.report.verification.hertz import reference_stiffness
from docksim_drake.report.verification.measure import named_scenario, run_scenario, step_energy, step_series
from docksim_drake.report.verification.rows import CaseResult, make_row

KEY, TITLE = "conservation", "Conservation"

# The gates (docs/physics.md §7).
ENERGY_DRIFT_TOLERANCE = 1e-6  # Relative.
LINEAR_MOMENTUM_TOLERANCE = 1e-9  # [N s].
ANGULAR_MOMENTUM_TOLERANCE = 1e-7  # [N m s].
# Conservation and passivity run at this accuracy: at the default 1e-6 the energy of
# the conservative run drifts by ~2e-5 (a few impacts of ~100 steps each), at 1e-8 by
# ~2e-7.  It is a setting of the case, not of the product.
ENERGY_CASE_ACCURACY = 1e-8


def case_conservation(quick: bool) -> CaseResult:
    key = KEY
    sc = named_scenario(
        "ThesisWorstCase",
        **{"contact.damping": "none", "contact.friction": "none", "simulator_config.accuracy": ENERGY_CASE_ACCURACY},
    )
    run = run_scenario(sc, "ThesisWorstCase, conservative")
    K = reference_stiffness(sc)
    ke, pot = step_energy(run, K)
    E = ke + pot
    P, H = momentum(step_series(run), run.mass, run.inertia)
    dE = (E - E[0]) / E[0]
    dP = np.linalg.norm(P - P[0], axis=1)
    dH = np.linalg.norm(H - H[0], axis=1)
    k_worst = int(np.argmax(np.abs(dE)))
    intervals = contact_intervals(run.geometry_step[:, G_["penetration"]])
    if not intervals:
        raise RuntimeError("the conservative thesis run has no contact")
    rows = [
        make_row(key, "total energy KE + (2/5) K_c δ^{5/2} at the worst step", E[0], E[k_worst], ENERGY_DRIFT_TOLERANCE,
                 unit="J", reference="initial energy", note=f"{len(intervals)} impacts, {len(run.t_step)} steps"),
        make_row(key, "linear momentum drift max |P − P₀|", 0.0, dP.max(), LINEAR_MOMENTUM_TOLERANCE, kind="absolute",
                 unit="N s", reference="conserved (±F at one point)", note=f"|P₀| = {np.linalg.norm(P[0]):.6g} N s"),
        make_row(key, "angular momentum drift max |H − H₀| (about the W origin)", 0.0, dH.max(), ANGULAR_MOMENTUM_TOLERANCE,
                 kind="absolute", unit="N m s", reference="conserved", note=f"|H₀| = {np.linalg.norm(H[0]):.6g} N m s"),
    ]
    fig, (ax1, ax2) = new_figure(11.0, 4.2, cols=2)
    t = run.t_step
    for ax in (ax1, ax2):
        for a, b in intervals:
            ax.axvline(0.5 * (t[a] + t[b]), color=SERIES_COLORS[4], lw=0.8, alpha=0.7)
    ax1.plot(t, dE, color=SERIES_COLORS[0], lw=1.2)
    ax1.axhspan(-ENERGY_DRIFT_TOLERANCE, ENERGY_DRIFT_TOLERANCE, color="0.9", zorder=0, label="limit ±1e-6")
    ax1.axhline(0.0, color="k", lw=0.5)
    ax1.plot([], [], color=SERIES_COLORS[4], lw=0.8, label="impacts")
    ax1.legend(fontsize=8, loc="lower left")
    ax1.set(xlabel="t [s]", ylabel="(E − E₀)/E₀", title="Relative drift of KE + Hertz potential")
    ax1.ticklabel_format(axis="y", style="sci", scilimits=(0, 0))
    floor = 1e-18
    ax2.semilogy(t, np.maximum(dP, floor), color=SERIES_COLORS[0], label="|P − P₀| [N s]")
    ax2.semilogy(t, np.maximum(dH, floor), color=SERIES_COLORS[1], label="|H − H₀| [N m s]")
    ax2.axhline(LINEAR_MOMENTUM_TOLERANCE, color=SERIES_COLORS[0], ls="--", lw=0.8, label="limit 1e-9 N s")
    ax2.axhline(ANGULAR_MOMENTUM_TOLERANCE, color=SERIES_COLORS[1], ls="--", lw=0.8, label="limit 1e-7 N m s")
    ax2.set(xlabel="t [s]", ylabel="drift", title="Momentum drift (plotted with a floor of 1e-18)")
    ax2.legend(fontsize=8)
    return CaseResult(
        key,
        TITLE,
        "With damping and friction off, the model is conservative (docs/physics.md §4.5): kinetic energy plus the "
        "Hertz potential, and the linear and angular momentum of the pair, are conserved through the thesis "
        "scenario's impacts on the cone, the cylinder lip and the cylinder.",
        [
            f"Scenario ThesisWorstCase (docks at {run.t_step[-1]:.3f} s), damping and friction none, runge_kutta3 at "
            f"accuracy {ENERGY_CASE_ACCURACY:g} (a case setting: at the default 1e-6 the energy drifts ~2e-5 over the "
            "run, at 1e-7 ~2e-6).",
            "Energy and momentum from the plant state at every integrator step (exact states, no interpolation); "
            "the potential from the detector's penetration at the same steps.",
            "Limits (docs/physics.md §7): relative energy drift 1e-6, linear 1e-9 N s and angular 1e-7 N m s.",
        ],
        rows,
        png(fig),
    )

