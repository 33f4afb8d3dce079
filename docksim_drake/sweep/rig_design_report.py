"""The results of `docksim rig-design` (docs/rig_design.md, "Outputs"): from the rigs
of the database, per compensation mode, the least demanding passing rigs (the fidelity
boundary), the one recommended, the dynamic requirements they imply with the case that
drives each, every passing rig's margins; written as rig_requirements.json, report.html
(boundary maps, the recommended rigs, the requirements beside thesis Table 5.1) and
plots/boundary_<mode>_<k>.png.
"""

from __future__ import annotations

import json
import time
import typing
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from docksim_drake.report.html_report import esc, img, new_figure, num, page, plot_style, png, sig, table
from docksim_drake.core.outputs import write_atomic, write_json, write_text
from docksim_drake.sweep.rig_design import Outcomes, RigDesignSpec, RigStore, dimension_value, rig_cost, rig_id, rig_params, stored_outcomes
from docksim_drake.sweep.store import utc_now

# What each searched rig field means as a requirement, for the tables.
LABELS = {
    "rig.hexapod.servo.natural_frequency_hz": ("minimum leg bandwidth (servo natural frequency)", "Hz"),
    "rig.hexapod.servo.damping_ratio": ("leg servo damping ratio", "-"),
    "rig.latency.command_samples": ("maximum command latency", "loop samples"),
    "rig.latency.measurement_samples": ("maximum measurement latency", "loop samples"),
    "rig.sensor.sample_rate_hz": ("minimum sensor sample rate", "Hz"),
    "rig.sensor.cutoff_hz": ("minimum sensor anti-alias cutoff", "Hz"),
    "rig.rate_hz": ("minimum loop rate", "Hz"),
    "rig.hexapod.acceleration_limit": ("minimum leg acceleration limit", "m/s²"),
    "rig.hexapod.velocity_limit": ("minimum leg speed limit", "m/s"),
    "rig.hexapod.stroke": ("minimum leg stroke", "m"),
    "rig.hexapod.encoder_resolution": ("maximum leg encoder step", "m"),
}
MARGINS = (
    ("leg_stroke_m", "leg stroke", "m"),
    ("leg_speed_m_s", "leg speed", "m/s"),
    ("leg_acceleration_m_s2", "leg acceleration", "m/s²"),
    ("sensor_force_N", "sensor force range", "N"),
    ("sensor_torque_Nm", "sensor torque range", "N m"),
    ("interlock_vs_reference_peak_N", "contact-force interlock vs the reference's peak", "N"),
)


@dataclass
class RigDesignReport:
    html: Path
    json: Path
    plots: list
    requirements: dict
    wall_time_s: float


def _label(path: str) -> tuple[str, str]:
    return LABELS.get(path, (path, ""))


def _cheapness(spec: RigDesignSpec, point) -> float:
    """How cheap a rig is: the mean of its lattice indices over the steps (0 the most
    demanding corner, 1 the cheapest)."""
    return float(np.mean([k / n for k, n in zip(point, spec.steps)]))


def compare_values(spec: RigDesignSpec) -> dict:
    """The searched dimensions' values of the spec's comparison rigs (e.g. DefaultThesis)."""
    from docksim_drake.model.hil_scenario import load_hil_scenario
    from docksim_drake.sweep.spec import _path_parts

    out = {}
    for label, file, name in spec.compare:
        s = load_hil_scenario(file, name)
        values = {}
        for d in spec.dimensions:
            obj = s
            for part in _path_parts(d.path):
                obj = obj[int(part)] if part.isdigit() else getattr(obj, part)
            values[d.path] = obj
        out[label] = {"values": values, "compensation": s.rig.compensation, "hexapod_ideal": s.rig.hexapod.ideal,
                      "sensor_ideal": s.rig.sensor.ideal}
    return out


def table_5_1(spec: RigDesignSpec) -> typing.Optional[dict]:
    if spec.table is None:
        return None
    import dataclasses

    from docksim_drake.report.requirements import load_rig

    return dataclasses.asdict(load_rig(spec.table))


def _limits(spec: RigDesignSpec, mode, point, by_id: dict, outcomes: Outcomes) -> dict:
    """For each dimension, the rig one step cheaper along it: its value, outcome and,
    if it was run, the case that failed and why (what drives this requirement)."""
    out = {}
    for i, d in enumerate(spec.dimensions):
        nxt = list(point)
        nxt[i] += 1
        if nxt[i] > spec.steps[i]:
            out[d.path] = {"value": None, "outcome": "end of the range"}
            continue
        row = by_id.get(rig_id(rig_params(spec, mode, tuple(nxt))))
        value = dimension_value(spec, i, nxt[i])
        inferred = False
        if row is None:
            o = outcomes.outcome(tuple(nxt))
            out[d.path] = {"value": value, "outcome": {True: "passes (inferred)", False: "fails (inferred)", None: "unknown"}[o]}
            if o is not False:
                continue
            # The failing rig run that implies it (as demanding or more in every
            # dimension), the nearest: its failing case drives this requirement too.
            below = [f for f, v in outcomes.evaluated.items() if not v and all(a <= b for a, b in zip(f, nxt))]
            f = max(below, key=lambda q: sum(q))
            row = by_id.get(rig_id(rig_params(spec, mode, f)))
            if row is None:
                continue
            inferred = True
        entry = {"value": value, "outcome": "passes" if row["passed"] else "fails"}
        if inferred:
            entry["outcome"] = "fails (inferred)"
            entry["inferred_from"] = {p: row[p] for p in spec.paths}
        if not row["passed"]:
            cases = json.loads(row["cases"]) if row["cases"] else []
            bad = next((c for c in cases if c.get("verdict") not in ("reproduced", "skipped")), None)
            if bad is not None:
                entry["case"] = bad["case"]
                entry["verdict"] = bad["verdict"]
                entry["failed"] = bad.get("failed")
                entry["interlock"] = (bad.get("interlock") or {}).get("reason")
            else:
                entry["verdict"] = row["status"]
                entry["error"] = row["error"]
        out[d.path] = entry
    return out


def _rig_entry(spec, mode, point, row, by_id, outcomes, budget) -> dict:
    margins = json.loads(row["margins"]) if row["margins"] else {}
    delay = _hardware_delay(row)
    margins["hardware_loop_delay_s"] = {"used": delay, "available": budget,
                                        "margin": None if delay is None or not budget else 1.0 - delay / budget}
    return {
        "rig_id": row["rig_id"],
        "point": list(point),
        "values": {d.path: row[d.path] for d in spec.dimensions},
        "cheapness": _cheapness(spec, point),
        "worst_relative_error": row["worst_relative_error"],
        "loop_energy_J": row["loop_energy_J"],
        "loop_delay_s": row["loop_delay_s"],
        "hardware_loop_delay_s": delay,
        "verdicts": json.loads(row["verdicts"]),
        "margins": margins,
        "one_step_cheaper": _limits(spec, mode, point, by_id, outcomes),
    }


def _hardware_delay(row: dict) -> typing.Optional[float]:
    """The rig's hardware loop delay [s] (hil_scenario.loop_delay's total over its cases:
    latencies, servo lag, the sensor's filter and hold), what a datasheet states; the
    delay measured in the loop (`loop_delay_s`) is what remains of it after a
    compensation's lead."""
    cases = json.loads(row["cases"]) if row["cases"] else []
    values = [c["configured_loop_delay_s"] for c in cases if c.get("configured_loop_delay_s") is not None]
    return max(values) if values else None


def mode_results(spec: RigDesignSpec, rows: list[dict]) -> dict:
    outcomes = stored_outcomes(spec, rows)
    by_id = {r["rig_id"]: r for r in rows}
    out = {}
    for m in spec.modes:
        o = outcomes[m.name]
        mine = [r for r in rows if r["mode"] == m.name]
        passing = [r for r in mine if r["passed"]]
        delays = [(_hardware_delay(r), r) for r in passing if _hardware_delay(r) is not None]
        budget = max(delays, key=lambda x: x[0]) if delays else None
        boundary = o.least_demanding()
        entries = [_rig_entry(spec, m, p, by_id[rig_id(rig_params(spec, m, p))], by_id, o, budget[0] if budget else None) for p in boundary]
        if spec.cost:  # The least costly; among equal costs the cheapest on the lattice.
            for e in entries:
                e["cost"] = rig_cost(spec.cost, e["values"])
            entries.sort(key=lambda e: (e["cost"], -e["cheapness"]))
        else:
            entries.sort(key=lambda e: -e["cheapness"])
        recommended = entries[0] if entries else None
        result = {
            "gains": dict(m.set),
            "evaluated": len(mine),
            "passed": len(passing),
            # Pairs (failing rig, a passing rig at least as cheap in every dimension): where
            # passing is not monotone in the demand order, and the inference may be wrong.
            "monotonicity_violations": [[dict(zip(spec.paths, (dimension_value(spec, i, k) for i, k in enumerate(f)))),
                                         dict(zip(spec.paths, (dimension_value(spec, i, k) for i, k in enumerate(g))))]
                                        for f, g in o.violations()],
            "least_demanding": entries,
            "recommended": recommended,
            "requirements": _requirements(spec, recommended, entries, budget) if recommended else None,
            "passing_rigs": [
                {"rig_id": r["rig_id"], "values": {d.path: r[d.path] for d in spec.dimensions}, "margins": json.loads(r["margins"]),
                 "loop_delay_s": r["loop_delay_s"], "hardware_loop_delay_s": _hardware_delay(r),
                 "loop_delay_margin_s": None if budget is None or _hardware_delay(r) is None else budget[0] - _hardware_delay(r)}
                for r in passing
            ],
        }
        if not passing:
            corner = by_id.get(rig_id(rig_params(spec, m, (0,) * len(spec.dimensions))))
            result["note"] = "no rig in the searched range reproduces every case" + (
                f" (the most demanding corner: {corner['message'] or corner['status']})" if corner else "")
        out[m.name] = result
    return out


def _requirements(spec, recommended: dict, entries: list, budget) -> dict:
    """The dynamic requirements of the recommended rig: each searched dimension at its
    value (driven by the case that fails one step cheaper), the loop-delay budget (the
    largest measured loop delay of a passing rig of this mode), and the stroke, speed,
    acceleration and sensor ranges the recommended rig used (driven by the case that
    used the most)."""
    out = {}
    for d in spec.dimensions:
        label, unit = _label(d.path)
        lim = recommended["one_step_cheaper"][d.path]
        cheapest = (min if d.cheap == "low" else max)(e["values"][d.path] for e in entries)
        out[d.path] = {"label": label, "value": recommended["values"][d.path], "unit": unit if unit else "",
                       "least_over_the_boundary": cheapest,
                       "driving_case": lim.get("case"), "one_step_cheaper": lim}
    if budget is not None:
        row = budget[1]
        out["loop_delay_s"] = {"label": "maximum total hardware loop delay (the largest of a passing rig)", "value": budget[0], "unit": "s",
                               "driving_case": None, "measured_in_the_loop_s": row["loop_delay_s"], "rig_id": row["rig_id"],
                               "values": {d.path: row[d.path] for d in spec.dimensions}}
    for key, label, unit in MARGINS:
        m = recommended["margins"].get(key)
        if m is None:
            continue
        out[key] = {"label": label + " needed", "value": m["used"], "unit": unit, "recommended_rig_has": m["available"],
                    "margin": m["margin"], "driving_case": m.get("case")}
    return out


def summarize_rig_design(spec: RigDesignSpec, db) -> dict:
    store = RigStore(db, spec.paths)
    try:
        rows, sweeps = store.rows(), store.sweeps()
    finally:
        store.close()
    modes = mode_results(spec, rows)
    return {
        "spec": spec.name,
        "description": spec.description,
        "cost": spec.cost or None,  # The expression the recommended rig is the least of (None: cheapness).
        "generated_utc": utc_now(),
        "db": str(db),
        "cases": [{"label": c.label, "file": str(c.file), "name": c.name, "set": dict(c.set), "tolerances": c.tolerances} for c in spec.cases],
        "dimensions": [{"path": d.path, "min": d.min, "max": d.max, "cheap": d.cheap, "step": spec.step_size(i)}
                       for i, d in enumerate(spec.dimensions)],
        "rigs_evaluated": len(rows),
        "dense_grid_size": int(np.prod([n + 1 for n in spec.steps])) * len(spec.modes),
        "wall_time_s": sum(float(r["wall_time_s"] or 0.0) for r in rows),
        "invocations": [{k: s[k] for k in ("started_utc", "ended_utc", "status", "cases_run", "executor", "code_version")} for s in sweeps],
        "modes": modes,
        "compare": compare_values(spec),
        "table_5_1": table_5_1(spec),
    }


# ---------------------------------------------------------------------------
# Figures.


def fig_boundary(spec: RigDesignSpec, mode: str, outcomes: Outcomes, a: int, b: int, center: tuple, boundary: list, marks: dict) -> bytes:
    """The pass/fail map of dimensions a × b through `center` (the others at its
    indices): every lattice cell coloured by its outcome (run or inferred), the rigs run
    on this slice marked, the least demanding rigs starred, the comparison rigs marked."""
    from matplotlib.colors import ListedColormap

    fig, axes = new_figure(7.4, 4.9, margins=(0.95, 2.3, 0.6, 0.7))
    ax = axes[0]
    da, db = spec.dimensions[a], spec.dimensions[b]
    na, nb = spec.steps[a], spec.steps[b]
    xs = [dimension_value(spec, a, k) for k in range(na + 1)]
    ys = [dimension_value(spec, b, k) for k in range(nb + 1)]
    grid = np.full((nb + 1, na + 1), np.nan)
    for i in range(na + 1):
        for j in range(nb + 1):
            p = list(center)
            p[a], p[b] = i, j
            o = outcomes.outcome(tuple(p))
            grid[j, i] = np.nan if o is None else float(o)
    def edges(v):
        v = np.asarray(v, dtype=float)
        if len(v) == 1:
            return np.array([v[0] - 0.5, v[0] + 0.5])
        mid = 0.5 * (v[1:] + v[:-1])
        return np.concatenate(([2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]))
    ex, ey = edges(xs), edges(ys)
    ax.pcolormesh(np.sort(ex), np.sort(ey), grid[np.argsort(ys)][:, np.argsort(xs)], cmap=ListedColormap(["#f4b6b6", "#b8e0b8"]),
                  vmin=0, vmax=1, shading="flat", alpha=0.8)
    run_pass, run_fail = [], []
    for p, v in outcomes.evaluated.items():
        if all(p[k] == center[k] for k in range(len(p)) if k not in (a, b)):
            (run_pass if v else run_fail).append((xs[p[a]], ys[p[b]]))
    if run_pass:
        ax.plot(*zip(*run_pass), "o", color="tab:green", ms=6, label="run: passes")
    if run_fail:
        ax.plot(*zip(*run_fail), "x", color="tab:red", ms=7, mew=2, label="run: fails a case")
    on = [(xs[p[a]], ys[p[b]]) for p in boundary if all(p[k] == center[k] for k in range(len(p)) if k not in (a, b))]
    if on:
        ax.plot(*zip(*on), "*", color="gold", mec="k", ms=14, label="least demanding")
    for k, (label, values) in enumerate(marks.items()):
        x, y = values.get(da.path), values.get(db.path)
        if x is None or y is None:
            continue
        ax.plot([x], [y], "D", color=("tab:blue", "tab:purple", "tab:orange")[k % 3], ms=8, mec="k", label=label)
    ax.set_xlabel(f"{da.path} (cheaper: {da.cheap})")
    ax.set_ylabel(f"{db.path} (cheaper: {db.cheap})")
    others = [f"{d.path.split('.')[-1]}={sig(dimension_value(spec, k, center[k]), 4)}" for k, d in enumerate(spec.dimensions) if k not in (a, b)]
    ax.set_title(f"{mode}: pass (green) / fail (red), run or inferred" + (f"\n{', '.join(others)}" if others else ""), fontsize=9)
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7, borderaxespad=0.0)
    ax.grid(True, alpha=0.3)
    return png(fig)


# ---------------------------------------------------------------------------
# The report.


def _fmt(v, unit: str = "") -> str:
    if v is None:
        return "—"
    if isinstance(v, str):
        return esc(v)
    return f"{num(v)}{(' ' + esc(unit)) if unit and unit != '-' else ''}"


def _table_51_beside(key: str, t: typing.Optional[dict]) -> str:
    if t is None:
        return "—"
    if key == "interlock_vs_reference_peak_N" or key == "sensor_force_N":
        return f"{num(t.get('contact_force'))} N (contact force)" if t.get("contact_force") else "—"
    if key == "rig.rate_hz":
        return f"{num(t.get('loop_rate'))} Hz" if t.get("loop_rate") else "—"
    if key == "leg_speed_m_s":
        return f"{num(t.get('speed'))} m/s (TCP speed)" if t.get("speed") else "—"
    if key == "leg_acceleration_m_s2":
        return f"{num(t.get('acceleration'))} m/s² (TCP)" if t.get("acceleration") else "not in Table 5.1"
    if key == "leg_stroke_m":
        w = t.get("work_envelope")
        return f"{', '.join(num(x * 1000) for x in w)} mm TCP travel" if w else "—"
    return "not in Table 5.1"


def render_html(summary: dict, spec: RigDesignSpec, figures: list) -> str:
    parts = [f"<h1>Rig design: {esc(spec.name)}</h1>",
             f"<p class='meta'>Database <code>{esc(summary['db'])}</code> · {summary['rigs_evaluated']} rigs run "
             f"(a dense grid of the same lattice: {summary['dense_grid_size']}) · {num(summary['wall_time_s'])} s of worker time</p>"]
    if spec.description:
        parts.append(f"<p>{esc(spec.description)}</p>")
    parts.append("<h2>1. Cases</h2>")
    parts += table(("case", "scenario", "overrides", "tolerances"),
                   [f"<tr><td>{esc(c['label'])}</td><td>{esc(Path(c['file']).name)}: {esc(c['name'])}</td><td>{esc(c['set'] or '—')}</td>"
                    f"<td>{esc(c['tolerances'] or 'the HIL comparison’s')}</td></tr>" for c in summary["cases"]])
    parts.append("<h2>2. Recommended rigs</h2><p>Per compensation mode, the least demanding rig that reproduces every case "
                 "(of the boundary's rigs, the cheapest on average over the dimensions), beside the comparison rigs.</p>")
    header = ["mode", *(d.path for d in spec.dimensions), "worst rel. error", "hardware loop delay [ms]", "limited by (one step cheaper fails)"]
    rows = []
    for mode, m in summary["modes"].items():
        r = m["recommended"]
        if r is None:
            rows.append(f"<tr><td>{esc(mode)}</td><td colspan='{len(header) - 1}'>{esc(m.get('note', 'no passing rig'))}</td></tr>")
            continue
        lim = "; ".join(f"{esc(p.split('.')[-1])}: {esc(v.get('case', v['outcome']))}" + (f" {esc(v.get('verdict'))}" if v.get("verdict") else "")
                        for p, v in r["one_step_cheaper"].items())
        rows.append(f"<tr><td>{esc(mode)}</td>" + "".join(f"<td class='num'>{num(r['values'][d.path])}</td>" for d in spec.dimensions)
                    + f"<td class='num'>{num(r['worst_relative_error'])}</td><td class='num'>{num(None if r['hardware_loop_delay_s'] is None else r['hardware_loop_delay_s'] * 1e3)}</td>"
                    f"<td>{lim}</td></tr>")
    for label, c in summary["compare"].items():
        rows.append(f"<tr><td><i>{esc(label)}</i> ({esc(c['compensation'])})</td>" + "".join(f"<td class='num'>{num(c['values'][d.path])}</td>" for d in spec.dimensions)
                    + "<td colspan='3'>comparison rig</td></tr>")
    parts += table(header, rows)
    parts.append("<h2>3. Requirements beside thesis Table 5.1</h2>")
    t = summary["table_5_1"]
    for mode, m in summary["modes"].items():
        if not m["requirements"]:
            continue
        parts.append(f"<h3>{esc(mode)}</h3>")
        rows = [f"<tr><td>{esc(q['label'])}</td><td class='num'>{_fmt(q['value'], q['unit'])}</td><td>{esc(q.get('driving_case') or '—')}</td>"
                f"<td>{_fmt(q.get('recommended_rig_has'), q['unit'])}</td><td>{_table_51_beside(k, t)}</td></tr>"
                for k, q in m["requirements"].items()]
        parts += table(("requirement", "value", "driving case", "the recommended rig has", "thesis Table 5.1"), rows)
    parts.append("<h2>4. Boundary maps</h2>")
    for name, data, caption in figures:
        parts.append(f"<figure>{img(data, name)}<figcaption class='small'>{esc(caption)}</figcaption></figure>")
    parts.append("<h2>5. The least demanding rigs and their margins</h2>")
    for mode, m in summary["modes"].items():
        parts.append(f"<h3>{esc(mode)}: {m['passed']} of {m['evaluated']} rigs run pass</h3>")
        if m["monotonicity_violations"]:
            parts.append(f"<p><b>Not monotone</b>: {len(m['monotonicity_violations'])} failing rigs have a cheaper rig that passes "
                         f"(e.g. {esc(m['monotonicity_violations'][0][0])} fails, {esc(m['monotonicity_violations'][0][1])} passes); "
                         "where the map infers an outcome near them it may be wrong.</p>")
        rows = []
        for e in m["least_demanding"]:
            margins = "; ".join(f"{esc(k)} {num(v['used'])}/{num(v['available'])}" + (f" ({100 * v['margin']:.0f} %)" if v.get("margin") is not None else "")
                                for k, v in e["margins"].items())
            cost = f"<td class='num'>{num(e['cost'])}</td>" if spec.cost else ""
            rows.append("<tr>" + "".join(f"<td class='num'>{num(e['values'][d.path])}</td>" for d in spec.dimensions) + cost
                        + f"<td class='num'>{num(e['worst_relative_error'])}</td><td class='small'>{margins}</td></tr>")
        if spec.cost:
            parts.append(f"<p>Ordered by the spec's cost, {esc(spec.cost)}: the first is recommended.</p>")
        parts += table([*(d.path for d in spec.dimensions), *(["cost"] if spec.cost else []), "worst rel. error",
                        "margins: used/available (margin)"], rows)
    parts.append("<h2>6. Invocations</h2>")
    parts += table(("started", "ended", "status", "rigs run", "executor", "code"),
                   [f"<tr><td>{esc(s['started_utc'])}</td><td>{esc(s['ended_utc'])}</td><td>{esc(s['status'])}</td><td class='num'>{s['cases_run']}</td>"
                    f"<td>{esc(s['executor'])}</td><td class='small'>{esc(s['code_version'])}</td></tr>" for s in summary["invocations"]])
    return page(f"Rig design: {spec.name}", parts)


def make_rig_design_report(spec: RigDesignSpec, db, out_dir) -> RigDesignReport:
    """Writes rig_requirements.json, report.html and plots/ into `out_dir`."""
    t0 = time.perf_counter()
    out = Path(out_dir)
    (out / "plots").mkdir(parents=True, exist_ok=True)
    summary = summarize_rig_design(spec, db)
    store = RigStore(db, spec.paths)
    try:
        outcomes = stored_outcomes(spec, store.rows())
    finally:
        store.close()
    index = {d.path: i for i, d in enumerate(spec.dimensions)}
    figures = []
    with plot_style():
        for mode, m in summary["modes"].items():
            center = tuple(m["recommended"]["point"]) if m["recommended"] else (0,) * len(spec.dimensions)
            boundary = [tuple(e["point"]) for e in m["least_demanding"]]
            marks = {label: c["values"] for label, c in summary["compare"].items()}
            for k, (pa, pb) in enumerate(spec.axes):
                data = fig_boundary(spec, mode, outcomes[mode], index[pa], index[pb], center, boundary, marks)
                name = f"boundary_{mode}_{k}"
                figures.append((name, data, f"{mode}: {pa} × {pb}, the other dimensions at the recommended rig's values; "
                                            "green passes, red fails (run or inferred by monotonicity), white unknown. "
                                            "Thesis Table 5.1 gives none of these dynamic numbers (only the 10 kHz loop rate)."))
    plots = []
    for name, data, _ in figures:
        path = out / "plots" / f"{name}.png"
        write_atomic(path, data)
        plots.append(path)
    json_path = out / "rig_requirements.json"
    write_json(json_path, summary)
    html_path = out / "report.html"
    write_text(html_path, render_html(summary, spec, figures))
    return RigDesignReport(html_path, json_path, plots, summary, time.perf_counter() - t0)


def recommendation_table(summary: dict) -> str:
    """The console's lines: per mode the recommended rig and what limits it."""
    lines = []
    for mode, m in summary["modes"].items():
        r = m["recommended"]
        if r is None:
            lines.append(f"{mode}: {m.get('note', 'no passing rig')} ({m['evaluated']} rigs run)")
            continue
        values = ", ".join(f"{p.split('.', 1)[1]}={sig(v, 5)}" for p, v in r["values"].items())
        limits = ", ".join(f"{p.split('.')[-1]}→{v.get('case', v['outcome'])}" for p, v in r["one_step_cheaper"].items())
        lines.append(f"{mode}: {values} (worst error {sig(r['worst_relative_error'], 3)}; one step cheaper fails: {limits}; "
                     f"{m['passed']}/{m['evaluated']} rigs run pass)")
    for label, c in summary["compare"].items():
        lines.append(f"{label}: " + ", ".join(f"{p.split('.', 1)[1]}={sig(v, 5)}" for p, v in c["values"].items()))
    return "\n".join(lines)
