"""Verification case ``convergence``: the default integrator settings against halved
accuracy and maximum step, and against a second scheme (docs/physics.md §5.1, §5.2
and §7)."""

from __future__ import annotations

import numpy as np

from docksim_drake.report.html_report import SERIES_COLORS, new_figure, png
from docksim_drake.run.numerical_run import NumericalRun
from docksim_drake.physics.relative_kinematics import CONTACT_GEOMETRY as G_
from docksim_drake.systems.hunt_crossley_contact import CONTACT_FORCE as F_
from docksim_drake.report.verification.measure import named_scenario, parabolic_peak, run_scenario
from docksim_drake.report.verification.rows import CaseResult, make_row

KEY, TITLE = "convergence", "Convergence"

CONVERGENCE_TOLERANCE = 5e-3  # 0.5 % (docs/physics.md §5.1 and §7).
# The second scheme of the convergence case.  Not runge_kutta5 or bogacki_shampine3:
# in pydrake 1.51 a step they retry after an error-control rejection starts from
# cached kinematics of the rejected trial state (docs/physics.md §5.2),
# and their few, long contact steps undersample force peaks.  radau3 is implicit,
# third order and error-controlled: a different method family from runge_kutta3.
SECOND_SCHEME = "radau3"


def _convergence_measures(run: NumericalRun) -> dict:
    t, info = run.t_step, run.force_step
    F = run.loads_step["F_C"]
    g = run.geometry_step
    docked = np.flatnonzero(g[:, G_["docked"]] > 0.5)
    if not len(docked):
        raise RuntimeError(f"{run.scenario_name}: did not dock")
    k = docked[0]
    x_D = g[:, G_["p_DP_D"]][:, 0]
    threshold = run.scenario.probe.tip_radius + run.scenario.contact.docking_tolerance
    t_dock = float(t[k - 1] + (threshold - x_D[k - 1]) / (x_D[k] - x_D[k - 1]) * (t[k] - t[k - 1]))
    return {
        "docking time": (t_dock, "s"),
        "peak chaser axial force": (parabolic_peak(t, np.abs(F[:, 0]))[0], "N"),
        "peak chaser shear force": (parabolic_peak(t, np.hypot(F[:, 1], F[:, 2]))[0], "N"),
        "peak normal force": (parabolic_peak(t, info[:, F_["normal_force"]])[0], "N"),
    }


def case_convergence(quick: bool) -> CaseResult:
    key = KEY
    names = ("ThesisWorstCase",) if quick else ("ThesisWorstCase", "OffNominal")
    rows, plots = [], []
    for name in names:
        default = named_scenario(name)
        cfg = default.simulator_config
        halved = named_scenario(
            name, **{"simulator_config.accuracy": cfg.accuracy / 2, "simulator_config.max_step_size": cfg.max_step_size / 2}
        )
        other = named_scenario(name, **{"simulator_config.integration_scheme": SECOND_SCHEME})
        runs = {
            "defaults": run_scenario(default, name),
            "halved": run_scenario(halved, f"{name}, halved"),
            SECOND_SCHEME: run_scenario(other, f"{name}, {SECOND_SCHEME}"),
        }
        measures = {k: _convergence_measures(r) for k, r in runs.items()}
        for quantity, (value, unit) in measures["defaults"].items():
            rows.append(
                make_row(key, f"{name}: {quantity}, defaults vs halved accuracy and max step", measures["halved"][quantity][0],
                         value, CONVERGENCE_TOLERANCE, unit=unit,
                         reference=f"accuracy {cfg.accuracy / 2:g}, max step {cfg.max_step_size / 2:g} s")
            )
            rows.append(
                make_row(key, f"{name}: {quantity}, {cfg.integration_scheme} vs {SECOND_SCHEME}", measures[SECOND_SCHEME][quantity][0],
                         value, CONVERGENCE_TOLERANCE, unit=unit, reference=f"{SECOND_SCHEME}, same accuracy and max step")
            )
        plots.append((name, runs))
    fig, (ax1, ax2) = new_figure(11.0, 4.2, cols=2)
    name, runs = plots[0]
    d = runs["defaults"]
    k_peak = int(np.argmax(d.force_step[:, F_["normal_force"]]))
    t_peak = d.t_step[k_peak]
    for i, (label, run) in enumerate(runs.items()):
        window = np.abs(run.t_step - t_peak) < 0.012
        ax1.plot((run.t_step[window] - t_peak) * 1e3, run.force_step[window, F_["normal_force"]], "o-", ms=2.5, lw=0.8,
                 color=SERIES_COLORS[i], label=f"{label} ({run.steps} steps)")
    ax1.set(xlabel="t − t_peak [ms]", ylabel="normal force [N]", title=f"{name}: the largest impact, three settings")
    ax1.legend(fontsize=8)
    labels = [r["quantity"].split(": ", 1)[1].replace(", defaults vs halved accuracy and max step", " (halved)")
              .replace(f", {default.simulator_config.integration_scheme} vs {SECOND_SCHEME}", f" ({SECOND_SCHEME})")
              for r in rows if r["quantity"].startswith(plots[0][0])]
    values = [r["relative_error"] * 100 for r in rows if r["quantity"].startswith(plots[0][0])]
    ax2.barh(range(len(values)), values, color=SERIES_COLORS[0])
    ax2.axvline(CONVERGENCE_TOLERANCE * 100, color="r", ls="--", lw=1.0, label="limit 0.5 %")
    ax2.set_xscale("log")
    ax2.set_yticks(range(len(values)), labels, fontsize=7)
    ax2.set(xlabel="relative difference [%]", title=f"{name}: differences against the references")
    ax2.legend(fontsize=8)
    return CaseResult(
        key,
        TITLE,
        "The default integrator settings are converged (docs/physics.md §5.1): halving accuracy and maximum step moves docking "
        "time and peak forces by less than 0.5 %, and a different integration scheme agrees to 0.5 %.",
        [
            f"Scenarios {', '.join(names)} with their default laws (thesis damping, adams_step friction); defaults "
            f"runge_kutta3, accuracy {cfg.accuracy:g}, max step {cfg.max_step_size:g} s; against accuracy "
            f"{cfg.accuracy / 2:g} with max step {cfg.max_step_size / 2:g} s, and against {SECOND_SCHEME} at the defaults.",
            "Docking time: the crossing of x_D = R_p + docking tolerance, interpolated between steps. Peaks: vertex of "
            "the parabola through the largest step sample and its neighbours (per-step maxima alone depend on where "
            "the steps fall: a scheme that takes fewer, longer contact steps reports lower raw peaks).",
            f"Why {SECOND_SCHEME} and not runge_kutta5 / bogacki_shampine3: in pydrake 1.51 a step those two retry after "
            "an error-control rejection starts from the plant's cached kinematics of the rejected trial state "
            "(their last stage evaluates the derivative at the trial end state, and the integrator restores the "
            "state without an out-of-date notification), and their long contact steps undersample the peaks "
            "(runge_kutta5: raw shear peak 1.4 % low on the thesis case). radau3 is a different, implicit family.",
        ],
        rows,
        png(fig),
    )

