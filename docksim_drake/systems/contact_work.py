"""ContactWork: the work the contact force removes from the relative motion,
integrated as continuous state."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from docksim_drake.systems.hunt_crossley_contact import CONTACT_FORCE
from docksim_drake.physics.vectors import FRAME_KINEMATICS

__all__ = ["ContactWork", "removed_power"]

_POSITION, _W, _V = FRAME_KINEMATICS["position"], FRAME_KINEMATICS["w"], FRAME_KINEMATICS["v"]


def removed_power(F_W: np.ndarray, p_WC: np.ndarray, probe_kinematics: np.ndarray, drogue_kinematics: np.ndarray) -> float:
    """−F · v_r [W]: the power the force F_W, acting on the probe's carrier A at the
    point C (p_WC) and −F_W on the drogue's carrier B at C, takes out of their relative
    motion, v_r = (v_WA + w_WA × (p_WC − p_WA)) − (v_WB + w_WB × (p_WC − p_WB)), from the
    carriers' FRAME_KINEMATICS (docs/physics.md §4.1)."""
    v_rel = np.zeros(3)
    for k, sign in ((probe_kinematics, 1.0), (drogue_kinematics, -1.0)):
        p, w, v = k[_POSITION], k[_W], k[_V]
        v_rel += sign * (v + np.cross(w, p_WC - p))
    return -float(F_W @ v_rel)


class ContactWork(LeafSystem):
    """Integrates the power the contact force removes, W' = −F · v_r (`removed_power`),
    from the carriers' kinematics, not from the contact system's own relative velocity.

    .. pydrake_system::

        name: ContactWork
        input_ports:
        - contact_force
        - probe_kinematics
        - drogue_kinematics
        output_ports:
        - work

    ``contact_force`` is laid out as CONTACT_FORCE (HuntCrossleyContact, DockingContact),
    the kinematics as FRAME_KINEMATICS (the contact unit's inputs).  ``work`` [J] is the
    one continuous state, zero at the start.  Since −F · v_r = f_n δ̇ + μ f_n s and the
    elastic part of f_n δ̇ is the rate of the Hertz potential U(δ) (docs/physics.md
    §4.5), the work is U(δ) plus the energy damping and friction have dissipated: the
    dissipated energy alone whenever the bodies are apart.  `docksim verify`'s friction
    case checks it against the work of the friction law
    (docksim_drake/report/verification/friction.py).
    """

    def __init__(self):
        super().__init__()
        self._force_input = self.DeclareVectorInputPort("contact_force", CONTACT_FORCE.size)
        self._probe_input = self.DeclareVectorInputPort("probe_kinematics", FRAME_KINEMATICS.size)
        self._drogue_input = self.DeclareVectorInputPort("drogue_kinematics", FRAME_KINEMATICS.size)
        self.DeclareContinuousState(1)
        self._work_output = self.DeclareVectorOutputPort(
            "work", 1, self._calc_work, prerequisites_of_calc={self.xc_ticket()}
        )

    def get_work_output_port(self):
        return self._work_output

    def _calc_work(self, context, output):
        output.SetAtIndex(0, context.get_continuous_state_vector().GetAtIndex(0))

    def DoCalcTimeDerivatives(self, context, derivatives):
        force = self._force_input.Eval(context)
        F_W, p_WC = force[CONTACT_FORCE["F_W"]], force[CONTACT_FORCE["p_WC"]]
        power = removed_power(F_W, p_WC, self._probe_input.Eval(context), self._drogue_input.Eval(context))
        derivatives.get_mutable_vector().SetAtIndex(0, power)
