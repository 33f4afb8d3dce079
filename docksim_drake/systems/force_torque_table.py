"""The HIL rig's 6-axis force/torque reaction table, composed from Drake primitives.

The drogue sits on a 6-axis F/T sensor (frame S). ``ForceTorqueTable`` builds the
sensor as a small diagram, its stages in the order the physical sensor has them:

1. **strain gauges**: the true wrench plus white Gaussian noise of the bridge and its
   amplifier (``RandomSource`` at the loop period, scaled by a ``Gain``);
2. **anti-alias filter**: a first-order low-pass, a discrete ``LinearSystem`` at the
   loop period (``lowpass_pole`` says how its pole is chosen);
3. **bias**: the gauges' offset (``ConstantVectorSource``, its value a parameter in the
   Context, added by an ``Adder``). Physically the offset is in the gauge signal, ahead
   of the filter; the filter's DC gain is exactly 1, so a constant is the same before or
   after it, and adding it after the filter spares the start-up transient a zero
   initial filter state would give it;
4. **ADC**: the sensor samples at its own rate (``ZeroOrderHold``), rounds to its
   resolution and flags a reading at full scale (a ``SymbolicVectorSystem`` of
   ``quantize`` and ``at_full_scale``, split by a ``Demultiplexer``), and clips to
   ±range (``Saturation``): a reading beyond the range is exactly ±range. Rounding and
   clipping are memoryless, so after the hold they run only when it takes a sample.

No stage is a Python LeafSystem: in the 10 kHz loop each Python callback costs several
µs, and Drake's C++ primitives (the symbolic system evaluates in C++) do the job.

A stage exists only when the sensor has that imperfection (the bias stage always, so
that its parameter is there to set); ``ideal`` gives a bare pass-through. The only
state is the filter's, the hold's and the random source's, all in the Context. The
bias is the one numeric parameter in the Context; the other numbers set the primitives'
constants (gain, filter matrices, hold period, ADC expressions, limits) and whether a
stage exists, so a sweep over them builds a table per value.

``noise_std`` is the standard deviation of the noise in the *measured* wrench (the
figure a datasheet gives, what the sensor shows at rest): with a filter, the gauge noise
is scaled up by ``1 / lowpass_noise_ratio(pole)`` so that the filtered noise has that
deviation, and ``SetRandomContext`` draws the filter's initial state from the same
stationary distribution, so the noise is stationary from t = 0.

Randomness comes only from the Context: ``diagram.SetRandomContext(context,
RandomGenerator(seed))``. A default Context's noise is fixed per diagram instance
(Drake's RandomSource seeds each new instance differently), so a run that must be
reproducible seeds the Context.
"""

import math
import typing
from dataclasses import dataclass, field

import numpy as np
from pydrake.common import RandomDistribution
from pydrake.symbolic import Expression, Variable, floor, if_then_else, logical_or
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import (
    Adder,
    ConstantVectorSource,
    Demultiplexer,
    Gain,
    LinearSystem,
    PassThrough,
    RandomSource,
    Saturation,
    SymbolicVectorSystem,
    ZeroOrderHold,
)

from docksim_drake.physics.vectors import WRENCH_SIZE

DIAGRAM_NAME = "force_torque_table"

# Names of the stages inside the diagram (``diagram.GetSubsystemByName``).
NOISE_SOURCE = "noise_source"
NOISE_GAIN = "noise_gain"
GAUGE_SUM = "gauge_signal"
ANTI_ALIAS_FILTER = "anti_alias_filter"
BIAS_SOURCE = "bias"
BIAS_SUM = "biased_signal"
SENSOR_SAMPLE = "sensor_sample"
ADC = "adc"
ADC_SPLIT = "adc_split"
FULL_SCALE = "full_scale"
PASS_THROUGH = "pass_through"
NOT_SATURATED = "not_saturated"


def _zeros() -> list[float]:
    return [0.0] * WRENCH_SIZE


@dataclass
class ForceTorqueSensor:
    """The F/T sensor under the drogue. Six-channel fields are in WrenchVector order
    [tx, ty, tz, fx, fy, fz] (torques about S, then forces, S axes). The defaults are a
    sensor with no imperfection (measured = true), with its bias stage in place."""

    ideal: bool = False  # True: measured = true wrench exactly, no stage at all (every other field ignored) [-].
    bias: list[float] = field(default_factory=_zeros)  # Offset in every reading [N m ×3, N ×3].
    noise_std: list[float] = field(default_factory=_zeros)  # Standard deviation of the noise in the measured wrench [N m ×3, N ×3].
    cutoff_hz: typing.Optional[float] = None  # −3 dB frequency of the first-order anti-alias filter; None: no filter [Hz].
    sample_rate_hz: typing.Optional[float] = None  # The sensor's own output rate; None: a new reading every loop step [Hz].
    resolution: list[float] = field(default_factory=_zeros)  # Quantisation step per channel; 0: not quantised [N m ×3, N ×3].
    range: typing.Optional[list[float]] = None  # Symmetric full scale ±range per channel; None or .inf: unlimited [N m ×3, N ×3].


class SensorFieldError(ValueError):
    """A ForceTorqueSensor field that cannot be built: `field` is its path (``path.field``),
    `problem` what is wrong with it; the message is "field: problem"."""

    def __init__(self, field: str, problem: str):
        super().__init__(f"{field}: {problem}")
        self.field, self.problem = field, problem


def validate_force_torque_sensor(sensor: ForceTorqueSensor, loop_period: float, path: str = "") -> None:
    """Raises SensorFieldError (a ValueError) naming the field (``path.field``) when
    ``sensor`` cannot be built."""
    prefix = f"{path}." if path else ""
    if not (math.isfinite(loop_period) and loop_period > 0.0):
        raise SensorFieldError("loop_period", f"must be positive and finite, got {loop_period}")
    if sensor.ideal:
        return

    def six(name: str, values, lowest: str = "", allow_inf: bool = False):
        # lowest: "" any finite value, "≥ 0" or "> 0".
        if len(values) != WRENCH_SIZE:
            raise SensorFieldError(f"{prefix}{name}", f"needs {WRENCH_SIZE} values [tx, ty, tz, fx, fy, fz], got {len(values)}")
        for i, v in enumerate(values):
            if math.isnan(v) or (math.isinf(v) and not allow_inf):
                raise SensorFieldError(f"{prefix}{name}[{i}]", f"must be finite, got {v}")
            if (lowest == "≥ 0" and v < 0.0) or (lowest == "> 0" and not v > 0.0):
                raise SensorFieldError(f"{prefix}{name}[{i}]", f"must be {lowest}, got {v}")

    six("bias", sensor.bias)
    six("noise_std", sensor.noise_std, "≥ 0")
    six("resolution", sensor.resolution, "≥ 0")
    if sensor.range is not None:
        six("range", sensor.range, "> 0", allow_inf=True)
    nyquist = 0.5 / loop_period
    if sensor.cutoff_hz is not None:
        fc = sensor.cutoff_hz
        if not (math.isfinite(fc) and 0.0 < fc <= nyquist):
            raise SensorFieldError(f"{prefix}cutoff_hz", f"must be in (0, {nyquist:g}] Hz (the loop's Nyquist frequency), got {fc}")
    if sensor.sample_rate_hz is not None:
        rate = sensor.sample_rate_hz
        if not (math.isfinite(rate) and rate > 0.0):
            raise SensorFieldError(f"{prefix}sample_rate_hz", f"must be positive and finite, got {rate}")


def lowpass_pole(cutoff_hz: float, period: float) -> float:
    """The pole a of the discrete first-order low-pass y[k+1] = a y[k] + (1 − a) u[k]
    (unit DC gain) whose gain is exactly 1/√2 (−3 dB) at ``cutoff_hz`` when it runs at
    ``period``.

    The filter's structure is the exact (zero-order-hold) discretisation of an analogue
    first-order low-pass: in the loop every input is held over a period, and
    y[k] is then exactly the analogue output at t_k. Its pole is *not* exp(−2π f_c T),
    whose −3 dB point lies above f_c at a finite rate; it is chosen so that
    |H(e^{jΩ})| = (1 − a) / |e^{jΩ} − a| = 1/√2 at Ω = 2π f_c T, i.e.
    a² − 2 c a + 1 = 0 with c = 2 − cos Ω, the root in (0, 1):
    a = 1 / (c + √(c² − 1)). (At 1 kHz in a 10 kHz loop, a = 0.5441, the discretisation
    of an analogue cutoff of 968.6 Hz; the two agree as f_c T → 0.) Valid up to the
    Nyquist frequency, f_c T ≤ 1/2.

    The filter delays: y[k] depends on inputs up to u[k−1], and its low-frequency group
    delay is 1 / (1 − a) samples (→ 1/(2π f_c T) + 1/2 as f_c T → 0): 2.19 samples, 0.22 ms, at
    1 kHz in a 10 kHz loop. In the HIL loop this lag acts like a measurement latency.
    """
    omega = 2.0 * math.pi * cutoff_hz * period
    if not 0.0 < omega <= math.pi * (1.0 + 1e-12):
        raise ValueError(f"cutoff {cutoff_hz} Hz is not in (0, Nyquist] at a {period} s period")
    s = 2.0 * math.sin(0.5 * omega) ** 2  # c − 1 = 1 − cos Ω, without cancellation.
    return 1.0 / (1.0 + s + math.sqrt(s * (s + 2.0)))


def lowpass_noise_ratio(pole: float) -> float:
    """Standard deviation of y over that of u for y[k+1] = a y[k] + (1 − a) u[k] driven
    by white noise, at steady state: √((1 − a) / (1 + a))."""
    return math.sqrt((1.0 - pole) / (1.0 + pole))


def quantize(value: float, resolution: float) -> float:
    """``value`` rounded to the nearest whole multiple of ``resolution``, ties upward:
    ``resolution · floor(value / resolution + 1/2)``, as the ADC stage computes it.

    A ``resolution`` of 0 means no quantisation; a non-finite ``value`` (±inf, NaN) is
    returned as it is, for the interlocks downstream to see.
    """
    if resolution == 0.0 or not math.isfinite(value):
        return value
    return resolution * math.floor(value / resolution + 0.5)


def at_full_scale(values, full_scale) -> bool:
    """True when any channel's magnitude has reached its full scale (``inf``: none).

    A reading at full scale cannot tell whether the true value was at it or beyond it,
    so it is flagged either way. NaN is never at full scale.
    """
    return any(abs(v) >= s for v, s in zip(values, full_scale))


def MakeAdc(resolution, full_scale) -> SymbolicVectorSystem:
    """The ADC's rounding and full-scale flag as a Drake ``SymbolicVectorSystem``.

    For n channels, input ``u`` (n) and one output of n + 1: ``quantize(u_i,
    resolution_i)`` per channel, then 1.0 when ``at_full_scale`` of those, else 0.0.
    Stateless, evaluated in C++.
    """
    u = [Variable(f"u{i}") for i in range(len(resolution))]
    reading = [Expression(v) if r == 0.0 else r * floor(v / r + 0.5) for v, r in zip(u, resolution)]
    limits = [abs(q) >= s for q, s in zip(reading, full_scale) if math.isfinite(s)]
    flag = if_then_else(logical_or(*limits), 1.0, 0.0) if limits else Expression(0.0)
    return SymbolicVectorSystem(input=u, output=reading + [flag])


def _table_builder(sensor: ForceTorqueSensor, loop_period: float) -> DiagramBuilder:
    """The table's stages in a DiagramBuilder (ForceTorqueTable builds into itself)."""
    validate_force_torque_sensor(sensor, loop_period)
    builder = DiagramBuilder()
    if sensor.ideal:
        through = builder.AddNamedSystem(PASS_THROUGH, PassThrough(WRENCH_SIZE))
        builder.ExportInput(through.get_input_port(), "true_wrench_S")
        builder.ExportOutput(through.get_output_port(), "measured_wrench_S")
        flag = builder.AddNamedSystem(NOT_SATURATED, ConstantVectorSource([0.0]))
        builder.ExportOutput(flag.get_output_port(), "saturated")
        builder.ExportOutput(through.get_output_port(), "filtered_wrench_S")
        return builder

    noise_std = np.asarray(sensor.noise_std, dtype=float)
    has_noise = bool(np.any(noise_std > 0.0))
    pole = lowpass_pole(sensor.cutoff_hz, loop_period) if sensor.cutoff_hz is not None else None
    bias = builder.AddNamedSystem(BIAS_SOURCE, ConstantVectorSource(np.asarray(sensor.bias, dtype=float)))
    noise = None
    if has_noise:
        source = builder.AddNamedSystem(NOISE_SOURCE, RandomSource(RandomDistribution.kGaussian, WRENCH_SIZE, loop_period))
        gauge_std = noise_std if pole is None else noise_std / lowpass_noise_ratio(pole)
        gain = builder.AddNamedSystem(NOISE_GAIN, Gain(gauge_std))
        builder.Connect(source.get_output_port(), gain.get_input_port())
        noise = gain.get_output_port()

    if pole is None:
        # No filter: one adder for the true wrench, the noise and the bias.
        terms = 3 if noise is not None else 2
        total = builder.AddNamedSystem(BIAS_SUM, Adder(terms, WRENCH_SIZE))
        builder.ExportInput(total.get_input_port(0), "true_wrench_S")
        builder.Connect(bias.get_output_port(), total.get_input_port(1))
        if noise is not None:
            builder.Connect(noise, total.get_input_port(2))
    else:
        identity = np.eye(WRENCH_SIZE)
        lowpass = builder.AddNamedSystem(
            ANTI_ALIAS_FILTER,
            LinearSystem(
                A=pole * identity,
                B=(1.0 - pole) * identity,
                C=identity,
                D=np.zeros((WRENCH_SIZE, WRENCH_SIZE)),
                time_period=loop_period,
            ),
        )
        if noise is not None:
            gauges = builder.AddNamedSystem(GAUGE_SUM, Adder(2, WRENCH_SIZE))
            builder.ExportInput(gauges.get_input_port(0), "true_wrench_S")
            builder.Connect(noise, gauges.get_input_port(1))
            builder.Connect(gauges.get_output_port(), lowpass.get_input_port())
            # The filtered noise's stationary distribution, for SetRandomContext.
            lowpass.configure_random_state(np.diag(noise_std**2))
        else:
            builder.ExportInput(lowpass.get_input_port(), "true_wrench_S")
        total = builder.AddNamedSystem(BIAS_SUM, Adder(2, WRENCH_SIZE))
        builder.Connect(lowpass.get_output_port(), total.get_input_port(0))
        builder.Connect(bias.get_output_port(), total.get_input_port(1))
    # Each ADC stage takes `signal`, the output port carrying the wrench so far.
    signal = total.get_output_port()

    if sensor.sample_rate_hz is not None:
        hold = builder.AddNamedSystem(SENSOR_SAMPLE, ZeroOrderHold(1.0 / sensor.sample_rate_hz, WRENCH_SIZE))
        builder.Connect(signal, hold.get_input_port())
        signal = hold.get_output_port()

    full_scale = [math.inf] * WRENCH_SIZE if sensor.range is None else [float(r) for r in sensor.range]
    limited = any(math.isfinite(r) for r in full_scale)
    if limited or any(r > 0.0 for r in sensor.resolution):
        adc = builder.AddNamedSystem(ADC, MakeAdc([float(r) for r in sensor.resolution], full_scale))
        builder.Connect(signal, adc.get_input_port())
        split = builder.AddNamedSystem(ADC_SPLIT, Demultiplexer([WRENCH_SIZE, 1]))
        builder.Connect(adc.get_output_port(), split.get_input_port())
        signal = split.get_output_port(0)
        builder.ExportOutput(split.get_output_port(1), "saturated")
    else:
        flag = builder.AddNamedSystem(NOT_SATURATED, ConstantVectorSource([0.0]))
        builder.ExportOutput(flag.get_output_port(), "saturated")
    if limited:
        limits = np.asarray(full_scale)
        clip = builder.AddNamedSystem(FULL_SCALE, Saturation(-limits, limits))
        builder.Connect(signal, clip.get_input_port())
        signal = clip.get_output_port()
    builder.ExportOutput(signal, "measured_wrench_S")
    builder.ExportOutput(total.get_output_port(), "filtered_wrench_S")
    return builder


class ForceTorqueTable(Diagram):
    """The F/T sensor, a Diagram named "force_torque_table" (stages: module docstring).

    .. pydrake_system::

        name: force_torque_table
        input_ports:
        - true_wrench_S
        output_ports:
        - measured_wrench_S
        - saturated
        - filtered_wrench_S

    ``true_wrench_S`` is the wrench the drogue puts on the sensor, about S, in S axes (a
    WrenchVector); ``measured_wrench_S`` is what the sensor reports (WrenchVector);
    ``saturated`` is [1.0] while any channel of the reading is at its range, else [0.0];
    ``filtered_wrench_S`` is the signal before the sample-and-hold (gauges, filter and
    bias), which the HIL run logs to measure the filter's and the hold's delays apart.

    All discrete stages run at ``loop_period`` except the sample-and-hold, at the
    sensor's own period. Timing, as a discrete consumer updating at the loop's sample
    times sees it: without filter and sample rate the output feeds through at once;
    the filter's output at t_k is from inputs up to t_{k−1} (its lag: ``lowpass_pole``);
    a reading sampled at a sensor sample time is seen by consumers from their next
    update.
    Until the first sensor sample is processed the hold reads zero; call
    ``SetInitialState`` to start it with the reading at t = 0.

    Raises ValueError (naming the field) for an invalid ``sensor``.
    """

    def __init__(self, sensor: ForceTorqueSensor, loop_period: float):
        super().__init__()
        _table_builder(sensor, loop_period).BuildInto(self)
        self.set_name(DIAGRAM_NAME)

    def SetParams(self, context, bias_S) -> None:
        """Writes the bias (WrenchVector, [N m ×3, N ×3]) into `context` (the table's own)."""
        if not self.HasSubsystemNamed(BIAS_SOURCE):
            raise ValueError("an ideal force/torque table has no bias")
        source = self.GetSubsystemByName(BIAS_SOURCE)
        source.get_mutable_source_value(self.GetMutableSubsystemContext(source, context)).SetFromVector(np.asarray(bias_S, dtype=float))

    def GetParams(self, context) -> np.ndarray:
        """The bias in `context` (the table's own); zeros for an ideal table."""
        if not self.HasSubsystemNamed(BIAS_SOURCE):
            return np.zeros(WRENCH_SIZE)
        source = self.GetSubsystemByName(BIAS_SOURCE)
        return source.get_source_value(self.GetSubsystemContext(source, context)).get_value().copy()

    def SetInitialState(self, context) -> None:
        """Loads the sensor's sample-and-hold with its input at the Context's time, as a
        sensor that has been streaming before t = 0 would hold it (Drake's ZeroOrderHold
        starts at zero). Call after ``SetRandomContext`` and once the table's input can be
        evaluated; a table without its own sample rate is left as it is."""
        if not self.HasSubsystemNamed(SENSOR_SAMPLE):
            return
        hold = self.GetSubsystemByName(SENSOR_SAMPLE)
        hold_context = self.GetMutableSubsystemContext(hold, context)
        hold.SetVectorState(hold_context, hold.get_input_port().Eval(hold_context))
