"""Property tests (hypothesis): random `--set` overrides and random mutations of a valid
scenario file never end in a traceback or an exit code outside the documented ones
(README, "When things go wrong"): 0 or 1 for a run, 2 with one line naming the field
for a bad input; never 3 (an unexpected error is a bug).  The same holds for random rig
fields of a HIL scenario (`docksim hil`, 0.02 s simulated; 4 for an interlock trip) and
random mutations of a sweep spec (`docksim sweep` when the mutated spec is small).

Each example runs `docksim bench --repeat 1` (load, validate, build, simulate,
summarize) with the run shortened to 0.02 s simulated by overrides applied after the
random ones, so that a valid example stays cheap."""

import dataclasses
import re
import typing

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from docksim_drake.cli.main import main
from docksim_drake.model.scenario import DEFAULT_SCENARIO_FILE, NumericalScenario, scenario_names

# Applied last: every example simulates at most 0.02 s with converged settings.
SHORT = [
    "duration=0.02",
    "simulator_config.max_step_size=0.01",
    "simulator_config.accuracy=1e-6",
    "simulator_config.use_error_control=true",
]
DOCUMENTED_EXIT_CODES = {0, 1, 2}


def field_paths(tp=NumericalScenario, prefix="") -> list[str]:
    """Every dotted field path of the schema (lists with an index, transforms' parts)."""
    out = []
    hints = typing.get_type_hints(tp)
    for f in dataclasses.fields(tp):
        path = f"{prefix}{f.name}"
        out.append(path)
        sub = hints[f.name]
        args = [a for a in typing.get_args(sub) if a is not type(None)]
        for candidate in [sub, *args]:
            if dataclasses.is_dataclass(candidate):
                out += field_paths(candidate, path + ".")
        if typing.get_origin(sub) is list:
            out += [f"{path}[{i}]" for i in range(3)]
        if f.name == "X_W":
            out += [f"{path}.translation", f"{path}.translation[0]", f"{path}.rotation", f"{path}.rotation.deg", f"{path}.base_frame"]
        if f.name == "simulator_config":
            out += [f"{path}.{k}" for k in ("integration_scheme", "max_step_size", "accuracy", "use_error_control", "start_time", "target_realtime_rate")]
    return out


PATHS = sorted(set(field_paths()))

numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(min_value=-10**30, max_value=10**30).map(str),
    st.sampled_from(["1e-5", "1e300", "-1e-320", "0x10", "1_000", ".inf", "-.inf", ".nan", "0", "-0.0", "1:30", "350", "0.1", "3e-4"]),
)
words = st.sampled_from(["true", "false", "yes", "no", "on", "off", "maybe", "null", "~", "", "none", "thesis", "hunt_crossley",
                         "adams_step", "runge_kutta2", "runge_kutta5", "radau3", "cenic", "explicit_euler", "'300'", '"x"'])
junk = st.text(alphabet="abc:{}[]!&*#|>-,'\"\n \t.0123456789", max_size=12)
tags = st.sampled_from([
    "!Rpy {deg: [0, 0, 7.5]}", "!Rpy {deg: [.nan, 0, 0]}", "!AngleAxis {angle_deg: 30, axis: [0, 0, 1]}",
    "!AngleAxis {angle_deg: 30, axis: [0, 0, 0]}", "!Uniform {}", "!UniformVector {min: [0, 0, 0], max: [1, 1, 1]}",
    "!Approach {axial_gap: 0.03}", "!WorldPoses {}", "!!python/object:os.system {}", "!Foo 3", "*alias", "&a [1, 2]",
])
scalars = st.one_of(numbers, words, junk)
lists = st.lists(st.one_of(numbers, words), max_size=4).map(lambda xs: "[" + ", ".join(xs) + "]")
keys = st.sampled_from(["mass", "inertia", "half_side", "damping", "x", "deg", "axial_gap", "chaser", "mass"])
maps = st.lists(st.tuples(keys, st.one_of(numbers, words, lists)), max_size=3).map(
    lambda kv: "{" + ", ".join(f"{k}: {v if v else 'null'}" for k, v in kv) + "}"
)
values = st.one_of(scalars, lists, maps, tags)
paths = st.one_of(st.sampled_from(PATHS), st.text(alphabet="abcxyz_.[]0123456789", min_size=1, max_size=16))
overrides = st.lists(st.tuples(paths, values).map(lambda pv: f"{pv[0]}={pv[1]}"), min_size=1, max_size=4)


def check_outcome(code: int, err: str, outcomes: typing.Optional[dict] = None) -> None:
    """The documented outcome of one example; `outcomes` (exit code → examples) counts
    them, so that a property can show it reached what it claims."""
    if outcomes is not None:
        outcomes[code] = outcomes.get(code, 0) + 1
    assert "Traceback" not in err, err
    assert "internal error" not in err, err
    assert code in DOCUMENTED_EXIT_CODES, (code, err)
    if code == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("docksim: error: "), err


_SETTINGS = settings(
    max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow]
)


def test_random_set_overrides_never_crash(tmp_path, capsys):
    """The property, and its refusals reached (its own examples: no other test's)."""
    outcomes: dict = {}

    @_SETTINGS
    @given(sets=overrides, name=st.sampled_from(scenario_names()))
    def never_crashes(sets, name):
        code = main(["bench", "--repeat", "1", "--out", str(tmp_path / "bench.json"), "--scenario", name, "--set", *sets, *SHORT])
        check_outcome(code, capsys.readouterr().err, outcomes)

    never_crashes()
    assert outcomes.get(2, 0) > 0, outcomes


TEXT = DEFAULT_SCENARIO_FILE.read_text()
LINES = TEXT.splitlines()
NUMBER = re.compile(r"-?\d+(\.\d+)?(e-?\d+)?")


@st.composite
def mutated_file(draw) -> str:
    lines = list(LINES)
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["number", "delete", "duplicate", "insert", "swap", "indent", "tag", "value"]))
        i = draw(st.integers(0, len(lines) - 1))
        if kind == "number":
            matches = list(NUMBER.finditer(lines[i]))
            if matches:
                m = draw(st.sampled_from(matches))
                lines[i] = lines[i][: m.start()] + draw(values).replace("\n", " ") + lines[i][m.end() :]
        elif kind == "delete":
            del lines[i]
        elif kind == "duplicate":
            lines.insert(i, lines[i])
        elif kind == "insert":
            j = draw(st.integers(0, len(lines[i])))
            lines[i] = lines[i][:j] + draw(junk) + lines[i][j:]
        elif kind == "swap":
            k = draw(st.integers(0, len(lines) - 1))
            lines[i], lines[k] = lines[k], lines[i]
        elif kind == "indent":
            lines[i] = " " * draw(st.integers(0, 6)) + lines[i].lstrip()
        elif kind == "tag":
            lines[i] = re.sub(r"!\w+", draw(st.sampled_from(["!Approach", "!WorldPoses", "!Rpy", "!AngleAxis", "!Uniform", "!Identity", "!Foo"])), lines[i])
        else:
            if ":" in lines[i]:
                head = lines[i].split(":", 1)[0]
                lines[i] = f"{head}: {draw(values)}"
        if not lines:
            lines = [""]
    return "\n".join(lines) + "\n"


def test_random_mutations_of_a_valid_file_never_crash(tmp_path, capsys):
    """The property, and both outcomes reached by its own examples: real runs (exit 0
    or 1) and refusals (exit 2), whatever ran before it."""
    outcomes: dict = {}

    @_SETTINGS
    @given(text=mutated_file(), name=st.sampled_from(["Defaults", "ThesisWorstCase", "HeadOn", "OffNominal"]))
    def never_crashes(text, name):
        f = tmp_path / "mutated.yaml"
        f.write_text(text)
        code = main(["bench", "--repeat", "1", "--out", str(tmp_path / "bench.json"), "--scenario-file", str(f), "--scenario", name,
                     "--set", *SHORT])  # fmt: skip
        check_outcome(code, capsys.readouterr().err, outcomes)

    never_crashes()
    assert outcomes.get(2, 0) > 0 and outcomes.get(0, 0) + outcomes.get(1, 0) > 0, outcomes


def test_the_unmutated_file_runs(tmp_path, capsys):
    """The property's baseline: the valid file with the short overrides runs (exit 0)."""
    out = tmp_path / "bench.json"
    assert main(["bench", "--repeat", "1", "--out", str(out), "--scenario", "ThesisWorstCase", "--set", *SHORT]) == 0
    assert out.is_file()
    capsys.readouterr()


def _value_at(obj, parts):
    for part in parts:
        if isinstance(part, int):
            obj = obj[part]
        elif part == "deg":
            obj = obj.value.deg
        else:
            obj = getattr(obj, part)
    return obj


@pytest.mark.parametrize("path", PATHS)
def test_every_field_path_is_settable_to_its_own_value(path):
    """Each path the property draws from is a real field: setting it to the value it
    has changes nothing."""
    from pydrake.common.schema import Rotation
    from pydrake.common.yaml import yaml_dump_typed

    from docksim_drake.model.scenario import load_scenario, with_overrides
    from docksim_drake.core.typed_yaml import split_path

    parts = split_path(path)
    for name in ("ThesisWorstCase", "Defaults", "FlexibleThesis", "ShaftStrike", "HeadOnCapture", "CompliantMountThesis"):  # Every optional section.
        base = load_scenario(name=name)
        try:
            value = _value_at(base, parts)
        except (AttributeError, IndexError):
            continue
        if isinstance(value, Rotation) or value is None:
            continue  # A variant or an unset optional: the table test covers them.
        same = with_overrides(base, [(path, value)])
        assert yaml_dump_typed(same) == yaml_dump_typed(base)
        return
    two_vectors = ("initial.lateral_offset[2]", "initial.lateral_velocity[2]")  # (y, z) only.
    assert path.endswith(("rotation", "rotation.deg", "base_frame", "face_radius", "stiffness")) or path in two_vectors, path


# ---------------------------------------------------------------------------
# The HIL rig's fields (docksim hil) and sweep specs (docksim sweep): the same property.

from docksim_drake.model.hil_scenario import HilScenario, load_hil_scenario  # noqa: E402


def load_scenario_for_leaves():
    return load_hil_scenario(name="DefaultThesis").rig

HIL_SHORT = ["duration=0.02", *SHORT[1:]]
HIL_EXIT_CODES = DOCUMENTED_EXIT_CODES | {4}  # 4: an interlock stopped the HIL run.
LAB_PARTS = [f"rig.lab.{name}{part}" for name in ("X_LH", "X_LS", "X_SD", "X_PlP")
             for part in ("", ".translation", ".translation[0]", ".rotation", ".rotation.deg", ".base_frame")]
HIL_PATHS = sorted({p for p in field_paths(HilScenario) if p.startswith("rig")} | set(LAB_PARTS))
plausible = st.sampled_from(["0", "1", "2", "5", "10", "0.5", "0.001", "true", "false", "7000", "20000", "1e-4", "[0, 0, 1.2]",
                             "!Rpy {deg: [0, 90, 0]}", "passivity", "prediction"])
hil_values = st.one_of(plausible, plausible, values, st.sampled_from(["!LatencySpike {samples: 5}", "[!NanSample {time_s: 0.01}]", "[{start_s: 0.01}]",
                                                  "!BiasStep {bias: [0, 0, 0, 5, 0, 0]}", "1e9", "100", "20000", "null"]))


def _rig_leaves(obj, prefix="rig"):
    """(path, value) of every number and flag of a rig (its defaults)."""
    out = []
    for f in dataclasses.fields(obj):
        v, path = getattr(obj, f.name), f"{prefix}.{f.name}"
        if dataclasses.is_dataclass(v):
            out += _rig_leaves(v, path)
        elif isinstance(v, (bool, int, float)):
            out.append((path, v))
    return out


RIG_LEAVES = _rig_leaves(load_scenario_for_leaves())
# A rig field near its own value (scaled, flipped): mostly accepted, so that the property reaches HIL runs.
near = st.tuples(st.sampled_from(RIG_LEAVES), st.sampled_from([0.0, 0.5, 0.9, 1.1, 2.0, 10.0, -1.0])).map(
    lambda lf: f"{lf[0][0]}={str(not lf[0][1]).lower() if isinstance(lf[0][1], bool) else (type(lf[0][1])(lf[0][1] * lf[1]) if isinstance(lf[0][1], float) else int(lf[0][1] * lf[1]))}"
)
anything = st.tuples(st.one_of(st.sampled_from(HIL_PATHS), st.sampled_from(HIL_PATHS), paths), hil_values).map(lambda pv: f"{pv[0]}={pv[1]}")
hil_overrides = st.lists(st.one_of(near, near, anything), min_size=1, max_size=2)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(sets=hil_overrides, name=st.sampled_from(["IdealThesis", "DefaultThesis", "DefaultHeadOn"]))
def test_random_rig_overrides_never_crash(tmp_path_factory, capsys, sets, name):
    out = tmp_path_factory.mktemp("hil") / "run"
    code = main(["hil", "--scenario", name, "--out", str(out), "--no-progress", "--no-report", "--no-recording",
                 "--set", *sets, *HIL_SHORT])  # fmt: skip
    err = capsys.readouterr().err
    assert "Traceback" not in err and "internal error" not in err, err
    assert code in HIL_EXIT_CODES, (code, err)
    if code == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("docksim: error: "), err
        assert not out.exists()


SPEC_BASE = f"""\
base: {{file: {DEFAULT_SCENARIO_FILE}, name: Defaults}}
set:
  duration: 0.02
grid:
  initial.closing_speed: [0.05, 0.1]
samples: 2
seed: 7
distributions:
  contact.mu_static: !LogUniform {{ min: 0.10, max: 0.25 }}
  initial.lateral_offset[0]: !Normal {{ mean: -0.075, std: 0.02, min: -0.105, max: -0.02 }}
report:
  envelope_axes: [[initial.closing_speed, contact.mu_static]]
"""
SPEC_LINES = SPEC_BASE.splitlines()
SPEC_VALUES = st.one_of(values, st.sampled_from(["1000000000", "[0.05, 0.05]", "!Uniform {min: 1, max: 0}", "!Cauchy {}", "-1",
                                                  "[initial.closing_speed, initial.closing_speed]", "1000000"]))


@st.composite
def mutated_spec(draw) -> str:
    lines = list(SPEC_LINES)
    for _ in range(draw(st.integers(1, 2))):
        kind = draw(st.sampled_from(["value", "value", "number", "delete", "duplicate", "insert", "indent", "path"]))
        i = draw(st.integers(1, len(lines) - 1))  # The base line stays (a file of this machine).
        if kind == "value" and ":" in lines[i]:
            head = lines[i].split(":", 1)[0]
            lines[i] = f"{head}: {draw(SPEC_VALUES)}"
        elif kind == "number":
            matches = list(NUMBER.finditer(lines[i]))
            if matches:
                m = draw(st.sampled_from(matches))
                lines[i] = lines[i][: m.start()] + draw(st.sampled_from(["0.07", "0.2", "3", "0", "-0.05", "1e-3", "12"])) + lines[i][m.end() :]
        elif kind == "delete":
            del lines[i]
        elif kind == "duplicate":
            lines.insert(i, lines[i])
        elif kind == "insert":
            j = draw(st.integers(0, len(lines[i])))
            lines[i] = lines[i][:j] + draw(junk) + lines[i][j:]
        elif kind == "indent":
            lines[i] = " " * draw(st.integers(0, 4)) + lines[i].lstrip()
        elif ":" in lines[i]:
            lines[i] = "  " + draw(st.sampled_from(PATHS)) + ":" + lines[i].split(":", 1)[1]
    return "\n".join(lines) + "\n"


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(text=mutated_spec())
def test_random_mutations_of_a_sweep_spec_never_crash(tmp_path_factory, capsys, text):
    """Every mutated spec either loads (and then, if it is small and short, runs with exit
    0 or 1) or is refused with one line naming the field; the library raises user errors
    only."""
    from docksim_drake.core.errors import UserError
    from docksim_drake.sweep.campaign import load_sweep_spec

    work = tmp_path_factory.mktemp("sweep")
    f = work / "spec.yaml"
    f.write_text(text)
    try:
        spec, base, _ = load_sweep_spec(f)
    except UserError:
        spec = None
    small = spec is not None and spec.case_count <= 6 and spec.refine <= 1 and base.duration <= 0.1
    if spec is None or small:
        code = main(["sweep", str(f), "--out", str(work / "out"), "--workers", "1", "--no-progress"])
        err = capsys.readouterr().err
        check_outcome(code, err)
        if spec is None:
            assert code == 2 and not (work / "out").exists(), err


def test_the_unmutated_spec_runs(tmp_path, capsys):
    f = tmp_path / "spec.yaml"
    f.write_text(SPEC_BASE)
    assert main(["sweep", str(f), "--out", str(tmp_path / "out"), "--workers", "1", "--no-progress"]) == 0, capsys.readouterr().err
    assert (tmp_path / "out" / "sweep.sqlite").is_file()
