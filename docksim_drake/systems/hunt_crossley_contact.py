"""HuntCrossleyContact: the probe/drogue contact law, as a wrench on each side."""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem, NumericParameterIndex

from docksim_drake.physics.contact_law import (
    MIN_IMPACT_SPEED,
    ContactCoefficients,
    ContactLaws,
    contact_force_code,
    damping_code,
    friction_code,
    uses_impact_speed,
)
from docksim_drake.physics.geometry import ZONE_NONE
from docksim_drake.core.jit import njit
from docksim_drake.physics.probe_compliance import normal_compliance, series_penetration, series_share
from docksim_drake.physics.relative_kinematics import CONTACT_GEOMETRY
from docksim_drake.physics.vectors import VectorLayout

CONTACT_FORCE = VectorLayout(
    "ContactForce",
    [
        ("probe_wrench", 6),  # On the probe's carrier A about its origin, in W: [τ, f] [N m, N].
        ("drogue_wrench", 6),  # On the drogue's carrier B about its origin, in W: [τ, f] [N m, N].
        ("F_W", 3),  # The contact force on the probe side, in W [N] (−F_W acts on the drogue).
        ("p_WC", 3),  # Its point of application C, in W [m] (zero when apart).
        ("normal_force", 1),  # f_n [N].
        ("friction_force", 1),  # |friction| [N].
        ("penetration", 1),  # δ [m] (negative when apart).
        ("penetration_rate", 1),  # δ̇ = −v_r·n [m/s].
        ("zone", 1),  # Zone code while in contact, ZONE_NONE when apart.
        ("impact_speed", 1),  # The latched v_i in use [m/s] (0 when the law needs none).
        ("slip_speed", 1),  # |v_t| [m/s].
    ],
)

CONTACT_LAW_PARAMETERS = VectorLayout("ContactLawParameters", [(name, 1) for name in ContactCoefficients._fields])

_G = {name: CONTACT_GEOMETRY[name] for name in CONTACT_GEOMETRY.names()}
# The indices `contact_force_into` reads (it writes CONTACT_FORCE in its order, below).
_PENETRATION = CONTACT_GEOMETRY["penetration"]
_RATE = CONTACT_GEOMETRY["penetration_rate"]
_ZONE = CONTACT_GEOMETRY["zone"]
_N_W = CONTACT_GEOMETRY["n_W"].start
_V_R_W = CONTACT_GEOMETRY["v_r_W"].start
_P_WC = CONTACT_GEOMETRY["p_WC"].start
_P_AOC_W = CONTACT_GEOMETRY["p_AoC_W"].start
_DISTANCE = CONTACT_GEOMETRY["distance"]
_C_LAT = ContactCoefficients._fields.index("probe_lateral_compliance")
_C_AX = ContactCoefficients._fields.index("probe_axial_compliance")
_P_BOC_W = CONTACT_GEOMETRY["p_BoC_W"].start
assert CONTACT_FORCE.groups == (
    ("probe_wrench", 6), ("drogue_wrench", 6), ("F_W", 3), ("p_WC", 3), ("normal_force", 1), ("friction_force", 1),
    ("penetration", 1), ("penetration_rate", 1), ("zone", 1), ("impact_speed", 1), ("slip_speed", 1),
)  # fmt: skip


@njit
def contact_force_into(out, damping, friction, coefficients, g, impact_speed) -> None:
    """The CONTACT_FORCE vector into `out` from a CONTACT_GEOMETRY vector `g`: the laws as
    their codes (contact_law.DAMPING_*, FRICTION_*), the coefficients a float64 array in
    ContactCoefficients order, `impact_speed` the latched v_i (0 when the law needs
    none).  Compiled (docksim_drake/core/jit.py): the contact law's hot path."""
    delta = g[_PENETRATION]
    if not delta > 0.0:
        out[:] = 0.0
        out[20] = delta
        out[21] = g[_RATE]
        out[22] = ZONE_NONE
        out[23] = impact_speed
        return
    nx, ny, nz = g[_N_W], g[_N_W + 1], g[_N_W + 2]
    vrx, vry, vrz = g[_V_R_W], g[_V_R_W + 1], g[_V_R_W + 2]
    rax, ray, raz = g[_P_AOC_W], g[_P_AOC_W + 1], g[_P_AOC_W + 2]
    delta_law = delta
    c_lat, c_ax = coefficients[_C_LAT], coefficients[_C_AX]
    if c_lat > 0.0 or c_ax > 0.0:  # The quasi-static flexible probe in series (physics/probe_compliance.py).
        c_n = normal_compliance(g[_DISTANCE], nx, ny, nz, rax, ray, raz, c_lat, c_ax)
        delta_law = series_penetration(delta, coefficients[0], coefficients[1], c_n)
        rate = (vrx * nx + vry * ny + vrz * nz) * (1.0 - series_share(delta_law, coefficients[0], coefficients[1], c_n))
        vrx, vry, vrz = vrx - rate * nx, vry - rate * ny, vrz - rate * nz  # The contact's share of the normal rate.
    Fx, Fy, Fz, f_n, f_t = contact_force_code(damping, friction, coefficients, delta_law, nx, ny, nz, vrx, vry, vrz, impact_speed)
    rbx, rby, rbz = g[_P_BOC_W], g[_P_BOC_W + 1], g[_P_BOC_W + 2]
    vn = vrx * nx + vry * ny + vrz * nz
    sx, sy, sz = vrx - vn * nx, vry - vn * ny, vrz - vn * nz
    # r × F on the probe's carrier; r × (−F) on the drogue's.
    out[0], out[1], out[2] = ray * Fz - raz * Fy, raz * Fx - rax * Fz, rax * Fy - ray * Fx
    out[3], out[4], out[5] = Fx, Fy, Fz
    out[6], out[7], out[8] = rbz * Fy - rby * Fz, rbx * Fz - rbz * Fx, rby * Fx - rbx * Fy
    out[9], out[10], out[11] = -Fx, -Fy, -Fz
    out[12], out[13], out[14] = Fx, Fy, Fz
    out[15], out[16], out[17] = g[_P_WC], g[_P_WC + 1], g[_P_WC + 2]
    out[18] = f_n
    out[19] = f_t
    out[20] = delta
    out[21] = -vn
    out[22] = g[_ZONE]
    out[23] = impact_speed
    out[24] = (sx * sx + sy * sy + sz * sz) ** 0.5


class HuntCrossleyContact(LeafSystem):
    """Hertz/Hunt-Crossley normal force with friction (docs/physics.md, "Contact
    force"), applied as +F on the probe's side and −F on the drogue's side at the same
    contact point.

    .. pydrake_system::

        name: HuntCrossleyContact
        input_ports:
        - contact_geometry
        output_ports:
        - contact_force

    ``contact_geometry`` comes from ConeCollisionDetector (CONTACT_GEOMETRY: the
    penetration, the normal, the relative velocity and the lever arms from the two
    carrier frames' origins); ``contact_force`` is laid out as CONTACT_FORCE and starts
    with the two wrenches, each about its carrier's origin, in W: for a free body whose
    origin is its centre of mass, exactly its generalized force.

    The laws are construction-time choices (`laws`); the coefficients are a numeric
    parameter vector (CONTACT_LAW_PARAMETERS, a ContactCoefficients) that a sweep
    changes in the Context.  The impact speed v_i of the restitution-based laws is
    discrete state, updated at every step while apart to the normal approach speed
    toward the closest drogue point and held from the onset of each impact: v_i is that
    speed at the last step before contact (in free flight it does not change between
    steps).
    """

    def __init__(self, laws: ContactLaws, coefficients: ContactCoefficients):
        super().__init__()
        self._laws = ContactLaws(*laws).check()
        self._needs_impact_speed = uses_impact_speed(self._laws.damping)
        self._damping_code = damping_code(self._laws.damping)
        self._friction_code = friction_code(self._laws.friction)
        self._parameters_index = self.DeclareNumericParameter(BasicVector(np.asarray(coefficients, dtype=float)))
        self._geometry_input = self.DeclareVectorInputPort("contact_geometry", CONTACT_GEOMETRY.size)
        self._impact_speed_index = self.DeclareDiscreteState(1)
        self._force_output = self.DeclareVectorOutputPort(
            "contact_force",
            CONTACT_FORCE.size,
            self._calc_force,
            prerequisites_of_calc={
                self._geometry_input.ticket(),
                self.numeric_parameter_ticket(NumericParameterIndex(self._parameters_index)),
                self.discrete_state_ticket(self._impact_speed_index),
            },
        )
        if self._needs_impact_speed:
            # Only the restitution-based laws need it; without it no per-step update
            # invalidates the cached force at the start of every step.
            self.DeclarePerStepDiscreteUpdateEvent(self._latch_impact)

    @property
    def laws(self) -> ContactLaws:
        return self._laws

    def get_contact_geometry_input_port(self):
        return self._geometry_input

    def get_contact_force_output_port(self):
        return self._force_output

    def GetParams(self, context) -> ContactCoefficients:
        """The ContactCoefficients in `context` (this system's context)."""
        return ContactCoefficients._make(context.get_numeric_parameter(self._parameters_index).get_value().tolist())

    def SetParams(self, context, coefficients: ContactCoefficients) -> None:
        """Writes the coefficients into `context` (this system's context)."""
        context.get_mutable_numeric_parameter(self._parameters_index).SetFromVector(np.asarray(coefficients, dtype=float))

    def _calc_force(self, context, output):
        # Hot path (every derivative evaluation): one compiled call, written in place.
        impact_speed = 0.0
        if self._needs_impact_speed:
            impact_speed = context.get_discrete_state(self._impact_speed_index).GetAtIndex(0)
        contact_force_into(
            output.get_mutable_value(),
            self._damping_code,
            self._friction_code,
            context.get_numeric_parameter(self._parameters_index).get_value(),
            self._geometry_input.Eval(context),
            impact_speed,
        )

    def _latch_impact(self, context, discrete_state):
        # While apart, follow the approach speed; from the onset of an impact, hold it:
        # v_i is the normal speed at the last step before contact.
        g = self._geometry_input.Eval(context)
        if not g[_G["penetration"]] > 0.0:
            discrete_state.get_mutable_vector(self._impact_speed_index).SetAtIndex(
                0, max(float(g[_G["penetration_rate"]]), MIN_IMPACT_SPEED)
            )
