"""Verification case ``mount``: the compliant drogue mount's natural frequencies,
through the numerical diagram, against √(k/m) (docs/physics.md §7 and §10.4).

`CompliantMountThesis` without the mount's damping, in free flight before any contact:
after the runner's reset the drogue is given a small velocity along the drogue axis x_D
(or an angular velocity about it) relative to the target, and the run's own state log
gives the relative displacement along x_D (or the relative roll about it).  Along x_D
the force acts through both centres of mass (D lies on the target's x axis), so the
two bodies oscillate as one spring between two masses: ω = √(k_x / m), m = m_d m_t /
(m_d + m_t), the reduced mass; about x_D likewise with the moments of inertia,
ω = √(k_θx / I), I = I_dx I_tx / (I_dx + I_tx).  The measured ω is 2π over the mean
period between interpolated zero crossings."""

from __future__ import annotations

import math

import numpy as np
from pydrake.multibody.math import SpatialVelocity

from docksim_drake.report.html_report import SERIES_COLORS, new_figure, png
from docksim_drake.run.numerical_run import rotation_matrices
from docksim_drake.run.runner import DockingSim
from docksim_drake.model.scenario import X_TD
from docksim_drake.report.verification.measure import named_scenario
from docksim_drake.report.verification.rows import CaseResult, make_row

KEY, TITLE = "mount", "Drogue mount"

SCENARIO = "CompliantMountThesis"
FREQUENCY_TOLERANCE = 5e-3  # 0.5 %.
DURATION = 0.25  # [s]: 12 periods at 50 Hz, all before the first contact (1.09 s).
KICK_V = 1e-3  # Relative velocity along x_D [m/s].
KICK_W = 1e-2  # Relative angular velocity about x_D [rad/s].


def _zero_crossing_frequency(t: np.ndarray, y: np.ndarray) -> float:
    """2π / the mean period, from the linearly interpolated zero crossings of y(t)."""
    s = np.signbit(y)
    k = np.flatnonzero(s[1:] != s[:-1])
    times = t[k] - y[k] * (t[k + 1] - t[k]) / (y[k + 1] - y[k])
    half_periods = np.diff(times)
    return math.pi / float(np.mean(half_periods))


def free_vibration(mode: str) -> tuple[float, float, np.ndarray, np.ndarray]:
    """(measured ω, expected ω [rad/s], t, the relative coordinate) of the mount's
    axial ("axial") or torsional ("torsion") mode."""
    zeros = [0.0, 0.0, 0.0]
    scenario = named_scenario(SCENARIO, **{"drogue.mount.damping": zeros, "drogue.mount.torsional_damping": zeros,
                                           "duration": DURATION})
    sim = DockingSim(scenario)
    sim.reset(scenario, f"{SCENARIO} {mode}")
    plant = sim.plant
    context = plant.GetMyMutableContextFromRoot(sim.context)
    drogue, target = plant.GetBodyByName("drogue"), plant.GetBodyByName("target")
    X_WD = drogue.EvalPoseInWorld(context)
    V = drogue.EvalSpatialVelocityInWorld(context)
    x_D = X_WD.rotation().col(0)
    kick = SpatialVelocity(w=V.rotational() + (KICK_W * x_D if mode == "torsion" else 0.0),
                           v=V.translational() + (KICK_V * x_D if mode == "axial" else 0.0))
    plant.SetFreeBodySpatialVelocity(context, drogue, kick)
    status, message, _ = sim.advance()
    if status == "diverged":
        raise RuntimeError(f"{SCENARIO} {mode}: {message}")
    log = sim.loggers.state.FindLog(sim.context)
    t, x = log.sample_times(), log.data().T
    q_d, q_t = drogue.floating_positions_start(), target.floating_positions_start()
    R_WT = rotation_matrices(x[:, q_t : q_t + 4])
    R_WD = rotation_matrices(x[:, q_d : q_d + 4])
    p_TD = X_TD(scenario).translation()
    p_WDt = x[:, q_t + 4 : q_t + 7] + np.einsum("nij,j->ni", R_WT, p_TD)  # D as carried by the target.
    axis_W = R_WT[:, :, 0]  # x_D = x_T (D is parallel to T).
    m = scenario.drogue.mount
    if mode == "axial":
        y = np.einsum("ni,ni->n", x[:, q_d + 4 : q_d + 7] - p_WDt, axis_W)
        mu = m.mass * scenario.target.mass / (m.mass + scenario.target.mass)
        expected = math.sqrt(m.stiffness[0] / mu)
    else:
        # Relative roll about x_D: the (z, y) element of R_TD = R_WTᵀ R_WD.
        R_TD = np.einsum("nji,njk->nik", R_WT, R_WD)
        y = R_TD[:, 2, 1]
        inertia = m.inertia[0] * scenario.target.inertia[0] / (m.inertia[0] + scenario.target.inertia[0])
        expected = math.sqrt(m.torsional_stiffness[0] / inertia)
    return _zero_crossing_frequency(t, y), expected, t, y


def case_mount(quick: bool) -> CaseResult:
    key = KEY
    rows, curves = [], []
    for mode, what, ref in (("axial", "axial mode along x_D", "√(k_x / m), m the reduced mass of drogue and target"),
                            ("torsion", "torsional mode about x_D", "√(k_θx / I), I the reduced moment of inertia")):
        measured, expected, t, y = free_vibration(mode)
        rows.append(make_row(key, f"natural frequency, {what}", expected / (2 * math.pi), measured / (2 * math.pi),
                             FREQUENCY_TOLERANCE, unit="Hz", reference=ref))
        curves.append((what, t, y / np.max(np.abs(y))))
    fig, (ax,) = new_figure(6.4, 4.2)
    for i, (what, t, y) in enumerate(curves):
        ax.plot(t * 1e3, y, "-", lw=0.9, color=SERIES_COLORS[i], label=what)
    ax.set(xlabel="t [ms]", ylabel="relative coordinate / its amplitude", title="Free vibration of the drogue on its mount")
    ax.legend(fontsize=7)
    return CaseResult(
        key,
        TITLE,
        "The compliant drogue mount, a LinearBushingRollPitchYaw between the drogue body and the target in the "
        "numerical diagram's plant, vibrates at the natural frequency of a spring between two masses.",
        [
            f"{SCENARIO} without the mount's damping, {DURATION:g} s of free flight; after the runner's reset the "
            f"drogue is kicked by {KICK_V * 1e3:g} mm/s along x_D, or {KICK_W:g} rad/s about it, relative to the target.",
            "Measured: 2π over the mean period between interpolated zero crossings of the relative displacement "
            "(roll) from the run's state log, at every integrator step. Gated at 0.5 %.",
        ],
        rows,
        png(fig),
    )
