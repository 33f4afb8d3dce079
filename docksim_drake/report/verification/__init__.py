"""`docksim verify`: the contact physics checked against analytic results and
conservation laws (docs/physics.md §7).

Eleven cases, each run through the real systems (the numerical diagram through the
runner, or the detector and contact LeafSystems in a small diagram of their own), each
compared with an *independent* reference: a closed-form result, the exact solution of
the law's own equation, a brute-force computation, or the same run at tighter settings.
One module per case:

1. ``hertz``         head-on impact on the base disc, no damping/friction: δ_max,
                     F_max, contact duration, restitution, K_c.
2. ``restitution``   hunt_crossley, lankarani_nikravesh, flores over e and v0:
                     measured e against the exact solution of each law, and against
                     the nominal e where the law is meant to hold.
3. ``conservation``  the thesis scenario without damping and friction: energy,
                     linear and angular momentum.
4. ``passivity``     the thesis scenario with damping and friction: the total energy
                     never rises.
5. ``convergence``   defaults against halved accuracy/max step and another scheme.
6. ``geometry``      the ConeCollisionDetector LeafSystem against brute-force closest
                     points on a densely sampled surface, 10 000 tip positions.
7. ``friction``      a driven slide along the docking-cylinder wall: μ(s) and work.
8. ``flexible_probe`` the segmented probe's static tip deflection and first bending
                     frequency against the Euler-Bernoulli cantilever, N = 1 … 32.
9. ``shaft``         the ShaftCollisionDetector LeafSystem against brute-force closest
                     points on densely sampled shafts, 10 000 shaft poses.
10. ``capture``      the CaptureLatch's pass-through force against its closed form,
                     and a head-on approach's capture threshold against the latches' work.
11. ``mount``        the compliant drogue mount's axial and torsional natural
                     frequencies through the numerical diagram against √(k/m).

Every result is a row (`rows.make_row`); a row with ``passed: null`` is reported, not
gated.  `run_verification()` writes ``verification.json`` (the rows plus an overall
``passed``), ``verification.html`` (`render.render_html`: self-contained, tables and
one plot per case as base64 PNG) and ``plots/<case>.png``, each atomically.
"""

from __future__ import annotations

import platform
import time
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from docksim_drake.core import signals
from docksim_drake.report.html_report import plot_style, sci, sig
from docksim_drake.core.outputs import write_atomic, write_json, write_text
from docksim_drake.report.verification import (
    capture,
    conservation,
    convergence,
    flexible_probe,
    friction,
    geometry,
    hertz,
    mount,
    passivity,
    restitution,
    shaft,
)
from docksim_drake.report.verification.render import render_html
from docksim_drake.report.verification.rows import CaseResult, failed_case, make_row, overall_passed, tolerance_text

__all__ = ["CASES", "CaseResult", "build_report", "make_row", "overall_passed", "run_cases", "run_verification", "summary_table"]

# (key, title, case function), in the report's order.  A case function takes `quick`
# and returns a CaseResult.
CASES: tuple[tuple[str, str, Callable[[bool], CaseResult]], ...] = (
    (hertz.KEY, hertz.TITLE, hertz.case_hertz),
    (restitution.KEY, restitution.TITLE, restitution.case_restitution),
    (conservation.KEY, conservation.TITLE, conservation.case_conservation),
    (passivity.KEY, passivity.TITLE, passivity.case_passivity),
    (convergence.KEY, convergence.TITLE, convergence.case_convergence),
    (geometry.KEY, geometry.TITLE, geometry.case_geometry),
    (friction.KEY, friction.TITLE, friction.case_friction),
    (flexible_probe.KEY, flexible_probe.TITLE, flexible_probe.case_flexible_probe),
    (shaft.KEY, shaft.TITLE, shaft.case_shaft),
    (capture.KEY, capture.TITLE, capture.case_capture),
    (mount.KEY, mount.TITLE, mount.case_mount),
)


def _versions() -> dict:
    def version(name):
        try:
            return metadata.version(name)
        except metadata.PackageNotFoundError:
            return "unknown"

    return {
        "docksim-drake": version("docksim-drake"),
        "drake": version("drake"),
        "numpy": np.__version__,
        "matplotlib": version("matplotlib"),
        "python": platform.python_version(),
        "platform": platform.platform(),
    }


def run_cases(quick: bool, log: Callable[[str], None] = lambda s: None, only: Optional[set] = None) -> list[CaseResult]:
    """Runs every case of CASES (or those in `only`); a case that raises becomes one failed row."""
    results = []
    for key, title, fn in CASES:
        if only is not None and key not in only:
            continue
        log(f"docksim verify: {title} …")
        start = time.perf_counter()
        try:
            with plot_style():
                result = fn(quick)
        except KeyboardInterrupt:
            raise
        except Exception as e:  # A broken case must fail the report, not hide it.
            if signals.interrupted():  # Unless a signal broke it: then stop (docksim_drake.core.signals).
                raise KeyboardInterrupt from e
            result = failed_case(key, title, e)
        if signals.received() is not None:  # A signal that a case did not stop at.
            raise KeyboardInterrupt
        result.wall_time_s = time.perf_counter() - start
        gated = [r for r in result.rows if r["passed"] is not None]
        log(f"  {sum(r['passed'] for r in gated)}/{len(gated)} gated rows passed, "
            f"{len(result.rows) - len(gated)} reported, {result.wall_time_s:.1f} s")
        results.append(result)
    return results


def build_report(results: list[CaseResult], quick: bool, wall_time_s: float) -> dict:
    """The contents of verification.json."""
    rows = [r for c in results for r in c.rows]
    return {
        "passed": overall_passed(rows),
        "quick": quick,
        "created_utc": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "wall_time_s": wall_time_s,
        "versions": _versions(),
        "cases": [
            {
                "case": c.key,
                "title": c.title,
                "passed": overall_passed(c.rows),
                "rows": len(c.rows),
                "gated": sum(r["passed"] is not None for r in c.rows),
                "failed": sum(r["passed"] is False for r in c.rows),
                "wall_time_s": c.wall_time_s,
                "plot": f"plots/{c.key}.png" if c.figure_png else None,
            }
            for c in results
        ],
        "rows": rows,
    }


def run_verification(out_dir: Path, quick: bool = False, log: Callable[[str], None] = lambda s: None,
                     only: Optional[set] = None) -> dict:
    """Runs the cases and writes verification.json, verification.html and plots/ into
    `out_dir` (each file atomically, all after the last case).  Returns the report."""
    start = time.perf_counter()
    results = run_cases(quick, log, only)
    report = build_report(results, quick, time.perf_counter() - start)
    out_dir = Path(out_dir)
    html_text = render_html(report, results)
    with signals.deferred():  # docksim_drake.core.signals: the outputs are written whole.
        (out_dir / "plots").mkdir(parents=True, exist_ok=True)
        for c in results:
            if c.figure_png:
                write_atomic(out_dir / "plots" / f"{c.key}.png", c.figure_png)
        write_json(out_dir / "verification.json", report)
        write_text(out_dir / "verification.html", html_text)
    return report


def summary_table(report: dict) -> str:
    """A plain-text summary of a verification report for the terminal."""
    lines = []
    for c in report["cases"]:
        mark = "PASS" if c["passed"] else "FAIL"
        lines.append(f"  {mark}  {c['title']:<18} {c['gated'] - c['failed']}/{c['gated']} gated rows passed"
                     + (f", {c['rows'] - c['gated']} reported" if c["rows"] > c["gated"] else "") + f"  ({c['wall_time_s']:.1f} s)")
    for r in report["rows"]:
        if r["passed"] is False:
            err = r["relative_error"] if r["tolerance_kind"] == "relative" else r["absolute_error"]
            lines.append(f"    FAILED {r['case']}: {r['quantity']}: expected {sig(r['expected'])}, "
                         f"simulated {sig(r['simulated'])} (error {sci(err)}, {tolerance_text(r)})")
    return "\n".join(lines)
