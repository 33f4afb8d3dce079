"""The thesis worst case through `docksim numerical`, checked against the thesis's
results (docs/physics.md, "The thesis worst case") and conservation laws, recomputed
from the written files."""

import csv
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from docksim_drake.cli.main import main
from docksim_drake.run.numerical_run import momentum, summarize, unpack_body_properties
from docksim_drake.run.runner import simulate
from docksim_drake.model.scenario import load_scenario, scenario_names

SUMMARY_KEYS = {
    "scenario", "status", "reason", "docked", "docking_time_s", "capture_time_s", "first_contact_time_s",
    "impacts", "zones_touched", "max_penetration_m", "peak_force_N", "peak_torque_Nm",
    "momentum_drift", "energy_J", "sim_time_s", "wall_time_s", "realtime_factor", "compile_time_s", "steps",
}
BODY_ARRAYS = ("position_W", "quaternion_W", "velocity_W", "angular_velocity_W")
CONTACT_ARRAYS = (
    "contact_point_W", "contact_force_on_chaser_W", "contact_force_on_chaser_C",
    "contact_torque_on_chaser_C", "contact_force_on_target_T", "contact_torque_on_target_T",
)


@pytest.fixture(scope="module")
def thesis_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("thesis")
    assert main(["numerical", "--out", str(out), "--no-progress"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    series = dict(np.load(out / "timeseries.npz"))
    return out, summary, series


def test_summary_has_exactly_the_documented_keys(thesis_run):
    _, summary, _ = thesis_run
    assert set(summary) == SUMMARY_KEYS
    for body in ("chaser", "target"):
        assert set(summary["peak_force_N"][body]) == {"x", "y", "z", "axial", "shear", "norm"}
        assert set(summary["peak_torque_Nm"][body]) == {"x", "y", "z", "norm"}
    assert set(summary["momentum_drift"]) == {"linear_Ns", "angular_Nms"}
    assert set(summary["energy_J"]) == {"initial_kinetic", "final_kinetic", "dissipated"}
    assert summary["scenario"] == "ThesisWorstCase"


def test_thesis_worst_case_docks_with_the_thesis_loads(thesis_run):
    _, s, _ = thesis_run
    assert s["status"] == "docked" and s["docked"] is True
    assert s["first_contact_time_s"] < s["capture_time_s"] < s["docking_time_s"] <= s["sim_time_s"]
    assert s["impacts"] >= 3  # Bounces inside the cone several times.
    chaser = s["peak_force_N"]["chaser"]
    assert chaser["axial"] == pytest.approx(1500.0, rel=0.15)
    assert chaser["shear"] == pytest.approx(4000.0, rel=0.15)
    for zone in ("cone", "cylinder_lip", "cylinder"):
        assert zone in s["zones_touched"]
    assert s["energy_J"]["dissipated"] >= 0.0
    assert s["energy_J"]["initial_kinetic"] == pytest.approx(0.5 * 350 * 0.1**2)


def test_motion_stays_in_the_xy_plane(thesis_run):
    _, s, series = thesis_run
    for body in ("chaser", "target"):
        assert np.max(np.abs(series[f"{body}_position_W"][:, 2])) < 1e-12
        assert np.max(np.abs(series[f"{body}_velocity_W"][:, 2])) < 1e-12
        assert np.max(np.abs(series[f"{body}_angular_velocity_W"][:, :2])) < 1e-12
    assert s["peak_force_N"]["chaser"]["z"] < 1e-6 * s["peak_force_N"]["chaser"]["norm"]
    for body in ("chaser", "target"):
        torque = s["peak_torque_Nm"][body]
        assert max(torque["x"], torque["y"]) < 1e-6 * torque["z"]  # Torques only about z.


def test_momentum_is_conserved_recomputed_from_the_timeseries(thesis_run):
    out, _, series = thesis_run
    scenario = load_scenario(name="ThesisWorstCase")
    mass, inertia = unpack_body_properties(series["body_properties"])  # As in the plant's Context ...
    for body in ("chaser", "target"):  # ... which holds the scenario's values.
        assert mass[body] == getattr(scenario, body).mass
        np.testing.assert_allclose(inertia[body], getattr(scenario, body).inertia, rtol=1e-15)
    P, H = momentum(series, mass, inertia)
    assert np.linalg.norm(P[-1] - P[0]) < 1e-9
    assert np.linalg.norm(H[-1] - H[0]) < 1e-7
    # Linear momentum is conserved at every sample, not only at the ends.
    assert np.max(np.linalg.norm(P - P[0], axis=1)) < 1e-9


def test_contacts_alternate_sides_and_push_the_chaser_back(thesis_run):
    _, _, series = thesis_run
    in_contact = series["penetration"] > 0
    starts = np.flatnonzero(in_contact & ~np.concatenate(([False], in_contact[:-1])))
    side = [np.sign(series["probe_tip_in_drogue"][k, 1]) for k in starts]
    cone_impacts = [sd for k, sd in zip(starts, side) if series["zone_names"][series["zone"][k]] == "cone"]
    assert len(cone_impacts) >= 2 and all(a != b for a, b in zip(cone_impacts, cone_impacts[1:]))
    F_C = series["contact_force_on_chaser_C"][in_contact]
    assert np.all(F_C[:, 0] <= 1e-9)  # Always pushed back along −x_C.


def test_timeseries_contract(thesis_run):
    out, s, series = thesis_run
    t = series["t"]
    n = len(t)
    assert t[0] == 0.0 and np.allclose(np.diff(t)[:-1], 1e-4) and 0 < t[-1] - t[-2] <= 1e-4 + 1e-12
    assert t[-1] == pytest.approx(s["sim_time_s"])
    for body in ("chaser", "target"):
        for name in BODY_ARRAYS:
            assert series[f"{body}_{name}"].shape == (n, 4 if name == "quaternion_W" else 3)
        np.testing.assert_allclose(np.linalg.norm(series[f"{body}_quaternion_W"], axis=1), 1.0, atol=1e-12)
    for name in CONTACT_ARRAYS + ("probe_tip_in_drogue",):
        assert series[name].shape == (n, 3)
    assert series["penetration"].shape == (n,) and series["zone"].shape == (n,)
    assert series["zone"].dtype.kind == "i"
    assert list(series["zone_names"][:1]) == ["none"]
    apart = series["penetration"] <= 0
    assert np.all(series["zone"][apart] == 0)
    assert np.all(series["contact_force_on_chaser_W"][apart] == 0)
    # Equal and opposite: the target's force, in W, is minus the chaser's.
    from docksim_drake.run.numerical_run import rotation_matrices

    R_WT = rotation_matrices(series["target_quaternion_W"])
    F_T_W = np.einsum("nij,nj->ni", R_WT, series["contact_force_on_target_T"])
    # (rtol: body-axis forces are interpolated between steps while the target turns.)
    np.testing.assert_allclose(F_T_W, -series["contact_force_on_chaser_W"], rtol=1e-5, atol=1e-6)
    assert s["max_penetration_m"] >= series["penetration"].max() > 0


def test_csv_has_the_same_columns(thesis_run):
    out, _, series = thesis_run
    with open(out / "timeseries.csv") as f:
        reader = csv.reader(f)
        header = next(reader)
        rows = sum(1 for _ in reader)
    assert rows == len(series["t"])
    assert header[0] == "t"
    assert "chaser_quaternion_W_w" in header and "contact_torque_on_target_T_z" in header and "zone" in header
    data = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1, max_rows=2000)
    np.testing.assert_allclose(data[:, header.index("chaser_position_W_x")], series["chaser_position_W"][:2000, 0], rtol=1e-9)


def test_no_temporary_files_left(thesis_run):
    out, _, _ = thesis_run
    assert not [p for p in os.listdir(out) if p.startswith(".")]


@pytest.mark.parametrize("name", scenario_names())
def test_every_named_scenario_runs(name):
    scenario = load_scenario(name=name, overrides=[("duration", 0.4)])
    run = simulate(scenario, name)
    s = summarize(run)
    assert s["status"] in ("docked", "escaped", "timeout")
    assert s["sim_time_s"] > 0 and len(run.samples["t"]) > 100


def test_ctrl_c_keeps_what_was_simulated(tmp_path):
    out = tmp_path / "interrupted"
    cmd = [
        sys.executable, "-m", "docksim_drake.cli.main", "numerical", "--out", str(out), "--no-progress",
        "--set", "stop_on_docking=false", "escape_distance=1000", "duration=150", "log_period=1e-3",
        "simulator_config.max_step_size=1e-4",
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stderr.readline().startswith("docksim numerical:")
    time.sleep(3.0)  # Well into the simulation (imports are done before that line).
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    assert 0 < summary["sim_time_s"] < 150
    series = np.load(out / "timeseries.npz")
    assert series["t"][-1] == pytest.approx(summary["sim_time_s"])
