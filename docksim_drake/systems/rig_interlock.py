"""RigInterlock: stops the HIL rig safely when a limit is crossed."""

import math

import numpy as np
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem, NumericParameterIndex

from docksim_drake.jit import njit
from docksim_drake.systems.hunt_crossley_contact import CONTACT_FORCE
from docksim_drake.vectors import VectorLayout, WRENCH_SIZE

# Trip reasons, as the `interlock` output codes them.
REASONS = (
    "none",
    "non_finite",
    "contact_force",
    "leg_stroke",
    "leg_velocity",
    "sensor_saturation",
    "fk_not_converged",
)
REASON_CODE = {name: code for code, name in enumerate(REASONS)}

INTERLOCK_PARAMETERS = VectorLayout(
    "InterlockParameters",
    [
        ("contact_force_limit", 1),  # Largest |F| of the contact [N] (inf: not checked).
        ("leg_stroke", 1),  # 1.0: trip when a leg reaches its stroke.
        ("leg_velocity", 1),  # 1.0: trip when a leg reaches its velocity limit.
        ("sensor_saturation", 1),  # 1.0: trip when the sensor reads full scale.
        ("fk_not_converged", 1),  # 1.0: trip when the forward kinematics does not converge.
    ],
)

INTERLOCK = VectorLayout(
    "Interlock",
    [
        ("reason", 1),  # A REASONS code; 0 while every limit holds.
        ("value", 1),  # The quantity that crossed its limit (SI units; 1.0 for a flag).
        ("limit", 1),  # Its limit.
    ],
)

_F_W = CONTACT_FORCE["F_W"].start
_NON_FINITE, _CONTACT_FORCE, _LEG_STROKE, _LEG_VELOCITY, _SENSOR_SATURATION, _FK_NOT_CONVERGED = (
    REASON_CODE[name] for name in REASONS[1:]
)
_NO_FLAGS = np.zeros(0)


def interlock_check(parameters, contact_force, limit_flags, saturated: float, finite: bool) -> tuple[int, float, float]:
    """(reason code, value, limit) of the first limit crossed, in the order of REASONS;
    (0, 0, 0) when all hold.  `limit_flags` are the hexapod's StewartLimitFlags (stroke,
    velocity, acceleration, fk_not_converged), or None for a rig without them."""
    code, value, limit = interlock_check_arrays(
        np.asarray(parameters, dtype=float),
        np.asarray(contact_force, dtype=float),
        np.asarray(limit_flags if limit_flags is not None else (), dtype=float),
        limit_flags is not None,
        float(saturated),
        bool(finite),
    )
    return int(code), value, limit


@njit
def interlock_check_arrays(parameters, contact_force, limit_flags, with_legs, saturated, finite):
    """`interlock_check` on float64 arrays, for compiled callers (`with_legs` False: no
    `limit_flags`)."""
    force_limit, stroke, velocity, saturation, fk = parameters[0], parameters[1], parameters[2], parameters[3], parameters[4]
    if not finite:
        return _NON_FINITE, math.nan, 0.0
    fx, fy, fz = contact_force[_F_W], contact_force[_F_W + 1], contact_force[_F_W + 2]
    force = math.sqrt(fx * fx + fy * fy + fz * fz)
    if force > force_limit:
        return _CONTACT_FORCE, force, force_limit
    if with_legs:
        if stroke > 0.5 and limit_flags[0] > 0.5:
            return _LEG_STROKE, 1.0, 1.0
        if velocity > 0.5 and limit_flags[1] > 0.5:
            return _LEG_VELOCITY, 1.0, 1.0
    if saturation > 0.5 and saturated > 0.5:
        return _SENSOR_SATURATION, 1.0, 1.0
    if with_legs and fk > 0.5 and limit_flags[3] > 0.5:
        return _FK_NOT_CONVERGED, 1.0, 1.0
    return 0, 0.0, 0.0


@njit
def all_finite(values) -> bool:
    """True when every entry of the float64 array `values` is finite."""
    total = 0.0
    for v in values:
        total += v * 0.0  # NaN for ±inf and NaN, else 0 (a sum of the values could overflow).
    return total == 0.0


@njit
def interlock_step(parameters, contact_force, limit_flags, with_legs, saturated, state, wrench):
    """`interlock_check_arrays` with the non-finite check of the plant state, the measured
    wrench and the contact force done here: the per-step check in one compiled call
    (`saturated` is the sensor's 1-vector)."""
    finite = all_finite(state) and all_finite(wrench) and all_finite(contact_force)
    return interlock_check_arrays(parameters, contact_force, limit_flags, with_legs, saturated[0], finite)


class RigInterlock(LeafSystem):
    """The rig's safety interlocks (docs/physics.md §6): the contact force, the legs'
    stroke and velocity, the sensor's range, the forward kinematics, and a non-finite
    value anywhere in the loop.

    .. pydrake_system::

        name: RigInterlock
        input_ports:
        - contact_force
        - leg_state
        - sensor_saturated
        - plant_state
        - measured_wrench_S
        output_ports:
        - interlock

    ``contact_force`` is the contact unit's (CONTACT_FORCE), ``leg_state`` the hexapod's
    (its limit flags at `flags_slice`; absent for a rig built without it, `with_legs`),
    ``sensor_saturated`` the F/T table's flag, ``plant_state`` and ``measured_wrench_S``
    are checked for non-finite values.  ``interlock`` is INTERLOCK: the first limit
    crossed now.  A per-step check ends the simulation (ReachedTermination, so that
    `Simulator.AdvanceTo` returns) at the first step where a limit is crossed: a trip
    latches because the run stops there, and the hexapod holds the last command it was
    sent, the last safe pose.  The limits are numeric parameters (INTERLOCK_PARAMETERS).
    """

    def __init__(self, parameters, *, leg_state_size: int, flags_slice: slice, state_size: int, with_legs: bool = True):
        super().__init__()
        self._parameters_index = self.DeclareNumericParameter(BasicVector(np.asarray(parameters, dtype=float)))
        self._force_input = self.DeclareVectorInputPort("contact_force", CONTACT_FORCE.size)
        self._legs_input = self.DeclareVectorInputPort("leg_state", leg_state_size) if with_legs else None
        self._saturated_input = self.DeclareVectorInputPort("sensor_saturated", 1)
        self._state_input = self.DeclareVectorInputPort("plant_state", state_size)
        self._wrench_input = self.DeclareVectorInputPort("measured_wrench_S", WRENCH_SIZE)
        self._flags = flags_slice
        prerequisites = {
            port.ticket()
            for port in (self._force_input, self._legs_input, self._saturated_input, self._state_input, self._wrench_input)
            if port is not None
        }
        prerequisites.add(self.numeric_parameter_ticket(NumericParameterIndex(self._parameters_index)))
        self._output = self.DeclareVectorOutputPort("interlock", INTERLOCK.size, self._calc, prerequisites_of_calc=prerequisites)
        self.DeclarePerStepPublishEvent(self._check)

    def get_interlock_output_port(self):
        return self._output

    def SetParameters(self, context, parameters) -> None:
        """Writes an INTERLOCK_PARAMETERS vector into `context` (this system's)."""
        context.get_mutable_numeric_parameter(self._parameters_index).SetFromVector(np.asarray(parameters, dtype=float))

    def status(self, context) -> tuple[str, float, float]:
        """(reason name, value, limit) now."""
        code, value, limit = self._output.Eval(context)
        return REASONS[int(code)], float(value), float(limit)

    def _calc(self, context, output):
        output.SetFromVector(self._check_now(context))

    def _check_now(self, context) -> tuple[int, float, float]:
        # Hot path (the per-step check): one compiled call on the inputs' arrays.
        if self._legs_input is not None:
            flags, with_legs = self._legs_input.Eval(context)[self._flags], True
        else:
            flags, with_legs = _NO_FLAGS, False
        return interlock_step(
            context.get_numeric_parameter(self._parameters_index).get_value(),
            self._force_input.Eval(context),
            flags,
            with_legs,
            self._saturated_input.Eval(context),
            self._state_input.Eval(context),
            self._wrench_input.Eval(context),
        )

    def _check(self, context):
        # Every step: checked here, not through the output port (one Python callback
        # fewer per step).
        code = self._check_now(context)[0]
        if code > 0:
            return EventStatus.ReachedTermination(self, "interlock: " + REASONS[code])
        return EventStatus.Succeeded()
