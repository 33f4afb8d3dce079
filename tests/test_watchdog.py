"""The physics watchdog (README, "When things go wrong"): its arithmetic against Drake's
own kinetic energy, the LeafSystem at Calc level, and in the numerical diagram: a
breach ends the run `diverged` with its reason, keeping the data; converged runs never
trip it; every fixed-step or loose-accuracy setting is refused or ends diverged, none
ends docked, escaped or timeout with the energy grown beyond the tolerance."""

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.math import SpatialVelocity
from pydrake.systems.analysis import Simulator, SimulatorStatus
from pydrake.systems.framework import EventStatus

from docksim_drake.cli.main import main
from docksim_drake.run.numerical_run import body_columns, total_kinetic_energy
from docksim_drake.physics.relative_kinematics import CONTACT_GEOMETRY as G
from docksim_drake.run.runner import DockingSim, simulate
from docksim_drake.model.scenario import ScenarioError, fixed_step_bound, load_scenario
from docksim_drake.systems.physics_watchdog import WATCHDOG_PARAMETERS, WATCHDOG_STATUS, PhysicsWatchdog
from docksim_drake.physics.watchdog import (
    ENERGY,
    NON_FINITE,
    OK,
    PENETRATION,
    WatchdogLimits,
    breach,
    contact_timescale,
    hertz_potential,
    kinetic_energy,
)

LIMITS = WatchdogLimits(1e-3, 1e-9, 0.1)


def passive_energy(run) -> np.ndarray:
    """Kinetic + Hertz energy at every logged step, recomputed from the run's logs."""
    ke = total_kinetic_energy(body_columns(run.x_step, run.body_layout), run.mass, run.inertia)
    pen = run.geometry_step[:, G["penetration"]]
    return ke + np.array([hertz_potential(float(d), run.stiffness, run.exponent) for d in pen])


# ---------------------------------------------------------------------------
# The arithmetic.


@settings(max_examples=50, deadline=None)
@given(
    rpy=st.lists(st.floats(-3, 3), min_size=3, max_size=3),
    w=st.lists(st.floats(-2, 2), min_size=3, max_size=3),
    v=st.lists(st.floats(-2, 2), min_size=3, max_size=3),
)
def test_kinetic_energy_equals_the_plants(rpy, w, v):
    scenario = load_scenario(name="ThesisWorstCase")
    sim = DockingSim(scenario)
    sim.reset(scenario)
    plant = sim.plant
    context = plant.GetMyMutableContextFromRoot(sim.context)
    body = plant.GetBodyByName("chaser")
    plant.SetFreeBodyPose(context, body, RigidTransform(RollPitchYaw(rpy), [1.0, 2.0, 3.0]))
    plant.SetFreeBodySpatialVelocity(context, body, SpatialVelocity(w=np.array(w), v=np.array(v)))
    target = plant.GetBodyByName("target")
    plant.SetFreeBodySpatialVelocity(context, target, SpatialVelocity(w=np.zeros(3), v=np.zeros(3)))
    q0, v0 = sim.body_layout["chaser"]
    x = plant.GetPositionsAndVelocities(context)
    kinematics = [*x[q0 : q0 + 7], *x[v0 : v0 + 6]]
    expected = plant.CalcKineticEnergy(context)
    assert kinetic_energy(kinematics, 350.0, (118.0, 96.0, 92.0)) == pytest.approx(expected, rel=1e-12, abs=1e-12)


def test_breach_codes():
    assert breach(1.0, 1.0, 0.0, 0.025, True, LIMITS) == OK
    assert breach(1.0 + 0.9e-3, 1.0, 0.0, 0.025, True, LIMITS) == OK
    assert breach(1.0 + 1.1e-3, 1.0, 0.0, 0.025, True, LIMITS) == ENERGY
    assert breach(1e-9, 0.0, 0.0, 0.025, True, LIMITS) == OK  # At rest: the floor.
    assert breach(2e-9, 0.0, 0.0, 0.025, True, LIMITS) == ENERGY
    assert breach(1.0, 1.0, 0.0026, 0.025, True, LIMITS) == PENETRATION
    assert breach(1.0, 1.0, 0.0024, 0.025, True, LIMITS) == OK
    assert breach(1.0, 1.0, 0.0, 0.025, False, LIMITS) == NON_FINITE
    assert breach(math.nan, 1.0, 0.0, 0.025, True, LIMITS) == NON_FINITE
    assert breach(1.0, 1.0, math.inf, 0.025, True, LIMITS) == NON_FINITE


def test_contact_timescale_is_the_linearised_hertz_oscillator():
    ts = contact_timescale(7.89e8, 1.5, 350.0, 759.0, 2.5e-3)
    k = 1.5 * 7.89e8 * math.sqrt(2.5e-3)
    m = 350.0 * 759.0 / 1109.0
    assert ts.stiffness == pytest.approx(k) and ts.reduced_mass == pytest.approx(m)
    assert ts.period == pytest.approx(2 * math.pi / math.sqrt(k / m))
    assert ts.max_fixed_step == pytest.approx(ts.period / 100)
    # The thesis case: 12.6 ms, hence max_step_size ≤ 1.26e-4 s (README).
    bound = fixed_step_bound(load_scenario(name="ThesisWorstCase"))
    assert bound.period == pytest.approx(12.6e-3, rel=0.01) and bound.max_fixed_step == pytest.approx(1.26e-4, rel=0.01)


# ---------------------------------------------------------------------------
# The LeafSystem.


def kinematics(v=(0.1, 0.0, 0.0), w=(0.0, 0.0, 0.0)):
    return np.array([1.0, 0, 0, 0, 0, 0, 0, *w, *v])


def geometry(penetration=-0.01):
    g = np.zeros(G.size)
    g[G["penetration"]] = penetration
    return g


def make_watchdog():
    parameters = PhysicsWatchdog.parameter_vector(350.0, (118, 96, 92), 759.0, (720, 791, 990), 7.89e8, 1.5, 0.025, LIMITS)
    system = PhysicsWatchdog(parameters)
    context = system.CreateDefaultContext()
    return system, context


def fix(system, context, chaser, target, g):
    system.get_chaser_kinematics_input_port().FixValue(context, chaser)
    system.get_target_kinematics_input_port().FixValue(context, target)
    system.get_contact_geometry_input_port().FixValue(context, g)


def initialize(system, context) -> Simulator:
    """A Simulator of `system` on `context`, initialized: the initialization event has
    set E0 from the inputs."""
    simulator = Simulator(system, context)
    simulator.Initialize()
    return simulator


def test_system_ports_parameters_and_initial_energy():
    system, context = make_watchdog()
    assert [system.get_input_port(i).get_name() for i in range(3)] == ["chaser_kinematics", "target_kinematics", "contact_geometry"]
    assert system.get_status_output_port().size() == WATCHDOG_STATUS.size
    assert len(system.GetParams(context)) == WATCHDOG_PARAMETERS.size
    fix(system, context, kinematics(), kinematics(v=(0, 0, 0)), geometry())
    status = system.status(context)
    assert math.isnan(status[WATCHDOG_STATUS["initial_energy"]])  # A fresh context knows no E0 ...
    assert status[WATCHDOG_STATUS["breach"]] == NON_FINITE
    initialize(system, context)  # ... until initialization.
    status = system.status(context)
    assert status[WATCHDOG_STATUS["initial_energy"]] == pytest.approx(0.5 * 350 * 0.01)
    assert status[WATCHDOG_STATUS["breach"]] == OK and system.reason(context) == ""


@pytest.mark.parametrize(
    "v0, chaser, g, code, words",
    [
        (0.1, kinematics(v=(0.1001, 0, 0)), geometry(), ENERGY, "the total energy rose from 1.75 J"),
        # 3 mm deep at 2 m/s with the energy conserved (kinetic energy turned into Hertz
        # potential): only the penetration limit breaks.
        (2.0, kinematics(v=(math.sqrt((700.0 - hertz_potential(0.003, 7.89e8, 1.5)) / 175.0), 0, 0)), geometry(0.003),
         PENETRATION, "the penetration reached 3 mm"),
        (0.1, kinematics(v=(math.nan, 0, 0)), geometry(), NON_FINITE, "no longer finite"),
        (0.1, kinematics(), geometry(math.nan), NON_FINITE, "no longer finite"),
    ],
    ids=["energy", "penetration", "nan-velocity", "nan-penetration"],
)
def test_system_detects_each_breach_and_stops_the_simulator(v0, chaser, g, code, words):
    system, context = make_watchdog()
    fix(system, context, kinematics(v=(v0, 0, 0)), kinematics(v=(0, 0, 0)), geometry())
    simulator = initialize(system, context)
    fix(system, context, chaser, kinematics(v=(0, 0, 0)), g)
    assert system.status(context)[WATCHDOG_STATUS["breach"]] == code
    assert words in system.reason(context)
    # The per-step check (the hot path) stops the Simulator at the first step.
    status = simulator.AdvanceTo(1.0)
    assert status.reason() == SimulatorStatus.ReturnReason.kReachedTerminationCondition
    assert status.system() is system


def test_the_hot_path_and_the_status_agree_near_the_limits():
    system, context = make_watchdog()
    fix(system, context, kinematics(), kinematics(v=(0, 0, 0)), geometry())
    initialize(system, context)
    e0 = system.status(context)[WATCHDOG_STATUS["initial_energy"]]
    for v in np.linspace(0.1, 0.1001, 41):
        for delta in (-0.01, 0.0, 0.00249, 0.0025, 0.00251):
            fix(system, context, kinematics(v=(v, 0, 0)), kinematics(v=(0, 0, 0)), geometry(delta))
            status_ok = system.status(context)[WATCHDOG_STATUS["breach"]] == OK
            check_ok = system._check(context).severity() == EventStatus.DidNothing().severity()
            assert status_ok == check_ok, (v, delta, e0)


# ---------------------------------------------------------------------------
# In the numerical diagram.


@pytest.mark.parametrize("name", ["Defaults", "ThesisWorstCase", "HeadOn", "OffNominal"])
@pytest.mark.parametrize("damping", ["thesis", "hunt_crossley", "lankarani_nikravesh", "flores", "none"])
def test_converged_runs_never_trip_the_watchdog(name, damping):
    overrides = [("contact.damping", damping), ("duration", 3.0)]
    if damping == "none":
        overrides.append(("contact.friction", "none"))
    run = simulate(load_scenario(name=name, overrides=overrides), name)
    assert run.status in ("docked", "escaped", "timeout"), run.message
    E = passive_energy(run)
    assert np.max(E - E[0]) <= 1e-12 * E[0]  # Round-off at most (README: never above E0).


def test_a_breach_ends_the_run_diverged_with_its_reason_and_keeps_the_data(tmp_path, capsys):
    """semi_explicit_euler at 1e-4 s without damping: the fixed steps let the impacts
    inject energy; the watchdog stops the run at the fourth, and the run folder says why."""
    out = tmp_path / "run"
    code = main(["numerical", "--out", str(out), "--no-progress", "--no-preview", "--set",
                 "contact.damping=none", "contact.friction=none", "simulator_config.integration_scheme=semi_explicit_euler",
                 "simulator_config.max_step_size=1e-4"])
    err = capsys.readouterr().err
    assert code == 1, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "diverged"
    assert summary["reason"].startswith("physics watchdog: the total energy rose from 1.75 J")
    series = np.load(out / "timeseries.npz")
    assert series["t"][-1] == pytest.approx(summary["sim_time_s"]) and 2.0 < summary["sim_time_s"] < 2.1  # At the fourth impact.
    assert np.all(np.isfinite(series["chaser_velocity_W"]))
    assert (out / "report.html").is_file()  # A diverged run is reported like any other.


def test_the_integration_alone_stops_where_the_run_does(tmp_path):
    """`DockingSim.advance` (what `docksim bench` times) arms the watchdog as `run` does:
    a head-on approach at 92.7 km/s (a scenario-file typo) ends diverged after the same
    steps, not in an error-controlled integration that shrinks its steps for ever."""
    scenario = load_scenario(name="HeadOn", overrides=[("duration", 0.02), ("initial.closing_speed", 92672.0)])
    sim = DockingSim(scenario)
    sim.reset(scenario)
    status, message, _ = sim.advance()
    steps = sim.simulator.get_integrator().get_num_steps_taken()
    assert status == "diverged" and message.startswith("physics watchdog: the penetration reached"), message
    sim.reset(scenario)
    run = sim.run()
    assert (run.status, run.message, run.steps) == (status, message, steps)
    assert main(["bench", "--diagram", "numerical", "--repeat", "1", "--out", str(tmp_path / "bench.json"), "--scenario", "HeadOn",
                 "--set", "duration=0.02", "initial.closing_speed=92672"]) == 0  # fmt: skip
    assert json.loads((tmp_path / "bench.json").read_text())["numerical"]["status"] == "diverged"


def test_a_watchdog_limit_is_a_parameter_of_the_context():
    """One DockingSim: a tighter penetration limit in the second scenario trips, with no
    rebuild; the limit came from the Context."""
    base = load_scenario(name="ThesisWorstCase")
    tight = load_scenario(name="ThesisWorstCase", overrides=[("watchdog.max_penetration_fraction", 0.004)])
    sim = DockingSim(base)
    sim.reset(base)
    assert sim.run().status == "docked"
    sim.reset(tight)
    run = sim.run()
    assert run.status == "diverged" and "the penetration reached 0.1" in run.message, run.message
    sim.reset(base)
    assert sim.run().status == "docked"


FIXED = ("explicit_euler", "runge_kutta2", "semi_explicit_euler")


@pytest.mark.parametrize(
    "overrides",
    [
        {"simulator_config.integration_scheme": scheme} for scheme in FIXED
    ]
    + [
        {"simulator_config.use_error_control": False},
        {"simulator_config.integration_scheme": "runge_kutta3", "simulator_config.use_error_control": False, "simulator_config.max_step_size": 1e-3},
        {"simulator_config.accuracy": 2.0},
        {"simulator_config.accuracy": 0.05},
        {"simulator_config.integration_scheme": "runge_kutta2", "simulator_config.max_step_size": 5e-4},
    ],
    ids=lambda o: ",".join(f"{k.split('.')[-1]}={v}" for k, v in o.items()),
)
def test_fixed_steps_too_long_and_loose_accuracies_are_refused(overrides):
    with pytest.raises(ScenarioError) as e:
        load_scenario(name="ThesisWorstCase", overrides=list(overrides.items()))
    assert str(e.value).startswith(("simulator_config.max_step_size:", "simulator_config.accuracy:", "simulator_config.integration_scheme:"))


UNDAMPED = [("contact.damping", "none"), ("contact.friction", "none")]


@pytest.mark.parametrize(
    "overrides, expected",
    [
        ([("simulator_config.integration_scheme", "semi_explicit_euler"), ("simulator_config.max_step_size", 1e-4), *UNDAMPED], "diverged"),
        ([("simulator_config.integration_scheme", "runge_kutta2"), ("simulator_config.max_step_size", 1e-4)], "docked"),
        ([("simulator_config.use_error_control", False), ("simulator_config.max_step_size", 1.2e-4), ("duration", 1.6), *UNDAMPED], None),
        ([("simulator_config.accuracy", 3e-4)], None),
        ([("simulator_config.accuracy", 3e-4), *UNDAMPED], None),
    ],
    ids=["semi-euler-undamped", "rk2-1e-4", "rk3-fixed-undamped", "acc-3e-4", "acc-3e-4-undamped"],
)
def test_allowed_fixed_steps_and_loose_accuracies_end_diverged_or_without_energy_growth(overrides, expected):
    """Within the bounds the watchdog decides: a run ends diverged, or its energy never
    rose beyond the tolerance.  The README's examples end as it says."""
    scenario = load_scenario(name="ThesisWorstCase", overrides=overrides)
    run = simulate(scenario, "ThesisWorstCase")
    E = passive_energy(run)
    if run.status == "diverged":
        assert run.message.startswith("physics watchdog: the total energy rose"), run.message
    else:
        assert run.status in ("docked", "escaped", "timeout")
        assert np.max(E - E[0]) <= LIMITS.energy_tolerance * E[0] + LIMITS.energy_floor
    if expected is not None:
        assert run.status == expected, run.message
    if expected == "docked":  # runge_kutta2 at 1e-4 s: the default run's numbers.
        default = simulate(load_scenario(name="ThesisWorstCase"))
        from docksim_drake.run.numerical_run import summarize

        a, b = summarize(run), summarize(default)
        assert a["docking_time_s"] == pytest.approx(b["docking_time_s"], rel=1e-3)
        assert a["peak_force_N"]["chaser"]["shear"] == pytest.approx(b["peak_force_N"]["chaser"]["shear"], rel=5e-3)
