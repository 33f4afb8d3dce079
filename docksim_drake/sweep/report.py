"""The report of a sweep database (docs/sweeps.md, "The report"): `report.html`,
`plots/*.png`, `sweep_summary.json` and `worst_docked_case.yaml`.

- capture-envelope plots over pairs of swept parameters (docked or not, coloured by
  the peak contact force, the refined capture boundary drawn on a two-axis grid);
- the capture probability with its 95 % Wilson score interval;
- P50/P95/P99 of the peak contact force per body axis;
- the worst docked case (largest peak |F| on the chaser): its values and a scenario
  file that `docksim numerical --scenario-file` (or the model's own command) runs;
- for a model with a reference (the HIL rig against the numerical model), maps of
  docking-time error, peak-force error, restitution ratio and loop energy.

Everything is computed from the database alone (the base scenario is kept in it).
"""

from __future__ import annotations

import base64
import dataclasses
import json
import math
import os
import tempfile
import time
import typing
from pathlib import Path

import numpy as np

from docksim_drake.report.html_report import esc, new_figure, num, page, plot_style, png
from docksim_drake.core.outputs import write_atomic, write_json, write_text
from docksim_drake.model.scenario import ScenarioError, scenario_file_text
from docksim_drake.sweep.models import BODY_AXES, get_model, model_names, resolve
from docksim_drake.sweep.spec import SweepSpec, boundary_cells, cell_corners, grid_case, grid_shape, lattice_value, spec_from_record
from docksim_drake.sweep.store import StoreError, read_sweep_database

FAILED = ("error", "invalid")
Z95 = 1.959963984540054  # Two-sided 95 % standard normal quantile.
WORST_CASE_NAME = "WorstDockedCase"
_CSS = """
figure { margin: 1.4em 0; } figure img { border: 1px solid #e5e8eb; }
figcaption { font-size: 0.92em; color: #424a53; margin-top: 0.3em; }
"""


@dataclasses.dataclass
class SweepReport:
    html: Path
    summary_json: Path
    plots: list[Path]
    worst_case_file: typing.Optional[Path]
    summary: dict
    wall_time_s: float


# ---------------------------------------------------------------------------
# Statistics and geometry (pure).


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[typing.Optional[float], typing.Optional[float]]:
    """The Wilson score interval of a binomial proportion k/n (None, None for n = 0)."""
    if n <= 0:
        return None, None
    p = k / n
    d = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / d
    half = z * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n)) / d
    return max(0.0, centre - half), min(1.0, centre + half)


def percentiles(values: typing.Sequence[float], qs=(50, 95, 99)) -> dict:
    v = np.asarray([x for x in values if x is not None], dtype=float)
    if not len(v):
        return {f"P{q}": None for q in qs}
    return {f"P{q}": float(np.percentile(v, q)) for q in qs}


def cell_boundary(x0: float, x1: float, y0: float, y1: float, b00: bool, b10: bool, b11: bool, b01: bool) -> list:
    """Marching squares on one cell: the segments [(xa, ya), (xb, yb)] that separate
    its docked corners from the others, through the midpoints of the edges whose ends
    disagree (corner bXY at x_X, y_Y)."""
    xm, ym = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    crossings = []
    for (a, b), point in (((b00, b10), (xm, y0)), ((b10, b11), (x1, ym)), ((b01, b11), (xm, y1)), ((b00, b01), (x0, ym))):
        if a != b:
            crossings.append(point)
    return [[crossings[i], crossings[i + 1]] for i in range(0, len(crossings) - 1, 2)]


def boundary_segments(spec: SweepSpec, docked: typing.Callable[[str], typing.Optional[bool]]) -> list:
    """The capture boundary of a two-axis grid, in the axes' values: marching squares
    on the finest cells whose corners disagree after the spec's refinement rounds."""
    if len(spec.grid) != 2 or spec.distributions:
        return []

    def point_docked(point):
        return docked(grid_case(spec, point[0], point[1], 0).case_id)

    level, cells = boundary_cells(grid_shape(spec), spec.refine, point_docked)
    (_, xs), (_, ys) = spec.grid
    segments = []
    for c in cells:
        x0, x1 = lattice_value(xs, level, c[0]), lattice_value(xs, level, c[0] + 1)
        y0, y1 = lattice_value(ys, level, c[1]), lattice_value(ys, level, c[1] + 1)
        b00, b01, b10, b11 = (point_docked(p) for p in cell_corners(level, c))  # Offsets (0,0), (0,1), (1,0), (1,1).
        segments += cell_boundary(x0, x1, y0, y1, b00, b10, b11, b01)
    return segments


# ---------------------------------------------------------------------------
# Figures.


def _figure(width=6.4, height=4.6):
    fig, axes = new_figure(width, height, margins=(0.95, 1.1, 0.6, 0.4))
    return fig, axes[0]


def _png(fig) -> bytes:
    return png(fig)


def captures(spec: SweepSpec, rows: list[dict]) -> bool:
    """Whether the sweep's runs decide capture by the latches (docs/physics.md §10.3): a
    `capture` section set by the spec, or a case that ended `captured`."""
    return any(path == "capture" or path.startswith("capture.") for path, _ in spec.set) or any(r["status"] == "captured" for r in rows)


def outcome_groups(spec: SweepSpec, rows: list[dict]) -> list[tuple]:
    """The finished cases by outcome, as (label, marker, size, rows): docked or not; with
    the latches, captured, docked but not captured (rebounded before they closed),
    escaped, and the rest (timeout)."""
    if not captures(spec, rows):
        return [("docked", "o", 34, [r for r in rows if r["docked"]]), ("not docked", "X", 44, [r for r in rows if not r["docked"]])]
    return [
        ("captured", "o", 34, [r for r in rows if r["status"] == "captured"]),
        ("docked, not captured", "s", 34, [r for r in rows if r["docked"] and r["status"] != "captured"]),
        ("escaped", "^", 40, [r for r in rows if not r["docked"] and r["status"] == "escaped"]),
        ("not docked", "X", 44, [r for r in rows if not r["docked"] and r["status"] not in ("captured", "escaped")]),
    ]


def fig_envelope(spec: SweepSpec, rows: list[dict], x: str, y: typing.Optional[str], segments: list) -> bytes:
    from matplotlib import colormaps
    from matplotlib.colors import Normalize
    from matplotlib.cm import ScalarMappable

    fig, ax = _figure()
    ok = [r for r in rows if r["status"] not in FAILED]
    bad = [r for r in rows if r["status"] in FAILED]
    force = [r["peak_chaser_norm_N"] / 1e3 for r in ok]
    norm = Normalize(vmin=0.0, vmax=max(force + [1e-3]))
    cmap = colormaps["viridis"]

    def ys(group):
        return [r[y] if y else r["peak_chaser_norm_N"] / 1e3 for r in group]

    docked = [r for r in ok if r["docked"]]
    for label, marker, size, group in outcome_groups(spec, ok):
        if group:
            ax.scatter([r[x] for r in group], ys(group), c=[r["peak_chaser_norm_N"] / 1e3 for r in group], cmap=cmap, norm=norm,
                       marker=marker, s=size, edgecolors="k", linewidths=0.4, label=label, zorder=3)
    if bad and y:
        ax.scatter([r[x] for r in bad], [r[y] for r in bad], marker=".", color="0.6", s=20, label="failed / invalid", zorder=2)
    if segments and y:
        gx = spec.grid[0][0]
        for k, seg in enumerate(segments):
            (xa, ya), (xb, yb) = seg
            if x != gx:
                xa, ya, xb, yb = ya, xa, yb, xb
            ax.plot([xa, xb], [ya, yb], color="tab:red", lw=1.6, zorder=4, label="capture boundary" if k == 0 else None)
    ax.set_xlabel(x)
    ax.set_ylabel(y or "peak contact force on the chaser |F| [kN]")
    if captures(spec, ok):
        captured = sum(1 for r in ok if r["status"] == "captured")
        ax.set_title(f"Capture envelope ({captured} captured, {len(docked) - captured} docked not captured, of {len(ok)})")
    else:
        ax.set_title(f"Capture envelope ({len(docked)} docked of {len(ok)})")
    if not ax.get_legend_handles_labels()[0]:  # No case finished (every one failed or invalid): nothing to explain.
        ax.text(0.5, 0.5, "no finished case", transform=ax.transAxes, ha="center", va="center", color="0.4")
        cb = fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=ax, pad=0.02)
        cb.set_label("peak |F| on the chaser [kN]")
        return _png(fig)
    legend = ax.legend(loc="best", fontsize=8)
    for handle in legend.legend_handles:
        if hasattr(handle, "set_array") and handle.get_label() != "capture boundary":
            handle.set_array(None)  # Neutral markers in the legend: the colour is the force.
            handle.set_facecolor("0.85")
    cb = fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=ax, pad=0.02)
    cb.set_label("peak |F| on the chaser [kN]")
    return _png(fig)


def fig_peak_forces(rows: list[dict]) -> bytes:
    fig, ax = _figure(8.6, 3.6)
    ok = [r for r in rows if r["status"] not in FAILED]
    labels, data = [], []
    for body in ("chaser", "target"):
        for axis in BODY_AXES:
            labels.append(f"{body}\n{axis}")
            data.append([r[f"peak_{body}_{axis}_N"] / 1e3 for r in ok])
    ax.boxplot(data, whis=(1, 99), showfliers=False)
    ax.set_xticks(range(1, len(labels) + 1), labels, fontsize=7.5)
    ax.set_ylabel("peak contact force [kN]")
    ax.set_title("Peak contact force per body axis over the sweep (box: P25–P75, whiskers: P1–P99)")
    return _png(fig)


def fig_heatmap(spec: SweepSpec, values: dict, title: str, unit: str, diverging: bool) -> bytes:
    """A map over the two grid axes; `values` maps (i, j) grid indices to a number."""
    from matplotlib import colormaps

    (xp, xs), (yp, ys) = spec.grid[:2]
    Z = np.full((len(ys), len(xs)), np.nan)
    for (i, j), v in values.items():
        if v is not None:
            Z[j, i] = v
    fig, ax = _figure(5.6, 4.2)
    finite = Z[np.isfinite(Z)]
    if diverging and len(finite):
        m = float(np.abs(finite).max()) or 1.0
        im = ax.imshow(Z, origin="lower", aspect="auto", cmap=colormaps["RdBu_r"], vmin=-m, vmax=m)
    else:
        im = ax.imshow(Z, origin="lower", aspect="auto", cmap=colormaps["viridis"])
    for j in range(len(ys)):
        for i in range(len(xs)):
            if np.isfinite(Z[j, i]):
                ax.text(i, j, f"{Z[j, i]:.3g}", ha="center", va="center", fontsize=7, color="k",
                        bbox=dict(boxstyle="round,pad=0.1", fc="white", ec="none", alpha=0.6))
    label = lambda v: f"{v:g}" if isinstance(v, (int, float)) and not isinstance(v, bool) else str(v)
    ax.set_xticks(range(len(xs)), [label(v) for v in xs])
    ax.set_yticks(range(len(ys)), [label(v) for v in ys])
    ax.set_xlabel(xp)
    ax.set_ylabel(yp)
    ax.grid(False)
    ax.set_title(title)
    fig.colorbar(im, ax=ax, pad=0.02).set_label(unit)
    return _png(fig)


# ---------------------------------------------------------------------------
# Rig fidelity: each case against its reference.


def _first(text: typing.Optional[str]) -> typing.Optional[float]:
    values = json.loads(text) if text else []
    return float(values[0]) if values and values[0] is not None else None


def fidelity_rows(rows: list[dict], references: dict) -> list[dict]:
    """Per case with a reference: docking-time error [ms], peak-force error [%] (|F| on
    the chaser), first-impact restitution ratio e/e_ref, loop energy [J]."""
    out = []
    for r in rows:
        ref = references.get(r["reference_id"])
        if ref is None or r["status"] in FAILED or ref["status"] in FAILED:
            continue
        dt = (r["docking_time_s"] - ref["docking_time_s"]) * 1e3 if r["docking_time_s"] is not None and ref["docking_time_s"] is not None else None
        f_ref = ref["peak_chaser_norm_N"]
        df = 100.0 * (r["peak_chaser_norm_N"] / f_ref - 1.0) if f_ref else None
        e, e_ref = _first(r["restitution"]), _first(ref["restitution"])
        out.append({
            "case_id": r["case_id"],
            "lattice": r["lattice"],
            "docked": bool(r["docked"]),
            "reference_docked": bool(ref["docked"]),
            "docking_time_error_ms": dt,
            "peak_force_error_pct": df,
            "restitution_ratio": e / e_ref if e is not None and e_ref else None,
            "loop_energy_J": r["loop_energy_J"],
        })
    return out


# ---------------------------------------------------------------------------
# The report.


def _worst_case_text(model_name: str, base_name: str, base_text: str, params: dict) -> str:
    """The worst case as a one-scenario file, loaded through its model's loader."""
    entry = get_model(model_name)
    fd, name = tempfile.mkstemp(prefix="docksim-base-", suffix=".yaml")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(base_text)
        scenario = resolve(entry.load)(Path(name), base_name, list(params.items()))
    finally:
        os.unlink(name)
    return scenario_file_text(WORST_CASE_NAME, scenario)


def _fmt(v, digits=4) -> str:
    return num(v, digits)


def summarize_sweep(db: typing.Union[str, Path]) -> tuple[dict, SweepSpec, list[dict], list[dict], dict]:
    """(summary, spec, case rows, reference rows, first sweeps row) of a sweep database."""
    try:  # Read-only and checked row by row before anything is computed.
        sweeps, rows, refs = read_sweep_database(db)
    except StoreError as e:
        raise ScenarioError("DB", str(e)) from None
    first = sweeps[0]
    spec = spec_from_record(first["spec_json"])
    ok = [r for r in rows if r["status"] not in FAILED]
    k = sum(1 for r in ok if r["docked"])
    lo, hi = wilson_interval(k, len(ok))
    docked = [r for r in ok if r["docked"]]
    worst = max(docked, key=lambda r: r["peak_chaser_norm_N"]) if docked else None
    missed = [r for r in ok if not r["docked"]]
    summary = {
        "spec": spec.name,
        "model": spec.model,
        "db": str(Path(db).resolve()),
        "swept": spec.paths,
        "cases": len(rows),
        "references": len(refs),
        "failed": len(rows) - len(ok),
        "statuses": {s: sum(1 for r in rows if r["status"] == s) for s in sorted({r["status"] for r in rows})},
        "capture": {"docked": k, "cases": len(ok), "probability": k / len(ok) if ok else None, "wilson95": [lo, hi]},
        "peak_force_N": {body: {axis: percentiles([r[f"peak_{body}_{axis}_N"] for r in ok]) for axis in BODY_AXES} for body in ("chaser", "target")},
        "worst_docked": None,
        "runs": [{k2: s[k2] for k2 in ("started_utc", "ended_utc", "status", "cases_run", "failures", "executor", "code_version")} for s in sweeps],
        "case_wall_time_s": percentiles([r["wall_time_s"] for r in rows], (50, 95)),
    }
    if captures(spec, ok):  # The latches decide capture (docs/physics.md §10.3).
        n = sum(1 for r in ok if r["status"] == "captured")
        lo_c, hi_c = wilson_interval(n, len(ok))
        summary["latched"] = {"captured": n, "docked_not_captured": k - n, "escaped": sum(1 for r in ok if r["status"] == "escaped"),
                              "cases": len(ok), "probability": n / len(ok) if ok else None, "wilson95": [lo_c, hi_c]}  # fmt: skip
    if worst is not None:
        summary["worst_docked"] = {
            "case_id": worst["case_id"],
            "params": json.loads(worst["params"]),
            "docking_time_s": worst["docking_time_s"],
            "impacts": worst["impacts"],
            "max_penetration_m": worst["max_penetration_m"],
            "peak_force_N": {body: {axis: worst[f"peak_{body}_{axis}_N"] for axis in BODY_AXES} for body in ("chaser", "target")},
            "peak_torque_Nm": {"chaser": worst["peak_torque_chaser_Nm"], "target": worst["peak_torque_target_Nm"]},
        }
    # Where capture fails: the extremes of each swept path among the docked and the missed cases.
    summary["ranges"] = {
        p: {
            "docked": [min(r[p] for r in docked), max(r[p] for r in docked)] if docked and all(isinstance(r[p], (int, float)) for r in docked) else None,
            "not_docked": [min(r[p] for r in missed), max(r[p] for r in missed)] if missed and all(isinstance(r[p], (int, float)) for r in missed) else None,
        }
        for p in spec.paths
    }
    return summary, spec, rows, refs, first


def make_sweep_report(db: typing.Union[str, Path], out_dir: typing.Union[str, Path, None] = None) -> SweepReport:
    """Writes report.html, plots/*.png, sweep_summary.json and worst_docked_case.yaml
    into `out_dir` (default: the database's folder).  Raises ScenarioError for a file
    that is not a sweep database."""
    t0 = time.perf_counter()
    db = Path(db)
    summary, spec, rows, refs, first = summarize_sweep(db)
    out = Path(out_dir) if out_dir is not None else db.resolve().parent
    (out / "plots").mkdir(parents=True, exist_ok=True)
    flags = {r["case_id"]: bool(r["docked"]) if r["status"] not in FAILED else None for r in rows}
    segments = boundary_segments(spec, flags.get) if spec.grid else []
    with plot_style():
        figures = _figures(spec, rows, refs, segments)
    fidelity = fidelity_rows(rows, {r["case_id"]: r for r in refs}) if refs else []
    summary["fidelity"] = fidelity
    worst_file = None
    if summary["worst_docked"] is not None and spec.model in model_names():
        try:
            text = _worst_case_text(spec.model, spec.base_name, first["base_scenario"], summary["worst_docked"]["params"])
            worst_file = out / "worst_docked_case.yaml"
            write_text(worst_file, text)
        except ScenarioError as e:
            summary["worst_docked"]["scenario_error"] = str(e)
    plots = []
    for name, data, _ in figures:
        path = out / "plots" / f"{name}.png"
        write_atomic(path, data)
        plots.append(path)
    write_json(out / "sweep_summary.json", summary)
    html_path = out / "report.html"
    write_text(html_path, _render(summary, spec, rows, figures, worst_file))
    return SweepReport(html_path, out / "sweep_summary.json", plots, worst_file, summary, time.perf_counter() - t0)


def _figures(spec: SweepSpec, rows: list[dict], refs: list[dict], segments: list) -> list[tuple[str, bytes, str]]:
    figures: list[tuple[str, bytes, str]] = []
    for i, (x, y) in enumerate(spec.envelope_axes):
        on_grid = y is not None and {x, y} == {p for p, _ in spec.grid} and len(spec.grid) == 2
        caption = (f"Cases over {x} and {y}: circles docked, crosses not, colour the peak contact force on the chaser."
                   if y else f"Peak contact force on the chaser against {x}; circles docked, crosses not.")
        if on_grid and segments:
            caption += f" Red: the capture boundary through the finest cells whose corners disagree after {spec.refine} refinement round(s)."
        elif y and len(spec.paths) > 2:
            caption += " The other swept parameters vary too: points overlap."
        figures.append((f"envelope_{i + 1}", fig_envelope(spec, rows, x, y, segments if on_grid else []), caption))
    if any(r["status"] not in FAILED for r in rows):
        figures.append(("peak_forces", fig_peak_forces(rows), "Distribution of the peak contact force per body axis (body axes; axial = |x|, shear = √(y²+z²))."))
    if refs and len(spec.grid) >= 2 and not spec.distributions:
        fidelity = fidelity_rows(rows, {r["case_id"]: r for r in refs})
        for key, title, unit, div in (
            ("docking_time_error_ms", "Docking-time error against the reference", "ms", True),
            ("peak_force_error_pct", "Peak-force error (|F| on the chaser)", "%", True),
            ("restitution_ratio", "Restitution ratio e/e_ref, first impact", "-", False),
            ("loop_energy_J", "Energy injected by the loop", "J", True),
        ):
            values = {tuple(json.loads(f["lattice"])[1][:2]): f[key] for f in fidelity if f["lattice"]}
            figures.append((f"fidelity_{key}", fig_heatmap(spec, values, title, unit, div), f"{title} [{unit}] over the grid."))
    return figures


def _render(summary, spec, rows, figures, worst_file) -> str:
    cap = summary["capture"]
    lo, hi = cap["wilson95"]
    model = get_model(spec.model) if spec.model in model_names() else None
    parts = [
        f"<h1>Sweep: {esc(spec.name)}</h1>",
        f"<p class='meta'>Database <code>{esc(summary['db'])}</code> · model <b>{esc(spec.model)}</b> · base scenario "
        f"<b>{esc(spec.base_name)}</b> · swept: {esc(', '.join(spec.paths))}</p>",
    ]
    if spec.description:
        parts.append(f"<p>{esc(spec.description)}</p>")
    parts.append("<h2>1. Capture</h2><table>")
    prob = "—" if cap["probability"] is None else f"{100 * cap['probability']:.1f} % (95 % Wilson interval {100 * lo:.1f}–{100 * hi:.1f} %)"
    kind = "of the Monte Carlo draws" if spec.distributions else "of the grid's cases (a fraction of the grid, not a probability of the approach)"
    rows_html = [
        ("cases", f"{summary['cases']} ({summary['failed']} failed or invalid; statuses: "
                  + ", ".join(f"{k} {v}" for k, v in summary["statuses"].items()) + ")"),
        ("docked", f"{cap['docked']} of {cap['cases']}: {prob}, {kind}"),
    ]
    if "latched" in summary:
        c = summary["latched"]
        share = "—" if c["probability"] is None else f"{100 * c['probability']:.1f} % (95 % Wilson interval {100 * c['wilson95'][0]:.1f}–{100 * c['wilson95'][1]:.1f} %)"
        rows_html.append(("captured (latches closed)", f"{c['captured']} of {c['cases']}: {share}; docked but not captured "
                                                        f"(rebounded before the latches closed) {c['docked_not_captured']}, escaped {c['escaped']}"))  # fmt: skip
    for k, v in rows_html:
        parts.append(f"<tr><th>{esc(k)}</th><td>{esc(v)}</td></tr>")
    parts.append("</table>")
    parts.append("<table><tr><th>swept path</th><th>range of the docked cases</th><th>range of the cases not docked</th></tr>")
    for p, r in summary["ranges"].items():
        fmt = lambda a: "—" if a is None else f"{a[0]:.4g} … {a[1]:.4g}"
        parts.append(f"<tr><td><code>{esc(p)}</code></td><td class='num'>{fmt(r['docked'])}</td><td class='num'>{fmt(r['not_docked'])}</td></tr>")
    parts.append("</table>")
    parts.append("<h2>2. Peak contact forces</h2><p>Over every case with a result (body axes).</p>")
    parts.append("<table><tr><th>body</th><th>axis</th><th>P50 [N]</th><th>P95 [N]</th><th>P99 [N]</th></tr>")
    for body, axes in summary["peak_force_N"].items():
        for axis, q in axes.items():
            parts.append(f"<tr><td>{body}</td><td>{axis}</td>" + "".join(f"<td class='num'>{_fmt(q[k])}</td>" for k in ("P50", "P95", "P99")) + "</tr>")
    parts.append("</table>")
    parts.append("<h2>3. The worst docked case</h2>")
    w = summary["worst_docked"]
    if w is None:
        parts.append("<p>No case docked.</p>")
    else:
        parts.append("<table>")
        for p, v in w["params"].items():
            shown = f"{v:.6g}" if isinstance(v, float) else v  # Exact values: worst_docked_case.yaml.
            parts.append(f"<tr><th><code>{esc(p)}</code></th><td class='num'>{esc(shown)}</td></tr>")
        parts.append(f"<tr><th>docking time</th><td class='num'>{_fmt(w['docking_time_s'])} s</td></tr>")
        parts.append(f"<tr><th>impacts</th><td class='num'>{w['impacts']}</td></tr>")
        parts.append(f"<tr><th>max penetration</th><td class='num'>{_fmt(w['max_penetration_m'] * 1e3)} mm</td></tr>")
        for body in ("chaser", "target"):
            pf = w["peak_force_N"][body]
            parts.append(f"<tr><th>peak force on the {body}, axial / shear / |F|</th><td class='num'>"
                         f"{_fmt(pf['axial'])} / {_fmt(pf['shear'])} / {_fmt(pf['norm'])} N</td></tr>")
        parts.append(f"<tr><th>peak torque, chaser / target</th><td class='num'>{_fmt(w['peak_torque_Nm']['chaser'])} / {_fmt(w['peak_torque_Nm']['target'])} N m</td></tr>")
        parts.append("</table>")
        if worst_file is not None and model is not None:
            parts.append(f"<p>Its scenario: <code>{esc(worst_file.name)}</code>; run it with "
                         f"<code>docksim {esc(model.command)} --scenario-file {esc(worst_file.name)} --scenario {WORST_CASE_NAME}</code>.</p>")
    n = 4
    if summary["fidelity"]:
        parts.append(f"<h2>{n}. Rig fidelity against the reference</h2><table><tr><th>case</th><th>docked (reference)</th>"
                     "<th>docking-time error [ms]</th><th>peak-force error [%]</th><th>restitution ratio</th><th>loop energy [J]</th></tr>")
        params = {r["case_id"]: json.loads(r["params"]) for r in rows}
        for f in summary["fidelity"]:
            label = ", ".join(f"{k.split('.')[-1]}={v:g}" if isinstance(v, (int, float)) else f"{k}={v}" for k, v in params[f["case_id"]].items())
            parts.append(f"<tr><td>{esc(label)}</td><td>{f['docked']} ({f['reference_docked']})</td>"
                         + "".join(f"<td class='num'>{_fmt(f[k])}</td>" for k in ("docking_time_error_ms", "peak_force_error_pct", "restitution_ratio", "loop_energy_J"))
                         + "</tr>")
        parts.append("</table>")
        n += 1
    failed = [r for r in rows if r["status"] in FAILED]
    if failed:
        parts.append(f"<h2>{n}. Failed and invalid cases</h2><table><tr><th>case</th><th>values</th><th>status</th><th>error</th></tr>")
        for r in failed[:50]:
            parts.append(f"<tr><td><code>{esc(r['case_id'])}</code></td><td>{esc(r['params'])}</td><td>{esc(r['status'])}</td><td>{esc(r['error'])}</td></tr>")
        parts.append("</table>" + (f"<p>… and {len(failed) - 50} more (in the database).</p>" if len(failed) > 50 else ""))
        n += 1
    parts.append(f"<h2>{n}. Figures</h2>")
    for i, (name, image, caption) in enumerate(figures, start=1):
        b64 = base64.b64encode(image).decode("ascii")
        parts.append(f'<figure id="{name}"><img alt="{name}" src="data:image/png;base64,{b64}">'
                     f"<figcaption><b>Figure {i} — <code>{name}</code>.</b> {esc(caption)}</figcaption></figure>")
    parts.append(f"<h2>{n + 1}. Runs of this sweep</h2><table><tr><th>started</th><th>ended</th><th>status</th><th>cases run</th><th>failed</th><th>executor</th><th>code</th></tr>")
    for s in summary["runs"]:
        parts.append("<tr>" + "".join(f"<td>{esc(s[k])}</td>" for k in ("started_utc", "ended_utc", "status", "cases_run", "failures", "executor", "code_version")) + "</tr>")
    parts.append("</table>")
    return page(f"docksim sweep — {spec.name}", parts, _CSS)


def report_table(summary: dict) -> str:
    """A few lines for the terminal."""
    cap = summary["capture"]
    lo, hi = cap["wilson95"]
    lines = [f"  cases                 {summary['cases']} ({summary['failed']} failed or invalid)"]
    if cap["probability"] is not None:
        lines.append(f"  docked                {cap['docked']}/{cap['cases']} = {100 * cap['probability']:.1f} % (95 % Wilson {100 * lo:.1f}–{100 * hi:.1f} %)")
    c = summary.get("latched")
    if c is not None and c["probability"] is not None:
        lines.append(f"  captured              {c['captured']}/{c['cases']} = {100 * c['probability']:.1f} % ({c['docked_not_captured']} docked, not captured; {c['escaped']} escaped)")
    q = summary["peak_force_N"]["chaser"]["norm"]
    if q["P50"] is not None:
        lines.append(f"  chaser peak |F|       P50 {q['P50']:.0f} N, P95 {q['P95']:.0f} N, P99 {q['P99']:.0f} N")
    w = summary["worst_docked"]
    if w is not None:
        values = ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in w["params"].items())
        pf = w["peak_force_N"]["chaser"]
        lines.append(f"  worst docked case     {values}: |F| {pf['norm']:.0f} N (axial {pf['axial']:.0f} N, shear {pf['shear']:.0f} N)")
    return "\n".join(lines)
