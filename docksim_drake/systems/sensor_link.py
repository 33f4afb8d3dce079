"""SensorLink: the F/T sensor's data as the simulation receives them, with injected faults."""

from __future__ import annotations

import math
from typing import Optional, Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem, NumericParameterIndex, ValueProducer

from docksim_drake.core.jit import njit
from docksim_drake.physics.vectors import VectorLayout, WRENCH_SIZE

# Fault kinds, as the parameter vector codes them.
DROPOUT, NAN_SAMPLE, BIAS_STEP, LATENCY_SPIKE = 1, 2, 3, 4
KIND_NAMES = {DROPOUT: "sensor_dropout", NAN_SAMPLE: "nan_sample", BIAS_STEP: "bias_step", LATENCY_SPIKE: "latency_spike"}

# One scheduled fault: its kind, the loop samples [k0, k1) it is active over, and its
# values (BIAS_STEP: the added bias, WrenchVector order; LATENCY_SPIKE: the added delay
# in loop samples, then zeros; otherwise zeros).
LINK_FAULT = VectorLayout("LinkFault", [("kind", 1), ("k0", 1), ("k1", 1), ("value", 6)])

_SAMPLE = WRENCH_SIZE + 1  # A sample: the wrench, then its sensor sample time.
LINK_FAULT_SIZE = LINK_FAULT.size


def sample_time(t: float, period: float, sensor_period: Optional[float], latency_samples: int) -> float:
    """The sensor sample time of the reading the simulation receives at time t [s]: the
    loop sample `latency_samples` steps earlier, and within it the sensor's last own
    sample before it (a sample-and-hold at `sensor_period`; None: a new reading every
    loop step).  (`sample_time_of` on floats.)"""
    return sample_time_of(float(t), float(period), -1.0 if sensor_period is None else float(sensor_period), int(latency_samples))


@njit
def sample_time_of(t, period, sensor_period, latency_samples) -> float:
    """`sample_time`, compiled; `sensor_period` ≤ 0 stands for None."""
    u = (math.floor(t / period + 1e-6) - latency_samples) * period
    if not sensor_period > 0.0:
        return u
    return math.floor(u / sensor_period - 1e-9) * sensor_period


@njit
def link_sample_into(sample, wrench, raw, reading, t, period, sensor_period, latency_samples, faults, num_faults, delivered, ring, history):
    """The link's stage at time t, compiled: `raw` (7) the reading received now and its
    sample time, `sample` (7) the sample delivered (a dropout's or a spike's instead),
    `wrench` (6) what the simulation receives (with the bias steps, or NaN); `faults`
    the LINK_FAULT rows, `delivered` and `ring` the link's state (SensorLink's
    docstring).  The one implementation the SensorLink and the fused rig loop
    (systems/rig_loop.py) both run."""
    k = math.floor(t / period + 1e-6)
    for n in range(WRENCH_SIZE):
        raw[n] = reading[n]
    raw[WRENCH_SIZE] = sample_time_of(t, period, sensor_period, latency_samples)
    for n in range(_SAMPLE):
        sample[n] = raw[n]
    bias = np.zeros(WRENCH_SIZE)
    biased = False
    nan = False
    size = LINK_FAULT_SIZE
    for n in range(num_faults):
        base = n * size
        kind, k0, k1 = faults[base], faults[base + 1], faults[base + 2]
        if not k0 <= k < k1:
            continue
        if kind == LATENCY_SPIKE:
            written = int(ring[ring.size - 1])
            m = min(int(faults[base + 3]), history)
            slot = (written - m) % history
            for i in range(_SAMPLE):
                sample[i] = ring[slot * _SAMPLE + i]
        elif kind == DROPOUT:
            for i in range(_SAMPLE):
                sample[i] = delivered[i]
        elif kind == BIAS_STEP:
            for i in range(WRENCH_SIZE):
                bias[i] = faults[base + 3 + i] if not biased else bias[i] + faults[base + 3 + i]
            biased = True
        elif kind == NAN_SAMPLE:
            nan = True
    for i in range(WRENCH_SIZE):
        wrench[i] = math.nan if nan else (sample[i] + bias[i] if biased else sample[i])


@njit
def link_update(delivered, ring, sample, raw, history) -> None:
    """The link's periodic update, in place: the sample delivered is kept (for a
    dropout), the reading received goes into the ring (for a spike)."""
    for i in range(_SAMPLE):
        delivered[i] = sample[i]
    written = int(ring[ring.size - 1])
    slot = written % history
    for i in range(_SAMPLE):
        ring[slot * _SAMPLE + i] = raw[i]
    ring[ring.size - 1] = written + 1


def fault_vector(faults: Sequence[tuple[int, int, int, Sequence[float]]]) -> np.ndarray:
    """The link's parameter vector from (kind, k0, k1, values) tuples (values: up to 6)."""
    rows = []
    for kind, k0, k1, values in faults:
        values = list(values) + [0.0] * (WRENCH_SIZE - len(values))
        rows.append([float(kind), float(k0), float(k1), *map(float, values)])
    return np.array(rows, dtype=float).reshape(-1)


class SensorLink(LeafSystem):
    """The link from the F/T sensor to the simulation (docs/hil_rig.md, "Fault
    injection"): passes each reading on with the age of its sensor sample, and injects the
    scheduled faults.

    .. pydrake_system::

        name: SensorLink
        input_ports:
        - reading
        output_ports:
        - measured_wrench_S
        - sample_age

    ``reading`` is the sensor's wrench as it arrives at the simulation (WrenchVector, after
    the measurement latency of `latency_samples`); ``measured_wrench_S`` is what the
    simulation receives; ``sample_age`` [s] the age now of the sensor sample it came from
    (`sample_time`): what a real rig's watchdog reads off the sensor's sample counter.

    Faults (each active over whole loop samples [k0, k1), numeric parameters laid out as
    LINK_FAULT, `num_faults` of them): a dropout delivers no new sample (the last one is
    kept, so its age grows); a latency spike delivers the sample of `value[0]` loop
    samples earlier (its age grows by as much; at most `history` samples); a bias step
    adds `value` to what is delivered; a NaN sample makes every channel NaN.

    Periodic at `period`: the state holds the last `history` readings (for the spikes)
    and the last sample delivered (for a dropout); the outputs are direct feedthrough of
    the reading, the state and the time.  Built only for a scenario with sensor faults: in
    the 10 kHz loop each Python system costs several µs per step.
    """

    def __init__(
        self,
        period: float,
        *,
        sensor_period: Optional[float],
        latency_samples: int,
        num_faults: int,
        history: int = 1,
        faults=None,
    ):
        super().__init__()
        if not period > 0.0:
            raise ValueError(f"SensorLink: the period must be positive, got {period}")
        self._period = float(period)
        self._sensor_period = None if sensor_period is None else float(sensor_period)
        self._latency = int(latency_samples)
        self._history = max(int(history), 1)
        self._num_faults = int(num_faults)
        defaults = np.zeros(self._num_faults * LINK_FAULT.size) if faults is None else np.asarray(faults, dtype=float)
        if defaults.shape != (self._num_faults * LINK_FAULT.size,):
            raise ValueError(f"SensorLink: {self._num_faults * LINK_FAULT.size} fault parameters expected, got {defaults.shape}")
        self._faults_index = self.DeclareNumericParameter(BasicVector(defaults))
        self._reading_input = self.DeclareVectorInputPort("reading", WRENCH_SIZE)
        # The last sample delivered (wrench before any bias step, and its sample time).
        self._delivered_index = self.DeclareDiscreteState(_SAMPLE)
        # The last `history` readings received and their sample times, as a ring, then the
        # number of readings written so far.
        self._history_index = self.DeclareDiscreteState(self._history * _SAMPLE + 1)
        self._sample_cache = self.DeclareCacheEntry(
            "the delivered sample (wrench, sample time)",
            ValueProducer(allocate=lambda: AbstractValue.Make((None, None, 0.0)), calc=self._calc_sample),
            prerequisites_of_calc={
                self._reading_input.ticket(),
                self.xd_ticket(),
                self.numeric_parameter_ticket(NumericParameterIndex(self._faults_index)),
                self.time_ticket(),
            },
        )
        ticket = {self._sample_cache.ticket()}
        self._wrench_output = self.DeclareVectorOutputPort(
            "measured_wrench_S", WRENCH_SIZE, lambda c, o: o.SetFromVector(self._sample_cache.Eval(c)[1]), prerequisites_of_calc=ticket
        )
        self._age_output = self.DeclareVectorOutputPort(
            "sample_age", 1, lambda c, o: o.SetAtIndex(0, c.get_time() - self._sample_cache.Eval(c)[0][WRENCH_SIZE]),
            prerequisites_of_calc=ticket,
        )
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._update)

    def get_reading_input_port(self):
        return self._reading_input

    def get_measured_wrench_output_port(self):
        return self._wrench_output

    def get_sample_age_output_port(self):
        return self._age_output

    def SetParams(self, context, faults) -> None:
        """Writes the fault schedule (a `fault_vector`) into `context` (this system's)."""
        faults = np.asarray(faults, dtype=float)
        if faults.shape != (self._num_faults * LINK_FAULT.size,):
            raise ValueError(f"SensorLink.SetParams: {self._num_faults} faults expected, got a vector of {faults.shape}")
        context.get_mutable_numeric_parameter(self._faults_index).SetFromVector(faults)

    def GetParams(self, context) -> np.ndarray:
        """The fault schedule (a `fault_vector`) in `context` (this system's)."""
        return context.get_numeric_parameter(self._faults_index).get_value().copy()

    def SetInitialState(self, context, reading) -> None:
        """Starts the link as if `reading` had been received at every sample before
        t = 0 (sample times one sensor period apart), so that a fault at the start
        delivers it rather than zeros."""
        reading = [float(v) for v in reading]
        t0 = context.get_time()
        context.SetDiscreteState(
            self._delivered_index, np.array(reading + [sample_time(t0, self._period, self._sensor_period, self._latency)])
        )
        ring = np.zeros(self._history * _SAMPLE + 1)  # No reading written yet: slot −m mod history is m samples back.
        for m in range(1, self._history + 1):
            slot = (-m) % self._history
            stamp = sample_time(t0 - m * self._period, self._period, self._sensor_period, self._latency)
            ring[slot * _SAMPLE : (slot + 1) * _SAMPLE] = reading + [stamp]
        context.SetDiscreteState(self._history_index, ring)

    def _calc_sample(self, context, value):
        """(raw sample, delivered wrench, active kinds as a bitmask) at the context's time."""
        sample, wrench, raw = np.empty(_SAMPLE), np.empty(WRENCH_SIZE), np.empty(_SAMPLE)
        link_sample_into(
            sample,
            wrench,
            raw,
            self._reading_input.Eval(context),
            context.get_time(),
            self._period,
            -1.0 if self._sensor_period is None else self._sensor_period,
            self._latency,
            context.get_numeric_parameter(self._faults_index).get_value(),
            self._num_faults,
            context.get_discrete_state(self._delivered_index).get_value(),
            context.get_discrete_state(self._history_index).get_value(),
            self._history,
        )
        value.set_value((sample, wrench, raw))

    def _update(self, context, discrete_state):
        sample, _, raw = self._sample_cache.Eval(context)
        link_update(
            discrete_state.get_mutable_value(self._delivered_index),
            discrete_state.get_mutable_value(self._history_index),
            sample,
            raw,
            self._history,
        )
