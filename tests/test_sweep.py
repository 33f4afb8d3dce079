"""`docksim sweep` (docs/sweeps.md): parallel runs equal serial ones, locally and on a
dask cluster; a sweep killed by SIGINT resumes to completion; failed cases are rows;
refinement; the build-once runner in a sweep equals a rebuild; the report."""

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from docksim_drake.cli.main import main
from docksim_drake.run.numerical_run import summarize
from docksim_drake.run.runner import simulate
from docksim_drake.model.scenario import load_scenario
from docksim_drake.sweep.campaign import load_sweep_spec, run_sweep
from docksim_drake.sweep.models import MODELS, SweepModel, get_model, numerical_row, register_model
from docksim_drake.sweep.spec import cell_corners, disagree, initial_cases
from docksim_drake.sweep.store import SweepStore

ROOT = Path(__file__).resolve().parent.parent
NUMERICAL = ROOT / "diagrams" / "numerical.yaml"

# Short cases with an impact: the tip starts 0.5 mm above the drogue's base, on or near
# the axis, and bounces for 40 ms (as tests/test_runner.py's SHORT).
BOUNCE = """
set:
  initial.axial_gap: -0.1995
  duration: 0.04
  stop_on_docking: false
grid:
  initial.lateral_offset[0]: [-0.004, 0.0, 0.004]
  initial.closing_speed: [0.02, 0.03, 0.04]
"""
# Free flight across the docking threshold (R_p + 1 mm above the base) in 20 ms: docked
# or not depending on the start and the speed.
THRESHOLD = """
set:
  duration: 0.02
grid:
  initial.axial_gap: [-0.1995, -0.1985, -0.1975]
  initial.closing_speed: [0.01, 0.02, 0.03]
refine: 2
"""
# Columns that say where and how fast a case ran, not what it gave.
RUN_COLUMNS = {"wall_time_s", "sim_wall_time_s", "built", "worker", "finished_utc", "sweep_run"}


def write_spec(tmp_path, body: str, name="spec", base="Defaults") -> Path:
    path = tmp_path / f"{name}.yaml"
    path.write_text(f"base: {{file: {NUMERICAL}, name: {base}}}\n" + body)
    return path


def sweep(tmp_path, body, db_name, **kwargs):
    spec, _, text = load_sweep_spec(write_spec(tmp_path, body))
    db = tmp_path / db_name
    result = run_sweep(spec, db, base_text=text, progress=False, **kwargs)
    return spec, db, result


def results(db) -> dict:
    store = SweepStore(db)
    try:
        return {r["case_id"]: {k: v for k, v in r.items() if k not in RUN_COLUMNS} for r in store.rows()}
    finally:
        store.close()


@pytest.fixture(scope="module")
def serial_bounce(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("serial")
    spec, db, result = sweep(tmp, BOUNCE, "serial.sqlite", workers=1)
    assert result.status == "finished" and result.cases_run == 9 and result.failures == 0
    return spec, results(db)


def test_two_local_workers_give_exactly_the_serial_rows(tmp_path, serial_bounce):
    spec, serial = serial_bounce
    assert all(r["impacts"] >= 1 for r in serial.values())  # Real contact in every case.
    _, db, result = sweep(tmp_path, BOUNCE, "parallel.sqlite", workers=2)
    assert result.status == "finished" and result.executor == "2 local worker processes"
    assert results(db) == serial
    # Every case ran in a worker process, none in this one.  Which of the two takes which
    # case is up to them: each worker starts once and then takes cases as it frees up
    # (docs/sweeps.md "Execution"), so one that is ready first may take all nine.
    workers = {r["worker"] for r in SweepStore(db).rows()}
    assert 1 <= len(workers) <= 2 and str(os.getpid()) not in " ".join(workers)


def test_a_dask_local_cluster_on_loopback_gives_the_same_rows(tmp_path, serial_bounce):
    distributed = pytest.importorskip("distributed")
    _, serial = serial_bounce
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None, silence_logs=40) as cluster:
        _, db, result = sweep(tmp_path, BOUNCE, "dask.sqlite", scheduler=cluster.scheduler_address)
    assert result.status == "finished" and result.executor.startswith("dask scheduler tcp://127.0.0.1")
    assert results(db) == serial


def test_a_sweep_killed_by_sigint_and_rerun_completes_with_no_duplicate_and_no_missing_case(tmp_path):
    body = BOUNCE.replace("[-0.004, 0.0, 0.004]", "[-0.006, -0.004, -0.002, 0.0, 0.002, 0.004, 0.006]").replace(
        "[0.02, 0.03, 0.04]", "[0.02, 0.025, 0.03, 0.035, 0.04]")
    spec_file = write_spec(tmp_path, body, "killed")
    expected = {c.case_id for c in initial_cases(load_sweep_spec(spec_file)[0])}
    assert len(expected) == 35
    db = tmp_path / "out" / "sweep.sqlite"
    command = [sys.executable, "-m", "docksim_drake.cli.main", "sweep", str(spec_file), "--workers", "2", "--db", str(db), "--no-progress"]
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    done = 0
    while time.monotonic() < deadline and proc.poll() is None:
        if db.exists():
            try:
                with sqlite3.connect(db) as con:
                    done = con.execute("SELECT COUNT(*) FROM cases").fetchone()[0]
            except sqlite3.OperationalError:  # The table is not there yet.
                done = 0
            if done >= 4:
                break
        time.sleep(0.05)
    assert proc.poll() is None, "the sweep ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted" in err
    with sqlite3.connect(db) as con:
        first = {r[0] for r in con.execute("SELECT case_id FROM cases")}
        status = con.execute("SELECT status FROM sweeps").fetchall()
    assert 4 <= len(first) < 35 and first <= expected
    assert status == [("interrupted",)]
    # The rerun runs only the missing cases.
    rerun = subprocess.run(command, capture_output=True, text=True, timeout=180)
    assert rerun.returncode == 0, rerun.stderr
    with sqlite3.connect(db) as con:
        ids = [r[0] for r in con.execute("SELECT case_id FROM cases")]
        runs = con.execute("SELECT status, cases_run FROM sweeps ORDER BY id").fetchall()
    assert len(ids) == len(set(ids)) == 35 and set(ids) == expected
    assert runs == [("interrupted", len(first)), ("finished", 35 - len(first))]
    assert (db.parent / "report.html").is_file()


def test_a_failing_case_is_recorded_with_its_error_and_the_sweep_goes_on(tmp_path):
    # At y_D = 0.12 m the 25 mm tip would start inside the 133 mm mouth lip.
    body = "set: {duration: 0.05}\ngrid:\n  initial.lateral_offset[0]: [0.0, 0.12]\n"
    spec, db, result = sweep(tmp_path, body, "fail.sqlite", workers=1)
    assert result.status == "finished" and result.cases_run == 2 and result.failures == 1
    rows = {r["initial.lateral_offset[0]"]: r for r in SweepStore(db).rows()}
    bad = rows[0.12]
    assert bad["status"] == "invalid" and bad["docked"] is None
    assert bad["error"].startswith("initial: the probe tip starts") and "inside the drogue surface" in bad["error"]
    assert rows[0.0]["status"] == "timeout" and rows[0.0]["error"] is None
    # A rerun has nothing left to do: a recorded failure is not a missing case.
    again = run_sweep(spec, db, progress=False, workers=1)
    assert again.cases_run == 0 and again.cases_total == 2


def test_refinement_adds_points_only_in_cells_whose_corners_disagree(tmp_path):
    spec, db, result = sweep(tmp_path, THRESHOLD, "refine.sqlite", workers=1)
    rows = SweepStore(db).rows()
    point = lambda r: (json.loads(r["lattice"])[0], tuple(json.loads(r["lattice"])[1]))
    docked = {point(r): bool(r["docked"]) for r in rows}
    by_round = {k: [point(r) for r in rows if r["round"] == k] for k in range(3)}
    assert len(by_round[0]) == 9 and by_round[1] and by_round[2]
    assert len(set(docked)) == len(rows)  # One row per lattice point.
    candidates = [(i, j) for i in range(2) for j in range(2)]
    for level in (0, 1):
        split = [c for c in candidates if disagree([docked[p] for p in cell_corners(level, c)])]
        assert 0 < len(split) < len(candidates)
        for lvl, idx in by_round[level + 1]:
            fine = tuple(i * 2 ** (level + 1 - lvl) for i in idx)
            assert any(all(2 * c[k] <= fine[k] <= 2 * c[k] + 2 for k in range(2)) for c in split), (lvl, idx)
        children = [(2 * c[0] + a, 2 * c[1] + b) for c in split for a in (0, 1) for b in (0, 1)]
        assert all(p in docked for ch in children for p in cell_corners(level + 1, ch))
        candidates = children
    # The values: the grid's own and their bisections, quarter steps after two rounds.
    quarter = {round(-0.1995 + k * 0.00025, 12) for k in range(9)}
    assert {round(r["initial.axial_gap"], 12) for r in rows} <= quarter


def test_numbers_changed_in_the_context_equal_a_rebuild_in_a_sweep(tmp_path):
    """In-process, one runner serves every case of one structure (built once, reset per
    case) and its rows equal runs in diagrams built for each case; a law is a structure
    of its own."""
    body = BOUNCE.replace(
        "grid:\n  initial.lateral_offset[0]: [-0.004, 0.0, 0.004]\n  initial.closing_speed: [0.02, 0.03, 0.04]\n",
        "grid:\n  contact.damping: [thesis, hunt_crossley]\n  contact.stiffness: [5.0e8, 7.9e8]\n  chaser.mass: [300.0, 400.0]\n",
    )
    spec, db, result = sweep(tmp_path, body, "context.sqlite", workers=1)
    rows = SweepStore(db).rows()
    assert len(rows) == 8 and result.failures == 0
    # One runner per damping law (this process may hold the thesis law's already).
    built = {law: sum(r["built"] for r in rows if r["contact.damping"] == law) for law in ("thesis", "hunt_crossley")}
    assert built["hunt_crossley"] == 1 and built["thesis"] <= 1
    for r in rows:
        params = list(json.loads(r["params"]).items())
        scenario = load_scenario(NUMERICAL, "Defaults", [(p, v) for p, v in spec.set] + params)
        run = simulate(scenario)
        fresh = numerical_row(run, summarize(run))
        for key, value in fresh.items():
            if key != "sim_wall_time_s":
                assert r[key] == value, (key, params)


def test_the_sweep_command_writes_the_report_and_report_reads_the_database(tmp_path, capsys):
    spec_file = write_spec(tmp_path, THRESHOLD, "threshold")
    out = tmp_path / "out"
    assert main(["sweep", str(spec_file), "--workers", "1", "--out", str(out), "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "threshold: finished: 43 cases run now" in text
    summary = json.loads((out / "sweep_summary.json").read_text())
    rows = SweepStore(out / "sweep.sqlite").rows()
    k = sum(1 for r in rows if r["docked"])
    assert summary["capture"]["docked"] == k and summary["capture"]["cases"] == len(rows) == 43
    lo, hi = summary["capture"]["wilson95"]
    assert lo < k / len(rows) < hi
    html = (out / "report.html").read_text()
    assert "capture boundary" in html and f"{k} of {len(rows)}" in html
    assert (out / "plots" / "envelope_1.png").stat().st_size > 10_000
    # The worst docked case's scenario file runs to the same loads.
    worst = summary["worst_docked"]
    scenario = load_scenario(out / "worst_docked_case.yaml", "WorstDockedCase")
    s = summarize(simulate(scenario))
    assert s["docked"] and s["peak_force_N"]["chaser"]["norm"] == worst["peak_force_N"]["chaser"]["norm"]
    # docksim report DB rewrites it from the database alone.
    (out / "report.html").unlink()
    assert main(["report", str(out / "sweep.sqlite")]) == 0
    assert (out / "report.html").is_file() and "docked" in capsys.readouterr().out
    # A database of another spec is refused.
    other = write_spec(tmp_path, THRESHOLD.replace("refine: 2", "refine: 1"), "other")
    assert main(["sweep", str(other), "--db", str(out / "sweep.sqlite"), "--no-progress"]) == 2
    assert "holds the sweep of another spec" in capsys.readouterr().err


def test_a_model_with_a_reference_maps_its_errors_against_it(tmp_path):
    """The rig-fidelity machinery on a model whose reference is the numerical model on
    the same scenario: one reference row per distinct scenario, errors exactly zero."""
    numerical = get_model("numerical")
    register_model(SweepModel(**{**numerical.__dict__, "name": "numerical_vs_itself", "reference": "numerical"}))
    try:
        body = BOUNCE.replace("[-0.004, 0.0, 0.004]", "[-0.004, 0.004]").replace("[0.02, 0.03, 0.04]", "[0.03, 0.04]")
        spec_file = write_spec(tmp_path, body + "model: numerical_vs_itself\n")
        spec, _, text = load_sweep_spec(spec_file)
        db = tmp_path / "ref.sqlite"
        result = run_sweep(spec, db, base_text=text, workers=1, progress=False)
        store = SweepStore(db)
        cases, refs = store.rows("case"), store.rows("reference")
        assert result.failures == 0 and len(cases) == len(refs) == 4
        assert {r["reference_id"] for r in cases} == {r["case_id"] for r in refs}
        from docksim_drake.sweep.report import make_sweep_report

        report = make_sweep_report(db, tmp_path / "report")
        fidelity = report.summary["fidelity"]
        assert len(fidelity) == 4
        for f in fidelity:
            assert f["peak_force_error_pct"] == 0.0 and f["restitution_ratio"] == 1.0
        names = {p.name for p in report.plots}
        assert {"fidelity_peak_force_error_pct.png", "fidelity_restitution_ratio.png"} <= names
    finally:
        MODELS.pop("numerical_vs_itself")


def rig_fidelity_spec(tmp_path) -> Path:
    raw = yaml.safe_load((ROOT / "diagrams" / "sweeps" / "rig_fidelity.yaml").read_text())
    raw["base"]["file"] = str((ROOT / "diagrams" / "sweeps" / raw["base"]["file"]).resolve())
    raw["grid"] = {k: v[:2] for k, v in raw["grid"].items()}
    raw.setdefault("set", {})["duration"] = 0.3
    path = tmp_path / "rig_fidelity.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def test_rig_fidelity_runs_the_hil_model_against_the_numerical_reference(tmp_path):
    spec, _, text = load_sweep_spec(rig_fidelity_spec(tmp_path))
    db = tmp_path / "rig.sqlite"
    result = run_sweep(spec, db, base_text=text, workers=1, progress=False)
    store = SweepStore(db)
    cases, refs = store.rows("case"), store.rows("reference")
    assert result.status == "finished" and len(cases) == 4 and len(refs) == 1  # The rig's numbers do not change the reference.
    assert all(r["model"] == "hil" and r["loop_energy_J"] is not None for r in cases if r["status"] not in ("error", "invalid"))
    from docksim_drake.sweep.report import make_sweep_report

    report = make_sweep_report(db, tmp_path / "report")
    assert {"fidelity_docking_time_error_ms.png", "fidelity_loop_energy_J.png"} <= {p.name for p in report.plots}


def test_a_cut_impact_has_no_restitution_and_keeps_its_place():
    """docs/physics.md §4.3: an impact cut by the run (in contact at the first sample or
    at the last) has no restitution, a null entry in its place, so that entry k is impact
    k in the numerical row as in the HIL's.  (The sweep's own copy used to drop cut
    impacts: this run's row said [0.5], one entry for three impacts, and its "first
    impact" was the second.)"""
    import types

    import numpy as np

    from docksim_drake.physics.events import contact_onsets, impact_restitutions
    from docksim_drake.physics.relative_kinematics import CONTACT_GEOMETRY as G

    # Penetration and its rate at 12 samples: in contact from the start, one complete
    # impact (closing at 0.2 m/s, opening at 0.1 m/s), in contact at the end.
    pen = np.array([1e-5, 0.0, 0.0, 1e-5, 2e-5, 1e-5, 0.0, 0.0, 0.0, 1e-5, 2e-5, 3e-5])
    rate = np.array([-0.1, -0.1, 0.2, 0.2, 0.0, -0.1, -0.1, 0.0, 0.3, 0.3, 0.3, 0.3])
    t = np.linspace(0.0, 0.011, len(pen))
    assert impact_restitutions(t, pen, rate) == [None, pytest.approx(0.5), None]

    g = np.zeros((len(t), G.size))
    g[:, G["penetration"]], g[:, G["penetration_rate"]] = pen, rate
    axes = {a: 0.0 for a in ("x", "y", "z", "axial", "shear", "norm")}
    summary = {"status": "timeout", "docked": False, "docking_time_s": None, "capture_time_s": None,
               "first_contact_time_s": 0.0, "impacts": contact_onsets(pen), "zones_touched": [], "max_penetration_m": 3e-5,
               "peak_force_N": {b: axes for b in ("chaser", "target")}, "peak_torque_Nm": {b: {"norm": 0.0} for b in ("chaser", "target")},
               "energy_J": {"dissipated": 0.0}, "sim_time_s": float(t[-1]), "steps": len(t), "wall_time_s": 0.0}
    row = numerical_row(types.SimpleNamespace(t_step=t, geometry_step=g, message=""), summary)
    e = json.loads(row["restitution"])
    assert len(e) == row["impacts"] == 3 and e[0] is None and e[1] == pytest.approx(0.5) and e[2] is None


def test_a_reference_scenario_shares_no_section_with_its_case():
    """The sweep's reference scenario is `numerical_part`, a deep copy (docs/sweeps.md,
    "Models"): changing it leaves the HIL case's scenario as it was.  (The sweep's shallow
    twin handed the reference the case's own sections.)"""
    from docksim_drake.model.hil_scenario import load_hil_scenario, numerical_part
    from docksim_drake.sweep.models import resolve

    entry = get_model("hil")
    assert resolve(entry.to_reference) is numerical_part
    hil = load_hil_scenario(name="DefaultThesis")
    reference = resolve(entry.to_reference)(hil)
    assert type(reference).__name__ == "NumericalScenario" and reference.chaser == hil.chaser
    mass, inertia = hil.chaser.mass, list(hil.chaser.inertia)
    reference.chaser.mass *= 2.0
    reference.chaser.inertia[0] += 1.0
    assert hil.chaser.mass == mass and list(hil.chaser.inertia) == inertia


CAPTURE = """
set:
  initial.axial_gap: -0.15
  duration: 3.0
grid:
  initial.closing_speed: [0.02, 0.0285, 0.1]
"""


def test_with_latches_the_report_tells_captured_from_docked_not_captured_and_the_rest(tmp_path, capsys):
    """HeadOnCapture's latches (docs/physics.md §10.3) at three closing speeds: 0.1 m/s is
    captured, 28.5 mm/s docks and rebounds before they close (between 27.4 and
    29.3 mm/s), 20 mm/s is turned back by their 25 N before the tip docks."""
    from docksim_drake.sweep.report import outcome_groups

    spec_file = write_spec(tmp_path, CAPTURE, "latches", base="HeadOnCapture")
    out = tmp_path / "out"
    assert main(["sweep", str(spec_file), "--workers", "1", "--out", str(out), "--no-progress"]) == 0
    assert "captured              1/3 = 33.3 % (1 docked, not captured; 0 escaped)" in capsys.readouterr().out
    rows = SweepStore(out / "sweep.sqlite").rows()
    by_speed = {json.loads(r["params"])["initial.closing_speed"]: r for r in rows}
    assert [by_speed[v]["status"] for v in (0.02, 0.0285, 0.1)] == ["timeout", "docked", "captured"]
    summary = json.loads((out / "sweep_summary.json").read_text())
    assert summary["capture"]["docked"] == 2 and summary["latched"]["captured"] == 1 and summary["latched"]["docked_not_captured"] == 1
    spec, _, _ = load_sweep_spec(spec_file)
    groups = {label: [json.loads(r["params"])["initial.closing_speed"] for r in group] for label, _, _, group in outcome_groups(spec, rows)}
    assert groups == {"captured": [0.1], "docked, not captured": [0.0285], "escaped": [], "not docked": [0.02]}
    html = (out / "report.html").read_text()
    assert "captured (latches closed)" in html and "1 of 3: 33.3 %" in html
    assert (out / "plots" / "envelope_1.png").stat().st_size > 10_000
