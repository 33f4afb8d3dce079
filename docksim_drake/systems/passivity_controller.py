"""PassivityController: the `passivity` compensation of the HIL loop."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem, NumericParameterIndex, ValueProducer

from docksim_drake.physics.compensation import passivity_step_into
from docksim_drake.physics.vectors import FRAME_KINEMATICS, POSE_SIZE, VectorLayout, WRENCH_SIZE

PASSIVITY_PARAMETERS = VectorLayout("PassivityParameters", [("X_LS", POSE_SIZE), ("damping_limit", 1)])

# The controller's state: the observer's energy (what the loop injected and the
# controller has not yet dissipated) and the energy the controller has dissipated, [J].
PASSIVITY_STATE = VectorLayout("PassivityState", [("observed_energy", 1), ("dissipated_energy", 1)])


class PassivityController(LeafSystem):
    """A time-domain passivity observer and controller on the wrench fed to the
    simulation (docs/hil_rig.md, "Compensation"; `compensation.passivity_step_into`).

    .. pydrake_system::

        name: PassivityController
        input_ports:
        - measured_wrench_S
        - platform_command
        - hardware_kinematics
        output_ports:
        - wrench_S
        - energy

    ``measured_wrench_S`` is the measured wrench on the drogue at S (WrenchVector, S
    axes) the simulation would receive; ``platform_command`` the platform command
    (FRAME_KINEMATICS in L, before the command latency: the simulation's own relative
    motion); ``hardware_kinematics`` the hexapod's achieved kinematics, delayed by the
    measurement latency so that it is the motion that produced the measured wrench.
    ``wrench_S`` is the wrench the simulation receives, with the controller's damping
    (WrenchVector); ``energy`` is the state (PASSIVITY_STATE).

    Periodic at `period`: each update adds the step's observed energy and takes off what
    the damper dissipated; the output is direct feedthrough of the inputs and the state.
    The sensor pose X_LS and the damping limit are numeric parameters
    (PASSIVITY_PARAMETERS).  Built only for `rig.compensation: passivity`.
    """

    def __init__(self, parameters, period: float):
        super().__init__()
        parameters = np.asarray(parameters, dtype=float)
        if parameters.shape != (PASSIVITY_PARAMETERS.size,):
            raise ValueError(f"PassivityController: {PASSIVITY_PARAMETERS.size} parameters expected, got {parameters.shape}")
        if not period > 0.0:
            raise ValueError(f"PassivityController: the period must be positive, got {period}")
        self._period = float(period)
        self._parameters_index = self.DeclareNumericParameter(BasicVector(parameters))
        self._wrench_input = self.DeclareVectorInputPort("measured_wrench_S", WRENCH_SIZE)
        self._command_input = self.DeclareVectorInputPort("platform_command", FRAME_KINEMATICS.size)
        self._hardware_input = self.DeclareVectorInputPort("hardware_kinematics", FRAME_KINEMATICS.size)
        self._state_index = self.DeclareDiscreteState(PASSIVITY_STATE.size)
        self._step_cache = self.DeclareCacheEntry(
            "passivity_step of this step",
            ValueProducer(allocate=lambda: AbstractValue.Make((None, 0.0, 0.0, 0.0)), calc=self._calc_step),
            prerequisites_of_calc={
                self._wrench_input.ticket(),
                self._command_input.ticket(),
                self._hardware_input.ticket(),
                self.discrete_state_ticket(self._state_index),
                self.numeric_parameter_ticket(NumericParameterIndex(self._parameters_index)),
            },
        )
        self._wrench_output = self.DeclareVectorOutputPort(
            "wrench_S",
            WRENCH_SIZE,
            lambda context, output: output.SetFromVector(np.array(self._step_cache.Eval(context)[0])),
            prerequisites_of_calc={self._step_cache.ticket()},
        )
        self._energy_output = self.DeclareStateOutputPort("energy", self._state_index)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._update)

    def get_measured_wrench_input_port(self):
        return self._wrench_input

    def get_platform_command_input_port(self):
        return self._command_input

    def get_hardware_kinematics_input_port(self):
        return self._hardware_input

    def get_wrench_output_port(self):
        return self._wrench_output

    def get_energy_output_port(self):
        return self._energy_output

    def SetParams(self, context, parameters) -> None:
        """Writes a PASSIVITY_PARAMETERS vector into `context` (this system's)."""
        context.get_mutable_numeric_parameter(self._parameters_index).SetFromVector(np.asarray(parameters, dtype=float))

    def GetParams(self, context) -> np.ndarray:
        """The PASSIVITY_PARAMETERS vector in `context` (this system's)."""
        return context.get_numeric_parameter(self._parameters_index).get_value().copy()

    def _calc_step(self, context, value):
        p = context.get_numeric_parameter(self._parameters_index).get_value()
        energy = context.get_discrete_state(self._state_index).get_value()[0]
        wrench = np.empty(WRENCH_SIZE)
        energy, dissipated, alpha = passivity_step_into(
            wrench,
            self._wrench_input.Eval(context),
            self._command_input.Eval(context),
            self._hardware_input.Eval(context),
            p[0:POSE_SIZE],
            energy,
            self._period,
            p[POSE_SIZE],
        )
        value.set_value((wrench, energy, dissipated, alpha))

    def _update(self, context, discrete_state):
        _, energy, dissipated, _ = self._step_cache.Eval(context)
        total = context.get_discrete_state(self._state_index).get_value()[1] + dissipated
        discrete_state.set_value(self._state_index, np.array([energy, total]))
