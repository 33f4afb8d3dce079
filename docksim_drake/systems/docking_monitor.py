"""DockingMonitor: ends the simulation when the probe has docked or escaped."""

import math

from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from docksim_drake.systems.cone_collision_detector import GEOMETRY, GEOMETRY_SIZE

# Codes of the `outcome` output.
RUNNING, DOCKED, ESCAPED = 0, 1, 2
OUTCOME_NAMES = ("running", "docked", "escaped")


class DockingMonitor(LeafSystem):
    """Watches the detector and stops the Simulator on docking or escape.

    .. pydrake_system::

        name: DockingMonitor
        input_ports:
        - contact_geometry
        output_ports:
        - outcome

    ``outcome`` is RUNNING, DOCKED or ESCAPED.  The probe has escaped when, after at
    least one contact, its tip centre is more than ``escape_distance`` in front of the
    mouth plane (x_D > ``mouth_x`` + ``escape_distance``).  A per-step publish returns
    ``EventStatus.ReachedTermination`` on DOCKED when ``stop_on_docking`` and always on
    ESCAPED, so ``Simulator.AdvanceTo`` returns early.  Whether a contact has happened
    is discrete state (updated every step), not a Python attribute.
    """

    def __init__(self, mouth_x: float, escape_distance: float, stop_on_docking: bool = True):
        super().__init__()
        self._escape_x = mouth_x + escape_distance
        self._stop_on_docking = stop_on_docking
        self._geometry_input = self.DeclareVectorInputPort("contact_geometry", GEOMETRY_SIZE)
        self._contact_seen_index = self.DeclareDiscreteState(1)
        self._outcome_output = self.DeclareVectorOutputPort(
            "outcome",
            BasicVector(1),
            self._calc_outcome,
            prerequisites_of_calc={
                self._geometry_input.ticket(),
                self.discrete_state_ticket(self._contact_seen_index),
            },
        )
        self.DeclarePerStepDiscreteUpdateEvent(self._update_contact_seen)
        self.DeclarePerStepPublishEvent(self._check_termination)

    def get_contact_geometry_input_port(self):
        return self._geometry_input

    def get_outcome_output_port(self):
        return self._outcome_output

    def outcome(self, context) -> int:
        return int(self._outcome_output.Eval(context)[0])

    def _calc_outcome(self, context, output):
        g = self._geometry_input.Eval(context)
        seen = context.get_discrete_state(self._contact_seen_index).GetAtIndex(0) > 0.5
        if g[GEOMETRY.docked] > 0.5:
            code = DOCKED
        elif (seen or g[GEOMETRY.penetration] > 0.0) and g[GEOMETRY.p_DP_D][0] > self._escape_x:
            code = ESCAPED
        else:
            code = RUNNING
        output.SetAtIndex(0, code)

    def _update_contact_seen(self, context, discrete_state):
        if self._geometry_input.Eval(context)[GEOMETRY.penetration] > 0.0:
            discrete_state.get_mutable_vector(self._contact_seen_index).SetAtIndex(0, 1.0)

    def _check_termination(self, context):
        if not math.isfinite(self._geometry_input.Eval(context)[GEOMETRY.penetration]):
            # A non-finite state never recovers; stop instead of letting error control
            # shrink the next step forever.  (Raised, not EventStatus.Failed, which
            # crashes pydrake 1.51 when the Simulator reports it.)
            raise RuntimeError("the state is no longer finite: the integration diverged")
        code = self.outcome(context)
        if code == ESCAPED or (code == DOCKED and self._stop_on_docking):
            return EventStatus.ReachedTermination(self, OUTCOME_NAMES[code])
        return EventStatus.Succeeded()
