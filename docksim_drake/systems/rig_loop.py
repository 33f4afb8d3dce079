"""RigLoop: the whole HIL rig of one loop period as one system and one compiled call
(docs/architecture.md, "The fused rig loop").

The modular HIL diagram (hil_diagram.MakeHilDiagram) has one system per stage; this
system runs the same stages, in the loop's order, in one numba call per loop step
(`rig_loop_step`): the platform command (with its prediction), the command latency, the
hexapod, the cone detector, the contact law (with its impact-speed latch), the wrench
in sensor axes, the F/T table (gauges, noise, anti-alias filter, bias, the sensor's own
sample-and-hold, ADC, saturation), the measurement latency, the sensor link's faults,
the contact gate, the passivity controller, the wrench applier, the interlocks and the
docking monitor.  Each stage calls the compiled function its modular system calls (the
one implementation of its arithmetic); the stages that are Drake primitives in the
modular diagram (the F/T table's, the contact gate, the L→S MatrixGain, the latencies)
are written here with the primitives' own arithmetic, term by term in their order.

Timing (docs/physics.md §6.6, unchanged): every stage of the modular diagram is a
discrete update at t_k that reads the Context of t_k, the spacecraft plant's step among
them; here the output at t_k is computed from the state of t_k (the rig's and the
spacecraft's) and holds the state for t_{k+1}, the spacecraft stepped under the step's
force as the plant steps (physics/free_bodies.py), which a ZeroOrderHold at the loop
period feeds back (hil_fused_diagram).  The sensor's
own sample times, Simulator stops of their own in the modular diagram, are emulated in
the step: the hold's next sample time is rig state, advanced with Drake's own periodic
event times (`next_sample_time`); a sample strictly between two loop samples takes the
signal of the later one (at it the rig's state is already that of the later sample),
and the impact-speed latch (a per-step update, so run at those stops too) is applied
there as well.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem, NumericParameterIndex

from docksim_drake.physics.compensation import passivity_step_into, predicted_command_into
from docksim_drake.physics.free_bodies import free_bodies_step_into
from docksim_drake.physics.contact_law import MIN_IMPACT_SPEED, ContactCoefficients
from docksim_drake.core.jit import njit
from docksim_drake.physics.hardware_mount import (
    MOUNT_PARAMETERS,
    MOUNT_STATE,
    mount_drogue_kinematics_into,
    mount_update_into,
    mount_wrench_into,
)
from docksim_drake.physics.latch import LATCH_OUTPUT, LATCH_PARAMETERS, latch_into
from docksim_drake.physics.relative_kinematics import CONTACT_GEOMETRY, DETECTOR_PARAMETERS, contact_geometry_into
from docksim_drake.physics.shaft_geometry import SHAFT_PARAMETERS, shaft_geometry_into
from docksim_drake.physics.rig_kinematics import platform_command_into, sensor_wrench_into
from docksim_drake.systems.docking_monitor import DOCKED, ESCAPED, RUNNING
from docksim_drake.systems.hunt_crossley_contact import CONTACT_FORCE, contact_force_into
from docksim_drake.systems.rig_interlock import INTERLOCK_PARAMETERS, LOOP_ENERGY_PARAMETERS, REASONS, interlock_step
from docksim_drake.systems.sensor_link import LINK_FAULT, link_sample_into, link_update
from docksim_drake.systems.stewart_platform import LEG_STATE, stewart_update_into
from docksim_drake.physics.vectors import FRAME_KINEMATICS, WRENCH_SIZE

_G_PENETRATION = CONTACT_GEOMETRY["penetration"]
_G_RATE = CONTACT_GEOMETRY["penetration_rate"]
_G_DOCKED = CONTACT_GEOMETRY["docked"]
_G_X_D = CONTACT_GEOMETRY["p_DP_D"].start
_K = FRAME_KINEMATICS.size
_LEGS = LEG_STATE.size
_FLAGS = LEG_STATE["limit_flags"].start  # The flags, then the following error (RigInterlock's legs).
_LOOP_ENERGY = REASONS.index("loop_energy")

# The configuration (ints) the kernel reads, by index.
CONFIG = (
    "predict", "ideal_hexapod", "command_samples", "measurement_samples", "impact_speed", "damping", "friction",
    "ideal_sensor", "noise", "filter", "hold", "adc", "limited", "gate", "num_faults", "history", "passivity",
    "hardware_samples", "qc", "vc", "qt", "vt", "v_chaser", "v_target", "nv", "nx", "mount", "shaft", "capture",
)  # fmt: skip
# The numeric parameters, in the order of the parameter vector: (name, size) once the
# sizes of the structure are known (`RigLoopLayout`).
PARAMETERS = (
    "command", "leads", "detector", "X_LS", "coefficients", "lab_to_sensor", "bias", "gauge_std", "pole",
    "resolution", "full_scale", "gate", "sensor_period", "faults", "passivity", "X_TS", "stewart", "stuck",
    "joints", "lab", "l0", "interlock", "loop_energy", "monitor", "period", "bodies", "mount", "shaft_detector",
    "shaft_coefficients", "latch", "free_bodies",
)  # fmt: skip
# The rig's state, after the plant's: the discrete state of every modular stage.
STATE = (
    "twists", "command_delay", "kinematics", "legs", "impact_speed", "filter", "hold", "next_hold",
    "measurement_delay", "delivered", "ring", "passivity", "hardware_delay", "contact_seen", "noise", "random", "stop",
    "mount", "shaft_impact_speed", "latched", "plant",
)  # fmt: skip
# The stop latch (state "stop"): why the run ended (STOP_KINDS), the checks then, and when.
STOP = ("kind", "reason", "value", "limit", "outcome", "time")
STOP_KINDS = ("running", "interlock", "escaped", "docked", "diverged", "captured")
_STOP = STATE.index("stop")  # Its segment's index in the state's offsets.
_MOUNT = STATE.index("mount")  # The HardwareMount's state (none without `drogue.mount`).
_MOUNT_PARAMETERS = PARAMETERS.index("mount")
_SHAFT_DETECTOR, _SHAFT_COEFFICIENTS, _LATCH = (PARAMETERS.index(name) for name in ("shaft_detector", "shaft_coefficients", "latch"))
_SHAFT_SPEED, _LATCHED, _PLANT = STATE.index("shaft_impact_speed"), STATE.index("latched"), STATE.index("plant")
_FREE_BODIES = PARAMETERS.index("free_bodies")
_PAIR_LAYOUT = CONFIG.index("qc")  # qc, vc, qt, vt, v_chaser, v_target: the spacecraft pair's PAIR_LAYOUT.
_X_DP = LATCH_OUTPUT["x_DP"]
_LATCH_PROBE_FORCE = LATCH_OUTPUT["probe_wrench"].start + 3
_F_W = CONTACT_FORCE["F_W"].start
_RING_DEPTH = LATCH_PARAMETERS["ring_depth"]
_STOP_ON_CAPTURE = LATCH_PARAMETERS["stop_on_capture"]
# What the loop logs every step (hil_diagram.HilLoggers' signals).
RECORD = (
    "state", "contact_geometry", "contact_force", "platform_command", "hexapod_command", "platform_kinematics",
    "leg_state", "true_wrench_S", "filtered_wrench_S", "sensor_reading_S", "measured_wrench_S", "sensor_saturated",
    "sample_age", "passivity_energy", "shaft_geometry", "shaft_force", "latch",
)  # fmt: skip
_R_SHAFT_GEOMETRY, _R_SHAFT_FORCE, _R_LATCH = (RECORD.index(name) for name in ("shaft_geometry", "shaft_force", "latch"))
# The checks: the interlock's (reason, value, limit) and the monitor's outcome.
CHECKS = ("reason", "value", "limit", "outcome")


class Segments:
    """Named slices of a vector, laid out in order from (name, size) pairs."""

    def __init__(self, pairs):
        self.slices = {}
        start = 0
        for name, size in pairs:
            self.slices[name] = slice(start, start + int(size))
            start += int(size)
        self.size = start

    def __getitem__(self, name) -> slice:
        return self.slices[name]

    def offsets(self) -> np.ndarray:
        """The start of every segment and the end of the last (int64, for the kernel)."""
        return np.array([s.start for s in self.slices.values()] + [self.size], dtype=np.int64)


class RigLoopLayout(NamedTuple):
    config: np.ndarray  # CONFIG values (int64).
    parameters: Segments  # PARAMETERS.
    state: Segments  # STATE.
    record: Segments  # RECORD.
    output: Segments  # generalized_force, state, record, checks.

    def meta(self) -> np.ndarray:
        """`rig_loop_step`'s `meta`: a header of six offsets into it, then the
        parameters' segment offsets, the CONFIG ints, and the state's, the record's and
        the output's segment offsets (int64)."""
        parts = [self.parameters.offsets(), self.config, self.state.offsets(), self.record.offsets(), self.output.offsets()]
        starts = np.cumsum([6] + [len(part) for part in parts])
        return np.concatenate([starts] + parts).astype(np.int64)


def make_layout(config: dict, *, num_joints: int, history: int) -> RigLoopLayout:
    """The layout of the parameter, state, record and output vectors for `config` (a
    dict of CONFIG names)."""
    c = config
    Nc, Nm, D = c["command_samples"], c["measurement_samples"], c["hardware_samples"]
    faults, nx, nv = c["num_faults"], c["nx"], c["nv"]

    sizes = dict(
        command=24, leads=3, detector=DETECTOR_PARAMETERS.size, X_LS=7, coefficients=len(ContactCoefficients._fields),
        lab_to_sensor=36, bias=6, gauge_std=6, pole=1, resolution=6, full_scale=6, gate=1, sensor_period=1,
        faults=faults * LINK_FAULT.size, passivity=8, X_TS=7, stewart=8, stuck=3, joints=num_joints, lab=16, l0=1,
        interlock=INTERLOCK_PARAMETERS.size, loop_energy=LOOP_ENERGY_PARAMETERS.size, monitor=2, period=1, bodies=4,
        mount=MOUNT_PARAMETERS.size if c["mount"] else 0, shaft_detector=SHAFT_PARAMETERS.size if c["shaft"] else 0,
        shaft_coefficients=len(ContactCoefficients._fields) if c["shaft"] else 0, latch=LATCH_PARAMETERS.size if c["capture"] else 0,
        free_bodies=8,
    )  # fmt: skip
    state = dict(
        twists=12, command_delay=Nc * _K, kinematics=_K, legs=_LEGS, impact_speed=1, filter=6, hold=6, next_hold=1,
        measurement_delay=Nm * WRENCH_SIZE, delivered=WRENCH_SIZE + 1, ring=history * (WRENCH_SIZE + 1) + 1,
        passivity=2, hardware_delay=D * _K, contact_seen=1, noise=6, random=RANDOM_STATE_SIZE if c["noise"] else 0,
        stop=len(STOP), mount=MOUNT_STATE.size if c["mount"] else 0, shaft_impact_speed=1 if c["shaft"] else 0,
        latched=2 if c["capture"] else 0, plant=nx,
    )  # fmt: skip
    record = dict(
        state=nx, contact_geometry=CONTACT_GEOMETRY.size, contact_force=CONTACT_FORCE.size, platform_command=_K,
        hexapod_command=_K, platform_kinematics=_K, leg_state=_LEGS, true_wrench_S=6, filtered_wrench_S=6,
        sensor_reading_S=6, measured_wrench_S=6, sensor_saturated=1, sample_age=1, passivity_energy=2,
        shaft_geometry=CONTACT_GEOMETRY.size if c["shaft"] else 0, shaft_force=CONTACT_FORCE.size if c["shaft"] else 0,
        latch=LATCH_OUTPUT.size if c["capture"] else 0,
    )  # fmt: skip
    state_segments = Segments((name, state[name]) for name in STATE)
    record_segments = Segments((name, record[name]) for name in RECORD)
    output = Segments(
        (("generalized_force", nv), ("state", state_segments.size), ("record", record_segments.size), ("checks", len(CHECKS)))
    )
    return RigLoopLayout(
        config=np.array([int(c[name]) for name in CONFIG], dtype=np.int64),
        parameters=Segments((name, sizes[name]) for name in PARAMETERS),
        state=state_segments,
        record=record_segments,
        output=output,
    )


# -- The stages that are Drake primitives in the modular diagram --------------------------


# The gauges' noise, as Drake's RandomSource (kGaussian) draws it: a std::mt19937 seeded
# from the diagram's RandomGenerator, through libstdc++'s std::normal_distribution (the
# Marsaglia polar method on generate_canonical<double, 53>, its second value kept).
# The state: the 624 words of the Mersenne twister, its position, then the normal
# distribution's kept value and whether it has one.
RANDOM_STATE_SIZE = 624 + 1 + 2


@njit
def _mt_next(words, state) -> int:
    """The next 32-bit output of the Mersenne twister in `words` (uint64, 624), its
    position in state[624] (updated)."""
    index = int(state[624])
    if index >= 624:
        for i in range(624):
            y = (words[i] & 0x80000000) | (words[(i + 1) % 624] & 0x7FFFFFFF)
            v = words[(i + 397) % 624] ^ (y >> 1)
            if y & 1:
                v ^= 0x9908B0DF
            words[i] = v
        index = 0
    y = words[index]
    state[624] = index + 1
    y ^= y >> 11
    y ^= (y << 7) & 0x9D2C5680
    y ^= (y << 15) & 0xEFC60000
    y ^= y >> 18
    return y & 0xFFFFFFFF


@njit
def _canonical(words, state) -> float:
    """std::generate_canonical<double, 53> of two 32-bit outputs."""
    a = _mt_next(words, state)
    b = _mt_next(words, state)
    r = (float(a) + float(b) * 4294967296.0) / 18446744073709551616.0
    return r if r < 1.0 else 1.0 - 2.0**-53


@njit
def gaussian_samples_into(out, state) -> None:
    """len(out) unit normal samples from the RandomSource state `state` (advanced)."""
    words = state[0:624].astype(np.uint64)
    for n in range(out.size):
        if state[626] > 0.5:
            state[626] = 0.0
            out[n] = state[625]
            continue
        while True:
            x = 2.0 * _canonical(words, state) - 1.0
            y = 2.0 * _canonical(words, state) - 1.0
            r2 = x * x + y * y
            if not (r2 > 1.0 or r2 == 0.0):
                break
        m = math.sqrt(-2.0 * math.log(r2) / r2)
        state[625] = x * m
        state[626] = 1.0
        out[n] = y * m
    for i in range(624):
        state[i] = float(words[i])


def seeded_random_state(generator_seed: int) -> np.ndarray:
    """The RandomSource state after `Diagram.SetRandomContext(context,
    RandomGenerator(generator_seed))` when it is the first system to draw: its engine
    seeded with the generator's first output."""
    top = np.random.MT19937(0)
    top._legacy_seeding(int(generator_seed))  # std::mt19937(seed).
    engine = np.random.MT19937(0)
    engine._legacy_seeding(int(top.random_raw()))
    key = engine.state["state"]
    out = np.zeros(RANDOM_STATE_SIZE)
    out[0:624] = key["key"]
    out[624] = key["pos"]
    return out


@njit
def next_sample_time(period, t) -> float:
    """The next time after t of a periodic event of `period` and offset 0, as Drake's
    LeafSystem computes it (the sensor's ZeroOrderHold in the modular diagram)."""
    if t < 0.0:
        return 0.0
    k = math.ceil(t / period)
    next_t = k * period
    if next_t <= t:
        next_t = (k + 1.0) * period
    return next_t


@njit
def adc_into(out, signal, resolution, full_scale, limited) -> float:
    """The F/T table's ADC (force_torque_table.MakeAdc) and its Saturation: each channel
    rounded to its resolution (ties upward; 0: not rounded), the full-scale flag (1.0
    when any rounded channel is at or beyond a finite range), then the clip to ±range
    (`limited`); returns the flag."""
    flag = 0.0
    for i in range(WRENCH_SIZE):
        r = resolution[i]
        v = signal[i] if r == 0.0 else r * math.floor(signal[i] / r + 0.5)
        s = full_scale[i]
        if math.isfinite(s) and abs(v) >= s:
            flag = 1.0
        out[i] = v
    if limited:
        for i in range(WRENCH_SIZE):
            s = full_scale[i]
            out[i] = min(max(out[i], -s), s)
    return flag


@njit
def _matrix_times(out, M, u) -> None:
    """out = M · u for a 6×6 row-major M, summed in column order (Eigen's gemv)."""
    for i in range(6):
        total = 0.0
        for j in range(6):
            total += M[6 * i + j] * u[j]
        out[i] = total


@njit
def _delay(out, buffer, value, size) -> None:
    """A DiscreteTimeDelay of len(buffer) // size samples (AddLatency): `out` is the
    oldest sample, and `buffer` (already the new state's copy) shifts and takes `value`."""
    n = buffer.size // size
    if n == 0:
        for i in range(size):
            out[i] = value[i]
        return
    for i in range(size):
        out[i] = buffer[i]
    for i in range(buffer.size - size):
        buffer[i] = buffer[i + size]
    for i in range(size):
        buffer[buffer.size - size + i] = value[i]


@njit
def rig_loop_step(out, previous, t, p, meta, joints, scratch) -> None:
    """One loop step of the rig into `out` (RigLoopLayout.output: the applied generalized
    force on the simulated spacecraft, the rig's state for the next step, the record, the
    checks) from the last step's output `previous` (its state segment is the rig's state
    now, the spacecraft's state x among it) and the time t; `p` the parameters; `meta`
    the offsets of the parameters' segments, the CONFIG ints and the offsets of the
    state's, the record's and the output's segments (`RigLoopLayout.meta`); `joints` the
    hexapod's StewartGeometry.joint_array (its `joints` parameter segment, as a
    matrix); `scratch` an output-sized work array.

    The spacecraft step last, under the step's force (the discrete plant's step at t_k,
    physics/free_bodies.py), into the next state.  The gauges' noise is drawn here, as
    the modular table's RandomSource draws it at every loop sample, before the discrete
    updates: what the loop logs and checks at t_k sees the sample drawn at t_{k−1}, the
    updates at t_k the new one.  Where the noise reaches the reading at once (no filter,
    no hold) the step is computed with each: the record and the checks with the old
    sample, the rest with the new."""
    po = meta[meta[0] : meta[1]]
    cfg = meta[meta[1] : meta[2]]
    so = meta[meta[2] : meta[3]]
    ro = meta[meta[3] : meta[4]]
    oo = meta[meta[4] : meta[5]]
    state = previous[oo[1] : oo[2]]
    x = state[so[_PLANT] : so[_PLANT + 1]]
    if state[so[_STOP]] > 0.0:  # Stopped (the stop latch): the rig holds, the spacecraft coast.
        out[:] = previous
        out[oo[0] : oo[1]] = 0.0
    else:
        _noisy_step(out, x, previous, t, p, po, cfg, so, ro, oo, joints, scratch)
        _latch_stop(out, t, p, po, so, ro, oo)
    # The spacecraft (the modular diagram's SpacecraftPair), under the step's force.
    free_bodies_step_into(
        out[oo[1] + so[_PLANT] : oo[1] + so[_PLANT + 1]], x, out[oo[0] : oo[1]], cfg[_PAIR_LAYOUT : _PAIR_LAYOUT + 6],
        p[po[_FREE_BODIES] : po[_FREE_BODIES + 1]], p[po[24]],
    )  # fmt: skip


@njit
def _latch_stop(out, t, p, po, so, ro, oo) -> None:
    """The stop latch: the first loop step whose checks end the run (the non-finite
    state, a tripped interlock or the loop energy, an escape, docking with
    ``stop_on_docking``, in the order of the modular diagram's checks) is kept in the
    state's "stop" segment with its checks and its time."""
    checks = out[oo[3] : oo[4]]
    code, outcome = checks[0], checks[3]
    kind = 0.0
    if not math.isfinite(out[oo[2] + ro[1] + _G_PENETRATION]):
        kind = 4.0
    elif code > 0:
        kind = 1.0
    elif outcome == ESCAPED:
        kind = 2.0
    elif outcome == DOCKED and p[po[23] + 1] > 0.5:
        kind = 3.0
    elif po[_LATCH + 1] > po[_LATCH]:  # The latches, with `stop_on_capture`: closed now (CaptureLatch's check).
        latch = p[po[_LATCH] : po[_LATCH + 1]]
        if latch[_STOP_ON_CAPTURE] > 0.5 and out[oo[2] + ro[_R_LATCH] + _X_DP] < latch[_RING_DEPTH]:
            kind = 5.0
    if kind > 0.0:
        stop = out[oo[1] + so[_STOP] : oo[1] + so[_STOP + 1]]
        stop[0] = kind
        stop[1:5] = checks
        stop[5] = t


@njit
def _noisy_step(out, x, previous, t, p, po, cfg, so, ro, oo, joints, scratch) -> None:
    """`rig_loop_step` before the stop latch: the gauges' noise drawn, then the step."""
    state = previous[oo[1] : oo[2]]
    logged = state[so[14] : so[15]]
    if not cfg[8]:  # No noise.
        _rig_step(out, x, logged, logged, previous, t, p, po, cfg, so, ro, oo, joints)
        return
    random = state[so[15] : so[16]].copy()
    now = np.empty(WRENCH_SIZE)
    gaussian_samples_into(now, random)
    if not cfg[9] and not cfg[10] and not cfg[7]:  # The noise feeds the reading through.
        _rig_step(scratch, x, logged, logged, previous, t, p, po, cfg, so, ro, oo, joints)
        _rig_step(out, x, now, now, previous, t, p, po, cfg, so, ro, oo, joints)
        out[oo[2] : oo[4]] = scratch[oo[2] : oo[4]]
    else:
        _rig_step(out, x, logged, now, previous, t, p, po, cfg, so, ro, oo, joints)
    new = out[oo[1] : oo[2]]
    new[so[14] : so[15]] = now
    new[so[15] : so[16]] = random


@njit
def _impact_speeds(latch, pending, geometry, held):
    """A contact law's impact-speed latch (HuntCrossleyContact's per-step update) over one
    loop step: (the impact speed the law uses now, the one held for the next step), from
    the one held and the geometry now.  Apart, each Simulator stop latches the approach
    speed; `pending` is a sensor stop between the loop samples, whose geometry is this
    step's (the module docstring)."""
    in_use = held
    if latch and pending and not geometry[_G_PENETRATION] > 0.0:
        in_use = max(geometry[_G_RATE], MIN_IMPACT_SPEED)
    if latch and not geometry[_G_PENETRATION] > 0.0:
        return in_use, max(geometry[_G_RATE], MIN_IMPACT_SPEED)
    return in_use, in_use


@njit
def _rig_step(out, x, logged, now, previous, t, p, po, cfg, so, ro, oo, joints) -> None:
    """`rig_loop_step` with the noise samples given: `logged` for what is logged and
    checked at t (the sample of the last loop sample), `now` for the updates at t."""
    predict, ideal_hexapod, Nm = cfg[0], cfg[1], cfg[3]  # cfg[2], cfg[17]: the delays' sizes, in their state segments.
    latch, damping, friction = cfg[4], cfg[5], cfg[6]
    ideal_sensor, has_noise, has_filter, has_hold, has_adc, limited, has_gate = cfg[7], cfg[8], cfg[9], cfg[10], cfg[11], cfg[12], cfg[13]
    num_faults, history, passivity = cfg[14], cfg[15], cfg[16]
    qc, vc, qt, vt, v_chaser, v_target = cfg[18], cfg[19], cfg[20], cfg[21], cfg[22], cfg[23]
    has_mount, has_shaft, has_capture = cfg[26], cfg[27], cfg[28]

    def P(n):
        return p[po[n] : po[n + 1]]

    state = previous[oo[1] : oo[2]]
    new = out[oo[1] : oo[2]]
    new[:] = state
    record = out[oo[2] : oo[3]]
    checks = out[oo[3] : oo[4]]

    def S(n):
        return new[so[n] : so[n + 1]]

    def R(n):
        return record[ro[n] : ro[n + 1]]

    period = p[po[24]]
    record_state = R(0)
    record_state[:] = x

    # PlatformCommand (its prediction: the twists of the last two periods are state).
    command = R(3)
    platform_command_into(command, P(0), x, qc, vc, qt, vt)
    if predict:
        simulated = command.copy()
        twists = S(0)
        predicted_command_into(command, simulated, state[so[0] : so[1]], P(1), period)
        twists[6:12] = twists[0:6]
        twists[0:6] = simulated[7:13]
    # The command latency.
    hexapod_command = R(4)
    _delay(hexapod_command, S(1), command, _K)
    # StewartPlatform.
    kinematics = R(5)
    legs = R(6)
    if ideal_hexapod:  # No state; its legs are computed after the run (hil_run.ideal_leg_state).
        kinematics[:] = hexapod_command
        legs[:] = 0.0
    else:
        kinematics[:] = state[so[2] : so[3]]
        legs[:] = state[so[3] : so[4]]
        stewart_update_into(S(2), S(3), hexapod_command, P(16), joints, P(19), period, p[po[20]], P(17), t / period)
    # The contact unit: the cone detector on the platform and the sensor frame (or the
    # drogue where its HardwareMount holds it).
    geometry = R(1)
    drogue = np.zeros(_K)
    mount = state[so[_MOUNT] : so[_MOUNT + 1]]
    if has_mount:
        mount_drogue_kinematics_into(drogue, mount, P(_MOUNT_PARAMETERS))
    else:
        drogue[0:7] = P(3)
    contact_geometry_into(geometry, P(2), kinematics, drogue)
    # The sensor's own sample times since the last loop sample (Simulator stops in the
    # modular diagram): the hold takes this sample's signal, the latch this geometry.
    sensor_period = p[po[12]]
    pending = False
    next_hold = state[so[7]]
    if has_hold:
        while next_hold < t:
            pending = True
            next_hold = next_sample_time(sensor_period, next_hold)
    impact_speed, new[so[4]] = _impact_speeds(latch, pending, geometry, state[so[4]])
    force = R(2)
    contact_force_into(force, damping, friction, P(4), geometry, impact_speed)
    # The shaft's contact (its own detector, the same law and impact-speed latch) and the
    # capture latches, on the same carriers; their wrenches on the drogue add to the tip's.
    on_drogue = force[6:12].copy()
    if has_shaft:
        shaft_geometry = R(_R_SHAFT_GEOMETRY)
        shaft_geometry_into(shaft_geometry, P(_SHAFT_DETECTOR), kinematics, drogue)
        shaft_speed, new[so[_SHAFT_SPEED]] = _impact_speeds(latch, pending, shaft_geometry, state[so[_SHAFT_SPEED]])
        shaft_force = R(_R_SHAFT_FORCE)
        contact_force_into(shaft_force, damping, friction, P(_SHAFT_COEFFICIENTS), shaft_geometry, shaft_speed)
        for i in range(WRENCH_SIZE):
            on_drogue[i] = on_drogue[i] + shaft_force[6 + i]
    if has_capture:
        latch_out = R(_R_LATCH)
        latched = state[so[_LATCHED] : so[_LATCHED + 1]]
        latch_parameters = P(_LATCH)
        latch_into(latch_out, latch_parameters, latched[0], kinematics, drogue)
        if latched[0] < 0.5 and latch_out[_X_DP] < latch_parameters[_RING_DEPTH]:  # CaptureLatch's update.
            closed = S(_LATCHED)
            closed[0], closed[1] = 1.0, t
        for i in range(WRENCH_SIZE):
            on_drogue[i] = on_drogue[i] + latch_out[6 + i]
    # The wrench on the drogue about S, in S axes (on a mount, the mount's on the sensor,
    # and the mount moved on by the contact's wrench on the drogue).
    true_S = R(7)
    if has_mount:
        held = np.empty(WRENCH_SIZE)
        mount_wrench_into(held, mount, P(_MOUNT_PARAMETERS))
        _matrix_times(true_S, P(5), held)
        mount_update_into(S(_MOUNT), mount, on_drogue, P(_MOUNT_PARAMETERS), period)
    else:
        _matrix_times(true_S, P(5), on_drogue)
    # The F/T table.
    filtered = R(8)
    reading = R(9)
    saturated = R(11)
    if ideal_sensor:
        filtered[:] = true_S
        reading[:] = true_S
        saturated[0] = 0.0
    else:
        bias, gauge_std = P(6), P(7)
        if has_filter:
            f = state[so[5] : so[6]]
            pole = p[po[8]]
            gauges = np.empty(6)
            for i in range(6):
                gauges[i] = (0.0 + true_S[i]) + now[i] * gauge_std[i] if has_noise else true_S[i]
                filtered[i] = (0.0 + f[i]) + bias[i]
            next_f = S(5)
            for i in range(6):
                next_f[i] = pole * f[i] + (1.0 - pole) * gauges[i]
        else:
            for i in range(6):
                total = (0.0 + true_S[i]) + bias[i]
                filtered[i] = total + logged[i] * gauge_std[i] if has_noise else total
        held = reading
        if has_hold:
            hold = S(6)
            if pending:  # At a stop between two loop samples the noise is the last sample's.
                hold[:] = filtered
            held[:] = hold
            if next_hold == t:  # Simultaneous with the loop's updates: this sample's noise.
                hold[:] = filtered
                if has_noise and not has_filter:
                    for i in range(6):
                        hold[i] = ((0.0 + true_S[i]) + bias[i]) + now[i] * gauge_std[i]
            new[so[7]] = next_sample_time(sensor_period, t)
        else:
            held[:] = filtered
        saturated[0] = adc_into(reading, held, P(9), P(10), limited) if has_adc else 0.0
    # The measurement latency, the sensor link, the contact gate.
    measured = R(10)
    _delay(measured, S(8), reading, WRENCH_SIZE)
    age = R(12)
    age[0] = 0.0
    if num_faults > 0:
        sample, wrench, raw = np.empty(WRENCH_SIZE + 1), np.empty(WRENCH_SIZE), np.empty(WRENCH_SIZE + 1)
        link_sample_into(
            sample, wrench, raw, measured.copy(), t, period, sensor_period, Nm, P(13), num_faults,
            state[so[9] : so[10]], state[so[10] : so[11]], history,
        )  # fmt: skip
        link_update(S(9), S(10), sample, raw, history)
        measured[:] = wrench
        age[0] = t - sample[WRENCH_SIZE]
    if has_gate:
        threshold = p[po[11]]
        on = 1.0 if measured[3] * measured[3] + measured[4] * measured[4] + measured[5] * measured[5] > threshold * threshold else 0.0
        for i in range(6):
            measured[i] = measured[i] * on
    # PassivityController, on the hexapod's kinematics delayed by the measurement's delay.
    to_simulation = measured
    energy = R(13)
    energy[:] = state[so[11] : so[12]]
    if passivity:
        hardware = np.empty(_K)
        _delay(hardware, S(12), kinematics, _K)
        to_simulation = np.empty(WRENCH_SIZE)
        settings = P(14)
        observed, dissipated, _ = passivity_step_into(to_simulation, measured, command, hardware, settings[0:7], energy[0], period, settings[7])
        balance = S(11)
        balance[0] = observed
        balance[1] = energy[1] + dissipated
    # MeasuredWrenchApplier.
    sensor_wrench_into(out[oo[0] : oo[1]], P(15), to_simulation, x, qc, qt, v_chaser, v_target)
    # RigInterlock and DockingMonitor.
    bodies = P(25)
    checked = force  # The force limit on the whole load on the probe: the shaft's and the latches' added to F_W.
    if has_shaft or has_capture:
        checked = force.copy()
        for i in range(3):
            if has_shaft:
                checked[_F_W + i] = checked[_F_W + i] + R(_R_SHAFT_FORCE)[_F_W + i]
            if has_capture:
                checked[_F_W + i] = checked[_F_W + i] + R(_R_LATCH)[_LATCH_PROBE_FORCE + i]
    code, value, limit = interlock_step(
        P(21), checked, legs[_FLAGS : _FLAGS + 5], not ideal_hexapod, saturated, x, measured, age, num_faults > 0,
        P(22), bodies.astype(np.int64),
    )  # fmt: skip
    checks[0], checks[1], checks[2] = code, value, limit
    seen = state[so[13]] > 0.5
    outcome = RUNNING
    if geometry[_G_DOCKED] > 0.5:
        outcome = DOCKED
    elif (seen or geometry[_G_PENETRATION] > 0.0) and geometry[_G_X_D] > p[po[23]]:
        outcome = ESCAPED
    checks[3] = outcome
    if geometry[_G_PENETRATION] > 0.0:
        new[so[13]] = 1.0


class RigLoop(LeafSystem):
    """The HIL rig of one loop period, fused (module docstring; docs/architecture.md,
    "The fused rig loop").

    .. pydrake_system::

        name: RigLoop
        input_ports:
        - loop_state
        output_ports:
        - loop

    ``loop_state`` is this system's last output as a ZeroOrderHold at the loop period
    holds it (its ``state`` segment is the rig's discrete state, with the F/T gauges'
    noise generator, and the simulated spacecraft's state, which the step advances as
    the HIL diagrams' discrete plant does: physics/free_bodies.py).  ``loop`` is laid
    out as `RigLoopLayout.output`: the generalized force applied to the spacecraft in
    the step, the state for the next loop sample, the record (RECORD: what the modular diagram's HilLoggers
    log), and the checks (the interlock's reason, value and limit, the monitor's
    outcome).  Every number is one numeric parameter vector (`RigLoopLayout.parameters`).
    No Python callback checks the loop: the step's compiled call latches the first step
    that ends the run (a non-finite state, a tripped interlock, an escape, docking with
    ``stop_on_docking``, as the RigInterlock and the DockingMonitor would end it) in the
    rig's state, after which the rig holds and applies no force.  The runner advances in
    chunks of loop steps (`STOP_CHECK_STEPS`) and reads the latch between them
    (`stopped`, `stop_time`); the run's logs end at the latched step, which is the step
    the modular diagram's checks end the simulation on.
    """

    def __init__(self, layout: RigLoopLayout, parameters, period: float, joints):
        super().__init__()
        self._layout = layout
        self._joints = np.ascontiguousarray(joints, dtype=float)
        self._config = layout.config
        self._po = layout.parameters.offsets()
        self._ro = layout.record.offsets()
        self._oo = layout.output.offsets()
        self._meta = layout.meta()
        self._scratch = np.zeros(layout.output.size)
        self._period = float(period)
        parameters = np.asarray(parameters, dtype=float)
        if parameters.shape != (layout.parameters.size,):
            raise ValueError(f"RigLoop: {layout.parameters.size} parameters expected, got {parameters.shape}")
        self._parameters_index = self.DeclareNumericParameter(BasicVector(parameters))
        self._loop_input = self.DeclareVectorInputPort("loop_state", layout.output.size)
        prerequisites = {
            self._loop_input.ticket(),
            self.time_ticket(),
            self.numeric_parameter_ticket(NumericParameterIndex(self._parameters_index)),
        }
        self._output = self.DeclareVectorOutputPort("loop", layout.output.size, self._calc, prerequisites_of_calc=prerequisites)
        stop = layout.output["state"].start + layout.state["stop"].start
        self._stop = slice(stop, stop + len(STOP))

    @property
    def layout(self) -> RigLoopLayout:
        return self._layout

    def get_loop_state_input_port(self):
        return self._loop_input

    def get_loop_output_port(self):
        return self._output

    def GetParams(self, context) -> np.ndarray:
        return context.get_numeric_parameter(self._parameters_index).get_value()

    def SetParams(self, context, parameters) -> None:
        """Writes the parameter vector into `context` (this system's)."""
        context.get_mutable_numeric_parameter(self._parameters_index).SetFromVector(np.asarray(parameters, dtype=float))

    def _calc(self, context, output):
        # The loop's one Python callback per step: one compiled call, written in place.
        rig_loop_step(
            output.get_mutable_value(),
            self._loop_input.Eval(context),
            context.get_time(),
            context.get_numeric_parameter(self._parameters_index).get_value(),
            self._meta,
            self._joints,
            self._scratch,
        )

    def stop_record(self, context) -> np.ndarray:
        """The stop latch now: (kind, reason code, value, limit, outcome, time), kind 0
        (STOP_KINDS "running") while the run goes on."""
        return self._output.Eval(context)[self._stop]

    def stopped(self, context) -> bool:
        """Whether a loop step has ended the run (the latch is set)."""
        return self.stop_record(context)[0] > 0.0

    def stop_time(self, context) -> float | None:
        """The time of the loop step that ended the run, None while it goes on."""
        stop = self.stop_record(context)
        return float(stop[5]) if stop[0] > 0.0 else None

    def checks(self, context) -> np.ndarray:
        """(reason code, value, limit, outcome): those of the step that ended the run
        once one has (the latch), else those of the step now."""
        out = self._output.Eval(context)
        stop = out[self._stop]
        return stop[1:5] if stop[0] > 0.0 else out[self._oo[3] : self._oo[4]]

    # The DockingMonitor's and the RigInterlock's interfaces, for hil_run and runner.advance.

    def outcome(self, context) -> int:
        return int(self.checks(context)[3])

    def status(self, context) -> tuple[str, float, float]:
        """(reason name, value, limit) now, as RigInterlock.status."""
        code, value, limit, _ = self.checks(context)
        return REASONS[int(code)], float(value), float(limit)

    def failure(self, context) -> str:
        """Why the run failed ("" unless the latch holds a non-finite state), as the
        DockingMonitor's check says it."""
        if STOP_KINDS[int(self.stop_record(context)[0])] == "diverged":
            return "the state is no longer finite: the integration diverged"
        return ""


# Loop steps between two reads of the stop latch by the runner: a stopped rig's steps
# cost a copy each, so a run ends at most this many cheap steps after its last step.
STOP_CHECK_STEPS = 100
# ... in a paced run: each read, the simulator's return to Python and its start again,
# costs about a loop period's spare time, so that the step after it is late; a paced
# run reads the latch every 0.1 s at 10 kHz (docs/performance.md, "Paced runs").
PACED_STOP_CHECK_STEPS = 1000
