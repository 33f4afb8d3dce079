"""The results report of a run (README, "Results report"): the thesis's Chapter 6
figures, the contact-law figures and the rig's hardware requirements, as
`plots/*.png`, `requirements.json` and a self-contained `report.html` (every figure
embedded as base64 PNG).

`make_report(run_dir, ...)` reads a run folder written by `numerical_run.write_run`
(`summary.json`, `timeseries.npz`, `scenario.yaml`), checks everything it needs before
writing anything, and writes each file atomically; a run folder it cannot use raises
ReportError, a bad scenario, rig file or option ScenarioError.  `requirements_table` and
`verdict_line` put the result into text.  Figures and page come from the shared helpers
of docksim_drake/report/html_report.py.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
import typing
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from docksim_drake.core import signals
from docksim_drake.physics.contact_law import friction_coefficient
from docksim_drake.physics.geometry import signed_distance_meridian
from docksim_drake.report import hil_report
from docksim_drake.report.html_report import AXIS_COLORS, SERIES_COLORS, esc, img, lateral_coordinate, lateral_label, new_figure, num, page, plot_style, png, table
from docksim_drake.model.scenario import BODIES
from docksim_drake.run.numerical_run import kinetic_energy, rotation_matrices, unpack_body_properties
from docksim_drake.core.outputs import write_atomic, write_json, write_text
from docksim_drake.report.requirements import (
    DEFAULT_ACCURACY_FRACTION,
    DEFAULT_RIG_FILE,
    DEFAULT_SAFETY_FACTOR,
    DEFAULT_SAMPLES_PER_CONTACT,
    RigSpec,
    check_options,
    check_rig,
    derive_requirements,
    dynamic_requirements,
    find_contacts,
    load_rig,
    overall_pass,
    probe_motion,
)
from docksim_drake.run.run_record import RunRecord, load_run_folder
from docksim_drake.model.scenario import X_CP, X_TD, contact_stiffness, drogue_profile

# The figures, in the report's order: file stem → caption.  Captions may use {names}
# filled in from the run (see _captions()).
FIGURES = (
    "contact_trajectory",
    "relative_velocity",
    "chaser_velocity",
    "target_velocity",
    "chaser_angular_velocity",
    "target_angular_velocity",
    "chaser_forces",
    "target_forces",
    "chaser_torques",
    "target_torques",
    "chaser_kinetic_energy",
    "target_kinetic_energy",
    "force_penetration",
    "friction_law",
)


OPTIONAL_FIGURES = ("probe_tip_deflection",)  # With the flexible probe's chain (docs/physics.md §10.1).


def figure_names(run) -> tuple:
    """The figures of a run's report, in order: FIGURES, and the flexible probe's."""
    chain = run.scenario.probe.flexible is not None and run.scenario.probe.flexible.model == "chain"
    return FIGURES + (OPTIONAL_FIGURES if chain else ())


MAX_BUCKETS = 1500  # Time plots keep each bucket's min and max sample: peaks survive.
# Margins (left, right, bottom, top) of the plots [in]: fixed, because constrained
# layout costs more time than drawing the figure.
MARGINS = (0.9, 0.15, 0.5, 0.32)


@dataclasses.dataclass
class ReportResult:
    html: Path  # report.html.
    requirements_json: Path
    plots: list[Path]
    requirements: dict  # The contents of requirements.json.
    wall_time_s: float


# ---------------------------------------------------------------------------
# Plot helpers.


def _decimate(t: np.ndarray, Y: np.ndarray, buckets: int = MAX_BUCKETS) -> np.ndarray:
    """Indices of the samples to draw: in each of `buckets` equal runs of samples, the
    one with the smallest and the one with the largest value of every column, so that
    every peak and every crossing of a curve survives.  (N, M) Y."""
    n = len(t)
    if n <= 4 * buckets:
        return np.arange(n)
    m = math.ceil(n / buckets)
    pad = buckets * m - n
    Y = np.atleast_2d(Y.T).T
    keep = [np.array([0, n - 1])]
    for col in Y.T:
        c = np.concatenate([col, np.full(pad, col[-1])]).reshape(buckets, m)
        base = np.arange(buckets) * m
        keep.append(base + c.argmin(axis=1))
        keep.append(base + c.argmax(axis=1))
    idx = np.unique(np.concatenate(keep))
    return idx[idx < n]


def _mark_contacts(ax, contacts, docking_time):
    for c in contacts:
        ax.axvspan(c.t_on, c.t_off, color="0.55", alpha=0.25, lw=0, zorder=0)
    if docking_time is not None:
        ax.axvline(docking_time, color="0.3", ls=":", lw=1.0, zorder=0)


def _time_plot(ax, t, Y, labels, ylabel, contacts, docking_time, scale=1.0, colors=AXIS_COLORS):
    idx = _decimate(t, Y)
    for i, label in enumerate(labels):
        ax.plot(t[idx], Y[idx, i] * scale, color=colors[i], lw=1.1, label=label)
    _mark_contacts(ax, contacts, docking_time)
    ax.set_ylabel(ylabel)
    ax.set_xlim(t[0], t[-1])
    ax.axhline(0.0, color="0.2", lw=0.6, zorder=1)
    ax.legend(loc="best", ncols=len(labels))


def _time_footer(ax):
    ax.set_xlabel("time t [s]   (grey bands: contacts; dotted line: docked)")


# ---------------------------------------------------------------------------
# The figures.


def fig_contact_trajectory(run: RunRecord, motion, contacts, table) -> bytes:
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, Polygon

    sc = run.scenario
    profile = drogue_profile(sc)
    R_p = sc.probe.tip_radius
    p = motion.p_DP_D
    s, u, planar = lateral_coordinate(p)
    x = p[:, 0]
    mm = 1e3
    V = profile.vertices()
    r_lim = max(profile.mouth_radius + 0.012, float(np.abs(s).max()) + R_p + 0.005)
    x_lo = -0.02
    x_hi = max(float(x.max()) + R_p + 0.005, profile.depth + 0.02)
    # Axes sized to the data (equal scale), the legend to their right.
    ax_h = 5.4
    ax_w = ax_h * (x_hi - x_lo) / (2.0 * r_lim)
    width = 0.85 + ax_w + 3.1
    fig, (ax,) = new_figure(width, ax_h + 0.85, margins=(0.85, 3.1, 0.52, 0.33))
    # The drogue's material behind the profile, both sides; the face cut at r_lim.
    for sign in (1.0, -1.0):
        prof = [(vx, sign * min(vr, r_lim)) for vx, vr in V]
        poly = prof + [(profile.depth, sign * r_lim), (x_lo, sign * r_lim), (x_lo, 0.0)]
        ax.add_patch(Polygon(np.array(poly) * mm, closed=True, fc="0.88", ec="none", zorder=0))
        ax.plot(*(np.array(prof) * mm).T, color="0.15", lw=1.6, zorder=2)
    ax.axhline(0.0, color="0.5", lw=0.6, ls="-.", zorder=1)
    # Where the tip centre touches the wall: the profile offset by R_p (δ = 0).
    gx = np.linspace(x_lo, x_hi, 480)
    gr = np.linspace(0.0, r_lim, 240)
    GX, GR = np.meshgrid(gx, gr)
    D = signed_distance_meridian(profile, GX, GR)
    for sign in (1.0, -1.0):
        ax.contour(GX * mm, sign * GR * mm, D, levels=[R_p], colors="tab:orange", linewidths=0.9, linestyles="--")
    # The tip-centre path with arrows along it.
    ax.plot(x * mm, s * mm, color="tab:blue", lw=1.5, zorder=3)
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(s)))])
    if arc[-1] > 0.0:
        for frac in np.linspace(0.06, 0.94, 8):
            k = min(int(np.searchsorted(arc, frac * arc[-1])), len(x) - 2)
            j = min(k + max(1, len(x) // 400), len(x) - 1)
            if np.hypot(x[j] - x[k], s[j] - s[k]) > 1e-5:
                ax.annotate(
                    "", (x[j] * mm, s[j] * mm), (x[k] * mm, s[k] * mm),
                    arrowprops=dict(arrowstyle="-|>", color="tab:blue", lw=1.2, mutation_scale=11), zorder=3,
                )
    ax.plot(x[0] * mm, s[0] * mm, "o", ms=6, mfc="white", mec="k", zorder=5)
    ax.plot(x[-1] * mm, s[-1] * mm, "s", ms=6, mfc="white", mec="k", zorder=5)
    # Each contact: the tip at its deepest penetration and the contact point, labelled
    # in the material region on its side, with a leader line.
    yz_c = motion.p_DC_D[:, 1:3]
    s_c = np.where(yz_c @ u < 0.0, -1.0, 1.0) * np.hypot(yz_c[:, 0], yz_c[:, 1])
    rank = {1.0: 0, -1.0: 0}
    max_labels = 12
    for row, c in zip(table, contacts):
        k = c.first + int(np.argmax(run.series["penetration"][c.first : c.last + 1]))
        ax.add_patch(Circle((x[k] * mm, s[k] * mm), R_p * mm, fill=False, ec="tab:purple", lw=0.8, alpha=0.8, zorder=4))
        cx, cy = motion.p_DC_D[k, 0] * mm, s_c[k] * mm
        ax.plot(cx, cy, "x", color="tab:red", ms=9, mew=2.2, zorder=6)
        side = 1.0 if cy >= 0.0 else -1.0
        if row["index"] <= max_labels:
            j = rank[side]
            rank[side] += 1
            ty = side * (r_lim * mm - 8.0 - 15.0 * j)
            tx = x_lo * mm + 4.0
            ax.annotate(
                f"{row['index']}: t = {row['t_on_s']:.3f} s, {', '.join(row['zones'])}",
                (cx, cy), xytext=(tx, ty), fontsize=8, color="tab:red", ha="left", va="center", zorder=7,
                arrowprops=dict(arrowstyle="-", color="tab:red", lw=0.6, alpha=0.7, shrinkB=4, relpos=(0.1, 0.0 if side > 0 else 1.0)),
            )
    shaft = shaft_contact_points(run, u)
    for cx, cy in shaft:
        ax.plot(cx * mm, cy * mm, "P", color="tab:green", ms=8, mec="k", mew=0.5, zorder=6)
    handles = [
        Line2D([], [], color="0.15", lw=1.6, label="drogue wall (profile)"),
        Line2D([], [], color="tab:orange", lw=0.9, ls="--", label=f"tip centre touches the wall\n(one tip radius, R_p = {R_p * mm:g} mm)"),
        Line2D([], [], color="tab:blue", lw=1.5, marker=">", ms=5, label="tip-centre path"),
        Line2D([], [], marker="o", color="k", lw=0, mfc="white", ms=6, label="start, t = 0"),
        Line2D([], [], marker="s", color="k", lw=0, mfc="white", ms=6, label=f"end, t = {run.series['t'][-1]:.3f} s"),
        Line2D([], [], marker="o", color="tab:purple", lw=0, mfc="none", ms=11, label="tip at deepest penetration"),
        Line2D([], [], marker="x", color="tab:red", lw=0, ms=8, mew=2, label="contact point: number,\nonset time, zone"),
    ]
    if shaft:
        handles.append(Line2D([], [], marker="P", color="tab:green", mec="k", mew=0.5, lw=0, ms=8,
                              label=f"shaft contact point, at its\ndeepest ({len(shaft)} contact{'s' if len(shaft) > 1 else ''})"))
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, borderaxespad=0.0)
    ax.set_xlim(x_lo * mm, x_hi * mm)
    ax.set_ylim(-r_lim * mm, r_lim * mm)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x_D, along the drogue axis from its base [mm]")
    ax.set_ylabel(lateral_label(u, planar))
    ax.set_title("Probe-tip centre in the drogue's meridian plane (frame D)")
    ax.grid(True, alpha=0.25)
    ax.set_axisbelow(True)
    return png(fig)


def _drogue_in_world(run: RunRecord) -> tuple[np.ndarray, np.ndarray]:
    """(R_WD (N, 3, 3), p_WD (N, 3)): the drogue frame D on the target at every sample."""
    sr = run.series
    R_WT = rotation_matrices(sr["target_quaternion_W"])
    X_TD_ = X_TD(run.scenario)
    return R_WT @ X_TD_.rotation().matrix(), sr["target_position_W"] + np.einsum("nij,j->ni", R_WT, X_TD_.translation())


def shaft_contact_points(run: RunRecord, u) -> list[tuple[float, float]]:
    """(x_D, signed ρ) [m] of each shaft contact (docs/physics.md §10.2) at its deepest
    sample, in the meridian plot's coordinates (`u` its lateral direction); none
    without the shaft as a contact."""
    sr = run.series
    if "shaft_penetration" not in sr:
        return []
    R_WD, p_WD = _drogue_in_world(run)
    points = []
    for c in find_contacts(sr["t"], sr["shaft_penetration"]):
        k = c.first + int(np.argmax(sr["shaft_penetration"][c.first : c.last + 1]))
        p = R_WD[k].T @ (sr["shaft_contact_point_W"][k] - p_WD[k])
        yz = p[1:3]
        points.append((float(p[0]), float(np.copysign(np.hypot(yz[0], yz[1]), 1.0 if yz @ u >= 0.0 else -1.0))))
    return points


def tip_deflection_C(run: RunRecord) -> np.ndarray:
    """(N, 3) [m] the flexible probe's tip centre (the contact unit's, in the drogue) from
    where the straight probe would hold it (X_CP on the chaser), in chaser axes
    (docs/physics.md §10.1)."""
    sr = run.series
    R_WC = rotation_matrices(sr["chaser_quaternion_W"])
    R_WD, p_WD = _drogue_in_world(run)
    p_WP = p_WD + np.einsum("nij,nj->ni", R_WD, sr["probe_tip_in_drogue"])
    p_WP_straight = sr["chaser_position_W"] + np.einsum("nij,j->ni", R_WC, X_CP(run.scenario).translation())
    return np.einsum("nji,nj->ni", R_WC, p_WP - p_WP_straight)


def _body_axes(series, body, vec_W):
    R = rotation_matrices(series[f"{body}_quaternion_W"])
    return np.einsum("nji,nj->ni", R, vec_W)


def fig_triplet(run, Y, contacts, ylabel, title, labels, scale=1.0) -> bytes:
    fig, (ax,) = new_figure(8.6, 3.4, margins=MARGINS)
    t = run.series["t"]
    _time_plot(ax, t, Y, labels, ylabel, contacts, run.summary.get("docking_time_s"), scale)
    _time_footer(ax)
    ax.set_title(title)
    return png(fig)


def fig_kinetic_energy(run, body, contacts) -> bytes:
    mass, inertia = unpack_body_properties(run.series["body_properties"])
    trans, rot = kinetic_energy(run.series, body, mass[body], inertia[body])
    t = run.series["t"]
    fig, (a1, a2) = new_figure(8.6, 5.0, rows=2, margins=MARGINS, sharex=True)
    dock = run.summary.get("docking_time_s")
    B = "C" if body == "chaser" else "T"
    _time_plot(a1, t, trans, [f"½ m v_{ax}²" for ax in "xyz"], "translational [J]", contacts, dock)
    _time_plot(a2, t, rot, [f"½ I_{ax}{ax} ω_{ax}²" for ax in "xyz"], "rotational [J]", contacts, dock)
    a1.set_title(f"{body.capitalize()} kinetic energy per body axis ({B} frame)")
    _time_footer(a2)
    return png(fig)


def fig_force_penetration(run, contacts, table) -> bytes:
    sr = run.series
    sc = run.scenario
    K = contact_stiffness(sc)
    n = sc.contact.exponent
    fig, (a1, a2) = new_figure(8.6, 6.0, rows=2, margins=MARGINS, sharex=True)
    d_max = 0.0
    last = len(sr["t"]) - 1
    for i, (c, row) in enumerate(zip(contacts, table)):
        sl = slice(c.first, c.last + 1)
        cut = c.last >= last  # The run ended inside this impact: its loop is open.
        d = np.concatenate([[0.0], np.maximum(sr["penetration"][sl], 0.0)] + ([] if cut else [[0.0]]))
        f = np.concatenate([[0.0], sr["normal_force"][sl]] + ([] if cut else [[0.0]]))
        named = i < len(SERIES_COLORS)  # A colour and a legend entry each; grey beyond.
        color = SERIES_COLORS[i] if named else "0.5"
        work = float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(d)))  # ∮ f_n dδ: loading minus unloading.
        what = "cut by the run's end: no loop" if cut else f"loop {work * 1e3:.2f} mJ"
        label = f"{row['index']}: {row['t_on_s']:.3f} s, {', '.join(row['zones'])}; {what}" if named else None
        a1.plot(d * 1e3, f, color=color, lw=1.2, label=label)
        a2.plot(d * 1e3, f - K * d**n, color=color, lw=1.2)
        # Mark the direction: an arrow on the loading branch.
        k = max(1, int(np.argmax(d)) // 2)
        if k + 1 < len(d):
            a1.annotate("", (d[k + 1] * 1e3, f[k + 1]), (d[k] * 1e3, f[k]), arrowprops=dict(arrowstyle="->", color=color, lw=1.2))
        d_max = max(d_max, float(d.max()))
    dd = np.linspace(0.0, max(d_max, 1e-6) * 1.05, 200)
    a1.plot(dd * 1e3, K * dd**n, "k--", lw=1.0, label=f"Hertz, undamped: K_c δ^{n:g} (K_c = {K:.3g} N/m^{n:g})")
    a1.set_ylabel("normal force f_n [N]")
    a1.set_title(f"Force–penetration of each impact (damping law: {sc.contact.damping})")
    a1.legend(loc="upper left", fontsize=7.5)
    a2.axhline(0.0, color="k", ls="--", lw=1.0)
    a2.set_ylabel("f_n − K_c δ^n, damping part [N]")
    a2.set_xlabel("penetration δ [mm]")
    if not contacts:
        a1.text(0.5, 0.5, "no contact in this run", transform=a1.transAxes, ha="center")
    return png(fig)


def fig_friction_law(run) -> bytes:
    c = run.scenario.contact
    sr = run.series
    args = (c.friction, c.mu_static, c.mu_dynamic, c.stiction_velocity, c.transition_velocity)
    mu = np.vectorize(lambda s: friction_coefficient(s, *args))
    fig, (a1, a2) = new_figure(8.6, 3.6, cols=2, margins=MARGINS)
    s_max = 3.0 * c.transition_velocity
    mu_top = max(c.mu_static, c.mu_dynamic, 1e-3)
    s = np.linspace(-s_max, s_max, 801)
    a1.plot(s * 1e3, np.sign(s) * mu(np.abs(s)), color="tab:blue", lw=1.6, label=f"law: {c.friction}")
    for v, name in ((c.mu_static, "μ_s"), (c.mu_dynamic, "μ_d")):
        for sign in (1, -1):
            a1.axhline(sign * v, color="0.5", ls="--", lw=0.8)
        a1.text(s_max * 1e3 * 1.02, v, f"{name} = {v:g}", va="center", ha="left", fontsize=8)
    for v, name in ((c.stiction_velocity, "v_s"), (c.transition_velocity, "v_d")):
        for sign in (1, -1):
            a1.axvline(sign * v * 1e3, color="0.6", ls=":", lw=0.8)
        a1.text(v * 1e3, 1.1 * mu_top, name, ha="center", va="bottom", fontsize=8)
    a1.set_xlabel("slip velocity [mm/s]")
    a1.set_ylabel("μ, signed as the slip [-]")
    a1.set_title("Friction law near zero slip", pad=14)
    a1.set_xlim(-s_max * 1e3, s_max * 1e3 * 1.4)
    a1.set_ylim(-1.25 * mu_top, 1.25 * mu_top)
    a1.legend(loc="lower right", fontsize=8)
    # The run: effective μ = |f_t| / f_n of every contact sample against its slip speed.
    f_n, f_t, slip = sr["normal_force"], sr["friction_force"], sr["slip_speed"]
    on = f_n > 1e-3 * max(float(f_n.max()), 1e-12)
    lo = min(c.stiction_velocity / 10.0, float(slip[on].min()) if on.any() and slip[on].min() > 0 else 1.0)
    hi = max(10.0 * c.transition_velocity, float(slip[on].max()) * 2.0 if on.any() else 0.0)
    ss = np.geomspace(max(lo, 1e-9), hi, 400)
    a2.plot(ss, mu(ss), color="tab:blue", lw=1.6, label="law")
    if on.any():
        a2.plot(np.maximum(slip[on], ss[0]), f_t[on] / f_n[on], ".", color="tab:orange", ms=3, label=f"run: |f_t| / f_n ({on.sum()} samples in contact)")
    else:
        a2.text(0.5, 0.5, "no contact in this run", transform=a2.transAxes, ha="center")
    a2.set_xscale("log")
    from matplotlib.ticker import NullLocator

    a2.xaxis.set_minor_locator(NullLocator())  # Many minor log ticks cost more than the figure.
    a2.set_xlabel("slip speed |v_t| [m/s] (log)")
    a2.set_ylabel("μ = |f_t| / f_n [-]")
    a2.set_title("Law against the run's contacts", pad=14)
    a2.set_ylim(bottom=0.0, top=1.25 * max(c.mu_static, c.mu_dynamic, 1e-3))
    a2.legend(loc="lower right", fontsize=8)
    for a in (a1, a2):
        a.grid(True, alpha=0.3)
    return png(fig)


def make_figures(run: RunRecord, motion, contacts, table) -> dict[str, bytes]:
    """Every figure of `figure_names(run)` as PNG bytes."""
    sr = run.series
    xyz = ("x", "y", "z")
    out = {}
    out["contact_trajectory"] = fig_contact_trajectory(run, motion, contacts, table)
    v_rel = sr["chaser_velocity_W"] - sr["target_velocity_W"]
    out["relative_velocity"] = fig_triplet(
        run, v_rel, contacts, "v_WC − v_WT [m/s]", "Relative velocity of the chaser w.r.t. the target (W axes)",
        [f"{a}_W" for a in xyz],
    )
    for body, B in (("chaser", "C"), ("target", "T")):
        v_B = _body_axes(sr, body, sr[f"{body}_velocity_W"])
        out[f"{body}_velocity"] = fig_triplet(
            run, v_B, contacts, "velocity [m/s]", f"{body.capitalize()} CoM velocity in body axes ({B})",
            [f"v_{a}" for a in xyz],
        )
        w_B = _body_axes(sr, body, sr[f"{body}_angular_velocity_W"])
        out[f"{body}_angular_velocity"] = fig_triplet(
            run, w_B, contacts, "angular velocity [deg/s]", f"{body.capitalize()} angular velocity in body axes ({B})",
            [f"ω_{a}" for a in xyz], scale=180.0 / math.pi,
        )
    out["chaser_forces"] = fig_triplet(
        run, sr["contact_force_on_chaser_C"], contacts, "force [N]", "Contact force on the chaser, at its CoM, in body axes (C)",
        [f"F_{a}" for a in xyz],
    )
    out["target_forces"] = fig_triplet(
        run, sr["contact_force_on_target_T"], contacts, "force [N]", "Contact force on the target, at its CoM, in body axes (T)",
        [f"F_{a}" for a in xyz],
    )
    out["chaser_torques"] = fig_triplet(
        run, sr["contact_torque_on_chaser_C"], contacts, "torque [N m]", "Contact torque on the chaser about its CoM, body axes (C)",
        [f"τ_{a}" for a in xyz],
    )
    out["target_torques"] = fig_triplet(
        run, sr["contact_torque_on_target_T"], contacts, "torque [N m]", "Contact torque on the target about its CoM, body axes (T)",
        [f"τ_{a}" for a in xyz],
    )
    for body in BODIES:
        out[f"{body}_kinetic_energy"] = fig_kinetic_energy(run, body, contacts)
    out["force_penetration"] = fig_force_penetration(run, contacts, table)
    if "probe_tip_deflection" in figure_names(run):
        out["probe_tip_deflection"] = fig_triplet(
            run, tip_deflection_C(run), contacts, "deflection [mm]",
            "Flexible probe: the tip centre from the straight probe's, chaser axes (C)", [f"d_{a}" for a in xyz], scale=1e3,
        )
    out["friction_law"] = fig_friction_law(run)
    return {name: out[name] for name in figure_names(run)}


def _captions(run: RunRecord, motion, contacts) -> dict[str, str]:
    _, u, planar = lateral_coordinate(motion.p_DP_D)
    if planar and abs(u[0]) > 1.0 - 1e-9:
        lateral = (
            "The run is planar (z_D = 0), so the plot is the x_D–y_D plane and the vertical axis is y_D; "
            "since the drogue is a surface of revolution, the tip's clearance from the wall is exact in this plane."
        )
    else:
        lateral = (
            f"The vertical axis is the tip's radius ρ = √(y_D² + z_D²) from the drogue axis, signed by the side of "
            f"u = ({u[0]:.2f}, {u[1]:.2f}) in (y_D, z_D) it is on; since the drogue is a surface of revolution, "
            f"the clearance from the wall drawn in (x_D, ±ρ) is exact for every point of the 3-D path."
        )
    band = "Grey bands mark the contacts (penetration δ > 0), the dotted line the docking time."
    sc = run.scenario
    c = sc.contact
    return {
        "contact_trajectory": (
            "Path of the probe-tip centre P in the drogue frame D (thesis Fig. 6.3), x_D along the drogue axis from "
            f"its base. {lateral} The dark line is the drogue wall (base, docking cylinder, cone, front face), the "
            "dashed orange line is where the tip centre is one tip radius from the wall (contact starts when the path "
            "crosses it); at each contact the circle is the tip at its deepest penetration and the red × the contact "
            "point, numbered with the contact's onset time and zone."
        ),
        "relative_velocity": (
            f"Velocity of the chaser's centre of mass relative to the target's, v_WC − v_WT, in world axes W "
            f"(thesis Fig. 6.4). {band}"
        ),
        "chaser_velocity": f"Velocity of the chaser's centre of mass in its body axes C (thesis Fig. 6.5). {band}",
        "target_velocity": f"Velocity of the target's centre of mass in its body axes T (thesis Fig. 6.6). {band}",
        "chaser_angular_velocity": f"Angular velocity of the chaser in its body axes C (thesis Fig. 6.7). {band}",
        "target_angular_velocity": f"Angular velocity of the target in its body axes T (thesis Fig. 6.8). {band}",
        "chaser_forces": (
            f"Contact force on the chaser, moved to its centre of mass, in its body axes C (thesis Fig. 6.9). {band}"
        ),
        "target_forces": (
            f"Contact force on the target (the reaction, equal and opposite), in its body axes T (thesis Fig. 6.10). {band}"
        ),
        "chaser_torques": f"Torque of the contact force about the chaser's centre of mass, body axes C (thesis Fig. 6.11). {band}",
        "target_torques": f"Torque of the contact force about the target's centre of mass, body axes T (thesis Fig. 6.12). {band}",
        "chaser_kinetic_energy": (
            f"Kinetic energy of the chaser per body axis: translational ½ m v_i² (top) and rotational ½ I_ii ω_i² "
            f"(bottom), principal axes C (thesis Fig. 6.13). {band}"
        ),
        "target_kinetic_energy": (
            f"Kinetic energy of the target per body axis: translational (top) and rotational (bottom), principal "
            f"axes T (thesis Figs. 6.14, 6.15). {band}"
        ),
        "probe_tip_deflection": (
            "The flexible probe's bending (docs/physics.md §10.1): its tip centre, the point the contact acts at, from "
            "where the straight probe would hold it on the chaser, in chaser axes C (x along the probe); from the "
            f"contact's tip position in the drogue and the two spacecraft's states. {band}"
        ),
        "force_penetration": (
            f"Normal contact force against penetration for each impact (thesis Fig. 3.15), with the undamped Hertz "
            f"curve K_c δ^{c.exponent:g}. Loading runs along the arrow; with damping ('{c.damping}') the loading "
            f"branch lies above the unloading one and the loop's area is the energy the normal force dissipates "
            f"(legend). The bottom panel shows the damping part alone, which opens the loop up."
        ),
        "friction_law": (
            f"Friction coefficient of the configured law '{c.friction}' (thesis Fig. 3.16; μ_s = {c.mu_static:g}, "
            f"μ_d = {c.mu_dynamic:g}, v_s = {c.stiction_velocity * 1e3:g} mm/s, v_d = {c.transition_velocity * 1e3:g} mm/s). "
            "Left: against the signed slip velocity near zero, where the law regularises Coulomb's discontinuity. "
            "Right: on a log slip-speed axis, with the ratio of friction to normal force of every contact sample of "
            "the run (samples with f_n above 0.1 % of its peak)."
        ),
    }


# ---------------------------------------------------------------------------
# Observations (the thesis's qualitative findings, checked on the data).


def observations(run: RunRecord, contacts, table) -> list[str]:
    sr = run.series
    out = []
    if run.finite_until is not None:
        out.append(f"The time series turns non-finite at t = {run.finite_until:.4f} s; this report covers the run until then.")
    if not contacts:
        return out + ["No contact between the probe and the drogue in this run."]
    sides = [row["side"] for row in table]
    alternating = all(a != b for a, b in zip(sides, sides[1:]))
    out.append(
        (f"{len(contacts)} contacts, on the sides {', '.join(sides)} of the drogue" if len(contacts) > 1
         else f"1 contact, on the {sides[0]} side of the drogue")
        + (" — alternating from one side to the other." if alternating and len(sides) > 1 else ".")
    )
    inside = sr["penetration"] > 0.0
    Fx = sr["contact_force_on_chaser_C"][inside, 0]
    if Fx.max() <= 0.0:
        out.append(f"The axial force on the chaser (body x) is never positive in contact: {Fx.min():.0f} N to {Fx.max():.2f} N.")
    else:
        out.append(f"The axial force on the chaser (body x) ranges over {Fx.min():.0f} N to {Fx.max():.0f} N in contact.")
    for body, key in (("chaser", "contact_torque_on_chaser_C"), ("target", "contact_torque_on_target_T")):
        peak = np.abs(sr[key]).max(axis=0)
        big = [a for a, v in zip("xyz", peak) if v > 1e-6 * max(peak.max(), 1e-300)]
        out.append(
            f"Torque on the {body} about its body axes: peaks |τ_x|, |τ_y|, |τ_z| = "
            f"{peak[0]:.3g}, {peak[1]:.3g}, {peak[2]:.3g} N m" + (f" — only about {big[0]}." if len(big) == 1 else ".")
        )
    z_range = float(np.ptp(sr["probe_tip_in_drogue"][:, 2]))
    if z_range < 1e-6:
        out.append(f"The motion stays in the x–y plane of the drogue (z_D range {z_range * 1e3:.2g} mm).")
    return out


# ---------------------------------------------------------------------------
# HTML.

# What only this page's markup needs, after html_report.BASE_CSS.
_CSS = """
main { max-width: 1100px; }
td.why { color: #424a53; font-size: 0.92em; }
span.pass { color: #116329; font-weight: 600; } span.fail { color: #b3261e; font-weight: 600; } span.na { color: #6e7781; }
.verdict { display: inline-block; padding: 0.25em 0.7em; border-radius: 4px; font-weight: 600; }
.verdict.pass { background: #dafbe1; } .verdict.fail { background: #ffebe9; } .verdict.na { background: #eaeef2; }
figure { margin: 1.4em 0; } figure img { border: 1px solid #e5e8eb; }
figcaption { font-size: 0.92em; color: #424a53; margin-top: 0.3em; }
figcaption b { color: #1d232a; }
ul.obs li { margin: 0.2em 0; }
"""

_REQUIREMENT_HEADER = ("requirement", "required", "rig", "check", "verdict", "how it is derived")
_CONTACT_HEADER = (
    "#", "onset [s]", "duration [ms]", "zone", "side", "contact point in D (x, y, z) [mm]", "peak penetration [mm]",
    "peak force [N]", "normal approach speed [m/s]",
)


def _verdict(p) -> str:
    if p is None:
        return '<span class="na">not checked</span>'
    return '<span class="pass">pass</span>' if p else '<span class="fail">FAIL</span>'


def _summary_rows(s: dict) -> list[tuple[str, str]]:
    def get(*keys):
        v = s
        for k in keys:
            if not isinstance(v, dict) or k not in v:
                return None
            v = v[k]
        return v

    def unit(v, u, scale=1.0, digits=4):
        return "—" if v is None else f"{num(v * scale, digits)} {u}"

    rows = [
        ("status", esc(get("status"))),
        ("docked", esc(get("docked"))),
        ("docking time", unit(get("docking_time_s"), "s")),
        ("capture time (tip inside the docking cylinder)", unit(get("capture_time_s"), "s")),
        ("first contact", unit(get("first_contact_time_s"), "s")),
        ("impacts", esc(get("impacts"))),
        ("zones touched", esc(", ".join(get("zones_touched") or []) or "—")),
        ("max penetration", unit(get("max_penetration_m"), "mm", 1e3)),
    ]
    for body in BODIES:
        rows.append(
            (
                f"peak force on the {body}, axial / shear / |F| (body axes)",
                " / ".join(unit(get("peak_force_N", body, k), "N") for k in ("axial", "shear", "norm")),
            )
        )
    for body in BODIES:
        rows.append(
            (
                f"peak torque on the {body}, x / y / z / |τ|",
                " / ".join(unit(get("peak_torque_Nm", body, k), "N m") for k in ("x", "y", "z", "norm")),
            )
        )
    rows += [
        ("momentum drift, linear / angular", " / ".join(f"{num(get('momentum_drift', k), 3, zero=0.0)} {u}" for k, u in (("linear_Ns", "N s"), ("angular_Nms", "N m s")))),
        ("kinetic energy, initial / final / dissipated", " / ".join(unit(get("energy_J", k), "J") for k in ("initial_kinetic", "final_kinetic", "dissipated"))),
        ("simulated / wall time", f"{unit(get('sim_time_s'), 's')} / {unit(get('wall_time_s'), 's', digits=3)} ({esc(get('steps'))} integrator steps)"),
    ]
    return rows


def _requirement_line(key: str, r: dict) -> str:
    unit = esc(r["unit"])
    rv = "—" if r["rig_value"] is None else f"{num(r['rig_value'])} {unit}"
    return (
        f"<tr><td>{esc(r['label'])}<br><code style='font-size:0.8em;color:#6e7781'>{esc(key)}</code></td>"
        f"<td class='num'>{num(r['value'])} {unit if r['value'] is not None else ''}</td><td class='num'>{rv}</td>"
        f"<td>{esc(r['criterion'])}</td><td>{_verdict(r['pass'])}</td><td class='why'>{esc(r['derivation'])}</td></tr>"
    )


def _contact_line(row: dict) -> str:
    p = ", ".join(f"{0.0 if abs(v) < 0.05 else v:.1f}" for v in row["contact_point_D_mm"])
    dur = num(row["duration_ms"]) + ("" if row["complete"] else " (cut by the run's end)")
    return (
        f"<tr><td class='num'>{row['index']}</td><td class='num'>{row['t_on_s']:.4f}</td><td class='num'>{dur}</td>"
        f"<td>{esc(', '.join(row['zones']))}</td><td>{esc(row['side'])}</td><td class='num'>{esc(p)}</td>"
        f"<td class='num'>{num(row['peak_penetration_mm'])}</td><td class='num'>{num(row['peak_force_N'])}</td>"
        f"<td class='num'>{num(row['approach_speed_m_s'], 3)}</td></tr>"
    )


def render_html(
    run: RunRecord,
    requirements: dict,
    pngs: dict[str, bytes],
    captions: dict[str, str],
    obs: list[str],
    extra: typing.Sequence[str] = (),
    lead: typing.Sequence[str] = (),
) -> str:
    """Self-contained report.html: `lead` markup (a HIL run's verdict, section 1), the
    summary and observations, the rig's requirements, the contacts, every figure of
    FIGURES (embedded PNG) with its caption, `extra` markup (a HIL run's section), the
    scenario."""
    verdict = requirements["pass"]
    rig = requirements["rig"]
    opts = requirements["options"]
    number = itertools.count(2 if lead else 1)
    body = [
        f"<h1>Docking report: {esc(run.scenario_name)}</h1>",
        f'<p class="meta">Run folder <code>{esc(run.path.resolve())}</code> · generated {esc(requirements["generated_utc"])} '
        "by docksim-drake · figures are also in <code>plots/</code>, the requirements in <code>requirements.json</code>.</p>",
        *lead,
        f"<h2>{next(number)}. Summary</h2>",
        "<table>",
        *(f"<tr><th>{esc(k)}</th><td>{v}</td></tr>" for k, v in _summary_rows(run.summary)),
        "</table>",
        "<p>What the run shows (checked on its time series):</p><ul class='obs'>",
        *(f"<li>{esc(o)}</li>" for o in obs),
        "</ul>",
        f"<h2>{next(number)}. Hardware requirements of the HIL rig</h2>",
    ]
    if rig is None:
        body.append("<p>No rig specification given: the requirements are not checked.</p>")
    else:
        cls = "na" if verdict is None else ("pass" if verdict else "fail")
        word = "no requirement checked" if verdict is None else ("every checked requirement passes" if verdict else "the rig fails at least one requirement")
        body.append(
            f"<p>Checked against <b>{esc(rig['name'] or rig['file'])}</b> (<code>{esc(rig['file'])}</code>): "
            f'<span class="verdict {cls}">{esc(word)}</span></p>'
        )
    body.append(
        "<p>What the docking in this run demands of the rig that reproduces the probe's motion relative to the drogue "
        "(a platform carrying the probe, the drogue on a fixed force/torque table). Axes are those of the drogue frame "
        f"D (x_D along the drogue axis). Options: safety factor {opts['safety_factor']:g} on the force, "
        f"{opts['samples_per_contact']} loop samples per contact, accuracy {opts['accuracy_fraction']:g} × the peak penetration.</p>"
    )
    body += table(_REQUIREMENT_HEADER, [_requirement_line(k, r) for k, r in requirements["requirements"].items()], numeric=(1, 2))
    body.append(f"<h2>{next(number)}. Contacts</h2>")
    if not requirements["contacts"]:
        body.append("<p>No contact.</p>")
    else:
        body += table(_CONTACT_HEADER, [_contact_line(row) for row in requirements["contacts"]], numeric=(0, 1, 2, 5, 6, 7, 8))
    body.append(f"<h2>{next(number)}. Figures</h2>")
    for i, name in enumerate(figure_names(run), start=1):
        body.append(
            f'<figure id="{name}">{img(pngs[name], name)}'
            f"<figcaption><b>Figure {i} — <code>{name}</code>.</b> {esc(captions[name])}</figcaption></figure>"
        )
    if extra:
        body += list(extra)
    body.append(f"<h2>{next(number)}. Scenario</h2><details><summary>The resolved scenario of the run (scenario.yaml)</summary>")
    body.append(f"<pre>{esc(run.scenario_text)}</pre></details>")
    return page(f"docksim report — {run.scenario_name}", body, _CSS)


# ---------------------------------------------------------------------------
# The report.


def make_report(
    run_dir: typing.Union[str, Path],
    *,
    rig_file: typing.Union[str, Path, None] = DEFAULT_RIG_FILE,
    safety_factor: float = DEFAULT_SAFETY_FACTOR,
    samples_per_contact: int = DEFAULT_SAMPLES_PER_CONTACT,
    accuracy_fraction: float = DEFAULT_ACCURACY_FRACTION,
) -> ReportResult:
    """Writes `plots/*.png`, `requirements.json` and `report.html` into `run_dir`.

    `rig_file` is the rig specification the requirements are checked against (None:
    not checked; the default, thesis Table 5.1, is skipped if models/ is not there).
    Everything is read and checked before the first file is written: a ReportError (a
    run folder it cannot use) or ScenarioError (a bad scenario.yaml, rig file or option)
    leaves `run_dir` untouched."""
    wall_start = time.perf_counter()
    check_options(safety_factor, samples_per_contact, accuracy_fraction)
    rig: typing.Optional[RigSpec] = None
    if rig_file is not None and Path(rig_file) == DEFAULT_RIG_FILE and not DEFAULT_RIG_FILE.is_file():
        rig_file = None  # An installed package without the repository's models/ folder.
    if rig_file is not None:
        rig = load_rig(rig_file)
    run = load_run_folder(run_dir)

    reqs, table = derive_requirements(
        run.series,
        run.scenario,
        safety_factor=safety_factor,
        samples_per_contact=samples_per_contact,
        accuracy_fraction=accuracy_fraction,
    )
    comparison = None
    if run.hil_scenario is not None:
        comparison = hil_report.read_comparison(run_dir)
    reqs.update(dynamic_requirements(reqs, run.hil_scenario, run.summary, comparison, samples_per_contact=samples_per_contact))
    checked = check_rig(reqs, rig)
    requirements = {
        "scenario": run.scenario_name,
        "generated_utc": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "options": {
            "safety_factor": safety_factor,
            "samples_per_contact": int(samples_per_contact),
            "accuracy_fraction": accuracy_fraction,
        },
        "rig": None if rig is None else {"file": str(rig_file), **dataclasses.asdict(rig)},
        "pass": overall_pass(checked) if rig is not None else None,
        "requirements": checked,
        "contacts": table,
    }
    motion = probe_motion(run.series, run.scenario)
    contacts = find_contacts(run.series["t"], run.series["penetration"])

    extra: list[str] = []
    lead: list[str] = []
    with plot_style():
        pngs = make_figures(run, motion, contacts, table)
        if run.hil_scenario is not None:  # A HIL run: the rig's figures and section after the numerical ones.
            hil_pngs = hil_report.make_figures(run, motion)
            comparison = hil_report.read_comparison(run_dir)
            extra = hil_report.html_section(run, hil_pngs, hil_report.captions(run), comparison, first_figure=len(figure_names(run)) + 1)
            impacts = hil_report.fig_impacts(run.series)
            lead = hil_report.verdict_section(run, comparison, impacts, number=1)
            pngs = {**pngs, **hil_pngs, **({"hil_impacts": impacts} if impacts is not None else {})}
    html_text = render_html(run, requirements, pngs, _captions(run, motion, contacts), observations(run, contacts, table), extra, lead)

    # Write: the plots, then requirements.json, then report.html (which embeds them),
    # with signals deferred (docksim_drake.core.signals): a report is written whole.
    out = Path(run_dir)
    plots_dir = out / "plots"
    paths = []
    with signals.deferred():
        plots_dir.mkdir(exist_ok=True)
        for name, data in pngs.items():
            path = plots_dir / f"{name}.png"
            write_atomic(path, data)
            paths.append(path)
        write_json(out / "requirements.json", requirements)
        write_text(out / "report.html", html_text)
    return ReportResult(out / "report.html", out / "requirements.json", paths, requirements, time.perf_counter() - wall_start)


def _num_text(v: float) -> str:
    if abs(v) < 1e-9:
        return "0"
    return f"{v:.0f}" if abs(v) >= 1e4 else f"{v:.4g}"


def requirements_table(requirements: dict) -> str:
    """A short text table of requirements.json for the terminal."""
    rows = []
    for key, r in requirements["requirements"].items():
        verdict = {None: "—", True: "pass", False: "FAIL"}[r["pass"]]
        value = "—" if r["value"] is None else f"{_num_text(r['value'])} {r['unit']}"
        rig = "—" if r["rig_value"] is None else f"{_num_text(r['rig_value'])} {r['unit']}"
        rows.append((key, value, rig, verdict))
    w = [max(len(row[i]) for row in rows + [("requirement", "required", "rig", "verdict")]) for i in range(4)]
    lines = [f"  {'requirement':<{w[0]}}  {'required':>{w[1]}}  {'rig':>{w[2]}}  verdict"]
    lines += [f"  {a:<{w[0]}}  {b:>{w[1]}}  {c:>{w[2]}}  {d}" for a, b, c, d in rows]
    return "\n".join(lines)


def verdict_line(requirements: dict) -> str:
    """One line: the rig and its verdict, naming the failing requirements."""
    rig = requirements["rig"]
    if rig is None:
        return "requirements not checked (no rig specification)"
    name = rig["name"] or rig["file"]
    failing = [k for k, r in requirements["requirements"].items() if r["pass"] is False]
    if requirements["pass"] is None:
        return f"rig {name}: nothing checked"
    if requirements["pass"]:
        return f"rig {name}: pass (every checked requirement)"
    return f"rig {name}: FAIL ({', '.join(failing)})"
