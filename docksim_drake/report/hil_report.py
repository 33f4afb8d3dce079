"""The HIL part of the results report (README, "Results report"; docs/hil_rig.md): the
figures and the section that `docksim report` adds for a HIL run folder, beside the
numerical figures it draws from the run's spacecraft (report.py).

Figures: the legs' lengths and rates against their limits, the commanded vs achieved
tip path, the true vs measured wrench, the HIL vs numerical tip path in the drogue's
meridian plane, the estimated vs true contact points there, the loop-energy ledger
(with and without the passivity compensation), and the lateness of a paced run's steps.
The section: the rig's summary, the comparison with the reference, the faults and the
interlock event.  Everything comes from the run folder (summary.json, comparison.json,
timeseries.npz, scenario.yaml).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import numpy as np

from docksim_drake.physics.geometry import signed_distance_meridian
from docksim_drake.report.html_report import AXIS_COLORS, SERIES_COLORS, esc, img, lateral_coordinate, lateral_label, new_figure, num, png, table

HIL_FIGURES = (
    "hil_legs",
    "hil_tip_tracking",
    "hil_wrench",
    "hil_meridian_path",
    "hil_contact_points",
    "hil_loop_energy",
    "hil_lateness",
)

MARGINS = (0.9, 0.15, 0.5, 0.32)


def read_comparison(run_dir: Path) -> Optional[dict]:
    path = Path(run_dir) / "comparison.json"
    try:
        return json.loads(path.read_text()) if path.is_file() else None
    except (ValueError, UnicodeDecodeError):
        return None


def _trip(ax, interlock: Optional[dict]) -> None:
    if interlock:
        ax.axvline(interlock["time_s"], color="tab:red", lw=1.2, ls="--", zorder=0)


def _footer(ax, interlock) -> None:
    ax.set_xlabel("time t [s]" + ("   (red dashed line: interlock trip)" if interlock else ""))


def fig_legs(series: dict, hil_scenario, interlock) -> bytes:
    from docksim_drake.model.hil_scenario import stewart_geometry

    t = series["t"]
    h = hil_scenario.rig.hexapod
    l0 = stewart_geometry(hil_scenario).neutral_leg_length
    fig, (a1, a2) = new_figure(8.6, 6.0, rows=2, margins=MARGINS, sharex=True)
    for i in range(6):
        color = SERIES_COLORS[i]
        a1.plot(t, (series["leg_length"][:, i] - l0) * 1e3, color=color, lw=1.1, label=f"leg {i}")
        a1.plot(t, (series["leg_length_cmd"][:, i] - l0) * 1e3, color=color, lw=0.8, ls=":")
        a2.plot(t, series["leg_velocity"][:, i], color=color, lw=1.1)
    for sign in (1.0, -1.0):
        a1.axhline(sign * h.stroke * 1e3, color="k", ls="--", lw=1.0)
        if not h.ideal:
            a2.axhline(sign * h.velocity_limit, color="k", ls="--", lw=1.0)
    a1.set_ylabel("l − l₀ [mm]")
    a1.set_title(f"Leg lengths (solid: encoders; dotted: commanded) against the ±{h.stroke * 1e3:g} mm stroke (dashed)")
    a1.legend(loc="best", ncols=6, fontsize=7.5)
    a2.set_ylabel("leg rate [m/s]")
    a2.set_title("Leg rates" + ("" if h.ideal else f" against the ±{h.velocity_limit:g} m/s limit (dashed)"))
    for a in (a1, a2):
        _trip(a, interlock)
        a.set_xlim(t[0], t[-1])
    _footer(a2, interlock)
    return png(fig)


def fig_tip_tracking(series: dict, interlock) -> bytes:
    t = series["t"]
    cmd = series["probe_tip_in_drogue_cmd"]
    got = series["probe_tip_in_drogue"]
    fig, (a1, a2) = new_figure(8.6, 6.0, rows=2, margins=MARGINS, sharex=True)
    for i, axis in enumerate("xyz"):
        a1.plot(t, got[:, i] * 1e3, color=AXIS_COLORS[i], lw=1.2, label=f"{axis}_D achieved")
        a1.plot(t, cmd[:, i] * 1e3, color=AXIS_COLORS[i], lw=0.9, ls="--", label=f"{axis}_D commanded")
    a1.set_ylabel("p_DP [mm]")
    a1.set_title("Probe-tip centre in D: commanded by the simulation (dashed) and achieved by the hexapod (solid)")
    a1.legend(loc="best", ncols=3, fontsize=7.5)
    error = np.linalg.norm(got - cmd, axis=1)
    a2.plot(t, error * 1e3, color="tab:purple", lw=1.1)
    a2.set_ylabel("|achieved − commanded| [mm]")
    a2.set_title("Tracking error of the rig")
    for a in (a1, a2):
        _trip(a, interlock)
        a.set_xlim(t[0], t[-1])
    _footer(a2, interlock)
    return png(fig)


def fig_wrench(series: dict, interlock) -> bytes:
    t = series["t"]
    true, measured = series["true_wrench_S"], series["measured_wrench_S"]  # Force, then torque.
    fig, (a1, a2) = new_figure(8.6, 6.0, rows=2, margins=MARGINS, sharex=True)
    for i, axis in enumerate("xyz"):
        a1.plot(t, measured[:, i], color=AXIS_COLORS[i], lw=1.1, label=f"F_{axis} measured")
        a1.plot(t, true[:, i], color=AXIS_COLORS[i], lw=0.8, ls="--", label=f"F_{axis} true")
        a2.plot(t, measured[:, 3 + i], color=AXIS_COLORS[i], lw=1.1, label=f"τ_{axis} measured")
        a2.plot(t, true[:, 3 + i], color=AXIS_COLORS[i], lw=0.8, ls="--", label=f"τ_{axis} true")
    a1.set_ylabel("force on the drogue [N]")
    a1.set_title("Wrench on the drogue at S, S axes: true (dashed) and as the simulation receives it (solid)")
    a2.set_ylabel("torque about S [N m]")
    for a in (a1, a2):
        a.legend(loc="best", ncols=3, fontsize=7.5)
        _trip(a, interlock)
        a.set_xlim(t[0], t[-1])
    _footer(a2, interlock)
    return png(fig)


def _profile_axes(ax, profile, R_p, r_lim, x_lo, x_hi):
    from matplotlib.patches import Polygon

    mm = 1e3
    V = profile.vertices()
    for sign in (1.0, -1.0):
        prof = [(vx, sign * min(vr, r_lim)) for vx, vr in V]
        poly = prof + [(profile.depth, sign * r_lim), (x_lo, sign * r_lim), (x_lo, 0.0)]
        ax.add_patch(Polygon(np.array(poly) * mm, closed=True, fc="0.88", ec="none", zorder=0))
        ax.plot(*(np.array(prof) * mm).T, color="0.15", lw=1.6, zorder=2)
    gx = np.linspace(x_lo, x_hi, 400)
    gr = np.linspace(0.0, r_lim, 200)
    GX, GR = np.meshgrid(gx, gr)
    D = signed_distance_meridian(profile, GX, GR)
    for sign in (1.0, -1.0):
        ax.contour(GX * mm, sign * GR * mm, D, levels=[R_p], colors="tab:orange", linewidths=0.8, linestyles="--")
    ax.set_xlim(x_lo * mm, x_hi * mm)
    ax.set_ylim(-r_lim * mm, r_lim * mm)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x_D, along the drogue axis from its base [mm]")
    ax.grid(True, alpha=0.25)


def _signed_lateral(p: np.ndarray, u: np.ndarray) -> np.ndarray:
    yz = p[:, 1:3]
    return np.where(yz @ u < 0.0, -1.0, 1.0) * np.hypot(yz[:, 0], yz[:, 1])


def fig_meridian_path(series: dict, scenario, u, lateral_label: str) -> bytes:
    from matplotlib.lines import Line2D

    from docksim_drake.model.scenario import drogue_profile

    profile = drogue_profile(scenario)
    R_p = scenario.probe.tip_radius
    hil = series["probe_tip_in_drogue"]
    ref = series.get("reference_probe_tip_in_drogue")
    paths = [hil] + ([ref] if ref is not None else [])
    r_lim = max(profile.mouth_radius + 0.012, max(float(np.nanmax(np.abs(_signed_lateral(p, u)))) for p in paths) + R_p + 0.005)
    x_hi = max(max(float(np.nanmax(p[:, 0])) for p in paths) + R_p + 0.005, profile.depth + 0.02)
    x_lo = -0.02
    ax_h = 5.4
    ax_w = ax_h * (x_hi - x_lo) / (2.0 * r_lim)
    fig, (ax,) = new_figure(0.85 + ax_w + 2.6, ax_h + 0.85, margins=(0.85, 2.6, 0.52, 0.33))
    _profile_axes(ax, profile, R_p, r_lim, x_lo, x_hi)
    mm = 1e3
    if ref is not None:
        ax.plot(ref[:, 0] * mm, _signed_lateral(ref, u) * mm, color="0.35", lw=1.2, ls="--", zorder=3)
    ax.plot(hil[:, 0] * mm, _signed_lateral(hil, u) * mm, color="tab:blue", lw=1.4, zorder=4)
    handles = [
        Line2D([], [], color="0.15", lw=1.6, label="drogue wall"),
        Line2D([], [], color="tab:orange", lw=0.8, ls="--", label="tip centre touches the wall"),
        Line2D([], [], color="tab:blue", lw=1.4, label="HIL: achieved tip centre"),
    ]
    if ref is not None:
        handles.append(Line2D([], [], color="0.35", lw=1.2, ls="--", label="numerical reference"))
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, borderaxespad=0.0)
    ax.set_ylabel(lateral_label)
    ax.set_title("Probe-tip centre in the drogue's meridian plane: HIL against the numerical model")
    return png(fig)


def fig_contact_points(series: dict, scenario, u, lateral_label: str, error: Optional[dict]) -> bytes:
    from matplotlib.lines import Line2D

    from docksim_drake.model.scenario import drogue_profile

    profile = drogue_profile(scenario)
    est, true = series["estimated_contact_point_D"], series["true_contact_point_D"]
    mm = 1e3
    r_lim = profile.mouth_radius + 0.012
    x_lo, x_hi = -0.02, profile.depth + 0.02
    ax_h = 5.4
    ax_w = ax_h * (x_hi - x_lo) / (2.0 * r_lim)
    fig, (ax,) = new_figure(0.85 + ax_w + 2.6, ax_h + 0.85, margins=(0.85, 2.6, 0.52, 0.33))
    _profile_axes(ax, profile, scenario.probe.tip_radius, r_lim, x_lo, x_hi)
    ok_t = np.all(np.isfinite(true), axis=1)
    ok_e = np.all(np.isfinite(est), axis=1)
    ax.plot(true[ok_t, 0] * mm, _signed_lateral(true[ok_t], u) * mm, "o", ms=5, mfc="none", mec="k", zorder=4)
    ax.plot(est[ok_e, 0] * mm, _signed_lateral(est[ok_e], u) * mm, "x", ms=5, color="tab:red", zorder=5)
    both = ok_t & ok_e
    for k in np.flatnonzero(both):
        ax.plot([true[k, 0] * mm, est[k, 0] * mm], [_signed_lateral(true[k : k + 1], u)[0] * mm, _signed_lateral(est[k : k + 1], u)[0] * mm],
                color="tab:red", lw=0.5, alpha=0.6, zorder=4)
    handles = [
        Line2D([], [], marker="o", color="k", lw=0, mfc="none", ms=6, label=f"true contact point ({ok_t.sum()} samples)"),
        Line2D([], [], marker="x", color="tab:red", lw=0, ms=6, label=f"estimated from the wrench ({ok_e.sum()})"),
    ]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, borderaxespad=0.0)
    if error:
        ax.text(1.02, 0.75, f"error median {error['median'] * 1e3:.3g} mm\np95 {error['p95'] * 1e3:.3g} mm\nmax {error['max'] * 1e3:.3g} mm",
                transform=ax.transAxes, fontsize=8, va="top")
    ax.set_ylabel(lateral_label)
    ax.set_title("Contact points on the meridian plane: estimated vs true", fontsize=10)
    return png(fig)


def fig_loop_energy(series: dict, hil_summary: dict, interlock) -> bytes:
    t = series["t"]
    fig, (ax,) = new_figure(8.6, 3.8, margins=MARGINS)
    ax.plot(t, series["loop_energy"], color="tab:blue", lw=1.3, label="E(t) − E(0): the loop's energy ledger")
    if "loop_energy_without_compensation" in series:
        ax.plot(t, series["loop_energy_without_compensation"], color="tab:red", lw=1.0, ls="--",
                label="without compensation: the ledger plus what the passivity controller dissipated")
        ax.plot(t, series["passivity_observed_energy"], color="tab:green", lw=1.0, ls=":", label="passivity observer's energy")
    ax.axhline(0.0, color="0.2", lw=0.6)
    mode = (hil_summary.get("compensation") or {}).get("mode", "none")
    ax.set_ylabel("energy [J]")
    ax.set_title(f"Energy the loop injected (> 0) or removed; compensation: {mode}")
    ax.legend(loc="best", fontsize=8)
    ax.set_xlim(t[0], t[-1])
    _trip(ax, interlock)
    _footer(ax, interlock)
    return png(fig)


def fig_lateness(timing: Optional[dict]) -> bytes:
    fig, (ax,) = new_figure(8.6, 3.4, margins=MARGINS)
    if not timing or not timing.get("histogram"):
        ax.text(0.5, 0.5, "not a real-time run (docksim hil --realtime measures each step's lateness)", transform=ax.transAxes, ha="center")
        ax.set_axis_off()
        return png(fig)
    edges = np.asarray(timing["histogram"]["edges_us"])
    counts = np.asarray(timing["histogram"]["counts"])
    ax.bar(edges[:-1], counts, width=np.diff(edges), align="edge", color="tab:blue", ec="white", lw=0.3)
    ax.axvline(0.0, color="tab:red", lw=1.2, label="deadline (lateness 0)")
    for key, style in (("p50_us", ":"), ("p99_us", "--")):
        ax.axvline(timing[key], color="0.25", lw=1.0, ls=style, label=f"{key[:3]} {timing[key]:.0f} µs")
    ax.set_yscale("log")
    ax.set_xlabel("lateness of a step: wall time at its end minus its deadline [µs]")
    ax.set_ylabel("steps")
    ax.set_title(f"Real-time pacing at {timing['rate']:g}× wall clock: {timing['overruns']} of {timing['steps']} steps overran")
    ax.legend(loc="best", fontsize=8)
    return png(fig)


def make_figures(run, motion) -> dict[str, bytes]:
    """Every HIL_FIGURES figure of a HIL RunFolder (a RunRecord with `hil_scenario`)."""

    series, h = run.series, run.summary["hil"]
    interlock = h.get("interlock")
    _, u, planar = lateral_coordinate(motion.p_DP_D)
    label = lateral_label(u, planar)
    return {
        "hil_legs": fig_legs(series, run.hil_scenario, interlock),
        "hil_tip_tracking": fig_tip_tracking(series, interlock),
        "hil_wrench": fig_wrench(series, interlock),
        "hil_meridian_path": fig_meridian_path(series, run.scenario, u, label),
        "hil_contact_points": fig_contact_points(series, run.scenario, u, label, h.get("contact_point_error_m")),
        "hil_loop_energy": fig_loop_energy(series, h, interlock),
        # Only a paced run has step lateness to draw.
        **({"hil_lateness": fig_lateness(h.get("timing"))} if h.get("timing") else {}),
    }


def captions(run) -> dict[str, str]:
    h = run.summary["hil"]
    rig = run.hil_scenario.rig
    e = h.get("contact_point_error_m")
    comp = h.get("compensation") or {}
    return {
        "hil_legs": (
            "The six legs' lengths from their neutral length, as the encoders read them (solid) and as commanded (dotted, "
            "the inverse kinematics of the command the hexapod received), against the stroke; below, their rates against "
            "the velocity limit. A leg that reaches its stroke or its velocity limit trips the rig's interlock."
        ),
        "hil_tip_tracking": (
            "The probe-tip centre in the drogue frame D as the simulation commands it (dashed: the simulated spacecraft's "
            "relative pose) and as the hexapod achieves it (solid: its forward kinematics), and their distance: how far "
            "the rig departs from the simulation it closes the loop through."
        ),
        "hil_wrench": (
            "The wrench on the drogue at the sensor frame S: the contact's true wrench (dashed) and what the simulation "
            f"receives (solid: after the sensor's stages, {rig.latency.measurement_samples} sample(s) of measurement latency, "
            "the fault link and the contact gate), over the whole run; the measurement path's lag between them shows "
            "impact by impact in Figure V (section 1)."
        ),
        "hil_meridian_path": (
            "The achieved probe-tip path of the HIL run against the numerical model's on the same scenario, in the "
            "drogue's meridian plane (x_D along the axis, the signed radius across): where the rig's distortion shows."
        ),
        "hil_contact_points": (
            "Where on the drogue the probe touched: the true contact points of the hardware contact (circles) and the "
            "points estimated from the sensor's wrench alone (crosses; its line of action intersected with the drogue "
            "surface where the force pushes the drogue outward, valid above "
            f"{rig.contact_point_threshold_N:g} N), joined sample by sample. "
            + "The legend counts the samples of each; the error is over the loop samples where both exist. "
            + ("" if not e else f"Error over {e['samples']} samples: median {e['median'] * 1e3:.3g} mm, p95 {e['p95'] * 1e3:.3g} mm, max {e['max'] * 1e3:.3g} mm.")
        ),
        "hil_loop_energy": (
            "The loop-energy ledger: the simulated spacecraft's kinetic energy change minus the work the contact did on "
            "the rig's hardware, zero for a perfect loop; its rise at each impact is the energy the loop's delays injected "
            f"(docs/physics.md §6.4). Compensation: {comp.get('mode', 'none')}"
            + (". With the passivity controller, the dashed line adds back what it dissipated: the ledger without compensation."
               if "loop_energy_without_compensation" in run.series else ".")
        ),
        "hil_lateness": (
            "How late each step of a real-time paced run finished against its wall-clock deadline (negative: early); an "
            "overrun is a step that finished after its deadline. Only runs made with docksim hil --realtime have it."
        ),
    }


def verdict_text(comparison: dict) -> str:
    """The verdict in one line, as the console prints it."""
    v = comparison["verdict"]
    if v["verdict"] == "stopped":
        i = v["interlock"]
        value = "—" if i["value"] is None else f"{i['value']:.6g}"
        ref = "" if i["reference_value"] is None else f"; the reference then: {i['reference_value']:.6g}"
        if i.get("reference_impact_peak") is not None:
            ref += f", its peak in the same impact: {i['reference_impact_peak']:.6g}"
        return f"stopped: {i['reason']} interlock at {i['time_s']:.4f} s ({value}, limit {i['limit']:.6g}{ref})"
    if v["verdict"] == "reproduced":
        return "reproduced: every check within its tolerance"

    def what(f):
        if f.get("relative") is not None:
            return f"{f['check']} {f['relative'] * 100:+.1f} %"
        numbers = all(isinstance(f[k], (int, float)) and not isinstance(f[k], bool) for k in ("hil", "reference"))
        return f"{f['check']} {f['hil']:.4g} vs {f['reference']:.4g}" if numbers else f"{f['check']} ({f['hil']} vs {f['reference']})"

    return "distorted: " + ", ".join(what(f) for f in v["failed"])


def _row(k, v) -> str:
    return f"<tr><th>{esc(k)}</th><td>{v}</td></tr>"


def html_section(run, pngs: dict[str, bytes], caps: dict[str, str], comparison: Optional[dict], first_figure: int) -> list[str]:
    """The report's HIL section: summary, comparison, faults and interlock, figures."""
    h = run.summary["hil"]
    body = ["<h2>HIL rig</h2>", "<table>"]
    body.append(_row("rig", f"{esc(h.get('rig'))} at {num(h.get('rate_hz'))} Hz"))
    trip = h.get("interlock")
    body.append(_row("interlock", "—" if not trip else
                     f"<span class='fail'>{esc(trip['reason'])}</span> at {num(trip['time_s'])} s "
                     f"(value {esc('—' if trip['value'] is None else num(trip['value']))}, limit {num(trip['limit'])}); "
                     "the time series end at the trip"))
    t = h.get("tracking_error_m") or {}
    body.append(_row("tracking error rms / max", f"{num((t.get('rms') or 0) * 1e3)} mm / {num((t.get('max') or 0) * 1e3)} mm"))
    r = h.get("restitution") or {}
    body.append(_row("restitution per impact, spacecraft / hardware / reference",
                     f"{esc(', '.join('—' if v is None else f'{v:.3f}' for v in r.get('hil', [])) or '—')} / "
                     f"{esc(', '.join('—' if v is None else f'{v:.3f}' for v in r.get('hardware', [])) or '—')} / "
                     f"{esc(', '.join('—' if v is None else f'{v:.3f}' for v in r.get('reference', [])) or '—')}"))
    le = h.get("loop_energy_J") or {}
    body.append(_row("loop energy final / max", f"{num(le.get('final'))} J / {num(le.get('max'))} J"))
    comp = h.get("compensation") or {}
    extra = ""
    if "loop_energy_without_J" in comp:
        extra = f"; dissipated {num(comp['dissipated_J'])} J, ledger without it {num(comp['loop_energy_without_J']['final'])} J"
    if "horizon_s" in comp:
        extra = f"; horizon {num(comp['horizon_s'] * 1e3)} ms beyond the inverted servo"
    body.append(_row("compensation", esc(comp.get("mode", "none")) + esc(extra)))
    e = h.get("contact_point_error_m")
    body.append(_row("contact point error median / p95 / max", "—" if not e else
                     f"{num(e['median'] * 1e3)} / {num(e['p95'] * 1e3)} / {num(e['max'] * 1e3)} mm ({e['samples']} samples)"))
    timing = h.get("timing")
    if timing:
        body.append(_row("lateness p50 / p99 / max", f"{num(timing['p50_us'])} / {num(timing['p99_us'])} / {num(timing['max_us'])} µs; "
                         f"{timing['overruns']} overruns in {timing['steps']} steps"))
    if comparison is not None and "verdict" in comparison:
        word = comparison["verdict"]["verdict"]
        body.append(_row("comparison with the numerical reference (section 1)",
                         f"<span class='verdict {'pass' if word == 'reproduced' else 'fail'}'>{esc(word.upper())}</span> "
                         + esc(verdict_text(comparison))))
    body.append("</table>")
    faults = h.get("faults") or []
    if faults:
        rows = []
        for f in faults:
            start = f.get("time_s", f.get("start_s"))
            end = f.get("end_s")
            caught = f.get("caught")
            by = "<span class='fail'>not caught</span>" if not caught else f"{esc(caught['reason'])} at {num(caught['time_s'])} s"
            values = ", ".join(f"{k}={v}" for k, v in f.items() if k not in ("kind", "start_s", "end_s", "time_s", "caught"))
            rows.append(
                f"<tr><td>{esc(f['kind'])}</td><td class='num'>{num(start)}</td><td class='num'>{'—' if end is None else num(end)}</td>"
                f"<td>{esc(values)}</td><td>{by}</td></tr>"
            )
        body.append("<h3>Injected faults</h3>")
        body += table(("fault", "from [s]", "to [s]", "values", "caught by"), rows, numeric=(1, 2))
    for i, name in enumerate((n for n in HIL_FIGURES if n in pngs), start=first_figure):
        body.append(
            f'<figure id="{name}">{img(pngs[name], name)}'
            f"<figcaption><b>Figure {i} — <code>{name}</code>.</b> {esc(caps[name])}</figcaption></figure>"
        )
    return body


# ---------------------------------------------------------------------------
# The verdict section: what the report leads with for a HIL run.

IMPACT_LEAD_S = 2e-3  # The impact figures start this long before each impact [s].
IMPACT_TAIL_S = 6e-3  # ... and end this long after it [s].
MAX_IMPACT_COLUMNS = 4


def impact_windows(series: dict) -> list[tuple[int, int, bool]]:
    """(first, last, cut) sample of each hardware impact of the time series (cut: the
    run ended in it)."""
    from docksim_drake.physics.events import contact_intervals

    n = len(series["t"])
    return [(a, b, b >= n - 1) for a, b in contact_intervals(series["penetration"])]


def fig_impacts(series: dict) -> Optional[bytes]:
    """Each impact over its few milliseconds (a column per impact, the first four): the
    true vs the measured force at the sensor, the commanded vs the achieved tip along the
    direction it moves most, the HIL's vs the numerical model's contact force; None
    without an impact."""
    windows = impact_windows(series)[:MAX_IMPACT_COLUMNS]
    if not windows:
        return None
    t = series["t"]
    cols = len(windows)
    fig, flat = new_figure(3.0 * cols + 3.2, 7.2, rows=3, cols=cols, margins=(0.8, 2.6, 0.62, 0.45))
    axes = np.asarray(flat, dtype=object).reshape(3, cols)
    for j, (a, b, cut) in enumerate(windows):
        lo = np.searchsorted(t, t[a] - IMPACT_LEAD_S)
        hi = min(np.searchsorted(t, t[b] + IMPACT_TAIL_S), len(t) - 1) + 1
        tw = (t[lo:hi] - t[a]) * 1e3
        true = np.linalg.norm(series["true_wrench_S"][lo:hi, :3], axis=1)
        measured = np.linalg.norm(series["measured_wrench_S"][lo:hi, :3], axis=1)
        ax = axes[0][j]
        ax.plot(tw, true, color="k", lw=1.2, ls="--", label="true |F| at S")
        ax.plot(tw, measured, color="tab:blue", lw=1.3, label="measured |F| (to the simulation)")
        ax.set_title(f"impact {j + 1} at {t[a]:.4f} s" + (" (cut by the run's end)" if cut else ""), fontsize=9)
        cmd, ach = series["probe_tip_in_drogue_cmd"][lo:hi], series["probe_tip_in_drogue"][lo:hi]
        axis = int(np.argmax(np.ptp(cmd, axis=0)))
        ax = axes[1][j]
        ax.plot(tw, (cmd[:, axis] - cmd[0, axis]) * 1e3, color="k", lw=1.2, ls="--", label="commanded tip")
        ax.plot(tw, (ach[:, axis] - cmd[0, axis]) * 1e3, color="tab:orange", lw=1.3, label="achieved tip")
        ax.set_ylabel(f"tip along {'xyz'[axis]}_D [mm]" if j == 0 else "")
        ax = axes[2][j]
        ax.plot(tw, np.linalg.norm(series["contact_force_on_chaser_W"][lo:hi], axis=1), color="tab:blue", lw=1.3, label="HIL contact |F|")
        if "reference_contact_force" in series:
            ax.plot(tw, series["reference_contact_force"][lo:hi], color="k", lw=1.2, ls="--", label="numerical model |F|")
        ax.set_xlabel("time from the impact's onset [ms]")
        for row in range(3):
            axes[row][j].grid(True, alpha=0.3)
    axes[0][0].set_ylabel("force at S [N]")
    axes[2][0].set_ylabel("contact force [N]")
    for row in range(3):
        axes[row][-1].legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7, borderaxespad=0.0)
    return png(fig)


def rig_requirements(run) -> list[tuple[str, Optional[float], Optional[float], str, str]]:
    """What the run asked of the rig it simulated, beside that rig's limits: (what, used,
    available, unit, note) rows; `used` over `available` is the margin."""
    from docksim_drake.model.hil_scenario import stewart_geometry

    series, rig = run.series, run.hil_scenario.rig
    h = rig.hexapod
    l0 = stewart_geometry(run.hil_scenario).neutral_leg_length
    ideal = " (ideal legs: not limited)" if h.ideal else ""
    rows = [("leg stroke used", float(np.max(np.abs(series["leg_length"] - l0))), h.stroke, "m", "")]
    v = series["leg_velocity"]
    rows.append(("leg speed", float(np.max(np.abs(v))), None if h.ideal else h.velocity_limit, "m/s", ideal))
    t = series["t"]
    acc = np.abs(np.diff(v, axis=0) / np.diff(t)[:, None]) if len(t) > 1 else np.zeros((1, 6))
    rows.append(("leg acceleration", float(np.max(acc)), None if h.ideal else h.acceleration_limit, "m/s²", ideal))
    measured = series["measured_wrench_S"]  # Forces, then torques (timeseries.npz order).
    s = rig.sensor
    ranges = None if s.ideal or s.range is None else list(s.range[3:]) + list(s.range[:3])
    for i, (name, unit) in enumerate((("fx", "N"), ("fy", "N"), ("fz", "N"), ("tx", "N m"), ("ty", "N m"), ("tz", "N m"))):
        with np.errstate(invalid="ignore"):
            peak = float(np.nanmax(np.abs(measured[:, i]))) if len(measured) else 0.0
        rows.append((f"sensor {name} measured", peak, None if ranges is None else float(ranges[i]), unit, "" if ranges else " (unlimited sensor)"))
    limit = rig.interlocks.contact_force_limit
    peak = run.summary["hil"].get("reference_peak_contact_force_N")  # Over the whole reference, not only the part the HIL ran.
    if peak is not None:
        rows.append(("contact-force interlock vs the reference's peak |F|", float(peak), limit, "N", "" if limit is not None else " (interlock off)"))
    return rows


def _check_rows(comparison: dict) -> list[str]:
    rows = []
    for name, d in (comparison.get("check_details") or {}).items():
        tol = d.get("tolerance")
        if isinstance(tol, dict):
            parts = []
            if tol.get("relative"):
                parts.append(f"{tol['relative'] * 100:g} %")
            if tol.get("absolute"):
                parts.append(f"{tol['absolute']:g} {tol.get('unit', '')}")
            tol_text = " or ".join(parts) or "—"
        else:
            tol_text = "equal"
        cls = "pass" if d["passed"] else "fail"
        rel = d.get("relative")
        rows.append(
            f"<tr><td>{esc(name)}</td><td class='num'>{esc(_value(d['hil']))}</td><td class='num'>{esc(_value(d['reference']))}</td>"
            f"<td class='num'>{esc(_value(d.get('delta')))}{'' if rel is None else esc(f' ({rel * 100:+.2f} %)')}</td>"
            f"<td>{esc(tol_text)}</td><td><span class='{cls}'>{'pass' if d['passed'] else 'FAIL'}</span></td></tr>"
        )
    return rows


def _ms(seconds) -> str:
    return "—" if seconds is None else f"{seconds * 1e3:.4f}"


def _value(v) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, float)):
        return f"{v:.6g}"
    return str(v)


def verdict_section(run, comparison: Optional[dict], impacts_png: Optional[bytes], number: int) -> list[str]:
    """Section `number` of a HIL run's report, which it leads with: the verdict, each
    check, the loop's measured delays, the restitution per impact, what the run asked of
    the simulated rig, and each impact over its milliseconds."""
    h = run.summary["hil"]
    body = [f"<h2>{number}. HIL verdict</h2>"]
    if comparison is None or "verdict" not in comparison:
        body.append("<p>No comparison with a numerical reference in this run folder (comparison.json).</p>")
    else:
        word = comparison["verdict"]["verdict"]
        cls = {"reproduced": "pass", "distorted": "fail", "stopped": "fail"}[word]
        body.append(f"<p><span class='verdict {cls}'>{esc(word.upper())}</span> {esc(verdict_text(comparison))}</p>")
        body += table(("check", "HIL", "reference", "delta", "tolerance", "pass"), _check_rows(comparison), numeric=(1, 2, 3))
    for line in h.get("warnings") or []:  # What the reference said before the run (reference.load_warnings).
        body.append(f"<p class='fail'>Warned before the run: {esc(line)}</p>")
    status = run.summary.get("status")
    if status in ("interlock", "interrupted", "diverged"):
        body.append(
            f"<p class='fail'>This run was cut short ({esc(status)} at {num(float(run.series['t'][-1]))} s): every figure, "
            "requirement and contact below covers only the part that was simulated, and an impact under way at the end is cut "
            "(its force-penetration loop is not closed).</p>"
        )
    delay = h.get("loop_delay")
    if delay and delay.get("stages"):
        rows = [
            f"<tr><td>{esc(s['stage'])}</td><td class='num'>{esc(_value(s['samples']))}</td>"
            f"<td class='num'>{esc(_ms(s['seconds']))}</td>"
            f"<td class='num'>{esc(_value(s['configured_samples']))}</td></tr>"
            for s in delay["stages"]
        ]
        body.append("<h3>The loop's delays, measured on the first impact</h3>")
        body += table(("stage", "measured [samples]", "measured [ms]", "configured [samples]"), rows, numeric=(1, 2, 3))
    r = h.get("restitution") or {}
    n = max(len(r.get("hil", [])), len(r.get("reference", [])))
    if n:
        rows = [
            f"<tr><td class='num'>{i + 1}</td>" + "".join(
                f"<td class='num'>{esc(_value((r.get(k) or [None] * n)[i] if i < len(r.get(k) or []) else None))}</td>"
                for k in ("hil", "hardware", "reference")
            ) + "</tr>"
            for i in range(n)
        ]
        body.append("<h3>Restitution per impact</h3>")
        body += table(("impact", "spacecraft (simulated)", "hardware (penetration rate)", "numerical reference"), rows, numeric=(0, 1, 2, 3))
    rows = []
    for what, used, available, unit, note in rig_requirements(run):
        margin = "—" if available is None or not used else f"{available / used:.3g}×"
        ok = available is None or used <= available
        rows.append(
            f"<tr><td>{esc(what + note)}</td><td class='num'>{esc(_value(used))}</td><td class='num'>{esc(_value(available))}</td>"
            f"<td>{esc(unit)}</td><td class='num'>{esc(margin)}</td><td><span class='{'pass' if ok else 'fail'}'>{'ok' if ok else 'EXCEEDED'}</span></td></tr>"
        )
    body.append(f"<h3>What the run asked of the simulated rig ({esc(h.get('rig'))})</h3>")
    body += table(("quantity", "used", "available", "unit", "margin", ""), rows, numeric=(1, 2, 4))
    if impacts_png is not None:
        body.append(
            f'<figure id="hil_impacts">{img(impacts_png, "hil_impacts")}'
            "<figcaption><b>Figure V — <code>hil_impacts</code>.</b> Each impact over its few milliseconds (the first "
            f"{MAX_IMPACT_COLUMNS}): top, the true force at the sensor (dashed) and what the simulation receives (solid), "
            "their gap in time the measurement path's lag; middle, the probe tip along the direction it moves most as the "
            "simulation commands it (dashed) and as the hexapod achieves it (solid), their gap the command path's lag; "
            "bottom, the HIL's contact force (solid) and the numerical model's (dashed) at the same times.</figcaption></figure>"
        )
    return body
