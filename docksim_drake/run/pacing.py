"""Real-time pacing of the HIL loop (docs/hil_rig.md, "Real-time pacing").

`DeadlinePacer`, a step hook of the runners, holds the loop to the wall clock itself:
step k of a loop of period T paced at `rate` has the deadline epoch + k·T/rate on the
monotonic clock (`time.perf_counter_ns`, the epoch taken when `Simulator.Initialize`
calls the hook), and when a step ends before its deadline the hook waits for it,
sleeping while more than `SPIN_S` remains and spinning on the clock for the rest (an OS
sleep overshoots by tens of µs, a good part of a 100 µs period).  A step's lateness is
the wall time at its end minus its deadline: negative when it finished early, positive
(an overrun) when after.  A loop that falls behind is not skipped ahead: the next steps
start at once, late too, until the loop has caught up.  Simulator stops between two
loop steps (a sensor's own sample-and-hold) are neither deadlines nor waits.  Time the
JIT compiler spends (`jit.CompileClock`) moves the deadlines on: a first run's compile
is no overrun.  `gc_paused` keeps the garbage collector out of the loop.

`LatenessMonitor` measures lateness without pacing, from Drake's own clock, for a
simulator paced by `Simulator.set_target_realtime_rate` (which sleeps at the start of
each step until the wall clock has caught up with the simulated time).
"""

from __future__ import annotations

import contextlib
import gc
import time
from typing import Optional

import numpy as np


class LatenessMonitor:
    """A step hook (`HilSim.run(hooks=[...])`) recording the lateness of every step of a
    simulator paced at `rate` × real time [s]."""

    every_step = True  # Called at every simulator step, also in a chunked run (runner.advance).

    def __init__(self, simulator, rate: float = 1.0):
        if not rate > 0.0:
            raise ValueError(f"LatenessMonitor: the real-time rate must be positive, got {rate}")
        self._simulator = simulator
        self.rate = float(rate)
        self._t0: Optional[float] = None
        self._lateness: list[float] = []

    def __call__(self, root_context) -> None:
        t = root_context.get_time()
        if self._t0 is None:  # Simulator.Initialize: the deadlines count from here.
            self._t0 = t
            return
        elapsed_sim = t - self._t0
        if not elapsed_sim > 0.0:
            return
        actual = self._simulator.get_actual_realtime_rate()  # Simulated over wall time since Initialize.
        wall = elapsed_sim / actual if actual > 0.0 else float("inf")
        self._lateness.append(wall - elapsed_sim / self.rate)

    @property
    def lateness(self) -> np.ndarray:
        """Every step's lateness so far [s] (> 0: finished after its deadline)."""
        return np.array(self._lateness)

    def status(self) -> str:
        """One line for the progress bar: the latest step's lateness and the overruns."""
        if not self._lateness:
            return "lateness —"
        late = self._lateness[-1]
        overruns = sum(1 for v in self._lateness if v > 0.0)
        return f"lateness {late * 1e6:+.0f} µs, {overruns} overruns"

    def summary(self) -> dict:
        """`hil.timing` of summary.json: p50, p99 and max lateness [µs], the number of
        overruns (steps finished after their deadline) and of steps, and the rate."""
        return timing_summary(self.lateness, self.rate)


SPIN_S = 200e-6  # [s] The last part of a wait spent spinning on the clock rather than asleep.


class DeadlinePacer:
    """A step hook (`HilSim.run(hooks=[...])`, last of the hooks) pacing a loop of
    `period` [s] at `rate` × real time with a monotonic deadline per loop step and
    recording every loop step's lateness (module docstring).  `clock`, a
    `jit.CompileClock` running around the run, if given: its compile time moves the
    deadlines on."""

    every_step = True  # Called at every simulator step, also in a chunked run (runner.advance).

    def __init__(self, period: float, rate: float = 1.0, clock=None, spin_s: float = SPIN_S):
        if not period > 0.0:
            raise ValueError(f"DeadlinePacer: the loop period must be positive, got {period}")
        if not rate > 0.0:
            raise ValueError(f"DeadlinePacer: the real-time rate must be positive, got {rate}")
        if not spin_s >= 0.0:
            raise ValueError(f"DeadlinePacer: spin_s must be at least 0, got {spin_s}")
        self.period = float(period)
        self.rate = float(rate)
        self._wall_period_ns = self.period / self.rate * 1e9
        self._spin_ns = int(spin_s * 1e9)
        self._clock = clock
        self._t0: Optional[float] = None
        self._epoch_ns = 0
        self._k = 0
        self._overruns = 0
        self._lateness_ns: list[int] = []

    def __call__(self, root_context) -> None:
        now = time.perf_counter_ns()
        t = root_context.get_time()
        if self._t0 is None:  # Simulator.Initialize: the deadlines count from here.
            self._t0, self._epoch_ns = t, now
            return
        steps = (t - self._t0) / self.period
        k = round(steps)
        if k <= self._k or abs(steps - k) > 1e-6:  # A stop between loop steps, or one already counted.
            return
        self._k = k
        deadline = self._epoch_ns + int(k * self._wall_period_ns)
        if self._clock is not None:
            deadline += int(self._clock.seconds * 1e9)
        late = now - deadline
        self._lateness_ns.append(late)
        if late > 0:
            self._overruns += 1
            return
        if -late > self._spin_ns:
            time.sleep((-late - self._spin_ns) * 1e-9)
        while time.perf_counter_ns() < deadline:
            pass

    @property
    def lateness(self) -> np.ndarray:
        """Every loop step's lateness so far [s] (> 0: finished after its deadline)."""
        return np.array(self._lateness_ns, dtype=float) * 1e-9

    def end_at(self, steps: int) -> None:
        """Keeps the first `steps` loop steps' lateness: those of the run, without the steps
        a stopped fused loop took after its last (HilSim.end_time)."""
        del self._lateness_ns[max(int(steps), 0) :]
        self._overruns = sum(1 for late in self._lateness_ns if late > 0)

    def elapsed_s(self) -> float:
        """The wall time from the epoch to the end of the last loop step kept (`end_at`),
        less the compile time the deadlines moved on by [s]: its deadline's place, k
        periods of wall, plus its lateness (0 before any loop step)."""
        k = len(self._lateness_ns)
        return (k * self._wall_period_ns + self._lateness_ns[-1]) * 1e-9 if k else 0.0

    def status(self) -> str:
        """One line for the progress bar: the latest step's lateness and the overruns."""
        if not self._lateness_ns:
            return "lateness —"
        return f"lateness {self._lateness_ns[-1] * 1e-3:+.0f} µs, {self._overruns} overruns"

    def summary(self) -> dict:
        """`hil.timing` of summary.json (timing_summary)."""
        return timing_summary(self.lateness, self.rate)


@contextlib.contextmanager
def gc_paused():
    """The garbage collector collected once, the survivors frozen (`gc.freeze`) and
    collection disabled for the block; afterwards (also on an exception or Ctrl-C)
    unfrozen and enabled again if it was.  A paced loop allocates little, and a
    collection in it would be a step's overrun."""
    was_enabled = gc.isenabled()
    gc.collect()
    gc.freeze()
    gc.disable()
    try:
        yield
    finally:
        gc.unfreeze()
        if was_enabled:
            gc.enable()


def timing_summary(lateness: np.ndarray, rate: float = 1.0) -> dict:
    """p50, p99 and max of `lateness` [s] in µs, the overruns (lateness > 0) and their
    fraction of the steps, the steps, and a histogram of the lateness (HISTOGRAM_BINS
    bins over its range, µs)."""
    lateness = np.asarray(lateness, dtype=float)
    if not len(lateness):
        return {"rate": rate, "steps": 0, "p50_us": None, "p99_us": None, "max_us": None, "overruns": 0,
                "overrun_fraction": None, "histogram": None}
    us = lateness * 1e6
    counts, edges = np.histogram(us, bins=HISTOGRAM_BINS)
    return {
        "rate": rate,
        "steps": int(len(lateness)),
        "p50_us": float(np.percentile(us, 50)),
        "p99_us": float(np.percentile(us, 99)),
        "max_us": float(us.max()),
        "overruns": int(np.count_nonzero(lateness > 0.0)),
        "overrun_fraction": float(np.count_nonzero(lateness > 0.0) / len(lateness)),
        "histogram": {"edges_us": edges.tolist(), "counts": counts.tolist()},
    }


HISTOGRAM_BINS = 50  # Bins of the lateness histogram in hil.timing (for the report).
