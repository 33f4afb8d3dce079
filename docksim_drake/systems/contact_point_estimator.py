"""ContactPointEstimator: where on the drogue the probe touched, from the sensor's wrench."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem, NumericParameterIndex

from docksim_drake.physics.contact_point import ESTIMATED_CONTACT, ESTIMATOR_PARAMETERS, estimate_contact_point
from docksim_drake.physics.geometry import DrogueProfile
from docksim_drake.physics.vectors import WRENCH_SIZE, pose_vector


def estimator_parameters(profile: DrogueProfile, X_SD, threshold: float) -> np.ndarray:
    """The ESTIMATOR_PARAMETERS vector (X_SD a RigidTransform or a PoseVector)."""
    pose = pose_vector(X_SD) if hasattr(X_SD, "rotation") else np.asarray(X_SD, dtype=float)
    return np.concatenate((tuple(profile), pose, [threshold]))


class ContactPointEstimator(LeafSystem):
    """The contact point on the drogue estimated from the F/T sensor's wrench alone: its
    line of action intersected with the drogue surface (`contact_point.
    estimate_contact_point`; docs/hil_rig.md, "Contact-point estimation").

    .. pydrake_system::

        name: ContactPointEstimator
        input_ports:
        - measured_wrench_S
        output_ports:
        - estimated_contact

    ``measured_wrench_S`` is the wrench on the drogue at S, in S axes (WrenchVector);
    ``estimated_contact`` is ESTIMATED_CONTACT: the point in D, its zone, a validity flag
    (|F| above the threshold and an intersection where the force pushes the drogue
    outward) and the free moment F̂ · τ_S.  Memoryless; the drogue profile, X_SD and the
    threshold are one numeric parameter vector (ESTIMATOR_PARAMETERS).
    """

    def __init__(self, parameters):
        super().__init__()
        parameters = np.asarray(parameters, dtype=float)
        if parameters.shape != (ESTIMATOR_PARAMETERS.size,):
            raise ValueError(f"ContactPointEstimator: {ESTIMATOR_PARAMETERS.size} parameters expected, got {parameters.shape}")
        self._parameters_index = self.DeclareNumericParameter(BasicVector(parameters))
        self._wrench_input = self.DeclareVectorInputPort("measured_wrench_S", WRENCH_SIZE)
        self._output = self.DeclareVectorOutputPort(
            "estimated_contact",
            ESTIMATED_CONTACT.size,
            self._calc,
            prerequisites_of_calc={
                self._wrench_input.ticket(),
                self.numeric_parameter_ticket(NumericParameterIndex(self._parameters_index)),
            },
        )

    def get_measured_wrench_input_port(self):
        return self._wrench_input

    def get_estimated_contact_output_port(self):
        return self._output

    def SetParams(self, context, parameters) -> None:
        """Writes an ESTIMATOR_PARAMETERS vector into `context` (this system's)."""
        context.get_mutable_numeric_parameter(self._parameters_index).SetFromVector(np.asarray(parameters, dtype=float))

    def GetParams(self, context) -> np.ndarray:
        return context.get_numeric_parameter(self._parameters_index).get_value().copy()

    def _calc(self, context, output):
        output.SetFromVector(estimate(self.GetParams(context), self._wrench_input.Eval(context)))


def estimate(parameters, wrench_S) -> np.ndarray:
    """The ESTIMATED_CONTACT vector of one WrenchVector, for ESTIMATOR_PARAMETERS."""
    p = [float(v) for v in parameters]
    e = estimate_contact_point(
        DrogueProfile(*p[0:5]), p[5:12], [float(v) for v in wrench_S], p[ESTIMATOR_PARAMETERS["threshold"]]
    )
    return np.array([*e.p_DC, float(e.zone), float(e.valid), e.free_moment])


def estimate_rows(parameters, wrenches_S) -> np.ndarray:
    """ESTIMATED_CONTACT rows (K, 6) of WrenchVector rows (K, 6), as the system computes
    them row by row; rows whose force is at or below the threshold skip the geometry."""
    wrenches_S = np.asarray(wrenches_S, dtype=float)
    threshold = float(parameters[ESTIMATOR_PARAMETERS["threshold"]])
    out = np.full((len(wrenches_S), ESTIMATED_CONTACT.size), np.nan)
    out[:, ESTIMATED_CONTACT["zone"]] = 0.0
    out[:, ESTIMATED_CONTACT["valid"]] = 0.0
    force = np.linalg.norm(wrenches_S[:, 3:6], axis=1)
    for k in np.flatnonzero(force > threshold):
        out[k] = estimate(parameters, wrenches_S[k])
    # Below the threshold: only the free moment (zero force: zero).
    low = ~(force > threshold)
    with np.errstate(invalid="ignore", divide="ignore"):
        u = wrenches_S[low, 3:6] / force[low, None]
        out[low, ESTIMATED_CONTACT["free_moment"]] = np.where(force[low] > 0.0, np.einsum("ij,ij->i", u, wrenches_S[low, 0:3]), 0.0)
    return out
