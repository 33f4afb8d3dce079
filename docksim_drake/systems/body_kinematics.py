"""BodyKinematics: one body's pose and spatial velocity from a MultibodyPlant's
outputs, as a FRAME_KINEMATICS vector."""

from pydrake.common.value import Value
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialVelocity
from pydrake.systems.framework import LeafSystem

from docksim_drake.physics.vectors import FRAME_KINEMATICS


class BodyKinematics(LeafSystem):
    """The FRAME_KINEMATICS (pose, then spatial velocity, in W) of the body frame of
    one body of a plant, for a body that is not a free body (whose kinematics are a
    slice of the plant's state): the flexible probe's tip segment (docs/physics.md §10).

    .. pydrake_system::

        name: BodyKinematics
        input_ports:
        - body_poses
        - body_spatial_velocities
        output_ports:
        - kinematics

    The inputs are the plant's `get_body_poses_output_port()` and
    `get_body_spatial_velocities_output_port()`; `body_index` (an int) picks the body.
    """

    def __init__(self, body_index: int):
        super().__init__()
        self._body = int(body_index)
        self._poses_input = self.DeclareAbstractInputPort("body_poses", Value([RigidTransform()]))
        self._velocities_input = self.DeclareAbstractInputPort("body_spatial_velocities", Value([SpatialVelocity.Zero()]))
        self._kinematics_output = self.DeclareVectorOutputPort(
            "kinematics",
            FRAME_KINEMATICS.size,
            self._calc_kinematics,
            prerequisites_of_calc={self._poses_input.ticket(), self._velocities_input.ticket()},
        )

    def get_body_poses_input_port(self):
        return self._poses_input

    def get_body_spatial_velocities_input_port(self):
        return self._velocities_input

    def get_kinematics_output_port(self):
        return self._kinematics_output

    def _calc_kinematics(self, context, output):
        X_WB = self._poses_input.Eval(context)[self._body]
        V_WB = self._velocities_input.Eval(context)[self._body]
        out = output.get_mutable_value()
        out[0:4] = X_WB.rotation().ToQuaternion().wxyz()
        out[4:7] = X_WB.translation()
        out[7:13] = V_WB.get_coeffs()
