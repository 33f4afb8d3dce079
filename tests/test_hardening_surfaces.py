"""Malformed and hostile inputs on the HIL, sweep, report, view and bench surfaces
(README, "When things go wrong"): each row is refused with exit code 2, one line on
stderr that names the field, option or file, no traceback, nothing created, and every
file given as an input unchanged byte for byte (hashed before and after).

The CLI runs in-process (`docksim_drake.cli.main.main`), as in tests/test_malformed_inputs.py.
The valid folders the rows tamper with (a numerical run, a HIL run, a sweep database)
are made once per module and copied into each row's own folder."""

import hashlib
import json
import os
import shutil
import sqlite3
from pathlib import Path

import numpy as np
import pytest

from docksim_drake.cli.main import main
from docksim_drake.core.resources import data_path

HIL_FILE = str(data_path("diagrams", "hil.yaml"))
SWEEP_SPEC = data_path("diagrams", "sweeps/monte_carlo.yaml")
SHORT_HIL = ["--set", "duration=0.05"]
NUMERICAL_FILE = str(data_path("diagrams", "numerical.yaml"))
SPEC_HEAD = f"base: {{file: {NUMERICAL_FILE}, name: Defaults}}\nset: {{duration: 0.05}}\n"
SPEC_DRAWS = "samples: 2\nseed: 1\ndistributions:\n  initial.closing_speed: !Uniform {min: 0.05, max: 0.15}\n"
SPEC_GRID = "grid:\n  initial.closing_speed: [0.05, 0.1]\n"


# ---------------------------------------------------------------------------
# Valid folders, made once.


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    root = tmp_path_factory.mktemp("made")
    quiet = ["--no-progress", "--no-report", "--no-preview"]
    assert main(["numerical", "--out", str(root / "ref"), *quiet, "--set", "duration=0.3"]) == 0
    assert main(["numerical", "--scenario", "HeadOn", "--out", str(root / "headon"), *quiet, "--set", "duration=0.05"]) == 0
    assert main(["hil", "--out", str(root / "hil"), "--reference", str(root / "ref"), "--no-progress", "--no-report",
                 "--no-recording", "--set", "duration=0.3"]) == 0  # fmt: skip
    (root / "spec.yaml").write_text(SPEC_HEAD + SPEC_DRAWS)
    assert main(["sweep", str(root / "spec.yaml"), "--out", str(root / "sweep"), "--workers", "1", "--no-progress"]) == 0
    return root


def copy(made: Path, work: Path, name: str) -> Path:
    shutil.copytree(made / name, work / name)
    return work / name


def tamper_json(name, change):
    def tamper(folder: Path):
        f = folder / name
        data = json.loads(f.read_text())
        out = change(data)
        f.write_text(json.dumps(data if out is None else out))

    return tamper


def tamper_npz(key, change):
    def tamper(folder: Path):
        arrays = dict(np.load(folder / "timeseries.npz"))
        if change is None:
            arrays.pop(key)
        else:
            arrays[key] = change(arrays[key])
        np.savez(folder / "timeseries.npz", **arrays)

    return tamper


def write(name, data):
    def tamper(folder: Path):
        (folder / name).write_bytes(data if isinstance(data, bytes) else data.encode())

    return tamper


def reference(tamper, name="ref", *extra):
    """`docksim hil --reference` a copy of the numerical run `name`, tampered."""

    def setup(work: Path, made: Path):
        folder = copy(made, work, name)
        tamper(folder)
        return ["--reference", str(folder), *SHORT_HIL, *extra]

    return setup


def untouched(folder: Path):
    return None


# (command, id, setup(work, made) → arguments, what the one line must contain)
REFERENCE_ROWS = [
    ("hil", "ref-summary-5", reference(write("summary.json", "5")), "summary.json: must be a JSON object"),
    ("hil", "ref-summary-list", reference(write("summary.json", "[]")), "summary.json: must be a JSON object"),
    ("hil", "ref-summary-empty", reference(write("summary.json", "{}")), "summary.json: no key 'scenario'"),
    ("hil", "ref-summary-no-steps", reference(tamper_json("summary.json", lambda s: s.pop("steps") and None)), "summary.json: no key 'steps'"),
    ("hil", "ref-summary-not-json", reference(write("summary.json", "{nope")), "summary.json: not valid JSON"),
    ("hil", "ref-status-bogus", reference(tamper_json("summary.json", lambda s: s.update(status="flying"))), "summary.json: status must be one of"),
    ("hil", "ref-status-diverged", reference(tamper_json("summary.json", lambda s: s.update(status="diverged", reason="energy"))), "the reference run ended diverged"),
    ("hil", "ref-status-interrupted", reference(tamper_json("summary.json", lambda s: s.update(status="interrupted"))), "the reference run ended interrupted"),
    ("hil", "ref-npz-truncated", reference(lambda f: (f / "timeseries.npz").write_bytes((f / "timeseries.npz").read_bytes()[:1000])), "timeseries.npz: cannot read"),
    ("hil", "ref-npz-not-zip", reference(write("timeseries.npz", b"not a zip")), "timeseries.npz: cannot read"),
    ("hil", "ref-tip-n-by-2", reference(tamper_npz("probe_tip_in_drogue", lambda a: a[:, :2])), "array 'probe_tip_in_drogue' must have shape"),
    ("hil", "ref-no-penetration-rate", reference(tamper_npz("penetration_rate", None)), "no array 'penetration_rate'"),
    ("hil", "ref-penetration-text", reference(tamper_npz("penetration", lambda a: a.astype(str))), "array 'penetration' must hold floating-point numbers"),
    ("hil", "ref-tip-nan", reference(tamper_npz("probe_tip_in_drogue", lambda a: np.where(np.arange(len(a))[:, None] >= 10, np.nan, a))), "holds non-finite samples"),
    ("hil", "ref-time-reversed", reference(tamper_npz("t", lambda t: t[::-1].copy())), "array 't' must increase strictly"),
    ("hil", "ref-no-scenario", reference(lambda f: (f / "scenario.yaml").unlink()), "not a run folder: no scenario.yaml"),
    ("hil", "ref-scenario-broken", reference(write("scenario.yaml", "X: {chaser: 5}\n")), "scenario.yaml: X.chaser: expected a mapping"),
    ("hil", "ref-another-scenario", reference(untouched, "headon"), "the reference's initial differs from the HIL scenario's"),
    ("hil", "ref-another-mass", reference(untouched, "ref", "--set", "chaser.mass=400"), "the reference's chaser differs"),
    ("hil", "ref-a-hil-folder", reference(untouched, "hil"), "a HIL run folder, not a numerical reference"),
    ("hil", "ref-a-file", lambda work, made: ["--reference", str(SWEEP_SPEC), *SHORT_HIL], "--reference: "),
]

def sets(*items: str):
    return lambda work, made: ["--set", *items, "duration=0.05"]


LAB_ROWS = [
    ("hil", "lab-translation-nan", sets("rig.lab.X_LS.translation=[.nan, 0, 0]"), "rig.lab.X_LS.translation[0]: must be a finite number"),
    ("hil", "lab-translation-inf", sets("rig.lab.X_LH.translation=[0, .inf, 0]"), "rig.lab.X_LH.translation[1]: must be a finite number"),
    ("hil", "lab-translation-far", sets("rig.lab.X_PlP.translation=[1e4, 0, 0]"), "rig.lab.X_PlP.translation: must lie within 100 m of Pl's origin"),
    ("hil", "lab-rpy-nan", sets("rig.lab.X_LS.rotation=!Rpy {deg: [.nan, 0, 0]}"), "rig.lab.X_LS.rotation.deg[0]: must be a finite number"),
    ("hil", "lab-angle-axis-zero", sets("rig.lab.X_SD.rotation=!AngleAxis {angle_deg: 5, axis: [0, 0, 0]}"), "rig.lab.X_SD.rotation.axis: must be a non-zero direction"),
    ("hil", "lab-angle-axis-nan", sets("rig.lab.X_SD.rotation=!AngleAxis {angle_deg: .nan, axis: [0, 0, 1]}"), "rig.lab.X_SD.rotation.angle_deg: must be a finite number"),
    ("hil", "lab-base-frame", sets("rig.lab.X_LH.base_frame=table"), "rig.lab.X_LH.base_frame: not supported ('table'): this pose is always in its parent frame L"),
    ("hil", "lab-uniform", sets("rig.lab.X_LS.rotation=!Uniform {}"), "rig.lab.X_LS.rotation: !Uniform is a random value"),
]

def default_rig(*items: str):
    return lambda work, made: ["--scenario", "DefaultThesis", "--set", *items, "duration=0.05"]


RESOURCE_ROWS = [
    ("hil", "rate-1e9", sets("rig.rate_hz=1e9"), "rig.rate_hz: 0.05 s at rig.rate_hz 1e+09 Hz is 5e+07 loop steps; at most 5e+05"),
    ("hil", "rate-1e7-long", lambda work, made: ["--set", "rig.rate_hz=1e7", "duration=1"], "rig.rate_hz: 1 s at rig.rate_hz 1e+07 Hz"),
    ("hil", "duration-long", lambda work, made: ["--set", "duration=100"], "duration: 100 s at rig.rate_hz 10000 Hz is 1e+06 loop steps"),
    ("hil", "rate-100", sets("rig.rate_hz=100", "log_period=0.01"), "rig.rate_hz: 100 Hz cannot sample the contact"),
    ("hil", "rate-1000", sets("rig.rate_hz=1000", "log_period=0.001"), "at least 3165 Hz"),
    ("hil", "sensor-rate-1e9", default_rig("rig.sensor.sample_rate_hz=1e9"), "rig.sensor.sample_rate_hz: 1e+09 Hz is faster than the loop"),
    ("hil", "sensor-rate-tiny", default_rig("rig.sensor.sample_rate_hz=1e-3"), "rig.sensor.sample_rate_hz: 0.001 Hz cannot sample the contact"),
    ("hil", "sensor-rate-100", default_rig("rig.sensor.sample_rate_hz=100"), "rig.sensor.sample_rate_hz: 100 Hz cannot sample the contact"),
    ("hil", "command-latency-1e9", sets("rig.latency.command_samples=1000000000"), "rig.latency.command_samples: must be at most 10000 loop samples"),
    ("hil", "measurement-latency-2e4", default_rig("rig.latency.measurement_samples=20000"), "rig.latency.measurement_samples: must be at most 10000"),
    ("hil", "fk-iterations-1e13", default_rig("rig.hexapod.fk_max_iterations=10000000000000"), "rig.hexapod.fk_max_iterations: must be in 1..100"),
    ("hil", "fk-iterations-0", default_rig("rig.hexapod.fk_max_iterations=0"), "rig.hexapod.fk_max_iterations:"),
]

def spec(body, head=SPEC_HEAD, *extra):
    """`docksim sweep` of a spec file holding `head` + `body` (text or bytes)."""

    def setup(work: Path, made: Path):
        data = body if isinstance(body, bytes) else (head + body).encode()
        (work / "spec.yaml").write_bytes(data)
        return [str(work / "spec.yaml"), "--workers", "1", "--no-progress", *extra]

    return setup


def with_db(make_db, *extra):
    """`docksim sweep` of the module's spec with --db a file made by make_db(work, made)."""

    def setup(work: Path, made: Path):
        (work / "spec.yaml").write_text(SPEC_HEAD + SPEC_DRAWS)
        db = make_db(work, made)
        return [str(work / "spec.yaml"), "--db", str(db), "--workers", "1", "--no-progress", *extra]

    return setup


def foreign_sqlite(work: Path, made: Path) -> Path:
    db = sqlite3.connect(work / "foreign.db")
    db.execute("CREATE TABLE notes (text TEXT)")
    db.execute("INSERT INTO notes VALUES ('mine')")
    db.commit()
    db.close()
    return work / "foreign.db"


def made_db(work: Path, made: Path) -> Path:
    shutil.copy(made / "sweep" / "sweep.sqlite", work / "db.sqlite")
    return work / "db.sqlite"


LONG = "n" * 300

SPEC_ROWS = [
    # Not UTF-8 (class 6).
    ("sweep", "spec-latin-1-comment", spec(("# caf\xe9\n" + SPEC_HEAD + SPEC_DRAWS).encode("latin-1")), "spec.yaml: not UTF-8 text (byte 5): not a sweep spec"),
    ("sweep", "spec-binary", spec(bytes(range(256)) * 4), "spec.yaml: not UTF-8 text"),
    ("sweep", "spec-nul", spec((SPEC_HEAD + SPEC_DRAWS + "\x00").encode()), "spec.yaml: holds a NUL character"),
    ("sweep", "spec-two-documents", spec(SPEC_DRAWS + "---\n" + SPEC_DRAWS), "spec.yaml: holds more than one YAML document"),
    ("sweep", "spec-deep", spec(SPEC_DRAWS + "description: " + "[" * 70 + "]" * 70 + "\n"), "nested deeper than 64 levels"),
    # Duplicate keys (class 13).
    ("sweep", "spec-two-grids", spec(SPEC_GRID + "grid:\n  initial.closing_speed: [0.07, 0.2]\n"), "spec.yaml: duplicate field 'grid'"),
    ("sweep", "spec-path-twice", spec("grid:\n  initial.closing_speed: [0.05, 0.1]\n  initial.closing_speed: [0.2, 0.3]\n"), "grid.initial.closing_speed: duplicate key"),
    ("sweep", "spec-path-twice-spelled-apart", spec("grid:\n  initial.lateral_offset[0]: [0.0, 0.01]\n  initial.lateral_offset.0: [0.02, 0.03]\n"), "grid.initial.lateral_offset.0: is the path 'initial.lateral_offset[0]' again"),
    ("sweep", "spec-distribution-twice", spec(SPEC_DRAWS + "  initial.closing_speed: !Uniform {min: 0.1, max: 0.2}\n"), "distributions.initial.closing_speed: duplicate key"),
    ("sweep", "spec-set-twice", spec(SPEC_DRAWS, f"base: {{file: {NUMERICAL_FILE}, name: Defaults}}\nset: {{duration: 0.05, duration: 1}}\n"), "set.duration: duplicate key"),
    ("sweep", "spec-base-twice", spec(SPEC_DRAWS, f"base: {{file: {NUMERICAL_FILE}, name: Defaults, name: HeadOn}}\n"), "base.name: duplicate key"),
    ("sweep", "spec-min-twice", spec("samples: 2\nseed: 1\ndistributions:\n  initial.closing_speed: !Uniform {min: 0.05, min: 0.1, max: 0.15}\n"), "min: duplicate key"),
    # Size (class 7).
    ("sweep", "spec-samples-1e9", spec(SPEC_DRAWS.replace("samples: 2", "samples: 1000000000")), "samples: the spec expands to 1e+09 cases"),
    ("sweep", "spec-grid-1000-cubed", spec("grid:\n" + "".join(f"  {p}: [{', '.join(str(i * 1e-4) for i in range(1000))}]\n" for p in ("initial.closing_speed", "initial.lateral_offset[0]", "initial.lateral_offset[1]"))), "grid: the spec expands to 1e+09 cases (1000 × 1000 × 1000 grid points × 1 samples)"),
    ("sweep", "spec-refine-1e6", spec(SPEC_GRID + "refine: 1000000\n"), "refine: must be at most 10 rounds"),
    ("sweep", "spec-too-large", spec(SPEC_DRAWS + "description: |\n" + ("  " + "x" * 98 + "\n") * 11000), "spec.yaml: is 1.1 MB; a sweep spec may be at most 1 MB"),
]

SWEEP_ROWS = [
    # A refused sweep leaves nothing (class 8) and a refused --db is unchanged (class 9).
    ("sweep", "scheduler-malformed", spec(SPEC_DRAWS, SPEC_HEAD, "--dask-scheduler", "nonsense://x"), "--dask-scheduler: cannot connect to nonsense://x"),
    ("sweep", "scheduler-malformed-with-db", with_db(made_db, "--dask-scheduler", "nonsense://x"), "--dask-scheduler: cannot connect"),
    ("sweep", "scheduler-dead", spec(SPEC_DRAWS, SPEC_HEAD, "--dask-scheduler", "tcp://127.0.0.1:1"), "--dask-scheduler: cannot connect to tcp://127.0.0.1:1"),  # 20 s: dask's timeout.
    ("sweep", "db-foreign-sqlite", with_db(foreign_sqlite), "foreign.db: an SQLite file, but not a docksim sweep database"),
    ("sweep", "db-not-sqlite", with_db(lambda work, made: _text_file(work / "x.db", "hello")), "x.db: not an SQLite file"),
    ("sweep", "db-of-another-spec", lambda work, made: [*spec(SPEC_DRAWS.replace("samples: 2", "samples: 3"))(work, made), "--db", str(made_db(work, made))], "holds the sweep of another spec"),
    ("sweep", "db-not-a-sweeps-table", with_db(lambda work, made: _drop_table(made_db(work, made), "sweeps")), "an SQLite file, but not a docksim sweep database"),
    # Locations and numbers at the edges (class 10).
    ("sweep", "out-name-too-long", spec(SPEC_DRAWS, SPEC_HEAD, "--out", LONG), "argument --out: holds a name of 300 bytes"),
    ("sweep", "db-name-too-long", spec(SPEC_DRAWS, SPEC_HEAD, "--db", LONG + ".sqlite"), "argument --db: holds a name of 307 bytes"),
    ("sweep", "spec-name-too-long", lambda work, made: [LONG + ".yaml"], "argument SPEC.yaml: holds a name of 305 bytes"),
    ("sweep", "workers-beyond-c-int", spec(SPEC_DRAWS, SPEC_HEAD, "--workers", str(2**70)), "--workers: must be at least 1 and at most 1024"),
    ("sweep", "workers-2000", spec(SPEC_DRAWS, SPEC_HEAD, "--workers", "2000"), "--workers: must be at least 1 and at most 1024"),
    ("hil", "hil-out-name-too-long", lambda work, made: ["--out", f"{LONG}/run"], "argument --out: holds a name of 300 bytes"),
    ("hil", "hil-reference-name-too-long", lambda work, made: ["--reference", LONG], "argument --reference: holds a name of 300 bytes"),
    ("hil", "hil-path-too-long", lambda work, made: ["--out", "/".join(["d" * 200] * 25)], "argument --out: is 5024 bytes long"),
    ("report", "report-name-too-long", lambda work, made: [LONG], "argument RUN_DIR|DB: holds a name of 300 bytes"),
    ("view", "view-name-too-long", lambda work, made: [LONG], "argument RUN_DIR: holds a name of 300 bytes"),
    ("view", "view-port-beyond-c-int", lambda work, made: [str(copy(made, work, "ref")), "--port", str(2**70)], "--port: must be in 0..65535"),
    ("view", "view-a-file", lambda work, made: [str(SWEEP_SPEC)], "RUN_DIR: no recording.html"),
    ("bench", "bench-out-name-too-long", lambda work, made: ["--out", LONG + ".json"], "argument --out: holds a name of 305 bytes"),
    ("bench", "bench-repeat-1e12", lambda work, made: ["--repeat", "1000000000000"], "--repeat: must be at least 1 and at most 1000"),
    ("bench", "bench-scenario-file-not-utf8", lambda work, made: [(work / "s.yaml").write_bytes(b"Bad: {duration: 1} # \xe9\n") and "--scenario-file", str(work / "s.yaml"), "--scenario", "Bad"], "s.yaml: not UTF-8 text"),
    ("bench", "bench-scenario-file-too-long", lambda work, made: ["--scenario-file", LONG], "argument --scenario-file: holds a name of 300 bytes"),
]


def _text_file(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def _drop_table(db_file: Path, table: str) -> Path:
    db = sqlite3.connect(db_file)
    db.execute(f"DROP TABLE {table}")
    db.commit()
    db.close()
    return db_file


def hil_folder(tamper):
    """`docksim report` of a copy of the HIL run folder, tampered."""

    def setup(work: Path, made: Path):
        folder = copy(made, work, "hil")
        tamper(folder)
        return [str(folder)]

    return setup


def hil_block(change):
    """`docksim report` of a copy of the HIL run folder whose summary.json's `hil` block
    `change` edits in place."""
    return hil_folder(tamper_json("summary.json", lambda s: change(s["hil"]) and None))


HIL_REPORT_ROWS = [
    ("report", "hil-interlock-without-time", hil_block(lambda h: h.update(interlock={"reason": "contact_force", "value": 5000.0, "limit": 4500.0})), "summary.json: no key hil.interlock.time_s"),
    ("report", "hil-interlock-a-number", hil_block(lambda h: h.update(interlock=3)), "summary.json: hil.interlock must be an object"),
    ("report", "hil-restitution-text", hil_block(lambda h: h["restitution"].update(hil=["high"])), "summary.json: hil.restitution.hil[0] must be a finite number or null"),
    ("report", "hil-restitution-not-a-list", hil_block(lambda h: h["restitution"].update(reference=0.9)), "summary.json: hil.restitution.reference must be a list"),
    ("report", "hil-timing-incomplete", hil_block(lambda h: h.update(timing={"steps": 3})), "summary.json: no key hil.timing.overruns"),
    ("report", "hil-timing-histogram-text", hil_block(lambda h: h.update(timing={"steps": 3, "overruns": 0, "p50_us": 1.0, "p99_us": 2.0, "max_us": 3.0, "histogram": {"edges_us": ["a"], "counts": [1]}})), "hil.timing.histogram.edges_us[0] must be a finite number"),
    ("report", "hil-block-a-list", hil_folder(tamper_json("summary.json", lambda s: s.update(hil=[1, 2]))), "summary.json: hil must be an object"),
    ("report", "hil-rate-text", hil_block(lambda h: h.update(rate_hz="fast")), "summary.json: hil.rate_hz must be a finite number"),
    ("report", "hil-no-loop-energy", hil_block(lambda h: h.pop("loop_energy_J")), "summary.json: no key hil.loop_energy_J"),
    ("report", "hil-faults-not-a-list", hil_block(lambda h: h.update(faults={"kind": "nan_sample"})), "summary.json: hil.faults must be a list"),
    ("report", "hil-fault-caught-without-reason", hil_block(lambda h: h.update(faults=[{"kind": "nan_sample", "caught": {"time_s": 0.1}}])), "no key hil.faults[0].caught.reason"),
    ("report", "hil-compensation-without-mode", hil_block(lambda h: h.update(compensation={})), "summary.json: no key hil.compensation.mode"),
    ("report", "hil-contact-point-error-text", hil_block(lambda h: h.update(contact_point_error_m="small")), "hil.contact_point_error_m must be an object"),
    ("report", "hil-comparison-a-list", hil_folder(write("comparison.json", "[1, 2]")), "comparison.json: must be a JSON object"),
    ("report", "hil-comparison-not-json", hil_folder(write("comparison.json", "{nope")), "comparison.json: not valid JSON"),
    ("report", "hil-comparison-passed-text", hil_folder(tamper_json("comparison.json", lambda c: c.update(passed="yes"))), "comparison.json: passed must be true or false"),
    ("report", "hil-comparison-checks-a-list", hil_folder(tamper_json("comparison.json", lambda c: c.update(checks=[True]))), "comparison.json: checks must be an object of true/false"),
    ("report", "hil-leg-length-n-by-5", hil_folder(tamper_npz("leg_length", lambda a: a[:, :5])), "timeseries.npz: array 'leg_length' must have shape"),
    ("report", "hil-no-loop-energy-array", hil_folder(tamper_npz("loop_energy", None)), "timeseries.npz: no array 'loop_energy'"),
    ("report", "hil-wrench-text", hil_folder(tamper_npz("measured_wrench_S", lambda a: a.astype(str))), "array 'measured_wrench_S' must hold floating-point numbers"),
    ("report", "hil-zone-float", hil_folder(tamper_npz("estimated_contact_zone", lambda a: a.astype(float))), "array 'estimated_contact_zone' must hold whole numbers"),
    ("report", "hil-tip-cmd-short", hil_folder(tamper_npz("probe_tip_in_drogue_cmd", lambda a: a[:-1])), "array 'probe_tip_in_drogue_cmd' must have shape"),
]

def tampered_db(*sql: str):
    """`docksim report` of a copy of the module's sweep database after `sql`."""

    def setup(work: Path, made: Path):
        db_file = made_db(work, made)
        db = sqlite3.connect(db_file)
        for statement in sql:
            db.execute(statement)
        db.commit()
        db.close()
        return [str(db_file)]

    return setup


DB_REPORT_ROWS = [
    ("report", "db-spec-json-malformed", tampered_db("UPDATE sweeps SET spec_json = '{nope'"), "sweeps row 1: spec_json is not valid JSON"),
    ("report", "db-spec-json-empty", tampered_db("UPDATE sweeps SET spec_json = '{}'"), "sweeps row 1: spec_json.name: must be text"),
    ("report", "db-spec-json-a-list", tampered_db("UPDATE sweeps SET spec_json = '[1]'"), "sweeps row 1: spec_json: must be a JSON object"),
    ("report", "db-spec-json-null", tampered_db("UPDATE sweeps SET spec_json = NULL"), "sweeps row 1: spec_json must be JSON text"),
    ("report", "db-spec-json-bad-distribution", tampered_db("""UPDATE sweeps SET spec_json = json_set(spec_json, '$.distributions[0][1]', 'Cauchy')"""), "spec_json.distributions: must be a list of [path,"),
    ("report", "db-spec-json-samples-text", tampered_db("""UPDATE sweeps SET spec_json = json_set(spec_json, '$.samples', 'many')"""), "spec_json.samples: must be a whole number ≥ 1"),
    ("report", "db-peak-text", tampered_db("UPDATE cases SET peak_chaser_norm_N = 'big'"), "peak_chaser_norm_N must be a finite number"),
    ("report", "db-peak-null", tampered_db("UPDATE cases SET peak_target_axial_N = NULL"), "peak_target_axial_N must be a finite number"),
    ("report", "db-status-null", tampered_db("UPDATE cases SET status = NULL"), "status must be one of"),
    ("report", "db-status-bogus", tampered_db("UPDATE cases SET status = 'flying'"), "status must be one of"),
    ("report", "db-docked-text", tampered_db("UPDATE cases SET docked = 'yes'"), "docked must be a whole number"),
    ("report", "db-dropped-column", tampered_db("ALTER TABLE cases DROP COLUMN docked"), "the cases table has no column 'docked'"),
    ("report", "db-dropped-sweeps-column", tampered_db("ALTER TABLE sweeps DROP COLUMN spec_json"), "the sweeps table has no column 'spec_json'"),
    ("report", "db-params-malformed", tampered_db("UPDATE cases SET params = '{x'"), "params is not valid JSON"),
    ("report", "db-params-a-number", tampered_db("UPDATE cases SET params = '5'"), "params must be a JSON object"),
    ("report", "db-params-null", tampered_db("UPDATE cases SET params = NULL"), "params must be JSON text"),
    ("report", "db-restitution-text", tampered_db("""UPDATE cases SET restitution = '["a"]'"""), "restitution must be a JSON list of numbers"),
    ("report", "db-wall-time-text", tampered_db("UPDATE cases SET wall_time_s = 'slow'"), "wall_time_s must be a finite number"),
    ("report", "db-no-sweeps", tampered_db("DELETE FROM sweeps"), "no sweep recorded in it"),
    ("report", "db-kind-bogus", tampered_db("UPDATE cases SET kind = 'other'"), "kind must be case or reference"),
    ("report", "report-db-foreign-sqlite", lambda work, made: [str(foreign_sqlite(work, made))], "foreign.db: an SQLite file, but not a docksim sweep database"),
    ("report", "db-swept-text-blob", tampered_db("""UPDATE cases SET "initial.closing_speed" = x'00ff'"""), "the swept initial.closing_speed must be a finite number or a name"),
]

HUGE = "x" * 100_000

DEBATABLE_ROWS = [
    ("bench", "bench-quoted-number", lambda work, made: ["--set", 'duration="0.5"'], "duration: expected a number, got the quoted text '0.5'"),
    ("hil", "hil-quoted-boolean", sets("stop_on_docking='false'"), "stop_on_docking: expected true or false, got the quoted text 'false'"),
    ("hil", "hil-quoted-rate", sets('rig.rate_hz="10000"'), "rig.rate_hz: expected a number, got the quoted text"),
    ("sweep", "spec-quoted-base-number", spec(SPEC_DRAWS, f"base: {{file: {NUMERICAL_FILE}, name: Defaults}}\nset: {{duration: 0.05}}\nrefine: '1'\n"), "refine: "),
    ("bench", "bench-100-kB-value", lambda work, made: ["--set", f"duration={HUGE}"], "characters in all)"),
    ("hil", "hil-100-kB-value", lambda work, made: ["--set", f"rig.name={{{HUGE}: 1}}"], "characters in all)"),
    ("bench", "bench-docking-tolerance-1", lambda work, made: ["--set", "contact.docking_tolerance=1"], "contact.docking_tolerance: must be shorter than the docking cylinder"),
    ("hil", "hil-docking-tolerance-0.05", sets("contact.docking_tolerance=0.05"), "contact.docking_tolerance: must be shorter than the docking cylinder"),
]

ROWS = REFERENCE_ROWS + LAB_ROWS + RESOURCE_ROWS + SPEC_ROWS + SWEEP_ROWS + HIL_REPORT_ROWS + DB_REPORT_ROWS + DEBATABLE_ROWS


# ---------------------------------------------------------------------------
# The contract.


def snapshot(root: Path) -> dict:
    """Every path under `root`: its kind, and for a file its size, modification time
    and SHA-256."""
    out = {}
    for p in sorted(root.rglob("*")):
        st = p.lstat()
        digest = hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() and not p.is_symlink() else None
        out[str(p.relative_to(root))] = (p.is_dir(), st.st_size if digest else None, st.st_mtime_ns if digest else None, digest)
    return out


@pytest.mark.parametrize("command, case_id, setup, expected", ROWS, ids=[r[1] for r in ROWS])
def test_refused_with_one_line_exit_2_nothing_created_nothing_changed(made, tmp_path, monkeypatch, capsys, command, case_id, setup, expected):
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)  # A default --out would land in work/runs/.
    args = setup(work, made)
    before = snapshot(work)
    inputs_outside = {a: hashlib.sha256(Path(a).read_bytes()).hexdigest() for a in args if os.path.isfile(a) and not a.startswith(str(work))}
    code = main([command, *args])
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 2, (case_id, code, err)
    assert len(lines) == 1, err
    assert lines[0].startswith("docksim: error: "), lines[0]
    assert expected in lines[0], (expected, lines[0])
    assert "Traceback" not in err
    assert snapshot(work) == before, "something was created or changed"
    assert {a: hashlib.sha256(Path(a).read_bytes()).hexdigest() for a in inputs_outside} == inputs_outside


def test_a_reference_of_the_same_scenario_is_accepted(made):
    """The run settings may differ (here the duration): the physics is what must agree."""
    from docksim_drake.model.hil_scenario import load_hil_scenario
    from docksim_drake.run.reference import load_reference

    scenario = load_hil_scenario(overrides=[("duration", 0.05), ("log_period", 2e-4)])
    ref = load_reference(made / "ref", scenario)
    assert ref.summary["status"] in ("docked", "escaped", "timeout") and len(ref.samples["t"]) > 100


def test_a_hil_run_that_injects_energy_ends_diverged_with_every_interlock_off(tmp_path, capsys):
    """DefaultThesis at 4 kHz with every interlock off: the loop's lag pumps energy into
    the contact at each impact (restitutions 9.0, 4.7, …; unguarded it "docks" at 1.96 s
    with 123 kJ from 1.75 J, exit 0); the loop-energy guard ends the run `diverged` once
    the spacecraft's kinetic energy exceeds 101 × its initial value (at 1.53 s), and the
    run folder is kept (exit code 1, README "When things go wrong")."""
    from docksim_drake.run.hil_run import LOOP_ENERGY_FACTOR

    out = tmp_path / "run"
    off = "{contact_force_limit: null, leg_stroke: false, leg_velocity: false, sensor_saturation: false, fk_not_converged: false, " \
          "stale_sensor: false, following_error: false, unexpected_force: false}"
    code = main(["hil", "--scenario", "DefaultThesis", "--out", str(out), "--no-progress", "--no-report", "--no-recording", "--set",
                 "rig.rate_hz=4000", "log_period=1e-3", "rig.sensor.sample_rate_hz=4000", "rig.sensor.cutoff_hz=1000",
                 f"rig.interlocks={off}", "duration=2.0"])  # fmt: skip
    capsys.readouterr()
    summary = json.loads((out / "summary.json").read_text())
    assert code == 1 and summary["status"] == "diverged", summary["status"]
    assert summary["reason"].startswith("loop energy: the spacecraft's kinetic energy"), summary["reason"]
    assert summary["hil"]["interlock"] is None
    initial = summary["energy_J"]["initial_kinetic"]
    assert summary["energy_J"]["final_kinetic"] > (1 + LOOP_ENERGY_FACTOR) * initial  # The step that broke the bound is kept.
    assert summary["sim_time_s"] < 2.0


def test_the_log_memory_per_loop_step_is_an_upper_bound():
    """LOG_BYTES_PER_LOOP_STEP covers the numbers the largest HIL diagram logs per loop
    step, twice (Drake's log and the copy out of it) with Drake's doubling growth."""
    from docksim_drake.model.hil_diagram import MakeHilDiagram
    from docksim_drake.model.hil_scenario import LOG_BYTES_PER_LOOP_STEP, load_hil_scenario
    from docksim_drake.core.typed_yaml import YamlText

    overrides = [("rig.compensation", "passivity"), ("rig.faults", YamlText("[!LatencySpike {samples: 20}]"))]
    scenario = load_hil_scenario(name="DefaultThesis", overrides=overrides)
    built = MakeHilDiagram(scenario)
    numbers = sum(logger.get_input_port().size() + 1 for logger in built.loggers if logger is not None)
    assert 8 * numbers * (2 + 1) <= LOG_BYTES_PER_LOOP_STEP, numbers


def test_a_database_that_cannot_be_written_is_refused_on_resume_and_left_unchanged(made, tmp_path, capsys):
    """An immutable --db (chattr +i; as root, permissions would not stop the write) or a
    mode-444 one otherwise: refused before anything is written (it was an
    OperationalError halfway through the resume)."""
    import subprocess

    db = made_db(tmp_path, made)
    (tmp_path / "spec.yaml").write_text(SPEC_HEAD + SPEC_DRAWS)
    if os.geteuid() == 0:
        if subprocess.run(["chattr", "+i", str(db)], capture_output=True).returncode != 0:
            pytest.skip("running as root on a file system without chattr +i")
        expected = "Operation not permitted"
    else:
        db.chmod(0o444)
        expected = "Permission denied"
    before = snapshot(tmp_path)
    try:
        code = main(["sweep", str(tmp_path / "spec.yaml"), "--db", str(db), "--workers", "1", "--no-progress"])
    finally:
        if os.geteuid() == 0:
            subprocess.run(["chattr", "-i", str(db)])
    err = capsys.readouterr().err
    assert code == 2 and err.strip().splitlines() == [f"docksim: error: --db: cannot resume {db}: {expected}"], err
    assert snapshot(tmp_path) == before


def test_the_sweep_says_how_many_cases_its_spec_expands_to(made, capsys):
    from docksim_drake.sweep.campaign import load_sweep_spec

    spec, _, _ = load_sweep_spec(made / "spec.yaml")
    assert spec.case_count == 2
    code = main(["sweep", str(made / "spec.yaml"), "--db", str(made / "sweep" / "sweep.sqlite"), "--workers", "1", "--no-progress"])
    assert code == 0
    assert "2 cases, database" in capsys.readouterr().err  # Resumed: nothing left to run.


def test_the_table_holds_at_least_60_rows_across_the_five_commands():
    commands = {command for command, *_ in ROWS}
    assert len(ROWS) >= 60 and commands == {"hil", "sweep", "report", "view", "bench"}, (len(ROWS), commands)
    assert len({case_id for _, case_id, *_ in ROWS}) == len(ROWS)


def test_a_100_kB_value_is_cut_in_the_error_line(capsys):
    from docksim_drake.cli.main import MAX_ERROR_CHARS

    assert main(["bench", "--set", f"duration={HUGE}"]) == 2
    line = capsys.readouterr().err.strip()
    assert line.startswith("docksim: error: duration: expected a number") and len(line) < MAX_ERROR_CHARS + 80, len(line)


def test_an_untagged_fault_is_a_sensor_dropout_as_drake_writes_it(tmp_path):
    """Decided: an untagged rig.faults entry is the first kind, !SensorDropout, because
    Drake's yaml_dump_typed writes that kind untagged (every run folder's scenario.yaml
    with a dropout has it so) — refusing it would refuse those files."""
    from docksim_drake.model.hil_scenario import SensorDropout, load_hil_scenario
    from docksim_drake.model.scenario import dump_scenario, load_scenario
    from docksim_drake.model.hil_scenario import HilScenario
    from docksim_drake.core.typed_yaml import YamlText

    s = load_hil_scenario(name="DefaultThesis", overrides=[("rig.faults", YamlText("[{start_s: 0.01, end_s: 0.02}]"))])
    assert isinstance(s.rig.faults[0], SensorDropout) and s.rig.faults[0].end_s == 0.02
    f = tmp_path / "scenario.yaml"
    f.write_text("S:\n" + "".join(f"  {line}\n" for line in dump_scenario(s).splitlines()))
    again = load_scenario(f, "S", schema=HilScenario)
    assert again.rig.faults == s.rig.faults


def test_the_report_of_a_sweep_whose_cases_all_failed_prints_no_warning(tmp_path, capsys):
    spec_file = tmp_path / "spec.yaml"
    spec_file.write_text(SPEC_HEAD + "grid:\n  initial.axial_gap: [-0.5, -0.45]\n")  # Both start inside the drogue: invalid.
    assert main(["sweep", str(spec_file), "--out", str(tmp_path / "out"), "--workers", "1", "--no-progress"]) == 0
    capsys.readouterr()
    assert main(["report", str(tmp_path / "out" / "sweep.sqlite")]) == 0
    err = capsys.readouterr().err
    assert err == "", err


def test_the_loop_energy_guard_computes_the_plant_s_own_kinetic_energy():
    """The RigInterlock's compiled kinetic energy of the simulated pair is the plant's
    (MultibodyPlant.EvalKineticEnergy) on a tumbling, drifting off-nominal state."""
    import numpy as np

    from docksim_drake.run.hil_run import HilSim
    from docksim_drake.model.hil_scenario import load_hil_scenario
    from docksim_drake.systems.rig_interlock import free_body_kinetic_energy

    scenario = load_hil_scenario(name="IdealOffNominal", overrides=[("duration", 0.01), ("initial.angular_velocity", [0.3, -0.2, 0.1])])
    sim = HilSim(scenario)
    sim.reset(scenario)
    plant, plant_context = sim.plant, sim.plant_context()
    state = np.array(plant.GetPositionsAndVelocities(plant_context))
    body = {}
    for name in ("chaser", "target"):
        b = plant.GetBodyByName(name)
        body[name] = (b.floating_positions_start(), plant.num_positions() + b.floating_velocities_start_in_v(), b.get_mass(plant_context),
                      *b.CalcSpatialInertiaInBodyFrame(plant_context).CalcRotationalInertia().get_moments())  # fmt: skip
    total = sum(free_body_kinetic_energy(state, *body[name]) for name in ("chaser", "target"))
    assert total == pytest.approx(plant.EvalKineticEnergy(plant_context), rel=1e-12)
