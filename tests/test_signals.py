"""SIGINT and SIGTERM at every phase of every command (README, "When things go wrong"),
as real signals to a real `docksim` process: the exit code is 130 or 143, there is no
traceback, and what is kept is what the README says: a valid summary.json with the
time series whenever anything was simulated, nothing at start-up, never a temporary
file, never half a report.

Every phase is reached by watching the process, not by sleeping: its signal
dispositions in /proc (the handlers are installed), a line on stderr (the progress bar
past 1 %, Meshcat waiting for a browser, the first verification case), a file
appearing (the CSV's temporary file, recording.html).  The scenarios run concurrently,
each in its own process, so the whole module takes about as long as its slowest one."""

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from docksim_drake.report.browser import find_chromium

LONG_RUN = ["--set", "stop_on_docking=false", "escape_distance=1000", "duration=150", "log_period=1e-3",
            "simulator_config.max_step_size=1e-4"]
TIMEOUT = 240.0


def cpu_seconds(pid: int) -> float:
    """The CPU time (user and system) process `pid` has used so far [s]."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


class Child:
    """A docksim process whose stdout and stderr are collected as they come."""

    def __init__(self, args, cwd: Path, group: bool = False):
        self.cwd = cwd
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "docksim_drake.cli.main", *args], cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
            start_new_session=group,
        )
        self.group = group
        self.out, self.err = bytearray(), bytearray()
        self._readers = [threading.Thread(target=self._read, args=(s, b), daemon=True)
                         for s, b in ((self.proc.stdout, self.out), (self.proc.stderr, self.err))]
        for r in self._readers:
            r.start()

    @staticmethod
    def _read(stream, buf):
        for chunk in iter(lambda: stream.read1(4096), b""):
            buf.extend(chunk)

    @property
    def stderr(self) -> str:
        return self.err.decode(errors="replace")

    def wait_until(self, condition, what: str) -> None:
        deadline = time.monotonic() + TIMEOUT
        while not condition():
            if self.proc.poll() is not None:
                raise AssertionError(f"the process ended ({self.proc.returncode}) before {what}: {self.stderr[-2000:]}")
            if time.monotonic() > deadline:
                raise AssertionError(f"timed out waiting for {what}")
            time.sleep(0.005)

    def wait_for_stderr(self, pattern: str) -> None:
        self.wait_until(lambda: re.search(pattern, self.stderr), f"stderr {pattern!r}")

    def wait_for_file(self, folder: Path, pattern: str) -> None:
        def found():
            try:
                return any(re.match(pattern, name) for name in os.listdir(folder))
            except FileNotFoundError:
                return False

        self.wait_until(found, f"a file {pattern!r} in {folder}")

    def handlers_installed(self) -> bool:
        """SIGTERM is caught: docksim's handlers are in place (Python's own catch SIGINT only)."""
        try:
            status = Path(f"/proc/{self.proc.pid}/status").read_text()
        except FileNotFoundError:
            return False
        caught = int(re.search(r"SigCgt:\s*([0-9a-f]+)", status).group(1), 16)
        return bool(caught & (1 << (signal.SIGTERM - 1)))

    def send(self, signum) -> None:
        if self.group:
            os.killpg(self.proc.pid, signum)
        else:
            self.proc.send_signal(signum)

    def finish(self) -> dict:
        rc = self.proc.wait(timeout=TIMEOUT)
        for r in self._readers:
            r.join(timeout=10)
        return {"rc": rc, "stdout": self.out.decode(errors="replace"), "stderr": self.stderr, "cwd": self.cwd}


# ---------------------------------------------------------------------------
# The scenarios: each returns the finished child's result.


def startup_imports_sigint(tmp):
    c = Child(["numerical", "--out", "run", "--no-progress"], tmp)
    c.wait_until(c.handlers_installed, "the handlers")
    c.send(signal.SIGINT)  # While pydrake is being imported.
    return c.finish()


def startup_meshcat_sigterm(tmp):
    c = Child(["numerical", "--out", "run", "--no-progress", "--meshcat"], tmp)
    c.wait_for_stderr("the run starts when a browser connects")
    c.send(signal.SIGTERM)
    return c.finish()


def simulation_two_sigints(tmp):
    c = Child(["numerical", "--out", "run", *LONG_RUN], tmp)
    c.wait_for_stderr(r"\b[1-9]\d*%\|")  # The progress bar is past 1 %.
    c.send(signal.SIGINT)
    time.sleep(0.010)
    c.send(signal.SIGINT)
    return c.finish()


def simulation_sigterm(tmp):
    c = Child(["numerical", "--out", "run", *LONG_RUN], tmp)
    c.wait_for_stderr(r"\b[1-9]\d*%\|")
    c.send(signal.SIGTERM)
    return c.finish()


def csv_write_sigterm(tmp):
    c = Child(["numerical", "--out", "run", "--no-progress", "--no-report", "--no-preview",
               "--set", "stop_on_docking=false", "escape_distance=1000", "duration=8"], tmp)
    c.wait_for_file(tmp / "run", r"^\.timeseries\.csv\..*\.tmp$")
    c.send(signal.SIGTERM)
    return c.finish()


def preview_sigint_to_the_group(tmp):
    c = Child(["numerical", "--out", "run", "--no-progress", "--no-report", "--set", "duration=0.5"], tmp, group=True)
    c.wait_for_file(tmp / "run", r"^recording\.html$")  # The screenshot starts now.
    c.send(signal.SIGINT)  # As a terminal's Ctrl-C: to chromium too.
    return c.finish()


def report_phase_sigterm(tmp):
    c = Child(["numerical", "--out", "run", "--no-progress", "--no-preview", "--set", "duration=1.2"], tmp)
    c.wait_for_file(tmp / "run", r"^recording\.html$")  # The report starts now.
    c.send(signal.SIGTERM)
    return c.finish()


def report_command_sigint(tmp):
    made = subprocess.run([sys.executable, "-m", "docksim_drake.cli.main", "numerical", "--out", "run", "--no-progress",
                           "--no-report", "--no-preview", "--set", "duration=1.2"], cwd=tmp, capture_output=True, timeout=TIMEOUT)
    assert made.returncode == 0, made.stderr
    # The CPU time the report takes after the handlers, measured on a copy (CPU time, not
    # wall time: the other scenarios' load changes the one, not the other) after a first
    # report has compiled whatever kernels were not cached yet; the signal then comes
    # a third of the way through it, in its figures, long before the deferred writing.
    for name in ("warm-up", "timing"):
        shutil.copytree(tmp / "run", tmp / name)
    warm_up = subprocess.run([sys.executable, "-m", "docksim_drake.cli.main", "report", "warm-up"], cwd=tmp,
                             capture_output=True, timeout=TIMEOUT)
    assert warm_up.returncode == 0, warm_up.stderr
    timing = Child(["report", "timing"], tmp)
    timing.wait_until(timing.handlers_installed, "the handlers")
    before = last = cpu_seconds(timing.proc.pid)
    while timing.proc.poll() is None:  # Its own CPU time up to its end (not its children's).
        try:
            last = cpu_seconds(timing.proc.pid)
        except (FileNotFoundError, ProcessLookupError, IndexError, ValueError):
            break
        time.sleep(0.005)
    assert timing.finish()["rc"] == 0, timing.stderr
    report_cpu = last - before
    c = Child(["report", "run"], tmp)
    c.wait_until(c.handlers_installed, "the handlers")
    start = cpu_seconds(c.proc.pid)
    c.wait_until(lambda: cpu_seconds(c.proc.pid) >= start + 0.3 * report_cpu, "a third into the report")
    c.send(signal.SIGINT)
    return c.finish()


def verify_sigterm(tmp):
    c = Child(["verify", "--quick", "--out", "verification"], tmp)
    c.wait_for_stderr(r"docksim verify: .* …")  # The first case is running.
    c.send(signal.SIGTERM)
    return c.finish()


def bench_sigint(tmp):
    c = Child(["bench", "--repeat", "100", "--out", "bench.json"], tmp)
    c.wait_for_stderr(r" 1/100")
    c.send(signal.SIGINT)
    return c.finish()


def view_sigterm(tmp):
    (tmp / "run").mkdir()
    (tmp / "run" / "recording.html").write_text("<html></html>")
    c = Child(["view", "run"], tmp)
    c.wait_until(lambda: b"serving" in c.out, "serving")
    c.send(signal.SIGTERM)
    return c.finish()


def hil_simulation_sigterm(tmp):
    c = Child(["hil", "--out", "run", "--no-report", "--no-recording"], tmp)
    c.wait_for_stderr(r"HIL:\s+[1-9]\d*%\|")  # The rig loop is past 1 %.
    c.send(signal.SIGTERM)
    return c.finish()


def sweep_sigint(tmp):
    spec = str(Path(__file__).resolve().parent.parent / "diagrams" / "sweeps" / "monte_carlo.yaml")
    c = Child(["sweep", spec, "--workers", "1", "--out", "sweep"], tmp)
    c.wait_for_stderr(r"monte_carlo: [1-9]\d*/300 cases")  # A case has finished (of 300).
    c.send(signal.SIGINT)
    return c.finish()


SCENARIOS = [
    startup_imports_sigint, startup_meshcat_sigterm, simulation_two_sigints, simulation_sigterm, csv_write_sigterm,
    report_phase_sigterm, report_command_sigint, verify_sigterm, bench_sigint, view_sigterm, hil_simulation_sigterm,
    sweep_sigint,
]
if find_chromium() is not None:
    SCENARIOS.append(preview_sigint_to_the_group)


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """Runs every scenario concurrently; a scenario's failure is reported by its test.
    The compiled kernels are loaded into the cache first, by one short numerical and one
    short HIL run: each scenario's signal is to land in its own phase, not in a first
    run's JIT compile that a fresh checkout would otherwise do in all of them at once."""
    warm = tmp_path_factory.mktemp("warm-kernels")
    for command in (["numerical", "--set", "duration=0.05"], ["hil", "--set", "duration=0.005"]):
        subprocess.run([sys.executable, "-m", "docksim_drake.cli.main", *command, "--out", str(warm / command[0]),
                        "--no-progress", "--no-report", "--no-recording" if command[0] == "hil" else "--no-preview"],
                       cwd=warm, capture_output=True, timeout=TIMEOUT, check=False)
    folders = {fn.__name__: tmp_path_factory.mktemp(fn.__name__.replace("_", "-")) for fn in SCENARIOS}

    def run(fn):
        tmp = folders[fn.__name__]
        try:
            return fn(tmp)
        except Exception as e:  # noqa: BLE001 — shown in the scenario's own test.
            return {"error": e, "cwd": tmp}

    with ThreadPoolExecutor(max_workers=len(SCENARIOS)) as pool:
        return dict(zip((f.__name__ for f in SCENARIOS), pool.map(run, SCENARIOS)))


def result(results, name: str, code: int) -> dict:
    r = results[name]
    if "error" in r:
        raise r["error"]
    assert r["rc"] == code, r["stderr"][-3000:]
    assert "Traceback" not in r["stderr"], r["stderr"]
    leftovers = [p for p in r["cwd"].rglob("*") if p.name.endswith(".tmp") or p.name == ".docksim.lock"]
    assert leftovers == [], leftovers
    return r


def valid_run_folder(run: Path, status=None) -> dict:
    """summary.json with its schema, the time series complete and consistent with it."""
    from docksim_drake.run.run_schema import check_summary, check_timeseries

    summary = json.loads((run / "summary.json").read_text())
    check_summary(summary)
    series = dict(np.load(run / "timeseries.npz"))
    n = check_timeseries(series)
    assert series["t"][-1] == pytest.approx(summary["sim_time_s"])
    with open(run / "timeseries.csv") as f:
        assert sum(1 for _ in f) == n + 1  # Header and every sample.
    assert (run / "scenario.yaml").is_file()
    if status is not None:
        assert summary["status"] == status, summary
    return summary


def no_report(run: Path) -> None:
    assert not (run / "report.html").exists() and not (run / "requirements.json").exists()
    assert not (run / "plots").exists() or not any((run / "plots").iterdir())


def test_sigint_during_start_up_writes_nothing(results):
    r = result(results, "startup_imports_sigint", 130)
    assert "docksim: interrupted (SIGINT); nothing written" in r["stderr"]
    assert not (r["cwd"] / "run").exists()


def test_sigterm_while_waiting_for_the_browser_removes_the_claimed_folder(results):
    r = result(results, "startup_meshcat_sigterm", 143)
    assert "interrupted (SIGTERM)" in r["stderr"]
    assert not (r["cwd"] / "run").exists()


def test_two_sigints_10_ms_apart_in_the_simulation_keep_the_run(results):
    r = result(results, "simulation_two_sigints", 130)
    summary = valid_run_folder(r["cwd"] / "run", "interrupted")
    assert summary["reason"] == "interrupted by SIGINT"
    assert 1.5 <= summary["sim_time_s"] < 150
    assert "SIGINT: stopped; the run is saved in run/ (summary.json, scenario.yaml, timeseries.npz, timeseries.csv)" in r["stderr"]
    assert not (r["cwd"] / "run" / "recording.html").exists()
    no_report(r["cwd"] / "run")


def test_sigterm_in_the_simulation_keeps_the_run(results):
    r = result(results, "simulation_sigterm", 143)
    summary = valid_run_folder(r["cwd"] / "run", "interrupted")
    assert summary["reason"] == "interrupted by SIGTERM"
    assert r["stdout"].startswith("ThesisWorstCase: interrupted")


def test_sigterm_during_the_csv_write_finishes_it(results):
    r = result(results, "csv_write_sigterm", 143)
    summary = valid_run_folder(r["cwd"] / "run", "docked")  # The run had ended: its own status.
    assert summary["reason"] is None and summary["sim_time_s"] == pytest.approx(8.0)
    assert "SIGTERM: stopped; the run is saved in run/ (summary.json, scenario.yaml, timeseries.npz, timeseries.csv); docksim report" in r["stderr"]
    assert not (r["cwd"] / "run" / "recording.html").exists()


@pytest.mark.skipif(find_chromium() is None, reason="chromium not installed: no preview.png to interrupt")
def test_sigint_to_the_process_group_during_the_preview(results):
    r = result(results, "preview_sigint_to_the_group", 130)
    run = r["cwd"] / "run"
    valid_run_folder(run)
    assert (run / "recording.html").is_file() and not (run / "preview.png").exists()
    assert "preview.png skipped" in r["stderr"]
    no_report(run)


def test_sigterm_during_the_report_leaves_the_run_without_half_a_report(results):
    r = result(results, "report_phase_sigterm", 143)
    run = r["cwd"] / "run"
    valid_run_folder(run)
    assert (run / "recording.html").is_file()
    # The signal comes as recording.html appears, seconds before the report's writing.
    assert "no report: interrupted" in r["stderr"]
    no_report(run)


def test_sigint_during_docksim_report_writes_nothing(results):
    r = result(results, "report_command_sigint", 130)
    run = r["cwd"] / "run"
    valid_run_folder(run)
    assert "interrupted (SIGINT); nothing written" in r["stderr"], r["stderr"]
    no_report(run)


def test_sigterm_during_verify_writes_nothing(results):
    r = result(results, "verify_sigterm", 143)
    assert "docksim verify: interrupted (SIGTERM); nothing written" in r["stderr"]
    assert not (r["cwd"] / "verification").exists()


def test_sigint_during_bench_writes_no_result(results):
    r = result(results, "bench_sigint", 130)
    assert "interrupted" in r["stderr"]
    assert not (r["cwd"] / "bench.json").exists()


def test_sigterm_ends_docksim_view(results):
    result(results, "view_sigterm", 143)


def test_sigterm_in_the_hil_loop_keeps_the_run(results):
    r = result(results, "hil_simulation_sigterm", 143)
    run = r["cwd"] / "run"
    summary = valid_run_folder(run, "interrupted")
    assert summary["reason"] == "interrupted by SIGTERM"
    assert (run / "comparison.json").is_file()


def test_sigint_during_a_sweep_keeps_the_finished_cases(results):
    import sqlite3

    r = result(results, "sweep_sigint", 130)
    assert "interrupted; the finished cases are in" in r["stderr"]
    db = r["cwd"] / "sweep" / "sweep.sqlite"
    with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as con:
        assert con.execute("select count(*) from cases").fetchone()[0] >= 1
