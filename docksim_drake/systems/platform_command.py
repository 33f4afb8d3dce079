"""PlatformCommand: the hexapod's platform command from the simulated spacecraft."""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem, NumericParameterIndex

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import ValueProducer

from docksim_drake.physics.compensation import predicted_command_into
from docksim_drake.physics.rig_kinematics import (
    PLATFORM_COMMAND,
    PLATFORM_COMMAND_PARAMETERS,
    platform_command,
    platform_command_into,
)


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

    With `predict` (the `prediction` compensation, docs/hil_rig.md "Compensation") the
    command is led by its twist, acceleration and jerk (`compensation.predicted_command_into`, with
    the leads (c₁ [s], c₂ [s²], c₃ [s³]) of `compensation.prediction_leads` a second
    numeric parameter, `SetLeads`).  The acceleration and the jerk are the backward
    differences of the twists of the last two loop periods (the acceleration carried on
    by half a period with the jerk, to the present), so the system is then periodic at
    `period` with those two twists as its state.
    """

    def __init__(
        self, parameters, chaser: tuple[int, int], target: tuple[int, int], state_size: int, predict: bool = False, period: float = 0.0
    ):
        super().__init__()
        if len(parameters) != PLATFORM_COMMAND_PARAMETERS.size:
            raise ValueError(f"PlatformCommand: {PLATFORM_COMMAND_PARAMETERS.size} parameters expected, got {len(parameters)}")
        self._chaser, self._target = tuple(chaser), tuple(target)
        self._parameters_index = self.DeclareNumericParameter(BasicVector(np.asarray(parameters, dtype=float)))
        self._state_input = self.DeclareVectorInputPort("plant_state", state_size)
        prerequisites = {self._state_input.ticket(), self.numeric_parameter_ticket(NumericParameterIndex(self._parameters_index))}
        self._leads_index = None
        if predict:
            if not period > 0.0:
                raise ValueError(f"PlatformCommand: prediction needs the loop period, got {period}")
            self._period = float(period)
            self._leads_index = self.DeclareNumericParameter(BasicVector([0.0, 0.0, 0.0]))
            self._twist_index = self.DeclareDiscreteState(12)  # The simulated twists at the last two updates.
            self._simulated_cache = self.DeclareCacheEntry(
                "the command without prediction",
                ValueProducer(allocate=lambda: AbstractValue.Make(()), calc=self._calc_simulated),
                prerequisites_of_calc=set(prerequisites),
            )
            prerequisites = {
                self._simulated_cache.ticket(),
                self.discrete_state_ticket(self._twist_index),
                self.numeric_parameter_ticket(NumericParameterIndex(self._leads_index)),
            }
            self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._store_twist)
        self._command_output = self.DeclareVectorOutputPort(
            "platform_command",
            PLATFORM_COMMAND.size,
            self._calc_predicted if predict else self._calc_command,
            prerequisites_of_calc=prerequisites,
        )

    def get_plant_state_input_port(self):
        return self._state_input

    def get_platform_command_output_port(self):
        return self._command_output

    def SetParams(self, context, parameters) -> None:
        """Writes a PLATFORM_COMMAND_PARAMETERS vector into `context` (this system's)."""
        context.get_mutable_numeric_parameter(self._parameters_index).SetFromVector(np.asarray(parameters, dtype=float))

    def GetParams(self, context) -> np.ndarray:
        """The PLATFORM_COMMAND_PARAMETERS vector in `context` (this system's)."""
        return context.get_numeric_parameter(self._parameters_index).get_value().copy()

    def SetLeads(self, context, leads) -> None:
        """Writes the prediction's leads (c₁ [s], c₂ [s²], c₃ [s³]) into `context` (this
        system's; `predict` only)."""
        if self._leads_index is None:
            raise ValueError("PlatformCommand.SetLeads: built without predict")
        context.get_mutable_numeric_parameter(self._leads_index).SetFromVector(np.asarray(leads, dtype=float))

    def SetInitialTwist(self, context) -> None:
        """Starts the prediction's memory with the simulated twist now, as if it had not
        changed (no acceleration at the first steps); `predict` only."""
        twist = np.array(self._simulated_cache.Eval(context)[7:13])
        context.SetDiscreteState(self._twist_index, np.concatenate((twist, twist)))

    def _calc_simulated(self, context, value):
        value.set_value(
            platform_command(
                context.get_numeric_parameter(self._parameters_index).get_value().tolist(),
                self._state_input.Eval(context).tolist(),
                self._chaser,
                self._target,
            )
        )

    def _calc_predicted(self, context, output):
        predicted_command_into(
            output.get_mutable_value(),
            np.array(self._simulated_cache.Eval(context)),
            context.get_discrete_state(self._twist_index).get_value(),
            context.get_numeric_parameter(self._leads_index).get_value(),
            self._period,
        )

    def _store_twist(self, context, discrete_state):
        history = context.get_discrete_state(self._twist_index).get_value()
        discrete_state.set_value(self._twist_index, np.concatenate((self._simulated_cache.Eval(context)[7:13], history[0:6])))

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
