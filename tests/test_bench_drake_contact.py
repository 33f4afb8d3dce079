"""scripts/bench_drake_contact.py: the Drake-native baseline of the thesis case.

Its cheapest quick variant runs briefly and its outputs are checked for form; its
head-on calibration is checked against the Hertz impact computed here from the
scenario, and by re-running the calibrated model.  No timing is asserted."""

import importlib.util
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from docksim_drake.physics.geometry import detect
from docksim_drake.model.scenario import DEFAULT_SCENARIO_FILE, contact_stiffness, drogue_profile, load_scenario

SCRIPT = Path(__file__).resolve().parent.parent / "scripts" / "bench_drake_contact.py"
CHEAPEST = "point_sap_1e-3"  # Quick mode's cheapest variant: point contact, 1e-3 s steps.


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("bench_drake_contact", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up here.
    spec.loader.exec_module(module)
    yield module
    del sys.modules[spec.name]


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(DEFAULT_SCENARIO_FILE, "ThesisWorstCase")


def variant(bench, name):
    return next(v for v in bench.VARIANTS if v.name == name)


def hertz_peak(scenario) -> float:
    """docs/physics.md §7: F_max = K_c δ_max^1.5, δ_max = (5 m v0² / (4 K_c))^(2/5), m the
    reduced mass of the two spacecraft, v0 the thesis closing speed."""
    m = scenario.chaser.mass * scenario.target.mass / (scenario.chaser.mass + scenario.target.mass)
    v0 = math.hypot(*scenario.initial.chaser.v_B)
    K = contact_stiffness(scenario)
    return K * (5.0 * m * v0**2 / (4.0 * K)) ** 0.6


def test_cheapest_quick_variant_is_in_quick_mode(bench):
    assert CHEAPEST in bench.QUICK_VARIANTS


def test_brief_run_writes_well_formed_json_and_markdown(bench, tmp_path):
    out, md = tmp_path / "bench.json", tmp_path / "bench.md"
    assert bench.main(["--variants", CHEAPEST, "--duration", "0.05", "--out", str(out), "--markdown", str(md)]) == 0
    result = json.loads(out.read_text())
    assert result["scenario"] == "ThesisWorstCase"
    keys = {
        "name", "description", "status", "docking_time_s", "first_contact_time_s", "impacts", "zones_touched",
        "peak_chaser_axial_N", "peak_chaser_shear_N", "sim_time_s", "wall_time_s", "realtime_factor", "steps",
    }
    docksim = result["docksim"]
    assert keys <= set(docksim)
    assert docksim["status"] == "docked" and docksim["zones_touched"][0] == "cone"
    (run,) = result["variants"]
    assert keys | {"calibration", "peak_axial_error", "peak_shear_error"} <= set(run)
    assert run["name"] == CHEAPEST
    assert run["sim_time_s"] == pytest.approx(0.05)
    # 0.05 s is long before the first contact (docksim: 1.09 s): nothing touched yet.
    assert run["status"] == "timeout" and run["impacts"] == 0 and run["zones_touched"] == []
    assert run["first_contact_time_s"] is None and run["peak_chaser_axial_N"] == 0.0
    assert run["peak_axial_error"] == pytest.approx(-1.0)
    assert run["steps"] == round(0.05 / 1e-3)  # One sample per plant step (the last pairs no force).
    assert math.isfinite(run["realtime_factor"]) and run["realtime_factor"] > 0
    settings = result["settings"]
    assert settings["convex_pieces"] == 2 * settings["convex_segments"] + 1
    lines = md.read_text().splitlines()
    assert lines[0].startswith("| model | real time × | docking [s]")
    assert sum(line.startswith("| docksim") for line in lines) == 1
    assert sum(line.startswith("| point contact, convex pieces, SAP, 1e-3 s") for line in lines) == 2  # Results and calibration.
    json.dumps(result, allow_nan=False)  # Strict JSON: no NaN or infinity anywhere.


def test_head_on_calibration_matches_the_hertz_peak(bench, scenario, tmp_path):
    v = variant(bench, CHEAPEST)
    calibration = bench.calibrate(scenario, v, tmp_path)
    F_hertz = hertz_peak(scenario)
    assert calibration["hertz"]["peak_force_N"] == pytest.approx(F_hertz, rel=1e-12)
    assert calibration["head_on"]["peak_force_N"] == pytest.approx(F_hertz, rel=bench.CALIBRATION_TOLERANCE)
    # The calibrated stiffness reproduces that peak in a fresh head-on run, and the
    # match is a property of that stiffness: twice as stiff hits clearly harder.
    head_on = bench.head_on_scenario(scenario)
    d = calibration["hunt_crossley_dissipation_s_m"]
    duration = bench.HEAD_ON_GAP / 0.1 + 3.0 * calibration["hertz"]["duration_s"]
    peaks = []
    for k in (calibration["stiffness"], 2.0 * calibration["stiffness"]):
        model = bench.build_model(head_on, v, k, d, tmp_path)
        log = bench.run_model(model, head_on, duration, stop_on_docking=False)
        peaks.append(bench.head_on_impact(log)["peak_force_N"])
    assert peaks[0] == pytest.approx(F_hertz, rel=bench.CALIBRATION_TOLERANCE)
    assert peaks[1] > 1.2 * F_hertz
    # Head-on means straight onto the base: the tip stayed on the axis (within 1 µm;
    # the contact normal of a convex piece is found by GJK/EPA, not exactly).
    assert np.abs(log.p_DP[:, 1:]).max() < 1e-6


def test_wall_mesh_is_the_profile_revolved(bench, scenario):
    profile = drogue_profile(scenario)
    points, tets = bench.drogue_wall_tetrahedra(profile)
    a, b, c, d = (points[tets[:, k]] for k in range(4))
    volumes = np.einsum("ij,ij->i", b - a, np.cross(c - a, d - a)) / 6.0
    assert volumes.min() > 0.0  # Drake drops negatively oriented tetrahedra.
    # Pappus: the wall's volume is 2π ∫ρ dA over its meridian section, less the
    # faceting (an N-gon ring holds sin(2π/N) N/(2π) of the circle's area).
    rows = bench.wall_rows(profile, bench.WALL_THICKNESS, bench.HYDRO_ROW_SPACING)
    section = [r[0] for r in rows] + [r[1] for r in reversed(rows)]
    xs, rs = np.array(section).T
    # ∫ρ dA over the polygon (x, ρ) by the shoelace formula for the first moment.
    cross = xs * np.roll(rs, -1) - np.roll(xs, -1) * rs
    moment = abs(np.sum(cross * (rs + np.roll(rs, -1)))) / 6.0
    N = bench.HYDRO_SEGMENTS
    expected = 2.0 * math.pi * moment * math.sin(2.0 * math.pi / N) * N / (2.0 * math.pi)
    assert volumes.sum() == pytest.approx(expected, rel=1e-9)
    # The cavity-side vertices lie on the drogue surface of docksim's detector.
    radius = np.hypot(points[:, 1], points[:, 2])
    inner = [(x, r) for (x, r), _ in rows]
    on_surface = [
        i for i in range(len(points))
        if any(abs(points[i, 0] - x) < 1e-12 and abs(radius[i] - r) < 1e-9 for x, r in inner)
    ]
    assert len(on_surface) > N
    for i in on_surface:
        assert abs(detect(profile, points[i], 0.0).distance) < 1e-9


def test_convex_pieces_touch_the_profile_and_stay_outside_the_cavity_except_for_their_chords(bench, scenario):
    profile = drogue_profile(scenario)
    pieces = bench.drogue_convex_pieces(profile)
    for pts in pieces:
        for p in pts:
            # Every vertex is on the wall or in the material (never in the free region).
            assert detect(profile, p, 0.0).distance <= 1e-9
    # The flat chord faces sag into the cavity by at most R (1 − cos(π/N)).
    N = bench.CONVEX_SEGMENTS
    assert bench.model_settings(profile)["convex_facet_sag_m"]["mouth"] == pytest.approx(
        profile.mouth_radius * (1.0 - math.cos(math.pi / N))
    )
