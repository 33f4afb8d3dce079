"""FixedFrame: the kinematics of a frame fixed in the inertial frame (the rig's sensor frame)."""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem, NumericParameterIndex

from docksim_drake.physics.vectors import FRAME_KINEMATICS, POSE_SIZE, VELOCITY_SIZE


class FixedFrame(LeafSystem):
    """Outputs the FRAME_KINEMATICS of a frame at rest at the pose `X_WF` (a PoseVector,
    a numeric parameter), e.g. the HIL rig's sensor frame S in the lab.

    .. pydrake_system::

        name: FixedFrame
        output_ports:
        - frame_kinematics

    Unlike Drake's ConstantVectorSource, whose output depends on time (as every source's
    does by default), the output depends on the parameter only: it is computed once per
    Context, and nothing downstream is evaluated again when the Simulator sets the time.
    """

    def __init__(self, X_WF):
        super().__init__()
        if len(X_WF) != POSE_SIZE:
            raise ValueError(f"FixedFrame: the pose must be a {POSE_SIZE}-vector, got {len(X_WF)}")
        self._pose_index = self.DeclareNumericParameter(BasicVector(np.asarray(X_WF, dtype=float)))
        self._output = self.DeclareVectorOutputPort(
            "frame_kinematics",
            FRAME_KINEMATICS.size,
            self._calc,
            prerequisites_of_calc={self.numeric_parameter_ticket(NumericParameterIndex(self._pose_index))},
        )

    def get_frame_kinematics_output_port(self):
        return self._output

    def SetParams(self, context, X_WF) -> None:
        """Writes the frame's pose (a PoseVector) into `context` (this system's)."""
        context.get_mutable_numeric_parameter(self._pose_index).SetFromVector(np.asarray(X_WF, dtype=float))

    def GetParams(self, context) -> np.ndarray:
        """The frame's pose (a PoseVector) in `context` (this system's)."""
        return context.get_numeric_parameter(self._pose_index).get_value().copy()

    def _calc(self, context, output):
        output.SetFromVector(np.concatenate((context.get_numeric_parameter(self._pose_index).get_value(), np.zeros(VELOCITY_SIZE))))
