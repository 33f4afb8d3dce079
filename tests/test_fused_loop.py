"""The fused rig loop against the modular HIL diagram, its reference (docs/architecture.md,
"The fused rig loop"): the same scenario through both (`rig.loop`) gives the same
outcome, status, interlock trip, events and peaks, and the same trajectories at every
log sample (plant state, contact, wrenches, legs: 1e-12 relative).

The presets run shortened past their first impact (--runslow: in full); the rig
structures no preset has (sensor faults through the SensorLink, the passivity
compensation, a sensor without filter or hold, an impact-speed law) run on a short
approach that touches the cone at 0.12 s.
"""

import math
from pathlib import Path

import numpy as np
import pytest

from docksim_drake.run.hil_results import summarize_hil
from docksim_drake.run.hil_run import HilSim
from docksim_drake.model.hil_scenario import HilScenario, load_hil_scenario
from docksim_drake.model.scenario import load_scenario, parse_set

QUICK_RIG = (Path(__file__).parent / "data" / "quick_rig.yaml").read_text()  # Quick, *quick and *quick_rig.

# Past the first impact (the thesis approach touches at 1.09 s).
PRESETS = {
    "IdealThesis": ("duration=1.25",),
    "DefaultThesis": ("duration=1.25",),  # Noise on: the seed's noise in both loops.
    "CompensatedThesis": ("duration=1.2",),  # prediction.
    "DefaultOffNominal": ("duration=0.6",),
    "IdealOffNominal": ("duration=0.6",),
    "DefaultHeadOn": (),  # Trips the force interlock.
}

# The quick first contact on the DefaultThesis rig (tests/data/quick_rig.yaml), and the
# structures no preset has.
SCENARIOS = QUICK_RIG + """
QuickPassivity:
  <<: *quick
  rig: {<<: *quick_rig, compensation: passivity}
QuickFaults:  # Every sensor fault, none of them tripping (the watchdogs off), and a stuck leg.
  <<: *quick
  rig:
    <<: *quick_rig
    interlocks: {stale_sensor: false, unexpected_force: false}
    faults:
      - !SensorDropout {start_s: 0.02, end_s: 0.03}
      - !LatencySpike {start_s: 0.125, end_s: 0.13, samples: 20}
      - !BiasStep {start_s: 0.12, end_s: 0.14, bias: [0, 0, 0, 30, 0, 0]}
      - !LegStuck {leg: 2, start_s: 0.125, end_s: 0.127}
QuickNan:  # A NaN sample trips the non-finite interlock.
  <<: *quick
  rig: {<<: *quick_rig, faults: [!NanSample {time_s: 0.02}]}
QuickUnfiltered:  # Noise fed straight to a 9 kHz hold, no gate, no latency.
  <<: *quick
  contact: {damping: hunt_crossley}
  rig:
    <<: *quick_rig
    sensor: {ideal: false, noise_std: [0.1, 0.1, 0.1, 1.0, 1.0, 1.0], sample_rate_hz: 9000.0, bias: [0.2, 0.2, 0.2, 2.0, 2.0, 2.0]}
    contact_gate_N: 0.0
    latency: {command_samples: 0, measurement_samples: 0}
QuickRaw:  # Noise straight into the reading (no filter, no hold) and on to the simulation.
  <<: *quick
  rig:
    <<: *quick_rig
    sensor: {ideal: false, noise_std: [0.1, 0.1, 0.1, 1.0, 1.0, 1.0], resolution: [0.05, 0.05, 0.05, 0.5, 0.5, 0.5]}
    contact_gate_N: 0.0
    latency: {command_samples: 1, measurement_samples: 0}
QuickMount:  # The drogue on its compliant mount (docs/physics.md §10.4, "On the rig").
  <<: *quick
  drogue: {mount: {}}
  rig: {<<: *quick_rig, interlocks: {unexpected_force: false}}
QuickQuasiStatic:  # The quasi-static flexible probe: the tube in series with the hardware contact.
  <<: *quick
  probe: {flexible: {model: quasi_static}}
QuickShaft:  # The shaft strikes the lip (docs/physics.md §10.2) through the noisy 7 kHz sensor, a restitution law; the
  # tip, docked and wedged by the shaft behind two samples of latency, trips the force limit at 0.534 s.
  <<: *quick
  duration: 0.6
  probe: {shaft: {radius: 0.020}}
  contact: {damping: hunt_crossley}
  initial: !Approach {axial_gap: -0.06, lateral_offset: [0.060, 0.0], misalignment_deg: [0.0, 0.0, -30.0], closing_speed: 0.3}
  stop_on_docking: false
  rig:
    <<: *quick_rig
    hexapod: {ideal: true}
    sensor: {ideal: false, bias: [0.2, 0.2, 0.2, 2.0, 2.0, 2.0], noise_std: [0.1, 0.1, 0.1, 1.0, 1.0, 1.0], cutoff_hz: 1000.0, sample_rate_hz: 7000.0}
    interlocks: {unexpected_force: false, contact_force_limit: 100000.0}
QuickCapture:  # The latches close behind the ring (docs/physics.md §10.3) and end the run.
  <<: *quick
  duration: 0.2
  capture: {}
  initial: !Approach {axial_gap: -0.19, lateral_offset: [0.0, 0.0], closing_speed: 0.1}
  rig: {<<: *quick_rig, interlocks: {unexpected_force: false}}
QuickQuasiStaticMountCapture:  # The quasi-static probe's latches closing in the drogue on its mount.
  <<: *quick
  duration: 0.2
  capture: {}
  probe: {flexible: {model: quasi_static}}
  drogue: {mount: {}}
  initial: !Approach {axial_gap: -0.19, lateral_offset: [0.0, 0.0], closing_speed: 0.1}
  rig: {<<: *quick_rig, interlocks: {unexpected_force: false}}
QuickSlowSensor:  # A 4 kHz hold behind 2 and 3 samples of latency, a restitution law.
  <<: *quick
  contact: {damping: hunt_crossley}
  rig:
    <<: *quick_rig
    sensor: {ideal: false, cutoff_hz: 800.0, sample_rate_hz: 4000.0, noise_std: [0.1, 0.1, 0.1, 1.0, 1.0, 1.0]}
    latency: {command_samples: 2, measurement_samples: 3}
"""

RELATIVE = 1e-12


@pytest.fixture(scope="module")
def scenario_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("fused_loop") / "loops.yaml"
    path.write_text(SCENARIOS)
    return path


def both_loops(load):
    """(modular HilRun, fused HilRun, their summaries) of the scenario `load(loop)`."""
    out = []
    for loop in ("modular", "fused"):
        scenario = load(loop)
        assert scenario.rig.loop == loop
        sim = HilSim(scenario)
        sim.reset(scenario)
        hil = sim.run()
        out += [hil, summarize_hil(hil)]
    return out


def assert_same_run(modular, fused, modular_summary, fused_summary):
    assert fused.status == modular.status
    assert fused.run.message == modular.run.message
    assert fused.interlock == modular.interlock
    np.testing.assert_array_equal(fused.run.t_step, modular.run.t_step)
    assert sorted(fused.rig) == sorted(modular.rig)
    for name in sorted(modular.rig):
        assert_same_samples(fused.rig[name], modular.rig[name], name)
    for name in ("x_step", "geometry_step", "force_step", "shaft_geometry_step", "shaft_force_step", "latch_step"):
        if getattr(modular.run, name) is None:
            assert getattr(fused.run, name) is None, name
            continue
        assert_same_samples(getattr(fused.run, name), getattr(modular.run, name), name)
    for key in ("docking_time_s", "first_contact_time_s", "max_penetration_m", "docked"):
        assert_close(fused_summary[key], modular_summary[key], key)
    assert_close(fused_summary["peak_force_N"], modular_summary["peak_force_N"], "peak_force_N")
    assert_close(fused_summary["hil"]["interlock"], modular_summary["hil"]["interlock"], "hil.interlock")
    assert_close(fused_summary["hil"]["measured_peak_force_N"], modular_summary["hil"]["measured_peak_force_N"], "hil.measured_peak_force_N")
    assert_close(fused_summary["hil"]["restitution"], modular_summary["hil"]["restitution"], "hil.restitution")
    for key in ("shaft_contacts", "capture"):
        assert (key in fused_summary) == (key in modular_summary), key
        if key in modular_summary:
            assert_close(fused_summary[key], modular_summary[key], key)


def assert_same_samples(b, a, name):
    """b equals a to RELATIVE at every sample, relative to the sample's own value (or,
    where a channel passes through zero, to a millionth of its largest over the run);
    NaN where a has NaN."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, name
    if not a.size:
        return
    scale = np.nanmax(np.abs(a.reshape(len(a), -1)), axis=0, initial=0.0).reshape(a.shape[1:])
    np.testing.assert_array_equal(np.isnan(b), np.isnan(a), err_msg=name)
    both = ~np.isnan(a)
    excess = np.abs(b - a) - RELATIVE * np.maximum(np.abs(a), 1e-6 * scale)
    assert not np.any(excess[both] > 0.0), f"{name}: differs by more than {RELATIVE:g} relative"


def assert_close(a, b, where):
    if isinstance(b, dict):
        assert isinstance(a, dict) and sorted(a) == sorted(b), where
        for key in b:
            assert_close(a[key], b[key], f"{where}.{key}")
    elif isinstance(b, (list, tuple)):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            assert_close(x, y, f"{where}[{i}]")
    elif isinstance(b, float) and not isinstance(b, bool):
        assert isinstance(a, float) and (a == b or math.isclose(a, b, rel_tol=RELATIVE) or (math.isnan(a) and math.isnan(b))), (where, a, b)
    else:
        assert a == b, (where, a, b)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(PRESETS))
def test_a_preset_runs_the_same_through_both_loops(name, runslow):
    overrides = () if runslow else PRESETS[name]
    runs = both_loops(lambda loop: load_hil_scenario(None, name, [parse_set(o) for o in (*overrides, f"rig.loop={loop}")]))
    assert_same_run(*runs[0::2], *runs[1::2])


@pytest.mark.parametrize("name", ["QuickPassivity", "QuickFaults", "QuickNan", "QuickUnfiltered", "QuickRaw", "QuickSlowSensor", "QuickMount", "QuickQuasiStatic", "QuickShaft", "QuickCapture",
                                  "QuickQuasiStaticMountCapture"])
def test_every_rig_structure_runs_the_same_through_both_loops(name, scenario_file):
    runs = both_loops(lambda loop: load_scenario(scenario_file, name, [parse_set(f"rig.loop={loop}")], schema=HilScenario))
    assert_same_run(*runs[0::2], *runs[1::2])


# How a run ends: the modular diagram's checks stop the simulation at the step; the fused
# loop latches the step and coasts to the end of its chunk of loop steps.
ENDINGS = {
    "docked": ("IdealHeadOn", ("stop_on_docking=true",)),
    "escaped": ("IdealHeadOn", ("duration=0.8", "escape_distance=0.001", "initial.closing_speed=0.3",
                                "rig.interlocks.contact_force_limit=100000")),  # fmt: skip
    "interlock": ("IdealHeadOn", ("duration=0.4", "initial.closing_speed=0.5")),
    "captured": ("IdealHeadOn", ("capture={}", "stop_on_docking=true", "rig.interlocks.unexpected_force=false")),
}


@pytest.mark.parametrize("ending", sorted(ENDINGS))
def test_a_run_ends_on_the_step_the_modular_checks_end_it_on_and_the_stopped_rig_pushes_nothing(ending):
    name, sets = ENDINGS[ending]
    runs, sims = [], []
    for loop in ("modular", "fused"):
        scenario = load_hil_scenario(None, name, [parse_set(s) for s in (*sets, f"rig.loop={loop}")])
        sim = HilSim(scenario)
        sim.reset(scenario)
        runs.append(sim.run())
        sims.append(sim)
    modular, fused = runs
    assert modular.status == ending
    assert_same_run(modular, fused, summarize_hil(modular), summarize_hil(fused))
    sim = sims[1]
    end = fused.run.t_step[-1]
    assert sim.end_time() == end == sims[0].context.get_time()
    # The fused simulation went on past the end, to its chunk's end, on a stopped rig: no
    # force on the spacecraft, which coast at their last velocities.
    assert sim.context.get_time() > end or math.isclose(end % (100 * sim.built.period), 0.0, abs_tol=1e-12)
    np.testing.assert_array_equal(sim.diagram.GetOutputPort("generalized_force").Eval(sim.context), 0.0)


def test_a_non_finite_state_latches_the_stop_as_a_divergence_and_the_stopped_rig_holds():
    """The stop latch's own order at one step, on the kernel: a non-finite contact (the
    DockingMonitor's divergence) before any other reason, then the rig held."""
    from docksim_drake.systems.rig_loop import STOP, STOP_KINDS, rig_loop_step

    scenario = load_hil_scenario(None, "IdealHeadOn")
    sim = HilSim(scenario)
    sim.reset(scenario)
    loop = sim.built.rig_loop
    context = loop.GetMyContextFromRoot(sim.context)
    L = loop.layout
    previous = np.array(loop.get_loop_state_input_port().Eval(context))
    p = loop.GetParams(context)
    out = np.zeros(L.output.size)
    rig_loop_step(out, previous, 0.0, p, L.meta(), loop._joints, np.zeros(L.output.size))
    stop = out[L.output["state"]][L.state["stop"]]
    assert STOP_KINDS[int(stop[0])] == "running"
    x = slice(L.output["state"].start + L.state["plant"].start, L.output["state"].start + L.state["plant"].stop)  # The spacecraft's.
    start = previous[x].copy()
    previous[x.start + 4] = math.nan  # A position: the contact is non-finite (a non-finite quaternion stops the kernel itself: ZeroDivisionError).
    rig_loop_step(out, previous, 0.5, p, L.meta(), loop._joints, np.zeros(L.output.size))
    stop = dict(zip(STOP, out[L.output["state"]][L.state["stop"]]))
    assert STOP_KINDS[int(stop["kind"])] == "diverged" and stop["time"] == 0.5
    held = out.copy()
    held[x] = start  # The spacecraft finite again: the stopped rig still holds, and the spacecraft coast.
    rig_loop_step(out, held, 0.6, p, L.meta(), loop._joints, np.zeros(L.output.size))
    state = L.output["state"]
    rig = np.r_[state.start : x.start, x.stop : state.stop]
    np.testing.assert_array_equal(out[rig], held[rig])
    np.testing.assert_array_equal(out[L.output["generalized_force"]], 0.0)
    assert not np.array_equal(out[x], start)


def test_a_paced_run_counts_the_lateness_of_its_own_steps_not_the_stopped_rigs():
    name, sets = ENDINGS["interlock"]  # Stops at 0.0211 s, in the middle of a chunk of loop steps.
    scenario = load_hil_scenario(None, name, [parse_set(s) for s in sets])
    sim = HilSim(scenario)
    sim.reset(scenario)
    hil = sim.run(realtime_rate=1.0)
    assert hil.status == "interlock" and sim.context.get_time() > hil.run.t_step[-1]
    assert hil.timing["steps"] == len(hil.run.t_step) - 1 == len(hil.lateness)
    # Its wall time is its own steps', to the last one's end (the stopped rig's paced
    # steps after it are not the run's): the deadlines' k periods plus the last lateness.
    assert hil.run.wall_time_s == pytest.approx(hil.timing["steps"] * sim.built.period + hil.lateness[-1], rel=1e-9)


def test_in_a_chunked_run_a_hook_runs_between_chunks_unless_it_needs_every_step():
    scenario = load_hil_scenario(None, "IdealThesis", [parse_set("duration=0.05")])
    sim = HilSim(scenario)
    sim.reset(scenario)
    chunked, stepped = [], []

    class EveryStep:
        every_step = True

        def __call__(self, root_context):
            stepped.append(root_context.get_time())

    sim.run([lambda c: chunked.append(c.get_time()), EveryStep()])
    assert np.allclose(chunked, np.arange(1, 6) * 100 * sim.built.period, rtol=0, atol=1e-12)
    assert len(stepped) == 501 and stepped[0] == 0.0 and math.isclose(stepped[-1], 0.05, abs_tol=1e-12)  # Initialize, then every step.


def test_the_default_loop_is_the_fused_one_and_a_reset_repeats_a_run():
    scenario = load_hil_scenario(None, "DefaultThesis", [parse_set("duration=0.05")])
    assert scenario.rig.loop == "fused"
    sim = HilSim(scenario)
    assert sim.fused and sim.diagram.get_name() == "hil_rig_fused"
    sim.reset(scenario)
    first = sim.run()
    sim.reset(scenario)
    second = sim.run()
    for name in first.rig:
        np.testing.assert_array_equal(second.rig[name], first.rig[name], err_msg=name)


def test_the_loop_is_structure_and_an_unknown_one_is_refused():
    from docksim_drake.core.typed_yaml import ScenarioError
    from docksim_drake.model.hil_diagram import hil_structure

    fused = load_hil_scenario(None, "IdealThesis")
    modular = load_hil_scenario(None, "IdealThesis", [parse_set("rig.loop=modular")])
    assert hil_structure(fused) != hil_structure(modular)
    with pytest.raises(ScenarioError, match="rig.loop"):
        load_hil_scenario(None, "IdealThesis", [parse_set("rig.loop=compiled")])


def test_the_hil_bench_times_both_loops_and_both_plants(scenario_file):
    """`docksim bench --diagram hil`: both loops side by side, the modular one per stage
    (the spacecraft's step among them), and the spacecraft's own step: the free-body
    step, and Drake's plant on TAMSI and SAP (no timing asserted)."""
    from docksim_drake.cli.bench import bench_hil, bench_table

    out = bench_hil(scenario_file, ["Quick"], repeat=1)["Quick"]
    assert sorted(out["loops"]) == ["fused", "modular"] and out["loop"] == "fused"
    for loop, h in out["loops"].items():
        assert h["loop"] == loop and h["status"] == out["loops"]["modular"]["status"] and h["loop_steps"] > 0
    assert out["loops"]["fused"]["simulator_steps"] == out["loops"]["fused"]["loop_steps"]  # One stop per loop step.
    assert {r["system"] for r in out["loops"]["modular"]["systems"]} >= {"stewart_platform", "rig_interlock", "spacecraft"}
    assert {r["system"] for r in out["loops"]["fused"]["systems"]} >= {"rig_loop"}
    assert all(out["plant_step_us"][k] > 0.0 for k in ("free_bodies", "tamsi", "sap"))
    table = bench_table({"machine": {"python": "", "drake": "", "numba": "", "cpus": 2, "load_average": None}, "repeat": 1, "hil": {"Quick": out}})
    assert "hil Quick (fused)" in table and "hil Quick (modular)" in table and "on SAP" in table
