"""The rows of `docksim verify` and how they are judged.

Every result is a row ``{case, quantity, unit, expected, simulated, relative_error,
absolute_error, tolerance, tolerance_kind, passed, reference, note}`` (the
verification.json layout).  A row with ``passed: None`` is reported, not gated
(outside the stated validity of a law); the verification passes when there is at least
one gated row and every gated row passes.
"""

from __future__ import annotations

import dataclasses
import math
import traceback
from typing import Optional

from docksim_drake.report.html_report import sig


def make_row(
    case: str,
    quantity: str,
    expected: float,
    simulated: float,
    tolerance: Optional[float],
    *,
    kind: str = "relative",
    unit: str = "",
    reference: str = "",
    note: str = "",
    gated: bool = True,
) -> dict:
    """One table row.  `kind` says whether `tolerance` bounds the relative error
    |simulated − expected| / |expected| or the absolute error (in `unit`).  A row that
    is not `gated` is reported with `passed: None`.  A non-finite `simulated` fails."""
    if kind not in ("relative", "absolute"):
        raise ValueError(f"kind must be 'relative' or 'absolute', got {kind!r}")
    expected = float(expected)
    simulated = float(simulated)
    if not math.isfinite(expected):
        raise ValueError(f"{case}: {quantity}: the expected value must be finite, got {expected}")
    finite = math.isfinite(simulated)
    absolute_error = abs(simulated - expected) if finite else None
    relative_error = absolute_error / abs(expected) if finite and expected != 0.0 else None
    if kind == "relative" and expected == 0.0:
        raise ValueError(f"{case}: {quantity}: a relative tolerance needs a non-zero expected value")
    passed = None
    if gated:
        if tolerance is None:
            raise ValueError(f"{case}: {quantity}: a gated row needs a tolerance")
        error = relative_error if kind == "relative" else absolute_error
        passed = bool(finite and error <= tolerance)
    elif not finite:
        note = (note + "; " if note else "") + f"non-finite value {simulated}"
    return {
        "case": case,
        "quantity": quantity,
        "unit": unit,
        "expected": expected,
        "simulated": simulated if finite else None,
        "relative_error": relative_error,
        "absolute_error": absolute_error,
        "tolerance": float(tolerance) if gated else None,
        "tolerance_kind": kind,
        "passed": passed,
        "reference": reference,
        "note": note,
    }


def overall_passed(rows: list[dict]) -> bool:
    """True when there is at least one gated row and every gated row passed."""
    gated = [r for r in rows if r["passed"] is not None]
    return bool(gated) and all(r["passed"] for r in gated)


@dataclasses.dataclass
class CaseResult:
    """What a case hands back: its rows, and what the report says about it."""

    key: str
    title: str
    proves: str  # One paragraph: what the case shows.
    method: list[str]  # How it is measured: settings, measurement choices, gating.
    rows: list[dict]
    figure_png: Optional[bytes]  # The case's plot.
    wall_time_s: float = 0.0


def failed_case(key: str, title: str, error: Exception) -> CaseResult:
    """The result of a case that raised: one failed row naming the error."""
    message = "".join(traceback.format_exception_only(type(error), error)).strip()
    return CaseResult(
        key, title, "The case did not run to completion.", [message],
        [make_row(key, "case ran to completion", 1.0, 0.0, 0.0, kind="absolute", note=f"{type(error).__name__}: {error}")],
        None,
    )


# ---------------------------------------------------------------------------
# A row as text (the terminal summary and verification.html).


def digits(row: dict) -> int:
    """Significant digits that show where expected and simulated differ."""
    rel = row["relative_error"]
    if not rel:
        return 6
    return int(min(12, max(6, math.ceil(-math.log10(rel)) + 2)))


def tolerance_text(row: dict) -> str:
    """The row's gate, e.g. '≤ 0.5 %', '≤ 1e-09 rel.', '≤ 1e-09 N s' or 'not gated'."""
    tol = row["tolerance"]
    if tol is None:
        return "not gated"
    if row["tolerance_kind"] == "relative":
        return f"≤ {tol * 100:g} %" if tol >= 1e-4 else f"≤ {tol:.0e} rel."
    return f"≤ {sig(tol, 3)} {row['unit']}".rstrip()


def verdict(row: dict) -> str:
    """'pass', 'FAIL' or 'reported' (not gated)."""
    return {True: "pass", False: "FAIL", None: "reported"}[row["passed"]]
