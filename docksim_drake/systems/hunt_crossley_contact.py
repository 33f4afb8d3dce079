"""HuntCrossleyContact: the probe/drogue contact force as spatial forces on both bodies."""

from typing import NamedTuple

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce, SpatialVelocity
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import BasicVector, LeafSystem

from docksim_drake.contact_law import (
    MIN_IMPACT_SPEED,
    ContactParameters,
    contact_force,
    uses_impact_speed,
)
from docksim_drake.geometry import ZONE_NONE
from docksim_drake.systems.cone_collision_detector import GEOMETRY, GEOMETRY_SIZE


class ContactInfoIndex(NamedTuple):
    """Layout of the `contact_info` output vector (SI units)."""

    F_W: slice = slice(0, 3)  # Contact force on the chaser, in W [N].
    p_WC: slice = slice(3, 6)  # Contact point in W [m].
    F_C: slice = slice(6, 9)  # Force on the chaser, chaser axes [N].
    tau_C: slice = slice(9, 12)  # Torque on the chaser about its CoM, chaser axes [N m].
    F_T: slice = slice(12, 15)  # Force on the target, target axes [N].
    tau_T: slice = slice(15, 18)  # Torque on the target about its CoM, target axes [N m].
    normal_force: int = 18  # f_n [N].
    friction_force: int = 19  # |friction| [N].
    penetration: int = 20  # δ [m] (negative when apart).
    penetration_rate: int = 21  # δ̇ = −v_r·n [m/s].
    zone: int = 22  # Zone code while in contact, ZONE_NONE when apart.
    impact_speed: int = 23  # The latched v_i in use [m/s] (0 when not needed).
    slip_speed: int = 24  # |v_t| [m/s].


INFO = ContactInfoIndex()
INFO_SIZE = 25

# Discrete state layout: [in_contact (0/1), latched impact speed v_i [m/s]].
_IN_CONTACT, _IMPACT_SPEED = 0, 1


class HuntCrossleyContact(LeafSystem):
    """Hertz/Hunt-Crossley normal force with friction (SPEC §4), applied as +F on the
    chaser and −F on the target at the same contact point.

    .. pydrake_system::

        name: HuntCrossleyContact
        input_ports:
        - contact_geometry
        - body_poses
        - body_spatial_velocities
        output_ports:
        - spatial_forces
        - contact_info

    ``contact_geometry`` comes from ConeCollisionDetector; ``body_poses`` and
    ``body_spatial_velocities`` from the plant.  ``spatial_forces`` is a
    ``list[ExternallyAppliedSpatialForce]`` for the plant's applied-spatial-force
    input; ``contact_info`` is laid out as ``INFO`` (a ContactInfoIndex).

    The impact speed v_i of the restitution-based laws is latched at the onset of
    each impact in the discrete state (updated every step), and used provisionally
    from the current penetration rate during the step in which the impact begins.
    """

    def __init__(self, params: ContactParameters, chaser_body_index, target_body_index):
        super().__init__()
        self._params = params
        self._chaser_body_index = chaser_body_index
        self._target_body_index = target_body_index
        self._chaser = int(chaser_body_index)
        self._target = int(target_body_index)
        self._needs_impact_speed = uses_impact_speed(params.damping_law)
        self._geometry_input = self.DeclareVectorInputPort("contact_geometry", GEOMETRY_SIZE)
        self._poses_input = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()])
        )
        self._velocities_input = self.DeclareAbstractInputPort(
            "body_spatial_velocities", AbstractValue.Make([SpatialVelocity()])
        )
        self._state_index = self.DeclareDiscreteState(2)
        prerequisites = {
            self._geometry_input.ticket(),
            self._poses_input.ticket(),
            self._velocities_input.ticket(),
            self.discrete_state_ticket(self._state_index),
        }
        self._info_output = self.DeclareVectorOutputPort(
            "contact_info", BasicVector(INFO_SIZE), self._calc_info, prerequisites_of_calc=prerequisites
        )
        self._forces_output = self.DeclareAbstractOutputPort(
            "spatial_forces",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc_spatial_forces,
            prerequisites_of_calc=prerequisites,
        )
        self.DeclarePerStepDiscreteUpdateEvent(self._latch_impact)

    def get_contact_geometry_input_port(self):
        return self._geometry_input

    def get_body_poses_input_port(self):
        return self._poses_input

    def get_body_spatial_velocities_input_port(self):
        return self._velocities_input

    def get_spatial_forces_output_port(self):
        return self._forces_output

    def get_contact_info_output_port(self):
        return self._info_output

    def _calc_info(self, context, output):
        g = self._geometry_input.Eval(context)
        info = np.zeros(INFO_SIZE)
        delta = g[GEOMETRY.penetration]
        info[INFO.penetration] = delta
        if delta <= 0.0:
            output.SetFromVector(info)
            return
        p_WC = g[GEOMETRY.p_WC]
        n_W = g[GEOMETRY.n_W]
        poses = self._poses_input.Eval(context)
        velocities = self._velocities_input.Eval(context)
        X_WC, X_WT = poses[self._chaser], poses[self._target]
        p_CoC_W = p_WC - X_WC.translation()
        p_ToC_W = p_WC - X_WT.translation()
        # Velocities of the two bodies' material points at the contact point.
        v_c = velocities[self._chaser].Shift(p_CoC_W).translational()
        v_t = velocities[self._target].Shift(p_ToC_W).translational()
        v_r = v_c - v_t
        vn = float(v_r @ n_W)
        impact_speed = 0.0
        if self._needs_impact_speed:
            state = context.get_discrete_state(self._state_index).get_value()
            impact_speed = state[_IMPACT_SPEED] if state[_IN_CONTACT] > 0.5 else -vn
        F, f_n, f_t = contact_force(self._params, delta, n_W, v_r, impact_speed)
        F_W = np.array(F)
        R_CW = X_WC.rotation().inverse()
        R_TW = X_WT.rotation().inverse()
        info[INFO.F_W] = F_W
        info[INFO.p_WC] = p_WC
        info[INFO.F_C] = R_CW.multiply(F_W)
        info[INFO.tau_C] = R_CW.multiply(np.cross(p_CoC_W, F_W))
        info[INFO.F_T] = R_TW.multiply(-F_W)
        info[INFO.tau_T] = R_TW.multiply(np.cross(p_ToC_W, -F_W))
        info[INFO.normal_force] = f_n
        info[INFO.friction_force] = f_t
        info[INFO.penetration_rate] = -vn
        info[INFO.zone] = g[GEOMETRY.zone]
        info[INFO.impact_speed] = impact_speed
        v_t_slip = v_r - vn * n_W
        info[INFO.slip_speed] = float(np.sqrt(v_t_slip @ v_t_slip))
        output.SetFromVector(info)

    def _calc_spatial_forces(self, context, output):
        info = self._info_output.Eval(context)
        forces = []
        if info[INFO.penetration] > 0.0:
            poses = self._poses_input.Eval(context)
            p_WC = info[INFO.p_WC]
            F_W = info[INFO.F_W]
            for body, sign in ((self._chaser_body_index, 1.0), (self._target_body_index, -1.0)):
                f = ExternallyAppliedSpatialForce()
                f.body_index = body
                f.p_BoBq_B = poses[int(body)].inverse().multiply(p_WC)
                f.F_Bq_W = SpatialForce(np.zeros(3), sign * F_W)
                forces.append(f)
        output.set_value(forces)

    def _latch_impact(self, context, discrete_state):
        g = self._geometry_input.Eval(context)
        state = discrete_state.get_mutable_vector(self._state_index).get_mutable_value()
        if g[GEOMETRY.penetration] > 0.0:
            if state[_IN_CONTACT] < 0.5:
                info = self._info_output.Eval(context)
                state[_IMPACT_SPEED] = max(info[INFO.penetration_rate], MIN_IMPACT_SPEED)
                state[_IN_CONTACT] = 1.0
        else:
            state[_IN_CONTACT] = 0.0
