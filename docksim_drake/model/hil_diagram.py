"""The HIL diagram (docs/architecture.md, "The HIL diagram"): the spacecraft dynamics at
the loop rate, closed through a simulated Stewart platform, the contact "hardware" and a
simulated force/torque reaction table.  Every system is periodic at 1/rate_hz.

spacecraft.state ─▶ platform_command ─▶ [command latency] ─▶ stewart_platform ─▶ probe_kinematics─┐
        ▲                                                                                           ▼
        │                                 sensor_frame (the drogue's carrier, fixed in L) ─▶ docking_contact
        │                                                                                           │ drogue_wrench (L)
        └─ measured_wrench_applier ◀─ [measurement latency] ◀─ force_torque_table ◀─ wrench_in_S ◀──┘

The contact unit is the numerical model's own (the same detector and contact law),
fed with the hexapod's achieved platform pose and twist in the lab L and with the
sensor frame S, where the drogue is mounted at X_SD; the wrench on the drogue about S
goes through the sensor's stages to the simulation, on the target at S and its negative
on the chaser.  No system has a contact model of its own.  The simulated spacecraft are
the SpacecraftPair (docs/physics.md §6.6, "The HIL's spacecraft"): the two free bodies of
a discrete MultibodyPlant built beside the diagram, stepped with that plant's own step.

Safety and insight (docs/hil_rig.md): the RigInterlock checks the loop after every step;
a SensorLink between the measurement latency and the contact gate injects the sensor
faults (built only for a scenario with some); the ContactPointEstimator reads the
sensor's reading (its output exported, not logged: hil_run computes the same function
from the logged readings); `prediction` is built into PlatformCommand and `passivity`
adds a PassivityController before the simulation.  Which of these exist is structure
(`hil_structure`); their numbers are parameters in the Context.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from pydrake.multibody.plant import DiscreteContactApproximation, MultibodyPlant
from pydrake.multibody.tree import FixedOffsetFrame
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.symbolic import Variable, if_then_else
from pydrake.systems.primitives import Adder, Demultiplexer, LogVectorOutput, MatrixGain, SymbolicVectorSystem

from docksim_drake.model.docking_contact import AddDockingContact, DockingContact
from docksim_drake.model.hil_parameters import HilParameters, hil_parameters
from docksim_drake.model.hil_scenario import (
    HilScenario,
    latency_spike_samples,
    measurement_delay_samples,
    sensor_faults,
    sensor_period,
    stewart_geometry,
)
from docksim_drake.model.latency import AddLatency
from docksim_drake.model.numerical_diagram import add_spacecraft_pair, body_properties_in, contact_laws
from docksim_drake.physics.latch import LATCH_OUTPUT
from docksim_drake.systems.capture_latch import CaptureLatch
from docksim_drake.systems.docking_monitor import DockingMonitor
from docksim_drake.systems.fixed_frame import FixedFrame
from docksim_drake.systems.force_torque_table import ForceTorqueTable
from docksim_drake.systems.hardware_mount import HardwareMount
from docksim_drake.systems.measured_wrench_applier import MeasuredWrenchApplier
from docksim_drake.systems.contact_point_estimator import ContactPointEstimator
from docksim_drake.systems.passivity_controller import PassivityController
from docksim_drake.systems.platform_command import PlatformCommand
from docksim_drake.systems.rig_interlock import RigInterlock
from docksim_drake.systems.sensor_link import SensorLink
from docksim_drake.systems.shaft_collision_detector import ShaftCollisionDetector
from docksim_drake.systems.spacecraft_pair import SpacecraftPair, pair_layout
from docksim_drake.systems.hunt_crossley_contact import CONTACT_FORCE, HuntCrossleyContact
from docksim_drake.systems.stewart_platform import LEG_STATE, StewartPlatform
from docksim_drake.physics.vectors import WRENCH_SIZE, pose_vector


def MakeContactGate(threshold: float) -> SymbolicVectorSystem:
    """Passes a wrench (WrenchVector) while its force exceeds `threshold` [N], else
    zero: the simulation's contact gate (C++: a SymbolicVectorSystem)."""
    u = np.array([Variable(f"u{i}") for i in range(WRENCH_SIZE)])
    on = if_then_else(u[3] * u[3] + u[4] * u[4] + u[5] * u[5] > threshold * threshold, 1.0, 0.0)
    return SymbolicVectorSystem(input=u, output=np.array([ui * on for ui in u]))


class HilLoggers(NamedTuple):
    """VectorLogSinks, every loop step."""

    state: object  # The spacecraft plant's state.
    contact_geometry: object  # The contact unit's contact_geometry (in L).
    contact_force: object  # The contact unit's contact_force (in L).
    platform_command: object  # The platform command (FRAME_KINEMATICS), before the command latency.
    hexapod_command: object  # The command the hexapod receives (after the command latency; None without one: the same).
    platform_kinematics: object  # The hexapod's achieved X_LPl and V_LPl.
    leg_state: object  # The hexapod's LEG_STATE (None for an ideal hexapod).
    true_wrench_S: object  # The wrench on the drogue at S, S axes.
    filtered_wrench_S: object  # The sensor's signal before its sample-and-hold (gauges, filter, bias).
    sensor_reading_S: object  # What the sensor reads (the table's output, before the measurement latency).
    measured_wrench_S: object  # What the simulation receives (after the measurement latency, the link and the gate).
    sensor_saturated: object
    sample_age: object  # The SensorLink's sample age (None without a link).
    passivity_energy: object  # The PassivityController's state (None without one).
    shaft_geometry: object = None  # The shaft detector's contact_geometry (in L; None without `probe.shaft`).
    shaft_force: object = None  # The shaft's contact law's contact_force (in L).
    latch: object = None  # The CaptureLatch's LATCH_OUTPUT (its wrenches in L; None without `capture`).


class HilDiagram(NamedTuple):
    diagram: Diagram
    plant: MultibodyPlant
    platform_command: PlatformCommand
    command_latency: object  # The DiscreteTimeDelay, or None.
    stewart: StewartPlatform
    contact: DockingContact
    force_torque_table: Diagram
    applier: MeasuredWrenchApplier
    monitor: DockingMonitor
    interlock: RigInterlock
    loggers: HilLoggers
    period: float
    estimator: ContactPointEstimator  # Reads the sensor's reading; its output is exported, not logged.
    link: object  # The SensorLink, or None (no sensor faults).
    passivity: object  # The PassivityController, or None.
    mount: object = None  # The HardwareMount, or None (the drogue rigid on the sensor).
    shaft: object = None  # (ShaftCollisionDetector, its HuntCrossleyContact), or None (no shaft contact).
    latch: object = None  # The CaptureLatch, or None (no `capture` section).
    spacecraft: object = None  # The SpacecraftPair: the simulated spacecraft in the diagram.
    plant_context: object = None  # The MultibodyPlant's (beside the diagram) Context: the run's start.


class HardwareContact(NamedTuple):
    """The rig's hardware contact (AddHardwareContact): the tip's contact unit, and
    where the scenario has them the drogue's mount, the shaft's contact and the
    latches, with the port of the whole wrench on the drogue's carrier."""

    contact: DockingContact
    mount: object  # The HardwareMount, or None.
    shaft: object  # (ShaftCollisionDetector, its HuntCrossleyContact), or None.
    latch: object  # The CaptureLatch, or None.
    drogue_wrench: object  # The output port of every contact's wrench on the drogue's carrier, about its origin, in L.


def hil_structure(scenario: HilScenario) -> tuple:
    """What the HIL diagram's structure depends on: everything that decides which
    systems, ports, events and C++ constants exist.  Two scenarios with the same
    structure share a diagram; every other number is set in the Context."""
    r = scenario.rig
    s = r.sensor
    sensor = (s.ideal,) if s.ideal else (
        s.ideal, tuple(s.noise_std), s.cutoff_hz, s.sample_rate_hz, tuple(s.resolution), None if s.range is None else tuple(s.range)
    )
    return (
        tuple(contact_laws(scenario)),
        r.rate_hz,
        r.hexapod.ideal,
        tuple(vars(r.hexapod.geometry).values()),
        tuple(pose_vector(r.lab.X_LH.GetDeterministicValue())),
        tuple(pose_vector(r.lab.X_LS.GetDeterministicValue())),  # The sensor frame's source and the L→S rotation.
        sensor,
        r.latency.command_samples,
        r.latency.measurement_samples,
        r.contact_gate_N,
        link_structure(scenario),
        r.compensation,
        measurement_delay_samples(scenario) if r.compensation == "passivity" else 0,
        r.loop,  # The fused rig loop or the modular diagram (docs/architecture.md, "The fused rig loop").
        scenario.drogue.mount is not None,  # The HardwareMount between the drogue and the sensor.
        scenario.probe.shaft is not None,  # The shaft's contact beside the tip's (docs/physics.md §10.2).
        scenario.capture is not None,  # The soft-capture latches (docs/physics.md §10.3).
    )


def link_structure(scenario: HilScenario) -> tuple:
    """The SensorLink's structure: (number of sensor faults, history length); (0, 0)
    when there is none (no link in the diagram)."""
    faults = sensor_faults(scenario)
    return (len(faults), latency_spike_samples(scenario)) if faults else (0, 0)


def AddSpacecraft(builder: DiagramBuilder, scenario: HilScenario, p: HilParameters) -> tuple[SpacecraftPair, MultibodyPlant, dict]:
    """The simulated spacecraft: the SpacecraftPair in the diagram, stepping at the loop
    period the two free bodies of the MultibodyPlant beside it (`spacecraft_plant`: their
    numbers, the sensor frame S on the target, the state's layout and the initial state
    come from it).  Returns (the pair, the plant, each body's (first position, first
    velocity) index in the state)."""
    plant, layout = spacecraft_plant(scenario, p)
    nq = plant.num_positions()
    pair = SpacecraftPair(nq, plant.num_velocities(), pair_layout(layout, nq), scenario.rig.period, pair_properties(plant, plant.CreateDefaultContext()))
    return builder.AddNamedSystem("spacecraft", pair), plant, layout


def pair_properties(plant: MultibodyPlant, plant_context) -> np.ndarray:
    """The SpacecraftPair's PAIR_PROPERTIES (each body's mass and principal moments, the
    chaser's first) in the plant's Context."""
    mass, inertia = body_properties_in(plant, plant_context)
    return np.array([mass["chaser"], *inertia["chaser"], mass["target"], *inertia["target"]], dtype=float)


def spacecraft_plant(scenario: HilScenario, p: HilParameters) -> tuple[MultibodyPlant, dict]:
    """The HIL diagrams' spacecraft as a MultibodyPlant, on its own (not in a diagram):
    the two free bodies and the sensor frame S on the target, discrete at the loop
    period.  Both HIL diagrams step its bodies with physics/free_bodies.py (the
    SpacecraftPair, the fused RigLoop), which is this plant's own discrete step on them
    (tests/test_spacecraft_pair.py); it keeps their numbers, the state's layout and the
    initial state (set_spacecraft), and `docksim bench` times its own step beside."""
    plant = MultibodyPlant(time_step=scenario.rig.period)
    chaser, target = add_spacecraft_pair(plant, scenario)
    plant.AddFrame(FixedOffsetFrame("sensor", target.body_frame(), p.frames.X_TS))
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
    # As it would be in the loop (docs/physics.md §6.6): its step in the same discrete
    # phase as every other stage (with sampled output ports, Drake's default, the plant
    # steps in an unrestricted update, before the discrete updates of the same tick, and
    # every delay of the loop would be one sample short), on TAMSI (no SAP contact
    # problem to build each step for two free bodies without contact).
    plant.SetUseSampledOutputPorts(False)
    plant.set_discrete_contact_approximation(DiscreteContactApproximation.kTamsi)
    plant.Finalize()
    nq = plant.num_positions()
    layout = {body.name(): (body.floating_positions_start(), nq + body.floating_velocities_start_in_v()) for body in (chaser, target)}
    return plant, layout


def AddPlatformCommand(builder: DiagramBuilder, scenario: HilScenario, p: HilParameters, spacecraft, layout):
    """The platform command from the simulated pair (with `prediction` built in) and the
    command latency; returns (PlatformCommand, the port the hexapod receives)."""
    rig = scenario.rig
    command = builder.AddNamedSystem(
        "platform_command",
        PlatformCommand(
            p.platform_command,
            layout["chaser"],
            layout["target"],
            spacecraft.num_multibody_states(),
            predict=rig.compensation == "prediction",
            period=rig.period,
        ),
    )
    builder.Connect(spacecraft.get_state_output_port(), command.get_plant_state_input_port())
    # Python systems connect to each other directly: Drake's memoryless C++ primitives
    # (Demultiplexer, Multiplexer, ...) depend on time, and a system downstream of one is
    # evaluated again when the Simulator sets the time at the start of a step.
    delayed = AddLatency(builder, command.get_platform_command_output_port(), rig.latency.command_samples, rig.period, "command_latency")
    return command, delayed


def AddHexapod(builder: DiagramBuilder, scenario: HilScenario, p: HilParameters, command_port) -> StewartPlatform:
    """The Stewart platform, driven by the delayed command (the `hexapod` section)."""
    rig = scenario.rig
    stewart = builder.AddNamedSystem(
        "stewart_platform",
        StewartPlatform(geometry=stewart_geometry(scenario), period=rig.period, X_LH=p.frames.X_LH, ideal=rig.hexapod.ideal, parameters=p.stewart),
    )
    builder.Connect(command_port, stewart.get_platform_command_input_port())
    return stewart


def AddHardwareContact(builder: DiagramBuilder, scenario: HilScenario, p: HilParameters, stewart) -> HardwareContact:
    """The contact unit between the hexapod's achieved platform and the sensor frame S,
    fixed in the lab (the `lab` section), or, with `drogue.mount`, the drogue on its
    HardwareMount to the sensor (docs/physics.md §10.4, "On the rig"); with
    `probe.shaft` and `capture`, the shaft's contact and the latches on the same two
    carriers (docs/physics.md §10.2–10.3), their wrenches on the drogue summed with the
    tip's."""
    mount = None
    if p.mount is None:
        drogue = builder.AddNamedSystem("sensor_frame", FixedFrame(pose_vector(p.frames.X_LS))).get_frame_kinematics_output_port()
    else:
        mount = builder.AddNamedSystem("drogue_mount", HardwareMount(scenario.rig.period, p.mount))
        drogue = mount.get_drogue_kinematics_output_port()
    probe = stewart.get_platform_kinematics_output_port()
    contact = AddDockingContact(builder, contact_laws(scenario), p.contact)
    builder.Connect(probe, contact.GetInputPort("probe_kinematics"))
    builder.Connect(drogue, contact.GetInputPort("drogue_kinematics"))
    wrenches = [contact.GetOutputPort("drogue_wrench")]
    shaft = latch = None
    if p.shaft_detector is not None:
        detector = builder.AddNamedSystem("shaft_collision_detector", ShaftCollisionDetector(p.shaft_detector))
        law = builder.AddNamedSystem("shaft_contact", HuntCrossleyContact(contact_laws(scenario), p.shaft_coefficients))
        builder.Connect(probe, detector.get_probe_kinematics_input_port())
        builder.Connect(drogue, detector.get_drogue_kinematics_input_port())
        builder.Connect(detector.get_contact_geometry_output_port(), law.get_contact_geometry_input_port())
        split = builder.AddNamedSystem("shaft_wrench_split", Demultiplexer([WRENCH_SIZE, WRENCH_SIZE, CONTACT_FORCE.size - 2 * WRENCH_SIZE]))
        builder.Connect(law.get_contact_force_output_port(), split.get_input_port())
        wrenches.append(split.get_output_port(1))
        shaft = (detector, law)
    if p.latch is not None:
        # At the loop samples, as the DockingMonitor: the latch closes on the state of a sample.
        latch = builder.AddNamedSystem("capture_latch", CaptureLatch(p.latch, period=scenario.rig.period))
        builder.Connect(probe, latch.get_probe_kinematics_input_port())
        builder.Connect(drogue, latch.get_drogue_kinematics_input_port())
        split = builder.AddNamedSystem("latch_wrench_split", Demultiplexer([WRENCH_SIZE, WRENCH_SIZE, LATCH_OUTPUT.size - 2 * WRENCH_SIZE]))
        builder.Connect(latch.get_latch_output_port(), split.get_input_port())
        wrenches.append(split.get_output_port(1))
    total = summed(builder, "drogue_wrenches", wrenches)
    if mount is not None:
        builder.Connect(total, mount.get_drogue_wrench_input_port())
    return HardwareContact(contact, mount, shaft, latch, total)


def AddForceTorqueSensor(builder: DiagramBuilder, scenario: HilScenario, p: HilParameters, hardware: HardwareContact):
    """The drogue's wrench (or, on a compliant mount, the mount's) in S axes through the
    F/T table (the `sensor` section) and the contact-point estimator on its reading;
    returns (the L→S gain, the table, the estimator)."""
    in_S = builder.AddNamedSystem("wrench_in_S", MatrixGain(p.lab_to_sensor))
    if hardware.mount is None:
        builder.Connect(hardware.drogue_wrench, in_S.get_input_port())
    else:
        builder.Connect(hardware.mount.get_mount_wrench_output_port(), in_S.get_input_port())
    table = builder.AddSystem(ForceTorqueTable(scenario.rig.sensor, scenario.rig.period))
    builder.Connect(in_S.get_output_port(), table.GetInputPort("true_wrench_S"))
    estimator = builder.AddNamedSystem("contact_point_estimator", ContactPointEstimator(p.estimator))
    builder.Connect(table.GetOutputPort("measured_wrench_S"), estimator.get_measured_wrench_input_port())
    return in_S, table, estimator


def AddMeasurementPath(builder: DiagramBuilder, scenario: HilScenario, p: HilParameters, table, command, stewart):
    """From the sensor's reading to the simulation: the measurement latency, the sensor
    link with its faults, the contact gate and the `passivity` compensation (the
    `latency`, `faults`, `contact_gate_N` and `compensation` fields).  Returns (what the
    simulation's measured wrench is, the port into the applier, the link, the controller)."""
    rig = scenario.rig
    period = rig.period
    measured = AddLatency(builder, table.GetOutputPort("measured_wrench_S"), rig.latency.measurement_samples, period, "measurement_latency")
    faults, history = link_structure(scenario)
    link = None
    if faults:
        link = builder.AddNamedSystem(
            "sensor_link",
            SensorLink(period, sensor_period=sensor_period(scenario), latency_samples=rig.latency.measurement_samples, num_faults=faults, history=history),
        )
        builder.Connect(measured, link.get_reading_input_port())
        measured = link.get_measured_wrench_output_port()
    if rig.contact_gate_N > 0.0:
        gate = builder.AddNamedSystem("contact_gate", MakeContactGate(rig.contact_gate_N))
        builder.Connect(measured, gate.get_input_port())
        measured = gate.get_output_port()
    to_simulation = measured
    passivity = None
    if rig.compensation == "passivity":
        passivity = builder.AddNamedSystem("passivity_controller", PassivityController(p.passivity, period))
        builder.Connect(measured, passivity.get_measured_wrench_input_port())
        builder.Connect(command.get_platform_command_output_port(), passivity.get_platform_command_input_port())
        hardware = AddLatency(
            builder, stewart.get_platform_kinematics_output_port(), measurement_delay_samples(scenario), period, "hardware_latency"
        )
        builder.Connect(hardware, passivity.get_hardware_kinematics_input_port())
        to_simulation = passivity.get_wrench_output_port()
    return measured, to_simulation, link, passivity


def AddMeasuredWrenchApplier(builder: DiagramBuilder, p: HilParameters, spacecraft, layout, to_simulation) -> MeasuredWrenchApplier:
    """The measured wrench on the simulated target at S, its negative on the chaser."""
    applier = builder.AddNamedSystem(
        "measured_wrench_applier",
        MeasuredWrenchApplier(p.X_TS, layout["chaser"], layout["target"], spacecraft.num_positions(), spacecraft.num_velocities()),
    )
    builder.Connect(to_simulation, applier.get_measured_wrench_input_port())
    builder.Connect(spacecraft.get_state_output_port(), applier.get_plant_state_input_port())
    builder.Connect(applier.get_generalized_force_output_port(), spacecraft.get_applied_generalized_force_input_port())
    return applier


def summed(builder: DiagramBuilder, name: str, ports: list):
    """The sum of vector output ports of one size (a C++ Adder named `name`), or the one
    port itself."""
    if len(ports) == 1:
        return ports[0]
    adder = builder.AddNamedSystem(name, Adder(len(ports), ports[0].size()))
    for i, port in enumerate(ports):
        builder.Connect(port, adder.get_input_port(i))
    return adder.get_output_port()


def interlock_force_port(builder: DiagramBuilder, hardware: HardwareContact):
    """What the interlock's contact-force limit sees: the tip's CONTACT_FORCE with the
    shaft's and the latches' forces on the probe added to its F_W (the whole load on the
    probe), or the tip's alone (C++ gains and an Adder, no Python on the step)."""
    F_W = CONTACT_FORCE["F_W"]
    forces = []  # (name, port, where its force on the probe starts)
    if hardware.shaft is not None:
        forces.append(("shaft_force_on_probe", hardware.shaft[1].get_contact_force_output_port(), F_W.start))
    if hardware.latch is not None:
        forces.append(("latch_force_on_probe", hardware.latch.get_latch_output_port(), LATCH_OUTPUT["probe_wrench"].start + 3))
    ports = [hardware.contact.GetOutputPort("contact_force")]
    for name, port, start in forces:
        select = np.zeros((CONTACT_FORCE.size, port.size()))
        select[F_W, start : start + 3] = np.eye(3)
        gain = builder.AddNamedSystem(name, MatrixGain(select))
        builder.Connect(port, gain.get_input_port())
        ports.append(gain.get_output_port())
    return summed(builder, "interlock_contact_force", ports)


def AddSafety(builder: DiagramBuilder, scenario: HilScenario, p: HilParameters, spacecraft, layout, hardware: HardwareContact, stewart, table, measured, link):
    """The docking monitor and the rig's interlocks (the `interlocks` section)."""
    rig = scenario.rig
    contact = hardware.contact
    monitor = builder.AddNamedSystem("docking_monitor", DockingMonitor(p.monitor, period=rig.period))
    builder.Connect(contact.GetOutputPort("contact_geometry"), monitor.get_contact_geometry_input_port())
    with_legs = not rig.hexapod.ideal  # An ideal hexapod computes no leg state per step.
    interlock = builder.AddNamedSystem(
        "rig_interlock",
        RigInterlock(
            p.interlock,
            leg_state_size=LEG_STATE.size,
            flags_slice=LEG_STATE["limit_flags"],
            state_size=spacecraft.num_multibody_states(),
            with_legs=with_legs,
            with_link=link is not None,
            period=rig.period,
            bodies=(*layout["chaser"], *layout["target"]),
        ),
    )
    builder.Connect(interlock_force_port(builder, hardware), interlock.GetInputPort("contact_force"))
    if with_legs:
        builder.Connect(stewart.get_leg_state_output_port(), interlock.GetInputPort("leg_state"))
    builder.Connect(table.GetOutputPort("saturated"), interlock.GetInputPort("sensor_saturated"))
    builder.Connect(spacecraft.get_state_output_port(), interlock.GetInputPort("plant_state"))
    builder.Connect(measured, interlock.GetInputPort("measured_wrench_S"))
    if link is not None:
        builder.Connect(link.get_sample_age_output_port(), interlock.GetInputPort("sensor_sample_age"))
    return monitor, interlock


def AddHilLoggers(builder: DiagramBuilder, scenario: HilScenario, spacecraft, hardware: HardwareContact, command, delayed, stewart, in_S, table, measured, link, passivity) -> HilLoggers:
    """One logger per signal of HilLoggers, at the loop period."""
    rig = scenario.rig

    def log(port, name):
        # At the loop period, not per step: the sensor's own sample times (7 kHz) are
        # Simulator stops too, and a per-step logger would record them as well.
        logger = LogVectorOutput(port, builder, publish_period=rig.period)
        logger.set_name(f"{name}_logger")
        return logger

    contact, shaft, latch = hardware.contact, hardware.shaft, hardware.latch
    return HilLoggers(
        state=log(spacecraft.get_state_output_port(), "state"),
        contact_geometry=log(contact.GetOutputPort("contact_geometry"), "contact_geometry"),
        contact_force=log(contact.GetOutputPort("contact_force"), "contact_force"),
        platform_command=log(command.get_platform_command_output_port(), "platform_command"),
        hexapod_command=None if rig.latency.command_samples == 0 else log(delayed, "hexapod_command"),
        platform_kinematics=log(stewart.get_platform_kinematics_output_port(), "platform_kinematics"),
        # The ideal hexapod's legs are the command's inverse kinematics: computed after the
        # run (StewartPlatform.ideal_leg_states, in hil_run) instead of by Python at every loop step.
        leg_state=None if rig.hexapod.ideal else log(stewart.get_leg_state_output_port(), "leg_state"),
        true_wrench_S=log(in_S.get_output_port(), "true_wrench_S"),
        filtered_wrench_S=log(table.GetOutputPort("filtered_wrench_S"), "filtered_wrench_S"),
        sensor_reading_S=log(table.GetOutputPort("measured_wrench_S"), "sensor_reading_S"),
        measured_wrench_S=log(measured, "measured_wrench_S"),
        sensor_saturated=log(table.GetOutputPort("saturated"), "sensor_saturated"),
        sample_age=None if link is None else log(link.get_sample_age_output_port(), "sample_age"),
        passivity_energy=None if passivity is None else log(passivity.get_energy_output_port(), "passivity_energy"),
        shaft_geometry=None if shaft is None else log(shaft[0].get_contact_geometry_output_port(), "shaft_geometry"),
        shaft_force=None if shaft is None else log(shaft[1].get_contact_force_output_port(), "shaft_force"),
        latch=None if latch is None else log(latch.get_latch_output_port(), "latch"),
    )


def MakeHilDiagram(scenario: HilScenario, p: HilParameters | None = None) -> HilDiagram:
    """Builds the modular HIL diagram, named "hil_rig", for the structure of `scenario`
    (`hil_structure`), one step per rig section; its numbers (`p`, from
    `hil_parameters(scenario)` unless given) are the defaults of the Context, which
    `docksim_drake.run.hil_run.HilSim.reset` rewrites for each scenario."""
    p = hil_parameters(scenario) if p is None else p
    builder = DiagramBuilder()
    spacecraft, plant, layout = AddSpacecraft(builder, scenario, p)
    command, delayed = AddPlatformCommand(builder, scenario, p, spacecraft, layout)
    stewart = AddHexapod(builder, scenario, p, delayed)
    hardware = AddHardwareContact(builder, scenario, p, stewart)
    contact = hardware.contact
    in_S, table, estimator = AddForceTorqueSensor(builder, scenario, p, hardware)
    measured, to_simulation, link, passivity = AddMeasurementPath(builder, scenario, p, table, command, stewart)
    applier = AddMeasuredWrenchApplier(builder, p, spacecraft, layout, to_simulation)
    monitor, interlock = AddSafety(builder, scenario, p, spacecraft, layout, hardware, stewart, table, measured, link)
    loggers = AddHilLoggers(builder, scenario, spacecraft, hardware, command, delayed, stewart, in_S, table, measured, link, passivity)
    builder.ExportOutput(spacecraft.get_state_output_port(), "plant_state")
    builder.ExportOutput(contact.GetOutputPort("contact_geometry"), "contact_geometry")
    builder.ExportOutput(contact.GetOutputPort("contact_force"), "contact_force")
    builder.ExportOutput(stewart.get_platform_kinematics_output_port(), "platform_kinematics")
    builder.ExportOutput(measured, "measured_wrench_S")
    builder.ExportOutput(estimator.get_estimated_contact_output_port(), "estimated_contact")
    diagram = builder.Build()
    diagram.set_name("hil_rig")
    delay = diagram.GetSubsystemByName("command_latency") if diagram.HasSubsystemNamed("command_latency") else None
    return HilDiagram(
        diagram, plant, command, delay, stewart, contact, table, applier, monitor, interlock, loggers, scenario.rig.period, estimator, link,
        passivity, hardware.mount, hardware.shaft, hardware.latch, spacecraft, plant.CreateDefaultContext(),
    )  # fmt: skip
