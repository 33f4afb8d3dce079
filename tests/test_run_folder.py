"""Output locations and run folders (docksim_drake/run/run_folder.py), the write order of a
run folder, and the signal handling of docksim_drake/core/signals.py with real signals to
this process."""

import fcntl
import os
import signal
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pytest

from docksim_drake.core import signals
from docksim_drake.core.outputs import atomic_file, write_csv
from docksim_drake.run.run_folder import LOCK_NAME, OutputError, RunFolder, check_file, check_folder, default_run_folder, sanitise_name


@pytest.mark.parametrize(
    "name, safe",
    [
        ("ThesisWorstCase", "ThesisWorstCase"),
        ("../../x", "x"),
        ("/abs/path", "abs_path"),
        ("a b\tc\n", "a_b_c"),
        ("..", "run"),
        ("", "run"),
        ("-rf", "rf"),
        ("é/ü", "run"),
        ("x" * 200, "x" * 80),
    ],
)
def test_names_are_sanitised_to_one_safe_component(name, safe):
    assert sanitise_name(name) == safe
    folder = default_run_folder(name, now=datetime(2026, 1, 2, 3, 4, 5, tzinfo=timezone.utc))
    assert folder == Path("runs") / f"{safe}-20260102T030405Z"


def test_a_run_folder_is_created_locked_and_removed_when_left_empty(tmp_path):
    out = tmp_path / "a" / "b"
    with RunFolder(out) as folder:
        assert out.is_dir() and os.listdir(out) == [LOCK_NAME]
        with pytest.raises(OutputError, match="in use by another docksim command"):
            RunFolder(out).open()
        assert folder.written() == []
    assert not (tmp_path / "a").exists()  # Both folders it created, empty, are gone.


def test_a_folder_that_holds_a_run_is_kept_and_unlocked(tmp_path):
    out = tmp_path / "run"
    with RunFolder(out):
        (out / "summary.json").write_text("{}")
    assert os.listdir(out) == ["summary.json"]
    with pytest.raises(OutputError, match=r"already holds a run \(summary.json\); choose another folder, or `force`"):
        RunFolder(out)


def test_force_clears_the_earlier_run_and_only_it(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    for name in ("summary.json", "report.html", "requirements.json", ".timeseries.csv.abc.tmp"):
        (out / name).write_text("old")
    (out / "plots").mkdir()
    (out / "plots" / "forces.png").write_text("old")
    with RunFolder(out, force=True) as folder:
        assert folder.written() == []
    assert os.listdir(out) == []  # Emptied; kept, as it was not this claim's to create.
    (out / "summary.json").write_text("old")
    (out / "notes.txt").write_text("mine")
    with pytest.raises(OutputError, match=r"not empty and does not hold a docksim run \(it holds notes.txt\)"):
        RunFolder(out, force=True)
    assert sorted(os.listdir(out)) == ["notes.txt", "summary.json"]


def test_a_lock_held_by_another_process_is_respected_and_released_by_the_kernel(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # The other process: takes the lock, waits, dies without unlocking.
        os.close(r)
        fd = os.open(out / LOCK_NAME, os.O_RDWR | os.O_CREAT)
        fcntl.flock(fd, fcntl.LOCK_EX)
        os.write(fd, f"{os.getpid()}\n".encode())
        os.write(w, b"x")
        signal.pause()
        os._exit(0)
    os.close(w)
    os.read(r, 1)
    try:
        with pytest.raises(OutputError, match=rf"in use by another docksim command \(pid {pid}\)"):
            RunFolder(out)
    finally:
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
    with RunFolder(out):  # The kernel released it; the stale lock file is taken over.
        pass
    assert os.listdir(out) == []


def _file(path: Path) -> Path:
    path.write_text("")
    return path


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda t: "", "is empty"),
        (lambda t: "a\x00b", "NUL"),
        (lambda t: _file(t / "f") / "x", "is not a folder"),
        (lambda t: os.symlink(t / "nowhere", t / "d") or t / "d", "dangling symbolic link"),
        (lambda t: "/proc/x", "pseudo file system /proc"),
        (lambda t: "/sys/docksim", "pseudo file system /sys"),
    ],
    ids=["empty", "nul", "under-a-file", "dangling", "proc", "sys"],
)
def test_check_folder_refuses(tmp_path, make, message):
    with pytest.raises(OutputError, match=message):
        check_folder(make(tmp_path), "--out")


def test_check_folder_refuses_too_little_space_or_a_low_file_size_limit(tmp_path):
    free = os.statvfs(tmp_path).f_bavail * os.statvfs(tmp_path).f_frsize
    with pytest.raises(OutputError, match=r"MB free in .*; this run may write up to"):
        check_folder(tmp_path / "run", needed_bytes=free + 10**9)
    check_folder(tmp_path / "run", needed_bytes=1)
    import resource

    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    resource.setrlimit(resource.RLIMIT_FSIZE, (10_000, hard))
    try:
        with pytest.raises(OutputError, match=r"file-size limit \(ulimit -f\) is 0.0 MB"):
            check_folder(tmp_path / "run", largest_file_bytes=20_000)
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
    assert os.listdir(tmp_path) == []


def test_check_file(tmp_path):
    with pytest.raises(OutputError, match="is a folder; give a file name"):
        check_file(tmp_path)
    (tmp_path / "dev").symlink_to("/dev/null")
    with pytest.raises(OutputError, match="not a regular file"):
        check_file(tmp_path / "dev")
    assert check_file(tmp_path / "new" / "bench.json") == tmp_path / "new" / "bench.json"
    assert sorted(os.listdir(tmp_path)) == ["dev"]


def test_an_interrupted_atomic_write_leaves_no_temporary_file(tmp_path):
    with pytest.raises(KeyboardInterrupt):
        with atomic_file(tmp_path / "x.csv") as f:
            f.write(b"partial")
            raise KeyboardInterrupt
    assert os.listdir(tmp_path) == []


def test_the_streamed_csv_equals_the_arrays(tmp_path):
    from docksim_drake.core import outputs
    n = outputs.CSV_CHUNK_ROWS * 2 + 7  # Three chunks.
    arrays = {"t": np.arange(n) * 1e-4, "p": np.random.default_rng(0).normal(size=(n, 3)), "zone": np.arange(n) % 3}
    write_csv(tmp_path / "t.csv", arrays)
    data = np.loadtxt(tmp_path / "t.csv", delimiter=",", skiprows=1)
    assert data.shape == (n, 5)
    np.testing.assert_allclose(data[:, 1:4], arrays["p"], rtol=1e-9)
    assert (tmp_path / "t.csv").read_text().splitlines()[0] == "t,p_x,p_y,p_z,zone"


# ---------------------------------------------------------------------------
# signals.py, with real signals to this process.


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_the_first_signal_interrupts_later_ones_are_deferred(signum):
    with signals.handling():
        with pytest.raises(signals.Interrupted) as e:
            os.kill(os.getpid(), signum)
            signal.sigtimedwait([], 0.01) if hasattr(signal, "sigtimedwait") else None
            for _ in range(1000):
                pass
        assert e.value.signum == signum and isinstance(e.value, KeyboardInterrupt)
        os.kill(os.getpid(), signal.SIGINT)  # A second signal: recorded, not raised.
        for _ in range(1000):
            pass
        assert signals.received() == signum
        assert signals.exit_code(0) == 128 + signum
    assert signals.received() is None and signal.getsignal(signal.SIGTERM) == signal.SIG_DFL


def test_a_signal_while_deferred_is_raised_on_entering_a_simulation():
    with signals.handling():
        with signals.deferred():
            os.kill(os.getpid(), signal.SIGTERM)
            for _ in range(1000):
                pass
            assert signals.received() == signal.SIGTERM  # Recorded, not raised.
            with pytest.raises(signals.Interrupted):
                with signals.interruptible():
                    pytest.fail("the simulation must not start")
        assert signals.exit_code(1) == 143


def test_a_file_size_limit_is_an_error_not_a_kill(tmp_path):
    import resource

    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    with signals.handling():
        resource.setrlimit(resource.RLIMIT_FSIZE, (1000, hard))
        try:
            with pytest.raises(OSError):
                with atomic_file(tmp_path / "big") as f:
                    f.write(b"x" * 5000)
        finally:
            resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
    assert os.listdir(tmp_path) == []


def test_force_replaces_an_earlier_run_and_leaves_nothing_of_it(tmp_path, capsys):
    """A second run with --force and --no-report into the first run's folder: the first
    run's report.html, requirements.json and plots/ are gone."""
    from docksim_drake.cli.main import main

    out = tmp_path / "run"
    short = ["--no-progress", "--no-preview", "--set", "duration=0.3"]
    assert main(["numerical", "--out", str(out), *short]) == 0
    assert (out / "report.html").is_file() and (out / "plots").is_dir()
    assert main(["numerical", "--out", str(out), *short, "--no-report"]) == 2  # Refused without --force.
    assert main(["numerical", "--out", str(out), *short, "--no-report", "--force"]) == 0
    capsys.readouterr()
    assert sorted(os.listdir(out)) == ["recording.html", "scenario.yaml", "summary.json", "timeseries.csv", "timeseries.npz"]
