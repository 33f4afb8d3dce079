"""A progress bar in simulated time, as a step hook of the runners.  It ends at the run's
end: a run that docks (or stops) before its duration ends its bar there, full
(README, "Running a scenario")."""

from __future__ import annotations

import sys


class SimProgress:
    """A tqdm bar on stderr over `total` simulated seconds, updated from a runner's
    step hook at most every 1 % of the total; use as a context manager.  `status`, if
    given, is called at each update for a short text shown after the bar (e.g. a paced
    run's lateness)."""

    def __init__(self, total: float, label: str = "", enabled: bool = True, status=None):
        self.total = float(total)
        self._bar = None
        self._shown = 0.0
        self._status = status
        if enabled:
            from tqdm import tqdm

            self._bar = tqdm(
                total=self.total,
                desc=label or None,
                unit="s sim",
                bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s simulated [{elapsed}<{remaining}{postfix}]",
                file=sys.stderr,
                mininterval=0.2,
            )

    def __call__(self, root_context) -> None:
        if self._bar is None:
            return
        t = root_context.get_time()
        if t - self._shown >= 0.01 * self.total:
            if self._status is not None:
                self._bar.set_postfix_str(self._status(), refresh=False)
            self._shown = t
            self._bar.update(t - self._bar.n)

    def __enter__(self) -> "SimProgress":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def position(self) -> float:
        """The simulated time the bar shows [s]."""
        return self._shown

    def close(self, t_end: float | None = None) -> None:
        """Ends the bar; `t_end`, the run's end time, becomes its total and its
        position (full, also when the run ended before `total`)."""
        if t_end is not None:
            self.total = float(t_end)
        if self._bar is not None:
            if t_end is not None:
                # From the bar's own count: a signal raised inside the last update (the
                # hook runs in the simulation) may have left it anywhere up to `t_end`
                # + 1 % of the total; a count past the total makes tqdm drop the total,
                # which the bar's format then cannot print.
                self._bar.total = self.total
                self._bar.n = self.total
            self._bar.close()
            self._bar = None
        if t_end is not None:
            self._shown = self.total
