"""The HIL loop as assembled: every stage's delay where docs/physics.md §6.6 says it is,
measured in the closed loop from the logs of one run, and a head-on impact through the
ideal rig against a 1-DOF discrete-loop model written here, with no package code.

The model is what the docs say the loop does at each loop sample t_k: the hardware sees
the simulated pose of N_c samples ago; the contact force of the hardware reaches the
simulation N_m samples later; the simulation takes a semi-implicit Euler step with the
force it holds (v_{k+1} = v_k + T·F_k/m, x_{k+1} = x_k + T·v_{k+1}, the discrete
plant's step for free bodies).  Drake's own ordering of discrete updates must not add
or remove a sample anywhere.
"""

import math

import numpy as np
import pytest

from docksim_drake.run.hil_results import summarize_hil
from docksim_drake.run.hil_run import HilSim
from docksim_drake.model.hil_scenario import load_hil_scenario
from docksim_drake.model.scenario import parse_set

T = 1e-4  # The presets' loop period [s].
# A head-on impact on the drogue's base: the tip centre starts 0.19 m inside the mouth plane.
HEAD_ON = ("initial.axial_gap=-0.19", "stop_on_docking=false", "duration=0.13", "rig.interlocks.contact_force_limit=null")


LOOP = "fused"  # rig.loop of the module's current parameter (`loop`).


@pytest.fixture(scope="module", params=["fused", "modular"], autouse=True)
def loop(request):
    """Every test of the assembled loop runs through both loops (docs/architecture.md,
    "The fused rig loop"): the fused one and the modular diagram."""
    global LOOP
    LOOP = request.param
    yield request.param
    LOOP = "fused"


def head_on(*overrides, name="IdealHeadOn"):
    return load_hil_scenario(None, name, [parse_set(o) for o in (*HEAD_ON, *overrides, f"rig.loop={LOOP}")])


def run(scenario):
    assert scenario.rig.loop == LOOP
    sim = HilSim(scenario)
    sim.reset(scenario)
    hil = sim.run()
    return hil, summarize_hil(hil)


def tip_in_lab(kinematics, p_PlP):
    """Probe-tip positions in L from FRAME_KINEMATICS rows (w, x, y, z quaternion first)."""
    w, x, y, z = (kinematics[:, i] for i in range(4))
    R = np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )
    return kinematics[:, 4:7] + R @ p_PlP


@pytest.mark.parametrize("command, measurement", [(0, 0), (1, 0), (0, 1), (2, 3)])
def test_every_stage_delay_is_its_configured_number_of_samples_in_the_closed_loop(command, measurement):
    hil, summary = run(head_on("contact.friction=none", f"rig.latency.command_samples={command}", f"rig.latency.measurement_samples={measurement}"))
    rig = hil.rig
    K = len(hil.run.t_step)
    # The command latency: what the hexapod receives is the command `command` samples ago.
    np.testing.assert_array_equal(rig["hexapod_command"][command:], rig["platform_command"][: K - command])
    # The ideal hexapod: the achieved pose is what it receives, in the same sample.
    np.testing.assert_array_equal(rig["platform_kinematics"], rig["hexapod_command"])
    # The measurement latency: the simulation receives the reading `measurement` samples ago.
    np.testing.assert_array_equal(rig["measured_wrench_S"][measurement:], rig["sensor_reading_S"][: K - measurement])
    # The ideal sensor: the reading is the true wrench of the same sample.
    np.testing.assert_array_equal(rig["sensor_reading_S"], rig["true_wrench_S"])
    # The simulation's step: the force received at sample k changes the target's
    # momentum between k and k + 1, by T·F (it is the only force on the target).
    layout = hil.run.body_layout["target"]
    v = hil.run.x_step[:, layout[1] + 3 : layout[1] + 6]
    dp = np.linalg.norm(np.diff(v, axis=0), axis=1) * hil.run.mass["target"]
    received = np.linalg.norm(rig["measured_wrench_S"][:, 3:6], axis=1)
    assert received.max() > 1000.0  # The impact happened.
    np.testing.assert_allclose(dp, T * received[:-1], rtol=1e-9, atol=1e-12)
    # The platform command is the simulated pose of the same sample: its tip is the
    # simulated tip in D, carried into L.
    from docksim_drake.model.hil_scenario import LabFrames

    frames = LabFrames(hil.scenario)
    from docksim_drake.run.hil_results import simulated_probe_in_drogue

    simulated = (frames.X_LD.rotation().matrix() @ simulated_probe_in_drogue(hil).T).T + frames.X_LD.translation()
    np.testing.assert_allclose(tip_in_lab(rig["platform_command"], frames.X_PlP.translation()), simulated, atol=1e-12)
    # The delay budget the run reports agrees, stage by stage.
    stages = {s["stage"]: s["samples"] for s in summary["hil"]["loop_delay"]["stages"]}
    expected = {"command_latency": command, "hexapod": 0, "contact": 0, "sensor_filter": 0, "sensor_hold": 0,
                "measurement_latency": measurement, "loop_period": 1, "platform_command": 0}  # fmt: skip
    for name, samples in expected.items():
        assert stages[name] == pytest.approx(samples, abs=1e-6), name
    assert summary["hil"]["loop_delay"]["total_samples"] == pytest.approx(command + measurement + 1, abs=1e-5)


def test_the_sensor_filter_reads_the_wrench_of_its_own_sample():
    """The anti-alias filter's output at t_{k+1} is a·y_k + (1 − a)·u_k with u_k the
    true wrench logged at t_k: the filter is not a sample early or late in the loop."""
    cutoff = 1000.0
    hil, summary = run(head_on("contact.friction=none", "rig.sensor.ideal=false", f"rig.sensor.cutoff_hz={cutoff}"))
    u, y = hil.rig["true_wrench_S"], hil.rig["filtered_wrench_S"]
    c = 2.0 - math.cos(2.0 * math.pi * cutoff * T)  # The −3 dB pole (docs/physics.md §6.6).
    a = 1.0 / (c + math.sqrt(c * c - 1.0))
    np.testing.assert_allclose(y[1:], a * y[:-1] + (1.0 - a) * u[:-1], rtol=1e-9, atol=1e-9 * np.abs(u).max())
    stages = {s["stage"]: s for s in summary["hil"]["loop_delay"]["stages"]}
    # Its measured group delay is 1/(1 − a) samples (Σ k·h_k of its impulse response).
    assert stages["sensor_filter"]["samples"] == pytest.approx(1.0 / (1.0 - a), rel=1e-3)


def one_dof_head_on(scenario, command, measurement):
    """The head-on impact on the base through an ideal rig with `command` and
    `measurement` samples of latency: (spacecraft restitution, peak force) of a 1-DOF
    loop written from the documented semantics, with the scenario's numbers only."""
    m_C, m_T = scenario.chaser.mass, scenario.target.mass
    p, d = scenario.probe.material, scenario.drogue.material
    E_star = 1.0 / ((1 - p.poisson_ratio**2) / p.youngs_modulus + (1 - d.poisson_ratio**2) / d.youngs_modulus)
    R = scenario.probe.tip_radius
    K = 4.0 / 3.0 * E_star * math.sqrt(R)
    beta = scenario.contact.damping_ratio * K
    gamma = scenario.contact.damping_exponent
    depth = scenario.drogue.cylinder_length + scenario.drogue.cone_length
    gap = depth - 0.19 - R  # From the tip sphere to the base at t = 0.
    w = 1.0 / m_C + 1.0 / m_T  # The pair's mobility along the axis.
    u, s = 0.0, scenario.initial.closing_speed  # Approach since t = 0 and approach speed.
    history, forces = [], []
    peak, k = 0.0, 0
    while True:
        history.append((u, s))
        pose_u, pose_s = history[max(k - command, 0)]  # The pose the hardware realises.
        delta = pose_u - gap
        forces.append(max(0.0, K * delta**1.5 + beta * delta**gamma * pose_s) if delta > 0.0 else 0.0)
        peak = max(peak, forces[-1])
        F = forces[k - measurement] if k >= measurement else 0.0  # What the simulation holds.
        s = s - T * F * w
        u = u + T * s
        k += 1
        if peak > 0.0 and u < gap and not any(forces[-(command + measurement + 2) :]):
            break
        assert k < 100000
    v_in = scenario.initial.closing_speed
    return -s / v_in, peak


@pytest.mark.parametrize("total", [0, 1, 2, 3, 4, 5])
def test_a_head_on_impact_matches_a_one_dof_discrete_loop(total):
    command, measurement = total // 2, total - total // 2
    scenario = head_on("contact.friction=none", f"rig.latency.command_samples={command}", f"rig.latency.measurement_samples={measurement}")
    _, summary = run(scenario)
    e, peak = one_dof_head_on(scenario, command, measurement)
    assert summary["impacts"] == 1
    assert summary["hil"]["restitution"]["hil"][0] == pytest.approx(e, rel=5e-3)
    assert summary["peak_force_N"]["chaser"]["axial"] == pytest.approx(peak, rel=1e-2)
    if total:  # A delayed loop gives energy to the impact.
        assert e > 1.0


def hertz_gain_constant() -> float:
    """c in e_HIL/e ≈ exp(c·τ/T_c) for a Hertz contact (n = 3/2), by quadrature:
    ½ · (∫k δ̇² dt / KE) · T_c = ½ · (3 I / 0.4) · c_T with I = ∫₀¹ s^½ √(1 − s^{5/2}) ds and
    c_T = 2 ∫₀¹ dx / √(1 − x^{5/2}) (T_c = c_T δ_max / v_0)."""
    s = (np.arange(2_000_000) + 0.5) / 2_000_000
    I = np.mean(np.sqrt(s) * np.sqrt(1.0 - s**2.5))
    u = (np.arange(2_000_000) + 0.5) / 2_000_000  # x = 1 − u²: the 1/√ singularity at x = 1 removed.
    x = 1.0 - u * u
    c_T = 2.0 * np.mean(2.0 * u / np.sqrt(1.0 - x**2.5))
    return 0.5 * (3.0 * I / 0.4) * c_T


def contact_duration(summary_run) -> float:
    g = summary_run.rig["contact_geometry"]
    from docksim_drake.physics.relative_kinematics import CONTACT_GEOMETRY

    return float(np.sum(g[:, CONTACT_GEOMETRY["penetration"]] > 0.0)) * T


@pytest.fixture(scope="module")
def undelayed(loop):
    """The head-on impact through the ideal rig with no latency: e₀ and T_c."""
    hil, summary = run(head_on("contact.friction=none"))
    return summary["hil"]["restitution"]["hil"][0], contact_duration(hil)


@pytest.mark.parametrize("samples", [1, 2, 3])
def test_the_delayed_hertz_rule_holds_for_whole_sample_latencies(undelayed, samples):
    """docs/physics.md §6.2: e_HIL/e₀ ≈ exp(c τ/T_c), c ≈ 5.57 for the Hertz law."""
    e0, T_c = undelayed
    c = hertz_gain_constant()
    assert c == pytest.approx(5.568, abs=1e-3)
    _, summary = run(head_on("contact.friction=none", f"rig.latency.measurement_samples={samples}"))
    assert summary["hil"]["restitution"]["hil"][0] / e0 == pytest.approx(math.exp(c * samples * T / T_c), rel=5e-3)


SLOW_LEGS = ("rig.hexapod.ideal=false", "rig.hexapod.acceleration_limit=1e6", "rig.hexapod.velocity_limit=100",
             "rig.hexapod.encoder_resolution=0", "rig.interlocks.following_error=false")  # fmt: skip


@pytest.mark.parametrize("legs_hz, rule_tolerance", [(1000.0, 0.035), (300.0, 0.035), (100.0, 0.02)])
def test_the_servo_acts_as_a_delay_of_max_t_and_its_lag(undelayed, legs_hz, rule_tolerance):
    """docs/physics.md §6.3: the hexapod's measured delay in the loop is max(T, 2ζ/ω_n),
    and the rule of §6.2 with that delay gives the head-on restitution."""
    e0, T_c = undelayed
    zeta = 0.7
    hil, summary = run(head_on("contact.friction=none", *SLOW_LEGS, f"rig.hexapod.servo.natural_frequency_hz={legs_hz}"))
    tau = max(T, 2.0 * zeta / (2.0 * math.pi * legs_hz))
    stages = {s["stage"]: s["samples"] for s in summary["hil"]["loop_delay"]["stages"]}
    assert stages["hexapod"] * T == pytest.approx(tau, rel=0.05)
    e = summary["hil"]["restitution"]["hil"][0]
    assert e / e0 == pytest.approx(math.exp(hertz_gain_constant() * tau / T_c), rel=rule_tolerance)


def test_the_small_lag_rule_fails_for_legs_much_slower_than_the_impact(undelayed):
    """30 Hz legs lag 7.4 ms, 0.6 of the 12.6 ms impact: the hexapod filters the impact
    rather than delaying it, and the rule over-predicts the restitution many times."""
    e0, T_c = undelayed
    _, summary = run(head_on("contact.friction=none", *SLOW_LEGS, "rig.hexapod.servo.natural_frequency_hz=30", "duration=0.25"))
    tau = 2.0 * 0.7 / (2.0 * math.pi * 30.0)
    e = summary["hil"]["restitution"]["hil"][0]
    assert e > 1.5  # It does inject energy ...
    assert math.exp(hertz_gain_constant() * tau / T_c) > 3.0 * e / e0  # ... but far less than the rule says.


def test_friction_in_the_loop_is_resolved_over_the_period():
    """docs/physics.md §6.7: with the law's stiction slope applied explicitly the head-on
    impact's friction chatters at the loop's Nyquist frequency (≈ μ_d f_n of shear); resolved
    over the period it reproduces the numerical model's few newtons."""
    from docksim_drake.model.hil_scenario import numerical_part
    from docksim_drake.run.runner import simulate

    explicit_hil, explicit = run(head_on("rig.friction_resolution=explicit"))
    implicit_hil, implicit = run(head_on())
    reference = simulate(numerical_part(implicit_hil.scenario), "reference")
    from docksim_drake.run.numerical_run import summarize

    ref_shear = summarize(reference)["peak_force_N"]["chaser"]["shear"]
    assert explicit["hil"]["friction_chatter"]["rms_N"] > 100.0
    assert explicit["peak_force_N"]["chaser"]["shear"] > 50.0 * max(ref_shear, 1.0)
    assert implicit["hil"]["friction_chatter"]["rms_N"] < 1.0
    assert abs(implicit["peak_force_N"]["chaser"]["shear"] - ref_shear) <= max(0.05 * ref_shear, 10.0)


@pytest.mark.parametrize("rate_hz", [7000.0, 5000.0])
def test_the_sensor_hold_holds_the_filter_output_of_the_documented_sample(rate_hz):
    """docs/physics.md §6.6: at loop sample k the reading is the hold's last sample t_j
    strictly before t_k, which holds the signal of the first loop sample at or after t_j
    (in the Simulator's double-precision times)."""
    hil, summary = run(head_on("contact.friction=none", "rig.sensor.ideal=false", f"rig.sensor.sample_rate_hz={rate_hz}"))
    signal, reading = hil.rig["filtered_wrench_S"], hil.rig["sensor_reading_S"]
    Ts = 1.0 / rate_hz
    ages = []
    for k in range(1, len(reading)):
        j = max(n for n in range(int(k * T / Ts) + 2) if n * Ts < k * T)  # The hold's last sample before t_k.
        m = min(n for n in range(k + 1) if n * T >= j * Ts)  # The first loop sample at or after it (doubles, as the Simulator's times).
        np.testing.assert_array_equal(reading[k], signal[m])
        ages.append(k - m)
    stages = {s["stage"]: s for s in summary["hil"]["loop_delay"]["stages"]}
    assert stages["sensor_hold"]["configured_samples"] == pytest.approx(np.mean(ages), abs=0.01)  # Over 10 000 samples, not this run's.
    assert stages["sensor_hold"]["samples"] == pytest.approx(np.mean(ages), abs=0.1)  # The centroid of one impact.
