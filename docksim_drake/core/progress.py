"""A progress bar in simulated time, as a step hook of the runners."""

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
            self._bar.update(t - self._shown)
            self._shown = t

    def __enter__(self) -> "SimProgress":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self, t_end: float | None = None) -> None:
        if self._bar is not None:
            if t_end is not None and t_end > self._shown:
                self._bar.update(t_end - self._shown)
            self._bar.close()
            self._bar = None
