"""Contacts and event times in a sampled run: the one implementation that the summary,
the report, the requirements and the verification share.

Samples are either integrator steps (the run's own logs) or the `log_period` grid of
timeseries.npz; event times are interpolated linearly between the two samples around a
crossing, on the quantity that defines the event, so that they do not depend on where
the samples fall.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np


def contact_intervals(penetration: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) sample index of every maximal run of samples with penetration > 0."""
    inside = np.asarray(penetration) > 0.0
    edges = np.diff(np.concatenate(([0], inside.astype(np.int8), [0])))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return list(zip(starts.tolist(), ends.tolist()))


def interpolated_crossing(t: np.ndarray, value: np.ndarray, k: int, threshold: float = 0.0) -> float:
    """The time `value` crosses `threshold` between samples k and k + 1, linearly
    interpolated (clamped to the interval; the later sample if the two are equal)."""
    v0, v1 = float(value[k]), float(value[k + 1])
    s = (threshold - v0) / (v1 - v0) if v1 != v0 else 1.0
    return float(t[k] + min(max(s, 0.0), 1.0) * (t[k + 1] - t[k]))


def crossing_time(t: np.ndarray, value: np.ndarray, threshold: float, rising: bool) -> Optional[float]:
    """First time `value` crosses `threshold` (upward if `rising`: value > threshold;
    else value ≤ threshold), interpolated between the two samples around the crossing;
    the first sample's time if it is already beyond; None if never."""
    beyond = value > threshold if rising else value <= threshold
    idx = np.flatnonzero(beyond)
    if not len(idx):
        return None
    k = int(idx[0])
    if k == 0:
        return float(t[0])
    return interpolated_crossing(t, value, k - 1, threshold)


def contact_onsets(penetration: np.ndarray) -> int:
    """The number of contact onsets (a run that starts in contact counts one)."""
    return len(contact_intervals(penetration))


@dataclass
class Contact:
    """One contact of the probe tip with the drogue: a run of samples with δ > 0."""

    first: int  # Index of its first sample with δ > 0.
    last: int  # Index of its last sample with δ > 0.
    t_on: float  # Onset, δ = 0 interpolated between the samples around it [s].
    t_off: float  # Release, likewise [s]; the last sample's time if cut by the run's end.
    complete: bool  # False when the run starts or ends in contact.

    @property
    def duration(self) -> float:
        return self.t_off - self.t_on


def find_contacts(t: np.ndarray, penetration: np.ndarray) -> list[Contact]:
    """The contacts of a sampled run, with interpolated onset and release times."""
    n = len(t)
    out = []
    for a, b in contact_intervals(penetration):
        t_on = interpolated_crossing(t, penetration, a - 1) if a > 0 else float(t[a])
        t_off = interpolated_crossing(t, penetration, b) if b < n - 1 else float(t[b])
        out.append(Contact(int(a), int(b), t_on, t_off, bool(a > 0 and b < n - 1)))
    return out


def impact_restitutions(t: np.ndarray, penetration: np.ndarray, penetration_rate: np.ndarray) -> list[Optional[float]]:
    """e = −δ̇_out / δ̇_in of every impact of a sampled run: the normal closing speed at
    the last sample before the onset and the opening speed at the first sample after
    the release (None for an impact cut by the run's start or end: docs/physics.md §4.3)."""
    out = []
    for a, b in contact_intervals(penetration):
        if a == 0 or b >= len(t) - 1 or not penetration_rate[a - 1] > 0.0:
            out.append(None)
            continue
        out.append(float(-penetration_rate[b + 1] / penetration_rate[a - 1]))
    return out
