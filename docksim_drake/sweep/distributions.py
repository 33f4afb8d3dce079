"""The distributions a sweep spec draws from (docs/sweeps.md, "Monte Carlo"): `!Uniform`,
`!Normal` (optionally truncated, by inverse-CDF sampling) and `!LogUniform`, each
mapping a uniform number u in [0, 1) to a value in the field's unit."""

from __future__ import annotations

import math
import typing
from dataclasses import dataclass
from statistics import NormalDist


@dataclass(frozen=True)
class Uniform:
    min: float  # Lower bound, in the field's unit.
    max: float  # Upper bound.

    def draw(self, u: float) -> float:
        return self.min + u * (self.max - self.min)


@dataclass(frozen=True)
class Normal:
    mean: float
    std: float  # Standard deviation, > 0.
    min: typing.Optional[float] = None  # Truncation bounds (inverse-CDF sampling, no rejection).
    max: typing.Optional[float] = None

    def draw(self, u: float) -> float:
        d = NormalDist(self.mean, self.std)
        lo = d.cdf(self.min) if self.min is not None else 0.0
        hi = d.cdf(self.max) if self.max is not None else 1.0
        p = min(max(lo + u * (hi - lo), 1e-300), 1.0 - 1e-16)
        x = d.inv_cdf(p)
        if self.min is not None:
            x = max(x, self.min)
        if self.max is not None:
            x = min(x, self.max)
        return x


@dataclass(frozen=True)
class LogUniform:
    min: float  # > 0.
    max: float

    def draw(self, u: float) -> float:
        return math.exp(math.log(self.min) + u * (math.log(self.max) - math.log(self.min)))


DISTRIBUTIONS = {"Uniform": Uniform, "Normal": Normal, "LogUniform": LogUniform}
Distribution = typing.Union[Uniform, Normal, LogUniform]
