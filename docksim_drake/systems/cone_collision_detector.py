"""ConeCollisionDetector: the analytic probe-tip / drogue closest-point detector."""

from typing import NamedTuple

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem

from docksim_drake.geometry import DrogueProfile, detect


class ContactGeometryIndex(NamedTuple):
    """Layout of the `contact_geometry` output vector (SI units)."""

    distance: int = 0  # Signed distance of the tip centre from the drogue surface [m].
    penetration: int = 1  # δ = R_p − distance [m]; contact iff > 0.
    p_DC_D: slice = slice(2, 5)  # Contact (closest) point on the drogue, in D [m].
    n_D: slice = slice(5, 8)  # Unit normal, surface → tip centre, in D.
    zone: int = 8  # Closest feature, a geometry.ZONE_* code.
    captured: int = 9  # 1.0 when the tip centre is inside the docking cylinder.
    docked: int = 10  # 1.0 when docked.
    p_DP_D: slice = slice(11, 14)  # Tip centre in D [m].
    p_WC: slice = slice(14, 17)  # Contact point in W [m].
    n_W: slice = slice(17, 20)  # Unit normal in W.


GEOMETRY = ContactGeometryIndex()
GEOMETRY_SIZE = 20


class ConeCollisionDetector(LeafSystem):
    """Finds the closest drogue-surface point to the probe-tip centre (SPEC §3).

    .. pydrake_system::

        name: ConeCollisionDetector
        input_ports:
        - body_poses
        output_ports:
        - contact_geometry

    ``body_poses`` is a MultibodyPlant's body-poses port (``list[RigidTransform]``,
    X_WB by body index).  The probe tip P is fixed in body ``probe_body_index`` at
    ``X_BP``; the drogue base D is fixed in body ``drogue_body_index`` at ``X_BD``.
    ``contact_geometry`` is laid out as ``GEOMETRY`` (a ContactGeometryIndex).
    """

    def __init__(
        self,
        profile: DrogueProfile,
        tip_radius: float,
        docking_tolerance: float,
        probe_body_index: int,
        X_BP: RigidTransform,
        drogue_body_index: int,
        X_BD: RigidTransform,
    ):
        super().__init__()
        self._profile = profile
        self._tip_radius = tip_radius
        self._docking_tolerance = docking_tolerance
        self._probe_body = int(probe_body_index)
        self._drogue_body = int(drogue_body_index)
        self._p_BP = X_BP.translation().tolist()  # P is parallel to its body: only its origin matters.
        self._X_BD = X_BD
        self._body_poses_input = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()])
        )
        self._geometry_output = self.DeclareVectorOutputPort(
            "contact_geometry",
            BasicVector(GEOMETRY_SIZE),
            self._calc_geometry,
            prerequisites_of_calc={self._body_poses_input.ticket()},
        )

    def get_body_poses_input_port(self):
        return self._body_poses_input

    def get_contact_geometry_output_port(self):
        return self._geometry_output

    def _calc_geometry(self, context, output):
        # Hot path (every derivative evaluation): plain floats, no small numpy ops.
        poses = self._body_poses_input.Eval(context)
        X_WD = poses[self._drogue_body].multiply(self._X_BD)
        (r00, r01, r02, px), (r10, r11, r12, py), (r20, r21, r22, pz) = X_WD.GetAsMatrix34().tolist()
        (a00, a01, a02, ax), (a10, a11, a12, ay), (a20, a21, a22, az) = poses[
            self._probe_body
        ].GetAsMatrix34().tolist()
        bx, by, bz = self._p_BP
        # p_WP − p_WD, then p_DP = R_WDᵀ (p_WP − p_WD).
        dx = a00 * bx + a01 * by + a02 * bz + ax - px
        dy = a10 * bx + a11 * by + a12 * bz + ay - py
        dz = a20 * bx + a21 * by + a22 * bz + az - pz
        p_DP = (
            r00 * dx + r10 * dy + r20 * dz,
            r01 * dx + r11 * dy + r21 * dz,
            r02 * dx + r12 * dy + r22 * dz,
        )
        c = detect(self._profile, p_DP, self._tip_radius, self._docking_tolerance)
        cx, cy, cz = c.p_DC
        nx, ny, nz = c.n_D
        output.SetFromVector(
            np.array(
                (
                    c.distance,
                    c.penetration,
                    cx,
                    cy,
                    cz,
                    nx,
                    ny,
                    nz,
                    c.zone,
                    float(c.captured),
                    float(c.docked),
                    p_DP[0],
                    p_DP[1],
                    p_DP[2],
                    r00 * cx + r01 * cy + r02 * cz + px,
                    r10 * cx + r11 * cy + r12 * cz + py,
                    r20 * cx + r21 * cy + r22 * cz + pz,
                    r00 * nx + r01 * ny + r02 * nz,
                    r10 * nx + r11 * ny + r12 * nz,
                    r20 * nx + r21 * ny + r22 * nz,
                )
            )
        )
