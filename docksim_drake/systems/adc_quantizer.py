"""AdcQuantizer: an analogue-to-digital converter's rounding to its resolution, and its
full-scale flag: the two stages of a sensor's read-out that Drake has no primitive for."""

import math
import operator
from collections.abc import Sequence

from pydrake.systems.framework import BasicVector, LeafSystem, NumericParameterIndex


def quantize(value: float, resolution: float) -> float:
    """``value`` rounded to the nearest whole multiple of ``resolution`` (ties to even).

    A ``resolution`` of 0 means no quantisation; a non-finite ``value`` (±inf, NaN) is
    returned as it is, for the interlocks downstream to see.
    """
    if resolution == 0.0:
        return value
    steps = value / resolution
    if not math.isfinite(steps):
        return value
    return resolution * round(steps)


def at_full_scale(values: Sequence[float], full_scale: Sequence[float]) -> bool:
    """True when any channel's magnitude has reached its full scale (``inf``: none).

    A reading at full scale cannot tell whether the true value was at it or beyond it,
    so it is flagged either way. NaN is never at full scale.
    """
    return any(map(operator.ge, map(abs, values), full_scale))


def adc_reading(values: list[float], resolution: list[float], full_scale: Sequence[float]) -> list[float]:
    """``[quantize(v_i, r_i) for each channel] + [1.0 if at_full_scale else 0.0]``.

    The hot-path form: plain floats, one pass, the checks for non-finite values only
    when a value is not finite.
    """
    try:
        reading = [r * round(v / r) if r else v for v, r in zip(values, resolution)]
    except (OverflowError, ValueError):  # round() of ±inf or NaN.
        reading = [quantize(v, r) for v, r in zip(values, resolution)]
    reading.append(1.0 if at_full_scale(reading, full_scale) else 0.0)
    return reading


class AdcQuantizer(LeafSystem):
    """Rounds each channel to its resolution and flags a reading at full scale.

    .. pydrake_system::

        name: AdcQuantizer
        input_ports:
        - u
        output_ports:
        - reading

    For an n-channel ``u``, ``reading`` has n + 1 elements (``adc_reading``): the n
    quantised channels, ``quantize(u_i, resolution_i)``, then the saturation flag, 1.0
    when any quantised channel's magnitude is at or beyond its ``full_scale``, else 0.0.
    One output rather than two, because each Python output callback costs a few µs in
    the 10 kHz loop; a ``Demultiplexer`` splits it. The clip to ±full scale itself is
    the job of a Drake ``Saturation`` after this system, with the same ``full_scale``.

    The resolution is a numeric parameter (a sweep may vary it in the Context); the full
    scale is a constructor argument, because it also sets the limits of that
    ``Saturation`` stage and whether it exists at all. Stateless.
    """

    def __init__(self, resolution: Sequence[float], full_scale: Sequence[float]):
        super().__init__()
        if len(resolution) != len(full_scale):
            raise ValueError(f"resolution has {len(resolution)} channels, full_scale {len(full_scale)}")
        size = len(resolution)
        self._full_scale = tuple(float(s) for s in full_scale)
        self._resolution_index = NumericParameterIndex(
            self.DeclareNumericParameter(BasicVector([float(r) for r in resolution]))
        )
        self._u_input = self.DeclareVectorInputPort("u", size)
        self._reading_output = self.DeclareVectorOutputPort(
            "reading",
            size + 1,
            self._calc_reading,
            prerequisites_of_calc={self._u_input.ticket(), self.numeric_parameter_ticket(self._resolution_index)},
        )

    def get_u_input_port(self):
        return self._u_input

    def get_reading_output_port(self):
        return self._reading_output

    def get_mutable_resolution(self, context) -> BasicVector:
        """The resolution parameter in ``context`` (this system's context)."""
        return context.get_mutable_numeric_parameter(self._resolution_index)

    def _calc_reading(self, context, output):
        # Hot path (each sensor sample): plain floats.
        output.SetFromVector(
            adc_reading(
                self._u_input.Eval(context).tolist(),
                context.get_numeric_parameter(self._resolution_index).value().tolist(),
                self._full_scale,
            )
        )
