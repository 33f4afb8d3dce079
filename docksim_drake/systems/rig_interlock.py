"""RigInterlock: stops the HIL rig safely when a limit is crossed (docs/hil_rig.md,
"Interlocks")."""

import math

import numpy as np
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem, NumericParameterIndex

from docksim_drake.systems.hunt_crossley_contact import CONTACT_FORCE
from docksim_drake.vectors import VectorLayout, WRENCH_SIZE

# Trip reasons, as the `interlock` output codes them (checked in this order).
REASONS = (
    "none",
    "non_finite",
    "contact_force",
    "leg_stroke",
    "leg_velocity",
    "sensor_saturation",
    "fk_not_converged",
    "stale_sensor",
    "following_error",
    "unexpected_force",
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
        ("stale_sensor_age", 1),  # Oldest the newest sensor sample may be [s] (inf: not checked).
        ("following_error_limit", 1),  # Largest |l_cmd − l| of a leg [m] (inf: not checked).
        ("unexpected_force", 1),  # A measured |F| above this while clear of the drogue trips [N] (inf: not checked).
        ("unexpected_torque", 1),  # The same for |τ| about S [N m].
        ("clearance", 1),  # Clear of the drogue: penetration δ below −clearance [m].
    ],
)

INTERLOCK = VectorLayout(
    "Interlock",
    [
        ("reason", 1),  # A REASONS code; 0 while every limit holds.
        ("value", 1),  # The quantity that crossed its limit (SI units; 1.0 for a flag).
        ("limit", 1),  # Its limit (1.0 for a flag).
    ],
)

_F_W = CONTACT_FORCE["F_W"]
_PENETRATION = CONTACT_FORCE["penetration"]


def interlock_check(
    parameters,
    contact_force,
    legs,
    saturated: float,
    measured_wrench,
    sample_age,
    finite: bool,
) -> tuple[int, float, float]:
    """(reason code, value, limit) of the first limit crossed, in the order of REASONS;
    (0, 0, 0) when all hold.

    `parameters` is an INTERLOCK_PARAMETERS sequence, `contact_force` a CONTACT_FORCE
    (the hardware contact's force and penetration), `legs` the hexapod's StewartLimitFlags
    followed by its following error [m] (None for a rig without leg state), `saturated`
    the sensor's full-scale flag, `measured_wrench` the WrenchVector the simulation
    receives (torque about S, then force), `sample_age` the age of the newest sensor
    sample it holds [s] (None without a sensor link), `finite` whether every signal of
    the loop is finite."""
    force_limit, stroke, velocity, saturation, fk, stale_age, following_limit, load_force, load_torque, clearance = parameters
    if not finite:
        return REASON_CODE["non_finite"], 1.0, 1.0
    fx, fy, fz = contact_force[_F_W]
    force = math.sqrt(fx * fx + fy * fy + fz * fz)
    if force > force_limit:
        return REASON_CODE["contact_force"], force, force_limit
    if legs is not None:
        if stroke > 0.5 and legs[0] > 0.5:
            return REASON_CODE["leg_stroke"], 1.0, 1.0
        if velocity > 0.5 and legs[1] > 0.5:
            return REASON_CODE["leg_velocity"], 1.0, 1.0
    if saturation > 0.5 and saturated > 0.5:
        return REASON_CODE["sensor_saturation"], 1.0, 1.0
    if legs is not None and fk > 0.5 and legs[3] > 0.5:
        return REASON_CODE["fk_not_converged"], 1.0, 1.0
    if sample_age is not None and sample_age > stale_age:
        return REASON_CODE["stale_sensor"], sample_age, stale_age
    if legs is not None and legs[4] > following_limit:
        return REASON_CODE["following_error"], legs[4], following_limit
    if contact_force[_PENETRATION] < -clearance:  # The probe is clear of the drogue: no load can be real.
        tx, ty, tz, mx, my, mz = measured_wrench
        measured = math.sqrt(mx * mx + my * my + mz * mz)
        if measured > load_force:
            return REASON_CODE["unexpected_force"], measured, load_force
        torque = math.sqrt(tx * tx + ty * ty + tz * tz)
        if torque > load_torque:
            return REASON_CODE["unexpected_force"], torque, load_torque
    return 0, 0.0, 0.0


class RigInterlock(LeafSystem):
    """The rig's safety interlocks (docs/hil_rig.md, "Interlocks"): the contact force,
    the legs' stroke, velocity and following error, the sensor's range, the forward
    kinematics, the stale-sensor watchdog, a load read while the probe is clear of the
    drogue, and a non-finite value anywhere in the loop.

    .. pydrake_system::

        name: RigInterlock
        input_ports:
        - contact_force
        - leg_state
        - sensor_saturated
        - plant_state
        - measured_wrench_S
        - sensor_sample_age
        output_ports:
        - interlock

    ``contact_force`` is the contact unit's (CONTACT_FORCE: the hardware contact),
    ``leg_state`` the hexapod's LEG_STATE (its limit flags at `flags_slice`, followed by
    its following error; absent for a rig built without it, `with_legs`),
    ``sensor_saturated`` the F/T table's flag, ``plant_state`` the simulation's state,
    ``measured_wrench_S`` what the simulation receives (WrenchVector), and
    ``sensor_sample_age`` the age of the newest sensor sample it holds [s] (from the
    SensorLink; absent without one, `with_link`).  ``interlock`` is INTERLOCK: the first
    limit crossed now.

    A per-step check ends the simulation (ReachedTermination, so that
    `Simulator.AdvanceTo` returns) at the first step after which a limit is crossed, before
    the simulation takes the next step: the trip latches because the run stops there (a
    HilSim needs a reset to run again), the hexapod holds the last command it was sent,
    the last safe pose, and nothing that crossed a limit reaches the simulated
    spacecraft.  The limits are numeric parameters (INTERLOCK_PARAMETERS).
    """

    def __init__(
        self,
        parameters,
        *,
        leg_state_size: int,
        flags_slice: slice,
        state_size: int,
        with_legs: bool = True,
        with_link: bool = False,
    ):
        super().__init__()
        if len(parameters) != INTERLOCK_PARAMETERS.size:
            raise ValueError(f"RigInterlock: {INTERLOCK_PARAMETERS.size} parameters expected, got {len(parameters)}")
        self._parameters_index = self.DeclareNumericParameter(BasicVector(np.asarray(parameters, dtype=float)))
        self._force_input = self.DeclareVectorInputPort("contact_force", CONTACT_FORCE.size)
        self._legs_input = self.DeclareVectorInputPort("leg_state", leg_state_size) if with_legs else None
        self._saturated_input = self.DeclareVectorInputPort("sensor_saturated", 1)
        self._state_input = self.DeclareVectorInputPort("plant_state", state_size)
        self._wrench_input = self.DeclareVectorInputPort("measured_wrench_S", WRENCH_SIZE)
        self._age_input = self.DeclareVectorInputPort("sensor_sample_age", 1) if with_link else None
        # The limit flags, then the following error right after them (LEG_STATE's order).
        self._legs = slice(flags_slice.start, flags_slice.stop + 1)
        prerequisites = {
            port.ticket()
            for port in (self._force_input, self._legs_input, self._saturated_input, self._state_input, self._wrench_input, self._age_input)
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
        force = self._force_input.Eval(context)
        wrench = self._wrench_input.Eval(context)
        age = self._age_input.Eval(context)[0] if self._age_input is not None else None
        finite = bool(
            np.isfinite(self._state_input.Eval(context)).all()
            and np.isfinite(wrench).all()
            and np.isfinite(force).all()
            and (age is None or math.isfinite(age))
        )
        legs = self._legs_input.Eval(context)[self._legs].tolist() if self._legs_input is not None else None
        output.SetFromVector(
            interlock_check(
                context.get_numeric_parameter(self._parameters_index).get_value().tolist(),
                force.tolist(),
                legs,
                self._saturated_input.Eval(context)[0],
                wrench.tolist(),
                age,
                finite,
            )
        )

    def _check(self, context):
        code = self._output.Eval(context)[0]
        if code > 0.5:
            return EventStatus.ReachedTermination(self, "interlock: " + REASONS[int(code)])
        return EventStatus.Succeeded()
