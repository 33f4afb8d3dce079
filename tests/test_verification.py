"""`docksim verify`: the quick suite passes through the real diagram, its files are
complete, and the report fails when an expectation is wrong."""

import base64
import json
import math
import re
from html.parser import HTMLParser

import numpy as np
import pytest

from docksim_drake.cli import main as cli

from docksim_drake.report import verification
from docksim_drake.report.verification import hertz, measure, restitution

ROW_KEYS = {"case", "quantity", "expected", "simulated", "relative_error", "tolerance", "passed"}


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory, runslow):
    """The --quick suite; with pytest --runslow, the full suite (about twice as long)."""
    out = tmp_path_factory.mktemp("verification")
    code = cli.main(["verify", "--out", str(out)] + ([] if runslow else ["--quick"]))
    return out, code


@pytest.fixture(scope="module")
def quick_report(quick_run):
    out, _ = quick_run
    return json.loads((out / "verification.json").read_text())


def test_quick_suite_exits_zero(quick_run):
    _, code = quick_run
    assert code == 0


def test_every_gated_row_passes(quick_report, runslow):
    assert quick_report["passed"] is True
    assert quick_report["quick"] is (not runslow)
    rows = quick_report["rows"]
    assert {r["case"] for r in rows} == {key for key, _, _ in verification.CASES}
    failed = [f"{r['case']}: {r['quantity']}" for r in rows if r["passed"] is False]
    assert not failed
    for r in rows:
        assert ROW_KEYS <= r.keys()
        if r["passed"] is None:
            # Reported, not gated: only a restitution law against its nominal e, outside
            # the range where the law is gated, and the flexible probe below N = 8 or
            # in the limit N → ∞ (docs/physics.md §10.1), and how many shaft poses touch.
            assert (
                (r["case"] == "restitution" and "nominal e" in r["quantity"])
                or (r["case"] == "flexible_probe" and ("N → ∞" in r["quantity"] or "gated for N ≥ 8" in r["note"]))
                or (r["case"] == "shaft" and r["quantity"] == "poses in contact (penetration > 0)")
            )
            assert r["tolerance"] is None and r["note"]
            continue
        assert r["passed"] is True
        error = r["relative_error"] if r["tolerance_kind"] == "relative" else r["absolute_error"]
        assert math.isfinite(r["simulated"]) and error <= r["tolerance"]


def test_every_case_is_gated_and_every_restitution_point_checked_against_its_law(quick_report):
    rows = quick_report["rows"]
    for case in quick_report["cases"]:
        assert case["gated"] >= 1 and case["failed"] == 0 and case["passed"]
    exact = [r for r in rows if r["case"] == "restitution" and "exact solution" in r["quantity"]]
    nominal = [r for r in rows if r["case"] == "restitution" and "nominal e" in r["quantity"]]
    assert len(exact) == len(nominal) > 0
    assert all(r["passed"] for r in exact)  # Every grid point, gated or not against e.
    for law, e_min in restitution.RESTITUTION_GATED_FROM.items():
        for r in nominal:
            if r["quantity"].startswith(f"e against the nominal e: {law},"):
                assert (r["passed"] is not None) == (r["expected"] >= e_min - 1e-12)


class _Collector(HTMLParser):
    def __init__(self):
        super().__init__()
        self.images, self.cells, self.text = [], [], []

    def handle_starttag(self, tag, attrs):
        if tag == "img":
            self.images.append(dict(attrs).get("src", ""))

    def handle_data(self, data):
        self.text.append(data)


def test_files_exist_and_parse(quick_run, quick_report):
    out, _ = quick_run
    html_text = (out / "verification.html").read_text()
    parser = _Collector()
    parser.feed(html_text)
    text = " ".join(parser.text)
    assert "PASSED" in text
    # One embedded PNG per case, and the same PNG in plots/.
    assert len(parser.images) == len(verification.CASES)
    for src, case in zip(parser.images, quick_report["cases"]):
        assert src.startswith("data:image/png;base64,")
        png = base64.b64decode(src.split(",", 1)[1])
        assert png[:8] == b"\x89PNG\r\n\x1a\n"
        assert (out / case["plot"]).read_bytes() == png
    # Every row of the JSON is a row of the HTML tables.
    n_table_rows = len(re.findall(r"<tr class='(?:|fail|reported)'><td>", html_text)) - len(quick_report["cases"])
    assert n_table_rows == len(quick_report["rows"])
    for r in quick_report["rows"]:
        assert r["quantity"] in text
    assert "http://" not in html_text and "https://" not in html_text  # Self-contained.


def test_a_wrong_expectation_is_marked_failed():
    good = verification.make_row("hertz", "δ_max", 2.0e-4, 2.0001e-4, hertz.HERTZ_TOLERANCE, unit="m")
    off = verification.make_row("hertz", "δ_max", 2.2e-4, 2.0001e-4, hertz.HERTZ_TOLERANCE, unit="m")
    assert good["passed"] is True and off["passed"] is False
    assert math.isclose(off["relative_error"], abs(2.0001e-4 - 2.2e-4) / 2.2e-4)
    drift = verification.make_row("conservation", "drift", 0.0, 2e-9, 1e-9, kind="absolute", unit="N s")
    assert drift["passed"] is False and drift["relative_error"] is None
    nan = verification.make_row("hertz", "F_max", 1.0, float("nan"), 1.0)
    assert nan["passed"] is False and nan["simulated"] is None
    reported = verification.make_row("restitution", "e", 0.3, 0.58, None, gated=False)
    assert reported["passed"] is None
    assert verification.overall_passed([good, reported])
    assert not verification.overall_passed([good, off, reported])
    assert not verification.overall_passed([reported])  # Nothing gated is not a pass.
    with pytest.raises(ValueError):
        verification.make_row("x", "y", 0.0, 1.0, 0.1)  # A relative tolerance on zero.


def test_a_real_case_with_a_tightened_tolerance_fails_the_command(tmp_path, monkeypatch):
    # The real Hertz case, judged at 1e-9 instead of 0.5 %: its measured errors (~1e-5)
    # must fail the report and the exit code.
    monkeypatch.setattr(verification, "CASES", tuple(c for c in verification.CASES if c[0] == "hertz"))
    monkeypatch.setattr(hertz, "HERTZ_TOLERANCE", 1e-9)
    assert cli.main(["verify", "--quick", "--out", str(tmp_path)]) == 1
    report = json.loads((tmp_path / "verification.json").read_text())
    assert report["passed"] is False
    assert any(r["passed"] is False and r["quantity"].startswith("max penetration") for r in report["rows"])
    assert "FAILED" in (tmp_path / "verification.html").read_text()


def test_bad_out_is_a_usage_error(tmp_path, capsys):
    target = tmp_path / "a-file"
    target.write_text("")
    assert cli.main(["verify", "--quick", "--out", str(target)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--out" in err[0]


def test_exact_restitution_matches_a_direct_integration():
    # x'' = −(5/4) x^{3/2} (1 + λ x') from x = 0, x' = 1: the exit speed is e.
    lam = restitution.damping_coefficient("flores", 0.5)
    h, x, u = 1e-4, 0.0, 1.0

    def f(x, u):
        return -1.25 * max(x, 0.0) ** 1.5 * (1.0 + lam * u)

    for _ in range(200000):
        k1x, k1u = u, f(x, u)
        k2x, k2u = u + 0.5 * h * k1u, f(x + 0.5 * h * k1x, u + 0.5 * h * k1u)
        k3x, k3u = u + 0.5 * h * k2u, f(x + 0.5 * h * k2x, u + 0.5 * h * k2u)
        k4x, k4u = u + h * k3u, f(x + h * k3x, u + h * k3u)
        x += h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
        u += h / 6 * (k1u + 2 * k2u + 2 * k3u + k4u)
        if x < 0.0:
            break
    assert x < 0.0
    assert abs(-u - restitution.exact_restitution(lam)) < 1e-6


def test_parabolic_peak_is_exact_for_a_parabola():
    t = np.array([0.0, 0.3, 0.35, 1.0])
    y = 5.0 - 2.0 * (t - 0.31) ** 2
    assert measure.parabolic_peak(t, y) == pytest.approx((5.0, 0.31), abs=1e-12)


def test_a_case_that_raises_is_one_failed_row(tmp_path, monkeypatch):
    def broken(quick):
        raise RuntimeError("the run does not cover the whole impact")

    monkeypatch.setattr(verification, "CASES", (("hertz", "Hertz impact", broken),))
    report = verification.run_verification(tmp_path, quick=True)
    assert report["passed"] is False and len(report["rows"]) == 1
    row = report["rows"][0]
    assert row["case"] == "hertz" and row["passed"] is False and "RuntimeError" in row["note"]
    assert report["cases"][0]["plot"] is None and not (tmp_path / "plots" / "hertz.png").exists()
    assert "FAILED hertz: case ran to completion" in verification.summary_table(report)
    assert "the run does not cover the whole impact" in (tmp_path / "verification.html").read_text()
