"""Running the HIL diagram (docs/architecture.md, "The HIL diagram"; docs/hil_rig.md).

`HilSim` builds the HIL diagram once for a structure (`hil_structure`) and resets it
per scenario, as `runner.DockingSim` does for the numerical model; `run()` returns a
`HilRun` (`hil_results`): the simulated spacecraft in the numerical model's own format
(a `NumericalRun`, so that every numerical key of summary.json and timeseries.npz means
what it means there) and the rig's own logs.  `hil_session` adds the numerical
reference and the workspace check before the loop; `hil_results` turns the logs into
summary.json, comparison.json and the time series.
"""

from __future__ import annotations

import contextlib
import math
from typing import Optional, Sequence

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from docksim_drake.model.hil_diagram import (
    MakeHilDiagram,
    hil_structure,
    pair_properties,
)
from docksim_drake.model.hil_parameters import HilParameters, hil_parameters
from docksim_drake.model.hil_fused_diagram import MakeFusedHilDiagram, fused_logs, reset_fused
from docksim_drake.model.hil_scenario import (
    HilScenario,
    numerical_part,
)
from docksim_drake.model.numerical_diagram import body_layout, body_properties_in, set_spacecraft
from docksim_drake.run.numerical_run import (
    NumericalRun,
    finish_run,
)
from docksim_drake.run.runner import StepHook, StructureError, advance
from docksim_drake.run.hil_results import HilRun, lab_to_world, latch_to_world, rig_loads
from docksim_drake.core.jit import CompileClock
from docksim_drake.run.pacing import DeadlinePacer, gc_paused
from docksim_drake.systems.contact_point_estimator import estimate_rows
from docksim_drake.systems.rig_loop import PACED_STOP_CHECK_STEPS, STOP_CHECK_STEPS
from docksim_drake.physics.vectors import rigid_transform


# The loop-energy guard (README "When things go wrong"): the simulated pair is passive, so
# kinetic energy above its initial value E0 can only be energy the loop injected.  A run
# whose spacecraft's kinetic energy exceeds E0 + max(LOOP_ENERGY_FACTOR · E0,
# LOOP_ENERGY_FLOOR_J) ends `diverged`, whatever the interlocks are.  Checked after every
# loop step by the RigInterlock's compiled check (its LOOP_ENERGY_PARAMETERS), with no
# callback of its own.
LOOP_ENERGY_FACTOR = 100.0  # The loop may inject at most this multiple of the initial kinetic energy (a head-on restitution of 10) ...
LOOP_ENERGY_FLOOR_J = 1.0  # ... or this much, whichever is larger, before the run ends `diverged` [J].


def loop_energy_parameters(plant, plant_context) -> np.ndarray:
    """The RigInterlock's LOOP_ENERGY_PARAMETERS for the simulated pair in
    `plant_context` (its state now is the run's start)."""
    initial = float(plant.EvalKineticEnergy(plant_context))
    limit = initial + max(LOOP_ENERGY_FACTOR * initial, LOOP_ENERGY_FLOOR_J)
    return np.concatenate(([limit], pair_properties(plant, plant_context)))


class HilSim:
    """The HIL diagram, its Context and its Simulator, built once."""

    def __init__(self, scenario: HilScenario):
        # `rig.loop`: the fused rig loop (hil_fused_diagram) or the modular diagram of one
        # system per stage (hil_diagram), the reference it is tested against.
        self.fused = scenario.rig.loop == "fused"
        self.parameters: HilParameters = hil_parameters(scenario)  # The build's numbers; each reset's after.
        self.built = (MakeFusedHilDiagram if self.fused else MakeHilDiagram)(scenario, self.parameters)
        self.diagram = self.built.diagram
        self.plant = self.built.plant
        self.monitor = self.built.rig_loop if self.fused else self.built.monitor
        self.interlock = self.built.rig_loop if self.fused else self.built.interlock
        self.key = hil_structure(scenario)
        self.context = self.diagram.CreateDefaultContext()
        self.simulator = Simulator(self.diagram, self.context)
        self.body_layout = body_layout(self.plant)
        self.scenario: Optional[HilScenario] = None
        self.scenario_name = ""
        self._tripped = False
        self.lateness: Optional[DeadlinePacer] = None  # The running paced run's pacer, for a progress display.

    def plant_context(self):
        """The spacecraft plant's Context (the plant beside the diagram, whose bodies the
        SpacecraftPair or the RigLoop steps): the run's start."""
        return self.built.plant_context

    @staticmethod
    def structure(scenario: HilScenario):
        """What must agree for two scenarios to share one HilSim."""
        return hil_structure(scenario)

    def accepts(self, scenario: HilScenario) -> bool:
        return self.structure(scenario) == self.key

    def reset(self, scenario: HilScenario, name: str = "") -> None:
        """Puts the Context, the random seed, the hexapod, the delays, the sensor and the
        logs back for `scenario`."""
        if not self.accepts(scenario):
            raise StructureError("the rig's structure (laws, loop rate, ideal parts, sensor stages, latencies) differs from the built diagram's")
        b, context = self.built, self.context
        p = self.parameters = hil_parameters(scenario)  # Every system's numbers, derived once.
        if self.fused:
            reset_fused(b, context, scenario, p, loop_energy_parameters)
            self._reset_simulator(scenario, name)
            return
        self.diagram.SetDefaultContext(context)
        self.diagram.SetRandomContext(context, RandomGenerator(scenario.rig.seed))  # First: it resets the states.
        context.SetTime(0.0)
        plant_context = b.plant_context  # The spacecraft's start, in the plant beside the diagram.
        self.plant.SetDefaultContext(plant_context)
        set_spacecraft(self.plant, plant_context, scenario, p.initial, hardware_drogue=True)
        self.plant.GetFrameByName("sensor").SetPoseInParentFrame(plant_context, p.frames.X_TS)
        spacecraft_context = b.spacecraft.GetMyMutableContextFromRoot(context)
        b.spacecraft.SetParams(spacecraft_context, pair_properties(self.plant, plant_context))
        b.spacecraft.SetState(spacecraft_context, self.plant.GetPositionsAndVelocities(plant_context))
        b.contact.SetParams(b.contact.GetMyMutableContextFromRoot(context), p.contact)
        if b.shaft is not None:
            detector, law = b.shaft
            detector.SetParams(detector.GetMyMutableContextFromRoot(context), p.shaft_detector)
            law.SetParams(law.GetMyMutableContextFromRoot(context), p.shaft_coefficients)
        if b.latch is not None:
            b.latch.SetParams(b.latch.GetMyMutableContextFromRoot(context), p.latch)
        if b.mount is not None:  # The drogue on its compliant mount, relaxed and at rest.
            mount_context = b.mount.GetMyMutableContextFromRoot(context)
            b.mount.SetParams(mount_context, p.mount)
            b.mount.SetInitialState(mount_context)
        b.monitor.SetParams(b.monitor.GetMyMutableContextFromRoot(context), p.monitor)
        command_context = b.platform_command.GetMyMutableContextFromRoot(context)
        b.platform_command.SetParams(command_context, p.platform_command)
        if scenario.rig.compensation == "prediction":
            b.platform_command.SetLeads(command_context, p.prediction_leads)
            b.platform_command.SetInitialTwist(command_context)
        b.applier.SetParams(b.applier.GetMyMutableContextFromRoot(context), p.X_TS)
        stewart_context = b.stewart.GetMyMutableContextFromRoot(context)
        b.stewart.SetParams(stewart_context, p.stewart)
        b.stewart.SetStuckLeg(stewart_context, *p.stuck_leg)
        interlock_context = b.interlock.GetMyMutableContextFromRoot(context)
        b.interlock.SetParams(interlock_context, p.interlock)
        b.interlock.SetLoopEnergyParameters(interlock_context, loop_energy_parameters(self.plant, plant_context))
        b.estimator.SetParams(b.estimator.GetMyMutableContextFromRoot(context), p.estimator)
        # The rig starts where the simulation starts, moving as it moves: the hexapod on
        # the initial command, the command delay full of it (no start-up transient).
        kinematics = np.array(b.platform_command.get_platform_command_output_port().Eval(command_context))
        b.stewart.SetInitialState(stewart_context, rigid_transform(kinematics[:7]), kinematics[7:13])
        if b.command_latency is not None:
            delay_context = b.command_latency.GetMyMutableContextFromRoot(context)
            size = delay_context.get_discrete_state_vector().size()
            delay_context.SetDiscreteState(np.tile(kinematics, size // len(kinematics)))
        table = b.force_torque_table
        table_context = table.GetMyMutableContextFromRoot(context)
        if not scenario.rig.sensor.ideal:
            table.SetParams(table_context, scenario.rig.sensor.bias)
        table.SetInitialState(table_context)
        if b.link is not None:
            link_context = b.link.GetMyMutableContextFromRoot(context)
            b.link.SetParams(link_context, p.link_faults)
            b.link.SetInitialState(link_context, b.link.get_reading_input_port().Eval(link_context))
        if b.passivity is not None:
            b.passivity.SetParams(b.passivity.GetMyMutableContextFromRoot(context), p.passivity)
            if self.diagram.HasSubsystemNamed("hardware_latency"):  # The hexapod's past motion: at rest on its start.
                delay = self.diagram.GetSubsystemByName("hardware_latency")
                delay_context = delay.GetMyMutableContextFromRoot(context)
                size = delay_context.get_discrete_state_vector().size()
                start = np.array(b.stewart.get_platform_kinematics_output_port().Eval(stewart_context))
                delay_context.SetDiscreteState(np.tile(start, size // len(start)))
        for logger in b.loggers:
            if logger is not None:
                logger.FindMutableLog(context).Clear()
        self._reset_simulator(scenario, name)

    def _reset_simulator(self, scenario: HilScenario, name: str) -> None:
        ApplySimulatorConfig(scenario.simulator_config, self.simulator)
        self.simulator.ResetStatistics()
        self.scenario = scenario
        self.scenario_name = name
        self._tripped = False

    def run(self, hooks: Sequence[StepHook] = (), realtime_rate: float = 0.0) -> HilRun:
        """Simulates the scenario of the last `reset` until docked, escaped, its
        duration or an interlock trip; Ctrl-C or a failure keep everything simulated (see
        runner.advance).  `realtime_rate` > 0 paces the loop at that multiple of the wall
        clock (a monotonic deadline per loop step, with the garbage collector paused for
        the loop: docs/hil_rig.md "Real-time pacing", docksim_drake/run/pacing.py) and
        measures each loop step's lateness (`HilRun.timing`).  After an interlock trip
        the rig stays stopped: a new run needs a `reset`."""
        if self.scenario is None:
            raise RuntimeError("HilSim.run: call reset(scenario) first")
        if self._tripped:
            raise RuntimeError("HilSim.run: the interlock tripped in the last run; reset(scenario) first")
        scenario, b = self.scenario, self.built
        lateness = self.lateness = None
        clock = CompileClock()
        paused = contextlib.nullcontext()
        if realtime_rate > 0.0:
            lateness = self.lateness = DeadlinePacer(b.period, realtime_rate, clock=clock)
            hooks = [*hooks, lateness]  # Last: the other hooks' time is part of the step.
            self.simulator.set_target_realtime_rate(0.0)  # The pacer holds the deadlines, not Drake's sleep.
            paused = gc_paused()
        try:
            with paused:
                status, message, wall = self.advance(hooks, clock=clock)
        finally:
            self.simulator.set_target_realtime_rate(scenario.simulator_config.target_realtime_rate)
        if lateness is not None:  # The run's loop steps, not the stopped ones after them (paced too).
            lateness.end_at(round(self.end_time() / b.period))
            if len(lateness.lateness):  # A run with none (interrupted at once) keeps the runner's.
                wall = lateness.elapsed_s()
        status, message, interlock = self._outcome(status, message)
        t, data = self._logs()
        run = self._spacecraft_run(status, message, t, data, wall, clock.seconds)
        data = self._rig_data(data)
        frames = self.parameters.frames
        loads = rig_loads(data["contact_force"], data["platform_kinematics"][:, :7], scenario, frames, data.get("shaft_force"), data.get("latch"))
        run = finish_run(run, loads=loads)
        return HilRun(
            scenario_name=self.scenario_name,
            scenario=scenario,
            run=run,
            rig=data,
            period=b.period,
            interlock=interlock,
            timing=None if lateness is None else lateness.summary(),
            lateness=None if lateness is None else lateness.lateness,
            frames=frames,
        )

    def advance(self, hooks: Sequence[StepHook] = (), clock=None) -> tuple[str, str, float]:
        """The loop alone (runner.advance: status, message, wall time), from the last
        `reset`; what `run` and `docksim bench` time.  The fused loop ends on its stop
        latch, read every STOP_CHECK_STEPS loop steps (PACED_STOP_CHECK_STEPS when a
        DeadlinePacer paces it)."""
        paced = any(isinstance(hook, DeadlinePacer) for hook in hooks)
        chunk = (PACED_STOP_CHECK_STEPS if paced else STOP_CHECK_STEPS) if self.fused else 0
        return advance(self.simulator, self.monitor, self.scenario.duration, self.built.period, hooks, clock=clock, chunk_steps=chunk)

    def end_time(self) -> float:
        """The time of the run's last loop step: the fused loop's latched stop (its
        stopped steps after it are not the run's), else the Context's time."""
        if self.fused:
            t = self.built.rig_loop.stop_time(self.built.rig_loop.GetMyContextFromRoot(self.context))
            if t is not None:
                return t
        return self.context.get_time()

    def _outcome(self, status: str, message: str) -> tuple[str, str, Optional[dict]]:
        """The run's status and message with the interlock's verdict: a tripped guard
        (`diverged` for the loop energy, `interlock` for the others, with its record)."""
        reason, value, limit = self.interlock.status(self.interlock.GetMyContextFromRoot(self.context))
        interlock = None
        if reason == "loop_energy" and status in ("timeout", "docked", "escaped"):
            status, message = "diverged", (
                f"loop energy: the spacecraft's kinetic energy {value:.4g} J at t = {self.end_time():.4f} s exceeds the "
                f"{limit:.4g} J the loop may reach (its initial energy plus max({LOOP_ENERGY_FACTOR:g} × it, {LOOP_ENERGY_FLOOR_J:g} J))"
            )
            self._tripped = True
        elif reason != "none" and status in ("timeout", "docked", "escaped", "diverged"):
            self._tripped = True
            value = value if math.isfinite(value) else None
            shown = "—" if value is None else f"{value:.6g}"
            status, message = "interlock", f"{reason}: {shown} (limit {limit:.6g})"
            interlock = {"reason": reason, "time_s": self.end_time(), "value": value, "limit": limit}
        return status, message, interlock

    def _logs(self) -> tuple[np.ndarray, dict]:
        """The loop's sample times and its HilLoggers-named logs (either loop)."""
        b = self.built
        if self.fused:
            return fused_logs(b, self.context, self.scenario, self.end_time())
        logs = {name: logger.FindLog(self.context) for name, logger in zip(b.loggers._fields, b.loggers) if logger is not None}
        n = min(log.num_samples() for log in logs.values())
        return logs["state"].sample_times()[:n].copy(), {name: log.data()[:, :n].T.copy() for name, log in logs.items()}

    def _spacecraft_run(self, status: str, message: str, t: np.ndarray, data: dict, wall: float, compile_s: float) -> NumericalRun:
        """The simulated spacecraft and the hardware contact (in W) as a NumericalRun."""
        b, scenario, p = self.built, self.scenario, self.parameters
        n = len(t)
        mass, inertia = body_properties_in(self.plant, self.plant_context())
        coefficients = p.contact.coefficients if self.fused else b.contact.GetParams(b.contact.GetMyContextFromRoot(self.context)).coefficients
        geometry_W, force_W = lab_to_world(data["contact_geometry"], data["contact_force"], data["state"], self.body_layout, scenario, p.frames)
        shaft_W, latch_W = (None, None), None
        if "shaft_geometry" in data:  # The shaft's contact and the latches, in W as the tip's (docs/physics.md §10.2–10.3).
            shaft_W = lab_to_world(data["shaft_geometry"], data["shaft_force"], data["state"], self.body_layout, scenario, p.frames)
        if "latch" in data:
            latch_W = latch_to_world(data["latch"], data["state"], self.body_layout, scenario, p.frames)
        return NumericalRun(
            scenario_name=self.scenario_name,
            scenario=numerical_part(scenario),
            status=status,
            message=message,
            t_step=t,
            x_step=data["state"],
            geometry_step=geometry_W,
            force_step=force_W,
            wall_time_s=wall,
            compile_time_s=compile_s,
            steps=max(n - 1, 0),
            body_layout=dict(self.body_layout),
            mass=mass,
            inertia=inertia,
            docking_threshold=scenario.probe.tip_radius + scenario.contact.docking_tolerance,
            capture_threshold=scenario.drogue.cylinder_length,
            stiffness=coefficients.stiffness,
            exponent=coefficients.exponent,
            shaft_geometry_step=shaft_W[0],
            shaft_force_step=shaft_W[1],
            latch_step=latch_W if "latch" in data else None,
            capture_threshold_latch=scenario.capture.ring_depth if scenario.capture is not None else None,
        )

    def _rig_data(self, data: dict) -> dict:
        """The rig's logs completed with what is computed after the run rather than by
        Python at every loop step: the hexapod's command, an ideal hexapod's legs, the
        commanded leg lengths and the contact-point estimate."""
        b, p = self.built, self.parameters
        if "hexapod_command" not in data:  # No command latency: the hexapod receives the command itself.
            data["hexapod_command"] = data["platform_command"]
        if "leg_state" not in data:
            data["leg_state"] = b.stewart.ideal_leg_states(data["platform_kinematics"], p.stewart)
        data["leg_length_commands"] = b.stewart.leg_lengths_of(data["hexapod_command"])
        # The contact-point estimator is memoryless: its output at every step is its
        # function of the sensor's reading then, computed here from the logged readings
        # rather than by Python at every loop step.
        estimator = p.estimator if self.fused else b.estimator.GetParams(b.estimator.GetMyContextFromRoot(self.context))
        data["estimated_contact"] = estimate_rows(estimator, data["sensor_reading_S"])
        return data




