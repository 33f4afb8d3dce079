"""PlatformCommand: the hexapod's platform command from the simulated spacecraft."""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem, NumericParameterIndex

from docksim_drake.rig_kinematics import PLATFORM_COMMAND, PLATFORM_COMMAND_PARAMETERS, platform_command_into


class PlatformCommand(LeafSystem):
    """The commanded platform pose and twist that make the rig's probe tip follow the
    simulated one (docs/physics.md §6): X_LPl = X_LD · X_DP · X_PlP⁻¹.

    .. pydrake_system::

        name: PlatformCommand
        input_ports:
        - plant_state
        output_ports:
        - platform_command

    ``plant_state`` is the spacecraft plant's state; the chaser's and the target's
    (position, velocity) start indices in it are `chaser` and `target`.
    ``platform_command`` is laid out as rig_kinematics.PLATFORM_COMMAND: the
    FRAME_KINEMATICS of the commanded platform in the lab L.
    p_CP, X_TD, X_LD and X_PlP are one numeric parameter vector
    (PLATFORM_COMMAND_PARAMETERS), `parameters` its defaults.
    """

    def __init__(self, parameters, chaser: tuple[int, int], target: tuple[int, int], state_size: int):
        super().__init__()
        if len(parameters) != PLATFORM_COMMAND_PARAMETERS.size:
            raise ValueError(f"PlatformCommand: {PLATFORM_COMMAND_PARAMETERS.size} parameters expected, got {len(parameters)}")
        self._chaser, self._target = tuple(chaser), tuple(target)
        self._parameters_index = self.DeclareNumericParameter(BasicVector(np.asarray(parameters, dtype=float)))
        self._state_input = self.DeclareVectorInputPort("plant_state", state_size)
        self._command_output = self.DeclareVectorOutputPort(
            "platform_command",
            PLATFORM_COMMAND.size,
            self._calc_command,
            prerequisites_of_calc={
                self._state_input.ticket(),
                self.numeric_parameter_ticket(NumericParameterIndex(self._parameters_index)),
            },
        )

    def get_plant_state_input_port(self):
        return self._state_input

    def get_platform_command_output_port(self):
        return self._command_output

    def SetParameters(self, context, parameters) -> None:
        """Writes a PLATFORM_COMMAND_PARAMETERS vector into `context` (this system's)."""
        context.get_mutable_numeric_parameter(self._parameters_index).SetFromVector(np.asarray(parameters, dtype=float))

    def _calc_command(self, context, output):
        # Hot path (every loop step): one compiled call, written in place.
        platform_command_into(
            output.get_mutable_value(),
            context.get_numeric_parameter(self._parameters_index).get_value(),
            self._state_input.Eval(context),
            self._chaser[0],
            self._chaser[1],
            self._target[0],
            self._target[1],
        )
