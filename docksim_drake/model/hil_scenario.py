"""The HIL scenario (README "The HIL rig"): the numerical scenario plus a `rig` section,
loaded by `scenario.load_scenario(schema=HilScenario)` with Drake's `yaml_load_typed`
(unknown keys are errors, every field has its unit in its comment).

The lab frames (docs/physics.md §6, "The HIL rig"): L the lab (the rig's floor), H the
hexapod base fixed in L at X_LH, Pl its moving platform, P the probe-tip centre on the
platform at the tool offset X_PlP, S the force/torque sensor frame fixed in L at X_LS on
the reaction table, and D the drogue base on the sensor at X_SD.  The rig realises the
simulated X_DP(t) with the platform command X_LPl = X_LS · X_SD · X_DP · X_PlP⁻¹; in the
simulation S is a frame fixed to the target with X_TS = X_TD · X_SD⁻¹.
"""


import copy
import dataclasses
import functools
import math
import typing
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.schema import Transform
from pydrake.math import RigidTransform, RollPitchYaw

from docksim_drake.core.resources import data_path
from docksim_drake.model.scenario import X_TD, NumericalScenario, ScenarioError, initial_probe_in_drogue
from docksim_drake.physics.stewart import StewartGeometry, StewartGeometryError, check_path
from docksim_drake.systems.force_torque_table import ForceTorqueSensor, SensorFieldError, validate_force_torque_sensor
from docksim_drake.systems.stewart_platform import StewartParameterError, StewartParameters

DEFAULT_HIL_FILE = data_path("diagrams", "hil.yaml")
DEFAULT_HIL_SCENARIO = "IdealThesis"


def _transform(rpy_deg, xyz) -> Transform:
    return Transform(RigidTransform(RollPitchYaw(np.radians(rpy_deg)), xyz))


@dataclass
class LabMounting:
    """Where the rig's parts are, in the lab L (z up)."""

    X_LH: Transform = field(default_factory=Transform)  # Hexapod base H in L; translation [m], rotation !Rpy {deg}.
    X_LS: Transform = field(default_factory=lambda: _transform([0.0, 90.0, 0.0], [0.0, 0.0, 1.285]))  # F/T sensor frame S on the overhead reaction table, in L; its x axis points down [m, deg].
    X_SD: Transform = field(default_factory=lambda: _transform([0.0, 0.0, 0.0], [0.05, 0.0, 0.0]))  # Drogue base D on the sensor: 50 mm below it, mouth down [m, deg].
    X_PlP: Transform = field(default_factory=lambda: _transform([0.0, -90.0, 0.0], [0.0, 0.0, 0.30]))  # Probe-tip centre P on the platform Pl: 300 mm above it, probe axis up [m, deg].


@dataclass
class HexapodGeometry:
    """A 6-6 rotary-symmetric Stewart platform (docksim_drake/physics/stewart.py)."""

    base_radius: float = 0.60  # Radius of the base-joint circle [m].
    platform_radius: float = 0.35  # Radius of the platform-joint circle [m].
    base_half_angle_deg: float = 20.0  # Half the angle between the two joints of a base pair [deg].
    platform_half_angle_deg: float = 20.0  # The same on the platform [deg].
    neutral_height: float = 0.80  # Platform above the base at home [m].


# The hexapod's defaults are the StewartPlatform's own (one set, `stewart_parameters` maps the
# section onto them field by field).
_HEXAPOD = StewartParameters()


@dataclass
class Servo:
    """Each leg's position loop, a second-order closed loop."""

    natural_frequency_hz: float = _HEXAPOD.servo_frequency  # Closed-loop natural frequency f_n [Hz].
    damping_ratio: float = _HEXAPOD.damping_ratio  # ζ [-].


@dataclass
class Hexapod:
    ideal: bool = False  # True: the legs follow the command exactly, with no lag (every other field but geometry and stroke ignored).
    geometry: HexapodGeometry = field(default_factory=HexapodGeometry)
    servo: Servo = field(default_factory=Servo)
    stroke: float = _HEXAPOD.stroke  # Leg stroke ± about the neutral leg length [m].
    velocity_limit: float = _HEXAPOD.velocity_limit  # Leg speed limit [m/s].
    acceleration_limit: float = _HEXAPOD.acceleration_limit  # Leg acceleration limit [m/s²].
    encoder_resolution: float = _HEXAPOD.encoder_resolution  # Leg encoder step; 0: exact [m].
    fk_tolerance: float = _HEXAPOD.fk_tolerance  # Forward kinematics: largest leg-length residual [m].
    fk_max_iterations: int = _HEXAPOD.fk_max_iterations  # Forward kinematics: Newton steps allowed per loop step [-].


@dataclass
class Latency:
    """Added loop delays, in whole loop samples (beyond those of the hexapod's servo and
    the sensor's own sampling)."""

    command_samples: int = 0  # From the simulation's pose to the hexapod's command [samples].
    measurement_samples: int = 0  # From the sensor's reading to the simulation [samples].


@dataclass
class Interlocks:
    """The rig's safety interlocks (docs/hil_rig.md, "Interlocks"): a trip stops the run
    (status `interlock`)."""

    contact_force_limit: typing.Optional[float] = 4500.0  # Largest contact force |F| (thesis Table 5.1); null: not checked [N].
    leg_stroke: bool = True  # Trip when a leg reaches its stroke [-].
    leg_velocity: bool = True  # Trip when a leg reaches its velocity limit [-].
    sensor_saturation: bool = True  # Trip when the sensor reads full scale on any channel [-].
    fk_not_converged: bool = True  # Trip when the forward kinematics does not converge [-].
    stale_sensor: bool = True  # Watchdog: trip when the newest sensor sample the simulation holds is too old [-].
    stale_sensor_samples: int = 10  # The oldest that sample may be, measurement latency included [loop samples].
    following_error: bool = True  # Trip when a leg's measured length departs from its command by more than the limit [-].
    following_error_limit: float = 2.0e-3  # Largest |commanded − encoder| leg length (assumption: ≈ 5× the DefaultThesis impacts' largest) [m].
    unexpected_force: bool = True  # Trip when the sensor reads a load while the probe is clear of the drogue [-].
    unexpected_force_N: float = 50.0  # Force above which a reading counts as a load (assumption: > 5× the contact gate) [N].
    unexpected_torque_Nm: float = 20.0  # Torque about S above which a reading counts as a load (assumption) [N m].
    clearance: float = 5.0e-3  # "Clear": the achieved tip centre at least R_p + this from the drogue surface [m].


# ---------------------------------------------------------------------------
# Faults (docs/hil_rig.md, "Fault injection"): each entry of `rig.faults` is one of the
# tagged types below, active over its time window.  The sensor's faults are injected
# where the simulation receives the sensor's data (after the measurement latency), so
# their times are when the simulation sees them.


@dataclass
class SensorDropout:
    """The sensor delivers no new samples: the simulation keeps the last one it had
    (a real rig catches it with the stale-sensor watchdog)."""

    start_s: float = 0.0  # First loop sample without a new sensor sample [s].
    end_s: typing.Optional[float] = None  # When samples resume; None: never [s].


@dataclass
class NanSample:
    """One sample reads NaN on every channel (caught by the non-finite interlock)."""

    time_s: float = 0.0  # The loop sample at (or first after) this time [s].


@dataclass
class BiasStep:
    """The sensor's offset jumps by `bias` (a gauge shifting, a thermal step): caught by the
    unexpected-force interlock while the probe is clear of the drogue."""

    start_s: float = 0.0  # [s].
    end_s: typing.Optional[float] = None  # None: until the end of the run [s].
    bias: list[float] = field(default_factory=lambda: [0.0] * 6)  # Added offset, WrenchVector order [N m ×3, N ×3].


@dataclass
class LegStuck:
    """One leg stops moving (a seized actuator or a tripped drive): caught by the
    following-error interlock.  Needs a non-ideal hexapod."""

    leg: int = 0  # Leg index 0–5 (docksim_drake/physics/stewart.py's joint order) [-].
    start_s: float = 0.0  # [s].
    end_s: typing.Optional[float] = None  # None: until the end of the run [s].


@dataclass
class LatencySpike:
    """The sensor's data reach the simulation `samples` loop periods later than usual
    (a network or scheduling hiccup): caught by the stale-sensor watchdog when the
    samples arrive too old."""

    start_s: float = 0.0  # [s].
    end_s: typing.Optional[float] = None  # None: until the end of the run [s].
    samples: int = 20  # Added delay [loop samples].


Fault = typing.Union[SensorDropout, NanSample, BiasStep, LegStuck, LatencySpike]
FAULT_KINDS = {SensorDropout: "sensor_dropout", NanSample: "nan_sample", BiasStep: "bias_step", LegStuck: "leg_stuck", LatencySpike: "latency_spike"}
SENSOR_FAULTS = (SensorDropout, NanSample, BiasStep, LatencySpike)  # Injected by the sensor link.

COMPENSATIONS = ("none", "passivity", "prediction")
RIG_LOOPS = ("fused", "modular")  # rig.loop (docs/architecture.md, "The fused rig loop").
FRICTION_RESOLUTIONS = ("implicit", "explicit")


@dataclass
class CompensationTuning:
    """The numbers of the loop-energy compensations (docs/hil_rig.md, "Compensation")."""

    prediction_horizon_s: typing.Optional[float] = None  # `prediction`: how far ahead the command is carried (beyond the servo's lag, which it inverts); None: the loop's pure delays (hil_scenario.loop_delay) [s].
    passivity_damping_limit: float = 1.0e6  # `passivity`: largest damping the controller may add along the measured force [N s/m].


@dataclass
class Tolerances:
    """How far the HIL may depart from the numerical reference and still pass."""

    docking_time_rel: float = 0.01  # Docking time, relative [-].
    peak_force_rel: float = 0.05  # Peak chaser axial and shear force, relative [-].
    peak_force_abs_N: float = 10.0  # ... or within this, whichever is larger: a peak of a few newtons (a head-on impact's shear) is compared absolutely [N].
    tip_rms_m: float = 1e-3  # RMS of the probe-tip-in-drogue difference [m].
    friction_chatter_N: float = 10.0  # Largest friction chatter (hil.friction_chatter: the tangential force's RMS at the loop's Nyquist frequency) [N].


@dataclass
class Rig:
    name: str = ""  # The preset's name, reported in summary.json (hil.rig) [-].
    rate_hz: float = 10000.0  # Loop rate: every rig system updates at 1/rate_hz [Hz].
    seed: int = 0  # Seed of the sensor noise [-].
    lab: LabMounting = field(default_factory=LabMounting)
    hexapod: Hexapod = field(default_factory=Hexapod)
    sensor: ForceTorqueSensor = field(default_factory=ForceTorqueSensor)
    contact_gate_N: float = 0.0  # The simulation takes the measured wrench only while its force exceeds this (a contact gate, so that sensor bias and noise do not push the spacecraft in free flight); 0: always [N].
    latency: Latency = field(default_factory=Latency)
    interlocks: Interlocks = field(default_factory=Interlocks)
    faults: list[Fault] = field(default_factory=list)  # Injected faults, each a tagged entry (!SensorDropout, !NanSample, !BiasStep, !LegStuck, !LatencySpike) [-].
    compensation: str = "none"  # Loop-energy compensation: none | passivity | prediction [-].
    compensation_tuning: CompensationTuning = field(default_factory=CompensationTuning)
    contact_point_threshold_N: float = 10.0  # The contact-point estimate is valid while the measured force exceeds this [N].
    friction_resolution: str = "implicit"  # The hardware contact's stiction over a loop period (docs/physics.md §6.7): implicit (capped at the force that stops the simulated slip in one period) | explicit (the law's slope as it is: chatters at 10 kHz) [-].
    tolerances: Tolerances = field(default_factory=Tolerances)
    loop: str = "fused"  # How the loop is simulated: fused (one compiled rig step per loop period) | modular (one system per stage, the reference) [-].

    @property
    def period(self) -> float:
        return 1.0 / self.rate_hz


@dataclass
class HilScenario(NumericalScenario):
    rig: Rig = field(default_factory=Rig)  # The HIL rig: loop, lab mounting, hexapod, sensor, latencies.

    def validate_extension(self) -> None:
        validate_rig(self)


def load_hil_scenario(filename=None, name: str = DEFAULT_HIL_SCENARIO, overrides=()) -> "HilScenario":
    """`scenario.load_scenario` with the HIL schema (default file diagrams/hil.yaml)."""
    from docksim_drake.model.scenario import load_scenario

    return load_scenario(filename or DEFAULT_HIL_FILE, name, overrides, schema=HilScenario)


# ---------------------------------------------------------------------------
# Derived quantities.


def numerical_part(scenario: NumericalScenario) -> NumericalScenario:
    """The same scenario without its rig: what the numerical reference runs (a HIL
    scenario's, or any whose schema extends NumericalScenario; a NumericalScenario
    gives a copy of itself).  A deep copy: the reference never shares a section with
    the scenario it came from (docs/sweeps.md, "Models")."""
    return NumericalScenario(**{f.name: copy.deepcopy(getattr(scenario, f.name)) for f in dataclasses.fields(NumericalScenario)})


def stewart_geometry(scenario: HilScenario) -> StewartGeometry:
    g = scenario.rig.hexapod.geometry
    return StewartGeometry(
        base_radius=g.base_radius,
        platform_radius=g.platform_radius,
        base_half_angle=math.radians(g.base_half_angle_deg),
        platform_half_angle=math.radians(g.platform_half_angle_deg),
        neutral_height=g.neutral_height,
    )


def stewart_parameters(scenario: HilScenario) -> StewartParameters:
    h = scenario.rig.hexapod
    return StewartParameters(
        servo_frequency=h.servo.natural_frequency_hz,
        damping_ratio=h.servo.damping_ratio,
        velocity_limit=h.velocity_limit,
        acceleration_limit=h.acceleration_limit,
        stroke=h.stroke,
        encoder_resolution=h.encoder_resolution,
        fk_tolerance=h.fk_tolerance,
        fk_max_iterations=h.fk_max_iterations,
    )


class LabFrames:
    """The rig's fixed transforms of a scenario, as RigidTransforms."""

    def __init__(self, scenario: HilScenario):
        lab = scenario.rig.lab
        self.X_LH = lab.X_LH.GetDeterministicValue()
        self.X_LS = lab.X_LS.GetDeterministicValue()
        self.X_SD = lab.X_SD.GetDeterministicValue()
        self.X_PlP = lab.X_PlP.GetDeterministicValue()
        self.X_LD = self.X_LS @ self.X_SD
        self.X_TS = X_TD(scenario) @ self.X_SD.inverse()  # S as a frame of the simulated target.

    def platform_pose(self, X_DP: RigidTransform) -> RigidTransform:
        """The platform pose X_LPl that realises the probe tip at X_DP."""
        return self.X_LD @ X_DP @ self.X_PlP.inverse()


def interlock_parameters(scenario: HilScenario) -> list[float]:
    """RigInterlock's parameter vector (rig_interlock.INTERLOCK_PARAMETERS)."""
    r = scenario.rig
    i = r.interlocks
    return [
        math.inf if i.contact_force_limit is None else i.contact_force_limit,
        float(i.leg_stroke),
        float(i.leg_velocity),
        float(i.sensor_saturation),
        float(i.fk_not_converged),
        i.stale_sensor_samples * r.period if i.stale_sensor else math.inf,
        i.following_error_limit if i.following_error else math.inf,
        i.unexpected_force_N if i.unexpected_force else math.inf,
        i.unexpected_torque_Nm if i.unexpected_force else math.inf,
        i.clearance,
    ]


def fault_window(fault, period: float) -> tuple[int, int]:
    """The loop samples [k0, k1) over which `fault` is active: from the first sample at
    or after its start to the first at or after its end (k1 = 2**62 for no end)."""
    if isinstance(fault, NanSample):
        k0 = math.ceil(fault.time_s / period - 1e-6)
        return k0, k0 + 1
    k0 = math.ceil(fault.start_s / period - 1e-6)
    k1 = 2**62 if fault.end_s is None else math.ceil(fault.end_s / period - 1e-6)
    return k0, k1


def sensor_faults(scenario: HilScenario) -> list:
    """The faults the sensor link injects, in the scenario's order."""
    return [f for f in scenario.rig.faults if isinstance(f, SENSOR_FAULTS)]


def leg_stuck_fault(scenario: HilScenario):
    """The scenario's LegStuck fault, or None."""
    return next((f for f in scenario.rig.faults if isinstance(f, LegStuck)), None)


def latency_spike_samples(scenario: HilScenario) -> int:
    """The longest added delay of the scenario's latency spikes (0 without one)."""
    return max((f.samples for f in scenario.rig.faults if isinstance(f, LatencySpike)), default=0)


def sensor_period(scenario: HilScenario) -> typing.Optional[float]:
    """The sensor's own sample period, None when it delivers a new reading every loop
    step (an ideal sensor, or one without a sample rate of its own) [s]."""
    s = scenario.rig.sensor
    return None if s.ideal or s.sample_rate_hz is None else 1.0 / s.sample_rate_hz


def loop_delay(scenario: HilScenario) -> dict:
    """The rig's delays between the simulated pose and the wrench it causes reaching the
    simulation, each as an equivalent pure delay against a rig whose parts all act
    within the loop step [s] (docs/physics.md §6.2–6.3, docs/hil_rig.md "Prediction"),
    and their sum `total`: the command latency; the hexapod's servo lag 2ζ/ω_n, at least
    one sample (`hexapod_sample` is what one sample adds to it); the sensor's filter (its
    low-frequency group delay, 1/(1 − a) loop samples: force_torque_table.lowpass_pole),
    its sample-and-hold (the mean age of the reading it holds, `hold_mean_age`) and the
    measurement latency."""
    from docksim_drake.systems.force_torque_table import lowpass_pole

    r = scenario.rig
    T = r.period
    h = r.hexapod
    s = r.sensor
    out = {"command_latency": r.latency.command_samples * T}
    lag = 0.0 if h.ideal else 2.0 * h.servo.damping_ratio / (2.0 * math.pi * h.servo.natural_frequency_hz)
    # The servo's update reads the command of its own sample and is exact over the
    # period: legs much slower than the loop lag by 2ζ/ω_n alone, legs as fast as the
    # loop by its one sample (measured in the loop: docs/physics.md §6.3, §6.6).
    out["hexapod_sample"] = 0.0 if h.ideal else max(T - lag, 0.0)
    out["servo_lag"] = lag
    out["sensor_filter"] = 0.0 if s.ideal or s.cutoff_hz is None else T / (1.0 - lowpass_pole(s.cutoff_hz, T))
    Ts = sensor_period(scenario)
    out["sensor_hold"] = 0.0 if Ts is None else hold_mean_age(T, Ts) * T
    out["measurement_latency"] = r.latency.measurement_samples * T
    out["total"] = sum(out.values())
    return out


@functools.lru_cache(maxsize=64)  # loop_delay asks it several times per run (prediction, passivity, summary).
def hold_mean_age(loop_period: float, sensor_period: float, ticks: int = 10000) -> float:
    """The mean age, in loop samples, of the sensor reading the loop sees through the
    sensor's sample-and-hold (docs/physics.md §6.6): at loop sample k the loop reads the
    hold's last sample t_j = j·T_s strictly before t_k = k·T; that sample took the
    signal of the first loop sample m with t_m ≥ t_j (at t_m itself the updates of one
    time are simultaneous; after it, sample m's update is done).  The times are the
    Simulator's, in double precision: a hold sample that is a loop sample in exact
    arithmetic may fall just after it.  Averaged over `ticks` loop samples; ≈ 0.4 for
    7 kHz in a 10 kHz loop."""
    total = 0.0
    j = 0
    for k in range(1, ticks + 1):
        t_k = k * loop_period
        while (j + 1) * sensor_period < t_k:
            j += 1
        total += k - first_sample_at_or_after(j * sensor_period, loop_period)
    return total / ticks


def first_sample_at_or_after(t: float, period: float) -> int:
    """The first m with m·period ≥ t, in double precision [-]."""
    m = max(math.ceil(t / period), 0)
    while m > 0 and (m - 1) * period >= t:
        m -= 1
    while m * period < t:
        m += 1
    return m


def prediction_horizon(scenario: HilScenario) -> float:
    """How far ahead `prediction` carries the command [s], unless the scenario sets it:
    the loop's pure delays (`loop_delay`) but the hexapod's, which the inverse of its
    servo covers (the servo's discretisation is its exact response over the loop step)."""
    t = scenario.rig.compensation_tuning.prediction_horizon_s
    if t is not None:
        return t
    d = loop_delay(scenario)
    return d["total"] - d["servo_lag"] - d["hexapod_sample"]


def prediction_leads_of(scenario: HilScenario) -> tuple[float, float, float]:
    """The `prediction` command's leads (c₁ [s], c₂ [s²], c₃ [s³]), compensation.prediction_leads:
    the horizon and, for a non-ideal hexapod, the inverse of its leg servo."""
    from docksim_drake.physics.compensation import prediction_leads

    h = scenario.rig.hexapod
    if h.ideal:
        return prediction_leads(prediction_horizon(scenario))
    return prediction_leads(prediction_horizon(scenario), 2.0 * math.pi * h.servo.natural_frequency_hz, h.servo.damping_ratio)


def measurement_delay_samples(scenario: HilScenario) -> int:
    """The measurement path's delay in whole loop samples (the sensor's filter and hold
    and the measurement latency, `loop_delay`): how late the passivity observer pairs the
    hexapod's motion with the measured wrench it caused."""
    d = loop_delay(scenario)
    return int(round((d["sensor_filter"] + d["sensor_hold"] + d["measurement_latency"]) / scenario.rig.period))


# ---------------------------------------------------------------------------
# Validation.


MAX_LAB_POSITION = 100.0  # A rig part's distance from the origin of its parent frame in the lab [m].
LAB_PARENTS = {"X_LH": "L", "X_LS": "L", "X_SD": "S", "X_PlP": "Pl"}


def validate_lab(s: HilScenario) -> None:
    """The lab mounting's four poses through the pose check of the initial poses
    (scenario.check_pose), each in its parent frame: finite, deterministic, a non-zero
    !AngleAxis axis, no base_frame, within MAX_LAB_POSITION."""
    from docksim_drake.model.scenario import check_pose

    for name, parent in LAB_PARENTS.items():
        check_pose(getattr(s.rig.lab, name), f"rig.lab.{name}", parent, MAX_LAB_POSITION)


MAX_LOOP_STEPS = 500_000  # duration × (rig.rate_hz + the sensor's own rate): the Simulator's stops in a HIL run.
LOG_BYTES_PER_LOOP_STEP = 6_000  # Memory a loop step's logs take: ≈ 170 numbers, in Drake's log (grown by doubling) and copied out, and what is derived from them [bytes].
MAX_DELAY_SAMPLES = 10_000  # Longest added latency, as rig.faults' LatencySpike [loop samples].
MAX_FK_ITERATIONS = 100  # Most forward-kinematics Newton steps per loop step.
LOOP_SAMPLES_PER_CONTACT = 20  # Loop (and sensor) samples within the shortest contact, as the report's loop-rate requirement.


def shortest_contact(s: HilScenario) -> float:
    """The shortest contact an accepted run can have [s]: half the natural period π/ω of
    the Hertz contact linearised at the watchdog's penetration limit (the stiffest it
    gets, scenario.fixed_step_bound; a Hertz impact whose peak penetration is δ lasts
    2.94 δ/v₀ > π/ω(δ) = 2.29 δ/v₀, and the deepest impact is the shortest)."""
    from docksim_drake.model.scenario import fixed_step_bound

    return 0.5 * fixed_step_bound(s).period


def minimum_loop_rate(s: HilScenario) -> float:
    """The lowest loop (and sensor) rate that samples the shortest contact
    LOOP_SAMPLES_PER_CONTACT times [Hz] (README "The HIL rig", "Resource bounds")."""
    return LOOP_SAMPLES_PER_CONTACT / shortest_contact(s)


def available_memory_bytes() -> typing.Optional[int]:
    """Physical memory free for the run (MemAvailable), None where unknown."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def validate_rig_resources(s: HilScenario) -> None:
    """What a HIL run costs, bounded before any work, each naming its field: the loop
    rate against the contact's time scale (minimum_loop_rate), the sensor's rate (between
    that and the loop rate: a faster sensor's extra samples are never read), the loop
    steps (MAX_LOOP_STEPS) and the memory their logs take, the latencies' lengths
    (MAX_DELAY_SAMPLES) and the forward kinematics' iterations (MAX_FK_ITERATIONS)."""
    r = s.rig
    minimum = minimum_loop_rate(s)
    if r.rate_hz < minimum:
        raise ScenarioError(
            "rig.rate_hz",
            f"{r.rate_hz:g} Hz cannot sample the contact: the shortest contact lasts {shortest_contact(s) * 1e3:.3g} ms "
            f"(π/ω at the watchdog's penetration limit), and the loop needs {LOOP_SAMPLES_PER_CONTACT} samples within it: "
            f"at least {minimum:.4g} Hz",
        )
    rate = None if r.sensor.ideal else r.sensor.sample_rate_hz
    if rate is not None:
        if rate < minimum:
            raise ScenarioError(
                "rig.sensor.sample_rate_hz",
                f"{rate:g} Hz cannot sample the contact: the shortest contact lasts {shortest_contact(s) * 1e3:.3g} ms, and "
                f"the sensor needs {LOOP_SAMPLES_PER_CONTACT} samples within it: at least {minimum:.4g} Hz",
            )
        if rate > r.rate_hz * (1.0 + 1e-12):
            raise ScenarioError(
                "rig.sensor.sample_rate_hz",
                f"{rate:g} Hz is faster than the loop (rig.rate_hz = {r.rate_hz:g} Hz), which reads it once per period: at "
                "most rig.rate_hz, or null for a sensor sampled at the loop rate",
            )
    steps = s.duration * (r.rate_hz + (rate or 0.0))
    path = "rig.rate_hz" if r.rate_hz > Rig().rate_hz else "duration"
    if steps > MAX_LOOP_STEPS:
        raise ScenarioError(
            path,
            f"{s.duration:g} s at rig.rate_hz {r.rate_hz:g} Hz" + (f" (sensor {rate:g} Hz)" if rate else "")
            + f" is {steps:.3g} loop steps; at most {MAX_LOOP_STEPS:.0e} (about "
            f"{MAX_LOOP_STEPS * LOG_BYTES_PER_LOOP_STEP / 1e9:.0f} GB of logs): shorten duration or lower rig.rate_hz",
        )
    memory, available = s.duration * r.rate_hz * LOG_BYTES_PER_LOOP_STEP, available_memory_bytes()
    if available is not None and memory > 0.8 * available:
        raise ScenarioError(
            path,
            f"{s.duration:g} s at rig.rate_hz {r.rate_hz:g} Hz needs about {memory / 1e9:.2g} GB of memory for the loop's "
            f"logs, more than 80 % of the {available / 1e9:.2g} GB available: shorten duration or lower rig.rate_hz",
        )
    for name in ("command_samples", "measurement_samples"):
        v = getattr(r.latency, name)
        if v > MAX_DELAY_SAMPLES:
            raise ScenarioError(
                f"rig.latency.{name}",
                f"must be at most {MAX_DELAY_SAMPLES} loop samples ({MAX_DELAY_SAMPLES * r.period:g} s at {r.rate_hz:g} Hz), got {v}",
            )
    h = r.hexapod
    if not 1 <= h.fk_max_iterations <= MAX_FK_ITERATIONS:
        raise ScenarioError("rig.hexapod.fk_max_iterations", f"must be in 1..{MAX_FK_ITERATIONS} Newton steps per loop step, got {h.fk_max_iterations}")


def validate_rig(s: HilScenario) -> None:
    """Raise ScenarioError naming the first rig field that makes the scenario unrunnable,
    including a commanded start outside the hexapod's workspace."""
    r = s.rig
    chain = s.probe.flexible is not None and s.probe.flexible.model != "quasi_static"
    if chain:
        # The rig's probe is hardware: rigid, or the quasi-static tube in series with its
        # contact (docs/physics.md §10.1); the chain's bending modes are far above the loop
        # rate.  Its shaft, its latches and the drogue's mount are the rig's too (§10.2–10.4).
        raise ScenarioError("probe.flexible", "the segmented probe (model: chain) is an option of the numerical diagram "
                            "(docs/physics.md §10.1): on the HIL rig use model: quasi_static, or null")  # fmt: skip
    for path, option, why in (
        ("drogue.mount", s.drogue.mount, "a drogue on a compliant mount loads the sensor while it rings after a contact, with the probe clear"),
        ("probe.shaft", s.probe.shaft, "the shaft's contact loads the sensor with the tip clear of the drogue"),
        ("capture", s.capture, "the latches load the sensor with the tip clear of the drogue's wall"),
    ):
        if option is not None and r.interlocks.unexpected_force:
            raise ScenarioError("rig.interlocks.unexpected_force", f"{why} ({path}): set it false with {path}")
    validate_lab(s)
    if not (math.isfinite(r.rate_hz) and r.rate_hz > 0):
        raise ScenarioError("rig.rate_hz", f"must be positive, got {r.rate_hz} Hz")
    if r.seed < 0:
        raise ScenarioError("rig.seed", f"must be non-negative, got {r.seed}")
    for name in ("command_samples", "measurement_samples"):
        v = getattr(r.latency, name)
        if v < 0:
            raise ScenarioError(f"rig.latency.{name}", f"must be a whole number of samples ≥ 0, got {v}")
    h = r.hexapod
    try:
        geometry = stewart_geometry(s)
    except StewartGeometryError as e:
        raise ScenarioError("rig.hexapod.geometry", str(e)) from None
    try:
        stewart_parameters(s)
    except StewartParameterError as e:
        mapping = {"servo_frequency": "servo.natural_frequency_hz", "damping_ratio": "servo.damping_ratio"}
        raise ScenarioError(f"rig.hexapod.{mapping.get(e.field, e.field)}", e.problem) from None
    if h.stroke >= geometry.neutral_leg_length:
        raise ScenarioError("rig.hexapod.stroke", f"must be shorter than the neutral leg length ({geometry.neutral_leg_length:.3f} m), got {h.stroke} m")
    if not h.ideal and h.servo.natural_frequency_hz >= 0.5 * r.rate_hz:
        raise ScenarioError(
            "rig.hexapod.servo.natural_frequency_hz",
            f"must be below the loop's Nyquist frequency ({0.5 * r.rate_hz:g} Hz), got {h.servo.natural_frequency_hz} Hz",
        )
    try:
        validate_force_torque_sensor(r.sensor, r.period, "rig.sensor")
    except SensorFieldError as e:
        raise ScenarioError(e.field, e.problem) from None
    validate_rig_resources(s)
    if not (math.isfinite(r.contact_gate_N) and r.contact_gate_N >= 0):
        raise ScenarioError("rig.contact_gate_N", f"must be a non-negative force, got {r.contact_gate_N} N")
    validate_interlocks(s)
    validate_faults(s)
    if r.loop not in RIG_LOOPS:
        raise ScenarioError("rig.loop", f"unknown loop {r.loop!r}; one of {', '.join(RIG_LOOPS)}")
    if r.compensation not in COMPENSATIONS:
        raise ScenarioError("rig.compensation", f"unknown compensation {r.compensation!r}; one of {', '.join(COMPENSATIONS)}")
    tuning = r.compensation_tuning
    if tuning.prediction_horizon_s is not None and not tuning.prediction_horizon_s >= 0:
        raise ScenarioError("rig.compensation_tuning.prediction_horizon_s", f"must be non-negative, got {tuning.prediction_horizon_s} s")
    if not tuning.passivity_damping_limit > 0:
        raise ScenarioError("rig.compensation_tuning.passivity_damping_limit", f"must be positive, got {tuning.passivity_damping_limit} N s/m")
    if not r.contact_point_threshold_N > 0:
        raise ScenarioError("rig.contact_point_threshold_N", f"must be positive, got {r.contact_point_threshold_N} N")
    if r.friction_resolution not in FRICTION_RESOLUTIONS:
        raise ScenarioError("rig.friction_resolution", f"unknown {r.friction_resolution!r}; one of {', '.join(FRICTION_RESOLUTIONS)}")
    for name in ("docking_time_rel", "peak_force_rel", "peak_force_abs_N", "tip_rms_m", "friction_chatter_N"):
        v = getattr(r.tolerances, name)
        if not v > 0:
            raise ScenarioError(f"rig.tolerances.{name}", f"must be positive, got {v}")
    if abs(s.log_period * r.rate_hz - round(s.log_period * r.rate_hz)) > 1e-9 or s.log_period < r.period - 1e-15:
        raise ScenarioError("log_period", f"must be a whole number of loop periods ({r.period:g} s), got {s.log_period} s")
    frames = LabFrames(s)
    X_LPl0 = frames.platform_pose(initial_probe_in_drogue(s))
    start = check_path(geometry, [frames.X_LH.inverse() @ X_LPl0], h.stroke)
    if not start.ok:
        raise ScenarioError(
            "rig.lab",
            f"the commanded start is outside the hexapod's workspace: {start.message} "
            "(move the reaction table, rig.lab.X_LS, or the tool offset, rig.lab.X_PlP)",
        )


def validate_interlocks(s: HilScenario) -> None:
    r = s.rig
    i = r.interlocks
    if i.contact_force_limit is not None and not i.contact_force_limit > 0:
        raise ScenarioError("rig.interlocks.contact_force_limit", f"must be positive, got {i.contact_force_limit} N")
    for name, unit in (("following_error_limit", "m"), ("unexpected_force_N", "N"), ("unexpected_torque_Nm", "N m")):
        v = getattr(i, name)
        if not v > 0:
            raise ScenarioError(f"rig.interlocks.{name}", f"must be positive, got {v} {unit}")
    if not i.clearance >= 0:
        raise ScenarioError("rig.interlocks.clearance", f"must be non-negative, got {i.clearance} m")
    # The nominal age of the newest sample at the simulation: the measurement latency,
    # the sensor's own period (a reading is held until the next sample), one loop step.
    Ts = sensor_period(s) or 0.0
    nominal = r.latency.measurement_samples + Ts / r.period + 1.0
    if i.stale_sensor and not i.stale_sensor_samples > nominal:
        raise ScenarioError(
            "rig.interlocks.stale_sensor_samples",
            f"must exceed the nominal age of a sample, {nominal:.3g} loop samples (measurement latency, the sensor's "
            f"own period, one loop step); got {i.stale_sensor_samples}: the watchdog would trip on every sample",
        )


def validate_faults(s: HilScenario) -> None:
    r = s.rig
    stuck = 0
    for n, f in enumerate(r.faults):
        path = f"rig.faults[{n}]"
        start = f.time_s if isinstance(f, NanSample) else f.start_s
        key = "time_s" if isinstance(f, NanSample) else "start_s"
        if not start >= 0:
            raise ScenarioError(f"{path}.{key}", f"must be non-negative, got {start} s")
        end = getattr(f, "end_s", None)
        if end is not None and not end > start:
            raise ScenarioError(f"{path}.end_s", f"must be after start_s ({start} s), got {end} s")
        if isinstance(f, BiasStep) and len(f.bias) != 6:
            raise ScenarioError(f"{path}.bias", f"needs 6 values [tx, ty, tz, fx, fy, fz], got {len(f.bias)}")
        if isinstance(f, LatencySpike) and not 1 <= f.samples <= 10000:
            raise ScenarioError(f"{path}.samples", f"must be a whole number of samples in 1..10000, got {f.samples}")
        if isinstance(f, LegStuck):
            stuck += 1
            if not 0 <= f.leg <= 5:
                raise ScenarioError(f"{path}.leg", f"must be a leg index 0..5, got {f.leg}")
            if r.hexapod.ideal:
                raise ScenarioError(f"{path}", "a stuck leg needs a non-ideal hexapod (rig.hexapod.ideal: false): ideal legs follow the command exactly")
            if stuck > 1:
                raise ScenarioError(f"{path}", "at most one LegStuck fault per scenario")
