"""The docking-contact unit: the probe/drogue detector and contact law as one named
subdiagram, for any diagram that can say where the probe tip and the drogue are
(docs/architecture.md, "The contact unit").

    probe_kinematics  ──▶ ┌──────────────────────┐ contact_geometry ┌─────────────────────┐ ──▶ contact_force
    drogue_kinematics ──▶ │ ConeCollisionDetector │ ───────────────▶ │ HuntCrossleyContact │ ──▶ probe_wrench
                          └──────────────────────┘                  └─────────────────────┘ ──▶ drogue_wrench

The inputs are the pose and spatial velocity (FRAME_KINEMATICS) in an inertial frame W
of the frame A that carries the probe-tip centre P and of the frame B that carries the
drogue base D; the numerical model feeds the chaser and target bodies straight from
the plant's state, the HIL rig feeds the hexapod's platform and the sensor frame.  The
outputs are the detector's geometry, the contact law's force, and the wrench on each
carrier about its origin in W (WrenchVector).  Nothing in the unit knows about
spacecraft: body-axis forces and torques are post-processing.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Demultiplexer

from docksim_drake.physics.contact_law import ContactCoefficients, ContactLaws
from docksim_drake.physics.geometry import DrogueProfile
from docksim_drake.physics.relative_kinematics import CONTACT_GEOMETRY, DETECTOR_PARAMETERS
from docksim_drake.systems.cone_collision_detector import ConeCollisionDetector
from docksim_drake.systems.hunt_crossley_contact import CONTACT_FORCE, HuntCrossleyContact
from docksim_drake.physics.vectors import WRENCH_SIZE, pose_vector, rigid_transform


class DockingContactParameters(NamedTuple):
    """Every number of the unit (SI units): what a sweep may change in the Context."""

    profile: DrogueProfile
    tip_radius: float  # R_p [m].
    docking_tolerance: float  # [m].
    p_AP: tuple[float, float, float]  # The tip centre P in its carrier A [m].
    X_BD: RigidTransform  # The drogue frame D in its carrier B.
    coefficients: ContactCoefficients

    def detector_vector(self) -> np.ndarray:
        """The DETECTOR_PARAMETERS vector."""
        return np.concatenate(
            (tuple(self.profile), (self.tip_radius, self.docking_tolerance), tuple(self.p_AP), pose_vector(self.X_BD))
        )


class DockingContact(Diagram):
    """The contact unit, a Diagram named "docking_contact".

    .. pydrake_system::

        name: docking_contact
        input_ports:
        - probe_kinematics
        - drogue_kinematics
        output_ports:
        - contact_geometry
        - contact_force
        - probe_wrench
        - drogue_wrench

    `laws` (the damping and friction laws) decide its structure; `parameters` are the
    defaults of its numeric parameters, which `SetParams` rewrites in a Context.
    """

    def __init__(self, laws: ContactLaws, parameters: DockingContactParameters, name: str = "docking_contact"):
        super().__init__()
        builder = DiagramBuilder()
        self.detector = builder.AddNamedSystem("cone_collision_detector", ConeCollisionDetector(parameters.detector_vector()))
        self.contact = builder.AddNamedSystem("hunt_crossley_contact", HuntCrossleyContact(laws, parameters.coefficients))
        # The two wrenches lead the contact law's output; a C++ demultiplexer exports
        # them with no further Python callback.
        split = builder.AddNamedSystem(
            "wrench_split", Demultiplexer([WRENCH_SIZE, WRENCH_SIZE, CONTACT_FORCE.size - 2 * WRENCH_SIZE])
        )
        builder.Connect(self.detector.get_contact_geometry_output_port(), self.contact.get_contact_geometry_input_port())
        builder.Connect(self.contact.get_contact_force_output_port(), split.get_input_port())
        builder.ExportInput(self.detector.get_probe_kinematics_input_port(), "probe_kinematics")
        builder.ExportInput(self.detector.get_drogue_kinematics_input_port(), "drogue_kinematics")
        builder.ExportOutput(self.detector.get_contact_geometry_output_port(), "contact_geometry")
        builder.ExportOutput(self.contact.get_contact_force_output_port(), "contact_force")
        builder.ExportOutput(split.get_output_port(0), "probe_wrench")
        builder.ExportOutput(split.get_output_port(1), "drogue_wrench")
        builder.BuildInto(self)
        self.set_name(name)
        assert CONTACT_GEOMETRY.size == self.get_output_port(0).size()

    @property
    def laws(self) -> ContactLaws:
        return self.contact.laws

    def SetParams(self, context, parameters: DockingContactParameters) -> None:
        """Writes `parameters` into `context` (the unit's own, as for every system:
        `unit.GetMyMutableContextFromRoot(root_context)`)."""
        self.detector.SetParams(self.GetMutableSubsystemContext(self.detector, context), parameters.detector_vector())
        self.contact.SetParams(self.GetMutableSubsystemContext(self.contact, context), parameters.coefficients)

    def GetParams(self, context) -> DockingContactParameters:
        """The parameters in `context` (the unit's own)."""
        v = self.detector.GetParams(self.GetSubsystemContext(self.detector, context))
        P = DETECTOR_PARAMETERS
        return DockingContactParameters(
            profile=DrogueProfile(*(float(v[P[name]]) for name in DrogueProfile._fields)),
            tip_radius=float(v[P["tip_radius"]]),
            docking_tolerance=float(v[P["docking_tolerance"]]),
            p_AP=tuple(float(x) for x in v[P["p_AP"]]),
            X_BD=rigid_transform(v[P["X_BD"]]),
            coefficients=self.contact.GetParams(self.GetSubsystemContext(self.contact, context)),
        )


def AddDockingContact(builder: DiagramBuilder, laws: ContactLaws, parameters: DockingContactParameters) -> DockingContact:
    """Adds a DockingContact to `builder`; wire it by its port names."""
    return builder.AddSystem(DockingContact(laws, parameters))
