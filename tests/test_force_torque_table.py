"""The F/T reaction table: each stage's property, at Calc level and in short Simulator runs."""

import math
import re

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from pydrake.common import RandomGenerator
from pydrake.common.yaml import yaml_load_typed
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    ConstantVectorSource,
    LinearSystem,
    LogVectorOutput,
    Sine,
    TrajectorySource,
)
from pydrake.trajectories import PiecewisePolynomial

from docksim_drake.systems.force_torque_table import (
    ANTI_ALIAS_FILTER,
    DIAGRAM_NAME,
    ForceTorqueSensor,
    MakeAdc,
    ForceTorqueTable,
    at_full_scale,
    lowpass_noise_ratio,
    lowpass_pole,
    quantize,
)

T = 1e-4  # The HIL loop period, 10 kHz [s].
SIGMA = np.array([0.02, 0.05, 0.1, 0.5, 1.0, 2.0])  # Noise std per channel [N m ×3, N ×3].
RESOLUTION = np.array([0.01, 0.01, 0.02, 0.5, 0.5, 1.0])
RANGE = np.array([5.0, 5.0, 10.0, 100.0, 100.0, 250.0])  # Whole multiples of RESOLUTION.


def eval_table(table, true_wrench, context=None):
    """(measured, saturated) of ``table`` at a fixed input, Calc level."""
    context = context or table.CreateDefaultContext()
    table.GetInputPort("true_wrench_S").FixValue(context, np.asarray(true_wrench, dtype=float))
    return (
        np.array(table.GetOutputPort("measured_wrench_S").Eval(context)),
        np.array(table.GetOutputPort("saturated").Eval(context)),
    )


def simulate(sensor, source, duration, seed=None, latch=False):
    """Runs ``source`` → table for ``duration``; returns (times, true, measured, saturated)
    logged every loop step (what a discrete consumer updating at t_k reads)."""
    builder = DiagramBuilder()
    table = builder.AddSystem(ForceTorqueTable(sensor, T))
    source = builder.AddSystem(source)
    builder.Connect(source.get_output_port(0), table.GetInputPort("true_wrench_S"))
    logs = [
        LogVectorOutput(port, builder, T)
        for port in (source.get_output_port(0), table.GetOutputPort("measured_wrench_S"), table.GetOutputPort("saturated"))
    ]
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    if seed is not None:
        diagram.SetRandomContext(context, RandomGenerator(seed))
    if latch:
        table.SetInitialState(table.GetMyMutableContextFromRoot(context))
    simulator.Initialize()
    simulator.AdvanceTo(duration)
    logs = [log.FindLog(context) for log in logs]
    return (logs[0].sample_times(), *(log.data() for log in logs))


# --- anti-alias filter ---------------------------------------------------------------


def filter_matrices(sensor):
    table = ForceTorqueTable(sensor, T)
    lowpass = table.GetSubsystemByName(ANTI_ALIAS_FILTER)
    assert isinstance(lowpass, LinearSystem)
    assert lowpass.time_period() == T
    return lowpass.A(), lowpass.B(), lowpass.C(), lowpass.D()


def frequency_response(matrices, frequency_hz):
    """H(e^{jΩ}) = C (zI − A)⁻¹ B + D of the discrete system at ``frequency_hz``."""
    A, B, C, D = matrices
    z = np.exp(1j * 2.0 * math.pi * frequency_hz * T)
    return C @ np.linalg.solve(z * np.eye(A.shape[0]) - A, B) + D


@pytest.mark.parametrize("cutoff_hz", [10.0, 300.0, 1000.0, 2500.0, 5000.0])
def test_filter_matrices_give_minus_3_db_at_cutoff_and_unit_dc_gain(cutoff_hz):
    matrices = filter_matrices(ForceTorqueSensor(cutoff_hz=cutoff_hz))
    H = frequency_response(matrices, cutoff_hz)
    np.testing.assert_allclose(np.abs(H), np.eye(6) / math.sqrt(2.0), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(frequency_response(matrices, 0.0).real, np.eye(6), rtol=1e-12, atol=1e-15)
    # Monotone low-pass: above the cutoff the gain is below 1/√2.
    if cutoff_hz < 5000.0:
        assert np.all(np.abs(np.diag(frequency_response(matrices, 1.2 * cutoff_hz))) < 1.0 / math.sqrt(2.0))


def test_pole_lies_above_the_naive_exponential_and_converges_to_it():
    # At a finite rate exp(−2π f_c T) puts the −3 dB point above f_c: the −3 dB pole is
    # larger (slower), the exact discretisation of a lower analogue cutoff.
    for fc in (100.0, 1000.0, 3000.0):
        a = lowpass_pole(fc, T)
        assert 0.0 < a < 1.0
        assert a > math.exp(-2.0 * math.pi * fc * T)
    # As f_c T → 0 the two agree to first order.
    fc = 1.0
    assert lowpass_pole(fc, T) == pytest.approx(math.exp(-2.0 * math.pi * fc * T), rel=1e-7)
    assert lowpass_pole(1000.0, T) == pytest.approx(0.5441, abs=1e-4)
    with pytest.raises(ValueError):
        lowpass_pole(5001.0, T)


def fitted_amplitude(times, y, omega):
    """Amplitude of the sinusoid at ``omega`` that fits ``y`` by least squares."""
    basis = np.column_stack((np.sin(omega * times), np.cos(omega * times)))
    coefficients, *_ = np.linalg.lstsq(basis, y, rcond=None)
    return math.hypot(*coefficients)


@pytest.mark.parametrize("frequency_hz", [1000.0, 300.0])
def test_filter_gain_on_a_sinusoid_at_steady_state(frequency_hz):
    cutoff_hz = 1000.0
    amplitudes = np.array([1.0, 2.0, 3.0, 10.0, 20.0, 30.0])
    omega = 2.0 * math.pi * frequency_hz
    source = Sine(amplitudes, np.full(6, omega), np.linspace(0.0, 2.5, 6))
    times, _, measured, _ = simulate(ForceTorqueSensor(cutoff_hz=cutoff_hz), source, 0.03)
    steady = times > 0.01  # 100 samples: a^100 < 1e-26 of the start-up transient is left.
    gains = [fitted_amplitude(times[steady], measured[i, steady], omega) / amplitudes[i] for i in range(6)]
    expected = abs(frequency_response(filter_matrices(ForceTorqueSensor(cutoff_hz=cutoff_hz)), frequency_hz)[0, 0])
    np.testing.assert_allclose(gains, expected, rtol=1e-9)
    if frequency_hz == cutoff_hz:
        np.testing.assert_allclose(gains, 1.0 / math.sqrt(2.0), rtol=1e-9)


# --- noise ---------------------------------------------------------------------------


def noise_samples(sensor, duration, seed):
    _, _, measured, _ = simulate(sensor, ConstantVectorSource(np.zeros(6)), duration, seed=seed)
    return measured


def assert_mean_and_std(samples, sigma, correlation=0.0):
    """Per channel, mean and standard deviation within 4 standard errors of 0 and σ,
    for Gaussian samples with lag-k correlation correlation^k (AR(1); 0 = white)."""
    n = samples.shape[1]
    rho = correlation
    mean_error = sigma / math.sqrt(n) * math.sqrt((1.0 + rho) / (1.0 - rho))
    std_error = sigma / math.sqrt(2.0 * n) * math.sqrt((1.0 + rho**2) / (1.0 - rho**2))
    mean = samples.mean(axis=1)
    std = samples.std(axis=1, ddof=1)
    assert np.all(np.abs(mean) < 4.0 * mean_error), (mean, mean_error)
    assert np.all(np.abs(std - sigma) < 4.0 * std_error), (std, sigma, std_error)


def lag1_correlation(samples):
    x = samples - samples.mean(axis=1, keepdims=True)
    return (x[:, 1:] * x[:, :-1]).sum(axis=1) / (x * x).sum(axis=1)


def test_white_noise_has_its_std_and_zero_mean_per_channel():
    samples = noise_samples(ForceTorqueSensor(noise_std=SIGMA.tolist()), 2.0, seed=7)
    n = samples.shape[1]
    assert n == 20001
    assert_mean_and_std(samples, SIGMA)
    # White: no correlation between successive samples.
    assert np.all(np.abs(lag1_correlation(samples)) < 4.0 / math.sqrt(n))


def test_filtered_noise_keeps_the_measured_std_and_is_stationary_from_the_start():
    cutoff_hz = 1000.0
    a = lowpass_pole(cutoff_hz, T)
    samples = noise_samples(ForceTorqueSensor(noise_std=SIGMA.tolist(), cutoff_hz=cutoff_hz), 2.0, seed=11)
    n = samples.shape[1]
    assert_mean_and_std(samples, SIGMA, correlation=a)
    # The filter shapes the noise: lag-1 correlation a (Bartlett: se √((1 − a²)/n)).
    assert np.all(np.abs(lag1_correlation(samples) - a) < 4.0 * math.sqrt((1.0 - a * a) / n))
    # Stationary from t = 0: the first reading, over many seeds, has std σ too.
    table = ForceTorqueTable(ForceTorqueSensor(noise_std=SIGMA.tolist(), cutoff_hz=cutoff_hz), T)
    context = table.CreateDefaultContext()
    table.GetInputPort("true_wrench_S").FixValue(context, np.zeros(6))
    first = []
    for seed in range(2000):
        table.SetRandomContext(context, RandomGenerator(seed))
        first.append(np.array(table.GetOutputPort("measured_wrench_S").Eval(context)))
    assert_mean_and_std(np.array(first).T, SIGMA)


def test_noise_std_is_the_measured_std_at_the_sensor_sample_rate():
    sensor = ForceTorqueSensor(noise_std=SIGMA.tolist(), cutoff_hz=1000.0, sample_rate_hz=1000.0)
    samples = noise_samples(sensor, 4.0, seed=3)[:, 1::10]  # One per sensor sample.
    rho = lowpass_pole(1000.0, T) ** 10  # Correlation of readings 10 loop steps apart.
    assert_mean_and_std(samples, SIGMA, correlation=rho)


def test_the_seed_alone_decides_the_noise():
    sensor = ForceTorqueSensor(noise_std=SIGMA.tolist(), cutoff_hz=2000.0)
    first = noise_samples(sensor, 0.01, seed=42)
    again = noise_samples(sensor, 0.01, seed=42)  # A new diagram, the same seed.
    other = noise_samples(sensor, 0.01, seed=43)
    np.testing.assert_array_equal(first, again)
    assert np.all(first[:, 1:] != other[:, 1:])


def test_noise_scale_through_the_filter():
    # Unit white noise through y[k+1] = a y[k] + (1 − a) u[k]: the AR(1) variance.
    for a in (0.1, 0.5441, 0.99):
        assert lowpass_noise_ratio(a) ** 2 == pytest.approx((1.0 - a) ** 2 / (1.0 - a * a), rel=1e-14)


# --- ADC: quantisation, full scale ---------------------------------------------------


@given(
    st.floats(min_value=-1e6, max_value=1e6, allow_nan=False),
    st.floats(min_value=1e-4, max_value=10.0),
)
def test_quantize_rounds_to_the_nearest_level(value, resolution):
    q = quantize(value, resolution)
    assert abs(q - value) <= 0.5 * resolution * (1.0 + 1e-9) + 1e-9 * abs(value)
    assert q / resolution == pytest.approx(round(q / resolution), abs=1e-6)
    assert quantize(q, resolution) == pytest.approx(q, rel=1e-12, abs=1e-12)


def test_quantize_ties_round_up_and_non_finite_values_pass():
    assert quantize(1.25, 0.5) == 1.5 and quantize(-1.25, 0.5) == -1.0
    assert quantize(0.123456789, 0.0) == 0.123456789
    assert quantize(math.inf, 0.5) == math.inf
    assert quantize(-math.inf, 0.5) == -math.inf
    assert math.isnan(quantize(math.nan, 0.5))
    assert at_full_scale([1.0, -2.0], [1.0, math.inf])
    assert at_full_scale([0.0, -2.0], [1.0, 2.0])
    assert not at_full_scale([0.999, -2.0], [1.0, math.inf])
    assert not at_full_scale([math.nan], [1.0])


def test_adc_system_computes_quantize_and_the_flag_bit_for_bit():
    resolution = [0.01, 0.0, 0.02, 0.5, 0.5, 1.0]
    full_scale = [5.0, 5.0, 10.0, 100.0, math.inf, math.inf]
    adc = MakeAdc(resolution, full_scale)
    context = adc.CreateDefaultContext()
    rng = np.random.default_rng(2)
    cases = [rng.uniform(-1.2, 1.2, 6) * np.array(full_scale[:4] + [300.0, 300.0]) for _ in range(500)]
    cases += [
        np.array([0.005, -0.005, 0.01, 0.25, -0.25, 0.5]),  # Ties.
        np.array([0.0, -0.0, 5e-324, 100.0, -100.0, 1e300]),
        np.array([math.inf, math.nan, -math.inf, math.nan, math.inf, -math.inf]),
    ]
    for u in cases:
        adc.get_input_port().FixValue(context, u)
        reading = np.array(adc.get_output_port().Eval(context))
        expected = [quantize(v, r) for v, r in zip(u, resolution)]
        np.testing.assert_array_equal(reading[:6], expected)
        assert reading[6] == (1.0 if at_full_scale(expected, full_scale) else 0.0)
    # One finite full scale, or none: flagged by that channel alone, or never.
    for full_scale, flagged in (([math.inf] * 5 + [2.0], 1.0), ([math.inf] * 6, 0.0)):
        adc = MakeAdc(resolution, full_scale)
        context = adc.CreateDefaultContext()
        adc.get_input_port().FixValue(context, np.full(6, 1e300))
        assert adc.get_output_port().Eval(context)[6] == flagged
        adc.get_input_port().FixValue(context, [1e300] * 5 + [1.0])
        assert adc.get_output_port().Eval(context)[6] == 0.0


def adc_sensor():
    return ForceTorqueSensor(resolution=RESOLUTION.tolist(), range=RANGE.tolist())


def test_quantisation_is_exact_within_range():
    table = ForceTorqueTable(adc_sensor(), T)
    rng = np.random.default_rng(0)
    for _ in range(200):
        u = rng.uniform(-0.95, 0.95, 6) * RANGE
        measured, saturated = eval_table(table, u)
        np.testing.assert_array_equal(measured, RESOLUTION * np.floor(u / RESOLUTION + 0.5))
        assert saturated[0] == (1.0 if np.any(np.abs(measured) >= RANGE) else 0.0)


@pytest.mark.parametrize("channel", range(6))
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_saturation_clips_exactly_and_flags_exactly_then(channel, sign):
    table = ForceTorqueTable(adc_sensor(), T)
    inside = 0.5 * RANGE + 0.3 * RESOLUTION  # Well inside, not on a level.
    expected_inside = RESOLUTION * np.floor(inside / RESOLUTION + 0.5)
    measured, saturated = eval_table(table, inside)
    np.testing.assert_array_equal(measured, expected_inside)
    assert saturated[0] == 0.0
    for overload in (1.0001, 3.0, 1e6):
        u = inside.copy()
        u[channel] = sign * overload * RANGE[channel]
        measured, saturated = eval_table(table, u)
        expected = expected_inside.copy()
        expected[channel] = sign * RANGE[channel]
        np.testing.assert_array_equal(measured, expected)
        assert saturated[0] == 1.0
    # The top level below full scale is not flagged; a reading at full scale is.
    u = inside.copy()
    u[channel] = sign * (RANGE[channel] - RESOLUTION[channel])
    assert eval_table(table, u)[1][0] == 0.0
    u[channel] = sign * (RANGE[channel] - 0.4 * RESOLUTION[channel])  # Rounds to full scale.
    measured, saturated = eval_table(table, u)
    assert measured[channel] == sign * RANGE[channel]
    assert saturated[0] == 1.0


def test_range_alone_clips_and_flags_without_quantising():
    table = ForceTorqueTable(ForceTorqueSensor(range=[1.0, 1.0, 1.0, math.inf, math.inf, 10.0]), T)
    u = np.array([0.123456789, -0.5, 0.99, 1e9, -1e9, 9.87654321])
    measured, saturated = eval_table(table, u)
    np.testing.assert_array_equal(measured, u)
    assert saturated[0] == 0.0
    u[5] = -10.5
    measured, saturated = eval_table(table, u)
    assert measured[5] == -10.0 and saturated[0] == 1.0


# --- the sensor's own sample rate ----------------------------------------------------


def ramp_source(duration):
    """A 6-channel ramp, a different slope per channel, that never repeats a value."""
    slopes = np.array([1.0, -2.0, 3.0, 100.0, -200.0, 300.0])
    values = np.column_stack((np.full(6, 0.1), 0.1 + slopes * duration))
    return TrajectorySource(PiecewisePolynomial.FirstOrderHold([0.0, duration], values))


@pytest.mark.parametrize("steps_per_sample", [1, 4, 10])
def test_the_reading_changes_only_at_the_sensor_sample_times(steps_per_sample):
    rate = 1.0 / (steps_per_sample * T)
    duration = 0.005
    times, true, measured, _ = simulate(ForceTorqueSensor(sample_rate_hz=rate), ramp_source(duration), duration, latch=True)
    n = times.size
    assert n == 51
    changed = np.flatnonzero(np.any(measured[:, 1:] != measured[:, :-1], axis=0)) + 1
    # A sample taken at t_j is read by the loop's next update: changes at j + 1.
    np.testing.assert_array_equal(changed, np.arange(steps_per_sample, n - 1, steps_per_sample) + 1)
    for k in range(1, n):
        j = steps_per_sample * ((k - 1) // steps_per_sample)  # The last sample before t_k.
        np.testing.assert_array_equal(measured[:, k], true[:, j])
    # Latched: the reading at t = 0 is the input at t = 0.
    np.testing.assert_array_equal(measured[:, 0], true[:, 0])


def test_without_latch_the_hold_reads_zero_until_its_first_sample():
    _, true, measured, _ = simulate(ForceTorqueSensor(sample_rate_hz=1000.0), ramp_source(0.001), 0.001)
    np.testing.assert_array_equal(measured[:, 0], np.zeros(6))
    np.testing.assert_array_equal(measured[:, 1], true[:, 0])


# --- bias, ideal, the diagram --------------------------------------------------------


def test_bias_is_added_exactly_and_is_a_context_parameter():
    bias = np.array([0.1, -0.2, 0.3, 10.0, -20.0, 30.0])
    table = ForceTorqueTable(ForceTorqueSensor(bias=bias.tolist()), T)
    u = np.array([1.234567, -7.654321, 1e-9, 1234.5678, -0.001, 4.5e3])
    measured, saturated = eval_table(table, u)
    np.testing.assert_array_equal(measured, u + bias)
    assert saturated[0] == 0.0
    context = table.CreateDefaultContext()
    table.SetParams(context, -2.0 * bias)
    measured, _ = eval_table(table, u, context)
    np.testing.assert_array_equal(measured, u - 2.0 * bias)


def test_bias_through_the_filter_at_steady_state():
    bias = np.array([0.1, -0.2, 0.3, 10.0, -20.0, 30.0])
    u = np.array([1.0, 2.0, -3.0, 400.0, 500.0, -600.0])
    _, _, measured, _ = simulate(ForceTorqueSensor(bias=bias.tolist(), cutoff_hz=500.0), ConstantVectorSource(u), 0.02)
    # From t = 0 the bias is there in full; the true wrench arrives through the filter.
    np.testing.assert_array_equal(measured[:, 0], bias)
    np.testing.assert_allclose(measured[:, -1], u + bias, rtol=1e-12)


def test_ideal_is_an_exact_pass_through():
    # Every other field is ignored, even those that would clip, quantise and delay.
    sensor = ForceTorqueSensor(ideal=True, bias=[1.0] * 6, noise_std=[1.0] * 6, cutoff_hz=10.0, sample_rate_hz=1.0, resolution=[1.0] * 6, range=[1.0] * 6)
    table = ForceTorqueTable(sensor, T)
    assert table.get_name() == DIAGRAM_NAME
    context = table.CreateDefaultContext()
    assert context.num_total_states() == 0
    assert sorted(s.get_name() for s in table.GetSystems()) == ["not_saturated", "pass_through"]
    rng = np.random.default_rng(1)
    for u in (rng.normal(size=6) * 10.0 ** rng.integers(-300, 300, 6), np.array([math.nan, math.inf, -math.inf, 0.0, -0.0, 5e-324])):
        measured, saturated = eval_table(table, u, context)
        np.testing.assert_array_equal(measured, u)
        assert saturated[0] == 0.0


def test_ports_and_their_sizes():
    table = ForceTorqueTable(
        ForceTorqueSensor(noise_std=SIGMA.tolist(), cutoff_hz=1000.0, sample_rate_hz=7000.0, resolution=RESOLUTION.tolist(), range=RANGE.tolist()),
        T,
    )
    assert table.get_name() == DIAGRAM_NAME
    assert table.num_input_ports() == 1 and table.GetInputPort("true_wrench_S").size() == 6
    assert table.num_output_ports() == 3
    assert table.GetOutputPort("measured_wrench_S").size() == 6
    assert table.GetOutputPort("saturated").size() == 1
    assert table.GetOutputPort("filtered_wrench_S").size() == 6  # The signal before the hold, for the delay budget.


@pytest.mark.parametrize(
    "change, field",
    [
        (dict(bias=[0.0] * 5), "bias"),
        (dict(noise_std=[0.0, 0.0, -1.0, 0.0, 0.0, 0.0]), "noise_std[2]"),
        (dict(resolution=[0.0] * 5 + [math.nan]), "resolution[5]"),
        (dict(range=[1.0] * 5 + [0.0]), "range[5]"),
        (dict(cutoff_hz=6000.0), "cutoff_hz"),
        (dict(cutoff_hz=0.0), "cutoff_hz"),
        (dict(sample_rate_hz=-1.0), "sample_rate_hz"),
        (dict(sample_rate_hz=math.inf), "sample_rate_hz"),
    ],
)
def test_invalid_sensor_is_refused_naming_the_field(change, field):
    with pytest.raises(ValueError, match="^" + re.escape(field + ":")):
        ForceTorqueTable(ForceTorqueSensor(**change), T)


def test_sensor_loads_from_yaml():
    sensor = yaml_load_typed(
        schema=ForceTorqueSensor,
        data="{bias: [0, 0, 0, 1, 2, 3], cutoff_hz: 1000, sample_rate_hz: 7000, range: [40, 40, 40, 660, 660, .inf]}",
    )
    assert sensor.cutoff_hz == 1000.0 and sensor.sample_rate_hz == 7000.0 and not sensor.ideal
    assert sensor.range[5] == math.inf and sensor.resolution == [0.0] * 6
    ForceTorqueTable(sensor, T)
    with pytest.raises(RuntimeError, match="unknown"):
        yaml_load_typed(schema=ForceTorqueSensor, data="{noise: [1, 1, 1, 1, 1, 1]}")
