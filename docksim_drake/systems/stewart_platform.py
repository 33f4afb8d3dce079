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
from pydrake.systems.framework import (
    BasicVector,
    DiscreteStateIndex,
    LeafSystem,
    NumericParameterIndex,
    ValueProducer,
)

from docksim_drake.core.jit import njit
from docksim_drake.physics.stewart import (
    DEFAULT_STROKE,
    StewartGeometry,
    encoder_reading,
    encoder_value,
    forward_kinematics_into,
    jacobian_times,
    leg_lengths_into,
    legs_and_jacobian_into,
    pose_leg_lengths,
    pose_legs_and_jacobian,
    servo_constants,
    servo_discretization,
    solve6_into,
)
from docksim_drake.physics.vectors import FRAME_KINEMATICS, POSE_SIZE, VELOCITY_SIZE, VectorLayout, pose_vector, quaternion_product, rotation_rows, unit_quaternion_product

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


class StewartParameterError(ValueError):
    """A StewartParameters field out of its range: `field` is its name, `problem` what is
    wrong with its value (so that a scenario's check names its own field without reading
    the message)."""

    def __init__(self, field: str, problem: str):
        super().__init__(f"StewartParameters.{field} {problem}")
        self.field, self.problem = field, problem


@dataclass(frozen=True)
class StewartParameters:
    """The hexapod's numeric parameters (a sweep changes them in the Context, no rebuild).

    The thesis gives no servo figures; the defaults are assumptions for a high-dynamic
    electromechanical hexapod, to be replaced by the chosen hardware's data.
    """

    servo_frequency: float = 100.0  # [Hz] leg servo closed-loop natural frequency (assumption).
    damping_ratio: float = 0.7  # [-] leg servo damping ratio (assumption).
    # [m/s] per leg: five times the thesis's Table 5.1 TCP speed of 0.1 m/s (assumption;
    # a leg of a hexapod with legs at about 45° moves faster than its platform).
    velocity_limit: float = 0.5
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
                raise StewartParameterError(name, f"must be positive, got {value!r}")

        positive("servo_frequency")
        positive("velocity_limit", allow_inf=True)
        positive("acceleration_limit", allow_inf=True)
        positive("stroke")
        positive("fk_tolerance")
        if not (math.isfinite(self.damping_ratio) and self.damping_ratio >= 0.0):
            raise StewartParameterError("damping_ratio", f"must be non-negative, got {self.damping_ratio!r}")
        if not (math.isfinite(self.encoder_resolution) and self.encoder_resolution >= 0.0):
            raise StewartParameterError("encoder_resolution", f"must be non-negative (0 = exact), got {self.encoder_resolution!r}")
        if not (self.fk_max_iterations >= 1 and float(self.fk_max_iterations).is_integer()):
            raise StewartParameterError("fk_max_iterations", f"must be a positive integer, got {self.fk_max_iterations!r}")

    def to_vector(self) -> np.ndarray:
        """The Context's parameter vector (`StewartParametersVector` layout)."""
        return np.array(astuple(self), dtype=float)

    @classmethod
    def from_vector(cls, vector) -> StewartParameters:
        values = list(np.asarray(vector, dtype=float))
        kwargs = {f.name: v for f, v in zip(fields(cls), values)}
        kwargs["fk_max_iterations"] = int(kwargs["fk_max_iterations"])
        return cls(**kwargs)


LEG_STATE = VectorLayout(
    "StewartLegState",
    [
        ("true_leg_lengths", 6),  # The legs' lengths [m], before the encoders.
        ("leg_velocities", 6),  # The legs' rates [m/s].
        ("leg_lengths", 6),  # What the encoders read [m].
        ("fk_iterations", 1),  # Newton steps of the last forward kinematics.
        ("limit_flags", 4),  # StewartLimitFlags of the last update (1.0 = active).
        ("following_error", 1),  # max |l_cmd − l| over the legs after the last update [m] (0 in the ideal mode).
    ],
)

# A stuck leg (fault injection, docs/hil_rig.md), a numeric parameter: the leg index
# (−1: none) and the loop samples [k0, k1) over which it does not move.
NO_STUCK_LEG = (-1.0, 0.0, 0.0)


assert LEG_STATE.groups == (
    ("true_leg_lengths", 6), ("leg_velocities", 6), ("leg_lengths", 6), ("fk_iterations", 1), ("limit_flags", 4),
    ("following_error", 1),
)  # `stewart_update_into` writes them by index, in this order.


# -- The hexapod's frames and its per-period update, compiled (docksim_drake/core/jit.py) ----
# `lab` is X_LH as 16 floats: its quaternion (w, x, y, z), p_LH, and R_LH row-major.


@njit
def pose_in_H(lab, bw, bx, by, bz, px, py, pz) -> tuple:
    """X_HPl = X_HL · X_LPl for the pose of X_LPl (quaternion normalised, qw ≥ 0)."""
    aw, ax, ay, az = lab[0], -lab[1], -lab[2], -lab[3]  # q_HL.
    w, x, y, z = unit_quaternion_product(aw, ax, ay, az, bw, bx, by, bz)
    dx, dy, dz = px - lab[4], py - lab[5], pz - lab[6]
    # R_HL = R_LHᵀ.
    return (
        w, x, y, z,
        lab[7] * dx + lab[10] * dy + lab[13] * dz,
        lab[8] * dx + lab[11] * dy + lab[14] * dz,
        lab[9] * dx + lab[12] * dy + lab[15] * dz,
    )  # fmt: skip


@njit
def pose_in_L(lab, bw, bx, by, bz, px, py, pz) -> tuple:
    """X_LPl = X_LH · X_HPl for the pose of X_HPl (qw ≥ 0)."""
    aw, ax, ay, az = lab[0], lab[1], lab[2], lab[3]
    w, x, y, z = quaternion_product(aw, ax, ay, az, bw, bx, by, bz)
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    return (
        w, x, y, z,
        lab[4] + lab[7] * px + lab[8] * py + lab[9] * pz,
        lab[5] + lab[10] * px + lab[11] * py + lab[12] * pz,
        lab[6] + lab[13] * px + lab[14] * py + lab[15] * pz,
    )  # fmt: skip


@njit
def stewart_update_into(kinematics, legs, command, parameters, joints, lab, period, l0, stuck, sample) -> None:
    """One period of the non-ideal hexapod (StewartPlatform's docstring), in place: the
    state groups `kinematics` (13) and `legs` (LEG_STATE) hold the state before the
    update and receive the state after it; `command` is the platform command (13, in L),
    `parameters` the StewartParametersVector, `joints` StewartGeometry.joint_array, `l0`
    the neutral leg length; `stuck` the stuck-leg fault (leg, k0, k1: the leg does not
    move at the loop samples k0 ≤ `sample` < k1; leg −1: none)."""
    f_n, zeta, v_max, a_max, stroke, resolution, tolerance, max_iterations = (
        parameters[0], parameters[1], parameters[2], parameters[3],
        parameters[4], parameters[5], parameters[6], parameters[7],
    )  # fmt: skip
    a00, a01, a10, a11, b0, b1 = servo_constants(f_n, zeta, period)
    dv_max = a_max * period
    lo, hi = l0 - stroke, l0 + stroke
    c, k = command, kinematics
    commands = np.empty(6)
    leg_lengths_into(commands, joints, pose_in_H(lab, c[0], c[1], c[2], c[3], c[4], c[5], c[6]))
    warm = pose_in_H(lab, k[0], k[1], k[2], k[3], k[4], k[5], k[6])  # Read before it is overwritten.
    half_T = 0.5 * period
    stroke_hit = velocity_hit = acceleration_hit = False
    lengths = np.empty(6)
    rates = np.empty(6)
    read = np.empty(6)
    for i in range(6):
        l, v, c = legs[i], legs[6 + i], commands[i]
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
        if stuck[0] == i and stuck[1] <= sample + 1e-6 < stuck[2]:  # A stuck leg (fault injection).
            l_next, v_next = l, 0.0
        lengths[i] = l_next
        rates[i] = v_next
        read[i] = encoder_value(l_next, resolution)
    # Warm start: the last achieved pose.
    J = np.empty(36)
    pose, iterations, converged, _ = forward_kinematics_into(J, joints, read, warm, tolerance, int(max_iterations))
    V_H = np.empty(6)
    solve6_into(V_H, J, rates)
    if math.isfinite(V_H[0] + V_H[1] + V_H[2] + V_H[3] + V_H[4] + V_H[5]):
        r = lab[7:16]
        for k in range(0, 6, 3):  # Both halves [w; v] to L axes; else the last finite twist stays.
            x, y, z = V_H[k], V_H[k + 1], V_H[k + 2]
            kinematics[7 + k] = r[0] * x + r[1] * y + r[2] * z
            kinematics[8 + k] = r[3] * x + r[4] * y + r[5] * z
            kinematics[9 + k] = r[6] * x + r[7] * y + r[8] * z
    pose_L = pose_in_L(lab, pose[0], pose[1], pose[2], pose[3], pose[4], pose[5], pose[6])
    for i in range(7):
        kinematics[i] = pose_L[i]
    for i in range(6):
        legs[i] = lengths[i]
        legs[6 + i] = rates[i]
        legs[12 + i] = read[i]
    legs[18] = iterations
    legs[19] = 1.0 if stroke_hit else 0.0
    legs[20] = 1.0 if velocity_hit else 0.0
    legs[21] = 1.0 if acceleration_hit else 0.0
    legs[22] = 0.0 if converged else 1.0
    following = 0.0
    for i in range(6):
        following = max(following, abs(commands[i] - lengths[i]))
    legs[23] = following


@njit
def ideal_leg_state_into(legs, command, joints, lab, v_max, lo, hi) -> None:
    """LEG_STATE into `legs` of the ideal hexapod on the platform command `command`
    (FRAME_KINEMATICS in L): the inverse kinematics (no encoders), the rates J · V, and
    the stroke ([lo, hi]) and velocity (v_max) flags."""
    c = command
    pose = pose_in_H(lab, c[0], c[1], c[2], c[3], c[4], c[5], c[6])
    lengths = np.empty(6)
    J = np.empty(36)
    legs_and_jacobian_into(lengths, J, joints, pose)
    V = np.empty(6)
    for k in range(0, 6, 3):  # [w; v] from L to H axes: R_HL = R_LHᵀ.
        x, y, z = c[7 + k], c[8 + k], c[9 + k]
        V[k] = lab[7] * x + lab[10] * y + lab[13] * z
        V[k + 1] = lab[8] * x + lab[11] * y + lab[14] * z
        V[k + 2] = lab[9] * x + lab[12] * y + lab[15] * z
    stroke_hit = velocity_hit = False
    for i in range(6):
        j = 6 * i
        rate = J[j] * V[0] + J[j + 1] * V[1] + J[j + 2] * V[2] + J[j + 3] * V[3] + J[j + 4] * V[4] + J[j + 5] * V[5]
        legs[i] = legs[12 + i] = lengths[i]
        legs[6 + i] = rate
        stroke_hit = stroke_hit or not (lo <= lengths[i] <= hi)
        velocity_hit = velocity_hit or abs(rate) > v_max
    legs[18] = 0.0
    legs[19] = 1.0 if stroke_hit else 0.0
    legs[20] = 1.0 if velocity_hit else 0.0
    legs[21] = legs[22] = legs[23] = 0.0


@njit
def ideal_leg_states_into(legs, commands, joints, lab, v_max, lo, hi) -> None:
    """`ideal_leg_state_into` for every row of `commands` (K, 13) into `legs` (K, LEG_STATE.size)."""
    for k in range(commands.shape[0]):
        ideal_leg_state_into(legs[k], commands[k], joints, lab, v_max, lo, hi)


@njit
def leg_lengths_of_into(lengths, commands, joints, lab) -> None:
    """The inverse kinematics (K, 6) into `lengths` of the platform poses in L, the rows of
    `commands` (K, ≥ 7)."""
    for k in range(commands.shape[0]):
        c = commands[k]
        leg_lengths_into(lengths[k], joints, pose_in_H(lab, c[0], c[1], c[2], c[3], c[4], c[5], c[6]))


class StewartStateGroups(NamedTuple):
    """The discrete state groups of the non-ideal mode (their DiscreteStateIndex), each
    also the state output port of the same kind; the ideal mode has no state (None)."""

    kinematics: DiscreteStateIndex  # (13) achieved X_LPl and V_LPl: the `platform_kinematics` output; the FK warm start.
    legs: DiscreteStateIndex  # (23) LEG_STATE: the `leg_state` output.


class StewartPlatform(LeafSystem):
    """The HIL rig's 6-6 Stewart platform (the kinematics of `docksim_drake/physics/stewart.py`),
    periodic at ``period``: per-leg servos with limits and encoders, and forward kinematics
    for the achieved platform pose.

    .. pydrake_system::

        name: StewartPlatform
        input_ports:
        - platform_command
        output_ports:
        - platform_kinematics
        - leg_state
        - platform_pose
        - platform_velocity
        - leg_lengths
        - leg_velocities
        - leg_length_commands
        - fk_iterations
        - limit_flags

    Ports (SI units; L is the lab, H the hexapod base fixed in L at ``X_LH``, Pl the
    platform): ``platform_command`` is the commanded X_LPl and V_LPl (FRAME_KINEMATICS,
    13: a PoseVector, then [w; v] in L at the Pl origin).  ``platform_kinematics`` is the
    achieved X_LPl and V_LPl in the same layout (what the contact unit reads as the probe
    carrier's kinematics); ``leg_state`` is LEG_STATE (lengths before and after the
    encoders, rates, FK iterations, limit flags).  The other outputs are slices of these
    two, by name: ``platform_pose`` (7), ``platform_velocity`` (6), ``leg_lengths`` (6,
    what the encoders read), ``leg_velocities`` (6), ``fk_iterations`` (1),
    ``limit_flags`` (4, `StewartLimitFlags`); ``leg_length_commands`` (6) is the inverse
    kinematics of the command.

    Non-ideal (``ideal=False``), at every period each leg's closed loop
    l̈ = ω_n² (l_cmd − l) − 2ζ ω_n l̇, l_cmd the inverse kinematics of the pose command, is
    advanced by its exact zero-order-hold discretisation (`servo_discretization`).  Then
    the limits, in this order: the change of rate over the step is clipped to
    ± acceleration_limit · period, the rate to ± velocity_limit (a clipped leg moves by the trapezoid of its rates, i.e. at constant acceleration over the step), and
    a leg beyond its stroke stops at the stop with zero rate.  The encoders quantise the
    lengths to multiples of ``encoder_resolution`` (round to nearest); forward kinematics
    of those, warm-started from the last achieved pose, gives the achieved pose, and the
    achieved twist is J⁻¹ at that pose times the leg rates (`stewart_update_into`, compiled:
    docksim_drake/core/jit.py).  All of it is discrete state
    in two groups (`StewartStateGroups`), which are the state output ports
    ``platform_kinematics`` and ``leg_state`` (no Python per evaluation, no direct
    feedthrough): the hexapod breaks algebraic loops, and its outputs at a time are those
    of the last update (one period behind the command, as a sampled rig is).  The servo
    does not use the commanded twist (the ideal mode does; `SetInitialState` takes the
    initial twist as an argument).  If the forward kinematics does not converge (or meets
    a singular Jacobian) the ``fk_not_converged`` flag is set and the last finite iterate
    (and the last finite twist) is kept.

    Ideal (``ideal=True``): the legs follow the command exactly with no lag and no state,
    as direct feedthrough: ``platform_kinematics`` is the command, the legs its inverse
    kinematics (no encoders) and rates J · V.  The stroke and velocity flags are still
    computed from the command (an ideal rig has no acceleration flag: it has no rate
    memory); nothing is computed per step unless an output is evaluated.

    ``leg_state`` ends with the following error, max |l_cmd − l| over the legs after the
    update (0 in the ideal mode), which the rig's interlock limits.  A stuck leg (fault
    injection, docs/hil_rig.md) is a second numeric parameter, `SetStuckLeg`: the leg
    keeps its length with zero rate over the given loop samples.

    Numeric parameters (`StewartParameters`, `StewartParametersVector` layout) are read
    from the Context: `SetParams` writes them (`GetParams` reads them).  `SetInitialState` puts the
    legs on a given pose and twist, so that a run starts with no servo transient.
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
        r = self._R_LH
        self._R_HL = (r[0], r[3], r[6], r[1], r[4], r[7], r[2], r[5], r[8])
        self._lab = np.array(self._q_LH + self._p_LH + tuple(self._R_LH), dtype=float)  # For the compiled code.
        self._joint_array = geometry.joint_array

        self._command_input = self.DeclareVectorInputPort("platform_command", FRAME_KINEMATICS.size)
        self._parameter_index = self.DeclareNumericParameter(BasicVector(parameters.to_vector()))
        self._stuck_index = self.DeclareNumericParameter(BasicVector(np.array(NO_STUCK_LEG)))
        parameter_ticket = self.numeric_parameter_ticket(NumericParameterIndex(self._parameter_index))
        command_ticket = self._command_input.ticket()
        self._servo_cache = self.DeclareCacheEntry(
            "servo constants (a00, a01, a10, a11, b0, b1, v_max, dv_max, l_min, l_max, resolution,"
            " fk_tolerance, fk_max_iterations)",
            ValueProducer(allocate=lambda: AbstractValue.Make((0.0,) * 13), calc=self._calc_servo),
            prerequisites_of_calc={parameter_ticket},
        )
        self._command_cache = self.DeclareCacheEntry(
            "command kinematics (pose_HPl, leg lengths)",
            ValueProducer(allocate=lambda: AbstractValue.Make((None, None)), calc=self._calc_command),
            prerequisites_of_calc={command_ticket},
        )

        def vector_output(name, size, calc, prerequisites):
            return self.DeclareVectorOutputPort(name, size, calc, prerequisites_of_calc=prerequisites)

        if self._ideal:
            self._groups = StewartStateGroups(None, None)
            self._kinematics_output = vector_output(
                "platform_kinematics", FRAME_KINEMATICS.size, self._calc_kinematics_ideal, {command_ticket}
            )
            self._leg_state_output = vector_output(
                "leg_state",
                LEG_STATE.size,
                self._calc_leg_state_ideal,
                {self._servo_cache.ticket(), command_ticket},
            )
        else:
            home = self._pose_in_L(pose_vector(geometry.home_pose).tolist())
            legs = np.zeros(LEG_STATE.size)
            legs[LEG_STATE["true_leg_lengths"]] = self._l0
            legs[LEG_STATE["leg_lengths"]] = encoder_reading([self._l0] * 6, parameters.encoder_resolution)
            self._groups = StewartStateGroups(
                kinematics=self.DeclareDiscreteState(np.concatenate((home, np.zeros(6)))),
                legs=self.DeclareDiscreteState(legs),
            )
            self._kinematics_output = self.DeclareStateOutputPort("platform_kinematics", self._groups.kinematics)
            self._leg_state_output = self.DeclareStateOutputPort("leg_state", self._groups.legs)
            self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._servo_update)
        kinematics = {self._kinematics_output.cache_entry().ticket()}
        leg_state = {self._leg_state_output.cache_entry().ticket()}

        def sliced(source, group):
            index = FRAME_KINEMATICS[group] if source is self._kinematics_output else LEG_STATE[group]
            return lambda context, output: output.SetFromVector(np.atleast_1d(source.Eval(context)[index]))

        self._pose_output = vector_output(
            "platform_pose", POSE_SIZE, lambda c, o: o.SetFromVector(self._kinematics_output.Eval(c)[:POSE_SIZE]), kinematics
        )
        self._velocity_output = vector_output(
            "platform_velocity", VELOCITY_SIZE, lambda c, o: o.SetFromVector(self._kinematics_output.Eval(c)[POSE_SIZE:]), kinematics
        )
        self._lengths_output = vector_output("leg_lengths", 6, sliced(self._leg_state_output, "leg_lengths"), leg_state)
        self._rates_output = vector_output("leg_velocities", 6, sliced(self._leg_state_output, "leg_velocities"), leg_state)
        self._leg_commands_output = vector_output("leg_length_commands", 6, self._calc_leg_commands, {self._command_cache.ticket()})
        self._iterations_output = vector_output("fk_iterations", 1, sliced(self._leg_state_output, "fk_iterations"), leg_state)
        self._flags_output = vector_output("limit_flags", LIMIT_FLAGS_SIZE, sliced(self._leg_state_output, "limit_flags"), leg_state)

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

    @property
    def state_groups(self) -> StewartStateGroups:
        """The DiscreteStateIndex of each state group (None in the ideal mode)."""
        return self._groups

    def get_platform_command_input_port(self):
        return self._command_input

    def get_platform_kinematics_output_port(self):
        return self._kinematics_output

    def get_leg_state_output_port(self):
        return self._leg_state_output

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

    def SetParams(self, context, parameters: StewartParameters) -> None:
        """Writes the numeric parameters into ``context`` (validated by StewartParameters)."""
        context.get_mutable_numeric_parameter(self._parameter_index).SetFromVector(parameters.to_vector())

    def GetParams(self, context) -> StewartParameters:
        """The numeric parameters in ``context``."""
        return StewartParameters.from_vector(context.get_numeric_parameter(self._parameter_index).get_value())

    def SetStuckLeg(self, context, leg: int = -1, k0: int = 0, k1: int = 0) -> None:
        """Fault injection: leg `leg` (0–5; −1: none) does not move over the loop samples
        [k0, k1) (its length held, its rate zero); the others carry on.  Non-ideal mode
        only (the ideal legs follow the command exactly)."""
        if leg >= 0 and self._ideal:
            raise ValueError("StewartPlatform.SetStuckLeg: an ideal hexapod has no legs that could stick")
        context.get_mutable_numeric_parameter(self._stuck_index).SetFromVector(np.array([float(leg), float(k0), float(k1)]))

    def SetInitialState(self, context, X_LPl0: RigidTransform, V_LPl0=None) -> None:
        """Puts the hexapod at ``X_LPl0`` moving with ``V_LPl0`` (a SpatialVelocity or a
        6-vector [w; v] in L at the Pl origin; default at rest): legs at the inverse
        kinematics, rates J · V, the achieved pose and twist equal to the given ones, so a
        run starts with no servo transient (set the parameters first: the encoders'
        reading uses them).  The stroke and velocity flags are set if the pose or the
        twist is already beyond them (the caller decides whether to refuse).  The ideal
        mode has no state: nothing to set."""
        if self._ideal:
            return
        if V_LPl0 is None:
            V_L = [0.0] * 6
        elif isinstance(V_LPl0, SpatialVelocity):
            V_L = V_LPl0.get_coeffs().tolist()
        else:
            V_L = [float(v) for v in V_LPl0]
        pose_L = pose_vector(X_LPl0).tolist()
        lengths, J = pose_legs_and_jacobian(self._joints, self._pose_in_H(pose_L))
        rates = jacobian_times(J, self._rotate6(self._R_HL, V_L))
        p = self.GetParams(context)
        lo, hi = self._l0 - p.stroke, self._l0 + p.stroke
        flags = [
            float(any(not lo <= x <= hi for x in lengths)),
            float(any(abs(x) > p.velocity_limit for x in rates)),
            0.0,
            0.0,
        ]
        legs = np.concatenate((lengths, rates, encoder_reading(lengths, p.encoder_resolution), [0.0], flags, [0.0]))
        context.SetDiscreteState(self._groups.kinematics, np.array(pose_L + V_L))
        context.SetDiscreteState(self._groups.legs, legs)

    # -- Frame changes on floats ----------------------------------------------------

    def _pose_in_H(self, pose_L) -> tuple:
        """X_HPl = X_HL · X_LPl for a pose 7-list of X_LPl (quaternion normalised, qw ≥ 0)."""
        return pose_in_H(self._lab, *(float(v) for v in pose_L[:7]))

    def _pose_in_L(self, pose_H) -> list:
        """X_LPl = X_LH · X_HPl for a pose 7-list of X_HPl (qw ≥ 0)."""
        return list(pose_in_L(self._lab, *(float(v) for v in pose_H[:7])))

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

    def _calc_command(self, context, value):
        pose_HPl = self._pose_in_H(self._command_input.Eval(context)[:POSE_SIZE].tolist())
        value.set_value((pose_HPl, pose_leg_lengths(self._joints, pose_HPl)))

    # -- Discrete updates ---------------------------------------------------------------

    def _servo_update(self, context, discrete_state):
        # Hot path (10 000 per simulated second): one compiled call; discrete_state comes
        # pre-initialised with the current state and is updated in place.
        g = self._groups
        stewart_update_into(
            discrete_state.get_mutable_value(g.kinematics),
            discrete_state.get_mutable_value(g.legs),
            self._command_input.Eval(context),
            context.get_numeric_parameter(self._parameter_index).get_value(),
            self._joint_array,
            self._lab,
            self._period,
            self._l0,
            context.get_numeric_parameter(self._stuck_index).get_value(),
            context.get_time() / self._period,
        )

    # -- Outputs: the command's legs, and the ideal mode's direct feedthrough -------------

    def _calc_leg_commands(self, context, output):
        output.SetFromVector(self._command_cache.Eval(context)[1])

    def _calc_kinematics_ideal(self, context, output):
        output.SetFromVector(self._command_input.Eval(context))

    def _calc_leg_state_ideal(self, context, output):
        v_max, _, lo, hi = self._servo_cache.Eval(context)[6:10]
        ideal_leg_state_into(
            output.get_mutable_value(), self._command_input.Eval(context), self._joint_array, self._lab, v_max, lo, hi
        )

    # -- Whole runs, after the fact -------------------------------------------------------

    def ideal_leg_states(self, kinematics, parameters: StewartParameters) -> np.ndarray:
        """LEG_STATE rows (K, LEG_STATE.size) of the ideal hexapod that followed the platform
        kinematics `kinematics` (K, 13: FRAME_KINEMATICS rows in L) with `parameters`:
        what the ideal mode's ``leg_state`` output gives, for a whole logged run."""
        kinematics = np.ascontiguousarray(kinematics, dtype=float).reshape(-1, FRAME_KINEMATICS.size)
        legs = np.empty((len(kinematics), LEG_STATE.size))
        ideal_leg_states_into(
            legs, kinematics, self._joint_array, self._lab,
            float(parameters.velocity_limit), self._l0 - parameters.stroke, self._l0 + parameters.stroke,
        )  # fmt: skip
        return legs

    def leg_lengths_of(self, poses) -> np.ndarray:
        """The inverse kinematics (K, 6) of platform poses in L (rows starting with a
        PoseVector, e.g. FRAME_KINEMATICS), for a whole logged run."""
        poses = np.ascontiguousarray(poses, dtype=float)
        lengths = np.empty((len(poses), 6))
        leg_lengths_of_into(lengths, poses, self._joint_array, self._lab)
        return lengths
