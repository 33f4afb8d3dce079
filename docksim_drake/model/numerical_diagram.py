"""The numerical docking diagram (docs/architecture.md, "The numerical diagram"): two
free-floating spacecraft in a continuous MultibodyPlant, closed through the docking-
contact unit.

    plant.state ─▶ frame_kinematics (Selector) ─▶ docking_contact ─▶ applied_wrenches (Multiplexer) ─▶ plant
                     │                              └─ contact_geometry ─▶ docking_monitor (ends the run)
                     └──────────────────────────────────────┴────────────▶ physics_watchdog (ends a non-physical run)

Every system on the loop but the detector and the contact law is Drake's own C++:
the chaser and target bodies' (q, v) are exactly the FRAME_KINEMATICS of their body
frames C and T, and the wrenches about their origins (their centres of mass) are
exactly their generalized forces.  The plant has no geometry at all, so it adds no
contact of its own; the pictures are drawn by a separate scene diagram
(docksim_drake.report.visualization) that replays the run and never touches the physics.

Options, each off by default (docs/physics.md §10): a flexible probe (a chain of
segments on the chaser; the probe's carrier is its tip piece, `BodyKinematics` and
`SpatialWrenchApplier` on the loop), the shaft as a second contact
(`ShaftCollisionDetector` and its own `HuntCrossleyContact`), the soft-capture latches
(`CaptureLatch`), and a compliant drogue mount (the drogue a third free body on a
`LinearBushingRollPitchYaw`).  With all of them off the diagram is the one above.
"""

import math
from typing import NamedTuple, Optional

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (
    FixedOffsetFrame,
    ForceElementIndex,
    LinearBushingRollPitchYaw,
    RevoluteJoint,
    RevoluteSpring,
    RigidBody,
    RotationalInertia,
    SpatialInertia,
    UnitInertia,
)
from pydrake.systems.framework import Diagram, DiagramBuilder, TriggerType
from pydrake.systems.primitives import (
    Adder,
    ConstantVectorSource,
    LogVectorOutput,
    MatrixGain,
    Multiplexer,
    Selector,
    SelectorParams,
)

from docksim_drake.physics.contact_law import ContactCoefficients, ContactLaws
from docksim_drake.physics.geometry import DrogueProfile
from docksim_drake.model.docking_contact import AddDockingContact, DockingContact, DockingContactParameters
from docksim_drake.model.scenario import (
    BODIES,
    InitialState,
    NumericalScenario,
    Spacecraft,
    X_CP,
    X_CPb,
    X_CPj,
    X_TD,
    contact_stiffness,
    drogue_profile,
    initial_state,
    probe_chain_of,
    probe_compliances,
)
from docksim_drake.physics.flexible_probe import ProbeChain
from docksim_drake.core.typed_yaml import ScenarioError
from docksim_drake.physics.latch import LATCH_OUTPUT, LATCH_PARAMETERS
from docksim_drake.physics.shaft_geometry import SHAFT_PARAMETERS
from docksim_drake.systems.capture_latch import CaptureLatch
from docksim_drake.systems.body_kinematics import BodyKinematics
from docksim_drake.systems.hunt_crossley_contact import CONTACT_FORCE, HuntCrossleyContact
from docksim_drake.systems.shaft_collision_detector import ShaftCollisionDetector
from docksim_drake.physics.vectors import pose_vector
from docksim_drake.systems.spatial_wrench_applier import SpatialWrenchApplier
from docksim_drake.systems.docking_monitor import DockingMonitor, MonitorParameters
from docksim_drake.systems.physics_watchdog import PhysicsWatchdog
from docksim_drake.physics.vectors import FRAME_KINEMATICS
from docksim_drake.physics.watchdog import WatchdogLimits

def contact_laws(scenario: NumericalScenario) -> ContactLaws:
    """The scenario's damping and friction laws: they decide the diagram's structure."""
    return ContactLaws(scenario.contact.damping, scenario.contact.friction)


def contact_coefficients(scenario: NumericalScenario) -> ContactCoefficients:
    c = scenario.contact
    # The quasi-static flexible probe's tip in series with the contact (docs/physics.md §10.1).
    c_lat, c_ax = probe_compliances(scenario)
    return ContactCoefficients(
        stiffness=contact_stiffness(scenario),
        exponent=c.exponent,
        damping_ratio=c.damping_ratio,
        damping_exponent=c.damping_exponent,
        restitution=c.restitution,
        mu_static=c.mu_static,
        mu_dynamic=c.mu_dynamic,
        stiction_velocity=c.stiction_velocity,
        transition_velocity=c.transition_velocity,
        max_penetration=scenario.probe.tip_radius,
        probe_lateral_compliance=c_lat,
        probe_axial_compliance=c_ax,
    )


class NumericalParameters(NamedTuple):
    """Every number the numerical diagram's systems take from a scenario, derived once
    per scenario (`numerical_parameters`): the defaults `MakeNumericalDiagram` builds
    with and what `DockingSim.reset` writes into the Context, one record per system."""

    initial: InitialState  # The bodies' poses and velocities at t = 0 (set_spacecraft).
    contact: DockingContactParameters  # The contact unit's.
    monitor: MonitorParameters  # The DockingMonitor's.
    watchdog: np.ndarray  # The PhysicsWatchdog's default (re-armed from the Context before each run).
    shaft_detector: Optional[np.ndarray]  # The ShaftCollisionDetector's SHAFT_PARAMETERS (None: no shaft contact).
    shaft_coefficients: Optional[ContactCoefficients]  # The shaft's contact law's.
    latch: Optional[np.ndarray]  # The CaptureLatch's LATCH_PARAMETERS (None: no latches).


def numerical_parameters(scenario: NumericalScenario) -> NumericalParameters:
    """The scenario's numbers for the numerical diagram: the drogue profile and the
    contact coefficients (the Hertz stiffness) derived once, and every system's record
    from them."""
    profile = drogue_profile(scenario)
    coefficients = contact_coefficients(scenario)
    shaft = scenario.probe.shaft
    return NumericalParameters(
        initial=initial_state(scenario, profile),
        contact=docking_contact_parameters(scenario, profile, coefficients),
        monitor=MonitorParameters(profile.depth + scenario.escape_distance, monitor_stops_on_docking(scenario)),
        watchdog=watchdog_parameters(scenario, coefficients.stiffness),
        shaft_detector=None if shaft is None else shaft_parameters(scenario, profile),
        # The shaft's contact law: the tip's coefficients (docs/physics.md §10.2), its
        # penetration bounded by the shaft radius.
        shaft_coefficients=None if shaft is None else coefficients._replace(max_penetration=shaft.radius),
        latch=None if scenario.capture is None else latch_parameters(scenario),
    )


def docking_contact_parameters(scenario: NumericalScenario, profile: DrogueProfile, coefficients: ContactCoefficients) -> DockingContactParameters:
    """The contact unit's numbers for the spacecraft pair: the tip P in the chaser C
    (in the flexible probe's tip segment, docs/physics.md §10), the drogue D in the
    target T."""
    chain = probe_chain_of(scenario)
    p_AP = tuple(X_CP(scenario).translation()) if chain is None else (chain.tip_offset, 0.0, 0.0)
    return DockingContactParameters(
        profile=profile,
        tip_radius=scenario.probe.tip_radius,
        docking_tolerance=scenario.contact.docking_tolerance,
        p_AP=p_AP,
        X_BD=drogue_on_carrier(scenario),
        coefficients=coefficients,
    )


def drogue_on_carrier(scenario: NumericalScenario) -> RigidTransform:
    """X_BD, the drogue frame D on the drogue's carrier B: on the target at X_TD, or, with
    the compliant mount, the mounted drogue body itself (docs/physics.md §10.4)."""
    return X_TD(scenario) if scenario.drogue.mount is None else RigidTransform()


def monitor_stops_on_docking(scenario: NumericalScenario) -> bool:
    """Whether docking ends the run: with latches, capture does instead (docs/physics.md
    §10.3), so that a rebound before latching is seen."""
    return scenario.stop_on_docking and scenario.capture is None


def shaft_parameters(scenario: NumericalScenario, profile: DrogueProfile) -> np.ndarray:
    """The shaft detector's SHAFT_PARAMETERS (docs/physics.md §10.2): the shaft from the
    probe base Pb to the back of the tip hemisphere, in the chaser C; the drogue D in
    the target T."""
    p_CP = X_CP(scenario).translation()
    vector = np.concatenate((
        (profile.mouth_radius, profile.face_radius, profile.depth, scenario.probe.shaft.radius),
        X_CPb(scenario).translation(),
        p_CP - np.array([scenario.probe.tip_radius, 0.0, 0.0]),
        pose_vector(drogue_on_carrier(scenario)),
    ))
    assert vector.shape == (SHAFT_PARAMETERS.size,)
    return vector


def watchdog_limits(scenario: NumericalScenario) -> WatchdogLimits:
    w = scenario.watchdog
    return WatchdogLimits(w.energy_tolerance, w.energy_floor, w.max_penetration_fraction)


def watchdog_parameters(scenario: NumericalScenario, stiffness: float) -> np.ndarray:
    """The PhysicsWatchdog's parameter vector from the scenario's numbers and the contact
    stiffness K_c (the default of its Context; the runner rewrites it from the Contexts
    before each run)."""
    return PhysicsWatchdog.parameter_vector(
        scenario.chaser.mass,
        scenario.chaser.inertia,
        scenario.target.mass,
        scenario.target.inertia,
        stiffness,
        scenario.contact.exponent,
        scenario.probe.tip_radius,
        watchdog_limits(scenario),
    )


def spatial_inertia(sc: Spacecraft) -> SpatialInertia:
    """M_BBo_B of a spacecraft: its principal moments about its CoM, the body origin."""
    Ixx, Iyy, Izz = sc.inertia
    return SpatialInertia(mass=sc.mass, p_PScm_E=np.zeros(3), G_SP_E=UnitInertia(Ixx / sc.mass, Iyy / sc.mass, Izz / sc.mass))


def add_spacecraft_pair(plant: MultibodyPlant, scenario: NumericalScenario) -> tuple[RigidBody, RigidBody]:
    """Adds the chaser (C, thesis F1) and target (T, F4) free bodies, each in its own
    model instance, and the fixed frames probe_base (Pb, F2), probe_tip (P, F3) and
    drogue_base (D, F5).  No geometry: the caller registers visual geometry if it
    draws the bodies (the plant must never add contact of its own)."""
    bodies = []
    for name in BODIES:
        instance = plant.AddModelInstance(name)
        bodies.append(plant.AddRigidBody(name, instance, spatial_inertia(getattr(scenario, name))))
    chaser, target = bodies
    plant.AddFrame(FixedOffsetFrame("probe_base", chaser.body_frame(), X_CPb(scenario)))
    plant.AddFrame(FixedOffsetFrame("probe_tip", chaser.body_frame(), X_CP(scenario)))
    plant.AddFrame(FixedOffsetFrame("drogue_base", target.body_frame(), X_TD(scenario)))
    return chaser, target


# The flexible probe (docs/physics.md §10): piece i is body `probe_segment_i`, hung from
# the joint pair `probe_bend_z_i` (about its parent's z) → massless `probe_gimbal_i` →
# `probe_bend_y_i` (about y); joint 0 hangs from the chaser's frame `probe_joint_0`.
PROBE_SEGMENT = "probe_segment_{}"
PROBE_GIMBAL = "probe_gimbal_{}"
PROBE_BEND_JOINTS = ("probe_bend_z_{}", "probe_bend_y_{}")
PROBE_BEND_AXES = ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0))


def segment_inertia(chain: ProbeChain, i: int) -> SpatialInertia:
    """M_SSo_S of piece i: a tube from its joint (the body origin) along +x."""
    p = chain.pieces[i]
    return SpatialInertia.MakeFromCentralInertia(
        p.mass, [0.5 * p.length, 0.0, 0.0], RotationalInertia(p.axial_inertia, p.transverse_inertia, p.transverse_inertia)
    )


def add_flexible_probe(
    plant: MultibodyPlant, chaser: RigidBody, chain: ProbeChain, X_CJ0: RigidTransform, model_instance=None
) -> RigidBody:
    """Adds the flexible probe's chain to the chaser (in the chaser's model instance,
    or `model_instance`):
    N pieces, each hung from a pair of revolute joints with a RevoluteSpring (k) and the
    joint's damping (c), the first at X_CJ0 in C.  Returns the tip piece, whose body
    frame is the last joint and which carries the tip centre at (h/2, 0, 0)."""
    instance = chaser.model_instance() if model_instance is None else model_instance
    parent = plant.AddFrame(FixedOffsetFrame("probe_joint_0", chaser.body_frame(), X_CJ0))
    for i in range(chain.segments):
        gimbal = plant.AddRigidBody(PROBE_GIMBAL.format(i), instance, SpatialInertia.Zero())
        segment = plant.AddRigidBody(PROBE_SEGMENT.format(i), instance, segment_inertia(chain, i))
        for name, axis, (frame_on_parent, frame_on_child) in zip(
            PROBE_BEND_JOINTS, PROBE_BEND_AXES, ((parent, gimbal.body_frame()), (gimbal.body_frame(), segment.body_frame()))
        ):
            joint = plant.AddJoint(RevoluteJoint(name.format(i), frame_on_parent, frame_on_child, axis, chain.damping))
            plant.AddForceElement(RevoluteSpring(joint, 0.0, chain.stiffness))
        if i < chain.segments - 1:
            parent = plant.AddFrame(
                FixedOffsetFrame(f"probe_joint_{i + 1}", segment.body_frame(), RigidTransform([chain.pieces[i].length, 0.0, 0.0]))
            )
    plant.AddFrame(FixedOffsetFrame("probe_tip_flexible", segment.body_frame(), RigidTransform([chain.tip_offset, 0.0, 0.0])))
    return segment


def set_flexible_probe(plant: MultibodyPlant, plant_context, chain: ProbeChain, X_CJ0: RigidTransform) -> None:
    """Writes a chain's numbers into a plant Context built by `add_flexible_probe` with
    the same number of segments, and puts the probe straight and at rest relative to
    the chaser."""
    plant.GetFrameByName("probe_joint_0").SetPoseInParentFrame(plant_context, X_CJ0)
    springs = {}
    for k in range(plant.num_force_elements()):
        element = plant.get_force_element(ForceElementIndex(k))
        if isinstance(element, RevoluteSpring):
            springs[element.joint().name()] = element
    for i in range(chain.segments):
        segment = plant.GetBodyByName(PROBE_SEGMENT.format(i))
        M = segment_inertia(chain, i)
        segment.SetMass(plant_context, M.get_mass())
        segment.SetSpatialInertiaInBodyFrame(plant_context, M)
        if i < chain.segments - 1:
            plant.GetFrameByName(f"probe_joint_{i + 1}").SetPoseInParentFrame(
                plant_context, RigidTransform([chain.pieces[i].length, 0.0, 0.0])
            )
        for name in PROBE_BEND_JOINTS:
            joint = plant.GetJointByName(name.format(i))
            joint.SetDamping(plant_context, chain.damping)
            joint.set_angle(plant_context, 0.0)
            joint.set_angular_rate(plant_context, 0.0)
            springs[joint.name()].SetStiffness(plant_context, chain.stiffness)
    plant.GetFrameByName("probe_tip_flexible").SetPoseInParentFrame(plant_context, RigidTransform([chain.tip_offset, 0.0, 0.0]))


def set_spacecraft(plant: MultibodyPlant, plant_context, scenario: NumericalScenario, initial: InitialState, *, hardware_drogue: bool = False) -> None:
    """Writes a scenario's spacecraft into a plant Context built by `add_spacecraft_pair`:
    masses, inertias, the fixed frames' offsets and the free bodies' initial states
    (and the flexible probe's numbers, straight and at rest in the chaser).
    `hardware_drogue`: a compliantly mounted drogue is the HIL rig's hardware
    (systems/hardware_mount.py), not a body of this plant."""
    for name in BODIES:
        body = plant.GetBodyByName(name)
        M = spatial_inertia(getattr(scenario, name))
        body.SetMass(plant_context, M.get_mass())
        body.SetSpatialInertiaInBodyFrame(plant_context, M)
    for frame_name, X in (("probe_base", X_CPb(scenario)), ("probe_tip", X_CP(scenario)), ("drogue_base", X_TD(scenario))):
        plant.GetFrameByName(frame_name).SetPoseInParentFrame(plant_context, X)
    s = initial
    for name, X_WB, w, v in (("chaser", s.X_WC, s.w_WC, s.v_WC), ("target", s.X_WT, s.w_WT, s.v_WT)):
        body = plant.GetBodyByName(name)
        plant.SetFreeBodyPose(plant_context, body, X_WB)
        plant.SetFreeBodySpatialVelocity(plant_context, body, SpatialVelocity(w=w, v=v))
    if scenario.drogue.mount is not None and not hardware_drogue:
        if not plant.HasBodyNamed(DROGUE_BODY):
            raise ScenarioError("drogue.mount", "this diagram has a rigid drogue; the compliant mount is in the numerical diagram only")
        set_drogue_mount(plant, plant_context, scenario)
    chain = probe_chain_of(scenario)
    if chain is not None:
        if not plant.HasBodyNamed(PROBE_SEGMENT.format(0)):
            raise ScenarioError("probe.flexible", "this diagram has a rigid probe; the flexible probe is in the numerical diagram only")
        set_flexible_probe(plant, plant_context, chain, X_CPj(scenario))


def body_properties_in(plant: MultibodyPlant, plant_context) -> tuple[dict, dict]:
    """(mass, principal moments) of each spacecraft, read from the plant's Context."""
    mass, inertia = {}, {}
    for name in BODIES:
        body = plant.GetBodyByName(name)
        mass[name] = body.get_mass(plant_context)
        inertia[name] = body.CalcSpatialInertiaInBodyFrame(plant_context).CalcRotationalInertia().get_moments()
    return mass, inertia


def probe_segments(plant: MultibodyPlant) -> list[RigidBody]:
    """The flexible probe's moving pieces in a plant (none for a rigid probe)."""
    return [
        plant.get_body(index)
        for index in plant.GetBodyIndices(plant.GetModelInstanceByName("chaser"))
        if plant.get_body(index).name().startswith("probe_segment_")
    ]


def appendages(plant: MultibodyPlant) -> list[RigidBody]:
    """The bodies beside the two spacecraft (docs/physics.md §10): the flexible probe's
    pieces and the compliantly mounted drogue."""
    mounted = [plant.GetBodyByName(DROGUE_BODY)] if plant.HasBodyNamed(DROGUE_BODY) else []
    return probe_segments(plant) + mounted


DROGUE_BODY = "drogue"
DROGUE_MOUNT = "drogue_mount"


def drogue_inertia(mount) -> SpatialInertia:
    """M_DDo_D of the mounted drogue: its principal moments about D, its centre of mass."""
    Ixx, Iyy, Izz = mount.inertia
    return SpatialInertia(mass=mount.mass, p_PScm_E=np.zeros(3), G_SP_E=UnitInertia(Ixx / mount.mass, Iyy / mount.mass, Izz / mount.mass))


def add_drogue_mount(plant: MultibodyPlant, target: RigidBody, mount) -> RigidBody:
    """Adds the compliantly mounted drogue (docs/physics.md §10.4): a free body `drogue`
    (its own model instance, its body frame the drogue frame D) and a
    LinearBushingRollPitchYaw `drogue_mount` from the target's `drogue_base` frame to it."""
    body = plant.AddRigidBody(DROGUE_BODY, plant.AddModelInstance(DROGUE_BODY), drogue_inertia(mount))
    plant.AddForceElement(LinearBushingRollPitchYaw(
        plant.GetFrameByName("drogue_base", target.model_instance()), body.body_frame(),
        mount.torsional_stiffness, mount.torsional_damping, mount.stiffness, mount.damping,
    ))
    return body


def set_drogue_mount(plant: MultibodyPlant, plant_context, scenario: NumericalScenario) -> None:
    """Writes the mount's numbers into a plant Context built by `add_drogue_mount`, and
    puts the drogue at rest on the target at D (the bushing relaxed)."""
    mount = scenario.drogue.mount
    body = plant.GetBodyByName(DROGUE_BODY)
    M = drogue_inertia(mount)
    body.SetMass(plant_context, M.get_mass())
    body.SetSpatialInertiaInBodyFrame(plant_context, M)
    for k in range(plant.num_force_elements()):
        element = plant.get_force_element(ForceElementIndex(k))
        if isinstance(element, LinearBushingRollPitchYaw):
            element.SetTorqueStiffnessConstants(plant_context, mount.torsional_stiffness)
            element.SetTorqueDampingConstants(plant_context, mount.torsional_damping)
            element.SetForceStiffnessConstants(plant_context, mount.stiffness)
            element.SetForceDampingConstants(plant_context, mount.damping)
    target = plant.GetBodyByName("target")
    X_WT = target.EvalPoseInWorld(plant_context)
    V_WT = target.EvalSpatialVelocityInWorld(plant_context)
    X_TD_ = X_TD(scenario)
    plant.SetFreeBodyPose(plant_context, body, X_WT @ X_TD_)
    plant.SetFreeBodySpatialVelocity(plant_context, body, V_WT.Shift(X_WT.rotation() @ X_TD_.translation()))


def probe_mechanics(plant: MultibodyPlant, plant_context) -> tuple[np.ndarray, np.ndarray, float, float]:
    """(linear momentum [N s], angular momentum about W's origin [N m s], kinetic
    energy [J], spring potential energy [J]) of the `appendages` (the flexible probe's
    pieces, the mounted drogue) in a plant Context: what the two spacecraft bodies'
    momenta and energy leave out (docs/physics.md §10).  Zeros when there are none."""
    P, H, kinetic = np.zeros(3), np.zeros(3), 0.0
    bodies = appendages(plant)
    for body in bodies:
        X_WB = body.EvalPoseInWorld(plant_context)
        V_WB = body.EvalSpatialVelocityInWorld(plant_context)
        M_BBo_W = body.CalcSpatialInertiaInBodyFrame(plant_context).ReExpress(X_WB.rotation())
        L_WBo_W = M_BBo_W * V_WB
        L_WWo_W = L_WBo_W.Shift(-X_WB.translation())  # About W's origin.
        P += L_WWo_W.translational()
        H += L_WWo_W.rotational()
        kinetic += 0.5 * L_WBo_W.dot(V_WB)
    return P, H, kinetic, spring_potential(plant, plant_context) if bodies else 0.0


def spring_potential(plant: MultibodyPlant, plant_context) -> float:
    """The potential energy of the plant's springs [J]: ½ k (θ − θ₀)² of each
    RevoluteSpring (the flexible probe), and ½ Σ k_i u_i² of the drogue mount's bushing
    over its displacement p_AC_A and roll-pitch-yaw angles (Drake's bushing has no
    potential of its own; its torque law is this one's gradient to second order in the
    angles, docs/physics.md §10.4)."""
    energy = 0.0
    for k in range(plant.num_force_elements()):
        element = plant.get_force_element(ForceElementIndex(k))
        if isinstance(element, RevoluteSpring):
            dq = element.joint().get_angle(plant_context) - element.GetNominalAngle(plant_context)
            energy += 0.5 * element.GetStiffness(plant_context) * dq * dq
        elif isinstance(element, LinearBushingRollPitchYaw):
            X_AC = element.frameA().CalcPose(plant_context, element.frameC())
            u = X_AC.translation()
            rpy = RollPitchYaw(X_AC.rotation()).vector()
            energy += 0.5 * float(np.dot(element.GetForceStiffnessConstants(plant_context), u * u))
            energy += 0.5 * float(np.dot(element.GetTorqueStiffnessConstants(plant_context), rpy * rpy))
    return energy


def body_layout(plant: MultibodyPlant) -> dict:
    """name -> (position start, velocity start) of each spacecraft in the plant's state."""
    nq = plant.num_positions()
    return {
        name: (plant.GetBodyByName(name).floating_positions_start(), nq + plant.GetBodyByName(name).floating_velocities_start_in_v())
        for name in BODIES
    }


def frame_kinematics_selector(plant: MultibodyPlant, bodies) -> Selector:
    """A Selector from the plant's state to each free body's FRAME_KINEMATICS
    (its 7 positions, then its 6 velocities), one output per body, named after it."""
    params = SelectorParams()
    inputs = SelectorParams.InputPortParams()
    inputs.name = "plant_state"
    inputs.size = plant.num_multibody_states()
    params.inputs = [inputs]
    outputs = []
    for body in bodies:
        q0 = body.floating_positions_start()
        v0 = plant.num_positions() + body.floating_velocities_start_in_v()
        out = SelectorParams.OutputPortParams()
        out.name = f"{body.name()}_kinematics"
        selections = []
        for i in range(FRAME_KINEMATICS.size):
            s = SelectorParams.OutputSelection()
            s.input_port_index = 0
            s.input_offset = q0 + i if i < 7 else v0 + i - 7
            selections.append(s)
        out.selections = selections
        outputs.append(out)
    params.outputs = outputs
    return Selector(params)


class NumericalLoggers(NamedTuple):
    state: object  # VectorLogSink of the plant state, every step.
    contact_geometry: object  # VectorLogSink of the contact unit's contact_geometry, every step.
    contact_force: object  # VectorLogSink of the contact unit's contact_force, every step.


class ShaftContactSystems(NamedTuple):
    """The shaft contact of docs/physics.md §10.2, when the scenario has one."""

    detector: ShaftCollisionDetector
    contact: HuntCrossleyContact
    geometry_logger: object  # VectorLogSink of the shaft's contact_geometry, every step.
    force_logger: object  # VectorLogSink of the shaft's contact_force, every step.


class NumericalDiagram(NamedTuple):
    diagram: Diagram
    plant: MultibodyPlant
    contact: DockingContact
    monitor: DockingMonitor
    loggers: NumericalLoggers
    watchdog: PhysicsWatchdog
    shaft: Optional[ShaftContactSystems] = None
    latch: Optional[tuple] = None  # (CaptureLatch, its logger), with a `capture` section.


def AddSpacecraftPlant(builder: DiagramBuilder, scenario: NumericalScenario):
    """The continuous plant with the two free bodies (and the flexible probe's chain or
    the mounted drogue, docs/physics.md §10), no gravity; returns (plant, chaser,
    target, the probe's tip segment or None, the drogue body or None)."""
    plant = builder.AddNamedSystem("plant", MultibodyPlant(time_step=0.0))
    chaser, target = add_spacecraft_pair(plant, scenario)
    chain = probe_chain_of(scenario)
    tip_segment = add_flexible_probe(plant, chaser, chain, X_CPj(scenario)) if chain is not None else None
    drogue = add_drogue_mount(plant, target, scenario.drogue.mount) if scenario.drogue.mount is not None else None
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
    plant.Finalize()
    return plant, chaser, target, tip_segment, drogue


def AddContactForces(builder: DiagramBuilder, scenario: NumericalScenario, p: NumericalParameters, plant, bodies, kinematics):
    """The contact unit between the probe's carrier and the drogue's, and its wrenches
    into the plant (with the shaft's and the latches' beside the tip's, docs/physics.md
    §10.2–10.3); returns (contact unit, shaft systems or None, latch or None)."""
    chaser, target, tip_segment, drogue = bodies
    contact = AddDockingContact(builder, contact_laws(scenario), p.contact)
    shaft_systems = latch = None
    if tip_segment is None:
        # The generalized forces of the free bodies, in the plant's velocity order: the
        # probe's wrench to the chaser, the drogue's to the target, or with the compliant
        # mount (docs/physics.md §10.4) to the mounted drogue and none to the target (the
        # bushing carries the load to it).
        if drogue is None:
            entries, drogue_port = [(chaser, "probe_wrench"), (target, "drogue_wrench")], "target_kinematics"
        else:
            entries, drogue_port = [(chaser, "probe_wrench"), (drogue, "drogue_wrench"), (target, None)], f"{DROGUE_BODY}_kinematics"
        order = sorted(((body.floating_velocities_start_in_v(), port) for body, port in entries), key=lambda e: e[0])
        wrenches = builder.AddNamedSystem("applied_wrenches", Multiplexer([6] * len(order)))
        builder.Connect(kinematics.GetOutputPort("chaser_kinematics"), contact.GetInputPort("probe_kinematics"))
        builder.Connect(kinematics.GetOutputPort(drogue_port), contact.GetInputPort("drogue_kinematics"))
        for i, (_, port) in enumerate(order):
            if port is None:
                port = builder.AddNamedSystem("target_no_wrench", ConstantVectorSource(np.zeros(6))).get_output_port()
            else:
                port = contact.GetOutputPort(port)
            builder.Connect(port, wrenches.get_input_port(i))
        extra = []  # Generalized forces of the shaft and the latches, beside the tip's.
        if scenario.probe.shaft is not None:
            shaft_systems = add_shaft_contact(builder, contact_laws(scenario), p, kinematics, order, drogue_port)
            extra.append(shaft_systems[2])
        if scenario.capture is not None:
            latch = add_capture_latch(builder, p.latch, kinematics, drogue_port)
            extra.append(latch_wrenches_port(builder, latch, order))
        if not extra:
            builder.Connect(wrenches.get_output_port(), plant.get_applied_generalized_force_input_port())
        else:
            total = builder.AddNamedSystem("total_wrenches", Adder(1 + len(extra), 6 * len(order)))
            for i, port in enumerate([wrenches.get_output_port(), *extra]):
                builder.Connect(port, total.get_input_port(i))
            builder.Connect(total.get_output_port(), plant.get_applied_generalized_force_input_port())
    else:
        # The flexible probe (docs/physics.md §10): the contact unit's probe carrier is
        # the tip segment; both wrenches enter as spatial forces at the bodies' origins.
        tip = builder.AddNamedSystem("probe_tip_kinematics", BodyKinematics(tip_segment.index()))
        builder.Connect(plant.get_body_poses_output_port(), tip.get_body_poses_input_port())
        builder.Connect(plant.get_body_spatial_velocities_output_port(), tip.get_body_spatial_velocities_input_port())
        builder.Connect(tip.get_kinematics_output_port(), contact.GetInputPort("probe_kinematics"))
        wrenches = builder.AddNamedSystem(
            "applied_wrenches",
            SpatialWrenchApplier((tip_segment.index(), target.index()), names=("probe_wrench", "drogue_wrench")),
        )
        for i, port in enumerate(("probe_wrench", "drogue_wrench")):
            builder.Connect(contact.GetOutputPort(port), wrenches.get_input_port(i))
        builder.Connect(wrenches.get_forces_output_port(), plant.get_applied_spatial_force_input_port())
        builder.Connect(kinematics.GetOutputPort("target_kinematics"), contact.GetInputPort("drogue_kinematics"))
    return contact, shaft_systems, latch


def AddMonitorAndWatchdog(builder: DiagramBuilder, p: NumericalParameters, plant, kinematics, contact):
    """The docking monitor and the physics watchdog (docs/physics.md §5.6)."""
    monitor = builder.AddNamedSystem("docking_monitor", DockingMonitor(p.monitor))
    builder.Connect(plant.get_state_output_port(), kinematics.get_input_port())
    builder.Connect(contact.GetOutputPort("contact_geometry"), monitor.get_contact_geometry_input_port())
    watchdog = builder.AddNamedSystem("physics_watchdog", PhysicsWatchdog(p.watchdog))
    builder.Connect(kinematics.GetOutputPort("chaser_kinematics"), watchdog.get_chaser_kinematics_input_port())
    builder.Connect(kinematics.GetOutputPort("target_kinematics"), watchdog.get_target_kinematics_input_port())
    builder.Connect(contact.GetOutputPort("contact_geometry"), watchdog.get_contact_geometry_input_port())
    return monitor, watchdog


def AddNumericalLoggers(builder: DiagramBuilder, plant, contact, shaft_systems, latch):
    """The loggers of every integrator step: the state, the contact geometry and force,
    and the shaft's and the latches' where they are; returns (NumericalLoggers,
    ShaftContactSystems or None, (latch, its logger) or None)."""
    every_step = {TriggerType.kPerStep, TriggerType.kForced}
    loggers = NumericalLoggers(
        state=LogVectorOutput(plant.get_state_output_port(), builder, publish_triggers=every_step),
        contact_geometry=LogVectorOutput(contact.GetOutputPort("contact_geometry"), builder, publish_triggers=every_step),
        contact_force=LogVectorOutput(contact.GetOutputPort("contact_force"), builder, publish_triggers=every_step),
    )
    for name, logger in zip(NumericalLoggers._fields, loggers):
        logger.set_name(f"{name}_logger")
    builder.ExportOutput(plant.get_state_output_port(), "plant_state")
    builder.ExportOutput(contact.GetOutputPort("contact_geometry"), "contact_geometry")
    builder.ExportOutput(contact.GetOutputPort("contact_force"), "contact_force")
    shaft = None
    if shaft_systems is not None:
        detector, shaft_contact, _ = shaft_systems
        shaft = ShaftContactSystems(
            detector,
            shaft_contact,
            LogVectorOutput(detector.get_contact_geometry_output_port(), builder, publish_triggers=every_step),
            LogVectorOutput(shaft_contact.get_contact_force_output_port(), builder, publish_triggers=every_step),
        )
        shaft.geometry_logger.set_name("shaft_geometry_logger")
        shaft.force_logger.set_name("shaft_force_logger")
    latch_systems = None
    if latch is not None:
        latch_logger = LogVectorOutput(latch.get_latch_output_port(), builder, publish_triggers=every_step)
        latch_logger.set_name("latch_logger")
        latch_systems = (latch, latch_logger)
    return loggers, shaft, latch_systems


def MakeNumericalDiagram(scenario: NumericalScenario) -> NumericalDiagram:
    """Builds the numerical docking diagram, named "numerical_docking", for the
    structure of `scenario` (its contact laws), as a row of steps; every number of the
    scenario (`numerical_parameters`) is a default of the Context, which
    `docksim_drake.run.runner.DockingSim.reset` rewrites.

    Subsystems: "plant", "frame_kinematics", "docking_contact" (the contact unit),
    "applied_wrenches", "docking_monitor", "physics_watchdog" and three loggers that
    record every integrator step.  Exported outputs: plant_state, contact_geometry,
    contact_force."""
    p = numerical_parameters(scenario)
    builder = DiagramBuilder()
    plant, chaser, target, tip_segment, drogue = AddSpacecraftPlant(builder, scenario)
    carried = (chaser, target) if drogue is None else (chaser, target, drogue)
    kinematics = builder.AddNamedSystem("frame_kinematics", frame_kinematics_selector(plant, carried))
    contact, shaft_systems, latch = AddContactForces(builder, scenario, p, plant, (chaser, target, tip_segment, drogue), kinematics)
    monitor, watchdog = AddMonitorAndWatchdog(builder, p, plant, kinematics, contact)
    loggers, shaft, latch_systems = AddNumericalLoggers(builder, plant, contact, shaft_systems, latch)
    diagram = builder.Build()
    diagram.set_name("numerical_docking")
    return NumericalDiagram(diagram, plant, contact, monitor, loggers, watchdog, shaft, latch_systems)


def _wrench_selection(size: int, layout, order) -> np.ndarray:
    """The matrix picking a vector's probe_wrench and drogue_wrench (in `layout`) into
    the free bodies' generalized forces, in the plant's velocity `order` ((start, the
    wrench's name, or None for a body that takes none))."""
    select = np.zeros((6 * len(order), size))
    for i, (_, port) in enumerate(order):
        if port is not None:
            start = layout[port].start
            select[6 * i : 6 * i + 6, start : start + 6] = np.eye(6)
    return select


def add_capture_latch(builder: DiagramBuilder, parameters: np.ndarray, kinematics, drogue_port: str = "target_kinematics") -> CaptureLatch:
    """Adds the CaptureLatch (docs/physics.md §10.3) on the chaser's kinematics and the
    drogue carrier's (`drogue_port`: the target's, or the mounted drogue's)."""
    latch = builder.AddNamedSystem("capture_latch", CaptureLatch(parameters))
    builder.Connect(kinematics.GetOutputPort("chaser_kinematics"), latch.get_probe_kinematics_input_port())
    builder.Connect(kinematics.GetOutputPort(drogue_port), latch.get_drogue_kinematics_input_port())
    return latch


def latch_wrenches_port(builder: DiagramBuilder, latch: CaptureLatch, order):
    gain = builder.AddNamedSystem("latch_wrenches", MatrixGain(_wrench_selection(LATCH_OUTPUT.size, LATCH_OUTPUT, order)))
    builder.Connect(latch.get_latch_output_port(), gain.get_input_port())
    return gain.get_output_port()


def latch_parameters(scenario: NumericalScenario) -> np.ndarray:
    """The CaptureLatch's LATCH_PARAMETERS from the scenario's `capture`: the tip P in
    the chaser C, the drogue D in the target T."""
    c = scenario.capture
    vector = np.concatenate((
        (c.ring_depth, c.ring_radius, c.latch_radius, math.radians(c.ramp_angle_deg), c.preload, c.stiffness, c.friction,
         scenario.contact.transition_velocity, c.retention_stiffness, 1.0 if scenario.stop_on_docking else 0.0),
        X_CP(scenario).translation(),
        pose_vector(drogue_on_carrier(scenario)),
    ))
    assert vector.shape == (LATCH_PARAMETERS.size,)
    return vector


def add_shaft_contact(builder: DiagramBuilder, laws: ContactLaws, p: NumericalParameters, kinematics, order,
                      drogue_port: str = "target_kinematics"):
    """Adds the shaft detector and its contact law (docs/physics.md §10.2) on the
    chaser's kinematics and the drogue carrier's (`drogue_port`).  Returns (detector,
    contact law, the port of their generalized forces in the plant's velocity `order`)."""
    detector = builder.AddNamedSystem("shaft_collision_detector", ShaftCollisionDetector(p.shaft_detector))
    contact = builder.AddNamedSystem("shaft_contact", HuntCrossleyContact(laws, p.shaft_coefficients))
    builder.Connect(kinematics.GetOutputPort("chaser_kinematics"), detector.get_probe_kinematics_input_port())
    builder.Connect(kinematics.GetOutputPort(drogue_port), detector.get_drogue_kinematics_input_port())
    builder.Connect(detector.get_contact_geometry_output_port(), contact.get_contact_geometry_input_port())
    # The shaft's two wrenches, picked from its contact_force into the plant's velocity order.
    shaft_wrenches = builder.AddNamedSystem("shaft_wrenches", MatrixGain(_wrench_selection(CONTACT_FORCE.size, CONTACT_FORCE, order)))
    builder.Connect(contact.get_contact_force_output_port(), shaft_wrenches.get_input_port())
    return detector, contact, shaft_wrenches.get_output_port()
