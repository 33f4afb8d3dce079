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
import math
import typing
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.schema import Transform
from pydrake.math import RigidTransform, RollPitchYaw

from docksim_drake.resources import data_path
from docksim_drake.scenario import X_TD, NumericalScenario, ScenarioError, initial_state
from docksim_drake.stewart import StewartGeometry, StewartGeometryError, check_path
from docksim_drake.systems.force_torque_table import ForceTorqueSensor, validate_force_torque_sensor
from docksim_drake.systems.stewart_platform import StewartParameters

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
    """A 6-6 rotary-symmetric Stewart platform (docksim_drake/stewart.py)."""

    base_radius: float = 0.60  # Radius of the base-joint circle [m].
    platform_radius: float = 0.35  # Radius of the platform-joint circle [m].
    base_half_angle_deg: float = 20.0  # Half the angle between the two joints of a base pair [deg].
    platform_half_angle_deg: float = 20.0  # The same on the platform [deg].
    neutral_height: float = 0.80  # Platform above the base at home [m].


@dataclass
class Servo:
    """Each leg's position loop, a second-order closed loop."""

    natural_frequency_hz: float = 100.0  # Closed-loop natural frequency f_n [Hz].
    damping_ratio: float = 0.7  # ζ [-].


@dataclass
class Hexapod:
    ideal: bool = False  # True: the legs follow the command exactly, with no lag (every other field but geometry and stroke ignored).
    geometry: HexapodGeometry = field(default_factory=HexapodGeometry)
    servo: Servo = field(default_factory=Servo)
    stroke: float = 0.15  # Leg stroke ± about the neutral leg length [m].
    velocity_limit: float = 0.5  # Leg speed limit [m/s].
    acceleration_limit: float = 20.0  # Leg acceleration limit [m/s²].
    encoder_resolution: float = 1e-6  # Leg encoder step; 0: exact [m].
    fk_tolerance: float = 1e-9  # Forward kinematics: largest leg-length residual [m].
    fk_max_iterations: int = 10  # Forward kinematics: Newton steps allowed per loop step [-].


@dataclass
class Latency:
    """Added loop delays, in whole loop samples (beyond those of the hexapod's servo and
    the sensor's own sampling)."""

    command_samples: int = 0  # From the simulation's pose to the hexapod's command [samples].
    measurement_samples: int = 0  # From the sensor's reading to the simulation [samples].


@dataclass
class Interlocks:
    """The rig's safety interlocks: a trip stops the run (status `interlock`)."""

    contact_force_limit: typing.Optional[float] = 4500.0  # Largest contact force |F| (thesis Table 5.1); null: not checked [N].
    leg_stroke: bool = True  # Trip when a leg reaches its stroke [-].
    leg_velocity: bool = True  # Trip when a leg reaches its velocity limit [-].
    sensor_saturation: bool = True  # Trip when the sensor reads full scale on any channel [-].
    fk_not_converged: bool = True  # Trip when the forward kinematics does not converge [-].


@dataclass
class Tolerances:
    """How far the HIL may depart from the numerical reference and still pass."""

    docking_time_rel: float = 0.01  # Docking time, relative [-].
    peak_force_rel: float = 0.05  # Peak chaser axial and shear force, relative [-].
    tip_rms_m: float = 1e-3  # RMS of the probe-tip-in-drogue difference [m].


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
    tolerances: Tolerances = field(default_factory=Tolerances)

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
    from docksim_drake.scenario import load_scenario

    return load_scenario(filename or DEFAULT_HIL_FILE, name, overrides, schema=HilScenario)


# ---------------------------------------------------------------------------
# Derived quantities.


def numerical_part(scenario: HilScenario) -> NumericalScenario:
    """The same scenario without its rig: what the numerical reference runs."""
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
    """RigInterlock's parameter vector."""
    i = scenario.rig.interlocks
    limit = math.inf if i.contact_force_limit is None else i.contact_force_limit
    return [limit, float(i.leg_stroke), float(i.leg_velocity), float(i.sensor_saturation), float(i.fk_not_converged)]


def initial_probe_in_drogue(scenario: NumericalScenario) -> RigidTransform:
    """X_DP at t = 0 (P parallel to C, D to T)."""
    from docksim_drake.scenario import X_CP

    s = initial_state(scenario)
    return (s.X_WT @ X_TD(scenario)).inverse() @ s.X_WC @ X_CP(scenario)


# ---------------------------------------------------------------------------
# Validation.


def validate_rig(s: HilScenario) -> None:
    """Raise ScenarioError naming the first rig field that makes the scenario unrunnable,
    including a commanded start outside the hexapod's workspace."""
    r = s.rig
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
    except ValueError as e:
        field_name = str(e).split(".", 1)[1].split(" ", 1)[0] if "StewartParameters." in str(e) else ""
        mapping = {"servo_frequency": "servo.natural_frequency_hz", "damping_ratio": "servo.damping_ratio"}
        raise ScenarioError(f"rig.hexapod.{mapping.get(field_name, field_name)}".rstrip("."), str(e).split(" ", 1)[1]) from None
    if h.stroke >= geometry.neutral_leg_length:
        raise ScenarioError("rig.hexapod.stroke", f"must be shorter than the neutral leg length ({geometry.neutral_leg_length:.3f} m), got {h.stroke} m")
    if not h.ideal and h.servo.natural_frequency_hz >= 0.5 * r.rate_hz:
        raise ScenarioError(
            "rig.hexapod.servo.natural_frequency_hz",
            f"must be below the loop's Nyquist frequency ({0.5 * r.rate_hz:g} Hz), got {h.servo.natural_frequency_hz} Hz",
        )
    try:
        validate_force_torque_sensor(r.sensor, r.period, "rig.sensor")
    except ValueError as e:
        path, _, message = str(e).partition(": ")
        raise ScenarioError(path, message) from None
    if not (math.isfinite(r.contact_gate_N) and r.contact_gate_N >= 0):
        raise ScenarioError("rig.contact_gate_N", f"must be a non-negative force, got {r.contact_gate_N} N")
    if r.interlocks.contact_force_limit is not None and not r.interlocks.contact_force_limit > 0:
        raise ScenarioError("rig.interlocks.contact_force_limit", f"must be positive, got {r.interlocks.contact_force_limit} N")
    for name in ("docking_time_rel", "peak_force_rel", "tip_rms_m"):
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
