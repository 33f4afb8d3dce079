"""ConeCollisionDetector: the analytic probe-tip / drogue closest-point detector."""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem, NumericParameterIndex

from docksim_drake.physics.relative_kinematics import CONTACT_GEOMETRY, DETECTOR_PARAMETERS, contact_geometry_into
from docksim_drake.physics.vectors import FRAME_KINEMATICS

__all__ = ["CONTACT_GEOMETRY", "DETECTOR_PARAMETERS", "ConeCollisionDetector"]


class ConeCollisionDetector(LeafSystem):
    """Finds the closest drogue-surface point to the probe-tip centre, and the relative
    velocity of the two sides there (docs/physics.md, "Drogue geometry").

    .. pydrake_system::

        name: ConeCollisionDetector
        input_ports:
        - probe_kinematics
        - drogue_kinematics
        output_ports:
        - contact_geometry

    ``probe_kinematics`` and ``drogue_kinematics`` are the pose and spatial velocity in
    an inertial frame W (FRAME_KINEMATICS) of the frames A and B that carry the probe tip
    P (at p_AP) and the drogue base D (at X_BD).  ``contact_geometry`` is laid out as
    CONTACT_GEOMETRY.  The drogue profile, the tip radius, the docking tolerance, p_AP
    and X_BD are one numeric parameter vector (DETECTOR_PARAMETERS), so that a sweep
    changes them in the Context; `parameters` are its defaults.
    """

    def __init__(self, parameters):
        super().__init__()
        parameters = np.asarray(parameters, dtype=float)
        if parameters.shape != (DETECTOR_PARAMETERS.size,):
            raise ValueError(f"ConeCollisionDetector: {DETECTOR_PARAMETERS.size} parameters expected, got {parameters.shape}")
        self._parameters_index = self.DeclareNumericParameter(BasicVector(parameters))
        self._probe_input = self.DeclareVectorInputPort("probe_kinematics", FRAME_KINEMATICS.size)
        self._drogue_input = self.DeclareVectorInputPort("drogue_kinematics", FRAME_KINEMATICS.size)
        self._geometry_output = self.DeclareVectorOutputPort(
            "contact_geometry",
            CONTACT_GEOMETRY.size,
            self._calc_geometry,
            prerequisites_of_calc={
                self._probe_input.ticket(),
                self._drogue_input.ticket(),
                self.numeric_parameter_ticket(NumericParameterIndex(self._parameters_index)),
            },
        )

    def get_probe_kinematics_input_port(self):
        return self._probe_input

    def get_drogue_kinematics_input_port(self):
        return self._drogue_input

    def get_contact_geometry_output_port(self):
        return self._geometry_output

    def GetParams(self, context) -> np.ndarray:
        """The DETECTOR_PARAMETERS vector in `context` (this system's context)."""
        return context.get_numeric_parameter(self._parameters_index).get_value()

    def SetParams(self, context, parameters) -> None:
        """Writes a DETECTOR_PARAMETERS vector into `context` (this system's context)."""
        context.get_mutable_numeric_parameter(self._parameters_index).SetFromVector(np.asarray(parameters, dtype=float))

    def _calc_geometry(self, context, output):
        # Hot path (every derivative evaluation): one compiled call, written in place.
        contact_geometry_into(
            output.get_mutable_value(),
            context.get_numeric_parameter(self._parameters_index).get_value(),
            self._probe_input.Eval(context),
            self._drogue_input.Eval(context),
        )
