"""`docksim report` and `docksim numerical`'s report (README, "Results report"): every figure and key is
written, the hardware requirements follow from timeseries.npz (recomputed here by other
routes), the rig check passes and fails as it should, bad input ends in exit code 2 with
one line and writes nothing, and the thesis run shows the thesis's Chapter 6 findings."""

import base64
import json
import math
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RollPitchYaw, RotationMatrix

from docksim_drake.cli.main import main
from docksim_drake.report.html_report import lateral_coordinate
from docksim_drake.report.run_report import FIGURES
from docksim_drake.report.requirements import (
    DEFAULT_ACCURACY_FRACTION,
    DEFAULT_SAFETY_FACTOR,
    DEFAULT_SAMPLES_PER_CONTACT,
    RigSpec,
    check_rig,
    derive_requirements,
    dynamic_requirements,
    load_rig,
    overall_pass,
)
from docksim_drake.model.scenario import R_DC_ALIGNED, ScenarioError, load_scenario, scenario_names

REQUIREMENT_KEYS = {
    "work_envelope_x", "work_envelope_y", "work_envelope_z",
    "rotation_range_x", "rotation_range_y", "rotation_range_z",
    "peak_contact_force", "peak_probe_speed", "peak_probe_acceleration",
    "shortest_contact_duration", "loop_rate", "positioning_accuracy",
}
DYNAMIC_KEYS = {"leg_bandwidth", "loop_delay", "sensor_rate"}  # requirements.dynamic_requirements, written by docksim report.
REQUIREMENT_FIELDS = {"label", "value", "unit", "rig_value", "criterion", "pass", "derivation"}
RUN_FILES = ("summary.json", "timeseries.npz", "scenario.yaml")
TABLE_5_1 = {  # Thesis Table 5.1 in the units of requirements.json.
    "work_envelope": 300.0,  # mm per axis
    "rotation_range": 30.0,  # deg per axis
    "peak_contact_force": 4500.0,  # N
    "peak_probe_speed": 0.1,  # m/s
    "positioning_accuracy": 0.3,  # mm
    "loop_rate": 10000.0,  # Hz
}


@pytest.fixture(scope="module")
def thesis(tmp_path_factory):
    """The thesis worst case through `docksim numerical` (which writes the report)."""
    out = tmp_path_factory.mktemp("thesis")
    assert main(["numerical", "--out", str(out), "--no-progress"]) == 0
    series = dict(np.load(out / "timeseries.npz"))
    scenario = load_scenario(out / "scenario.yaml", scenario_names(out / "scenario.yaml")[0])
    return {
        "out": out,
        "series": series,
        "scenario": scenario,
        "summary": json.loads((out / "summary.json").read_text()),
        "requirements": json.loads((out / "requirements.json").read_text()),
    }


@pytest.fixture
def run_copy(thesis, tmp_path):
    """A fresh run folder holding only the thesis run's inputs to the report."""
    d = tmp_path / "run"
    d.mkdir()
    for name in RUN_FILES:
        shutil.copy(thesis["out"] / name, d / name)
    return d


def _contacts(t, pen):
    """(t_on, t_off, first, last) of each complete contact, δ = 0 interpolated."""
    s = np.flatnonzero(np.diff(np.sign(np.where(pen > 0.0, 1.0, -1.0))))
    out = []
    ups = [k for k in s if pen[k + 1] > 0.0]
    downs = [k for k in s if pen[k] > 0.0]
    for up in ups:
        later = [k for k in downs if k > up]
        if not later:
            continue  # Cut by the end of the run.
        down = later[0]
        t_on = np.interp(0.0, [pen[up], pen[up + 1]], [t[up], t[up + 1]])
        t_off = np.interp(0.0, [pen[down + 1], pen[down]], [t[down + 1], t[down]])
        out.append((t_on, t_off, up + 1, down))
    return out


# ---------------------------------------------------------------------------
# Everything is written.


def test_every_figure_and_key_is_written(thesis):
    out = thesis["out"]
    html = (out / "report.html").read_text()
    embedded = dict(re.findall(r'<figure id="(\w+)"><img alt="\w+" src="data:image/png;base64,([A-Za-z0-9+/=]+)"', html))
    assert list(embedded) == list(FIGURES)
    for name in FIGURES:
        png = (out / "plots" / f"{name}.png").read_bytes()
        assert png.startswith(b"\x89PNG\r\n\x1a\n") and len(png) > 10_000
        assert base64.b64decode(embedded[name]) == png  # The report embeds exactly the plot.
        caption = re.search(rf'<figure id="{name}">.*?<figcaption>(.*?)</figcaption>', html, re.S).group(1)
        assert len(caption) > 80
    assert sorted(p.stem for p in (out / "plots").iterdir()) == sorted(FIGURES)
    # Self-contained: nothing loaded from elsewhere.
    assert not re.search(r'(src|href)="(?!data:|#)', html)
    req = thesis["requirements"]
    assert set(req["requirements"]) == REQUIREMENT_KEYS | DYNAMIC_KEYS
    for key, r in req["requirements"].items():
        assert REQUIREMENT_FIELDS <= set(r), key
        assert r["unit"] and len(r["derivation"]) > 40, key
        assert f"<code style='font-size:0.8em;color:#6e7781'>{key}</code>" in html
    assert req["options"] == {
        "safety_factor": DEFAULT_SAFETY_FACTOR,
        "samples_per_contact": DEFAULT_SAMPLES_PER_CONTACT,
        "accuracy_fraction": DEFAULT_ACCURACY_FRACTION,
    }
    assert [p.name for p in out.iterdir() if p.name.startswith(".")] == []
    assert [p.name for p in (out / "plots").iterdir() if p.name.startswith(".")] == []


# ---------------------------------------------------------------------------
# The requirements follow from the time series.


def test_work_envelope_and_rotation_range_recomputed(thesis):
    s, req = thesis["series"], thesis["requirements"]["requirements"]
    p = s["probe_tip_in_drogue"]
    for i, ax in enumerate("xyz"):
        assert req[f"work_envelope_{ax}"]["value"] == pytest.approx(np.ptp(p[:, i]) * 1e3, rel=1e-12, abs=1e-9)
        assert req[f"work_envelope_{ax}"]["unit"] == "mm"
    # Orientation of the probe relative to the aligned pose, with Drake's own types.
    rpy = []
    for qC, qT in zip(s["chaser_quaternion_W"][::5], s["target_quaternion_W"][::5]):
        R_WC = RotationMatrix(Quaternion(qC / np.linalg.norm(qC)))
        R_WT = RotationMatrix(Quaternion(qT / np.linalg.norm(qT)))
        rpy.append(RollPitchYaw(R_DC_ALIGNED.inverse() @ R_WT.inverse() @ R_WC).vector())
    rpy = np.degrees(np.array(rpy))
    for i, ax in enumerate("xyz"):
        r = req[f"rotation_range_{ax}"]
        assert r["unit"] == "deg"
        # Every 5th sample: the range can only grow with the others.
        assert np.ptp(rpy[:, i]) - 1e-9 <= r["value"] <= np.ptp(rpy[:, i]) + 0.01
    assert rpy[0, 2] == pytest.approx(7.5, abs=1e-9)  # The thesis's initial yaw.
    assert req["rotation_range_z"]["value"] > 1.0  # The chaser turns while it docks.


def test_force_speed_and_acceleration_recomputed(thesis):
    s, req, summary = thesis["series"], thesis["requirements"]["requirements"], thesis["summary"]
    F = np.linalg.norm(s["contact_force_on_chaser_W"], axis=1)
    F_T = np.linalg.norm(s["contact_force_on_target_T"], axis=1)
    r = req["peak_contact_force"]
    assert r["value"] == pytest.approx(DEFAULT_SAFETY_FACTOR * F.max(), rel=1e-12)
    assert r["value"] == pytest.approx(DEFAULT_SAFETY_FACTOR * F_T.max(), rel=1e-6)  # Equal and opposite.
    # The samples may miss the integrator step with the peak, never by much.
    assert F.max() == pytest.approx(summary["peak_force_N"]["chaser"]["norm"], rel=5e-3)
    # Speed and acceleration by finite differences of the logged tip position: a route
    # independent of the report's (bodies' states and Newton–Euler).
    t, p = s["t"], s["probe_tip_in_drogue"]
    v = np.gradient(p, t, axis=0)
    a = np.gradient(v, t, axis=0)
    assert req["peak_probe_speed"]["value"] == pytest.approx(np.linalg.norm(v, axis=1).max(), rel=0.01)
    assert req["peak_probe_acceleration"]["value"] == pytest.approx(np.linalg.norm(a, axis=1).max(), rel=0.03)
    assert np.linalg.norm(v[0]) == pytest.approx(0.1, rel=1e-6)  # The thesis's approach speed.
    assert req["peak_probe_speed"]["unit"] == "m/s" and req["peak_probe_acceleration"]["unit"] == "m/s²"


def test_contact_duration_loop_rate_and_accuracy_recomputed(thesis):
    s, req, summary = thesis["series"], thesis["requirements"]["requirements"], thesis["summary"]
    contacts = _contacts(s["t"], s["penetration"])
    assert len(contacts) == summary["impacts"] == len(thesis["requirements"]["contacts"])
    shortest = min(off - on for on, off, _, _ in contacts)
    assert req["shortest_contact_duration"]["value"] == pytest.approx(shortest * 1e3, rel=1e-9)
    assert req["shortest_contact_duration"]["unit"] == "ms"
    assert req["loop_rate"]["value"] == pytest.approx(DEFAULT_SAMPLES_PER_CONTACT / shortest, rel=1e-9)
    assert req["loop_rate"]["unit"] == "Hz"
    assert 1e-3 < shortest < 20e-3  # Hertz impacts of a few milliseconds.
    pen = s["penetration"].max()
    assert req["positioning_accuracy"]["value"] == pytest.approx(DEFAULT_ACCURACY_FRACTION * pen * 1e3, rel=1e-12)
    assert pen == pytest.approx(summary["max_penetration_m"], rel=5e-3)
    for row, (on, off, _, _) in zip(thesis["requirements"]["contacts"], contacts):
        assert row["t_on_s"] == pytest.approx(on, abs=1e-12) and row["t_off_s"] == pytest.approx(off, abs=1e-12)


def test_options_change_the_requirements_as_stated(thesis):
    s, sc = thesis["series"], thesis["scenario"]
    base, _ = derive_requirements(s, sc)
    other, _ = derive_requirements(s, sc, safety_factor=2.0, samples_per_contact=50, accuracy_fraction=0.5)
    assert other["peak_contact_force"]["value"] == pytest.approx(base["peak_contact_force"]["value"] * 2.0 / DEFAULT_SAFETY_FACTOR)
    assert other["loop_rate"]["value"] == pytest.approx(base["loop_rate"]["value"] * 50 / DEFAULT_SAMPLES_PER_CONTACT)
    assert other["positioning_accuracy"]["value"] == pytest.approx(base["positioning_accuracy"]["value"] * 5.0)
    assert other["work_envelope_x"]["value"] == base["work_envelope_x"]["value"]


# ---------------------------------------------------------------------------
# The rig check.


def test_table_5_1_verdicts_follow_from_the_recomputed_values(thesis):
    req = thesis["requirements"]
    assert req["rig"]["name"].startswith("Thesis Table 5.1")
    r = req["requirements"]
    for ax in "xyz":
        assert r[f"work_envelope_{ax}"]["rig_value"] == pytest.approx(TABLE_5_1["work_envelope"])
        assert r[f"rotation_range_{ax}"]["rig_value"] == pytest.approx(TABLE_5_1["rotation_range"])
    for key in ("peak_contact_force", "peak_probe_speed", "positioning_accuracy", "loop_rate"):
        assert r[key]["rig_value"] == pytest.approx(TABLE_5_1[key])
    expected = {}
    for key, v in r.items():
        if v["rig_value"] is None:
            expected[key] = None
        elif key == "positioning_accuracy":
            expected[key] = v["rig_value"] <= v["value"]
        else:
            expected[key] = v["rig_value"] >= v["value"]
    assert {k: v["pass"] for k, v in r.items()} == expected
    assert r["peak_probe_acceleration"]["pass"] is None  # Table 5.1 has no acceleration.
    assert r["shortest_contact_duration"]["pass"] is None  # Informative.
    assert req["pass"] is (False if False in expected.values() else True)


def _write_rig(path, **fields):
    lines = [f"{k}: {json.dumps(v)}" for k, v in fields.items()]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_a_small_rig_fails_every_requirement_and_a_large_one_passes(thesis, tmp_path):
    reqs, _ = derive_requirements(thesis["series"], thesis["scenario"])
    small = load_rig(_write_rig(
        tmp_path / "small.yaml", name="desk-top hexapod", work_envelope=[0.05, 0.05, 1e-16],
        rotation_range_deg=[1e-18, 1e-18, 1.0], contact_force=500.0, speed=0.05, acceleration=10.0,
        positioning_accuracy=0.001, loop_rate=1000.0,
    ))
    checked = check_rig(reqs, small)
    assert set(checked) == REQUIREMENT_KEYS
    for key, r in checked.items():
        if key in ("shortest_contact_duration", "work_envelope_z", "rotation_range_x", "rotation_range_y"):
            continue  # Informative, or zero in this planar run.
        assert r["pass"] is False, key
    assert overall_pass(checked) is False
    large = load_rig(_write_rig(
        tmp_path / "large.yaml", work_envelope=[1.0, 1.0, 1.0], rotation_range_deg=[90, 90, 90],
        contact_force=1e5, speed=10.0, acceleration=1e4, positioning_accuracy=1e-6, loop_rate=1e6,
    ))
    checked = check_rig(reqs, large)
    assert all(r["pass"] is True for k, r in checked.items() if k != "shortest_contact_duration")
    assert overall_pass(checked) is True
    partial = check_rig(reqs, RigSpec(contact_force=1e5))
    assert [k for k, r in partial.items() if r["pass"] is not None] == ["peak_contact_force"]
    assert overall_pass(check_rig(reqs, RigSpec())) is None


def test_cli_report_with_a_failing_rig_and_options(run_copy, tmp_path, capsys):
    rig = _write_rig(tmp_path / "small.yaml", name="too small", contact_force=100.0, loop_rate=100.0)
    rc = main(["report", str(run_copy), "--rig", str(rig), "--safety-factor", "2", "--samples-per-contact", "40",
               "--accuracy-fraction", "0.2"])
    assert rc == 0
    out = capsys.readouterr().out
    assert "FAIL" in out and "report.html" in out
    req = json.loads((run_copy / "requirements.json").read_text())
    assert req["pass"] is False and req["rig"]["name"] == "too small"
    assert req["options"] == {"safety_factor": 2.0, "samples_per_contact": 40, "accuracy_fraction": 0.2}
    r = req["requirements"]
    assert r["peak_contact_force"]["pass"] is False and r["loop_rate"]["pass"] is False
    assert r["peak_probe_speed"]["pass"] is None  # Not in this rig file.
    F = np.linalg.norm(np.load(run_copy / "timeseries.npz")["contact_force_on_chaser_W"], axis=1).max()
    assert r["peak_contact_force"]["value"] == pytest.approx(2.0 * F)
    assert sorted(p.stem for p in (run_copy / "plots").iterdir()) == sorted(FIGURES)


# ---------------------------------------------------------------------------
# Bad input: exit code 2, one line, nothing written.


BAD_RIGS = {
    "unknown_key": ("contact_force: 4500\nmax_payload: 10\n", "max_payload"),
    "wrong_type": ("contact_force: lots\n", "contact_force"),
    "negative": ("speed: -0.1\n", "speed"),
    "wrong_length": ("work_envelope: [0.3, 0.3]\n", "work_envelope"),
    "not_a_list": ("rotation_range_deg: 30\n", "rotation_range_deg"),
    "not_yaml": ("contact_force: [4500\n", "not valid YAML"),
    "not_a_mapping": ("- 1\n- 2\n", "mapping"),
    "nan": ("loop_rate: .nan\n", "loop_rate"),
}


@pytest.mark.parametrize("case", sorted(BAD_RIGS))
def test_bad_rig_file_exits_2_with_one_line_and_writes_nothing(case, run_copy, tmp_path, capsys):
    text, named = BAD_RIGS[case]
    rig = tmp_path / f"{case}.yaml"
    rig.write_text(text)
    before = sorted(p.name for p in run_copy.iterdir())
    assert main(["report", str(run_copy), "--rig", str(rig)]) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("docksim: error:") and str(rig) in lines[0] and named in lines[0], lines[0]
    assert "Traceback" not in err
    assert sorted(p.name for p in run_copy.iterdir()) == before


def test_missing_rig_file_and_bad_options_exit_2(run_copy, tmp_path, capsys):
    before = sorted(p.name for p in run_copy.iterdir())
    cases = [
        (["--rig", str(tmp_path / "nope.yaml")], "nope.yaml"),
        (["--safety-factor", "0.5"], "--safety-factor"),
        (["--samples-per-contact", "0"], "--samples-per-contact"),
        (["--accuracy-fraction", "1.5"], "--accuracy-fraction"),
    ]
    for extra, named in cases:
        assert main(["report", str(run_copy), *extra]) == 2, extra
        lines = capsys.readouterr().err.strip().splitlines()
        assert len(lines) == 1 and named in lines[0], lines
    assert sorted(p.name for p in run_copy.iterdir()) == before


def test_not_a_run_folder_exits_2_and_writes_nothing(run_copy, tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["report", str(empty)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "not a run folder" in lines[0] and str(empty) in lines[0]
    assert list(empty.iterdir()) == []
    assert main(["report", str(tmp_path / "missing")]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    (run_copy / "timeseries.npz").write_bytes(b"not a zip file")
    before = sorted(p.name for p in run_copy.iterdir())
    assert main(["report", str(run_copy)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "timeseries.npz" in lines[0]
    assert sorted(p.name for p in run_copy.iterdir()) == before


# ---------------------------------------------------------------------------
# --no-report, and a run without contact.


def test_no_report_then_report_of_a_run_without_contact(tmp_path, capsys):
    out = tmp_path / "short"
    assert main(["numerical", "--out", str(out), "--no-progress", "--no-report", "--set", "duration=0.3"]) == 0
    assert not (out / "report.html").exists() and not (out / "plots").exists()
    assert not (out / "requirements.json").exists()
    assert main(["report", str(out)]) == 0
    req = json.loads((out / "requirements.json").read_text())
    assert req["contacts"] == []
    r = req["requirements"]
    for key in ("shortest_contact_duration", "loop_rate", "positioning_accuracy"):
        assert r[key]["value"] is None and r[key]["pass"] is None, key
    assert r["peak_contact_force"]["value"] == 0.0
    assert sorted(p.stem for p in (out / "plots").iterdir()) == sorted(FIGURES)
    assert "No contact" in (out / "report.html").read_text()


# ---------------------------------------------------------------------------
# The thesis's Chapter 6 findings, from the data.


def test_thesis_findings_alternating_sides_negative_axial_force_torque_about_z(thesis):
    s = thesis["series"]
    contacts = _contacts(s["t"], s["penetration"])
    assert len(contacts) >= 3
    # The side of each contact: the tip centre's y_D at the deepest penetration.
    sides = []
    for _, _, first, last in contacts:
        k = first + int(np.argmax(s["penetration"][first : last + 1]))
        sides.append(np.sign(s["probe_tip_in_drogue"][k, 1]))
    assert all(a == -b for a, b in zip(sides, sides[1:])), sides
    assert [r["side"] for r in thesis["requirements"]["contacts"]] == [("+y" if v > 0 else "−y") for v in sides]
    inside = s["penetration"] > 0.0
    F_C = s["contact_force_on_chaser_C"][inside]
    assert F_C[:, 0].max() <= 0.0 and F_C[:, 0].min() < -1000.0  # Always pushes the chaser back.
    assert np.abs(F_C[:, 2]).max() < 1e-6 * np.abs(F_C).max()  # No force out of the x–y plane.
    for key in ("contact_torque_on_chaser_C", "contact_torque_on_target_T"):
        tau = np.abs(s[key]).max(axis=0)
        assert tau[2] > 1000.0 and max(tau[0], tau[1]) < 1e-6 * tau[2], (key, tau)
    html = (thesis["out"] / "report.html").read_text()
    assert "alternating" in html and "only about z" in html


def test_lateral_coordinate_is_signed_radius_in_the_motion_plane():
    # Points in the plane through the drogue axis at 30° azimuth, on both sides.
    az = np.radians(30.0)
    r = np.array([0.05, -0.02, 0.01, -0.07])
    p = np.stack([np.linspace(0.0, 0.2, 4), r * np.cos(az), r * np.sin(az)], axis=1)
    s, u, planar = lateral_coordinate(p)
    assert planar
    np.testing.assert_allclose(u, [np.cos(az), np.sin(az)], atol=1e-12)
    np.testing.assert_allclose(s, r, atol=1e-15)
    p[1, 2] += 0.01  # Out of that plane: no longer planar, |s| is still the radius.
    s, _, planar = lateral_coordinate(p)
    assert not planar
    np.testing.assert_allclose(np.abs(s), np.hypot(p[:, 1], p[:, 2]))


def test_the_dynamic_requirements_follow_from_the_shortest_contact_and_check_a_datasheet(thesis, tmp_path):
    # docs/physics.md §6.2: e_HIL/e ≈ exp(5.57 τ/T_c); §6.3: a servo lags 2ζ/ω_n.
    reqs, _ = derive_requirements(thesis["series"], thesis["scenario"])
    dyn = dynamic_requirements(reqs, restitution_tolerance=0.05)
    T_c = reqs["shortest_contact_duration"]["value"] * 1e-3
    tau = dyn["loop_delay"]["value"] * 1e-3
    assert math.exp(5.57 * tau / T_c) == pytest.approx(1.05, rel=1e-12)
    assert 2 * 0.7 / (2 * math.pi * dyn["leg_bandwidth"]["value"]) == pytest.approx(tau, rel=1e-12)
    assert dyn["sensor_rate"]["value"] == pytest.approx(reqs["loop_rate"]["value"], rel=1e-12)
    assert thesis["requirements"]["requirements"]["loop_delay"]["value"] == pytest.approx(dyn["loop_delay"]["value"], rel=1e-12)
    good = load_rig(_write_rig(tmp_path / "vendor.yaml", leg_bandwidth_hz=2.0 * dyn["leg_bandwidth"]["value"],
                               loop_delay_s=0.5 * tau, sensor_rate_hz=2.0 * dyn["sensor_rate"]["value"]))
    assert all(r["pass"] is True for r in check_rig(dyn, good).values())
    slow = load_rig(_write_rig(tmp_path / "slow.yaml", leg_bandwidth_hz=100.0, loop_delay_s=2.8e-3, sensor_rate_hz=1000.0))
    assert [k for k, r in check_rig(dyn, slow).items() if r["pass"] is False] == ["loop_delay", "leg_bandwidth", "sensor_rate"]


def test_rig_example_file_loads_with_the_table_values():
    from docksim_drake.report.requirements import DEFAULT_RIG_FILE

    rig = load_rig(DEFAULT_RIG_FILE)
    assert rig.work_envelope == [0.3, 0.3, 0.3] and rig.rotation_range_deg == [30.0, 30.0, 30.0]
    assert (rig.contact_force, rig.speed, rig.positioning_accuracy, rig.loop_rate) == (4500.0, 0.1, 0.0003, 10000.0)
    assert rig.acceleration is None
    with pytest.raises(ScenarioError):
        load_rig(DEFAULT_RIG_FILE.parent / "no_such_rig.yaml")


def _same(a, b, where=""):
    """Equal JSON values: the same keys in the same order, text to the letter, numbers to 1e-9."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and list(a) == list(b), (where, list(a), list(b))
        for k in a:
            _same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{where}[{i}]")
    elif isinstance(a, float) and not isinstance(b, bool):
        assert b == pytest.approx(a, rel=1e-9, abs=1e-12), where
    else:
        assert a == b, (where, a, b)


def test_the_thesis_requirements_are_those_derived_before_the_steps(thesis):
    """derive_requirements as a row of small steps gives, on the thesis run, what the one
    long function gave (tests/data/thesis_requirements.json, written by it)."""
    reqs, table = derive_requirements(thesis["series"], thesis["scenario"])
    golden = json.loads((Path(__file__).parent / "data" / "thesis_requirements.json").read_text())
    _same(golden, json.loads(json.dumps({"requirements": reqs, "contacts": table})))


def test_a_flexible_probes_report_draws_its_tip_deflection_against_the_cantilevers_stiffness(tmp_path):
    """The flexible probe (docs/physics.md §10.1) on a lateral strike of the cone: the
    report adds the tip-deflection figure; the deflection is nil before the contact and,
    at its peak (a 13 ms contact, slow beside the probe's 664 Hz bending), the lateral
    force over the lateral deflection is the Euler-Bernoulli cantilever's 3EI/L³ to 5 %."""
    from docksim_drake.report.run_report import figure_names, tip_deflection_C
    from docksim_drake.run.run_record import load_run_folder

    out = tmp_path / "flexible"
    sets = ["probe.flexible={}", "simulator_config.integration_scheme=radau3", "simulator_config.accuracy=1e-5",
            "initial.axial_gap=0.002", "initial.lateral_offset=[0.1,0.0]", "duration=0.16"]  # fmt: skip
    assert main(["numerical", "--scenario", "Defaults", "--out", str(out), "--no-progress", "--no-preview", "--set", *sets]) == 0
    run = load_run_folder(out)
    assert "probe_tip_deflection" in figure_names(run) and (out / "plots" / "probe_tip_deflection.png").stat().st_size > 10_000
    assert "from where the straight probe would hold it" in (out / "report.html").read_text()
    d = tip_deflection_C(run)
    s = run.series
    first = int(np.argmax(s["penetration"] > 0.0))
    assert first > 0 and np.abs(d[:first]).max() < 1e-9
    k = int(np.argmax(np.abs(d[:, 1])))
    assert s["penetration"][k] > 0.0 and abs(d[k, 1]) > 1e-5
    f = run.scenario.probe.flexible
    I = math.pi * (f.outer_diameter**4 - f.inner_diameter**4) / 64.0
    stiffness = 3.0 * f.youngs_modulus * I / run.scenario.probe.length**3
    assert s["contact_force_on_chaser_C"][k, 1] / d[k, 1] == pytest.approx(stiffness, rel=0.05)


def test_the_meridian_plot_marks_each_shaft_contact_on_the_mouth_lip(tmp_path):
    """ShaftStrike (docs/physics.md §10.2): the shaft strikes the drogue's mouth lip three
    times; each contact's deepest point, as the meridian plot draws it, is on the lip: at
    the mouth plane (x_D = cylinder + cone length) and the mouth radius, to the lip's
    rounding."""
    from docksim_drake.report.html_report import lateral_coordinate
    from docksim_drake.report.run_report import shaft_contact_points
    from docksim_drake.report.requirements import probe_motion
    from docksim_drake.run.run_record import load_run_folder

    out = tmp_path / "shaft"
    assert main(["numerical", "--scenario", "ShaftStrike", "--out", str(out), "--no-progress", "--no-preview"]) == 0
    run = load_run_folder(out)
    summary = json.loads((out / "summary.json").read_text())
    _, u, _ = lateral_coordinate(probe_motion(run.series, run.scenario).p_DP_D)
    points = shaft_contact_points(run, u)
    assert len(points) == summary["shaft_contacts"]["impacts"] == 3
    drogue = run.scenario.drogue
    for x, rho in points:
        assert x == pytest.approx(drogue.cylinder_length + drogue.cone_length, abs=5e-3)
        assert abs(rho) == pytest.approx(drogue.mouth_radius, abs=5e-3)
