"""MeasuredWrenchApplier: the sensor's measured wrench, applied to the simulated spacecraft."""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem, NumericParameterIndex

from docksim_drake.physics.rig_kinematics import sensor_wrench_into
from docksim_drake.physics.vectors import POSE_SIZE, WRENCH_SIZE


class MeasuredWrenchApplier(LeafSystem):
    """Applies the wrench the F/T sensor measures at S to the two simulated bodies: on the
    target at S, its negative on the chaser at the same point (docs/physics.md §6), as
    their generalized forces.

    .. pydrake_system::

        name: MeasuredWrenchApplier
        input_ports:
        - measured_wrench_S
        - plant_state
        output_ports:
        - generalized_force

    ``measured_wrench_S`` is the wrench on the drogue at S in S axes (WrenchVector);
    ``plant_state`` the spacecraft plant's state, in which the chaser's and target's
    (position, velocity) start at `chaser` and `target` (indices in the state; the plant
    has `num_positions` positions); ``generalized_force`` the plant's applied generalized
    force, in its velocity order.  X_TS, the sensor frame in the target, is a numeric
    parameter (a PoseVector).
    """

    def __init__(self, X_TS, chaser: tuple[int, int], target: tuple[int, int], num_positions: int, num_velocities: int):
        super().__init__()
        if len(X_TS) != POSE_SIZE:
            raise ValueError(f"MeasuredWrenchApplier: X_TS must be a {POSE_SIZE}-vector, got {len(X_TS)}")
        self._chaser, self._target = tuple(chaser), tuple(target)
        self._v_chaser = chaser[1] - num_positions
        self._v_target = target[1] - num_positions
        self._X_TS_index = self.DeclareNumericParameter(BasicVector(np.asarray(X_TS, dtype=float)))
        self._wrench_input = self.DeclareVectorInputPort("measured_wrench_S", WRENCH_SIZE)
        self._state_input = self.DeclareVectorInputPort("plant_state", num_positions + num_velocities)
        self._force_output = self.DeclareVectorOutputPort(
            "generalized_force",
            num_velocities,
            self._calc_force,
            prerequisites_of_calc={
                self._wrench_input.ticket(),
                self._state_input.ticket(),
                self.numeric_parameter_ticket(NumericParameterIndex(self._X_TS_index)),
            },
        )

    def get_measured_wrench_input_port(self):
        return self._wrench_input

    def get_plant_state_input_port(self):
        return self._state_input

    def get_generalized_force_output_port(self):
        return self._force_output

    def SetParams(self, context, X_TS) -> None:
        """Writes X_TS (a PoseVector) into `context` (this system's)."""
        context.get_mutable_numeric_parameter(self._X_TS_index).SetFromVector(np.asarray(X_TS, dtype=float))

    def GetParams(self, context) -> np.ndarray:
        """X_TS (a PoseVector) in `context` (this system's)."""
        return context.get_numeric_parameter(self._X_TS_index).get_value().copy()

    def _calc_force(self, context, output):
        # Hot path (every loop step): one compiled call, written in place.
        sensor_wrench_into(
            output.get_mutable_value(),
            context.get_numeric_parameter(self._X_TS_index).get_value(),
            self._wrench_input.Eval(context),
            self._state_input.Eval(context),
            self._chaser[0],
            self._target[0],
            self._v_chaser,
            self._v_target,
        )
