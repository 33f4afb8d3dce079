"""`docksim bench`: how fast the diagrams run, measured the same way every time (README,
"Performance").

Three benchmarks, each figure the median of `repeat` runs in one process:

- **numerical**: a numerical scenario (default the thesis worst case) through the
  build-once runner: simulated time over wall and CPU time of the integration alone
  (`DockingSim.advance`, the physics watchdog armed as in a run: what `summary.json`'s
  `realtime_factor` measures), steps,
  derivative evaluations, the post-processing that `DockingSim.run` adds, and the time
  per call of each Python system and of the plant's time derivatives;
- **hil**: the HIL presets (default IdealThesis and DefaultThesis) unpaced through
  `HilSim`, through both loops (`rig.loop`: the fused rig loop and the modular diagram,
  docs/architecture.md "The fused rig loop") in one process: CPU and wall time per
  10 kHz loop step, the real-time factor, the post-processing of `HilSim.run`, the same
  per-system breakdown (per stage for the modular diagram; the spacecraft's step is
  the SpacecraftPair's there, inside the RigLoop's call in the fused loop), and the
  spacecraft's own step: the free-body step both loops take (physics/free_bodies.py)
  beside Drake's discrete MultibodyPlant of the same bodies on TAMSI and on SAP;
- **sweep**: cases per minute of a Monte Carlo sweep with 1 and 2 worker processes and
  the speed-up, when `docksim sweep` is installed.

Where the time goes is measured in a separate, instrumented copy of each diagram:
every Python callback (output calculations, discrete updates, publishes) is wrapped, at
construction, in a timer that counts its calls and its own time, nested callbacks'
time excluded (a callback that evaluates an input may run the upstream system's
callback).  The plant's C++ derivative (or discrete step) is timed on its own Context.
What remains of the integration's time is Drake's own work: the integrator or the
event loop, the cache, the loggers, the C++ primitives and the C++ → Python calls.
The instrumented runs give the per-call figures only; the totals come from the plain
runs.  Per-call figures and the framework's rest are CPU time (the thread's clock), so
that other jobs on a busy machine do not count; the wall-clock totals beside the CPU
ones show how busy it was (`machine.load_average`).
"""

from __future__ import annotations

import contextlib
import math
import os
import platform
import statistics
import sys
import time
from typing import Callable, Iterable, Optional, Sequence

import numpy as np
from pydrake.systems.framework import LeafSystem

from docksim_drake.model.scenario import DEFAULT_SCENARIO_FILE, DEFAULT_SCENARIO_NAME, load_scenario

DIAGRAMS = ("numerical", "hil", "sweep")
HIL_PRESETS = ("IdealThesis", "DefaultThesis")
SWEEP_SAMPLES = 48  # Monte Carlo cases per sweep run (≈ 10 s with one worker on the thesis model).
SWEEP_WORKERS = (1, 2)

Log = Callable[[str], None]


# ---------------------------------------------------------------------------
# Callback timing.

# LeafSystem's declarations that take a callback, and where the callback is: (position
# among the arguments after `self`, keyword name).
_DECLARATIONS = {
    "DeclareVectorOutputPort": (2, "calc"),
    "DeclareAbstractOutputPort": (2, "calc"),
    "DeclarePeriodicDiscreteUpdateEvent": (2, "update"),
    "DeclarePerStepDiscreteUpdateEvent": (0, "update"),
    "DeclareInitializationDiscreteUpdateEvent": (0, "update"),
    "DeclarePeriodicPublishEvent": (2, "publish"),
    "DeclarePerStepPublishEvent": (0, "publish"),
    "DeclareForcedPublishEvent": (0, "publish"),
    "DeclareInitializationPublishEvent": (0, "publish"),
    "DeclarePeriodicUnrestrictedUpdateEvent": (2, "update"),
    "DeclarePerStepUnrestrictedUpdateEvent": (0, "update"),
}


class CallbackTimer:
    """Counts the calls and the own time of every Python callback of the LeafSystems
    constructed inside ``with timer.wrapping():``.

    ``stats()`` maps (system, callback) to (calls, seconds), the system by its path
    name in the diagram (`GetSystemPathname`) once the diagram is built, and the
    callback by its function's name (`_calc_geometry`, `_servo_update`, ...)."""

    def __init__(self):
        self._counts: dict = {}  # key -> [calls, own ns]
        self._systems: dict = {}  # key -> system
        self._stack: list = []  # Per running callback: ns spent in callbacks it triggered.
        # The thread's CPU clock, so that other processes on a busy machine do not count;
        # a reading costs ≈ 0.3 µs, which each call's own time has taken off.
        self._clock = time.thread_time_ns
        pairs = []
        for _ in range(2001):
            start = self._clock()
            pairs.append(self._clock() - start)
        self._overhead = statistics.median(pairs)

    @contextlib.contextmanager
    def wrapping(self):
        saved = {name: getattr(LeafSystem, name) for name in _DECLARATIONS if hasattr(LeafSystem, name)}
        try:
            for name, original in saved.items():
                setattr(LeafSystem, name, self._declaration(original, *_DECLARATIONS[name]))
            yield self
        finally:
            for name, original in saved.items():
                setattr(LeafSystem, name, original)

    def _declaration(self, original, position: int, keyword: str):
        timer = self

        def declare(system, *args, **kwargs):
            if keyword in kwargs:
                kwargs[keyword] = timer._wrap(system, kwargs[keyword])
            elif len(args) > position and callable(args[position]):
                args = args[:position] + (timer._wrap(system, args[position]),) + args[position + 1 :]
            return original(system, *args, **kwargs)

        return declare

    def _wrap(self, system, callback):
        key = (id(system), getattr(callback, "__name__", repr(callback)))
        self._systems[key] = system
        record = self._counts.setdefault(key, [0, 0])
        stack = self._stack
        clock = self._clock
        overhead = self._overhead

        def timed(*args):
            stack.append(0)
            start = clock()
            try:
                return callback(*args)
            finally:
                elapsed = clock() - start - overhead
                nested = stack.pop()
                record[0] += 1
                record[1] += max(elapsed - nested, 0)
                if stack:
                    stack[-1] += elapsed + overhead

        timed.__name__ = key[1]
        return timed

    def reset(self) -> None:
        for record in self._counts.values():
            record[0] = record[1] = 0

    def stats(self) -> dict:
        out = {}
        for key, (calls, ns) in self._counts.items():
            system = self._systems[key]
            try:
                name = system.GetSystemPathname()
            except RuntimeError:
                name = system.get_name()
            out[(name, key[1])] = (calls, ns * 1e-9)
        return out


def _short(pathname: str, root: str) -> str:
    """A system's path name without the diagram's own name in front."""
    prefix = "::" + root + "::"
    return pathname[len(prefix) :] if pathname.startswith(prefix) else pathname.lstrip(":")


def _instrumented_rows(sim_class, scenario, name: str, repeat: int) -> list[dict]:
    """Where the time goes: `_median_stats` of `repeat` runs of `scenario` through a copy
    of the diagram (`sim_class`, DockingSim or HilSim, built with every Python callback
    instrumented by a CallbackTimer), each reset and advanced as the timed runs are."""
    timer = CallbackTimer()
    with timer.wrapping():
        probe = sim_class(scenario)
    per_run = []
    for _ in range(repeat):
        _stop_if_interrupted()
        probe.reset(scenario, name)
        timer.reset()
        probe.advance()
        per_run.append(timer.stats())
    return _median_stats(per_run, probe.diagram.get_name())


def _median_stats(per_run: Sequence[dict], root: str) -> list[dict]:
    """Rows (system, callback, calls per run, µs per call, ms per run) from the per-run
    stats of several instrumented runs: medians over the runs."""
    rows = []
    for key in sorted(set().union(*per_run), key=lambda k: k):
        calls = [run.get(key, (0, 0.0))[0] for run in per_run]
        seconds = [run.get(key, (0, 0.0))[1] for run in per_run]
        n = statistics.median(calls)
        if n == 0:
            continue
        per_call = statistics.median(s / c for s, c in zip(seconds, calls) if c)
        rows.append(
            {
                "system": _short(key[0], root),
                "callback": key[1],
                "calls_per_run": int(round(n)),
                "us_per_call": per_call * 1e6,
                "ms_per_run": statistics.median(seconds) * 1e3,
            }
        )
    rows.sort(key=lambda r: -r["ms_per_run"])
    return rows


def _spread(values: Sequence[float]) -> dict:
    return {"median": statistics.median(values), "min": min(values), "max": max(values)}


def _timed(function) -> tuple[object, float, float]:
    """(result, CPU seconds, wall seconds) of function()."""
    cpu, wall = time.process_time(), time.perf_counter()
    result = function()
    return result, time.process_time() - cpu, time.perf_counter() - wall


def _per_call(function, calls: int = 2000, rounds: int = 5) -> float:
    """Median over `rounds` of the mean CPU time of `function()` over `calls` calls [s]."""
    results = []
    for _ in range(rounds):
        start = time.thread_time()
        for _ in range(calls):
            function()
        results.append((time.thread_time() - start) / calls)
    return statistics.median(results)


def _breakdown(rows: list[dict], plant_row: Optional[dict], total_s: float) -> list[dict]:
    """The per-system rows, the plant's (if timed apart), and what remains of `total_s`
    (Drake's own work)."""
    rows = rows + ([] if plant_row is None else [plant_row])
    rest = total_s * 1e3 - sum(r["ms_per_run"] for r in rows)
    return rows + [{"system": "(Drake framework)", "callback": "integrator/events, cache, loggers, C++ primitives, C++→Python calls",
                    "calls_per_run": None, "us_per_call": None, "ms_per_run": rest}]  # fmt: skip


# ---------------------------------------------------------------------------
# The numerical diagram.


def _plant_derivative_time(sim) -> float:
    """Seconds per evaluation of the plant's time derivatives (C++, kinematics included),
    on a Context of its own with the applied forces fixed."""
    plant = sim.plant
    context = plant.CreateDefaultContext()
    context.SetTimeStateAndParametersFrom(plant.GetMyContextFromRoot(sim.context))
    plant.get_applied_generalized_force_input_port().FixValue(context, np.zeros(plant.num_velocities()))
    x = context.get_continuous_state_vector().CopyToVector()

    def set_state():
        # Each get_mutable_* call marks what depends on the state out of date.
        context.get_mutable_continuous_state_vector().SetFromVector(x)

    def evaluate():
        set_state()  # So the kinematics are computed again.
        plant.EvalTimeDerivatives(context)

    return max(_per_call(evaluate) - _per_call(set_state), 0.0)


def _stop_if_interrupted() -> None:
    """Between two timed runs: a signal received meanwhile (signals.py) ends the bench."""
    from docksim_drake.core import signals
    if signals.received() is not None:
        raise KeyboardInterrupt


def bench_numerical(scenario, name: str, repeat: int, log: Log = lambda line: None) -> dict:
    """The numerical benchmark of `scenario` (module docstring)."""
    from docksim_drake.run.numerical_run import summarize
    from docksim_drake.run.runner import DockingSim

    sim = DockingSim(scenario)
    cpu, wall, post = [], [], []
    summary = run = None
    for i in range(repeat):
        _stop_if_interrupted()
        sim.reset(scenario, name)
        (status, _, _), c, w = _timed(sim.advance)  # With the physics watchdog, as in a run.
        cpu.append(c)
        wall.append(w)
        sim.reset(scenario, name)
        run, _, total = _timed(sim.run)
        post.append(max(total - run.wall_time_s, 0.0))
        summary = summarize(run)
        log(f"  numerical {name} {i + 1}/{repeat}: {summary['status']}, {summary['sim_time_s']:.3f} s in {w:.3f} s "
            f"(CPU {c:.3f} s), {summary['steps']} steps")  # fmt: skip
    integrator = sim.simulator.get_integrator()
    derivatives = integrator.get_num_derivative_evaluations()

    rows = _instrumented_rows(DockingSim, scenario, name, repeat)
    plant_s = _plant_derivative_time(sim)
    plant_row = {"system": "plant", "callback": "time derivatives (C++)", "calls_per_run": derivatives,
                 "us_per_call": plant_s * 1e6, "ms_per_run": plant_s * derivatives * 1e3}  # fmt: skip
    sim_time = summary["sim_time_s"]
    return {
        "scenario": name,
        "status": summary["status"],
        "sim_time_s": sim_time,
        "steps": summary["steps"],
        "derivative_evaluations": derivatives,
        "docking_time_s": summary["docking_time_s"],
        "peak_force_N": summary["peak_force_N"]["chaser"],
        "wall_time_s": _spread(wall),
        "cpu_time_s": _spread(cpu),
        "realtime_factor": {"wall": sim_time / statistics.median(wall), "cpu": sim_time / statistics.median(cpu)},
        "post_processing_s": statistics.median(post),
        "us_per_derivative_evaluation": statistics.median(cpu) / derivatives * 1e6,
        "systems": _breakdown(rows, plant_row, statistics.median(cpu)),
    }


# ---------------------------------------------------------------------------
# The HIL diagram.


def _plant_step_time(sim, steps: int = 2000, rounds: int = 5) -> float:
    """Seconds per discrete step of the HIL's spacecraft plant (C++) simulated alone, on
    a Context of its own with the applied forces fixed (its own Simulator's loop
    included)."""
    from pydrake.systems.analysis import Simulator

    plant = sim.plant
    context = plant.CreateDefaultContext()
    context.SetTimeStateAndParametersFrom(sim.plant_context())
    plant.get_applied_generalized_force_input_port().FixValue(context, np.zeros(plant.num_velocities()))
    simulator = Simulator(plant, context)
    simulator.Initialize()
    period = plant.time_step()
    results = []
    for _ in range(rounds):
        start = time.thread_time()
        simulator.AdvanceTo(context.get_time() + steps * period)
        results.append((time.thread_time() - start) / steps)
    return statistics.median(results)


HIL_LOOPS = ("fused", "modular")  # rig.loop: both, side by side (the first is the default).


def _free_body_step_time(sim, calls: int = 20000, rounds: int = 5) -> float:
    """Seconds per step of the HIL's spacecraft pair (physics/free_bodies.py, compiled,
    called from Python: the call's own overhead included) from the run's start."""
    from docksim_drake.physics.free_bodies import free_bodies_step_into
    from docksim_drake.model.hil_diagram import pair_properties
    from docksim_drake.systems.spacecraft_pair import pair_layout

    plant, context = sim.plant, sim.plant_context()
    x = np.array(plant.GetPositionsAndVelocities(context))
    out, tau = np.empty_like(x), np.zeros(plant.num_velocities())
    layout = np.array(pair_layout(sim.body_layout, plant.num_positions()), dtype=np.int64)
    properties, h = pair_properties(plant, context), plant.time_step()
    free_bodies_step_into(out, x, tau, layout, properties, h)  # Compiled before the clock.
    return _per_call(lambda: free_bodies_step_into(out, x, tau, layout, properties, h), calls, rounds)


def _sap_plant_step_time(scenario, steps: int = 2000, rounds: int = 5) -> float:
    """Seconds per discrete step of the HIL's spacecraft plant as it was before the lean
    plant: the same two free bodies on Drake's default discrete solver (SAP, which builds
    an empty contact problem every step), timed as `_plant_step_time`."""
    from pydrake.multibody.plant import DiscreteContactApproximation, MultibodyPlant
    from pydrake.systems.analysis import Simulator

    from docksim_drake.model.numerical_diagram import add_spacecraft_pair, set_spacecraft
    from docksim_drake.model.scenario import initial_state

    plant = MultibodyPlant(time_step=scenario.rig.period)
    add_spacecraft_pair(plant, scenario)
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
    plant.set_discrete_contact_approximation(DiscreteContactApproximation.kSap)
    plant.SetUseSampledOutputPorts(False)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    set_spacecraft(plant, context, scenario, initial_state(scenario), hardware_drogue=True)
    plant.get_applied_generalized_force_input_port().FixValue(context, np.zeros(plant.num_velocities()))
    simulator = Simulator(plant, context)
    simulator.Initialize()
    results = []
    for _ in range(rounds):
        start = time.thread_time()
        simulator.AdvanceTo(context.get_time() + steps * scenario.rig.period)
        results.append((time.thread_time() - start) / steps)
    return statistics.median(results)


def _bench_hil_loop(scenario, name: str, repeat: int, log: Log) -> tuple[dict, object]:
    """The HIL benchmark of one scenario through the loop its `rig.loop` names, and its
    HilSim."""
    from docksim_drake.run.hil_run import HilSim

    loop = scenario.rig.loop
    sim = HilSim(scenario)
    period = sim.built.period
    cpu, wall = [], []
    for i in range(repeat):
        _stop_if_interrupted()
        sim.reset(scenario, name)
        _, c, w = _timed(sim.advance)
        cpu.append(c)
        wall.append(w)
        log(f"  hil {name} ({loop}) {i + 1}/{repeat}: {sim.end_time():.4f} s simulated in {w:.2f} s (CPU {c:.2f} s)")
    # The run's own steps: a fused run's stopped steps after its stop latch are timed
    # (they are part of its CPU time) but not counted as simulated.
    sim_time = sim.end_time()
    loop_steps = int(round(sim_time / period))
    # Less the stopped rig's steps after a fused run's end (one simulator stop each).
    simulator_steps = sim.simulator.get_num_steps_taken() - int(round((sim.context.get_time() - sim_time) / period))
    sim.reset(scenario, name)
    hil, _, total = _timed(sim.run)  # Once more, for the outcome (the interlock) and the results.

    rows = _instrumented_rows(HilSim, scenario, name, repeat)  # The spacecraft's step among them (a Python system's, or the RigLoop's).
    median_cpu = statistics.median(cpu)
    return {
        "loop": loop,
        "status": hil.status,
        "message": hil.run.message,
        "sim_time_s": sim_time,
        "loop_steps": loop_steps,
        "simulator_steps": simulator_steps,
        "wall_time_s": _spread(wall),
        "cpu_time_s": _spread(cpu),
        "us_per_loop_step": {"wall": statistics.median(wall) / loop_steps * 1e6, "cpu": median_cpu / loop_steps * 1e6},
        "realtime_factor": {"wall": sim_time / statistics.median(wall), "cpu": sim_time / median_cpu},
        "post_processing_s": max(total - hil.run.wall_time_s, 0.0),  # HilSim.run after the loop (one run).
        "systems": [
            dict(row, us_per_loop_step=row["ms_per_run"] * 1e3 / loop_steps)
            for row in _breakdown(rows, None, median_cpu)
        ],
    }, sim


def bench_hil(scenario_file, names: Iterable[str], repeat: int, log: Log = lambda line: None) -> dict:
    """The HIL benchmark of the presets `names` of `scenario_file` (module docstring),
    through both loops (HIL_LOOPS) in this process: each preset's figures are the fused
    loop's, with the modular diagram's under `loops.modular` (both under `loops`), and
    the spacecraft's own step under `plant_step_us`: the free-body step of both loops
    (`free_bodies`) and Drake's discrete MultibodyPlant of the same bodies on TAMSI and
    on SAP (Drake's default), the plant the HIL stepped before."""
    from docksim_drake.model.hil_scenario import HilScenario

    out = {}
    for name in names:
        loops, sims = {}, {}
        for loop in HIL_LOOPS:
            scenario = load_scenario(scenario_file, name, [("rig.loop", loop)], schema=HilScenario)
            loops[loop], sims[loop] = _bench_hil_loop(scenario, name, repeat, log)
        sim = sims[HIL_LOOPS[0]]
        out[name] = dict(
            loops[HIL_LOOPS[0]],
            loops=loops,
            plant_step_us={
                "free_bodies": _free_body_step_time(sim) * 1e6,
                "tamsi": _plant_step_time(sim) * 1e6,
                "sap": _sap_plant_step_time(scenario) * 1e6,
            },
        )
    return out


# ---------------------------------------------------------------------------
# Sweeps.


def bench_sweep(repeat: int, samples: int = SWEEP_SAMPLES, workers: Sequence[int] = SWEEP_WORKERS, log: Log = lambda line: None) -> dict:
    """Cases per minute of the packaged Monte Carlo sweep (`samples` draws) with each
    worker count, median of `repeat` runs, each into a fresh database.  The worker
    processes are kept from run to run (run_sweep(keep_workers=True)), as the in-process
    runner of one worker is: the first run of each count pays the start-up
    (`first_cases_per_minute`), the later ones find their runners warm."""
    import tempfile
    from pathlib import Path

    from docksim_drake.core.resources import data_path
    from docksim_drake.sweep.campaign import load_sweep_spec, run_sweep, shutdown_pools

    spec, _, text = load_sweep_spec(data_path("diagrams", "sweeps/monte_carlo.yaml"))
    spec.samples = samples
    rates: dict = {n: [] for n in workers}
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(repeat):
            _stop_if_interrupted()
            for n in workers:
                try:
                    result = run_sweep(spec, Path(tmp) / f"w{n}-{k}.sqlite", base_text=text, workers=n, progress=False, keep_workers=True)
                except BaseException:
                    shutdown_pools()
                    raise
                rates[n].append(result.cases_per_min)
                log(f"  sweep {spec.name}: {n} worker(s): {result.cases_run} cases in {result.wall_time_s:.1f} s "
                    f"({result.cases_per_min:.1f} cases/min)")  # fmt: skip
    shutdown_pools()
    per_min = {str(n): statistics.median(v) for n, v in rates.items()}
    base = str(workers[0])
    return {
        "spec": spec.name,
        "cases": samples,
        "cases_per_minute": per_min,
        "first_cases_per_minute": {str(n): v[0] for n, v in rates.items() if v},
        "speedup": {str(n): per_min[str(n)] / per_min[base] for n in workers[1:]},
    }


# ---------------------------------------------------------------------------
# All of it.


def machine() -> dict:
    from importlib import metadata

    import numba

    try:
        drake = metadata.version("drake")
    except metadata.PackageNotFoundError:  # pragma: no cover - a Drake not installed by pip.
        drake = "unknown"
    return {
        "python": platform.python_version(),
        "drake": drake,
        "numba": numba.__version__,
        "numpy": np.__version__,
        "platform": platform.platform(),
        "cpus": os.cpu_count(),
        "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
        "jit_disabled": os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0"),
    }


def warm_up() -> float:
    """Loads (or compiles) the compiled functions with one short run of each diagram, so
    that no benchmark pays for it; returns the seconds it took."""
    from docksim_drake.run.hil_run import HilSim
    from docksim_drake.model.hil_scenario import DEFAULT_HIL_FILE, HilScenario
    from docksim_drake.run.runner import DockingSim

    start = time.perf_counter()
    scenario = load_scenario(name=DEFAULT_SCENARIO_NAME, overrides=[("duration", 0.05)])
    sim = DockingSim(scenario)
    sim.reset(scenario)
    sim.run()
    hil = load_scenario(DEFAULT_HIL_FILE, "DefaultThesis", [("duration", 0.002)], schema=HilScenario)
    hil_sim = HilSim(hil)
    hil_sim.reset(hil)
    hil_sim.run()
    return time.perf_counter() - start


def run_bench(
    diagrams: Sequence[str],
    repeat: int,
    *,
    scenario_file=DEFAULT_SCENARIO_FILE,
    scenario_name: str = DEFAULT_SCENARIO_NAME,
    overrides: Sequence[tuple] = (),
    hil_file=None,
    hil_presets: Sequence[str] = HIL_PRESETS,
    sweep_samples: int = SWEEP_SAMPLES,
    log: Log = lambda line: None,
) -> dict:
    """The benchmarks of `diagrams` (names from DIAGRAMS), `repeat` runs each; the
    result is what bench.json holds.  Raises ScenarioError for a bad scenario."""
    from docksim_drake.model.hil_scenario import DEFAULT_HIL_FILE

    if repeat < 1:
        raise ValueError(f"repeat must be at least 1, got {repeat}")
    result = {"machine": machine(), "repeat": repeat}
    result["warm_up_s"] = warm_up()
    log(f"docksim bench: compiled functions loaded in {result['warm_up_s']:.1f} s")
    if "numerical" in diagrams:
        scenario = load_scenario(scenario_file, scenario_name, list(overrides))
        result["numerical"] = bench_numerical(scenario, scenario_name, repeat, log)
    if "hil" in diagrams:
        result["hil"] = bench_hil(hil_file or DEFAULT_HIL_FILE, hil_presets, repeat, log)
    if "sweep" in diagrams:
        result["sweep"] = bench_sweep(repeat, sweep_samples, log=log)
    return result


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    widths = [max(len(str(c)) for c in column) for column in zip(header, *rows)]
    line = lambda cells: "| " + " | ".join(str(c).ljust(w) for c, w in zip(cells, widths)) + " |"  # noqa: E731
    return "\n".join([line(header), "|" + "|".join("-" * (w + 2) for w in widths) + "|"] + [line(r) for r in rows])


def _f(value, digits=1) -> str:
    return "—" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.{digits}f}"


def bench_table(result: dict) -> str:
    """The benchmark as Markdown tables (what `docksim bench` prints)."""
    parts = []
    m = result["machine"]
    parts.append(f"docksim bench: Python {m['python']}, Drake {m['drake']}, numba {m['numba']}, {m['cpus']} CPUs, "
                 f"load average {', '.join(f'{x:.1f}' for x in m['load_average'] or [])}; medians of {result['repeat']} runs")  # fmt: skip
    rows = []
    n = result.get("numerical")
    if n:
        rows.append((f"numerical {n['scenario']}", n["status"], f"{n['sim_time_s']:.3f}", f"{n['steps']} steps",
                     f"{n['wall_time_s']['median'] * 1e3:.1f} ms", f"{n['cpu_time_s']['median'] * 1e3:.1f} ms",
                     f"{n['realtime_factor']['wall']:.1f}×", f"{n['realtime_factor']['cpu']:.1f}×"))  # fmt: skip
    for name, hil in (result.get("hil") or {}).items():
        for loop, h in hil.get("loops", {"": hil}).items():
            rows.append((f"hil {name}" + (f" ({loop})" if loop else ""), h["status"], f"{h['sim_time_s']:.3f}", f"{h['loop_steps']} loop steps",
                         f"{h['us_per_loop_step']['wall']:.1f} µs/step", f"{h['us_per_loop_step']['cpu']:.1f} µs/step",
                         f"{h['realtime_factor']['wall']:.2f}×", f"{h['realtime_factor']['cpu']:.2f}×"))  # fmt: skip
    if rows:
        parts.append(_table(("run", "outcome", "simulated [s]", "steps", "wall", "CPU", "real time (wall)", "real time (CPU)"), rows))
    if n:
        parts.append(f"numerical {n['scenario']}: {n['derivative_evaluations']} derivative evaluations, "
                     f"{n['us_per_derivative_evaluation']:.1f} µs of CPU each; post-processing {n['post_processing_s'] * 1e3:.0f} ms")  # fmt: skip
        parts.append(_table(("system", "callback", "calls/run", "µs/call", "ms/run"),
                            [(r["system"], r["callback"], _f(r["calls_per_run"], 0) if r["calls_per_run"] is not None else "—",
                              _f(r["us_per_call"], 2), _f(r["ms_per_run"], 2)) for r in n["systems"]]))  # fmt: skip
    for name, hil in (result.get("hil") or {}).items():
        for loop, h in hil.get("loops", {"": hil}).items():
            parts.append(f"hil {name}" + (f" ({loop} loop)" if loop else "") + f": {h['loop_steps']} loop steps, "
                         f"{h['simulator_steps']} simulator steps; post-processing {h['post_processing_s']:.2f} s")  # fmt: skip
            parts.append(_table(("system", "callback", "calls/run", "µs/call", "µs/loop step"),
                                [(r["system"], r["callback"], _f(r["calls_per_run"], 0) if r["calls_per_run"] is not None else "—",
                                  _f(r["us_per_call"], 2), _f(r["us_per_loop_step"], 2)) for r in h["systems"]]))  # fmt: skip
        if "plant_step_us" in hil:
            p = hil["plant_step_us"]
            parts.append(f"hil {name}: the spacecraft's own step {p['free_bodies']:.2f} µs (the free-body step of both loops), "
                         f"{p['tamsi']:.2f} µs as Drake's MultibodyPlant on TAMSI, {p['sap']:.2f} µs on SAP (Drake's default)")
    s = result.get("sweep")
    if s is not None:
        rates = ", ".join(f"{rate:.1f} cases/min with {w} worker(s)" for w, rate in s["cases_per_minute"].items())
        speedups = ", ".join(f"{v:.2f}× with {w}" for w, v in s["speedup"].items())
        parts.append(f"sweep {s['spec']} ({s['cases']} cases): {rates}; speed-up {speedups}")
    return "\n\n".join(parts)


def print_progress(line: str) -> None:
    print(line, file=sys.stderr, flush=True)
