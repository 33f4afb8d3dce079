"""CaptureLatch: the soft-capture latches at the drogue's capture ring."""

import numpy as np
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem, NumericParameterIndex

from docksim_drake.physics.latch import LATCH_OUTPUT, LATCH_PARAMETERS, latch_into
from docksim_drake.physics.vectors import FRAME_KINEMATICS

__all__ = ["LATCH_OUTPUT", "LATCH_PARAMETERS", "CaptureLatch"]

_X_DP = LATCH_OUTPUT["x_DP"]
_RING_DEPTH = LATCH_PARAMETERS["ring_depth"]
_STOP = LATCH_PARAMETERS["stop_on_capture"]


class CaptureLatch(LeafSystem):
    """The latches on the probe head against the capture ring (docs/physics.md §10.3):
    their axial force on the probe and the drogue, and whether they have closed.

    .. pydrake_system::

        name: CaptureLatch
        input_ports:
        - probe_kinematics
        - drogue_kinematics
        output_ports:
        - latch

    The inputs are the contact unit's (FRAME_KINEMATICS of the carriers A and B in W);
    ``latch`` is LATCH_OUTPUT.  The latch-closed state is discrete state
    [latched, time of latching] in the Context, set by a per-step update once the tip
    centre is past the ring; a per-step publish ends the simulation then
    (``EventStatus.ReachedTermination``) when ``stop_on_capture`` is set.  With a
    ``period`` (a sampled diagram, the HIL rig) both events are periodic instead, at the
    loop samples only, as the DockingMonitor's.  The numbers are one numeric parameter
    (LATCH_PARAMETERS).
    """

    def __init__(self, parameters, period: float | None = None):
        super().__init__()
        parameters = np.asarray(parameters, dtype=float)
        if parameters.shape != (LATCH_PARAMETERS.size,):
            raise ValueError(f"CaptureLatch: {LATCH_PARAMETERS.size} parameters expected, got {parameters.shape}")
        self._parameters_index = self.DeclareNumericParameter(BasicVector(parameters))
        self._probe_input = self.DeclareVectorInputPort("probe_kinematics", FRAME_KINEMATICS.size)
        self._drogue_input = self.DeclareVectorInputPort("drogue_kinematics", FRAME_KINEMATICS.size)
        self._state_index = self.DeclareDiscreteState([0.0, np.nan])
        self._latch_output = self.DeclareVectorOutputPort(
            "latch",
            LATCH_OUTPUT.size,
            self._calc_latch,
            prerequisites_of_calc={
                self._probe_input.ticket(),
                self._drogue_input.ticket(),
                self.discrete_state_ticket(self._state_index),
                self.numeric_parameter_ticket(NumericParameterIndex(self._parameters_index)),
            },
        )
        if period is None:
            self.DeclarePerStepDiscreteUpdateEvent(self._update)
            self.DeclarePerStepPublishEvent(self._check)
        else:
            self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
            self.DeclarePeriodicPublishEvent(period, 0.0, self._check)

    def get_probe_kinematics_input_port(self):
        return self._probe_input

    def get_drogue_kinematics_input_port(self):
        return self._drogue_input

    def get_latch_output_port(self):
        return self._latch_output

    def SetParams(self, context, parameters) -> None:
        context.get_mutable_numeric_parameter(self._parameters_index).SetFromVector(np.asarray(parameters, dtype=float))

    def GetParams(self, context) -> np.ndarray:
        """The LATCH_PARAMETERS vector in `context` (this system's)."""
        return context.get_numeric_parameter(self._parameters_index).get_value().copy()

    def latched(self, context) -> tuple[bool, float]:
        """(latched, time of latching [s] or nan) in `context` (this system's)."""
        latched, time = context.get_discrete_state(self._state_index).get_value()
        return bool(latched > 0.5), float(time)

    def _calc_latch(self, context, output):
        latch_into(
            output.get_mutable_value(),
            context.get_numeric_parameter(self._parameters_index).get_value(),
            context.get_discrete_state(self._state_index).get_value()[0],
            self._probe_input.Eval(context),
            self._drogue_input.Eval(context),
        )

    def _passed(self, context) -> bool:
        p = context.get_numeric_parameter(self._parameters_index).get_value()
        return self._latch_output.Eval(context)[_X_DP] < p[_RING_DEPTH]

    def _update(self, context, discrete_state):
        state = context.get_discrete_state(self._state_index).get_value()
        if state[0] < 0.5 and self._passed(context):
            discrete_state.get_mutable_vector(self._state_index).SetFromVector([1.0, context.get_time()])
        return EventStatus.Succeeded()

    def _check(self, context):
        p = context.get_numeric_parameter(self._parameters_index).get_value()
        if p[_STOP] > 0.5 and (context.get_discrete_state(self._state_index).get_value()[0] > 0.5 or self._passed(context)):
            return EventStatus.ReachedTermination(self, "latched")
        return EventStatus.DidNothing()
