"""The build-once simulation runner (docs/architecture.md, "The runner").

`DockingSim` builds the numerical diagram once for a structure (the contact laws) and
runs any number of scenarios of that structure through it: `reset(scenario)` puts the
Context back (default context, every numeric parameter, the plant's masses, inertias
and frame offsets, the free-body states), re-applies the scenario's `SimulatorConfig`
(a fresh integrator) and clears the logs; `run()` simulates and returns a
`NumericalRun`.  A run after a reset is bit-identical to the same run in a freshly
built diagram, and building once keeps the memory of a sweep flat.

    sim = DockingSim(scenario)
    sim.reset(scenario, "ThesisWorstCase")
    run = sim.run()
"""

from __future__ import annotations

import math
import time
from typing import Callable, Optional, Sequence

from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import EventStatus

import numpy as np

from docksim_drake.core import signals
from docksim_drake.core.jit import CompileClock
from docksim_drake.model.numerical_diagram import (
    MakeNumericalDiagram,
    body_layout,
    body_properties_in,
    appendages,
    contact_laws,
    numerical_parameters,
    probe_mechanics,
    probe_segments,
    set_spacecraft,
    watchdog_limits,
)
from docksim_drake.run.numerical_run import NumericalRun, finish_run
from docksim_drake.model.scenario import NumericalScenario
from docksim_drake.systems.docking_monitor import DOCKED, ESCAPED
from docksim_drake.systems.physics_watchdog import PhysicsWatchdog

# A hook called after every integrator step with the root context (progress bars,
# the live view); it must not change the context.
StepHook = Callable[[object], None]


class StructureError(ValueError):
    """A scenario whose structure (its contact laws) differs from the built diagram's:
    it needs another DockingSim."""


class DockingSim:
    """The numerical diagram, its Context and its Simulator, built once."""

    def __init__(self, scenario: NumericalScenario):
        built = MakeNumericalDiagram(scenario)
        self.diagram = built.diagram
        self.plant = built.plant
        self.contact = built.contact
        self.monitor = built.monitor
        self.loggers = built.loggers
        self.watchdog = built.watchdog
        self.shaft = built.shaft
        self.latch = built.latch
        self.laws = contact_laws(scenario)
        self.built_structure = self.structure(scenario)
        self.context = self.diagram.CreateDefaultContext()
        self.simulator = Simulator(self.diagram, self.context)
        self.body_layout = body_layout(self.plant)
        self.flexible = bool(probe_segments(self.plant))
        self.mounted = self.plant.HasBodyNamed("drogue")
        self.appendages = bool(appendages(self.plant))
        self.scenario: Optional[NumericalScenario] = None
        self.scenario_name = ""
        self.compile_time_s = 0.0  # The JIT compile time of the last `advance` (not in its wall time).

    @staticmethod
    def structure(scenario: NumericalScenario):
        """What must agree for two scenarios to share one DockingSim: the contact laws,
        the flexible probe's number of segments (None: a rigid probe) and whether the
        shaft is a contact."""
        f = scenario.probe.flexible
        return (contact_laws(scenario), None if f is None else f.segments, scenario.probe.shaft is not None,
                scenario.capture is not None, scenario.drogue.mount is not None)

    def accepts(self, scenario: NumericalScenario) -> bool:
        return self.structure(scenario) == self.built_structure

    def reset(self, scenario: NumericalScenario, name: str = "") -> None:
        """Puts the Context, the integrator and the logs back for `scenario`."""
        if not self.accepts(scenario):
            laws, segments, shaft, capture, mount = self.structure(scenario)
            built_laws, built_segments, built_shaft, built_capture, built_mount = self.built_structure
            if laws != built_laws:
                raise StructureError(f"contact laws {tuple(laws)} differ from the built diagram's {tuple(built_laws)}")
            if mount != built_mount:
                raise StructureError(f"drogue.mount {'set' if mount else 'null'} differs from the built diagram's")
            if capture != built_capture:
                raise StructureError(f"capture {'set' if capture else 'null'} differs from the built diagram's")
            if shaft != built_shaft:
                raise StructureError(f"probe.shaft {'set' if shaft else 'null'} differs from the built diagram's")
            raise StructureError(
                f"probe.flexible.segments {segments} differs from the built diagram's {built_segments} (None: a rigid probe)"
            )
        context, plant = self.context, self.plant
        self.diagram.SetDefaultContext(context)
        context.SetTime(0.0)
        p = numerical_parameters(scenario)  # Every system's numbers, derived once.
        set_spacecraft(plant, plant.GetMyMutableContextFromRoot(context), scenario, p.initial)
        self.contact.SetParams(self.contact.GetMyMutableContextFromRoot(context), p.contact)
        self.monitor.SetParams(self.monitor.GetMyMutableContextFromRoot(context), p.monitor)
        if self.shaft is not None:
            self.shaft.detector.SetParams(self.shaft.detector.GetMyMutableContextFromRoot(context), p.shaft_detector)
            self.shaft.contact.SetParams(self.shaft.contact.GetMyMutableContextFromRoot(context), p.shaft_coefficients)
        if self.latch is not None:
            self.latch[0].SetParams(self.latch[0].GetMyMutableContextFromRoot(context), p.latch)
        ApplySimulatorConfig(scenario.simulator_config, self.simulator)  # A new integrator.
        self.simulator.ResetStatistics()
        extra_loggers = (self.shaft.geometry_logger, self.shaft.force_logger) if self.shaft is not None else ()
        extra_loggers += (self.latch[1],) if self.latch is not None else ()
        for logger in self.loggers + extra_loggers:
            logger.FindMutableLog(context).Clear()
        self.scenario = scenario
        self.scenario_name = name

    def arm_watchdog(self) -> None:
        """Writes the physics watchdog's parameters from the truth in the Context: the
        masses and inertias from the plant's, K_c, n and R_p from the contact unit's, the
        limits from the scenario's `watchdog`."""
        context = self.context
        mass, inertia = body_properties_in(self.plant, self.plant.GetMyContextFromRoot(context))
        unit = self.contact.GetParams(self.contact.GetMyContextFromRoot(context))
        coefficients, tip_radius = unit.coefficients, unit.tip_radius
        limits = watchdog_limits(self.scenario)
        if self.appendages:
            # The watchdog's energy is the two bodies' (and the Hertz potential); a flexible
            # probe's pieces and a mounted drogue start with energy of their own that may
            # flow into the bodies: the floor allows it (docs/physics.md §10).
            _, _, kinetic, potential = probe_mechanics(self.plant, self.plant.GetMyContextFromRoot(context))
            limits = limits._replace(energy_floor=limits.energy_floor + kinetic + potential)
        self.watchdog.SetParams(
            self.watchdog.GetMyMutableContextFromRoot(context),
            PhysicsWatchdog.parameter_vector(
                mass["chaser"], inertia["chaser"], mass["target"], inertia["target"],
                coefficients.stiffness, coefficients.exponent, tip_radius, limits,
                (coefficients.probe_lateral_compliance, coefficients.probe_axial_compliance),
            ),
        )

    def run(self, hooks: Sequence[StepHook] = ()) -> NumericalRun:
        """Simulates the scenario of the last `reset` until docked, escaped or its
        `duration`.  A signal (SIGINT/SIGTERM, see docksim_drake.core.signals; Ctrl-C's
        KeyboardInterrupt without them), a breach of the physics watchdog and an
        integrator failure end the run early with status `interrupted` or `diverged`;
        everything simulated until then is kept.  `hooks` are called after every step."""
        if self.scenario is None:
            raise RuntimeError("DockingSim.run: call reset(scenario) first")
        with signals.deferred():  # Only the simulation itself (in `advance`) is interruptible.
            return self._run(hooks)

    def advance(self, hooks: Sequence[StepHook] = ()) -> tuple[str, str, float]:
        """The integration of `run` alone, with the physics watchdog armed: (status,
        message, wall time [s]) of `advance`, the results left in the Context's logs (what
        `docksim bench` times)."""
        if self.scenario is None:
            raise RuntimeError("DockingSim.advance: call reset(scenario) first")
        self.arm_watchdog()
        scenario = self.scenario
        clock = CompileClock()
        try:
            return advance(self.simulator, self.monitor, scenario.duration, scenario.log_period, hooks, watchdog=self.watchdog, clock=clock)
        finally:
            self.compile_time_s = clock.seconds

    def _run(self, hooks: Sequence[StepHook]) -> NumericalRun:
        scenario = self.scenario
        status, message, wall = self.advance(hooks)
        logs = [logger.FindLog(self.context) for logger in self.loggers]
        n = min(log.num_samples() for log in logs)
        t_step = logs[0].sample_times()[:n].copy()
        x_step, geometry_step, force_step = (log.data()[:, :n].T.copy() for log in logs)
        if n == 0:  # Initialization itself failed: keep the initial state as the one sample.
            context = self.context
            t_step = np.array([context.get_time()])
            x_step = self.plant.get_state_output_port().Eval(self.plant.GetMyContextFromRoot(context))[None, :].copy()
            contact_context = self.contact.GetMyContextFromRoot(context)
            geometry_step = self.contact.GetOutputPort("contact_geometry").Eval(contact_context)[None, :].copy()
            force_step = self.contact.GetOutputPort("contact_force").Eval(contact_context)[None, :].copy()
        mass, inertia = body_properties_in(self.plant, self.plant.GetMyContextFromRoot(self.context))  # The truth.
        unit = self.contact.GetParams(self.contact.GetMyContextFromRoot(self.context))
        run = NumericalRun(
            scenario_name=self.scenario_name,
            scenario=scenario,
            status=status,
            message=message,
            t_step=t_step,
            x_step=x_step,
            geometry_step=geometry_step,
            force_step=force_step,
            wall_time_s=wall,
            compile_time_s=self.compile_time_s,
            steps=self.simulator.get_integrator().get_num_steps_taken(),
            body_layout=dict(self.body_layout),
            mass=mass,
            inertia=inertia,
            docking_threshold=scenario.probe.tip_radius + scenario.contact.docking_tolerance,
            capture_threshold=scenario.drogue.cylinder_length,
            stiffness=unit.coefficients.stiffness,
            exponent=unit.coefficients.exponent,
            probe_compliance=(unit.coefficients.probe_lateral_compliance, unit.coefficients.probe_axial_compliance),
            probe_ends=self._probe_ends(x_step[[0, -1]]) if self.appendages else None,
            probe_on_chaser=not self.flexible,
            drogue_on_target=not self.mounted,
            shaft_geometry_step=self._shaft_log(self.shaft.geometry_logger, n) if self.shaft is not None else None,
            shaft_force_step=self._shaft_log(self.shaft.force_logger, n) if self.shaft is not None else None,
            latch_step=self._latch_log(n) if self.latch is not None else None,
            capture_threshold_latch=self.scenario.capture.ring_depth if self.latch is not None else None,
        )
        return finish_run(run)

    def _latch_log(self, n: int) -> np.ndarray:
        log = self.latch[1].FindLog(self.context)
        if n == 0 or log.num_samples() == 0:
            latch = self.latch[0]
            return latch.get_latch_output_port().Eval(latch.GetMyContextFromRoot(self.context))[None, :].copy()
        return log.data()[:, :n].T.copy()


    def _shaft_log(self, logger, n: int) -> np.ndarray:
        """The first n steps of a shaft logger (the steps of the other logs); its
        initial value when nothing was logged."""
        log = logger.FindLog(self.context)
        if n == 0 or log.num_samples() == 0:
            system = self.shaft.detector if logger is self.shaft.geometry_logger else self.shaft.contact
            port = system.get_output_port(0)
            return port.Eval(system.GetMyContextFromRoot(self.context))[None, :].copy()
        return log.data()[:, :n].T.copy()

    def _probe_ends(self, x_ends) -> dict:
        """The flexible probe's `probe_mechanics` at the first and last logged states, in
        a scratch plant Context."""
        plant_context = self.plant.CreateDefaultContext()
        self.plant.SetDefaultContext(plant_context)
        # The numeric parameters (masses, springs, offsets) of the run, then each state.
        plant_context.SetTimeStateAndParametersFrom(self.plant.GetMyContextFromRoot(self.context))
        ends = {"linear": [], "angular": [], "kinetic": [], "potential": []}
        for x in x_ends:
            self.plant.SetPositionsAndVelocities(plant_context, x)
            for key, value in zip(ends, probe_mechanics(self.plant, plant_context)):
                ends[key].append(value)
        return {key: np.array(value) for key, value in ends.items()}


def advance(
    simulator, monitor, duration: float, log_period: float, hooks: Sequence[StepHook] = (), watchdog=None, clock=None,
    chunk_steps: int = 0,
) -> tuple[str, str, float]:
    """Runs `simulator` from its Context's state until `monitor` (a DockingMonitor in its
    diagram) ends the run or `duration` is reached, then on to the next multiple of
    `log_period`, so that the last log sample is a step.  Returns (status, message, wall
    time [s]): "docked", "escaped" or "timeout"; "interrupted" on a signal
    (docksim_drake.core.signals: only `AdvanceTo` is interruptible; Ctrl-C's KeyboardInterrupt
    without its handlers); "diverged" with the reason when `watchdog` (a PhysicsWatchdog
    in the diagram) stopped the run, or on an integrator or system failure; everything
    simulated until then stays in the Context's logs.  The wall time leaves out what the
    JIT compiler took meanwhile (a first run's compile, README "Performance"), measured
    by `clock` (a jit.CompileClock, its `seconds` then that time; a new one if None).

    With `chunk_steps` > 0 the monitor ends no simulation itself (the fused RigLoop's
    stop latch): the simulator advances by that many log periods at a time until
    `monitor.stopped` says a step ended the run, and `monitor.failure` names a failure;
    the steps after the latched one are the stopped rig's, and the caller's logs end at
    `monitor.stop_time`.  A hook is then called after each chunk, unless it has
    ``every_step = True``."""
    context = simulator.get_context()
    # In a chunked run a hook is called between chunks (a progress display), unless it
    # says it needs every step (`every_step`, the pacer); otherwise at every step.
    per_chunk = [hook for hook in hooks if chunk_steps > 0 and not getattr(hook, "every_step", False)]
    hooks = [hook for hook in hooks if hook not in per_chunk]
    if hooks:

        def on_step(root_context):
            for hook in hooks:
                hook(root_context)
            return EventStatus.DidNothing()

        simulator.set_monitor(on_step)
    else:
        simulator.clear_monitor()
    watchdog_context = watchdog.GetMyContextFromRoot(context) if watchdog is not None else None

    def breach() -> str:
        return watchdog.reason(watchdog_context) if watchdog is not None else ""

    status, message = "timeout", ""
    clock = CompileClock() if clock is None else clock
    compiled_before = clock.seconds
    wall_start = time.perf_counter()
    try:
        clock.__enter__()
        # Initialization (which logs the initial state) is never cut short; a signal that
        # arrives during it stops the run right after.
        simulator.Initialize()
        monitor_context = monitor.GetMyContextFromRoot(context)

        def stopped() -> bool:
            return chunk_steps > 0 and monitor.stopped(monitor_context)

        with signals.interruptible():
            if chunk_steps > 0:
                k = int(context.get_time() / log_period + 0.5) // chunk_steps * chunk_steps  # 0 from a reset.
                while not stopped() and context.get_time() < duration - 1e-12:
                    k += chunk_steps  # The boundary at Drake's own periodic event time k·period.
                    simulator.AdvanceTo(min(k * log_period, duration))
                    for hook in per_chunk:
                        hook(context)
            else:
                simulator.AdvanceTo(duration)
            reason = breach()
            # Finish the last log period, so that the last sample is a step (each AdvanceTo
            # takes at least one step before the monitor stops it again), unless the
            # watchdog stopped the run: a non-physical state is not stepped on.
            t_last = min(math.ceil(context.get_time() / log_period - 1e-9) * log_period, duration)
            while not reason and not stopped() and context.get_time() < t_last - 1e-12:
                simulator.AdvanceTo(t_last)
                reason = breach()
            if chunk_steps > 0 and not reason:
                reason = monitor.failure(monitor_context)
        outcome = monitor.outcome(monitor_context)
        if reason:
            status, message = "diverged", reason
        elif outcome == ESCAPED:
            status = "escaped"
        elif outcome == DOCKED:
            status = "docked"
    except KeyboardInterrupt as e:
        status = "interrupted"
        message = f"interrupted by {e.args[0]}" if isinstance(e, signals.Interrupted) else "interrupted (KeyboardInterrupt)"
    except (RuntimeError, ValueError, ArithmeticError) as e:
        if signals.interrupted():  # A signal's KeyboardInterrupt, re-raised by Drake as its own error.
            status, message = "interrupted", f"interrupted by {signals.received_name()}"
        else:
            status, message = "diverged", (str(e).splitlines() or [type(e).__name__])[0]
    finally:
        clock.__exit__(None, None, None)
    wall = time.perf_counter() - wall_start - (clock.seconds - compiled_before)
    simulator.clear_monitor()
    return status, message, wall


def simulate(scenario: NumericalScenario, scenario_name: str = "", *, hooks: Sequence[StepHook] = ()) -> NumericalRun:
    """Runs one scenario in a diagram built for it (`DockingSim` for many)."""
    sim = DockingSim(scenario)
    sim.reset(scenario, scenario_name)
    return sim.run(hooks)
