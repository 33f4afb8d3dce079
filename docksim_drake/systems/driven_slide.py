"""DrivenSlide: a prescribed probe motion that slides the tip round the drogue's
docking-cylinder wall, the driver of `docksim verify`'s friction case."""

from __future__ import annotations

import math

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import BasicVector, LeafSystem, NumericParameterIndex

from docksim_drake.physics.vectors import FRAME_KINEMATICS, VectorLayout, pose_vector

__all__ = ["SLIDE_PARAMETERS", "DrivenSlide", "slide_angle", "slide_speed"]

SLIDE_PARAMETERS = VectorLayout(
    "SlideParameters",
    [
        ("x_D", 1),  # Axial position of the tip centre P in D [m].
        ("rho", 1),  # Its distance from the drogue axis [m].
        ("s_max", 1),  # Slip speed after the ramp [m/s].
        ("t_ramp", 1),  # Duration of the ramp from 0 to s_max [s].
    ],
)


def slide_speed(t, s_max: float, t_ramp: float):
    """The slip speed s(t) = s_max min(t/t_ramp, 1) [m/s]; `t` a float or an array [s]."""
    return s_max * np.minimum(np.asarray(t) / t_ramp, 1.0)


def slide_angle(t: float, rho: float, s_max: float, t_ramp: float) -> float:
    """The azimuth φ(t) of P about x_D: the arc length ∫₀ᵗ s dt over the radius ρ [rad]."""
    a = s_max / t_ramp
    arc = 0.5 * a * t * t if t < t_ramp else 0.5 * s_max * t_ramp + s_max * (t - t_ramp)
    return arc / rho


class DrivenSlide(LeafSystem):
    """Drives the probe so that its tip centre P circles the drogue axis at a fixed
    axial position x_D and radius ρ, i.e. at a fixed penetration into the docking-
    cylinder wall, at the slip speed s(t) = s_max min(t/t_ramp, 1), with no rotation;
    the drogue's carrier is fixed.

    .. pydrake_system::

        name: DrivenSlide
        output_ports:
        - probe_kinematics
        - drogue_kinematics

    The outputs are the FRAME_KINEMATICS of the probe's carrier C (orientation R_WC,
    P at p_CP in C) and of the drogue's carrier T (pose X_WT, at rest; the drogue base D
    at X_TD in T): the inputs of the contact unit (`DockingContact`).  x_D, ρ, s_max and
    t_ramp are one numeric parameter vector (SLIDE_PARAMETERS); `parameters` are its
    defaults.  `docksim verify`'s friction case (docksim_drake/report/verification/friction.py)
    drives the real contact unit with it, so that friction is checked along a known
    slip history at a constant normal load.
    """

    def __init__(self, X_WT: RigidTransform, X_TD: RigidTransform, R_WC: RotationMatrix, p_CP, parameters):
        super().__init__()
        parameters = np.asarray(parameters, dtype=float)
        if parameters.shape != (SLIDE_PARAMETERS.size,):
            raise ValueError(f"DrivenSlide: {SLIDE_PARAMETERS.size} parameters expected, got {parameters.shape}")
        if not (parameters[SLIDE_PARAMETERS["rho"]] > 0.0 and parameters[SLIDE_PARAMETERS["t_ramp"]] > 0.0):
            raise ValueError(f"DrivenSlide: rho and t_ramp must be positive, got {parameters}")
        self._X_WD, self._R_WC = X_WT @ X_TD, RotationMatrix(R_WC)
        self._p_CP = np.asarray(p_CP, dtype=float)
        self._drogue_value = np.concatenate((pose_vector(X_WT), np.zeros(6)))
        self._parameters_index = self.DeclareNumericParameter(BasicVector(parameters))
        self._probe_output = self.DeclareVectorOutputPort(
            "probe_kinematics",
            FRAME_KINEMATICS.size,
            self._calc_probe,
            prerequisites_of_calc={
                self.time_ticket(),
                self.numeric_parameter_ticket(NumericParameterIndex(self._parameters_index)),
            },
        )
        self._drogue_output = self.DeclareVectorOutputPort(
            "drogue_kinematics", FRAME_KINEMATICS.size, self._calc_drogue, prerequisites_of_calc={self.nothing_ticket()}
        )

    def get_probe_kinematics_output_port(self):
        return self._probe_output

    def get_drogue_kinematics_output_port(self):
        return self._drogue_output

    def GetParams(self, context) -> np.ndarray:
        """The SLIDE_PARAMETERS vector in `context` (this system's context)."""
        return context.get_numeric_parameter(self._parameters_index).get_value()

    def SetParams(self, context, parameters) -> None:
        """Writes a SLIDE_PARAMETERS vector into `context` (this system's context)."""
        context.get_mutable_numeric_parameter(self._parameters_index).SetFromVector(np.asarray(parameters, dtype=float))

    def _calc_probe(self, context, output):
        t = context.get_time()
        x, rho, s_max, t_ramp = self.GetParams(context).tolist()
        phi, s = slide_angle(t, rho, s_max, t_ramp), float(slide_speed(t, s_max, t_ramp))
        p_WP = self._X_WD @ np.array([x, rho * math.cos(phi), rho * math.sin(phi)])
        X_WC = RigidTransform(self._R_WC, p_WP - self._R_WC @ self._p_CP)
        v_W = self._X_WD.rotation() @ np.array([0.0, -s * math.sin(phi), s * math.cos(phi)])
        output.SetFromVector(np.concatenate((pose_vector(X_WC), np.zeros(3), v_W)))

    def _calc_drogue(self, context, output):
        output.SetFromVector(self._drogue_value)
