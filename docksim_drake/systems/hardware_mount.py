"""HardwareMount: the HIL rig's compliant drogue mount (docs/physics.md §10.4, "On the
rig"; the arithmetic in physics/hardware_mount.py)."""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem, NumericParameterIndex

from docksim_drake.physics.hardware_mount import (
    MOUNT_PARAMETERS,
    MOUNT_STATE,
    mount_drogue_kinematics_into,
    mount_update_into,
    mount_wrench_into,
)
from docksim_drake.physics.vectors import FRAME_KINEMATICS, WRENCH_SIZE

__all__ = ["MOUNT_PARAMETERS", "MOUNT_STATE", "HardwareMount"]


class HardwareMount(LeafSystem):
    """The hardware drogue on its spring-damper to the sensor, one loop period a step.

    .. pydrake_system::

        name: HardwareMount
        input_ports:
        - drogue_wrench
        output_ports:
        - drogue_kinematics
        - mount_wrench

    ``drogue_wrench`` is the contact unit's wrench on the drogue (about the deflected
    drogue frame D', in L: [τ, f]); ``drogue_kinematics`` the FRAME_KINEMATICS of D' in
    L, the contact unit's drogue carrier; ``mount_wrench`` the mount's wrench on the
    sensor about S, in L, what the F/T sensor measures.  Both outputs are functions of
    the state alone (MOUNT_STATE: the deflection and its rate, discrete state updated at
    the loop period), so the contact of a step sees the drogue where the mount held it
    and moves it for the next.  The numbers are one numeric parameter (MOUNT_PARAMETERS).
    """

    def __init__(self, period: float, parameters):
        super().__init__()
        parameters = np.asarray(parameters, dtype=float)
        if parameters.shape != (MOUNT_PARAMETERS.size,):
            raise ValueError(f"HardwareMount: {MOUNT_PARAMETERS.size} parameters expected, got {parameters.shape}")
        self._period = float(period)
        self._parameters_index = self.DeclareNumericParameter(BasicVector(parameters))
        self._wrench_input = self.DeclareVectorInputPort("drogue_wrench", WRENCH_SIZE)
        self._state_index = self.DeclareDiscreteState(MOUNT_STATE.size)
        prerequisites = {
            self.discrete_state_ticket(self._state_index),
            self.numeric_parameter_ticket(NumericParameterIndex(self._parameters_index)),
        }
        self._kinematics_output = self.DeclareVectorOutputPort(
            "drogue_kinematics", FRAME_KINEMATICS.size, self._calc_kinematics, prerequisites_of_calc=prerequisites
        )
        self._wrench_output = self.DeclareVectorOutputPort("mount_wrench", WRENCH_SIZE, self._calc_wrench, prerequisites_of_calc=prerequisites)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._update)

    def get_drogue_wrench_input_port(self):
        return self._wrench_input

    def get_drogue_kinematics_output_port(self):
        return self._kinematics_output

    def get_mount_wrench_output_port(self):
        return self._wrench_output

    def GetParams(self, context) -> np.ndarray:
        return context.get_numeric_parameter(self._parameters_index).get_value()

    def SetParams(self, context, parameters) -> None:
        """Writes MOUNT_PARAMETERS into `context` (this system's)."""
        context.get_mutable_numeric_parameter(self._parameters_index).SetFromVector(np.asarray(parameters, dtype=float))

    def SetInitialState(self, context, state=None) -> None:
        """The mount relaxed and at rest (or `state`, MOUNT_STATE)."""
        context.SetDiscreteState(self._state_index, np.zeros(MOUNT_STATE.size) if state is None else np.asarray(state, dtype=float))

    def _state(self, context):
        return context.get_discrete_state(self._state_index).get_value()

    def _calc_kinematics(self, context, output):
        mount_drogue_kinematics_into(output.get_mutable_value(), self._state(context), self.GetParams(context))

    def _calc_wrench(self, context, output):
        mount_wrench_into(output.get_mutable_value(), self._state(context), self.GetParams(context))

    def _update(self, context, discrete_state):
        new = discrete_state.get_mutable_vector(self._state_index).get_mutable_value()
        mount_update_into(new, self._state(context), self._wrench_input.Eval(context), self.GetParams(context), self._period)
