"""The numerical docking diagram (SPEC §5): two free-floating spacecraft in a continuous
MultibodyPlant, closed through the analytic cone detector and the Hunt-Crossley contact.

    plant.body_poses ─────────────┬──▶ detector ──▶ contact ──▶ plant.applied_spatial_force
    plant.body_spatial_velocities ┼─────────────▶ contact
                                  └─ detector ──▶ monitor (ends the run)
"""

from typing import NamedTuple, Optional

import numpy as np
from pydrake.geometry import Box, Cylinder, Meshcat, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.multibody.tree import FixedOffsetFrame, RigidBody, SpatialInertia, UnitInertia
from pydrake.systems.framework import Diagram, DiagramBuilder, TriggerType
from pydrake.systems.primitives import LogVectorOutput
from pydrake.visualization import AddFrameTriadIllustration

from docksim_drake.contact_law import ContactParameters
from docksim_drake.drogue_mesh import drogue_shape
from docksim_drake.scenario import (
    NumericalScenario,
    Spacecraft,
    X_CP,
    X_TD,
    contact_stiffness,
    drogue_profile,
    initial_state,
)
from docksim_drake.systems.cone_collision_detector import ConeCollisionDetector
from docksim_drake.systems.docking_monitor import DockingMonitor
from docksim_drake.systems.hunt_crossley_contact import HuntCrossleyContact
from docksim_drake.visualization import AddDockingVisualization, docking_cameras

CHASER_COLOR = np.array([0.95, 0.80, 0.10, 1.0])  # Yellow, as thesis Fig. 4.2.
TARGET_COLOR = np.array([0.20, 0.70, 0.25, 1.0])  # Green.
PROBE_COLOR = np.array([0.75, 0.75, 0.78, 1.0])
DROGUE_COLOR = np.array([0.55, 0.62, 0.75, 0.55])  # Aluminium, translucent: the probe shows inside.


def contact_parameters(scenario: NumericalScenario) -> ContactParameters:
    c = scenario.contact
    return ContactParameters(
        stiffness=contact_stiffness(scenario),
        exponent=c.exponent,
        damping_law=c.damping,
        damping_ratio=c.damping_ratio,
        damping_exponent=c.damping_exponent,
        restitution=c.restitution,
        friction_law=c.friction,
        mu_static=c.mu_static,
        mu_dynamic=c.mu_dynamic,
        stiction_velocity=c.stiction_velocity,
        transition_velocity=c.transition_velocity,
        max_penetration=scenario.probe.tip_radius,
    )


def _add_spacecraft(plant: MultibodyPlant, name: str, sc: Spacecraft, color: np.ndarray) -> RigidBody:
    instance = plant.AddModelInstance(name)
    Ixx, Iyy, Izz = sc.inertia
    M_BBo_B = SpatialInertia(
        mass=sc.mass,
        p_PScm_E=np.zeros(3),
        G_SP_E=UnitInertia(Ixx / sc.mass, Iyy / sc.mass, Izz / sc.mass),
    )
    body = plant.AddRigidBody(name, instance, M_BBo_B)
    side = 2.0 * sc.half_side
    plant.RegisterVisualGeometry(body, RigidTransform(), Box(side, side, side), f"{name}_body", color)
    return body


def add_spacecraft_pair(plant: MultibodyPlant, scenario: NumericalScenario):
    """Adds the chaser (C, F1) and target (T, F4) free bodies and the fixed frames
    probe_base (Pb, F2), probe_tip (P, F3) and drogue_base (D, F5).  Visual geometry
    only: the plant registers no collision geometry, so it adds no contact of its own."""
    chaser = _add_spacecraft(plant, "chaser", scenario.chaser, CHASER_COLOR)
    target = _add_spacecraft(plant, "target", scenario.target, TARGET_COLOR)
    probe = scenario.probe
    X_CPb = RigidTransform([probe.base_offset, 0.0, 0.0])
    plant.AddFrame(FixedOffsetFrame("probe_base", chaser.body_frame(), X_CPb))
    plant.AddFrame(FixedOffsetFrame("probe_tip", chaser.body_frame(), X_CP(scenario)))
    plant.AddFrame(FixedOffsetFrame("drogue_base", target.body_frame(), X_TD(scenario)))
    # The probe: a rod from the chaser's face to the tip, ending in the hemisphere.
    rod_start = scenario.chaser.half_side
    rod_end = probe.base_offset + probe.length
    if rod_end > rod_start:
        plant.RegisterVisualGeometry(
            chaser,
            RigidTransform(RotationMatrix.MakeYRotation(np.pi / 2), [(rod_start + rod_end) / 2, 0.0, 0.0]),
            Cylinder(0.6 * probe.tip_radius, rod_end - rod_start),
            "probe_rod",
            PROBE_COLOR,
        )
    plant.RegisterVisualGeometry(chaser, X_CP(scenario), Sphere(probe.tip_radius), "probe_tip", PROBE_COLOR)
    # The drogue: the mesh of its SPEC §3 profile (models/drogue.obj), at F5.
    plant.RegisterVisualGeometry(target, X_TD(scenario), drogue_shape(drogue_profile(scenario)), "drogue", DROGUE_COLOR)
    return chaser, target


def add_frame_triads(plant: MultibodyPlant, scene_graph, scenario: NumericalScenario) -> None:
    """Triads (x red, y green, z blue) at F1 chaser, F2 probe_base, F3 probe_tip,
    F4 target and F5 drogue_base; the body triads stick out of their cubes."""
    small = 0.08  # [m]
    for frame_name, length, radius in (
        ("chaser", 1.35 * scenario.chaser.half_side, 0.012),  # Its x axis runs inside the probe rod.
        ("probe_base", small, 0.002),
        ("probe_tip", small, 0.002),
        ("target", 1.25 * scenario.target.half_side, 0.004),  # Its x axis runs along the drogue axis.
        ("drogue_base", small, 0.002),
    ):
        frame = plant.GetBodyByName(frame_name).body_frame() if plant.HasBodyNamed(frame_name) else plant.GetFrameByName(frame_name)
        AddFrameTriadIllustration(
            scene_graph=scene_graph, plant=plant, frame=frame, length=length, radius=radius, opacity=1.0, name=frame_name
        )


class NumericalLoggers(NamedTuple):
    state: object  # VectorLogSink of the plant state, every step.
    contact_info: object  # VectorLogSink of HuntCrossleyContact.contact_info, every step.
    contact_geometry: object  # VectorLogSink of ConeCollisionDetector.contact_geometry, every step.


def MakeNumericalDiagram(
    scenario: NumericalScenario, meshcat: Optional[Meshcat] = None
) -> tuple[Diagram, NumericalLoggers]:
    """Builds the numerical docking diagram, named "numerical_docking".

    Its subsystems are named "plant", "scene_graph", "cone_collision_detector",
    "hunt_crossley_contact" and "docking_monitor"; the loggers record every
    integrator step.  Exported outputs: plant_state, contact_geometry, contact_info.
    """
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    plant.set_name("plant")
    chaser, target = add_spacecraft_pair(plant, scenario)
    add_frame_triads(plant, scene_graph, scenario)
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
    plant.Finalize()

    detector = builder.AddNamedSystem(
        "cone_collision_detector",
        ConeCollisionDetector(
            profile=drogue_profile(scenario),
            tip_radius=scenario.probe.tip_radius,
            docking_tolerance=scenario.contact.docking_tolerance,
            probe_body_index=chaser.index(),
            X_BP=X_CP(scenario),
            drogue_body_index=target.index(),
            X_BD=X_TD(scenario),
        ),
    )
    contact = builder.AddNamedSystem(
        "hunt_crossley_contact",
        HuntCrossleyContact(contact_parameters(scenario), chaser.index(), target.index()),
    )
    monitor = builder.AddNamedSystem(
        "docking_monitor",
        DockingMonitor(
            mouth_x=drogue_profile(scenario).depth,
            escape_distance=scenario.escape_distance,
            stop_on_docking=scenario.stop_on_docking,
        ),
    )
    builder.Connect(plant.get_body_poses_output_port(), detector.get_body_poses_input_port())
    builder.Connect(detector.get_contact_geometry_output_port(), contact.get_contact_geometry_input_port())
    builder.Connect(plant.get_body_poses_output_port(), contact.get_body_poses_input_port())
    builder.Connect(
        plant.get_body_spatial_velocities_output_port(), contact.get_body_spatial_velocities_input_port()
    )
    builder.Connect(contact.get_spatial_forces_output_port(), plant.get_applied_spatial_force_input_port())
    builder.Connect(detector.get_contact_geometry_output_port(), monitor.get_contact_geometry_input_port())

    every_step = {TriggerType.kPerStep, TriggerType.kForced}
    loggers = NumericalLoggers(
        state=LogVectorOutput(plant.get_state_output_port(), builder, publish_triggers=every_step),
        contact_info=LogVectorOutput(
            contact.get_contact_info_output_port(), builder, publish_triggers=every_step
        ),
        contact_geometry=LogVectorOutput(
            detector.get_contact_geometry_output_port(), builder, publish_triggers=every_step
        ),
    )
    loggers.state.set_name("state_logger")
    loggers.contact_info.set_name("contact_info_logger")
    loggers.contact_geometry.set_name("contact_geometry_logger")
    builder.ExportOutput(plant.get_state_output_port(), "plant_state")
    builder.ExportOutput(detector.get_contact_geometry_output_port(), "contact_geometry")
    builder.ExportOutput(contact.get_contact_info_output_port(), "contact_info")

    if meshcat is not None:
        s0 = initial_state(scenario)
        AddDockingVisualization(
            builder,
            scene_graph,
            meshcat,
            body_poses_port=plant.get_body_poses_output_port(),
            contact_geometry_port=detector.get_contact_geometry_output_port(),
            contact_info_port=contact.get_contact_info_output_port(),
            chaser_body_index=chaser.index(),
            target_body_index=target.index(),
            p_CP=X_CP(scenario).translation(),
            duration=scenario.duration,
            cameras=docking_cameras(
                s0.X_WT @ X_TD(scenario), drogue_profile(scenario).depth, s0.X_WC.translation(), s0.X_WT.translation()
            ),
        )

    diagram = builder.Build()
    diagram.set_name("numerical_docking")
    return diagram, loggers
