"""Paced runs hold their deadlines and leave the garbage collector as they found it
(docs/hil_rig.md "Real-time pacing"); a first run's JIT compile is measured apart and
kept out of the real-time factor, and the progress bar ends at the run's end (README,
"Performance").  Properties, not timings: the pacer runs on a fake clock."""

import gc
import time

import numba
import pytest

from docksim_drake.core import jit
from docksim_drake.run import pacing
from docksim_drake.run.numerical_run import summarize
from docksim_drake.core.progress import SimProgress
from docksim_drake.run.runner import DockingSim
from docksim_drake.model.scenario import load_scenario

SHORT = [("initial.axial_gap", -0.1995), ("initial.closing_speed", 0.02), ("duration", 0.03), ("stop_on_docking", False)]


class FakeTime:
    """time.perf_counter_ns and time.sleep of the pacer on a clock the test moves."""

    def __init__(self):
        self.ns = 10**12
        self.slept = []

    def perf_counter_ns(self):
        self.ns += 1000  # Each look at the clock takes 1 µs.
        return self.ns

    def sleep(self, seconds):
        self.slept.append(seconds)
        self.ns += int(seconds * 1e9)


class FakeContext:
    def __init__(self, t):
        self.t = t

    def get_time(self):
        return self.t


def test_the_pacer_waits_for_each_loop_deadline_and_counts_late_steps(monkeypatch):
    clock = FakeTime()
    monkeypatch.setattr(pacing, "time", clock)
    compile_clock = type("Clock", (), {"seconds": 0.0})()
    pacer = pacing.DeadlinePacer(period=1e-3, rate=0.5, clock=compile_clock)  # 2 ms of wall per loop step.
    pacer(FakeContext(0.0))  # Initialize: the epoch.
    epoch = clock.ns
    clock.ns = epoch + 500_000
    pacer(FakeContext(0.5e-3))  # A stop between loop steps: no deadline, no wait.
    assert clock.ns == epoch + 500_000 + 1000 and len(pacer.lateness) == 0
    pacer(FakeContext(1e-3))  # Early: waits until its deadline, asleep then spinning.
    assert clock.ns >= epoch + 2_000_000
    assert clock.slept and sum(clock.slept) <= (2_000_000 - 500_000) * 1e-9
    assert pacer.lateness[0] == pytest.approx(-(2_000_000 - 502_000) * 1e-9)
    clock.ns = epoch + 4_300_000
    pacer(FakeContext(2e-3))  # 0.3 ms late: counted, and no wait.
    assert clock.ns == epoch + 4_301_000
    pacer(FakeContext(2e-3))  # The same step again (a second stop at its time): not counted twice.
    compile_clock.seconds = 0.010  # 10 ms of compile move the deadlines on.
    clock.ns = epoch + 6_000_000
    pacer(FakeContext(3e-3))
    assert pacer.lateness[-1] == pytest.approx((6_001_000 - 16_000_000) * 1e-9)
    # Its wall time to the end of the last step, the compile time left out: 6.001 ms
    # less 10 ms of compile, from the epoch.
    assert pacer.elapsed_s() == pytest.approx((6_001_000 - 10_000_000) * 1e-9)
    summary = pacer.summary()
    assert summary["steps"] == 3 and summary["overruns"] == 1
    assert summary["overrun_fraction"] == pytest.approx(1 / 3)
    assert "1 overruns" in pacer.status()
    for bad in ({"period": 0.0}, {"period": 1e-4, "rate": 0.0}, {"period": 1e-4, "spin_s": -1.0}):
        with pytest.raises(ValueError, match="DeadlinePacer: (the loop period|the real-time rate|spin_s)"):
            pacing.DeadlinePacer(**bad)


def test_gc_paused_restores_the_collector_on_an_exception():
    assert gc.isenabled()
    with pytest.raises(KeyboardInterrupt):
        with pacing.gc_paused():
            assert not gc.isenabled() and gc.get_freeze_count() > 0
            raise KeyboardInterrupt
    assert gc.isenabled() and gc.get_freeze_count() == 0
    gc.disable()
    try:
        with pacing.gc_paused():
            pass
        assert not gc.isenabled()  # Left as it was found.
    finally:
        gc.enable()


class Boom(Exception):
    pass


def test_a_paced_run_that_raises_leaves_gc_enabled_and_unfrozen_and_drake_unpaced():
    from docksim_drake.run.hil_run import HilSim
    from docksim_drake.model.hil_scenario import DEFAULT_HIL_FILE, HilScenario

    scenario = load_scenario(DEFAULT_HIL_FILE, "IdealThesis", [("duration", 0.003)], schema=HilScenario)
    sim = HilSim(scenario)
    seen = []

    def explode(root_context):
        seen.append(gc.isenabled())
        if root_context.get_time() > 0.001:
            raise Boom("a hook failed")

    sim.reset(scenario, "IdealThesis")
    with pytest.raises(Boom):
        sim.run([explode], realtime_rate=0.5)
    assert seen and not any(seen)  # Disabled for the loop,
    assert gc.isenabled() and gc.get_freeze_count() == 0  # restored after it.
    assert sim.simulator.get_target_realtime_rate() == 0.0
    sim.reset(scenario, "IdealThesis")
    hil = sim.run(realtime_rate=0.5)
    assert gc.isenabled() and gc.get_freeze_count() == 0
    assert hil.timing["steps"] == len(hil.run.t_step) - 1 == 30  # One deadline per loop step.


def test_the_real_time_factor_leaves_out_a_compile_during_the_run():
    scenario = load_scenario(name="Defaults", overrides=SHORT)
    sim = DockingSim(scenario)
    sim.reset(scenario, "short")
    sim.run()  # Warm.
    measured = []

    def fresh(x):  # A function numba has never compiled: the first call compiles it.
        return x * 2.0 + 1.0

    kernel = numba.njit(fresh)

    def compile_once(root_context):
        if not measured:
            start = time.perf_counter()
            kernel(1.0)
            measured.append(time.perf_counter() - start)

    sim.reset(scenario, "short")
    start = time.perf_counter()
    run = sim.run([compile_once])
    outside = time.perf_counter() - start
    assert 0.0 < run.compile_time_s <= measured[0]
    assert run.wall_time_s + run.compile_time_s <= outside
    summary = summarize(run)
    assert summary["compile_time_s"] == run.compile_time_s
    assert summary["realtime_factor"] == pytest.approx(summary["sim_time_s"] / run.wall_time_s)


def test_a_cold_kernel_is_named_until_its_first_call_writes_the_cache(tmp_path, monkeypatch):
    monkeypatch.setattr(jit, "_CACHE_DIR", str(tmp_path / "numba-test"))
    monkeypatch.setattr(jit, "KERNELS", [])

    @jit.njit
    def triple(x):
        return 3.0 * x

    assert jit.cold_kernels() == [triple.__qualname__]
    with jit.CompileClock() as clock:
        triple(2.0)
    assert jit.cold_kernels() == [] and clock.compiles == 1 and clock.seconds > 0.0
    jit.record_compile(clock.seconds, 1)
    assert jit.compile_estimate_s(10) == pytest.approx(10 * clock.seconds)


def test_the_first_run_announces_the_compile_when_it_starts_and_only_then(monkeypatch, capsys):
    from docksim_drake.cli import main as cli

    def fresh(x):
        return x - 1.0

    monkeypatch.setattr(jit, "cold_kernels", lambda: ["contact_force_into"])
    monkeypatch.setattr(jit, "compile_estimate_s", lambda n: 4.2 * n)
    with cli._FirstRunCompile("numerical"):
        pass  # Nothing compiled: nothing said.
    assert capsys.readouterr().err == ""
    with cli._FirstRunCompile("numerical") as note:
        numba.njit(fresh)(1.0)  # A compile starts.
    assert "docksim numerical: compiling kernels, once per install (≈ 4 s" in capsys.readouterr().err
    assert note.clock is None  # Ended: the listener is gone.
    monkeypatch.setattr(jit, "cold_kernels", lambda: [])
    with cli._FirstRunCompile("numerical"):
        numba.njit(lambda x: x + 2.0)(1.0)  # Not docksim's: docksim's kernels are all cached.
    assert capsys.readouterr().err == ""


def test_the_progress_bar_ends_full_at_the_runs_end(capsys):
    progress = SimProgress(4.0, label="HIL")
    for t in (0.0, 0.5, 1.2, 2.0, 2.38):
        progress(FakeContext(t))
    progress.close(2.38)
    assert progress.position == progress.total == 2.38
    assert "2.38/2.38 s simulated" in capsys.readouterr().err.replace("\r", "\n").strip().splitlines()[-1]


def test_a_signal_inside_the_bars_update_leaves_a_bar_that_ends_at_the_runs_end(capsys):
    """The hook runs inside the simulation, so Ctrl-C may raise in the middle of its
    update, after the bar counted the step and before the hook did: the bar then ends
    at the run's end all the same (once it ended 1.5 s past a 150 s bar's end, which
    tqdm cannot print, and the interrupted run was lost)."""
    progress = SimProgress(150.0)
    progress(FakeContext(0.0))
    update = progress._bar.update

    def interrupted_update(n):
        update(n)
        raise KeyboardInterrupt

    progress._bar.update = interrupted_update
    with pytest.raises(KeyboardInterrupt):
        progress(FakeContext(3.0))
    progress._bar.update = update
    progress.close(1.5)  # The interrupted run's last sample is before the step shown.
    assert progress.position == progress.total == 1.5
    assert "1.50/1.50 s simulated" in capsys.readouterr().err.replace("\r", "\n").strip().splitlines()[-1]


def test_a_docking_runs_bar_ends_at_its_docking_time(tmp_path, capsys):
    from docksim_drake.cli.main import main

    out = tmp_path / "run"
    assert main(["numerical", "--out", str(out), "--no-report", "--no-preview"]) == 0
    import json

    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "docked" and summary["sim_time_s"] < 4.0
    bar = [line for line in capsys.readouterr().err.replace("\r", "\n").splitlines() if "s simulated" in line][-1]
    end = f"{summary['sim_time_s']:.2f}"
    assert f"{end}/{end} s simulated" in bar and "100%" in bar
