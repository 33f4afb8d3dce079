"""Real-time pacing of the HIL loop (docs/hil_rig.md, "Real-time pacing").

With `Simulator.set_target_realtime_rate(rate)`, Drake's Simulator sleeps at the start
of each step until the wall clock has caught up with the simulated time (at `rate`):
a step that starts on time and computes faster than its period ends before its
deadline, the wall-clock instant of the simulated time at its end.  `LatenessMonitor`,
a step hook of the runners, measures each step's lateness, the wall time at its end
minus that deadline, from Drake's own clock (`Simulator.get_actual_realtime_rate`, which
counts from the instant `Simulator.Initialize` reset the statistics): negative when the
step finished early, positive (an overrun) when it finished after its deadline.  A
loop that falls behind stays behind: Drake does not skip steps, so after one overrun
the next steps are late too until the loop has caught up.
"""

from __future__ import annotations

from typing import Optional

import numpy as np


class LatenessMonitor:
    """A step hook (`HilSim.run(hooks=[...])`) recording the lateness of every step of a
    simulator paced at `rate` × real time [s]."""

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


def timing_summary(lateness: np.ndarray, rate: float = 1.0) -> dict:
    """p50, p99 and max of `lateness` [s] in µs, the overruns (lateness > 0), the steps,
    and a histogram of the lateness (HISTOGRAM_BINS bins over its range, µs)."""
    lateness = np.asarray(lateness, dtype=float)
    if not len(lateness):
        return {"rate": rate, "steps": 0, "p50_us": None, "p99_us": None, "max_us": None, "overruns": 0, "histogram": None}
    us = lateness * 1e6
    counts, edges = np.histogram(us, bins=HISTOGRAM_BINS)
    return {
        "rate": rate,
        "steps": int(len(lateness)),
        "p50_us": float(np.percentile(us, 50)),
        "p99_us": float(np.percentile(us, 99)),
        "max_us": float(us.max()),
        "overruns": int(np.count_nonzero(lateness > 0.0)),
        "histogram": {"edges_us": edges.tolist(), "counts": counts.tolist()},
    }


HISTOGRAM_BINS = 50  # Bins of the lateness histogram in hil.timing (for the report).
