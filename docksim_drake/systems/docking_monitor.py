"""DockingMonitor: ends the simulation when the probe has docked or escaped."""

import math
from typing import NamedTuple

from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem, NumericParameterIndex

from docksim_drake.physics.relative_kinematics import CONTACT_GEOMETRY
from docksim_drake.physics.vectors import VectorLayout

# Codes of the `outcome` output.
RUNNING, DOCKED, ESCAPED = 0, 1, 2
OUTCOME_NAMES = ("running", "docked", "escaped")

MONITOR_PARAMETERS = VectorLayout(
    "DockingMonitorParameters",
    [
        ("escape_x", 1),  # x_D beyond which a probe that has touched has escaped [m].
        ("stop_on_docking", 1),  # 1.0: end the run when docked.
    ],
)


class MonitorParameters(NamedTuple):
    """The DockingMonitor's numbers (SI units)."""

    escape_x: float  # x_D beyond which a probe that has touched has escaped: the mouth plane plus the escape distance [m].
    stop_on_docking: bool  # End the run when docked.

    def vector(self) -> list[float]:
        """The MONITOR_PARAMETERS vector."""
        return [self.escape_x, 1.0 if self.stop_on_docking else 0.0]


_PENETRATION = CONTACT_GEOMETRY["penetration"]
_DOCKED = CONTACT_GEOMETRY["docked"]
_X_D = CONTACT_GEOMETRY["p_DP_D"].start


class DockingMonitor(LeafSystem):
    """Watches the detector and stops the Simulator on docking or escape.

    .. pydrake_system::

        name: DockingMonitor
        input_ports:
        - contact_geometry
        output_ports:
        - outcome

    ``outcome`` is RUNNING, DOCKED or ESCAPED.  The probe has escaped when, after at
    least one contact, its tip centre is beyond the escape plane in front of the mouth
    (x_D > ``escape_x``, the mouth plane plus the scenario's escape distance:
    `MonitorParameters`).  A per-step publish returns
    ``EventStatus.ReachedTermination`` on DOCKED when ``stop_on_docking`` and always on
    ESCAPED, so ``Simulator.AdvanceTo`` returns early.  Whether a contact has happened
    is discrete state (updated every step), not a Python attribute; the escape plane
    and ``stop_on_docking`` are numeric parameters (MONITOR_PARAMETERS).  With a
    ``period`` (a sampled diagram, the HIL rig) both events are periodic instead of
    per-step, so that the Simulator's other stops (a sensor's own sample times) do not
    run them.
    """

    def __init__(self, parameters: MonitorParameters, period: float | None = None):
        super().__init__()
        self._parameters_index = self.DeclareNumericParameter(BasicVector(parameters.vector()))
        self._geometry_input = self.DeclareVectorInputPort("contact_geometry", CONTACT_GEOMETRY.size)
        self._contact_seen_index = self.DeclareDiscreteState(1)
        self._outcome_output = self.DeclareVectorOutputPort(
            "outcome",
            BasicVector(1),
            self._calc_outcome,
            prerequisites_of_calc={
                self._geometry_input.ticket(),
                self.discrete_state_ticket(self._contact_seen_index),
                self.numeric_parameter_ticket(NumericParameterIndex(self._parameters_index)),
            },
        )
        if period is None:
            self.DeclarePerStepDiscreteUpdateEvent(self._update_contact_seen)
            self.DeclarePerStepPublishEvent(self._check_termination)
        else:
            self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update_contact_seen)
            self.DeclarePeriodicPublishEvent(period, 0.0, self._check_termination)

    def SetParams(self, context, parameters: MonitorParameters) -> None:
        """Writes `parameters` into `context` (this system's context)."""
        context.get_mutable_numeric_parameter(self._parameters_index).SetFromVector(parameters.vector())

    def GetParams(self, context) -> MonitorParameters:
        """The parameters in `context` (this system's context)."""
        escape_x, stop = context.get_numeric_parameter(self._parameters_index).get_value()
        return MonitorParameters(float(escape_x), bool(stop > 0.5))

    def get_contact_geometry_input_port(self):
        return self._geometry_input

    def get_outcome_output_port(self):
        return self._outcome_output

    def outcome(self, context) -> int:
        return int(self._outcome_output.Eval(context)[0])

    def _calc_outcome(self, context, output):
        output.SetAtIndex(0, self._outcome_now(context, self._geometry_input.Eval(context)))

    def _outcome_now(self, context, g) -> int:
        seen = context.get_discrete_state(self._contact_seen_index).GetAtIndex(0) > 0.5
        escape_x = context.get_numeric_parameter(self._parameters_index).GetAtIndex(0)
        if g[_DOCKED] > 0.5:
            return DOCKED
        if (seen or g[_PENETRATION] > 0.0) and g[_X_D] > escape_x:
            return ESCAPED
        return RUNNING

    def _update_contact_seen(self, context, discrete_state):
        if self._geometry_input.Eval(context)[_PENETRATION] > 0.0:
            discrete_state.get_mutable_vector(self._contact_seen_index).SetAtIndex(0, 1.0)

    def _check_termination(self, context):
        # Every step: the outcome computed here, not through the output port (one Python
        # callback fewer per step).
        g = self._geometry_input.Eval(context)
        if not math.isfinite(g[_PENETRATION]):
            # A non-finite state never recovers; stop instead of letting error control
            # shrink the next step forever.  (Raised, not EventStatus.Failed, which
            # crashes pydrake 1.51 when the Simulator reports it.)
            raise RuntimeError("the state is no longer finite: the integration diverged")
        code = self._outcome_now(context, g)
        if code == RUNNING:
            return EventStatus.Succeeded()
        stop_on_docking = context.get_numeric_parameter(self._parameters_index).GetAtIndex(1) > 0.5
        if code == ESCAPED or (code == DOCKED and stop_on_docking):
            return EventStatus.ReachedTermination(self, OUTCOME_NAMES[code])
        return EventStatus.Succeeded()
