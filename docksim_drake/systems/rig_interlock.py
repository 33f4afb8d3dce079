"""RigInterlock: stops the HIL rig safely when a limit is crossed (docs/hil_rig.md,
"Interlocks")."""

import math

import numpy as np
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem, NumericParameterIndex

from docksim_drake.core.jit import njit
from docksim_drake.systems.hunt_crossley_contact import CONTACT_FORCE
from docksim_drake.physics.vectors import VectorLayout, WRENCH_SIZE, rotation_rows

# Trip reasons, as the `interlock` output codes them (checked in this order, but
# `loop_energy`, checked right after `non_finite`: the loop-energy guard, which holds
# whatever the interlocks are, and ends the run `diverged`, not `interlock`).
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
    "loop_energy",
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

LOOP_ENERGY_PARAMETERS = VectorLayout(
    "LoopEnergyParameters",
    [
        ("kinetic_energy_limit", 1),  # Largest kinetic energy of the simulated pair [J] (inf: not checked).
        ("chaser_mass", 1),  # [kg].
        ("chaser_inertia", 3),  # Principal moments about the CoM, in the body frame [kg m²].
        ("target_mass", 1),
        ("target_inertia", 3),
    ],
)
NO_LOOP_ENERGY_CHECK = np.array([math.inf, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0])

INTERLOCK = VectorLayout(
    "Interlock",
    [
        ("reason", 1),  # A REASONS code; 0 while every limit holds.
        ("value", 1),  # The quantity that crossed its limit (SI units; 1.0 for a flag).
        ("limit", 1),  # Its limit (1.0 for a flag).
    ],
)

_F_W = CONTACT_FORCE["F_W"].start
_PENETRATION = CONTACT_FORCE["penetration"]
(
    _NON_FINITE,
    _CONTACT_FORCE,
    _LEG_STROKE,
    _LEG_VELOCITY,
    _SENSOR_SATURATION,
    _FK_NOT_CONVERGED,
    _STALE_SENSOR,
    _FOLLOWING_ERROR,
    _UNEXPECTED_FORCE,
    _LOOP_ENERGY,
) = (REASON_CODE[name] for name in REASONS[1:])
_NONE = np.zeros(0)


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
    code, value, limit = interlock_check_arrays(
        np.asarray(parameters, dtype=float),
        np.asarray(contact_force, dtype=float),
        np.asarray(legs if legs is not None else (), dtype=float),
        legs is not None,
        float(saturated),
        np.asarray(measured_wrench, dtype=float),
        0.0 if sample_age is None else float(sample_age),
        sample_age is not None,
        bool(finite),
    )
    return int(code), value, limit


@njit
def interlock_check_arrays(parameters, contact_force, legs, with_legs, saturated, measured_wrench, sample_age, with_age, finite):
    """`interlock_check` on float64 arrays, compiled (`with_legs`, `with_age` False: no
    `legs`, no `sample_age`)."""
    force_limit, stroke, velocity, saturation, fk = parameters[0], parameters[1], parameters[2], parameters[3], parameters[4]
    stale_age, following_limit, load_force, load_torque, clearance = (
        parameters[5], parameters[6], parameters[7], parameters[8], parameters[9]
    )  # fmt: skip
    if not finite:
        return _NON_FINITE, 1.0, 1.0
    fx, fy, fz = contact_force[_F_W], contact_force[_F_W + 1], contact_force[_F_W + 2]
    force = math.sqrt(fx * fx + fy * fy + fz * fz)
    if force > force_limit:
        return _CONTACT_FORCE, force, force_limit
    if with_legs:
        if stroke > 0.5 and legs[0] > 0.5:
            return _LEG_STROKE, 1.0, 1.0
        if velocity > 0.5 and legs[1] > 0.5:
            return _LEG_VELOCITY, 1.0, 1.0
    if saturation > 0.5 and saturated > 0.5:
        return _SENSOR_SATURATION, 1.0, 1.0
    if with_legs and fk > 0.5 and legs[3] > 0.5:
        return _FK_NOT_CONVERGED, 1.0, 1.0
    if with_age and sample_age > stale_age:
        return _STALE_SENSOR, sample_age, stale_age
    if with_legs and legs[4] > following_limit:
        return _FOLLOWING_ERROR, legs[4], following_limit
    if contact_force[_PENETRATION] < -clearance:  # The probe is clear of the drogue: no load can be real.
        mx, my, mz = measured_wrench[3], measured_wrench[4], measured_wrench[5]
        measured = math.sqrt(mx * mx + my * my + mz * mz)
        if measured > load_force:
            return _UNEXPECTED_FORCE, measured, load_force
        tx, ty, tz = measured_wrench[0], measured_wrench[1], measured_wrench[2]
        torque = math.sqrt(tx * tx + ty * ty + tz * tz)
        if torque > load_torque:
            return _UNEXPECTED_FORCE, torque, load_torque
    return 0, 0.0, 0.0


@njit
def all_finite(values) -> bool:
    """True when every entry of the float64 array `values` is finite."""
    total = 0.0
    for v in values:
        total += v * 0.0  # NaN for ±inf and NaN, else 0 (a sum of the values could overflow).
    return total == 0.0


@njit
def free_body_kinetic_energy(state, q0, v0, mass, I0, I1, I2) -> float:
    """½ m |v|² + ½ ω_B·I ω_B of a free body in a MultibodyPlant state: its quaternion at
    q0, its spatial velocity [ω_W, v_W] at v0, principal moments I in its body frame."""
    r = rotation_rows(state[q0], state[q0 + 1], state[q0 + 2], state[q0 + 3])  # R_WB, row by row (normalised there).
    wx, wy, wz = state[v0], state[v0 + 1], state[v0 + 2]
    bx = r[0] * wx + r[3] * wy + r[6] * wz  # ω_B = R_WBᵀ ω_W.
    by = r[1] * wx + r[4] * wy + r[7] * wz
    bz = r[2] * wx + r[5] * wy + r[8] * wz
    vx, vy, vz = state[v0 + 3], state[v0 + 4], state[v0 + 5]
    return 0.5 * mass * (vx * vx + vy * vy + vz * vz) + 0.5 * (I0 * bx * bx + I1 * by * by + I2 * bz * bz)


@njit
def interlock_step(parameters, contact_force, legs, with_legs, saturated, state, wrench, age, with_age, energy, bodies):
    """`interlock_check_arrays` with the non-finite check of the plant state, the measured
    wrench, the contact force and the sample age done here, and the loop-energy guard
    (`energy`: LOOP_ENERGY_PARAMETERS; `bodies`: the chaser's and the target's (q0, v0)
    in the state): the per-step check in one compiled call (`saturated` and `age` are
    1-vectors)."""
    finite = all_finite(state) and all_finite(wrench) and all_finite(contact_force) and (not with_age or all_finite(age))
    if finite and energy[0] < math.inf:
        kinetic = free_body_kinetic_energy(state, bodies[0], bodies[1], energy[1], energy[2], energy[3], energy[4]) + free_body_kinetic_energy(
            state, bodies[2], bodies[3], energy[5], energy[6], energy[7], energy[8]
        )
        if kinetic > energy[0]:
            return _LOOP_ENERGY, kinetic, energy[0]
    return interlock_check_arrays(
        parameters, contact_force, legs, with_legs, saturated[0], wrench, age[0] if with_age else 0.0, with_age, finite
    )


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
        period: float | None = None,
        bodies: tuple[int, int, int, int] = (0, 0, 0, 0),
    ):
        super().__init__()
        if len(parameters) != INTERLOCK_PARAMETERS.size:
            raise ValueError(f"RigInterlock: {INTERLOCK_PARAMETERS.size} parameters expected, got {len(parameters)}")
        self._parameters_index = self.DeclareNumericParameter(BasicVector(np.asarray(parameters, dtype=float)))
        # The loop-energy guard: off (inf) until SetLoopEnergyParameters; `bodies` are the
        # chaser's and the target's (q0, v0) in the plant state.
        self._energy_index = self.DeclareNumericParameter(BasicVector(NO_LOOP_ENERGY_CHECK.copy()))
        self._bodies = np.asarray(bodies, dtype=np.int64)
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
        prerequisites.add(self.numeric_parameter_ticket(NumericParameterIndex(self._energy_index)))
        self._output = self.DeclareVectorOutputPort("interlock", INTERLOCK.size, self._calc, prerequisites_of_calc=prerequisites)
        if period is None:
            self.DeclarePerStepPublishEvent(self._check)
        else:  # At the loop period: the sensor's own sample times are Simulator stops too.
            self.DeclarePeriodicPublishEvent(period, 0.0, self._check)

    def get_interlock_output_port(self):
        return self._output

    def SetParams(self, context, parameters) -> None:
        """Writes an INTERLOCK_PARAMETERS vector into `context` (this system's)."""
        context.get_mutable_numeric_parameter(self._parameters_index).SetFromVector(np.asarray(parameters, dtype=float))

    def GetParams(self, context) -> np.ndarray:
        """The INTERLOCK_PARAMETERS vector in `context` (this system's)."""
        return context.get_numeric_parameter(self._parameters_index).get_value().copy()

    def SetLoopEnergyParameters(self, context, parameters) -> None:
        """Writes a LOOP_ENERGY_PARAMETERS vector into `context` (this system's)."""
        context.get_mutable_numeric_parameter(self._energy_index).SetFromVector(np.asarray(parameters, dtype=float))

    def status(self, context) -> tuple[str, float, float]:
        """(reason name, value, limit) now."""
        code, value, limit = self._output.Eval(context)
        return REASONS[int(code)], float(value), float(limit)

    def _calc(self, context, output):
        output.SetFromVector(self._check_now(context))

    def _check_now(self, context) -> tuple[int, float, float]:
        # Hot path (every loop step): one compiled call on the inputs' arrays.
        legs = self._legs_input.Eval(context)[self._legs] if self._legs_input is not None else _NONE
        age = self._age_input.Eval(context) if self._age_input is not None else _NONE
        return interlock_step(
            context.get_numeric_parameter(self._parameters_index).get_value(),
            self._force_input.Eval(context),
            legs,
            self._legs_input is not None,
            self._saturated_input.Eval(context),
            self._state_input.Eval(context),
            self._wrench_input.Eval(context),
            age,
            self._age_input is not None,
            context.get_numeric_parameter(self._energy_index).get_value(),
            self._bodies,
        )

    def _check(self, context):
        # Checked here, not through the output port (one Python callback fewer per step).
        code = self._check_now(context)[0]
        if code > 0:
            return EventStatus.ReachedTermination(self, ("" if code == _LOOP_ENERGY else "interlock: ") + REASONS[code])
        return EventStatus.Succeeded()
