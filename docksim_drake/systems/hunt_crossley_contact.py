"""HuntCrossleyContact: the probe/drogue contact force as spatial forces on both bodies."""

import math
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
    p_CoC_C: slice = slice(25, 28)  # Contact point from the chaser CoM, chaser axes [m].
    p_ToC_T: slice = slice(28, 31)  # Contact point from the target CoM, target axes [m].


INFO = ContactInfoIndex()
INFO_SIZE = 31
_ZERO3 = np.zeros(3)

# Discrete state: [latched impact speed v_i [m/s]].
_IMPACT_SPEED = 0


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

    The impact speed v_i of the restitution-based laws is discrete state, updated at
    every step while apart to the normal approach speed toward the closest drogue
    point and held from the onset of each impact: v_i is that speed at the last step
    before contact (in free flight it does not change between steps).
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
        self._state_index = self.DeclareDiscreteState(1)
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
        if self._needs_impact_speed:
            # Only the restitution-based laws need it; without it no per-step update
            # invalidates the cached force at the start of every step.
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
        # Hot path (every derivative evaluation): plain floats, no small numpy ops.
        g = self._geometry_input.Eval(context)
        delta = g[GEOMETRY.penetration]
        if not delta > 0.0:
            info = np.zeros(INFO_SIZE)
            info[INFO.penetration] = delta
            if self._needs_impact_speed:
                # The approach speed toward the closest wall, which the per-step
                # update holds as the next impact's v_i.
                info[INFO.penetration_rate] = self._approach_rate(context, g)
            output.SetFromVector(info)
            return
        cx, cy, cz, nx, ny, nz = g[GEOMETRY.p_WC.start : GEOMETRY.n_W.stop].tolist()
        poses = self._poses_input.Eval(context)
        velocities = self._velocities_input.Eval(context)
        # Lever arms from each CoM to the contact point, in W.
        (c00, c01, c02, cpx), (c10, c11, c12, cpy), (c20, c21, c22, cpz) = poses[self._chaser].GetAsMatrix34().tolist()
        (t00, t01, t02, tpx), (t10, t11, t12, tpy), (t20, t21, t22, tpz) = poses[self._target].GetAsMatrix34().tolist()
        rcx, rcy, rcz = cx - cpx, cy - cpy, cz - cpz
        rtx, rty, rtz = cx - tpx, cy - tpy, cz - tpz
        # Velocities of the two bodies' material points at the contact point.
        wcx, wcy, wcz, vcx, vcy, vcz = velocities[self._chaser].get_coeffs().tolist()
        wtx, wty, wtz, vtx, vty, vtz = velocities[self._target].get_coeffs().tolist()
        vrx = (vcx + wcy * rcz - wcz * rcy) - (vtx + wty * rtz - wtz * rty)
        vry = (vcy + wcz * rcx - wcx * rcz) - (vty + wtz * rtx - wtx * rtz)
        vrz = (vcz + wcx * rcy - wcy * rcx) - (vtz + wtx * rty - wty * rtx)
        vn = vrx * nx + vry * ny + vrz * nz
        impact_speed = 0.0
        if self._needs_impact_speed:
            impact_speed = context.get_discrete_state(self._state_index).GetAtIndex(_IMPACT_SPEED)
        (Fx, Fy, Fz), f_n, f_t = contact_force(
            self._params, delta, (nx, ny, nz), (vrx, vry, vrz), impact_speed
        )
        # Torques about the CoMs, in W: r × F on the chaser, r × (−F) on the target.
        tcx, tcy, tcz = rcy * Fz - rcz * Fy, rcz * Fx - rcx * Fz, rcx * Fy - rcy * Fx
        ttx, tty, ttz = rtz * Fy - rty * Fz, rtx * Fz - rtz * Fx, rty * Fx - rtx * Fy
        stx, sty, stz = vrx - vn * nx, vry - vn * ny, vrz - vn * nz
        output.SetFromVector(
            np.array(
                (
                    Fx, Fy, Fz,
                    cx, cy, cz,
                    # Body axes: R_BW v = R_WB^T v.
                    c00 * Fx + c10 * Fy + c20 * Fz,
                    c01 * Fx + c11 * Fy + c21 * Fz,
                    c02 * Fx + c12 * Fy + c22 * Fz,
                    c00 * tcx + c10 * tcy + c20 * tcz,
                    c01 * tcx + c11 * tcy + c21 * tcz,
                    c02 * tcx + c12 * tcy + c22 * tcz,
                    -(t00 * Fx + t10 * Fy + t20 * Fz),
                    -(t01 * Fx + t11 * Fy + t21 * Fz),
                    -(t02 * Fx + t12 * Fy + t22 * Fz),
                    t00 * ttx + t10 * tty + t20 * ttz,
                    t01 * ttx + t11 * tty + t21 * ttz,
                    t02 * ttx + t12 * tty + t22 * ttz,
                    f_n,
                    f_t,
                    delta,
                    -vn,
                    g[GEOMETRY.zone],
                    impact_speed,
                    math.sqrt(stx * stx + sty * sty + stz * stz),
                    c00 * rcx + c10 * rcy + c20 * rcz,
                    c01 * rcx + c11 * rcy + c21 * rcz,
                    c02 * rcx + c12 * rcy + c22 * rcz,
                    t00 * rtx + t10 * rty + t20 * rtz,
                    t01 * rtx + t11 * rty + t21 * rtz,
                    t02 * rtx + t12 * rty + t22 * rtz,
                )
            )
        )

    def _calc_spatial_forces(self, context, output):
        info = self._info_output.Eval(context)
        forces = []
        if info[INFO.penetration] > 0.0:
            F_W = info[INFO.F_W]
            for body, p_BoBq_B, F in (
                (self._chaser_body_index, info[INFO.p_CoC_C], F_W),
                (self._target_body_index, info[INFO.p_ToC_T], -F_W),
            ):
                f = ExternallyAppliedSpatialForce()
                f.body_index = body
                f.p_BoBq_B = p_BoBq_B
                f.F_Bq_W = SpatialForce(_ZERO3, F)
                forces.append(f)
        output.set_value(forces)

    def _approach_rate(self, context, g) -> float:
        """−v_r · n at the closest drogue point: how fast the bodies close on it [m/s]."""
        p_WC = g[GEOMETRY.p_WC]
        n_W = g[GEOMETRY.n_W]
        poses = self._poses_input.Eval(context)
        velocities = self._velocities_input.Eval(context)
        v_c = velocities[self._chaser].Shift(p_WC - poses[self._chaser].translation()).translational()
        v_t = velocities[self._target].Shift(p_WC - poses[self._target].translation()).translational()
        return -float((v_c - v_t) @ n_W)

    def _latch_impact(self, context, discrete_state):
        # While apart, follow the approach speed; from the onset of an impact, hold it:
        # v_i is the normal speed at the last step before contact.
        if not self._geometry_input.Eval(context)[GEOMETRY.penetration] > 0.0:
            rate = self._info_output.Eval(context)[INFO.penetration_rate]
            discrete_state.get_mutable_vector(self._state_index).SetAtIndex(_IMPACT_SPEED, max(rate, MIN_IMPACT_SPEED))
