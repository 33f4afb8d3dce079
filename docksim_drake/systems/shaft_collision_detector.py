"""ShaftCollisionDetector: the analytic probe-shaft / drogue-mouth closest-point detector."""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem, NumericParameterIndex

from docksim_drake.physics.relative_kinematics import CONTACT_GEOMETRY
from docksim_drake.physics.shaft_geometry import SHAFT_PARAMETERS, shaft_geometry_into
from docksim_drake.physics.vectors import FRAME_KINEMATICS

__all__ = ["SHAFT_PARAMETERS", "ShaftCollisionDetector"]


class ShaftCollisionDetector(LeafSystem):
    """Finds the closest point of the drogue's mouth annulus (lip and face) to the probe
    shaft's axis, and the relative velocity of the two sides there (docs/physics.md
    §10.2), in the CONTACT_GEOMETRY layout that HuntCrossleyContact reads.

    .. pydrake_system::

        name: ShaftCollisionDetector
        input_ports:
        - probe_kinematics
        - drogue_kinematics
        output_ports:
        - contact_geometry

    The inputs are as the ConeCollisionDetector's: the FRAME_KINEMATICS in W of the
    frames A (carrying the shaft, from p_APb to p_APs) and B (carrying the drogue base
    D at X_BD).  The numbers are one numeric parameter (SHAFT_PARAMETERS).
    """

    def __init__(self, parameters):
        super().__init__()
        parameters = np.asarray(parameters, dtype=float)
        if parameters.shape != (SHAFT_PARAMETERS.size,):
            raise ValueError(f"ShaftCollisionDetector: {SHAFT_PARAMETERS.size} parameters expected, got {parameters.shape}")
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
        return context.get_numeric_parameter(self._parameters_index).get_value()

    def SetParams(self, context, parameters) -> None:
        context.get_mutable_numeric_parameter(self._parameters_index).SetFromVector(np.asarray(parameters, dtype=float))

    def _calc_geometry(self, context, output):
        shaft_geometry_into(
            output.get_mutable_value(),
            context.get_numeric_parameter(self._parameters_index).get_value(),
            self._probe_input.Eval(context),
            self._drogue_input.Eval(context),
        )
