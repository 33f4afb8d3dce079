"""Verification case ``passivity``: the thesis scenario with damping (four laws) and
friction: the total energy never rises (docs/physics.md §4.5 and §7)."""

from __future__ import annotations

import numpy as np

from docksim_drake.physics.events import contact_intervals
from docksim_drake.report.html_report import SERIES_COLORS, new_figure, png
from docksim_drake.physics.relative_kinematics import CONTACT_GEOMETRY as G_
from docksim_drake.report.verification.conservation import ENERGY_CASE_ACCURACY, ENERGY_DRIFT_TOLERANCE
from docksim_drake.report.verification.hertz import reference_stiffness
from docksim_drake.report.verification.measure import named_scenario, run_scenario, step_energy
from docksim_drake.report.verification.rows import CaseResult, make_row

KEY, TITLE = "passivity", "Passivity"


def case_passivity(quick: bool) -> CaseResult:
    key = KEY
    laws = (("thesis", None), ("flores", 0.5)) if quick else (
        ("thesis", None), ("hunt_crossley", 0.5), ("lankarani_nikravesh", 0.5), ("flores", 0.5)
    )
    rows, traces = [], []
    for law, e in laws:
        overrides = {"contact.damping": law, "contact.friction": "adams_step", "simulator_config.accuracy": ENERGY_CASE_ACCURACY}
        if e is not None:
            overrides["contact.restitution"] = e
        sc = named_scenario("ThesisWorstCase", **overrides)
        label = law if e is None else f"{law} (e = {e:g})"
        run = run_scenario(sc, f"ThesisWorstCase, {label}")
        ke, pot = step_energy(run, reference_stiffness(sc))
        E = ke + pot
        rise = float(np.max(E - np.minimum.accumulate(E)))  # Largest rise over any interval.
        tol = ENERGY_DRIFT_TOLERANCE * E[0]
        intervals = contact_intervals(run.geometry_step[:, G_["penetration"]])
        per_impact = [E[min(b + 1, len(E) - 1)] - E[max(a - 1, 0)] for a, b in intervals]
        rows.append(
            make_row(key, f"largest rise of the total energy, {label} + adams_step friction", 0.0, rise, tol, kind="absolute",
                     unit="J", reference="passive contact: dE/dt ≤ 0",
                     note=f"{len(intervals)} impacts, each dissipates: "
                     + ", ".join(f"{-d:.4g}" for d in per_impact) + f" J of E₀ = {E[0]:.4g} J")
        )
        traces.append((label, run.t_step, E, intervals))
    fig, (ax1, ax2) = new_figure(11.0, 4.2, cols=2)
    floor = 1e-18
    for i, (label, t, E, intervals) in enumerate(traces):
        ax1.plot(t, E, color=SERIES_COLORS[i], lw=1.2, label=label)
        ax2.semilogy(t, np.maximum(E - np.minimum.accumulate(E), floor), color=SERIES_COLORS[i], lw=1.0, label=label)
    ax1.set(xlabel="t [s]", ylabel="KE + Hertz potential [J]", title="Total energy: a step down at every impact")
    ax1.legend(fontsize=8)
    ax2.axhline(ENERGY_DRIFT_TOLERANCE * traces[0][2][0], color="k", ls="--", lw=0.8, label="tolerance 1e-6 E₀")
    ax2.set(xlabel="t [s]", ylabel="E − running minimum of E [J]", ylim=(floor / 3, 1e-4),
            title="Any rise of the energy (floor 1e-18 = never rose)")
    ax2.legend(fontsize=8, loc="upper left")
    return CaseResult(
        key,
        TITLE,
        "With damping and friction on, the contact only removes energy: the total energy (kinetic plus Hertz "
        "potential) never rises, across any impact or anywhere else in the run, beyond the integrator's own energy error.",
        [
            f"Scenario ThesisWorstCase with adams_step friction and the damping laws "
            f"{', '.join(trace[0] for trace in traces)}; runge_kutta3 at accuracy {ENERGY_CASE_ACCURACY:g}, as in the "
            "conservation case.",
            "Measured: the largest rise over any interval, max_j (E_j − min_{i≤j} E_i), over the integrator steps.",
            "Tolerance 1e-6 E₀: with the same integrator settings the conservative run (conservation case) keeps the "
            "energy within 1e-6 E₀, so a larger rise could only come from the contact law.",
        ],
        rows,
        png(fig),
    )

