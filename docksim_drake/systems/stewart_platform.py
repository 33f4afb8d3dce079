"""StewartPlatform: the HIL rig's hexapod, from the commanded platform pose to the achieved one."""

from __future__ import annotations

import math
from dataclasses import astuple, dataclass, fields
from typing import NamedTuple

import numpy as np
from pydrake.common.containers import namedview
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialVelocity
from pydrake.systems.framework import BasicVector, LeafSystem, NumericParameterIndex, ValueProducer

from docksim_drake.stewart import (
    DEFAULT_STROKE,
    StewartGeometry,
    forward_kinematics_pose,
    jacobian_times,
    matrix_inverse6,
    pose_leg_lengths,
    pose_legs_and_jacobian,
    servo_discretization,
)
from docksim_drake.vectors import POSE_SIZE, VELOCITY_SIZE, pose_vector, rotation_rows

# The numeric parameters, in the order of the Context's parameter vector.
StewartParametersVector = namedview(
    "StewartParametersVector",
    (
        "servo_frequency",
        "damping_ratio",
        "velocity_limit",
        "acceleration_limit",
        "stroke",
        "encoder_resolution",
        "fk_tolerance",
        "fk_max_iterations",
    ),
)

# The `limit_flags` output: 1.0 when the limit was active at the last update.
StewartLimitFlags = namedview("StewartLimitFlags", ("stroke", "velocity", "acceleration", "fk_not_converged"))
LIMIT_FLAGS_SIZE = 4


@dataclass(frozen=True)
class StewartParameters:
    """The hexapod's numeric parameters (a sweep changes them in the Context, no rebuild).

    The thesis gives no servo figures; the defaults are assumptions for a high-dynamic
    electromechanical hexapod, to be replaced by the chosen hardware's data.
    """

    servo_frequency: float = 100.0  # [Hz] leg servo closed-loop natural frequency (assumption).
    damping_ratio: float = 0.7  # [-] leg servo damping ratio (assumption).
    # [m/s] per leg: twice the thesis's Table 5.1 TCP speed of 0.1 m/s (assumption).
    velocity_limit: float = 0.2
    # [m/s²] per leg, not in Table 5.1: ~2 g, above the ≈17 m/s² of the thesis's 4 kN
    # peak shear on the ≈240 kg reduced mass (assumption).
    acceleration_limit: float = 20.0
    stroke: float = DEFAULT_STROKE  # [m] ± about the neutral leg length.
    encoder_resolution: float = 1e-6  # [m] leg encoder step, 0 = exact (assumption: a 1 µm encoder).
    fk_tolerance: float = 1e-9  # [m] largest leg-length residual of the forward kinematics.
    fk_max_iterations: int = 10  # [-] Newton steps allowed per update.

    def __post_init__(self):
        def positive(name, allow_inf=False):
            value = getattr(self, name)
            if not (value > 0.0 and (allow_inf or math.isfinite(value))):
                raise ValueError(f"StewartParameters.{name} must be positive, got {value!r}")

        positive("servo_frequency")
        positive("velocity_limit", allow_inf=True)
        positive("acceleration_limit", allow_inf=True)
        positive("stroke")
        positive("fk_tolerance")
        if not (math.isfinite(self.damping_ratio) and self.damping_ratio >= 0.0):
            raise ValueError(f"StewartParameters.damping_ratio must be non-negative, got {self.damping_ratio!r}")
        if not (math.isfinite(self.encoder_resolution) and self.encoder_resolution >= 0.0):
            raise ValueError(
                f"StewartParameters.encoder_resolution must be non-negative (0 = exact), got {self.encoder_resolution!r}"
            )
        if not (self.fk_max_iterations >= 1 and float(self.fk_max_iterations).is_integer()):
            raise ValueError(
                f"StewartParameters.fk_max_iterations must be a positive integer, got {self.fk_max_iterations!r}"
            )

    def to_vector(self) -> np.ndarray:
        """The Context's parameter vector (`StewartParametersVector` layout)."""
        return np.array(astuple(self), dtype=float)

    @classmethod
    def from_vector(cls, vector) -> StewartParameters:
        values = list(np.asarray(vector, dtype=float))
        kwargs = {f.name: v for f, v in zip(fields(cls), values)}
        kwargs["fk_max_iterations"] = int(kwargs["fk_max_iterations"])
        return cls(**kwargs)


class StewartStateIndex(NamedTuple):
    """Layout of the discrete state vector (SI units)."""

    leg_lengths: slice = slice(0, 6)  # True leg lengths [m] (before the encoders).
    leg_velocities: slice = slice(6, 12)  # Leg rates [m/s].
    pose_HPl: slice = slice(12, 19)  # Achieved X_HPl, PoseVector layout (the FK warm start).
    fk_iterations: int = 19  # Newton steps of the last forward kinematics.
    limit_flags: slice = slice(20, 24)  # StewartLimitFlags of the last update.


STATE = StewartStateIndex()
STATE_SIZE = 24


class StewartPlatform(LeafSystem):
    """The HIL rig's 6-6 Stewart platform (the kinematics of `docksim_drake/stewart.py`),
    periodic at ``period``: per-leg servos with limits and encoders, and forward kinematics
    for the achieved platform pose.

    .. pydrake_system::

        name: StewartPlatform
        input_ports:
        - platform_pose_command
        - platform_velocity_command
        output_ports:
        - platform_pose
        - platform_velocity
        - leg_lengths
        - leg_velocities
        - leg_length_commands
        - fk_iterations
        - limit_flags

    Ports (SI units; L is the lab, H the hexapod base fixed in L at ``X_LH``, Pl the
    platform): ``platform_pose_command`` is the commanded X_LPl (PoseVector, 7) and
    ``platform_velocity_command`` the commanded V_LPl (SpatialVelocityVector, 6: in L, at
    the Pl origin, expressed in L).  ``platform_pose`` and ``platform_velocity`` are the
    achieved X_LPl and V_LPl in the same layouts; ``leg_lengths`` (6) [m] are what the leg
    encoders read; ``leg_velocities`` (6) [m/s]; ``leg_length_commands`` (6) [m] the
    inverse kinematics of the command; ``fk_iterations`` (1) the Newton steps of the last
    forward kinematics; ``limit_flags`` (4, `StewartLimitFlags`) 1.0 where a limit was
    active.

    Non-ideal (``ideal=False``), at every period each leg's closed loop
    l̈ = ω_n² (l_cmd − l) − 2ζ ω_n l̇, l_cmd the inverse kinematics of the pose command, is
    advanced by its exact zero-order-hold discretisation (`servo_discretization`, cached
    on the parameters).  Then the limits, in this order: the change of rate over the step
    is clipped to ± acceleration_limit · period, the rate to ± velocity_limit (a clipped leg
    moves by the trapezoid of its rates, i.e. at constant acceleration over the step), and
    a leg beyond its stroke stops at the stop with zero rate.  The encoders quantise the
    lengths to multiples of ``encoder_resolution`` (round to nearest); forward kinematics
    of those, warm-started from the last achieved pose, gives the achieved pose, and the
    achieved twist is J⁻¹ at that pose times the leg rates.  All of it is discrete state
    (`STATE` layout), so the outputs depend on the state only: no direct feedthrough
    except ``leg_length_commands``, and the hexapod breaks algebraic loops.  The velocity
    command is not used by the servo (`SetInitialState` starts the legs at its rates).
    If the forward kinematics does not converge (or meets a singular Jacobian) the
    ``fk_not_converged`` flag is set and the last finite iterate is kept.

    Ideal (``ideal=True``): the legs follow the command exactly with no lag, as direct
    feedthrough: ``platform_pose`` and ``platform_velocity`` are the commands,
    ``leg_lengths`` their inverse kinematics, ``leg_velocities`` J · V.  The flags are
    still computed, from the command: stroke (a leg outside it), velocity (|l̇| above the
    limit) and acceleration (the change of l̇ since the last update, over the period).

    Numeric parameters (`StewartParameters`, `StewartParametersVector` layout) are read
    from the Context: `SetPlatformParameters` writes them.  `SetInitialState` puts the
    legs at rest on a given pose and twist, so that a run starts with no servo transient.
    """

    def __init__(
        self,
        geometry: StewartGeometry = StewartGeometry(),
        period: float = 1e-4,
        X_LH: RigidTransform = RigidTransform(),
        ideal: bool = False,
        parameters: StewartParameters = StewartParameters(),
    ):
        super().__init__()
        if not period > 0.0:
            raise ValueError(f"the period must be positive, got {period!r} s")
        self._geometry = geometry
        self._period = float(period)
        self._ideal = bool(ideal)
        self._X_LH = RigidTransform(X_LH)
        self._joints = geometry.joints
        self._l0 = geometry.neutral_leg_length
        q = pose_vector(X_LH).tolist()
        self._q_LH = tuple(q[:4])
        self._p_LH = tuple(q[4:])
        self._R_LH = rotation_rows(*self._q_LH)
        w, x, y, z = self._q_LH
        self._q_HL = (w, -x, -y, -z)
        r = self._R_LH
        self._R_HL = (r[0], r[3], r[6], r[1], r[4], r[7], r[2], r[5], r[8])

        self._pose_input = self.DeclareVectorInputPort("platform_pose_command", POSE_SIZE)
        self._velocity_input = self.DeclareVectorInputPort("platform_velocity_command", VELOCITY_SIZE)
        self._parameter_index = self.DeclareNumericParameter(BasicVector(parameters.to_vector()))
        home = pose_vector(geometry.home_pose).tolist()
        default_state = [self._l0] * 6 + [0.0] * 6 + home + [0.0] + [0.0] * LIMIT_FLAGS_SIZE
        self._state_index = self.DeclareDiscreteState(np.array(default_state))

        parameter_ticket = self.numeric_parameter_ticket(NumericParameterIndex(self._parameter_index))
        state_ticket = self.discrete_state_ticket(self._state_index)
        pose_ticket = self._pose_input.ticket()
        velocity_ticket = self._velocity_input.ticket()
        self._servo_cache = self.DeclareCacheEntry(
            "servo constants (a00, a01, a10, a11, b0, b1, v_max, dv_max, l_min, l_max, resolution,"
            " fk_tolerance, fk_max_iterations)",
            ValueProducer(allocate=lambda: AbstractValue.Make((0.0,) * 13), calc=self._calc_servo),
            prerequisites_of_calc={parameter_ticket},
        )
        self._achieved_cache = self.DeclareCacheEntry(
            "kinematics at the achieved pose (leg lengths, J⁻¹ row-major, V_HPl)",
            ValueProducer(allocate=lambda: AbstractValue.Make((None, None, None)), calc=self._calc_achieved),
            prerequisites_of_calc={state_ticket},
        )
        self._command_cache = self.DeclareCacheEntry(
            "command kinematics (pose_HPl, leg lengths, Jacobian or None)",
            ValueProducer(allocate=lambda: AbstractValue.Make((None, None, None)), calc=self._calc_command),
            prerequisites_of_calc={pose_ticket},
        )

        def vector_output(name, size, calc, prerequisites):
            return self.DeclareVectorOutputPort(name, size, calc, prerequisites_of_calc=prerequisites)

        commands = {self._command_cache.ticket()}
        if self._ideal:
            pose_calc, pose_prerequisites = self._calc_pose_ideal, {pose_ticket}
            velocity_calc, velocity_prerequisites = self._calc_velocity_ideal, {velocity_ticket}
            lengths_calc, lengths_prerequisites = self._calc_leg_commands, commands
            rates_calc, rates_prerequisites = self._calc_rates_ideal, commands | {velocity_ticket}
            flags_calc = self._calc_flags_ideal
            flags_prerequisites = commands | {velocity_ticket, self._servo_cache.ticket(), state_ticket}
            update = self._follow_update
        else:
            pose_calc, pose_prerequisites = self._calc_pose, {state_ticket}
            velocity_calc, velocity_prerequisites = self._calc_velocity, {self._achieved_cache.ticket()}
            lengths_calc, lengths_prerequisites = self._calc_encoder_lengths, {state_ticket, parameter_ticket}
            rates_calc, rates_prerequisites = self._calc_rates, {state_ticket}
            flags_calc, flags_prerequisites = self._calc_flags, {state_ticket}
            update = self._servo_update
        self._pose_output = vector_output("platform_pose", POSE_SIZE, pose_calc, pose_prerequisites)
        self._velocity_output = vector_output(
            "platform_velocity", VELOCITY_SIZE, velocity_calc, velocity_prerequisites
        )
        self._lengths_output = vector_output("leg_lengths", 6, lengths_calc, lengths_prerequisites)
        self._rates_output = vector_output("leg_velocities", 6, rates_calc, rates_prerequisites)
        self._leg_commands_output = vector_output("leg_length_commands", 6, self._calc_leg_commands, commands)
        self._iterations_output = vector_output("fk_iterations", 1, self._calc_iterations, {state_ticket})
        self._flags_output = vector_output("limit_flags", LIMIT_FLAGS_SIZE, flags_calc, flags_prerequisites)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, update)

    # -- Accessors ------------------------------------------------------------------

    @property
    def geometry(self) -> StewartGeometry:
        return self._geometry

    @property
    def period(self) -> float:
        return self._period

    @property
    def ideal(self) -> bool:
        return self._ideal

    @property
    def X_LH(self) -> RigidTransform:
        return RigidTransform(self._X_LH)

    def get_platform_pose_command_input_port(self):
        return self._pose_input

    def get_platform_velocity_command_input_port(self):
        return self._velocity_input

    def get_platform_pose_output_port(self):
        return self._pose_output

    def get_platform_velocity_output_port(self):
        return self._velocity_output

    def get_leg_lengths_output_port(self):
        return self._lengths_output

    def get_leg_velocities_output_port(self):
        return self._rates_output

    def get_leg_length_commands_output_port(self):
        return self._leg_commands_output

    def get_fk_iterations_output_port(self):
        return self._iterations_output

    def get_limit_flags_output_port(self):
        return self._flags_output

    def discrete_state_index(self):
        """The index of the discrete state group (laid out as `STATE`)."""
        return self._state_index

    def SetPlatformParameters(self, context, parameters: StewartParameters) -> None:
        """Writes the numeric parameters into ``context`` (validated by StewartParameters)."""
        context.get_mutable_numeric_parameter(self._parameter_index).SetFromVector(parameters.to_vector())

    def GetPlatformParameters(self, context) -> StewartParameters:
        """The numeric parameters in ``context``."""
        return StewartParameters.from_vector(context.get_numeric_parameter(self._parameter_index).get_value())

    def SetInitialState(self, context, X_LPl0: RigidTransform, V_LPl0=None) -> None:
        """Puts the hexapod at ``X_LPl0`` moving with ``V_LPl0`` (a SpatialVelocity or a
        6-vector [w; v] in L at the Pl origin; default at rest): legs at the inverse
        kinematics, rates J · V, the achieved pose and twist equal to the given ones, so a
        run starts with no servo transient.  The stroke and velocity flags are set if the
        pose or the twist is already beyond them (the caller decides whether to refuse)."""
        if V_LPl0 is None:
            V_L = [0.0] * 6
        elif isinstance(V_LPl0, SpatialVelocity):
            V_L = V_LPl0.get_coeffs().tolist()
        else:
            V_L = [float(v) for v in V_LPl0]
        pose_HPl = self._pose_in_H(pose_vector(X_LPl0).tolist())
        lengths, J = pose_legs_and_jacobian(self._joints, pose_HPl)
        rates = jacobian_times(J, self._rotate6(self._R_HL, V_L))
        p = StewartParametersVector(context.get_numeric_parameter(self._parameter_index).get_value())
        lo, hi = self._l0 - p.stroke, self._l0 + p.stroke
        flags = [
            float(any(not lo <= x <= hi for x in lengths)),
            float(any(abs(x) > p.velocity_limit for x in rates)),
            0.0,
            0.0,
        ]
        state = lengths + rates + list(pose_HPl) + [0.0] + flags
        context.SetDiscreteState(self._state_index, np.array(state))

    # -- Frame changes on floats ----------------------------------------------------

    def _pose_in_H(self, pose_L) -> tuple:
        """X_HPl = X_HL · X_LPl for a pose 7-list of X_LPl (quaternion normalised, qw ≥ 0)."""
        aw, ax, ay, az = self._q_HL
        bw, bx, by, bz, px, py, pz = pose_L
        w = aw * bw - ax * bx - ay * by - az * bz
        x = aw * bx + ax * bw + ay * bz - az * by
        y = aw * by - ax * bz + ay * bw + az * bx
        z = aw * bz + ax * by - ay * bx + az * bw
        n = math.sqrt(w * w + x * x + y * y + z * z)
        if w < 0.0:
            n = -n
        ox, oy, oz = self._p_LH
        dx, dy, dz = px - ox, py - oy, pz - oz
        r = self._R_HL
        return (
            w / n, x / n, y / n, z / n,
            r[0] * dx + r[1] * dy + r[2] * dz,
            r[3] * dx + r[4] * dy + r[5] * dz,
            r[6] * dx + r[7] * dy + r[8] * dz,
        )  # fmt: skip

    def _pose_in_L(self, pose_H) -> list:
        """X_LPl = X_LH · X_HPl for a pose 7-list of X_HPl."""
        aw, ax, ay, az = self._q_LH
        bw, bx, by, bz, px, py, pz = pose_H
        w = aw * bw - ax * bx - ay * by - az * bz
        x = aw * bx + ax * bw + ay * bz - az * by
        y = aw * by - ax * bz + ay * bw + az * bx
        z = aw * bz + ax * by - ay * bx + az * bw
        if w < 0.0:
            w, x, y, z = -w, -x, -y, -z
        ox, oy, oz = self._p_LH
        r = self._R_LH
        return [
            w, x, y, z,
            ox + r[0] * px + r[1] * py + r[2] * pz,
            oy + r[3] * px + r[4] * py + r[5] * pz,
            oz + r[6] * px + r[7] * py + r[8] * pz,
        ]  # fmt: skip

    @staticmethod
    def _rotate6(r, V) -> list:
        """Both halves of a 6-vector [w; v] re-expressed by the row-major rotation r."""
        wx, wy, wz, vx, vy, vz = V
        return [
            r[0] * wx + r[1] * wy + r[2] * wz,
            r[3] * wx + r[4] * wy + r[5] * wz,
            r[6] * wx + r[7] * wy + r[8] * wz,
            r[0] * vx + r[1] * vy + r[2] * vz,
            r[3] * vx + r[4] * vy + r[5] * vz,
            r[6] * vx + r[7] * vy + r[8] * vz,
        ]

    # -- Cache entries ----------------------------------------------------------------

    def _calc_servo(self, context, value):
        p = StewartParametersVector(context.get_numeric_parameter(self._parameter_index).get_value().tolist())
        value.set_value(
            servo_discretization(p.servo_frequency, p.damping_ratio, self._period)
            + (
                p.velocity_limit,
                p.acceleration_limit * self._period,
                self._l0 - p.stroke,
                self._l0 + p.stroke,
                p.encoder_resolution,
                p.fk_tolerance,
                int(p.fk_max_iterations),
            )
        )

    def _calc_achieved(self, context, value):
        x = self._state(context).tolist()
        lengths, J = pose_legs_and_jacobian(self._joints, x[STATE.pose_HPl])
        J_inverse = matrix_inverse6(J)
        value.set_value((lengths, J_inverse, jacobian_times(J_inverse, x[STATE.leg_velocities])))

    def _calc_command(self, context, value):
        pose_HPl = self._pose_in_H(self._pose_input.Eval(context).tolist())
        if self._ideal:
            lengths, J = pose_legs_and_jacobian(self._joints, pose_HPl)
        else:
            lengths, J = pose_leg_lengths(self._joints, pose_HPl), None
        value.set_value((pose_HPl, lengths, J))

    # -- Discrete updates ---------------------------------------------------------------

    def _servo_update(self, context, discrete_state):
        # Hot path (10 000 per simulated second): plain floats, one state write.
        a00, a01, a10, a11, b0, b1, v_max, dv_max, lo, hi, resolution, tolerance, max_iterations = (
            self._servo_cache.Eval(context)
        )
        x = discrete_state.value(self._state_index).tolist()  # Pre-initialised to the state.
        commands = self._command_cache.Eval(context)[1]
        half_T = 0.5 * self._period
        stroke_hit = velocity_hit = acceleration_hit = False
        lengths = []
        rates = []
        for i in range(6):
            l, v, c = x[i], x[6 + i], commands[i]
            l_next = a00 * l + a01 * v + b0 * c
            v_next = a10 * l + a11 * v + b1 * c
            limited = False
            if v_next - v > dv_max:
                v_next, limited, acceleration_hit = v + dv_max, True, True
            elif v - v_next > dv_max:
                v_next, limited, acceleration_hit = v - dv_max, True, True
            if v_next > v_max:
                v_next, limited, velocity_hit = v_max, True, True
            elif v_next < -v_max:
                v_next, limited, velocity_hit = -v_max, True, True
            if limited:
                l_next = l + half_T * (v + v_next)
            if l_next > hi:
                l_next, v_next, stroke_hit = hi, 0.0, True
            elif l_next < lo:
                l_next, v_next, stroke_hit = lo, 0.0, True
            lengths.append(l_next)
            rates.append(v_next)
        if resolution > 0.0:
            floor = math.floor
            measured = [resolution * floor(l / resolution + 0.5) for l in lengths]
        else:
            measured = lengths
        # Warm start: the last achieved pose, with its legs and J⁻¹ (cached, and usually
        # already evaluated this step for the platform_velocity output).
        fitted, J_inverse, _ = self._achieved_cache.Eval(context)
        solution = forward_kinematics_pose(
            self._joints, measured, x[STATE.pose_HPl], tolerance, max_iterations, (fitted, J_inverse)
        )
        state = lengths + rates
        state += solution.pose
        state += (
            float(solution.iterations),
            float(stroke_hit),
            float(velocity_hit),
            float(acceleration_hit),
            float(not solution.converged),
        )
        discrete_state.set_value(self._state_index, np.array(state))

    def _follow_update(self, context, discrete_state):
        pose_HPl, lengths, _ = self._command_cache.Eval(context)
        rates = self._rates_output.Eval(context).tolist()
        previous = discrete_state.value(self._state_index)[STATE.leg_velocities].tolist()
        flags = self._ideal_flags(self._servo_cache.Eval(context), lengths, rates, previous)
        state = lengths + rates + list(pose_HPl) + [0.0] + flags
        discrete_state.set_value(self._state_index, np.array(state))

    # -- Outputs, non-ideal (from the state) --------------------------------------------

    def _state(self, context) -> np.ndarray:
        return context.get_discrete_state(self._state_index).get_value()

    def _calc_pose(self, context, output):
        output.SetFromVector(self._pose_in_L(self._state(context)[STATE.pose_HPl].tolist()))

    def _calc_velocity(self, context, output):
        output.SetFromVector(self._rotate6(self._R_LH, self._achieved_cache.Eval(context)[2]))

    def _calc_encoder_lengths(self, context, output):
        lengths = self._state(context)[STATE.leg_lengths]
        resolution = context.get_numeric_parameter(self._parameter_index).get_value()[5]
        if resolution > 0.0:
            lengths = resolution * np.floor(lengths / resolution + 0.5)
        output.SetFromVector(lengths)

    def _calc_rates(self, context, output):
        output.SetFromVector(self._state(context)[STATE.leg_velocities])

    def _calc_iterations(self, context, output):
        output.SetAtIndex(0, self._state(context)[STATE.fk_iterations])

    def _calc_flags(self, context, output):
        output.SetFromVector(self._state(context)[STATE.limit_flags])

    # -- Outputs, both modes and ideal (direct feedthrough of the command) ----------------

    def _calc_leg_commands(self, context, output):
        output.SetFromVector(self._command_cache.Eval(context)[1])

    def _calc_pose_ideal(self, context, output):
        output.SetFromVector(self._pose_input.Eval(context))

    def _calc_velocity_ideal(self, context, output):
        output.SetFromVector(self._velocity_input.Eval(context))

    def _calc_rates_ideal(self, context, output):
        J = self._command_cache.Eval(context)[2]
        V_H = self._rotate6(self._R_HL, self._velocity_input.Eval(context).tolist())
        output.SetFromVector(jacobian_times(J, V_H))

    def _calc_flags_ideal(self, context, output):
        _, lengths, _ = self._command_cache.Eval(context)
        rates = self._rates_output.Eval(context).tolist()
        previous = self._state(context)[STATE.leg_velocities].tolist()
        output.SetFromVector(self._ideal_flags(self._servo_cache.Eval(context), lengths, rates, previous))

    @staticmethod
    def _ideal_flags(constants, lengths, rates, previous) -> list:
        """The flags of legs that follow the command: stroke, velocity, and acceleration as the
        change of rate since the last update (``previous``)."""
        v_max, dv_max, lo, hi = constants[6:10]
        return [
            float(any(not lo <= x <= hi for x in lengths)),
            float(any(abs(x) > v_max for x in rates)),
            float(any(abs(r - q) > dv_max for r, q in zip(rates, previous))),
            0.0,
        ]
