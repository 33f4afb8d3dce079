"""Scenario schema (README, "Scenario files"): Drake-style dataclasses loaded with `yaml_load_typed`.

A scenario file holds named scenarios; each one is applied on top of the defaults
below (the thesis's parameters, docs/physics.md §2), so an entry only states what it changes.
Units are SI in every field; angles in YAML are degrees where the field says so.
"""


import copy
import dataclasses
import math
import typing
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.schema import Rotation, Transform
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.systems.analysis import GetIntegrationSchemes, SimulatorConfig

from docksim_drake.contact_law import DAMPING_LAWS, FRICTION_LAWS, hertz_stiffness
from docksim_drake.geometry import DrogueProfile, detect
from docksim_drake.resources import data_path

DEFAULT_SCENARIO_FILE = data_path("diagrams", "numerical.yaml")
DEFAULT_SCENARIO_NAME = "ThesisWorstCase"


class ScenarioError(ValueError):
    """A scenario that cannot be run; the message names the offending field."""

    def __init__(self, path: str, message: str):
        super().__init__(f"{path}: {message}" if path else message)
        self.path = path


@dataclass
class Material:
    youngs_modulus: float = 68e9  # Young's modulus E [Pa].
    poisson_ratio: float = 0.33  # Poisson's ratio ν [-].


@dataclass
class Spacecraft:
    mass: float = 350.0  # [kg].
    inertia: list[float] = field(default_factory=lambda: [118.0, 96.0, 92.0])  # Principal moments (Ixx, Iyy, Izz) about the CoM [kg m²].
    half_side: float = 0.5  # Half side of the cube drawn for the body, visual only [m].


def _default_target() -> Spacecraft:
    return Spacecraft(mass=759.0, inertia=[720.0, 791.0, 990.0], half_side=0.86)


@dataclass
class Probe:
    base_offset: float = 1.747  # F2, the probe base, along the chaser's +x from its CoM [m].
    length: float = 0.230  # F2 → F3, probe base to the tip-hemisphere centre [m].
    tip_radius: float = 0.025  # R_p, radius of the hemispherical tip [m].
    material: Material = field(default_factory=lambda: Material(3.275e9, 0.41))  # Vespel SP3.


@dataclass
class Drogue:
    base_offset: float = 0.860  # F5, the drogue base, along the target's +x from its CoM [m].
    cylinder_radius: float = 0.035  # R_cyl, docking-cylinder radius [m].
    cylinder_length: float = 0.030  # L_cyl, docking-cylinder length [m].
    cone_length: float = 0.195  # L_cone, cylinder end to mouth plane [m].
    mouth_radius: float = 0.133  # R_mouth; the thesis code's atan(98/195) cone (docs/physics.md §2.1) [m].
    face_radius: typing.Optional[float] = None  # R_face, outer radius of the front face; None: the target's half side [m].
    material: Material = field(default_factory=Material)  # Aluminium.


@dataclass
class Contact:
    stiffness: typing.Optional[float] = None  # K_c; None: Hertz from the two materials and R_p [N/m^1.5].
    exponent: float = 1.5  # Hertz exponent n [-].
    damping: str = "thesis"  # thesis | hunt_crossley | lankarani_nikravesh | flores | none.
    damping_ratio: float = 0.01  # `thesis` law: β = damping_ratio · K_c [s/m].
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


def initial_state(scenario: NumericalScenario) -> InitialState:
    """World poses and spatial velocities of both bodies at t = 0."""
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
        p_DP = [drogue_profile(scenario).depth + init.axial_gap, *init.lateral_offset]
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


def initial_tip_in_drogue(scenario: NumericalScenario) -> np.ndarray:
    s = initial_state(scenario)
    X_DP = (s.X_WT @ X_TD(scenario)).inverse() @ s.X_WC @ X_CP(scenario)
    return X_DP.translation()


# ---------------------------------------------------------------------------
# Validation.


def _check(cond: bool, path: str, message: str) -> None:
    if not cond:
        raise ScenarioError(path, message)


def _check_finite(obj, path: str) -> None:
    """Every number in the scenario must be finite."""
    if isinstance(obj, bool) or obj is None or isinstance(obj, str):
        return
    if isinstance(obj, (int, float)):
        _check(math.isfinite(obj), path, f"must be a finite number, got {obj}")
    elif isinstance(obj, (list, tuple, np.ndarray)):
        for i, v in enumerate(obj):
            _check_finite(v, f"{path}[{i}]")
    elif dataclasses.is_dataclass(obj):
        for f in dataclasses.fields(obj):
            _check_finite(getattr(obj, f.name), f"{path}.{f.name}" if path else f.name)


def _check_spacecraft(s: Spacecraft, path: str) -> None:
    _check(s.mass > 0, f"{path}.mass", f"must be positive, got {s.mass} kg")
    _check(len(s.inertia) == 3, f"{path}.inertia", f"needs 3 principal moments, got {len(s.inertia)}")
    I = s.inertia
    _check(all(v > 0 for v in I), f"{path}.inertia", f"principal moments must be positive, got {I} kg m²")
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


def _check_vector(v: list, n: int, path: str) -> None:
    _check(len(v) == n, path, f"needs {n} numbers, got {len(v)}")


# Schemes Drake offers that this diagram refuses.  In pydrake 1.51 both evaluate the
# derivative at the trial end state last; after a rejected step the retry starts from
# cached kinematics of the rejected state (more derivative evaluations than detector
# calls, by the number of rejections).  On ThesisWorstCase without damping, at
# accuracy 1e-7, energy drifts 1.9e-4 (runge_kutta5) and 4.8e-5 (bogacki_shampine3)
# against 2e-6 with runge_kutta3; runge_kutta5 at 1e-8 once hung on such a retry.
UNRELIABLE_SCHEMES = ("runge_kutta5", "bogacki_shampine3")


def validate(s: NumericalScenario) -> None:
    """Raise ScenarioError naming the first field that makes the scenario unrunnable.
    A schema that extends NumericalScenario checks its own sections in a
    `validate_extension(self)` method, called last."""
    _check_finite(s, "")
    _check_spacecraft(s.chaser, "chaser")
    _check_spacecraft(s.target, "target")
    p, d, c = s.probe, s.drogue, s.contact
    _check(p.length > 0, "probe.length", f"must be positive, got {p.length} m")
    _check(p.tip_radius > 0, "probe.tip_radius", f"must be positive, got {p.tip_radius} m")
    _check_material(p.material, "probe.material")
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
    _check(c.stiffness is None or c.stiffness > 0, "contact.stiffness", f"must be positive, got {c.stiffness}")
    _check(c.exponent >= 1.0, "contact.exponent", f"must be at least 1, got {c.exponent}")
    _check(c.damping in DAMPING_LAWS, "contact.damping", f"unknown law {c.damping!r}; one of {', '.join(DAMPING_LAWS)}")
    _check(c.friction in FRICTION_LAWS, "contact.friction", f"unknown law {c.friction!r}; one of {', '.join(FRICTION_LAWS)}")
    _check(c.damping_ratio >= 0, "contact.damping_ratio", f"must be non-negative, got {c.damping_ratio}")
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
    init = s.initial
    if isinstance(init, WorldPoses):
        for body in ("chaser", "target"):
            b = getattr(init, body)
            _check_vector(b.v_B, 3, f"initial.{body}.v_B")
            _check_vector(b.w_B, 3, f"initial.{body}.w_B")
    else:
        _check_vector(init.lateral_offset, 2, "initial.lateral_offset")
        _check_vector(init.misalignment_deg, 3, "initial.misalignment_deg")
        _check_vector(init.lateral_velocity, 2, "initial.lateral_velocity")
        _check_vector(init.angular_velocity, 3, "initial.angular_velocity")
        _check_vector(init.target.v_B, 3, "initial.target.v_B")
        _check_vector(init.target.w_B, 3, "initial.target.w_B")
    sc = s.simulator_config
    schemes = GetIntegrationSchemes()
    _check(
        sc.integration_scheme in schemes,
        "simulator_config.integration_scheme",
        f"unknown scheme {sc.integration_scheme!r}; one of {', '.join(schemes)}",
    )
    _check(
        sc.integration_scheme not in UNRELIABLE_SCHEMES,
        "simulator_config.integration_scheme",
        f"{sc.integration_scheme} restarts rejected steps from stale cached kinematics in Drake 1.51 "
        "(wrong energy and momentum here); use runge_kutta3 (default), radau3, implicit_euler or runge_kutta2",
    )
    _check(sc.max_step_size > 0, "simulator_config.max_step_size", f"must be positive, got {sc.max_step_size} s")
    _check(sc.accuracy > 0, "simulator_config.accuracy", f"must be positive, got {sc.accuracy}")
    _check(s.duration > 0, "duration", f"must be positive, got {s.duration} s")
    _check(s.escape_distance > 0, "escape_distance", f"must be positive, got {s.escape_distance} m")
    _check(0 < s.log_period <= s.duration, "log_period", f"must be in (0, duration], got {s.log_period} s")
    contact = detect(drogue_profile(s), initial_tip_in_drogue(s), p.tip_radius)
    _check(
        contact.penetration <= 0,
        "initial",
        f"the probe tip starts {contact.penetration * 1e3:.3f} mm inside the drogue surface",
    )
    extension = getattr(s, "validate_extension", None)
    if extension is not None:
        extension()


# ---------------------------------------------------------------------------
# Loading.


class _TagLoader(yaml.SafeLoader):
    """Reads the scenario file's raw structure, keeping Drake's tags as `_tag` keys."""


def _construct_tagged(loader, tag_suffix, node):
    if isinstance(node, yaml.MappingNode):
        data = loader.construct_mapping(node, deep=True)
        return {"_tag": tag_suffix, **data}
    if isinstance(node, yaml.SequenceNode):
        return loader.construct_sequence(node, deep=True)
    return loader.construct_scalar(node)


_TagLoader.add_multi_constructor("!", _construct_tagged)


def _raw_entries(filename: Path) -> dict:
    try:
        raw = yaml.load(filename.read_text(), Loader=_TagLoader)
    except yaml.YAMLError as e:
        raise ScenarioError(str(filename), f"not valid YAML: {str(e).splitlines()[0]}") from None
    if not isinstance(raw, dict):
        raise ScenarioError(str(filename), "must be a mapping of scenario names to scenarios")
    return raw


def scenario_names(filename: typing.Union[Path, str] = DEFAULT_SCENARIO_FILE) -> list[str]:
    return list(_raw_entries(Path(filename)).keys())


def _schema_of(tp, value):
    """The dataclass type that describes `value` for field type `tp`, or None."""
    origin = typing.get_origin(tp)
    if origin is typing.Union:
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if isinstance(value, dict) and "_tag" in value:
            for a in args:
                if a.__name__ == value["_tag"]:
                    return a
            return None
        return args[0] if dataclasses.is_dataclass(args[0]) else None
    return tp if dataclasses.is_dataclass(tp) else None


def _unknown_key(raw, schema, path: str) -> typing.Optional[str]:
    """Path of the first key in `raw` that `schema` does not have."""
    if not isinstance(raw, dict) or schema is None:
        return None
    if schema in (Transform, Rotation):
        return None  # Drake's own structs; Drake checks them.
    hints = typing.get_type_hints(schema)
    for key, value in raw.items():
        if key == "_tag":
            continue
        sub = f"{path}.{key}" if path else str(key)
        if key not in hints:
            return sub
        found = _unknown_key(value, _schema_of(hints[key], value), sub)
        if found:
            return found
    return None


def _parse_value(text: str):
    """A `--set` value: a number (1e-5 included, which YAML 1.1 reads as a string),
    else YAML (lists, booleans, strings)."""
    try:
        return float(text) if not text.strip().lstrip("+-").isdigit() else int(text)
    except ValueError:
        pass
    try:
        return yaml.safe_load(text) if text else None
    except yaml.YAMLError as e:
        raise ScenarioError("--set", f"cannot read value {text!r}: {str(e).splitlines()[0]}") from None


def parse_set(item: str) -> tuple[str, typing.Any]:
    """One `--set PATH=VALUE` argument as (path, value), the value read as YAML."""
    path, sep, text = item.partition("=")
    if not sep or not path.strip():
        raise ScenarioError("--set", f"expected PATH=VALUE, got {item!r}")
    return path.strip(), _parse_value(text)


def _set_path(obj, path: str, value) -> None:
    """Set the dotted attribute path `a.b[2].c` of a dataclass tree."""
    parts = path.replace("]", "").replace("[", ".").split(".")
    for part in parts[:-1]:
        obj = obj[int(part)] if part.isdigit() else _getattr_checked(obj, part, path)
    last = parts[-1]
    if last.isdigit():
        index = int(last)
        if not isinstance(obj, list) or index >= len(obj):
            raise ScenarioError(path, "index out of range")
        obj[index] = value
    else:
        _getattr_checked(obj, last, path)
        try:
            setattr(obj, last, value)
        except TypeError:
            raise ScenarioError(path, f"bad value {value!r}") from None


def _getattr_checked(obj, name: str, path: str):
    if dataclasses.is_dataclass(obj) and name in {f.name for f in dataclasses.fields(obj)}:
        return getattr(obj, name)
    if isinstance(obj, (Transform, SimulatorConfig)) and hasattr(obj, name):
        return getattr(obj, name)
    raise ScenarioError(path, f"no such field {name!r}")


def with_overrides(scenario: NumericalScenario, overrides: typing.Iterable[tuple[str, typing.Any]]) -> NumericalScenario:
    """A copy of `scenario` with each (dotted path `a.b[2].c`, value) set, every value
    checked and converted by the typed loader, then validated.  Raises ScenarioError."""
    scenario = copy.deepcopy(scenario)
    for path, value in overrides:
        _set_path(scenario, path, value)
        try:  # Round trip through the typed loader: checks and converts the value's type.
            scenario = yaml_load_typed(schema=type(scenario), data=yaml_dump_typed(scenario), defaults=copy.deepcopy(scenario))
        except (RuntimeError, ValueError, TypeError) as e:
            raise ScenarioError(path, f"bad value {value!r}: {str(e).splitlines()[0]}") from None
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
    `overrides` ((path, value) pairs, see `with_overrides`), and validate.  Raises
    ScenarioError."""
    schema = schema or NumericalScenario
    filename = Path(filename)
    if not filename.is_file():
        raise ScenarioError("--scenario-file", f"no such file {filename}")
    raw = _raw_entries(filename)
    if name not in raw:
        raise ScenarioError("--scenario", f"no scenario {name!r} in {filename}; choose from {', '.join(raw)}")
    unknown = _unknown_key(raw[name] or {}, schema, name)
    if unknown:
        raise ScenarioError(unknown, "unknown field")
    try:
        scenario = yaml_load_typed(
            schema=schema, filename=str(filename), child_name=name, defaults=schema()
        )
    except (RuntimeError, ValueError, TypeError) as e:
        raise ScenarioError(name, str(e).splitlines()[0]) from None
    return with_overrides(scenario, overrides)


def dump_scenario(scenario: NumericalScenario) -> str:
    return yaml_dump_typed(copy.deepcopy(scenario))
