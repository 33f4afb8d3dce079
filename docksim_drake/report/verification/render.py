"""verification.html: the verification report as one self-contained page (the shared
page skeleton, stylesheet and helpers of docksim_drake/report/html_report.py)."""

from __future__ import annotations

from docksim_drake.report.html_report import esc, img, page, sci, sig, table
from docksim_drake.report.verification.rows import CaseResult, digits, tolerance_text, verdict

# What only this page's markup needs, after html_report.BASE_CSS.
_CSS = """
body { background: #f6f7f9; }
table { width: 100%; background: white; font-size: 13px; line-height: 1.35; } th, td { padding: 4px 7px; }
tr.fail td { background: #fbe3e0; } tr.reported td { color: #6b7280; background: #fafafa; }
td.v-pass { color: #2e8b57; font-weight: 700; } td.v-fail { color: #c0392b; font-weight: 700; } td.v-reported { color: #6b7280; }
.badge { display: inline-block; padding: 3px 12px; border-radius: 12px; font-weight: 700; color: white; font-size: 14px; vertical-align: middle; }
.badge.pass { background: #2e8b57; } .badge.fail { background: #c0392b; }
.proves { font-size: 15px; margin: 6px 0 8px; }
ul.method { margin: 4px 0 10px 18px; padding: 0; font-size: 13.5px; line-height: 1.45; }
img.plot { width: 100%; max-width: 1200px; background: white; border: 1px solid #e1e4ea; margin: 6px 0; }
"""

_CASE_HEADER = ("case", "what it shows", "gated rows", "failed", "reported", "wall [s]", "result")
_ROW_HEADER = ("quantity", "expected", "simulated", "unit", "rel. error", "abs. error", "tolerance", "result", "reference / note")


def _case_line(c: CaseResult, meta: dict) -> str:
    word = "pass" if meta["passed"] else "FAIL"
    return (
        f"<tr class='{'' if meta['passed'] else 'fail'}'><td><a href='#{esc(c.key)}'>{esc(c.title)}</a></td><td>{esc(c.proves)}</td>"
        f"<td class='num'>{meta['gated']}</td><td class='num'>{meta['failed']}</td><td class='num'>{meta['rows'] - meta['gated']}</td>"
        f"<td class='num'>{meta['wall_time_s']:.1f}</td><td class='v-{word.lower()}'>{word}</td></tr>"
    )


def _row_line(r: dict) -> str:
    word = verdict(r)
    cls = {"pass": "", "FAIL": "fail", "reported": "reported"}[word]
    ref = esc(r["reference"]) + (f"<br><span class='small'>{esc(r['note'])}</span>" if r["note"] else "")
    return (
        f"<tr class='{cls}'><td>{esc(r['quantity'])}</td><td class='num'>{sig(r['expected'], digits(r))}</td>"
        f"<td class='num'>{sig(r['simulated'], digits(r))}</td><td>{esc(r['unit'])}</td>"
        f"<td class='num'>{sci(r['relative_error'])}</td><td class='num'>{sci(r['absolute_error'])}</td>"
        f"<td>{esc(tolerance_text(r))}</td><td class='v-{word.lower()}'>{word}</td><td class='small'>{ref}</td></tr>"
    )


def render_html(report: dict, results: list[CaseResult]) -> str:
    """Self-contained verification.html: summary, then per case what it proves, how
    it is measured, its plot (embedded PNG) and its rows."""
    ok = report["passed"]
    n_rows = len(report["rows"])
    n_gated = sum(r["passed"] is not None for r in report["rows"])
    n_failed = sum(r["passed"] is False for r in report["rows"])
    v = report["versions"]
    body = [
        f"<h1>Contact-physics verification <span class='badge {'pass' if ok else 'fail'}'>{'PASSED' if ok else 'FAILED'}</span></h1>",
        f"<p class='meta'>docksim-drake {esc(v['docksim-drake'])} · Drake {esc(v['drake'])} · "
        f"{'quick suite (--quick)' if report['quick'] else 'full suite'} · {esc(report['created_utc'])} · "
        f"{report['wall_time_s']:.1f} s wall time</p>",
        f"<p>{n_gated - n_failed} of {n_gated} gated comparisons pass"
        + (f"; {n_rows - n_gated} further values are reported without a gate (outside a law's stated validity)." if n_rows > n_gated else ".")
        + " Every row compares a number measured on a simulation through the product's own systems with an "
        "independent reference: a closed-form result, the exact solution of a law's equation, a brute-force "
        "computation or the same run at tighter settings (the formulas: docs/physics.md §7).</p>",
        *table(_CASE_HEADER, [_case_line(c, meta) for c, meta in zip(results, report["cases"])], numeric=(2, 3, 4, 5)),
    ]
    for c in results:
        body.append(f"<h2 id='{esc(c.key)}'>{esc(c.title)}</h2>")
        body.append(f"<p class='proves'>{esc(c.proves)}</p>")
        body.append("<ul class='method'>" + "".join(f"<li>{esc(m)}</li>" for m in c.method) + "</ul>")
        if c.figure_png:
            body.append(img(c.figure_png, f"{c.title} plot", "plot"))
        body += table(_ROW_HEADER, [_row_line(r) for r in c.rows], numeric=(1, 2, 4, 5))
    body.append(
        f"<p class='small'>Python {esc(v['python'])}, numpy {esc(v['numpy'])}, matplotlib {esc(v['matplotlib'])}, "
        f"{esc(v['platform'])}. The same rows are in verification.json.</p>"
    )
    return page("docksim verify — contact-physics verification", body, _CSS)
