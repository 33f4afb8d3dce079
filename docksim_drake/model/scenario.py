"""Scenario schema (README, "Scenario files"): Drake-style dataclasses loaded with `yaml_load_typed`.

A scenario file holds named scenarios; each one is applied on top of the defaults
below (the thesis's parameters, docs/physics.md §2), so an entry only states what it changes.
Units are SI in every field; angles in YAML are degrees where the field says so.
"""


import copy
import dataclasses
import functools
import json
import math
import re
import typing
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.common.schema import Rotation, Transform
from pydrake.common.yaml import yaml_dump_typed
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.systems.analysis import GetIntegrationSchemes, SimulatorConfig

from docksim_drake.physics.contact_law import DAMPING_LAWS, FRICTION_LAWS, hertz_stiffness
from docksim_drake.physics.flexible_probe import probe_chain
from docksim_drake.physics.probe_compliance import tube_compliances
from docksim_drake.physics.geometry import DrogueProfile, detect
from docksim_drake.core.resources import data_path
from docksim_drake.core.typed_yaml import ScenarioError, YamlText, load_node, read_document, set_paths
from docksim_drake.physics.watchdog import STEPS_PER_CONTACT_PERIOD, contact_timescale

DEFAULT_SCENARIO_FILE = data_path("diagrams", "numerical.yaml")
DEFAULT_SCENARIO_NAME = "ThesisWorstCase"


@dataclass
class Material:
    youngs_modulus: float = 68e9  # Young's modulus E [Pa].
    poisson_ratio: float = 0.33  # Poisson's ratio ν [-].


@dataclass
class Spacecraft:
    mass: float = 350.0  # [kg].
    inertia: list[float] = field(default_factory=lambda: [118.0, 96.0, 92.0])  # Principal moments (Ixx, Iyy, Izz) about the CoM [kg m²].
    half_side: float = 0.5  # Half side of the cube drawn for the body, visual only [m].


BODIES = ("chaser", "target")  # The two Spacecraft sections, in the order of the plant's state (docs/architecture.md §4).


def _default_target() -> Spacecraft:
    return Spacecraft(mass=759.0, inertia=[720.0, 791.0, 990.0], half_side=0.86)


PROBE_MODELS = ("chain", "quasi_static")  # FlexibleProbe.model.


@dataclass
class FlexibleProbe:
    """The probe as a bending tube, a chain of rigid segments (docs/physics.md §10).
    The defaults are the `FlexibleThesis` probe: an aluminium tube (docksim's choice of
    section; the thesis gives only the length and the tip)."""

    segments: int = 8  # N, rigid segments, one bending joint each [-].
    outer_diameter: float = 0.040  # D_o of the tube [m].
    inner_diameter: float = 0.030  # D_i of the tube; 0 for a solid rod [m].
    youngs_modulus: float = 68e9  # E [Pa]: aluminium, as the thesis's drogue.
    density: float = 2700.0  # ρ [kg/m³]: aluminium.
    damping_ratio: float = 0.02  # ζ, structural damping of the first bending mode [-].
    # chain: the N segments with their joint springs and dampers, in the plant; quasi_static:
    # the tube's static tip compliance in series with the contact, without its inertia
    # (docs/physics.md §10.1, "The quasi-static probe") [-].
    model: str = "chain"


@dataclass
class ShaftContact:
    """The probe shaft against the drogue's mouth lip and face (docs/physics.md §10.2)."""

    radius: float = 0.020  # r_s, the shaft's outer radius [m].


@dataclass
class Probe:
    base_offset: float = 1.747  # F2, the probe base, along the chaser's +x from its CoM [m].
    length: float = 0.230  # F2 → F3, probe base to the tip-hemisphere centre [m].
    tip_radius: float = 0.025  # R_p, radius of the hemispherical tip [m].
    material: Material = field(default_factory=lambda: Material(3.275e9, 0.41))  # Vespel SP3.
    flexible: typing.Optional[FlexibleProbe] = None  # None: a rigid probe; else the bending tube of docs/physics.md §10.
    shaft: typing.Optional[ShaftContact] = None  # None: the tip is the only contact; else the shaft too (docs/physics.md §10.2).


@dataclass
class DrogueMount:
    """A compliant drogue mount (docs/physics.md §10.4): the drogue a body of its own, its
    centre of mass at D, on a 6-DOF spring-damper (Drake's LinearBushingRollPitchYaw)
    to the target at D.  The defaults are `CompliantMountThesis`'s, docksim's choice: a
    50 Hz mount, 5 % damped, for a 5 kg drogue."""

    mass: float = 5.0  # m_d, the drogue's mass, added to the target's [kg].
    inertia: list[float] = field(default_factory=lambda: [0.05, 0.05, 0.05])  # Principal moments about D, drogue axes [kg m²].
    stiffness: list[float] = field(default_factory=lambda: [4.935e5, 4.935e5, 4.935e5])  # Along x_D, y_D, z_D [N/m].
    damping: list[float] = field(default_factory=lambda: [157.1, 157.1, 157.1])  # Along x_D, y_D, z_D [N s/m].
    torsional_stiffness: list[float] = field(default_factory=lambda: [4935.0, 4935.0, 4935.0])  # About x_D, y_D, z_D (roll-pitch-yaw) [N m/rad].
    torsional_damping: list[float] = field(default_factory=lambda: [1.571, 1.571, 1.571])  # About x_D, y_D, z_D [N m s/rad].


@dataclass
class Drogue:
    base_offset: float = 0.860  # F5, the drogue base, along the target's +x from its CoM [m].
    cylinder_radius: float = 0.035  # R_cyl, docking-cylinder radius [m].
    cylinder_length: float = 0.030  # L_cyl, docking-cylinder length [m].
    cone_length: float = 0.195  # L_cone, cylinder end to mouth plane [m].
    mouth_radius: float = 0.133  # R_mouth; the thesis code's atan(98/195) cone (docs/physics.md §2.1) [m].
    face_radius: typing.Optional[float] = None  # R_face, outer radius of the front face; None: the target's half side [m].
    material: Material = field(default_factory=Material)  # Aluminium.
    mount: typing.Optional[DrogueMount] = None  # None: the drogue rigid on the target; else compliant (docs/physics.md §10.4).


@dataclass
class Contact:
    stiffness: typing.Optional[float] = None  # K_c; None: Hertz from the two materials and R_p [N/m^1.5].
    exponent: float = 1.5  # Hertz exponent n [-].
    damping: str = "thesis"  # thesis | hunt_crossley | lankarani_nikravesh | flores | none.
    damping_ratio: float = 0.01  # `thesis` law: β = damping_ratio · K_c [s·m^(n−γ−1)]: s·m^−0.9 for n = 1.5, γ = 1.4.
    damping_exponent: float = 1.4  # `thesis` law: γ in β δ^γ δ̇ [-].
    restitution: float = 0.5  # e, for hunt_crossley, lankarani_nikravesh, flores [-].
    friction: str = "adams_step"  # adams_step | thesis_sine | none.
    mu_static: float = 0.15  # μ_s [-].
    mu_dynamic: float = 0.10  # μ_d [-].
    stiction_velocity: float = 2.5e-4  # v_s, end of the stiction ramp [m/s].
    transition_velocity: float = 5e-4  # v_d, start of dynamic friction [m/s].
    docking_tolerance: float = 1e-3  # Docked when the tip centre is within R_p + this of the base [m].


@dataclass
class BodyState:
    X_W: Transform = field(default_factory=Transform)  # Pose of the body (its CoM frame) in W; translation [m], rotation e.g. !Rpy {deg: [r, p, y]}.
    v_B: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])  # Velocity of the CoM in body axes [m/s].
    w_B: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])  # Angular velocity in body axes [rad/s].


def _thesis_target_state() -> BodyState:
    return BodyState(X_W=Transform(RigidTransform(RollPitchYaw(0.0, math.pi, 0.0), [0.0, 0.0, 0.0])))


@dataclass
class Approach:
    """Initial conditions relative to the drogue, as sweeps use them."""

    axial_gap: float = 0.020  # Tip centre in front of the mouth plane, along x_D [m].
    lateral_offset: list[float] = field(default_factory=lambda: [0.0, 0.0])  # Tip centre (y, z) in D [m].
    misalignment_deg: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])  # Chaser roll-pitch-yaw about its own axes, from aligned with the drogue axis [deg].
    closing_speed: float = 0.1  # Chaser CoM velocity along the chaser's +x (the probe axis) [m/s].
    lateral_velocity: list[float] = field(default_factory=lambda: [0.0, 0.0])  # Added chaser velocity (y, z) in D [m/s].
    angular_velocity: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])  # Chaser angular velocity in chaser body axes [rad/s].
    target: BodyState = field(default_factory=_thesis_target_state)  # The target's pose and velocity in W.


@dataclass
class WorldPoses:
    """Initial conditions as the thesis gives them (its Tables 3.2/3.3)."""

    chaser: BodyState = field(default_factory=BodyState)
    target: BodyState = field(default_factory=_thesis_target_state)


def _default_simulator_config() -> SimulatorConfig:
    # Converged defaults: see tests/test_convergence.py and the README.
    return SimulatorConfig(
        integration_scheme="runge_kutta3",
        max_step_size=0.02,
        accuracy=1e-6,
        use_error_control=True,
    )


@dataclass
class Watchdog:
    """Limits of the physics watchdog, which ends a run as `diverged` when one breaks
    (README, "When things go wrong")."""

    energy_tolerance: float = 1e-3  # Kinetic + Hertz energy may exceed its initial value E0 by this fraction of E0 [-] ...
    energy_floor: float = 1e-9  # ... plus this, for a pair that starts at rest [J].
    max_penetration_fraction: float = 0.1  # Penetration δ may not exceed this fraction of the tip radius R_p [-].


@dataclass
class Capture:
    """The soft-capture latches on the probe head and the capture ring in the docking
    cylinder (docs/physics.md §10.3).  docksim's choices: the thesis has no latch."""

    ring_depth: float = 0.0255  # x_r, the ring's back face from the drogue base, along x_D: 0.5 mm above the tip on the base [m].
    ring_radius: float = 0.031  # R_r, the ring's bore [m].
    latch_radius: float = 0.034  # R_l, the latches' reach from the probe axis, relaxed [m].
    ramp_angle_deg: float = 30.0  # α, the ring's entry chamfer from the drogue axis [deg].
    preload: float = 20.0  # F₀, the latch springs' preload, all latches together [N].
    stiffness: float = 5000.0  # k, their radial stiffness, all latches together [N/m].
    friction: float = 0.1  # μ between latch and chamfer [-].
    retention_stiffness: float = 1.0e6  # k_r, the ring's back face holding the closed latches [N/m].


@dataclass
class NumericalScenario:
    chaser: Spacecraft = field(default_factory=Spacecraft)
    target: Spacecraft = field(default_factory=_default_target)
    probe: Probe = field(default_factory=Probe)
    drogue: Drogue = field(default_factory=Drogue)
    contact: Contact = field(default_factory=Contact)
    initial: typing.Union[Approach, WorldPoses] = field(default_factory=Approach)  # !Approach {...} or !WorldPoses {...}.
    simulator_config: SimulatorConfig = field(default_factory=_default_simulator_config)  # Integrator; max_step_size [s], accuracy [-].
    duration: float = 10.0  # Longest simulated time [s].
    stop_on_docking: bool = True  # End the run when docked.
    escape_distance: float = 0.05  # Escaped when, after a contact, the tip centre is this far in front of the mouth plane [m].
    log_period: float = 1e-4  # Sample period of timeseries.npz [s].
    watchdog: Watchdog = field(default_factory=Watchdog)  # Limits of the physics watchdog.
    capture: typing.Optional[Capture] = None  # None: no latches (a run ends docked); else soft capture (docs/physics.md §10.3).


# ---------------------------------------------------------------------------
# Derived quantities.

# Rotation taking the chaser, aligned with the drogue axis, into D: the probe axis +x_C
# points along −x_D (the thesis's target is turned 180° about y).
R_DC_ALIGNED = RotationMatrix.MakeYRotation(math.pi)


def drogue_profile(scenario: NumericalScenario) -> DrogueProfile:
    d = scenario.drogue
    return DrogueProfile(
        cylinder_radius=d.cylinder_radius,
        cylinder_length=d.cylinder_length,
        cone_length=d.cone_length,
        mouth_radius=d.mouth_radius,
        face_radius=d.face_radius if d.face_radius is not None else scenario.target.half_side,
    )


def contact_stiffness(scenario: NumericalScenario) -> float:
    if scenario.contact.stiffness is not None:
        return scenario.contact.stiffness
    p, d = scenario.probe.material, scenario.drogue.material
    return hertz_stiffness(
        p.youngs_modulus, p.poisson_ratio, d.youngs_modulus, d.poisson_ratio, scenario.probe.tip_radius
    )


def X_CPb(scenario: NumericalScenario) -> RigidTransform:
    """Probe-base frame Pb (F2) in the chaser frame C."""
    return RigidTransform([scenario.probe.base_offset, 0.0, 0.0])


def X_CP(scenario: NumericalScenario) -> RigidTransform:
    """Probe-tip frame P (F3) in the chaser frame C."""
    return RigidTransform([scenario.probe.base_offset + scenario.probe.length, 0.0, 0.0])


def probe_chain_of(scenario: NumericalScenario):
    """The flexible probe's chain (flexible_probe.ProbeChain), None for a rigid probe or
    a quasi-static one (its compliance is the contact law's, `probe_compliances`)."""
    f = scenario.probe.flexible
    if f is None or f.model == "quasi_static":
        return None
    return probe_chain(
        scenario.probe.length, f.segments, f.outer_diameter, f.inner_diameter, f.youngs_modulus, f.density, f.damping_ratio
    )


def probe_compliances(scenario: NumericalScenario) -> tuple[float, float]:
    """(c_lat, c_ax) [m/N] of the quasi-static flexible probe's tip (physics/
    probe_compliance.py); (0, 0) for a rigid probe or the segment chain."""
    f = scenario.probe.flexible
    if f is None or f.model != "quasi_static":
        return 0.0, 0.0
    return tube_compliances(scenario.probe.length, f.outer_diameter, f.inner_diameter, f.youngs_modulus)


def X_CPj(scenario: NumericalScenario) -> RigidTransform:
    """The flexible probe's first joint frame (docs/physics.md §10) in the chaser frame C:
    h/2 along the probe from its base, parallel to C."""
    return RigidTransform([scenario.probe.base_offset + probe_chain_of(scenario).first_joint_offset, 0.0, 0.0])


def X_TD(scenario: NumericalScenario) -> RigidTransform:
    """Drogue-base frame D (F5) in the target frame T."""
    return RigidTransform([scenario.drogue.base_offset, 0.0, 0.0])


class InitialState(typing.NamedTuple):
    X_WC: RigidTransform
    v_WC: np.ndarray  # CoM velocity in W [m/s].
    w_WC: np.ndarray  # Angular velocity in W [rad/s].
    X_WT: RigidTransform
    v_WT: np.ndarray
    w_WT: np.ndarray


def initial_state(scenario: NumericalScenario, profile: typing.Optional[DrogueProfile] = None) -> InitialState:
    """World poses and spatial velocities of both bodies at t = 0 (`profile`: the
    scenario's drogue profile where the caller has derived it already)."""
    init = scenario.initial
    if isinstance(init, WorldPoses):
        c, t = init.chaser, init.target
        X_WC = c.X_W.GetDeterministicValue()
        v_WC = X_WC.rotation() @ np.asarray(c.v_B, float)
        w_WC = X_WC.rotation() @ np.asarray(c.w_B, float)
    else:
        t = init.target
        X_WT = t.X_W.GetDeterministicValue()
        X_WD = X_WT @ X_TD(scenario)
        R_DC = R_DC_ALIGNED @ RotationMatrix(RollPitchYaw(np.radians(init.misalignment_deg)))
        p_DP = [(profile or drogue_profile(scenario)).depth + init.axial_gap, *init.lateral_offset]
        X_DP = RigidTransform(R_DC, p_DP)  # P is parallel to C.
        X_WC = X_WD @ X_DP @ X_CP(scenario).inverse()
        R_WD = X_WD.rotation()
        v_WC = X_WC.rotation() @ np.array([init.closing_speed, 0.0, 0.0]) + R_WD @ np.array(
            [0.0, *init.lateral_velocity]
        )
        w_WC = X_WC.rotation() @ np.asarray(init.angular_velocity, float)
    X_WT = t.X_W.GetDeterministicValue()
    v_WT = X_WT.rotation() @ np.asarray(t.v_B, float)
    w_WT = X_WT.rotation() @ np.asarray(t.w_B, float)
    return InitialState(X_WC, v_WC, w_WC, X_WT, v_WT, w_WT)


def initial_probe_in_drogue(scenario: NumericalScenario) -> RigidTransform:
    """X_DP at t = 0 (P parallel to C, D to T): the probe tip's pose in the drogue, as
    the scenario check and the HIL rig's start pose use it (docs/physics.md §1.2)."""
    s = initial_state(scenario)
    return (s.X_WT @ X_TD(scenario)).inverse() @ s.X_WC @ X_CP(scenario)


# ---------------------------------------------------------------------------
# Validation.

# Bounds on a scenario's numbers, so that no value overflows or underflows the
# arithmetic downstream (README, "When things go wrong").
MAX_MAGNITUDE = 1e15  # Largest magnitude of any number, in its SI unit.
MIN_MAGNITUDE = 1e-300  # Smallest magnitude of a non-zero number (no subnormals).
MASS_RANGE = (1e-3, 1e9)  # A body's mass [kg].
INERTIA_RANGE = (1e-9, 1e15)  # A principal moment of inertia [kg m²].
MAX_POSITION = 1e5  # A body's distance from the origin of W [m].
MIN_AXIS_NORM = 1e-9  # The shortest !AngleAxis axis taken for a direction [-].
MAX_ACCURACY = 1e-2  # simulator_config.accuracy beyond this is refused [-].
# Resource bounds, checked before a run.  Each logged sample takes about 1.3 kB in
# timeseries.csv and 0.8 kB in memory; each integrator step 0.6 kB of logs in memory.
MAX_LOGGED_SAMPLES = 1_000_000  # duration / log_period.
MAX_STEPS = 2_000_000  # duration / max_step_size: the fewest steps the run takes.

# Schemes Drake offers that this diagram refuses.  In pydrake 1.51 both evaluate the
# derivative at the trial end state last; after a rejected step the retry starts from
# cached kinematics of the rejected state (more derivative evaluations than detector
# calls, by the number of rejections).  On ThesisWorstCase without damping, at
# accuracy 1e-7, energy drifts 1.9e-4 (runge_kutta5) and 4.8e-5 (bogacki_shampine3)
# against 2e-6 with runge_kutta3; runge_kutta5 at 1e-8 once hung on such a retry.
UNRELIABLE_SCHEMES = ("runge_kutta5", "bogacki_shampine3")
# cenic integrates a MultibodyPlant's own (SceneGraph) contact, which this diagram
# does not have (its contact is the docking-contact unit): it stops at t = 0.
UNSUPPORTED_SCHEMES = ("cenic",)
RECOMMENDED_SCHEMES = "runge_kutta3 (the default), radau3 or implicit_euler"

# What resolves the contact, per scheme (README "When things go wrong", "Integrator
# settings"; tests/test_integrator_resolution.py holds it).  Error-controlled: the
# loosest `accuracy` of the ladder 1e-2, 3e-3, 1e-3, 3e-4, 1e-4, … from which every
# tighter one keeps the thesis case's (ThesisWorstCase) chaser peak axial and shear
# forces within 5 % of the converged run (1581.7 N / 3765.5 N at the default 1e-6), and
# what the next looser one gives.  The Hertz contact lasts ≈ 4–13 ms here; the
# first-order implicit schemes damp it numerically unless the error control keeps their
# steps far shorter than that.
MAX_ACCURACY_BY_SCHEME = {
    "runge_kutta3": (3e-4, "at 1e-3 its peak shear is 6 % low"),
    "radau3": (3e-4, "at 1e-3 its peak shear is 13 % low, at 1e-2 55 % low with 3 impacts instead of 4"),
    "implicit_euler": (1e-6, "at 3e-6 its peak shear is 6 % low, at 1e-3 the run diverges"),
    "velocity_implicit_euler": (1e-6, "at 3e-6 its peak shear is 6 % low, at 1e-2 98 % low with one impact"),
    "radau1": (3e-7, "at 1e-6 its peak shear is 5.0 % low, at 1e-2 97 % low with one impact"),
}
# Fixed steps (no error control, or use_error_control: false) at the bound of
# fixed_step_bound (1/100 of the contact's natural period) resolve the contact with
# these schemes (peaks within 0.2 % on the thesis case) ...
FIXED_STEP_SCHEMES = ("runge_kutta2", "runge_kutta3", "semi_explicit_euler", "radau3")
# ... but not with these: explicit Euler multiplies an undamped oscillation's energy by
# 1 + (ωh)² every step (at the bound the watchdog stops the thesis case at 2.2 s), and
# the first-order implicit schemes damp it (at the bound the peak shear is 18 % low,
# radau1's 29 %).
FIXED_STEP_REFUSED = {
    "explicit_euler": "explicit_euler adds energy to every undamped oscillation, the contact's included (|1 + iωh| > 1 at any step; "
                      "at 1/100 of the contact period the thesis case diverges at 2.2 s)",
    "implicit_euler": "implicit_euler with fixed steps damps the contact numerically (at 1/100 of its period the thesis case's "
                      "peak shear is 18 % low)",
    "velocity_implicit_euler": "velocity_implicit_euler with fixed steps damps the contact numerically (at 1/100 of its period "
                               "the thesis case's peak shear is 18 % low)",
    "radau1": "radau1 with fixed steps damps the contact numerically (at 1/100 of its period the thesis case's peak shear is 29 % low)",
}


def accuracy_bound(scheme: str) -> typing.Optional[float]:
    """The loosest simulator_config.accuracy that resolves the contact with the
    error-controlled `scheme`, None for a scheme without a measured bound."""
    entry = MAX_ACCURACY_BY_SCHEME.get(scheme)
    return None if entry is None else entry[0]


def _check(cond: bool, path: str, message: str) -> None:
    if not cond:
        raise ScenarioError(path, message)


def _check_number(v, path: str) -> None:
    _check(math.isfinite(v), path, f"must be a finite number, got {v}")
    _check(abs(v) <= MAX_MAGNITUDE, path, f"must be at most {MAX_MAGNITUDE:g} in magnitude, got {v}")
    _check(v == 0 or abs(v) >= MIN_MAGNITUDE, path, f"is too small to be a physical value: {v}")


def _check_numbers(obj, path: str) -> None:
    """Every number of the scenario must be finite and of a sane magnitude."""
    if isinstance(obj, bool) or obj is None or isinstance(obj, str):
        return
    if isinstance(obj, (int, float, np.floating, np.integer)):
        _check_number(float(obj), path)
    elif isinstance(obj, (list, tuple, np.ndarray)):
        for i, v in enumerate(obj):
            _check_numbers(v, f"{path}[{i}]")
    elif dataclasses.is_dataclass(obj):
        for f in dataclasses.fields(obj):
            _check_numbers(getattr(obj, f.name), f"{path}.{f.name}" if path else f.name)
    elif isinstance(obj, SimulatorConfig):
        for name in ("max_step_size", "accuracy", "start_time", "target_realtime_rate"):
            _check_numbers(getattr(obj, name), f"{path}.{name}")
    # Transforms are checked by _check_transform.


def _check_vector3(v, path: str, what: str) -> np.ndarray:
    if not isinstance(v, np.ndarray):
        raise ScenarioError(path, f"must be a list of 3 numbers ({what}); random values are not supported: a scenario is deterministic")
    _check(v.shape == (3,), path, f"needs 3 numbers ({what}), got {v.size}")
    for i, x in enumerate(v):
        _check_number(float(x), f"{path}[{i}]")
    return v


def check_pose(t, path: str, frame: str = "W", max_position: float = MAX_POSITION) -> None:
    """A deterministic pose in `frame`: refuses random translations and rotations, a zero
    !AngleAxis axis, a base_frame (a pose is always in its documented frame), non-finite
    numbers and a translation farther than `max_position` from the frame's origin.  The
    one check of every pose a scenario holds: the initial poses (in W) and the HIL rig's
    lab mounting (hil_scenario.validate_lab)."""
    _check(isinstance(t, Transform), path, f"must be a pose (translation, rotation), got {type(t).__name__}")
    in_frame = "the world frame W" if frame == "W" else f"its parent frame {frame}"
    _check(
        t.base_frame in (None, "", "world"),
        f"{path}.base_frame",
        f"not supported ({t.base_frame!r}): this pose is always in {in_frame}; remove base_frame",
    )
    p = _check_vector3(t.translation, f"{path}.translation", "[m]")
    _check(float(np.linalg.norm(p)) <= max_position, f"{path}.translation", f"must lie within {max_position:g} m of {frame}'s origin, got {p.tolist()} m")
    r = t.rotation.value if isinstance(t.rotation, Rotation) else t.rotation
    where = f"{path}.rotation"
    if isinstance(r, Rotation.Identity):
        return
    if isinstance(r, Rotation.Rpy):
        _check_vector3(r.deg, f"{where}.deg", "roll, pitch, yaw [deg]")
        return
    if isinstance(r, Rotation.AngleAxis):
        angle = r.angle_deg
        _check(isinstance(angle, (int, float)), f"{where}.angle_deg", "must be a number [deg]; random values are not supported: a scenario is deterministic")
        _check_number(float(angle), f"{where}.angle_deg")
        axis = _check_vector3(r.axis, f"{where}.axis", "a direction")
        _check(
            float(np.linalg.norm(axis)) >= MIN_AXIS_NORM,
            f"{where}.axis",
            f"must be a non-zero direction, got {axis.tolist()} (a zero axis is no rotation at all)",
        )
        return
    raise ScenarioError(where, f"!{type(r).__name__} is not supported: a scenario is deterministic; use !Rpy, !AngleAxis or no rotation")


def _check_spacecraft(s: Spacecraft, path: str) -> None:
    lo, hi = MASS_RANGE
    _check(s.mass > 0, f"{path}.mass", f"must be positive, got {s.mass} kg")
    _check(lo <= s.mass <= hi, f"{path}.mass", f"must be in [{lo:g}, {hi:g}] kg, got {s.mass:g} kg")
    _check(len(s.inertia) == 3, f"{path}.inertia", f"needs 3 principal moments, got {len(s.inertia)}")
    I = s.inertia
    _check(all(v > 0 for v in I), f"{path}.inertia", f"principal moments must be positive, got {I} kg m²")
    lo, hi = INERTIA_RANGE
    _check(all(lo <= v <= hi for v in I), f"{path}.inertia", f"principal moments must be in [{lo:g}, {hi:g}] kg m², got {I}")
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        _check(
            I[j] + I[k] >= I[i],
            f"{path}.inertia",
            f"non-physical: violates the triangle inequality I{'xyz'[j]} + I{'xyz'[k]} ≥ I{'xyz'[i]} ({I} kg m²)",
        )
    _check(s.half_side > 0, f"{path}.half_side", f"must be positive, got {s.half_side} m")


def _check_material(m: Material, path: str) -> None:
    _check(m.youngs_modulus > 0, f"{path}.youngs_modulus", f"must be positive, got {m.youngs_modulus} Pa")
    _check(-1.0 < m.poisson_ratio < 0.5, f"{path}.poisson_ratio", f"must be in (−1, 0.5), got {m.poisson_ratio}")


MAX_PROBE_SEGMENTS = 64  # probe.flexible.segments: each adds a body and two joints.


def _check_flexible_probe(f: FlexibleProbe, path: str) -> None:
    _check(
        isinstance(f.segments, int) and not isinstance(f.segments, bool) and 1 <= f.segments <= MAX_PROBE_SEGMENTS,
        f"{path}.segments",
        f"must be a whole number in [1, {MAX_PROBE_SEGMENTS}], got {f.segments!r}",
    )
    _check(f.outer_diameter > 0, f"{path}.outer_diameter", f"must be positive, got {f.outer_diameter} m")
    _check(
        0 <= f.inner_diameter < f.outer_diameter,
        f"{path}.inner_diameter",
        f"must be in [0, outer_diameter = {f.outer_diameter} m), got {f.inner_diameter} m",
    )
    _check(f.youngs_modulus > 0, f"{path}.youngs_modulus", f"must be positive, got {f.youngs_modulus} Pa")
    _check(f.density > 0, f"{path}.density", f"must be positive, got {f.density} kg/m³")
    _check(f.damping_ratio >= 0, f"{path}.damping_ratio", f"must be non-negative, got {f.damping_ratio}")
    _check(f.model in PROBE_MODELS, f"{path}.model", f"must be one of {', '.join(PROBE_MODELS)}, got {f.model!r}")


def _check_mount(s: NumericalScenario) -> None:
    m, path = s.drogue.mount, "drogue.mount"
    lo, hi = MASS_RANGE
    _check(lo <= m.mass <= hi, f"{path}.mass", f"must be in [{lo:g}, {hi:g}] kg, got {m.mass:g} kg")
    for name, unit, positive in (("inertia", "kg m²", True), ("stiffness", "N/m", True), ("damping", "N s/m", False),
                                 ("torsional_stiffness", "N m/rad", True), ("torsional_damping", "N m s/rad", False)):
        v = getattr(m, name)
        _check(len(v) == 3, f"{path}.{name}", f"needs 3 numbers (x_D, y_D, z_D), got {len(v)}")
        _check(all((x > 0) if positive else (x >= 0) for x in v), f"{path}.{name}",
               f"must be {'positive' if positive else 'non-negative'}, got {list(v)} {unit}")
    I = m.inertia
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        _check(I[j] + I[k] >= I[i], f"{path}.inertia", f"non-physical: violates the triangle inequality ({list(I)} kg m²)")
    _check(not _is_chain(s.probe.flexible), path, "the compliant mount is not combined with the segmented probe (probe.flexible.model: chain); "
           "use model: quasi_static, or set one of them to null")  # fmt: skip


def _check_capture(s: NumericalScenario) -> None:
    c, d, p = s.capture, s.drogue, s.probe
    _check(
        p.tip_radius < c.ring_depth <= d.cylinder_length,
        "capture.ring_depth",
        f"must be in (probe.tip_radius = {p.tip_radius} m, drogue.cylinder_length = {d.cylinder_length} m], got {c.ring_depth} m",
    )
    _check(
        p.tip_radius < c.ring_radius < d.cylinder_radius,
        "capture.ring_radius",
        f"must be in (probe.tip_radius = {p.tip_radius} m, drogue.cylinder_radius = {d.cylinder_radius} m), got {c.ring_radius} m",
    )
    _check(
        c.ring_radius < c.latch_radius <= d.cylinder_radius,
        "capture.latch_radius",
        f"must be in (capture.ring_radius = {c.ring_radius} m, drogue.cylinder_radius = {d.cylinder_radius} m], got {c.latch_radius} m",
    )
    for name in ("preload", "stiffness", "friction", "retention_stiffness"):
        v = getattr(c, name)
        _check(v >= 0, f"capture.{name}", f"must be non-negative, got {v}")
    phi = math.degrees(math.atan(c.friction))
    _check(
        0 < c.ramp_angle_deg and c.ramp_angle_deg + phi < 90.0,
        "capture.ramp_angle_deg",
        f"must be in (0°, 90° − atan(capture.friction) = {90 - phi:.3g}°), got {c.ramp_angle_deg}°",
    )
    _check(not _is_chain(p.flexible), "capture", "the latches are for a rigid or quasi-static probe (the segmented probe's head is a "
           "segment of the chain); set probe.flexible.model: quasi_static, probe.flexible: null or capture: null")  # fmt: skip


def _is_chain(flexible) -> bool:
    """Whether `probe.flexible` is the segmented probe (the quasi-static probe is the rigid
    probe's bodies with a compliance in its contact law, docs/physics.md §10.1)."""
    return flexible is not None and flexible.model != "quasi_static"


def _check_vector(v: list, n: int, path: str) -> None:
    _check(len(v) == n, path, f"needs {n} numbers, got {len(v)}")


_check_transform = check_pose  # Poses in W.


def _check_body_state(b: BodyState, path: str) -> None:
    _check_transform(b.X_W, f"{path}.X_W")
    _check_vector(b.v_B, 3, f"{path}.v_B")
    _check_vector(b.w_B, 3, f"{path}.w_B")


@functools.lru_cache(maxsize=None)
def takes_fixed_steps(scheme: str, use_error_control: bool) -> bool:
    """Whether Drake's `scheme` with `use_error_control` steps at max_step_size (the
    integrator's fixed-step mode, as ApplySimulatorConfig sets it)."""
    from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
    from pydrake.systems.primitives import Integrator

    simulator = Simulator(Integrator(1))
    ApplySimulatorConfig(
        SimulatorConfig(integration_scheme=scheme, use_error_control=use_error_control, max_step_size=0.1), simulator
    )
    return simulator.get_integrator().get_fixed_step_mode()


def fixed_step_bound(s: NumericalScenario):
    """The contact time scale that bounds fixed steps (watchdog.contact_timescale): the
    Hertz contact linearised at the watchdog's penetration limit, the stiffest it gets
    in an accepted run, with the pair's reduced mass."""
    delta = s.watchdog.max_penetration_fraction * s.probe.tip_radius
    return contact_timescale(contact_stiffness(s), s.contact.exponent, s.chaser.mass, s.target.mass, delta)


def _check_simulator_config(s: NumericalScenario) -> None:
    sc = s.simulator_config
    path = "simulator_config"
    schemes = GetIntegrationSchemes()
    _check(
        sc.integration_scheme in schemes,
        f"{path}.integration_scheme",
        f"unknown scheme {sc.integration_scheme!r}; one of "
        + ", ".join(x for x in schemes if x not in UNSUPPORTED_SCHEMES + UNRELIABLE_SCHEMES),
    )
    _check(
        sc.integration_scheme not in UNRELIABLE_SCHEMES,
        f"{path}.integration_scheme",
        f"{sc.integration_scheme} restarts rejected steps from stale cached kinematics in Drake 1.51 "
        f"(wrong energy and momentum here); use {RECOMMENDED_SCHEMES}",
    )
    _check(
        sc.integration_scheme not in UNSUPPORTED_SCHEMES,
        f"{path}.integration_scheme",
        f"{sc.integration_scheme} integrates a MultibodyPlant's own SceneGraph contact, which this diagram does not "
        f"have (its contact is the docking-contact unit); use {RECOMMENDED_SCHEMES}",
    )
    _check(sc.max_step_size > 0, f"{path}.max_step_size", f"must be positive, got {sc.max_step_size} s")
    _check(sc.accuracy > 0, f"{path}.accuracy", f"must be positive, got {sc.accuracy}")
    fixed = takes_fixed_steps(sc.integration_scheme, sc.use_error_control)
    if not fixed:
        bound = accuracy_bound(sc.integration_scheme)
        _check(
            bound is not None,
            f"{path}.integration_scheme",
            f"{sc.integration_scheme}: no accuracy is known to resolve the contact with it (not measured; see the README, "
            f"\"Integrator settings\"); use {RECOMMENDED_SCHEMES}",
        )
        _check(
            sc.accuracy <= bound * (1.0 + 1e-12),
            f"{path}.accuracy",
            f"must be at most {bound:g} with {sc.integration_scheme}, got {sc.accuracy:g}: looser, error control no longer "
            f"resolves the contact ({MAX_ACCURACY_BY_SCHEME[sc.integration_scheme][1]} on the thesis case); "
            f"set simulator_config.accuracy ≤ {bound:g} (the default 1e-6 is converged with runge_kutta3)",
        )
    else:
        _check(
            sc.accuracy <= MAX_ACCURACY,
            f"{path}.accuracy",
            f"must be at most {MAX_ACCURACY:g}, got {sc.accuracy:g} (unused by fixed steps, but a sane value)",
        )
    _check(sc.start_time == 0.0, f"{path}.start_time", f"must be 0 (a run starts at t = 0), got {sc.start_time} s")
    _check(sc.target_realtime_rate >= 0.0, f"{path}.target_realtime_rate", f"must be non-negative, got {sc.target_realtime_rate}")
    _check(
        not sc.publish_every_time_step,
        f"{path}.publish_every_time_step",
        "not supported (deprecated in Drake; the loggers record every step anyway); remove it",
    )
    if fixed:
        refused = FIXED_STEP_REFUSED.get(sc.integration_scheme)
        _check(
            refused is None,
            f"{path}.integration_scheme" if sc.integration_scheme == "explicit_euler" else f"{path}.use_error_control",
            f"{refused}; use {'runge_kutta2 with max_step_size ≤ the fixed-step bound, or ' if sc.integration_scheme == 'explicit_euler' else 'error control (use_error_control: true), or '}"
            f"an error-controlled scheme ({RECOMMENDED_SCHEMES})" if refused else "",
        )
        _check(
            sc.integration_scheme in FIXED_STEP_SCHEMES,
            f"{path}.integration_scheme",
            f"{sc.integration_scheme} with fixed steps: not known to resolve the contact (not measured); use one of "
            f"{', '.join(FIXED_STEP_SCHEMES)} or an error-controlled scheme",
        )
        ts = fixed_step_bound(s)
        why = "it has no error control" if sc.use_error_control else "use_error_control: false"
        _check(
            sc.max_step_size <= ts.max_fixed_step * (1.0 + 1e-12),
            f"{path}.max_step_size",
            f"{sc.integration_scheme} takes fixed steps of max_step_size ({why}): {sc.max_step_size:g} s is too long for "
            f"the contact; at most {ts.max_fixed_step:.3g} s, 1/{STEPS_PER_CONTACT_PERIOD} of its natural period "
            f"2π/ω = {ts.period * 1e3:.3g} ms (ω = √(k/m), k = n K_c δ^(n−1) = {ts.stiffness:.3g} N/m at "
            f"δ = {ts.penetration * 1e3:.3g} mm, the watchdog's penetration limit, and m = {ts.reduced_mass:.4g} kg, the "
            f"reduced mass); set max_step_size ≤ {ts.max_fixed_step:.3g} or use an error-controlled scheme "
            "(runge_kutta3, the default)",
        )


def _check_initial(s: NumericalScenario) -> None:
    """The `initial` section: the start as an approach or as world poses."""
    init = s.initial
    if isinstance(init, WorldPoses):
        for body in BODIES:
            _check_body_state(getattr(init, body), f"initial.{body}")
    elif isinstance(init, Approach):
        _check_vector(init.lateral_offset, 2, "initial.lateral_offset")
        _check_vector(init.misalignment_deg, 3, "initial.misalignment_deg")
        _check_vector(init.lateral_velocity, 2, "initial.lateral_velocity")
        _check_vector(init.angular_velocity, 3, "initial.angular_velocity")
        _check_body_state(init.target, "initial.target")
    else:
        raise ScenarioError("initial", f"must be !Approach or !WorldPoses, got {type(init).__name__}")


def _check_probe(s: NumericalScenario) -> None:
    """The `probe` section: its tip, material, flexible tube and shaft."""
    p = s.probe
    _check(p.length > 0, "probe.length", f"must be positive, got {p.length} m")
    _check(p.tip_radius > 0, "probe.tip_radius", f"must be positive, got {p.tip_radius} m")
    _check_material(p.material, "probe.material")
    if p.flexible is not None:
        _check_flexible_probe(p.flexible, "probe.flexible")
    if p.shaft is not None:
        r = p.shaft.radius
        _check(r > 0, "probe.shaft.radius", f"must be positive, got {r} m")
        _check(r <= p.tip_radius, "probe.shaft.radius", f"must be at most probe.tip_radius ({p.tip_radius} m), got {r} m")
        _check(
            p.length > p.tip_radius,
            "probe.length",
            f"must exceed probe.tip_radius ({p.tip_radius} m) for a shaft behind the tip, got {p.length} m",
        )
        _check(
            p.flexible is None,
            "probe.shaft",
            "shaft contact is for the rigid probe only; set probe.flexible: null or probe.shaft: null",
        )


def _check_drogue(s: NumericalScenario) -> None:
    """The `drogue` section: its profile (and the probe tip it must take) and material."""
    p, d = s.probe, s.drogue
    for name in ("cylinder_radius", "cylinder_length", "cone_length", "mouth_radius"):
        v = getattr(d, name)
        _check(v > 0, f"drogue.{name}", f"must be positive, got {v} m")
    _check(
        p.tip_radius < d.cylinder_radius,
        "probe.tip_radius",
        f"the probe tip ({p.tip_radius} m) must be narrower than the docking cylinder "
        f"(drogue.cylinder_radius = {d.cylinder_radius} m)",
    )
    _check(
        d.mouth_radius > d.cylinder_radius,
        "drogue.mouth_radius",
        f"must exceed drogue.cylinder_radius ({d.cylinder_radius} m), got {d.mouth_radius} m",
    )
    face = drogue_profile(s).face_radius
    _check(
        face >= d.mouth_radius,
        "drogue.face_radius",
        f"must be at least drogue.mouth_radius ({d.mouth_radius} m), got {face} m",
    )
    _check_material(d.material, "drogue.material")


def _check_contact(s: NumericalScenario) -> None:
    """The `contact` section: the laws and their coefficients, the docking tolerance."""
    d, c = s.drogue, s.contact
    _check(c.stiffness is None or c.stiffness > 0, "contact.stiffness", f"must be positive, got {c.stiffness}")
    _check(c.exponent >= 1.0, "contact.exponent", f"must be at least 1, got {c.exponent}")
    _check(c.exponent <= 10.0, "contact.exponent", f"must be at most 10, got {c.exponent}")
    _check(c.damping in DAMPING_LAWS, "contact.damping", f"unknown law {c.damping!r}; one of {', '.join(DAMPING_LAWS)}")
    _check(c.friction in FRICTION_LAWS, "contact.friction", f"unknown law {c.friction!r}; one of {', '.join(FRICTION_LAWS)}")
    _check(c.damping_ratio >= 0, "contact.damping_ratio", f"must be non-negative, got {c.damping_ratio}")
    _check(c.damping_exponent >= 0, "contact.damping_exponent", f"must be non-negative, got {c.damping_exponent}")
    _check(0 < c.restitution <= 1, "contact.restitution", f"must be in (0, 1], got {c.restitution}")
    _check(c.mu_static >= 0, "contact.mu_static", f"must be non-negative, got {c.mu_static}")
    _check(c.mu_dynamic >= 0, "contact.mu_dynamic", f"must be non-negative, got {c.mu_dynamic}")
    _check(c.stiction_velocity > 0, "contact.stiction_velocity", f"must be positive, got {c.stiction_velocity} m/s")
    _check(
        c.transition_velocity > c.stiction_velocity,
        "contact.transition_velocity",
        f"must exceed contact.stiction_velocity ({c.stiction_velocity} m/s), got {c.transition_velocity} m/s",
    )
    _check(c.docking_tolerance >= 0, "contact.docking_tolerance", f"must be non-negative, got {c.docking_tolerance} m")
    _check(
        c.docking_tolerance < d.cylinder_length,
        "contact.docking_tolerance",
        f"must be shorter than the docking cylinder (drogue.cylinder_length = {d.cylinder_length} m), got "
        f"{c.docking_tolerance} m: a tip that far from the base has not entered the cylinder, and the run would dock at once",
    )


def _check_watchdog(s: NumericalScenario) -> None:
    """The `watchdog` section: the limits of the physics watchdog (docs/architecture.md §4)."""
    w = s.watchdog
    _check(w.energy_tolerance >= 0, "watchdog.energy_tolerance", f"must be non-negative, got {w.energy_tolerance}")
    _check(w.energy_floor >= 0, "watchdog.energy_floor", f"must be non-negative, got {w.energy_floor} J")
    _check(
        0 < w.max_penetration_fraction <= 1,
        "watchdog.max_penetration_fraction",
        f"must be in (0, 1], got {w.max_penetration_fraction}",
    )


def _check_run_length(s: NumericalScenario) -> None:
    """`duration`, `escape_distance`, `log_period`, and what they cost in samples and steps."""
    _check(s.duration > 0, "duration", f"must be positive, got {s.duration} s")
    _check(s.escape_distance > 0, "escape_distance", f"must be positive, got {s.escape_distance} m")
    _check(0 < s.log_period <= s.duration, "log_period", f"must be in (0, duration], got {s.log_period} s")
    samples = s.duration / s.log_period
    _check(
        samples <= MAX_LOGGED_SAMPLES,
        "log_period",
        f"{s.log_period:g} s over a duration of {s.duration:g} s is {samples:.3g} samples; at most "
        f"{MAX_LOGGED_SAMPLES:.0e} (about {MAX_LOGGED_SAMPLES * 1300 / 1e9:.1f} GB of timeseries.csv): raise log_period or shorten duration",
    )
    steps = s.duration / s.simulator_config.max_step_size
    _check(
        steps <= MAX_STEPS,
        "duration",
        f"{s.duration:g} s at simulator_config.max_step_size {s.simulator_config.max_step_size:g} s is at least "
        f"{steps:.3g} logged integrator steps; at most {MAX_STEPS:.0e}: shorten duration or raise max_step_size",
    )


def _check_start(s: NumericalScenario) -> None:
    """The probe tip does not start inside the drogue's surface."""
    p = s.probe
    contact = detect(drogue_profile(s), initial_probe_in_drogue(s).translation(), p.tip_radius)
    _check(
        contact.penetration <= 0,
        "initial",
        f"the probe tip starts {contact.penetration * 1e3:.3f} mm inside the drogue surface",
    )


def validate(s: NumericalScenario) -> None:
    """Raise ScenarioError naming the first field that makes the scenario unrunnable.
    Each section checks itself, in this order; a schema that extends NumericalScenario
    checks its own sections in a `validate_extension(self)` method, called last."""
    _check_numbers(s, "")
    _check_initial(s)
    _check_spacecraft(s.chaser, "chaser")
    _check_spacecraft(s.target, "target")
    _check_probe(s)
    _check_drogue(s)
    _check_contact(s)
    _check_watchdog(s)
    if s.capture is not None:
        _check_capture(s)
    if s.drogue.mount is not None:
        _check_mount(s)
    _check_simulator_config(s)
    _check_run_length(s)
    _check_start(s)
    extension = getattr(s, "validate_extension", None)
    if extension is not None:
        extension()


def estimated_output_bytes(s: NumericalScenario) -> tuple[int, int]:
    """(all files, the largest file) a run of `s` may write into its folder, at most
    [bytes]: timeseries.csv (≈ 1.3 kB a sample), timeseries.npz (≤ 0.7 kB a sample),
    recording.html and the report (≈ 10 MB together)."""
    samples = int(s.duration / s.log_period) + 2
    csv = samples * 1300
    return csv + samples * 700 + 10_000_000, csv


# ---------------------------------------------------------------------------
# Loading.


def _document(filename: typing.Union[Path, str], name: typing.Optional[str] = None):
    filename = Path(filename)
    if not filename.is_file():
        raise ScenarioError("scenario file", f"no such file {filename}")
    return read_document(filename, name)


def scenario_names(filename: typing.Union[Path, str] = DEFAULT_SCENARIO_FILE) -> list[str]:
    """The names of the scenarios in `filename`, in file order."""
    return _document(filename).names


def parse_set(item: str) -> tuple[str, YamlText]:
    """One `--set PATH=VALUE` argument as (path, value); the value stays YAML text, read
    later exactly as the same text in a scenario file would be."""
    path, sep, text = item.partition("=")
    if not sep or not path.strip():
        raise ScenarioError("override", f"expected PATH=VALUE, got {item!r}")
    return path.strip(), YamlText(text)


def with_overrides(scenario: NumericalScenario, overrides: typing.Iterable[tuple[str, typing.Any]]) -> NumericalScenario:
    """A copy of `scenario` with each (dotted path `a.b[2].c`, value) set, then
    validated.  A value is YamlText (read as the file's text is) or a Python value; both
    go through the same schema checks and the typed loader.  Raises ScenarioError."""
    scenario = set_paths(scenario, overrides, type(scenario))  # One dump, every override, one load.
    validate(scenario)
    return scenario


def load_scenario(
    filename: typing.Union[Path, str] = DEFAULT_SCENARIO_FILE,
    name: str = DEFAULT_SCENARIO_NAME,
    overrides: typing.Sequence[tuple[str, typing.Any]] = (),
    schema: type = None,
) -> NumericalScenario:
    """Load scenario `name` from `filename` over the defaults of `schema` (a
    NumericalScenario, or a dataclass that extends it, such as the HIL scenario), apply
    `overrides` ((path, value) pairs, see `with_overrides`), and validate.  The file is
    parsed once, and only the entry asked for becomes YAML nodes.  Raises
    ScenarioError."""
    schema = schema or NumericalScenario
    document = _document(filename, name)
    if name not in document.names:
        shown = ", ".join(document.names[:20]) + (" …" if len(document.names) > 20 else "")
        raise ScenarioError("scenario name", f"no scenario {name!r} in {filename}; choose from {shown}")
    scenario = load_node(document.entry, schema, name)
    return with_overrides(scenario, overrides)


def dump_scenario(scenario: NumericalScenario) -> str:
    return yaml_dump_typed(copy.deepcopy(scenario))


_PLAIN_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_.-]*")
_YAML_WORDS = {"y", "n", "yes", "no", "on", "off", "true", "false", "null"}  # Plain scalars YAML reads as no string.


def scenario_key(name: str) -> str:
    """`name` as the key of a scenario file's entry (README, "Scenario files"): plain where
    YAML reads it back as that text, else a double-quoted scalar (JSON's string syntax,
    which YAML reads as the same text whatever it holds: `a: b`, `#`, a leading `!`,
    quotes)."""
    if _PLAIN_NAME.fullmatch(name) and name.lower() not in _YAML_WORDS:
        return name
    return json.dumps(name)


def scenario_file_text(name: str, scenario: NumericalScenario) -> str:
    """A scenario file of one entry, `scenario` under `name`: what every run folder's
    scenario.yaml and every sweep's base scenario hold; `load_scenario` (or the schema's
    loader) reads it back under the same name."""
    return f"{scenario_key(name)}:\n" + "".join(f"  {line}\n" for line in dump_scenario(scenario).splitlines())
