"""The fused HIL diagram (docs/architecture.md, "The fused rig loop"): the spacecraft
plant and the whole rig as one RigLoop (systems/rig_loop.py), for `rig.loop: fused`.

    rig_loop ──▶ loop_split ──▶ record ──▶ record_logger
      ▲   │
      └── loop_state (ZeroOrderHold at the loop period) ◀┘

The RigLoop runs, in one compiled call per loop step, the stages the modular diagram
(hil_diagram.MakeHilDiagram, the reference) has one system each for, and steps the
simulated spacecraft as the modular diagram's discrete plant does (physics/
free_bodies.py); its state, the spacecraft's among it, is the ZeroOrderHold's, in the
Context.  The spacecraft plant itself is built beside the diagram, not in it: its
numbers and the initial state come from it (`reset_fused`), as the modular diagram's.  One logger records every signal the modular diagram's
HilLoggers log (`fused_logs` gives them by the same names), so post-processing is the
same.  Built once per `hil_structure`; `reset_fused` writes a scenario's numbers, as
HilSim.reset does for the modular diagram.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Demultiplexer, LogVectorOutput, ZeroOrderHold

from docksim_drake.physics.contact_law import damping_code, friction_code, uses_impact_speed
from docksim_drake.physics.compensation import predicted_command_into
from docksim_drake.model.hil_parameters import HilParameters, hil_parameters
from docksim_drake.model.hil_diagram import pair_properties, spacecraft_plant
from docksim_drake.model.hil_diagram import (
    link_structure,
)
from docksim_drake.model.hil_scenario import (
    HilScenario,
    measurement_delay_samples,
    sensor_period,
    stewart_geometry,
)
from docksim_drake.model.numerical_diagram import contact_laws, set_spacecraft
from docksim_drake.physics.rig_kinematics import platform_command
from docksim_drake.systems.force_torque_table import ANTI_ALIAS_FILTER, ForceTorqueTable, lowpass_noise_ratio, lowpass_pole
from docksim_drake.systems.rig_loop import RigLoop, RigLoopLayout, gaussian_samples_into, make_layout, seeded_random_state
from docksim_drake.systems.sensor_link import SensorLink
from docksim_drake.systems.stewart_platform import StewartPlatform
from docksim_drake.physics.vectors import WRENCH_SIZE, pose_vector, rigid_transform


class FusedHilDiagram(NamedTuple):
    diagram: Diagram
    plant: MultibodyPlant  # Not in the diagram: the spacecraft's numbers and initial state (the RigLoop steps them).
    plant_context: object  # Its Context: the run's start.
    rig_loop: RigLoop  # Also the monitor and the interlock (outcome, status).
    loop_state: ZeroOrderHold  # The rig's state: the RigLoop's last output.
    logger: object  # The record's VectorLogSink, every loop step.
    period: float
    layout: RigLoopLayout
    stewart: StewartPlatform  # Not in the diagram: the hexapod's start and its legs after the run.
    table: Diagram  # Not in the diagram: the F/T table's random initial filter state.
    link: object  # Not in the diagram: the SensorLink's initial state (None without faults).


def fused_config(scenario: HilScenario, nx: int, nv: int, layout: dict) -> dict:
    """The RigLoop's CONFIG for the structure of `scenario`."""
    r = scenario.rig
    s = r.sensor
    laws = contact_laws(scenario)
    faults, history = link_structure(scenario)
    noise = not s.ideal and bool(np.any(np.asarray(s.noise_std, dtype=float) > 0.0))
    full_scale = [np.inf] * WRENCH_SIZE if s.range is None else [float(v) for v in s.range]
    limited = not s.ideal and any(np.isfinite(full_scale))
    (qc, vc), (qt, vt) = layout["chaser"], layout["target"]
    nq = nx - nv
    return dict(
        predict=r.compensation == "prediction",
        ideal_hexapod=r.hexapod.ideal,
        command_samples=r.latency.command_samples,
        measurement_samples=r.latency.measurement_samples,
        impact_speed=uses_impact_speed(laws.damping),
        damping=damping_code(laws.damping),
        friction=friction_code(laws.friction),
        ideal_sensor=s.ideal,
        noise=noise,
        filter=not s.ideal and s.cutoff_hz is not None,
        hold=not s.ideal and s.sample_rate_hz is not None,
        adc=not s.ideal and (limited or any(v > 0.0 for v in s.resolution)),
        limited=limited,
        gate=r.contact_gate_N > 0.0,
        num_faults=faults,
        history=max(history, 1),
        passivity=r.compensation == "passivity",
        hardware_samples=measurement_delay_samples(scenario) if r.compensation == "passivity" else 0,
        qc=qc, vc=vc, qt=qt, vt=vt, v_chaser=vc - nq, v_target=vt - nq, nv=nv, nx=nx,
        mount=scenario.drogue.mount is not None,
        shaft=scenario.probe.shaft is not None,
        capture=scenario.capture is not None,
    )  # fmt: skip


def MakeFusedHilDiagram(scenario: HilScenario, p: HilParameters | None = None) -> FusedHilDiagram:
    """Builds the fused HIL diagram, named "hil_rig_fused", for the structure of
    `scenario` (hil_diagram.hil_structure); `reset_fused` writes its numbers (`p`, from
    `hil_parameters(scenario)` unless given)."""
    p = hil_parameters(scenario) if p is None else p
    rig = scenario.rig
    period = rig.period
    builder = DiagramBuilder()
    # The modular diagram's plant, beside the diagram: the RigLoop steps the spacecraft.
    plant, layout = spacecraft_plant(scenario, p)
    nv = plant.num_velocities()
    nx = plant.num_multibody_states()
    geometry = stewart_geometry(scenario)
    config = fused_config(scenario, nx, nv, layout)
    loop_layout = make_layout(config, num_joints=geometry.joint_array.size, history=config["history"])

    loop = builder.AddNamedSystem("rig_loop", RigLoop(loop_layout, np.zeros(loop_layout.parameters.size), period, geometry.joint_array))
    hold = builder.AddNamedSystem("loop_state", ZeroOrderHold(period, loop_layout.output.size))
    split = builder.AddNamedSystem(
        "loop_split",
        Demultiplexer([loop_layout.output[name].stop - loop_layout.output[name].start for name in ("generalized_force", "state", "record", "checks")]),
    )
    builder.Connect(hold.get_output_port(), loop.get_loop_state_input_port())
    builder.Connect(loop.get_loop_output_port(), hold.get_input_port())
    builder.Connect(loop.get_loop_output_port(), split.get_input_port())
    logger = LogVectorOutput(split.get_output_port(2), builder, publish_period=period)
    logger.set_name("record_logger")
    builder.ExportOutput(split.get_output_port(0), "generalized_force")
    builder.ExportOutput(split.get_output_port(2), "record")
    diagram = builder.Build()
    diagram.set_name("hil_rig_fused")

    stewart = StewartPlatform(geometry=geometry, period=period, X_LH=p.frames.X_LH, ideal=rig.hexapod.ideal, parameters=p.stewart)
    table = ForceTorqueTable(rig.sensor, period)
    faults, history = link_structure(scenario)
    link = None
    if faults:
        link = SensorLink(period, sensor_period=sensor_period(scenario), latency_samples=rig.latency.measurement_samples, num_faults=faults, history=history)
    return FusedHilDiagram(diagram, plant, plant.CreateDefaultContext(), loop, hold, logger, period, loop_layout, stewart, table, link)


def fused_parameters(built: FusedHilDiagram, scenario: HilScenario, p: HilParameters, loop_energy) -> np.ndarray:
    """The RigLoop's parameter vector for `scenario` from its HilParameters `p`
    (`loop_energy`: the interlock's LOOP_ENERGY_PARAMETERS for the run's start)."""
    rig = scenario.rig
    s = rig.sensor
    contact = p.contact
    stewart = built.stewart
    T = built.period
    pole = lowpass_pole(s.cutoff_hz, T) if not s.ideal and s.cutoff_hz is not None else 0.0
    noise_std = np.zeros(WRENCH_SIZE) if s.ideal else np.asarray(s.noise_std, dtype=float)
    gauge_std = noise_std if s.ideal or s.cutoff_hz is None else noise_std / lowpass_noise_ratio(pole)
    Ts = sensor_period(scenario)
    faults, _ = link_structure(scenario)
    values = dict(
        command=p.platform_command,
        leads=p.prediction_leads,
        detector=contact.detector_vector(),
        X_LS=pose_vector(p.frames.X_LS),
        coefficients=np.asarray(contact.coefficients, dtype=float),
        lab_to_sensor=p.lab_to_sensor.reshape(-1),
        bias=np.zeros(WRENCH_SIZE) if s.ideal else s.bias,
        gauge_std=gauge_std,
        pole=[pole],
        resolution=np.zeros(WRENCH_SIZE) if s.ideal else s.resolution,
        full_scale=[np.inf] * WRENCH_SIZE if s.ideal or s.range is None else s.range,
        gate=[rig.contact_gate_N],
        sensor_period=[-1.0 if Ts is None else Ts],
        faults=p.link_faults if faults else [],
        passivity=p.passivity,
        X_TS=p.X_TS,
        stewart=p.stewart.to_vector(),
        stuck=p.stuck_leg,
        joints=stewart._joint_array.reshape(-1),
        lab=stewart._lab,
        l0=[stewart._l0],
        interlock=p.interlock,
        loop_energy=loop_energy,
        monitor=p.monitor.vector(),
        period=[T],
        bodies=np.array([], dtype=float),  # Set below from the layout.
        mount=[] if p.mount is None else p.mount,
        shaft_detector=[] if p.shaft_detector is None else p.shaft_detector,
        shaft_coefficients=[] if p.shaft_coefficients is None else np.asarray(p.shaft_coefficients, dtype=float),
        latch=[] if p.latch is None else p.latch,
        free_bodies=pair_properties(built.plant, built.plant_context),
    )  # fmt: skip
    c = dict(zip(("qc", "vc", "qt", "vt"), built.layout.config[18:22].tolist()))
    values["bodies"] = [c["qc"], c["vc"], c["qt"], c["vt"]]
    out = np.zeros(built.layout.parameters.size)
    for name, segment in built.layout.parameters.slices.items():
        out[segment] = np.asarray(values[name], dtype=float).reshape(-1)
    return out


def reset_fused(built: FusedHilDiagram, context, scenario: HilScenario, p: HilParameters, loop_energy_of) -> None:
    """Puts the fused diagram's Context back for `scenario`, as HilSim.reset does for
    the modular one: the random seed, the spacecraft, the rig's numbers, the hexapod on
    the initial command, the delays full of it, the sensor's hold latched, the link's
    history, the log cleared.  `loop_energy_of(plant, plant_context)` gives the
    interlock's loop-energy parameters; `p` is the scenario's HilParameters."""
    diagram, plant, loop = built.diagram, built.plant, built.rig_loop
    rig = scenario.rig
    L = built.layout
    diagram.SetDefaultContext(context)
    diagram.SetRandomContext(context, RandomGenerator(rig.seed))  # First: it resets the states.
    context.SetTime(0.0)
    plant_context = built.plant_context
    plant.SetDefaultContext(plant_context)
    set_spacecraft(plant, plant_context, scenario, p.initial, hardware_drogue=True)
    plant.GetFrameByName("sensor").SetPoseInParentFrame(plant_context, p.frames.X_TS)
    loop_context = loop.GetMyMutableContextFromRoot(context)
    parameters = fused_parameters(built, scenario, p, loop_energy_of(plant, plant_context))
    loop.SetParams(loop_context, parameters)

    state = np.zeros(L.state.size)
    x = plant.get_state_output_port().Eval(plant_context)
    state[L.state["plant"]] = x
    state[L.state["latched"]] = [0.0, np.nan][: L.state["latched"].stop - L.state["latched"].start]  # CaptureLatch's: open.
    c = dict(zip(("qc", "vc", "qt", "vt"), L.config[18:22].tolist()))
    simulated = np.array(platform_command(parameters[L.parameters["command"]], x, (c["qc"], c["vc"]), (c["qt"], c["vt"])))
    kinematics = simulated
    if rig.compensation == "prediction":
        twists = np.concatenate((simulated[7:13], simulated[7:13]))
        state[L.state["twists"]] = twists
        kinematics = np.empty(13)
        predicted_command_into(kinematics, simulated, twists, parameters[L.parameters["leads"]], built.period)
    state[L.state["command_delay"]] = np.tile(kinematics, rig.latency.command_samples)
    start = kinematics
    if not rig.hexapod.ideal:
        stewart = built.stewart
        stewart_context = stewart.CreateDefaultContext()
        stewart.SetParams(stewart_context, p.stewart)
        stewart.SetInitialState(stewart_context, rigid_transform(kinematics[:7]), kinematics[7:13])
        groups = stewart.state_groups
        state[L.state["kinematics"]] = stewart_context.get_discrete_state(groups.kinematics).get_value()
        state[L.state["legs"]] = stewart_context.get_discrete_state(groups.legs).get_value()
        start = state[L.state["kinematics"]].copy()
    s = rig.sensor
    if not s.ideal and s.cutoff_hz is not None:  # The filter's initial state, drawn as the modular table draws it.
        table_context = built.table.CreateDefaultContext()
        built.table.SetRandomContext(table_context, RandomGenerator(rig.seed))
        lowpass = built.table.GetSubsystemByName(ANTI_ALIAS_FILTER)
        state[L.state["filter"]] = built.table.GetSubsystemContext(lowpass, table_context).get_discrete_state_vector().CopyToVector()
    if L.config[8]:  # The gauges' noise: the modular RandomSource's seed and its first sample.
        random = seeded_random_state(rig.seed)
        noise = np.empty(WRENCH_SIZE)
        gaussian_samples_into(noise, random)
        state[L.state["random"]] = random
        state[L.state["noise"]] = noise
    delay = L.state["hardware_delay"]
    state[delay] = np.tile(start, (delay.stop - delay.start) // len(start))  # The hexapod's past motion: at rest on its start.

    hold_context = built.loop_state.GetMyMutableContextFromRoot(context)
    out = np.zeros(L.output.size)

    def put(state_vector):
        out[L.output["state"]] = state_vector
        hold_context.SetDiscreteState(out)

    put(state)
    record_of = lambda: loop.get_loop_output_port().Eval(loop_context)[L.output["record"]]  # noqa: E731
    if not s.ideal and s.sample_rate_hz is not None:  # ForceTorqueTable.SetInitialState: the hold starts on the signal at t = 0.
        state[L.state["hold"]] = record_of()[L.record["filtered_wrench_S"]]
        put(state)
    if built.link is not None:
        link_context = built.link.CreateDefaultContext()
        if rig.latency.measurement_samples == 0:
            reading = record_of()[L.record["sensor_reading_S"]]
        else:
            reading = state[L.state["measurement_delay"]][:WRENCH_SIZE]  # The delay's initial state: zeros.
        built.link.SetInitialState(link_context, reading)
        state[L.state["delivered"]] = link_context.get_discrete_state(0).get_value()
        state[L.state["ring"]] = link_context.get_discrete_state(1).get_value()
        put(state)
    built.logger.FindMutableLog(context).Clear()


def fused_logs(built: FusedHilDiagram, context, scenario: HilScenario, end: float = np.inf) -> tuple[np.ndarray, dict]:
    """The sample times and the HilLoggers-named logs (those the modular diagram has for
    the same structure) of the last run, up to its last step at `end` (the RigLoop's
    stop latch: the stopped rig's samples after it are not the run's)."""
    log = built.logger.FindLog(context)
    n = int(np.searchsorted(log.sample_times(), end, side="right"))
    t = log.sample_times()[:n].copy()
    record = log.data()[:, :n].T
    rig = scenario.rig
    L = built.layout
    names = ["state", "contact_geometry", "contact_force", "platform_command", "platform_kinematics", "true_wrench_S",
             "filtered_wrench_S", "sensor_reading_S", "measured_wrench_S", "sensor_saturated"]  # fmt: skip
    if rig.latency.command_samples > 0:
        names.append("hexapod_command")
    if not rig.hexapod.ideal:
        names.append("leg_state")
    if built.link is not None:
        names.append("sample_age")
    if rig.compensation == "passivity":
        names.append("passivity_energy")
    if scenario.probe.shaft is not None:
        names += ["shaft_geometry", "shaft_force"]
    if scenario.capture is not None:
        names.append("latch")
    return t, {name: record[:, L.record[name]].copy() for name in names}
