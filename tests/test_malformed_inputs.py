"""Malformed inputs across every command (README, "When things go wrong"): each one is
refused with one line on stderr that names the field or option, the documented exit
code, no traceback, and nothing left behind (no run folder, no temporary file, no
change to a run folder that `docksim report` refused)."""

import json
import os
import resource
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from docksim_drake.cli.main import main
from docksim_drake.core.resources import data_path

SWEEP_SPEC = str(data_path("diagrams", "sweeps/monte_carlo.yaml"))

THESIS_WORLD_POSES = textwrap.dedent(
    """\
    Bad:
      initial: !WorldPoses
        chaser:
          X_W:
            translation: [-3.0651, -0.3331, 0.0]
            rotation: {rotation}
          v_B: [0.1, 0.0, 0.0]
    """
)


def scenario_file(body: str, name: str = "Bad") -> callable:
    """A setup writing `body` (the entry's YAML, or the whole file if it has no
    top-level name) into bad.yaml; returns the arguments that use it."""

    def setup(tmp: Path):
        text = body if body.startswith(("Bad:", "Other:", "_", "#")) or name is None else f"{name}:\n{textwrap.indent(body, '  ')}"
        (tmp / "bad.yaml").write_text(text)
        return ["--scenario-file", str(tmp / "bad.yaml"), "--scenario", name or "Bad"]

    return setup


def raw_file(data: bytes) -> callable:
    def setup(tmp: Path):
        (tmp / "bad.yaml").write_bytes(data)
        return ["--scenario-file", str(tmp / "bad.yaml"), "--scenario", "Bad"]

    return setup


def rotation(text: str) -> callable:
    return scenario_file(THESIS_WORLD_POSES.format(rotation=text), name=None)


def sets(*items: str) -> callable:
    return lambda tmp: ["--set", *items]


# (id, command, setup → extra args, expected exit code, what the one line must contain)
NUMERICAL_SET_CASES = [
    ("set-duration-true", sets("duration=true"), "duration: expected a number"),
    ("set-mass-yes", sets("chaser.mass=yes"), "chaser.mass: expected a number"),
    ("set-stop-maybe", sets("stop_on_docking=maybe"), "stop_on_docking: expected true or false"),
    ("set-chaser-5", sets("chaser=5"), "chaser: expected a mapping"),
    ("set-chaser-mass-text", sets("chaser={mass: heavy}"), "chaser.mass: expected a number"),
    ("set-mass-subnormal", sets("chaser.mass=1e-320"), "chaser.mass:"),
    ("set-log-period-1e-9", sets("log_period=1e-9"), "log_period:"),
    ("set-rk2-default-step", sets("simulator_config.integration_scheme=runge_kutta2"), "simulator_config.max_step_size: runge_kutta2 takes fixed steps"),
    ("set-explicit-euler", sets("simulator_config.integration_scheme=explicit_euler"), "simulator_config.integration_scheme: explicit_euler adds energy"),
    ("set-semi-explicit-euler", sets("simulator_config.integration_scheme=semi_explicit_euler"), "simulator_config.max_step_size:"),
    ("set-no-error-control", sets("simulator_config.use_error_control=false"), "simulator_config.max_step_size:"),
    ("set-accuracy-2", sets("simulator_config.accuracy=2"), "simulator_config.accuracy: must be at most 0.0003 with runge_kutta3"),
    ("set-accuracy-0.1", sets("simulator_config.accuracy=0.1"), "simulator_config.accuracy:"),
    ("set-rk5", sets("simulator_config.integration_scheme=runge_kutta5"), "simulator_config.integration_scheme: runge_kutta5"),
    ("set-bs3", sets("simulator_config.integration_scheme=bogacki_shampine3"), "simulator_config.integration_scheme: bogacki_shampine3"),
    ("set-cenic", sets("simulator_config.integration_scheme=cenic"), "simulator_config.integration_scheme: cenic"),
    ("set-unknown-scheme", sets("simulator_config.integration_scheme=leapfrog"), "simulator_config.integration_scheme: unknown scheme"),
    ("set-start-time", sets("simulator_config.start_time=1"), "simulator_config.start_time:"),
    ("set-publish-every-step", sets("simulator_config.publish_every_time_step=true"), "simulator_config.publish_every_time_step:"),
    ("set-angle-axis-zero", sets("initial.chaser.X_W.rotation=!AngleAxis {angle_deg: 7.5, axis: [0, 0, 0]}"), "initial.chaser.X_W.rotation.axis: must be a non-zero direction"),
    ("set-uniform-rotation", sets("initial.chaser.X_W.rotation=!Uniform {}"), "initial.chaser.X_W.rotation: !Uniform is a random value"),
    ("set-uniform-vector", sets("initial.chaser.X_W.translation=!UniformVector {min: [0, 0, 0], max: [1, 1, 1]}"), "initial.chaser.X_W.translation: !UniformVector is a random value"),
    ("set-gaussian-angle", sets("initial.chaser.X_W.rotation=!AngleAxis {angle_deg: !Gaussian {mean: 0, stddev: 1}, axis: [0, 0, 1]}"), "initial.chaser.X_W.rotation.angle_deg: !Gaussian is a random value"),
    ("set-base-frame", sets("initial.chaser.X_W.base_frame=target"), "initial.chaser.X_W.base_frame: not supported"),
    ("set-rpy-nan", sets("initial.chaser.X_W.rotation=!Rpy {deg: [.nan, 0, 7.5]}"), "initial.chaser.X_W.rotation.deg[0]: must be a finite number"),
    ("set-translation-1e300", sets("initial.chaser.X_W.translation=[1e300, 0, 0]"), "initial.chaser.X_W.translation[0]: must be at most"),
    ("set-translation-far", sets("initial.chaser.X_W.translation=[1e9, 0, 0]"), "initial.chaser.X_W.translation: must lie within"),
    ("set-translation-index-3", sets("initial.chaser.X_W.translation[3]=1"), "initial.chaser.X_W.translation[3]: index out of range"),
    ("set-translation-2", sets("initial.chaser.X_W.translation=[1, 2]"), "initial.chaser.X_W.translation: needs 3 numbers"),
    ("set-unknown-field", sets("chaser.massx=1"), "chaser.massx: no such field"),
    ("set-bad-path", sets("chaser..mass=1"), "chaser..mass: not a field path"),
    ("set-bad-index", sets("chaser.inertia[x]=1"), "chaser.inertia[x]: not a field path"),
    ("set-index-into-scalar", sets("duration[0]=1"), "duration[0]: no such index"),
    ("set-field-of-scalar", sets("duration.value=1"), "duration.value: no such field"),
    ("set-no-equals", sets("chaser.mass"), "--set: expected PATH=VALUE"),
    ("set-empty-path", sets("=5"), "--set: expected PATH=VALUE"),
    ("set-duplicate-key", sets("chaser={mass: 1, mass: 2}"), "chaser.mass: duplicate key"),
    ("set-python-tag", sets("duration=!!python/object/apply:os.system [echo]"), "duration: the tag !!python/object/apply:os.system is not allowed"),
    ("set-inertia-triangle", sets("chaser.inertia=[1, 1, 5]"), "chaser.inertia: non-physical"),
    ("set-inertia-scalar", sets("chaser.inertia=5"), "chaser.inertia: expected a list"),
    ("set-inertia-of-text", sets("chaser.inertia=[1, two, 3]"), "chaser.inertia[1]: expected a number"),
    ("set-bad-yaml", sets("duration=[1"), "duration: cannot read the value"),
    ("set-negative-duration", sets("duration=-1"), "duration: must be positive"),
    ("set-empty-value", sets("chaser.mass="), "chaser.mass: expected a number, got nothing"),
    ("set-axial-gap-on-world-poses", sets("initial.axial_gap=0.1"), "initial.axial_gap: no such field in !WorldPoses"),
    ("set-unknown-variant", sets("initial=!Orbit {}"), "initial: unknown tag !Orbit"),
    ("set-watchdog-fraction", sets("watchdog.max_penetration_fraction=0"), "watchdog.max_penetration_fraction:"),
    ("set-watchdog-tolerance", sets("watchdog.energy_tolerance=-1"), "watchdog.energy_tolerance:"),
    ("set-too-many-steps", sets("duration=1e5", "log_period=1"), "duration:"),
    ("set-damping-law", sets("contact.damping=viscous"), "contact.damping: unknown law"),
    ("set-tip-as-wide", sets("probe.tip_radius=0.035"), "probe.tip_radius:"),
    ("set-mass-nan", sets("chaser.mass=nan"), "chaser.mass: must be a finite number"),
    ("set-mass-inf", sets("chaser.mass=.inf"), "chaser.mass: must be a finite number"),
    ("set-mass-huge", sets("chaser.mass=1e12"), "chaser.mass: must be in"),
    ("set-v-b-short", sets("initial.chaser.v_B=[0.1, 0]"), "initial.chaser.v_B: needs 3 numbers"),
    ("set-inside-the-wall", sets("initial.chaser.X_W.translation=[-2.918, -0.30, 0]"), "initial: the probe tip starts"),
    ("set-nul", sets("contact.damping=no\x00ne"), "contact.damping: the value holds a NUL character"),
]

FILE_CASES = [
    ("file-binary", raw_file(bytes(range(256)) * 4), "bad.yaml: not UTF-8 text"),
    ("file-nul", raw_file(b"Bad:\n  duration: 1\x00\n"), "bad.yaml: holds a NUL character"),
    ("file-chaser-5", scenario_file("chaser: 5\n"), "Bad.chaser: expected a mapping"),
    ("file-deep-list", scenario_file("chaser: " + "[" * 20000 + "]" * 20000 + "\n"), "bad.yaml: not valid YAML"),
    ("file-nested-65", scenario_file("chaser: " + "[" * 70 + "]" * 70 + "\n"), "nested deeper than 64 levels"),
    ("file-duplicate-key", scenario_file("chaser:\n  mass: 300\n  mass: 400\n"), "Bad.chaser.mass: duplicate key 'mass'"),
    ("file-duplicate-name", scenario_file("Bad:\n  duration: 1\nBad:\n  duration: 2\n"), "bad.yaml: duplicate scenario name 'Bad'"),
    ("file-duplicate-elsewhere", scenario_file("Other:\n  chaser: {mass: 1, mass: 2}\nBad: {}\n"), "Other.chaser.mass: duplicate key"),
    ("file-rpy-nan", rotation("!Rpy {deg: [.nan, 0, 7.5]}"), "initial.chaser.X_W.rotation.deg[0]: must be a finite number"),
    ("file-rpy-short", rotation("!Rpy {deg: [1, 0]}"), "Bad.initial.chaser.X_W.rotation.deg: needs 3 numbers"),
    ("file-angle-axis-zero", rotation("!AngleAxis {angle_deg: 7.5, axis: [0, 0, 0]}"), "initial.chaser.X_W.rotation.axis: must be a non-zero direction"),
    ("file-uniform-rotation", rotation("!Uniform {}"), "Bad.initial.chaser.X_W.rotation: !Uniform is a random value"),
    ("file-rotation-without-tag", rotation("{deg: [0, 0, 7.5]}"), "Bad.initial.chaser.X_W.rotation.deg: unknown field without a tag"),
    ("file-translation-1e300", scenario_file("initial: !WorldPoses\n  chaser: {X_W: {translation: [1e300, 0, 0]}}\n"), "initial.chaser.X_W.translation[0]: must be at most"),
    ("file-uniform-vector", scenario_file("initial: !WorldPoses\n  chaser: {X_W: {translation: !UniformVector {min: [0, 0, 0], max: [1, 1, 1]}}}\n"), "Bad.initial.chaser.X_W.translation: !UniformVector is a random value"),
    ("file-base-frame", scenario_file("initial: !WorldPoses\n  chaser: {X_W: {base_frame: target}}\n"), "initial.chaser.X_W.base_frame: not supported"),
    ("file-unknown-tag", scenario_file("initial: !Foo {}\n"), "Bad.initial: unknown tag !Foo; one of !Approach, !WorldPoses"),
    ("file-tag-on-struct", scenario_file("chaser: !Spacecraft {mass: 3}\n"), "Bad.chaser: the tag !Spacecraft is not allowed here"),
    ("file-python-tag", scenario_file("chaser: !!python/object:os.system {}\n"), "Bad.chaser: the tag !!python/object:os.system is not allowed"),
    ("file-python-apply", scenario_file("duration: !!python/object/apply:os.system [echo hi]\n"), "Bad.duration: the tag !!python/object/apply:os.system is not allowed"),
    ("file-unknown-field", scenario_file("chaser: {mass: 350.0, colour: yellow}\n"), "Bad.chaser.colour: unknown field"),
    ("file-duration-true", scenario_file("duration: true\n"), "Bad.duration: expected a number"),
    ("file-mass-yes", scenario_file("chaser: {mass: yes}\n"), "Bad.chaser.mass: expected a number"),
    ("file-stop-maybe", scenario_file("stop_on_docking: maybe\n"), "Bad.stop_on_docking: expected true or false"),
    ("file-timestamp", scenario_file("duration: 2001-12-14\n"), "Bad.duration: expected a number"),
    ("file-mass-subnormal", scenario_file("chaser: {mass: 1e-320}\n"), "chaser.mass:"),
    ("file-log-period-1e-9", scenario_file("log_period: 1e-9\n"), "log_period:"),
    ("file-empty", scenario_file("# nothing\n", name=None), "bad.yaml: is empty"),
    ("file-list", raw_file(b"- Bad\n- Good\n"), "bad.yaml: must be a mapping of scenario names"),
    ("file-two-documents", raw_file(b"Bad: {}\n---\nOther: {}\n"), "bad.yaml: holds more than one YAML document"),
    ("file-undefined-alias", scenario_file("chaser: *nowhere\n"), "Bad.chaser: line 2: undefined alias *nowhere"),
    ("file-not-yaml", raw_file(b"Bad: [unclosed\n"), "bad.yaml: not valid YAML"),
    ("file-key-not-text", scenario_file("[a, b]: 1\n"), "a key must be plain text"),
    ("file-missing", lambda tmp: ["--scenario-file", str(tmp / "none.yaml")], "--scenario-file: no such file"),
    ("file-is-a-folder", lambda tmp: ["--scenario-file", str(tmp)], "--scenario-file: no such file"),
    ("file-unknown-scenario", lambda tmp: ["--scenario", "Nope"], "--scenario: no scenario 'Nope'"),
]


def _big_file(tmp: Path):
    with open(tmp / "big.yaml", "wb") as f:  # 17 MB of comments: refused before parsing.
        f.truncate(17_000_000)
    return ["--scenario-file", str(tmp / "big.yaml"), "--scenario", "Bad"]


def _a_file(tmp: Path):
    (tmp / "f").write_text("")
    return ["--out", str(tmp / "f")]


def _existing_verification(tmp: Path):
    (tmp / "v").mkdir()
    (tmp / "v" / "verification.json").write_text("{}")
    return ["--out", str(tmp / "v")]


def _with_recording(tmp: Path):
    (tmp / "recording.html").write_text("")
    return [str(tmp)]


def _under_a_file(tmp: Path):
    (tmp / "a-file").write_text("")
    return ["--out", str(tmp / "a-file" / "run")]


def _dangling(tmp: Path):
    os.symlink(tmp / "nowhere", tmp / "dangling")
    return ["--out", str(tmp / "dangling")]


def _existing_run(tmp: Path):
    (tmp / "old").mkdir()
    (tmp / "old" / "summary.json").write_text("{}")
    (tmp / "old" / "report.html").write_text("")
    return ["--out", str(tmp / "old")]


def _summary_is_a_folder(tmp: Path):
    (tmp / "old" / "summary.json").mkdir(parents=True)
    return ["--out", str(tmp / "old")]


def _foreign_folder(tmp: Path):
    (tmp / "mine").mkdir()
    (tmp / "mine" / "thesis.tex").write_text("")
    return ["--out", str(tmp / "mine"), "--force"]


OUT_CASES = [
    ("out-empty", lambda tmp: ["--out", ""], "argument --out: is empty"),
    ("out-under-a-file", _under_a_file, "--out: cannot create"),
    ("out-is-a-file", _a_file, "--out: "),
    ("out-dangling-symlink", _dangling, "is a dangling symbolic link"),
    ("out-proc", lambda tmp: ["--out", "/proc/docksim-run"], "is on the pseudo file system /proc"),
    ("out-existing-run", _existing_run, "already holds a run (report.html, summary.json); choose another folder, or --force"),
    ("out-summary-is-a-folder", _summary_is_a_folder, "already holds a run (summary.json)"),
    ("out-foreign-folder-force", _foreign_folder, "is not empty and does not hold a docksim run (it holds thesis.tex)"),
    ("file-too-large", _big_file, "big.yaml: is 17.0 MB; a scenario file may be at most 16 MB"),
]

NUMERICAL = [("numerical", *case) for case in NUMERICAL_SET_CASES + FILE_CASES + OUT_CASES]

OTHER = [
    ("verify", "verify-out-proc", lambda tmp: ["--quick", "--out", "/proc/docksim-verify"], "--out:"),
    ("verify", "verify-out-is-a-file", lambda tmp: ["--quick", *_a_file(tmp)], "--out:"),
    ("verify", "verify-out-under-a-file", lambda tmp: ["--quick", *_under_a_file(tmp)], "--out:"),
    ("verify", "verify-existing", lambda tmp: ["--quick", *_existing_verification(tmp)], "--out: "),
    ("bench", "bench-out-folder", lambda tmp: ["--repeat", "1", "--out", str(tmp)], "--out:"),
    ("bench", "bench-out-under-a-file", lambda tmp: ["--repeat", "1", *_under_a_file(tmp)], "--out:"),
    ("bench", "bench-out-proc", lambda tmp: ["--repeat", "1", "--out", "/proc/docksim-bench.json"], "--out:"),
    ("bench", "bench-out-empty", lambda tmp: ["--out", ""], "argument --out: is empty"),
    ("bench", "bench-repeat-0", lambda tmp: ["--repeat", "0"], "--repeat: must be at least 1"),
    ("bench", "bench-repeat-text", lambda tmp: ["--repeat", "x"], "argument --repeat: invalid"),
    ("bench", "bench-set-duration-true", sets("duration=true"), "duration: expected a number"),
    ("bench", "bench-rk2", sets("simulator_config.integration_scheme=runge_kutta2"), "simulator_config.max_step_size:"),
    ("view", "view-no-recording", lambda tmp: [str(tmp)], "RUN_DIR: no recording.html"),
    ("view", "view-bad-port", lambda tmp: [*_with_recording(tmp), "--port", "70000"], "--port: must be in 0..65535"),
    ("view", "view-empty-dir", lambda tmp: [""], "argument RUN_DIR: is empty"),
    ("view", "view-port-text", lambda tmp: [str(tmp), "--port", "http"], "argument --port: invalid"),
    ("hil", "hil-set-duration-true", sets("duration=true"), "duration: expected a number"),
    ("hil", "hil-set-unknown-rig-field", sets("rig.nope=1"), "rig.nope: no such field in Rig"),
    ("hil", "hil-set-rk2", sets("simulator_config.integration_scheme=runge_kutta2"), "simulator_config.max_step_size:"),
    ("hil", "hil-out-proc", lambda tmp: ["--out", "/proc/docksim-hil"], "is on the pseudo file system /proc"),
    ("hil", "hil-out-existing-run", _existing_run, "already holds a run"),
    ("hil", "hil-reference-missing", lambda tmp: ["--reference", str(tmp / "none")], "--reference:"),
    ("sweep", "sweep-spec-missing", lambda tmp: [str(tmp / "none.yaml")], "SPEC: no such file"),
    ("sweep", "sweep-db-a-folder", lambda tmp: [SWEEP_SPEC, "--db", str(tmp)], "--db: "),
    ("sweep", "sweep-out-a-file", lambda tmp: [SWEEP_SPEC, *_a_file(tmp)], "--out: "),
    ("sweep", "sweep-out-proc", lambda tmp: [SWEEP_SPEC, "--out", "/proc/docksim-sweep"], "--out: "),
    ("sweep", "sweep-workers-0", lambda tmp: [SWEEP_SPEC, "--workers", "0"], "--workers: must be at least 1"),
    ("bogus", "unknown-command", lambda tmp: [], "argument COMMAND: invalid choice"),
    ("numerical", "unknown-option", lambda tmp: ["--bogus"], "unrecognized arguments: --bogus"),
]


def listing(root: Path) -> dict:
    """Every path under `root` with its size and modification time."""
    out = {}
    for p in sorted(root.rglob("*")):
        st = p.lstat()
        out[str(p.relative_to(root))] = (st.st_size, st.st_mtime_ns, p.is_dir())
    return out


def run_case(tmp_path, monkeypatch, capsys, command, setup):
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)  # A default --out would land in work/runs/.
    extra = setup(work)
    before = listing(work)
    code = main([command, *extra] if command != "bogus" else ["bogus"])
    captured = capsys.readouterr()
    return code, captured.err, before, listing(work)


@pytest.mark.parametrize(
    "command, case_id, setup, expected", NUMERICAL + OTHER, ids=[c[1] for c in NUMERICAL + OTHER]
)
def test_malformed_input_is_one_line_exit_2_nothing_left(tmp_path, monkeypatch, capsys, command, case_id, setup, expected):
    code, err, before, after = run_case(tmp_path, monkeypatch, capsys, command, setup)
    lines = err.strip().splitlines()
    assert code == 2, (case_id, code, err)
    assert len(lines) == 1, err
    assert lines[0].startswith("docksim: error: "), lines[0]
    assert expected in lines[0], (expected, lines[0])
    assert "Traceback" not in err
    if case_id in ("set-rk5", "set-bs3"):
        assert "runge_kutta2" not in lines[0]  # A fixed-step scheme is never recommended.
    assert after == before, "something was written or changed"


def test_at_least_60_malformed_inputs_are_tried():
    assert len(NUMERICAL + OTHER) + len(REPORT_CASES) + 3 >= 60  # + the three below.


# ---------------------------------------------------------------------------
# Output locations that need a real condition: a lock held, a file-size limit, a
# read-only folder.


def test_a_locked_run_folder_is_refused(tmp_path, monkeypatch, capsys):
    from docksim_drake.run.run_folder import RunFolder

    out = tmp_path / "busy"
    with RunFolder(out):  # Another command holds it.
        code = main(["numerical", "--out", str(out), "--no-progress"])
        err = capsys.readouterr().err
        assert code == 2 and "--out:" in err and "in use by another docksim command" in err, err
        assert os.listdir(out) == [".docksim.lock"]
    assert not out.exists()


def test_a_file_size_limit_below_the_run_is_refused(tmp_path, capsys):
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    resource.setrlimit(resource.RLIMIT_FSIZE, (1_000_000, hard))
    try:
        code = main(["numerical", "--out", str(tmp_path / "r"), "--no-progress"])
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
    err = capsys.readouterr().err
    assert code == 2 and "--out: the file-size limit (ulimit -f) is 1.0 MB" in err, err
    assert not (tmp_path / "r").exists()


def test_a_read_only_folder_is_refused_before_any_work(tmp_path):
    """A folder this process cannot write: a read-only bind mount in a private mount
    namespace as root (root writes through permissions), a mode-555 folder otherwise."""
    ro = tmp_path / "ro"
    ro.mkdir()
    command = [sys.executable, "-m", "docksim_drake.cli.main", "numerical", "--out", str(ro / "run"), "--no-progress"]
    if os.geteuid() == 0:
        probe = subprocess.run(["unshare", "-m", "mount", "--bind", "-o", "ro", str(ro), str(ro)], capture_output=True)
        if probe.returncode != 0:
            pytest.skip(f"running as root without a mount namespace for a read-only folder: {probe.stderr.decode().strip()}")
        command = ["unshare", "-m", "sh", "-c", f'mount --bind -o ro "{ro}" "{ro}" && exec "$@"', "sh", *command]
        expected = "Read-only file system"
    else:
        ro.chmod(0o555)
        expected = "Permission denied"
    proc = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"docksim: error: --out: cannot write in {ro}: {expected}"), lines
    assert os.listdir(ro) == []


# ---------------------------------------------------------------------------
# docksim report on tampered run folders.


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("valid") / "run"
    assert main(["numerical", "--out", str(out), "--no-progress", "--no-report", "--no-preview", "--set", "duration=1.2"]) == 0
    return out


def tamper_npz(key, change):
    def tamper(run: Path):
        arrays = dict(np.load(run / "timeseries.npz"))
        arrays[key] = change(arrays[key])
        np.savez(run / "timeseries.npz", **arrays)

    return tamper


def tamper_summary(change):
    def tamper(run: Path):
        summary = json.loads((run / "summary.json").read_text())
        change(summary)
        (run / "summary.json").write_text(json.dumps(summary))

    return tamper


REPORT_CASES = [
    ("zone-code-99", tamper_npz("zone", lambda z: np.where(np.arange(len(z)) == 5, 99, z)), "timeseries.npz: array 'zone' holds the code 99"),
    ("zone-as-float", tamper_npz("zone", lambda z: z.astype(float)), "timeseries.npz: array 'zone' must hold whole numbers"),
    ("position-n-by-2", tamper_npz("chaser_position_W", lambda a: a[:, :2]), "timeseries.npz: array 'chaser_position_W' must have shape"),
    ("time-reversed", tamper_npz("t", lambda t: t[::-1].copy()), "timeseries.npz: array 't' must increase strictly"),
    ("time-repeated", tamper_npz("t", lambda t: np.where(np.arange(len(t)) == 3, t[2], t)), "timeseries.npz: array 't' must increase strictly"),
    ("penetration-as-text", tamper_npz("penetration", lambda a: a.astype(str)), "timeseries.npz: array 'penetration' must hold floating-point numbers"),
    ("body-properties-negative", tamper_npz("body_properties", lambda a: -a), "timeseries.npz: array 'body_properties'"),
    ("no-zone-names", lambda run: tamper_npz("zone_names", lambda a: a)(run) or _drop_array(run, "zone_names"), "timeseries.npz: no array 'zone_names'"),
    ("status-a-number", tamper_summary(lambda s: s.update(status=5)), "summary.json: status must be one of"),
    ("impacts-text", tamper_summary(lambda s: s.update(impacts="four")), "summary.json: impacts must be a whole number"),
    ("peak-force-missing", tamper_summary(lambda s: s["peak_force_N"]["chaser"].pop("shear")), "summary.json: no key peak_force_N.chaser.shear"),
    ("zones-unknown", tamper_summary(lambda s: s.update(zones_touched=["moon"])), "summary.json: zones_touched must be a list of zone names"),
    ("summary-missing-key", tamper_summary(lambda s: s.pop("steps")), "summary.json: no key 'steps'"),
    ("summary-list", lambda run: (run / "summary.json").write_text("[1, 2]"), "summary.json: must be a JSON object"),
    ("summary-not-json", lambda run: (run / "summary.json").write_text("{nope"), "summary.json: not valid JSON"),
    ("npz-not-a-zip", lambda run: (run / "timeseries.npz").write_bytes(b"not a zip"), "timeseries.npz: cannot read"),
    ("scenario-broken", lambda run: (run / "scenario.yaml").write_text("X: {chaser: 5}\n"), "scenario.yaml: X.chaser: expected a mapping"),
    ("scenario-two", lambda run: (run / "scenario.yaml").write_text("A: {}\nB: {}\n"), "scenario.yaml: must hold exactly one scenario"),
    ("no-summary", lambda run: (run / "summary.json").unlink(), "RUN_DIR:"),
]


def _drop_array(run: Path, key: str):
    arrays = dict(np.load(run / "timeseries.npz"))
    arrays.pop(key)
    np.savez(run / "timeseries.npz", **arrays)


@pytest.mark.parametrize("case_id, tamper, expected", REPORT_CASES, ids=[c[0] for c in REPORT_CASES])
def test_report_refuses_a_tampered_run_folder_and_writes_nothing(run_folder, tmp_path, capsys, case_id, tamper, expected):
    run = tmp_path / "run"
    shutil.copytree(run_folder, run)
    tamper(run)
    before = listing(run)
    code = main(["report", str(run)])
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1 and lines[0].startswith("docksim: error: "), err
    assert expected in lines[0], (expected, lines[0])
    assert listing(run) == before


@pytest.mark.parametrize(
    "extra, expected",
    [
        (["--safety-factor", "0.5"], "--safety-factor:"),
        (["--samples-per-contact", "0"], "--samples-per-contact:"),
        (["--accuracy-fraction", "2"], "--accuracy-fraction:"),
        (["--rig", "/nonexistent/rig.yaml"], "--rig:"),
    ],
)
def test_report_refuses_bad_options_and_writes_nothing(run_folder, tmp_path, capsys, extra, expected):
    run = tmp_path / "run"
    shutil.copytree(run_folder, run)
    before = listing(run)
    assert main(["report", str(run), *extra]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and expected in err, err
    assert listing(run) == before


def test_report_on_a_missing_or_non_folder_run_dir(tmp_path, capsys):
    assert main(["report", str(tmp_path / "missing")]) == 2
    assert "RUN_DIR:" in capsys.readouterr().err
    for content in ("", "not a database"):  # A file would be a sweep database; these are not.
        (tmp_path / "f").write_text(content)
        assert main(["report", str(tmp_path / "f")]) == 2
        assert "is neither a run folder nor a sweep database" in capsys.readouterr().err
        assert (tmp_path / "f").read_text() == content
    assert sorted(os.listdir(tmp_path)) == ["f"]


# ---------------------------------------------------------------------------
# Inputs that used to be mishandled and must work.


def test_a_valid_list_index_sets_one_element():
    from docksim_drake.model.scenario import load_scenario, parse_set

    s = load_scenario(overrides=[parse_set("initial.chaser.X_W.translation[0]=-3.1")])
    assert s.initial.chaser.X_W.translation.tolist() == [-3.1, -0.3331, 0.0]


def test_a_mapping_set_merges_into_its_section():
    from docksim_drake.model.scenario import load_scenario, parse_set

    s = load_scenario(overrides=[parse_set("chaser.inertia=[100, 90, 80]"), parse_set("chaser={mass: 300}")])
    assert s.chaser.mass == 300.0 and s.chaser.inertia == [100.0, 90.0, 80.0]


def test_set_and_file_read_the_same_text_the_same_way(tmp_path):
    """Every value the file accepts, --set accepts with the same result, and the
    reverse; YAML's `yes` is a boolean for a boolean field in both."""
    from docksim_drake.model.scenario import ScenarioError, load_scenario, parse_set

    for path, text in [("stop_on_docking", "yes"), ("duration", "1e-1"), ("chaser.mass", "'300'"), ("chaser.mass", "0x10"),
                       ("duration", "true"), ("chaser.mass", "yes"), ("stop_on_docking", "maybe"), ("duration", "[1]")]:
        section, _, key = path.rpartition(".")
        body = f"{section}: {{{key}: {text}}}" if section else f"{key}: {text}"
        f = tmp_path / "s.yaml"
        f.write_text(f"S:\n  {body}\n")
        results = []
        for load in (lambda: load_scenario(f, "S"), lambda: load_scenario(overrides=[parse_set(f"{path}={text}")], name="Defaults")):
            try:
                s = load()
                results.append(("ok", getattr(s.chaser, key) if section else getattr(s, key)))
            except ScenarioError as e:
                results.append(("error", str(e).split(": ", 1)[1] if ": " in str(e) else str(e)))
        assert results[0][0] == results[1][0], (path, text, results)
        if results[0][0] == "ok":
            assert results[0][1] == results[1][1], (path, text, results)


def test_scenario_names_are_sanitised_for_the_default_folder(tmp_path, monkeypatch, capsys):
    f = tmp_path / "s.yaml"
    f.write_text('"../../x": {duration: 0.05}\n"/abs/path": {duration: 0.05}\n')
    monkeypatch.chdir(tmp_path)
    for name in ("../../x", "/abs/path"):
        assert main(["numerical", "--scenario-file", str(f), "--scenario", name, "--no-progress", "--no-report", "--no-preview"]) == 0
    capsys.readouterr()
    runs = sorted(p.name for p in (tmp_path / "runs").iterdir())
    assert len(runs) == 2 and runs[0].startswith("abs_path-") and runs[1].startswith("x-"), runs
    assert sorted(os.listdir(tmp_path)) == ["runs", "s.yaml"]
    for run in (tmp_path / "runs").iterdir():
        from docksim_drake.model.scenario import load_scenario, scenario_names

        names = scenario_names(run / "scenario.yaml")  # The name survives as text.
        assert names[0] in ("../../x", "/abs/path")
        load_scenario(run / "scenario.yaml", names[0])
