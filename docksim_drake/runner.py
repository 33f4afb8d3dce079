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

from docksim_drake.numerical_diagram import (
    MakeNumericalDiagram,
    body_layout,
    body_properties_in,
    contact_laws,
    docking_contact_parameters,
    set_spacecraft,
)
from docksim_drake.numerical_run import NumericalRun, finish_run
from docksim_drake.scenario import NumericalScenario, drogue_profile
from docksim_drake.systems.docking_monitor import DOCKED, ESCAPED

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
        self.laws = contact_laws(scenario)
        self.context = self.diagram.CreateDefaultContext()
        self.simulator = Simulator(self.diagram, self.context)
        self.body_layout = body_layout(self.plant)
        self.scenario: Optional[NumericalScenario] = None
        self.scenario_name = ""

    @staticmethod
    def structure(scenario: NumericalScenario):
        """What must agree for two scenarios to share one DockingSim."""
        return contact_laws(scenario)

    def accepts(self, scenario: NumericalScenario) -> bool:
        return self.structure(scenario) == self.laws

    def reset(self, scenario: NumericalScenario, name: str = "") -> None:
        """Puts the Context, the integrator and the logs back for `scenario`."""
        if not self.accepts(scenario):
            raise StructureError(
                f"contact laws {tuple(self.structure(scenario))} differ from the built diagram's {tuple(self.laws)}"
            )
        context, plant = self.context, self.plant
        self.diagram.SetDefaultContext(context)
        context.SetTime(0.0)
        set_spacecraft(plant, plant.GetMyMutableContextFromRoot(context), scenario)
        self.contact.SetParameters(context, docking_contact_parameters(scenario))
        self.monitor.SetParameters(
            self.monitor.GetMyMutableContextFromRoot(context),
            drogue_profile(scenario).depth,
            scenario.escape_distance,
            scenario.stop_on_docking,
        )
        ApplySimulatorConfig(scenario.simulator_config, self.simulator)  # A new integrator.
        self.simulator.ResetStatistics()
        for logger in self.loggers:
            logger.FindMutableLog(context).Clear()
        self.scenario = scenario
        self.scenario_name = name

    def run(self, hooks: Sequence[StepHook] = ()) -> NumericalRun:
        """Simulates the scenario of the last `reset` until docked, escaped or its
        `duration`.  Ctrl-C (KeyboardInterrupt) and an integrator failure end the run
        early with status `interrupted` or `diverged`; everything simulated until then
        is kept.  `hooks` are called after every step."""
        if self.scenario is None:
            raise RuntimeError("DockingSim.run: call reset(scenario) first")
        scenario = self.scenario
        status, message, wall = advance(self.simulator, self.monitor, scenario.duration, scenario.log_period, hooks)
        logs = [logger.FindLog(self.context) for logger in self.loggers]
        n = min(log.num_samples() for log in logs)
        t_step = logs[0].sample_times()[:n].copy()
        x_step, geometry_step, force_step = (log.data()[:, :n].T.copy() for log in logs)
        mass, inertia = body_properties_in(self.plant, self.plant.GetMyContextFromRoot(self.context))  # The truth.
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
            steps=self.simulator.get_integrator().get_num_steps_taken(),
            body_layout=dict(self.body_layout),
            mass=mass,
            inertia=inertia,
            docking_threshold=scenario.probe.tip_radius + scenario.contact.docking_tolerance,
            capture_threshold=scenario.drogue.cylinder_length,
            stiffness=self.contact.coefficients(self.context).stiffness,
            exponent=self.contact.coefficients(self.context).exponent,
        )
        return finish_run(run)


def advance(simulator, monitor, duration: float, log_period: float, hooks: Sequence[StepHook] = ()) -> tuple[str, str, float]:
    """Runs `simulator` from its Context's state until `monitor` (a DockingMonitor in its
    diagram) ends the run or `duration` is reached, then on to the next multiple of
    `log_period`, so that the last log sample is a step.  Returns (status, message, wall
    time [s]): "docked", "escaped" or "timeout"; "interrupted" on Ctrl-C
    (KeyboardInterrupt), "diverged" with the reason on an integrator or system failure;
    everything simulated until then stays in the Context's logs."""
    context = simulator.get_context()
    if hooks:

        def on_step(root_context):
            for hook in hooks:
                hook(root_context)
            return EventStatus.DidNothing()

        simulator.set_monitor(on_step)
    else:
        simulator.clear_monitor()
    status, message = "timeout", ""
    wall_start = time.perf_counter()
    try:
        simulator.Initialize()
        simulator.AdvanceTo(duration)
        # Finish the last log period, so that the last sample is a step (each AdvanceTo
        # takes at least one step before the monitor stops it again).
        t_last = min(math.ceil(context.get_time() / log_period - 1e-9) * log_period, duration)
        while context.get_time() < t_last - 1e-12:
            simulator.AdvanceTo(t_last)
        outcome = monitor.outcome(monitor.GetMyContextFromRoot(context))
        if outcome == ESCAPED:
            status = "escaped"
        elif outcome == DOCKED:
            status = "docked"
    except KeyboardInterrupt:
        status = "interrupted"
    except (RuntimeError, ValueError, ArithmeticError) as e:
        status, message = "diverged", str(e).splitlines()[0]
    wall = time.perf_counter() - wall_start
    simulator.clear_monitor()
    return status, message, wall


def simulate(scenario: NumericalScenario, scenario_name: str = "", *, hooks: Sequence[StepHook] = ()) -> NumericalRun:
    """Runs one scenario in a diagram built for it (`DockingSim` for many)."""
    sim = DockingSim(scenario)
    sim.reset(scenario, scenario_name)
    return sim.run(hooks)
