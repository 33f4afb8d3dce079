"""Malformed and hostile inputs on the HIL, sweep, report, view and bench surfaces
(README, "When things go wrong"): each row is refused with exit code 2, one line on
stderr that names the field, option or file, no traceback, nothing created, and every
file given as an input unchanged byte for byte (hashed before and after).

The CLI runs in-process (`docksim_drake.cli.main`), as in tests/test_malformed_inputs.py.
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

from docksim_drake.cli import main
from docksim_drake.resources import data_path

HIL_FILE = str(data_path("diagrams", "hil.yaml"))
SWEEP_SPEC = data_path("diagrams", "sweeps/monte_carlo.yaml")
SHORT_HIL = ["--set", "duration=0.05"]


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

ROWS = REFERENCE_ROWS + LAB_ROWS + RESOURCE_ROWS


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
    from docksim_drake.hil_scenario import load_hil_scenario
    from docksim_drake.reference import load_reference

    scenario = load_hil_scenario(overrides=[("duration", 0.05), ("log_period", 2e-4)])
    ref = load_reference(made / "ref", scenario)
    assert ref.summary["status"] in ("docked", "escaped", "timeout") and len(ref.samples["t"]) > 100


def test_a_hil_run_that_injects_energy_ends_diverged_with_every_interlock_off(tmp_path, capsys):
    """DefaultThesis at 4 kHz with every interlock off: the loop's lag pumps energy into
    the contact at each impact (restitution > 1); the loop-energy guard ends the run
    `diverged` once the spacecraft's kinetic energy exceeds 11 × its initial value,
    and the run folder is kept (exit code 1, README "When things go wrong")."""
    from docksim_drake.hil_run import LOOP_ENERGY_FACTOR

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
    from docksim_drake.hil_diagram import MakeHilDiagram
    from docksim_drake.hil_scenario import LOG_BYTES_PER_LOOP_STEP, load_hil_scenario
    from docksim_drake.typed_yaml import YamlText

    overrides = [("rig.compensation", "passivity"), ("rig.faults", YamlText("[!LatencySpike {samples: 20}]"))]
    scenario = load_hil_scenario(name="DefaultThesis", overrides=overrides)
    built = MakeHilDiagram(scenario)
    numbers = sum(logger.get_input_port().size() + 1 for logger in built.loggers if logger is not None)
    assert 8 * numbers * (2 + 1) <= LOG_BYTES_PER_LOOP_STEP, numbers
