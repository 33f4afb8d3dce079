"""Sweep specifications (docs/sweeps.md): what a `docksim sweep` runs.

A spec names a base scenario (file and name) of a model, fixed overrides (`set`), and
the scenario paths to vary: a `grid` of values (the cases are their Cartesian product,
optionally refined near the capture boundary with `refine: N`) and/or `distributions`
(`!Uniform`, `!Normal` with optional bounds, `!LogUniform`) drawn `samples` times from
`seed`.  A spec is checked like a scenario: a bad one raises `SweepSpecError` naming
the field (`grid.initial.lateral_offset[5]: ...`).

The case generation here is pure: grid points on a dyadic lattice (so that a point
shared by two refined cells is one case), cell splitting, Monte Carlo draws from
`numpy.random.default_rng([seed, sample])` (a sample's values do not depend on the
sample count), and content-derived case ids (stable under rerun).
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import typing
from dataclasses import dataclass, field
from pathlib import Path
from statistics import NormalDist

import numpy as np
import yaml

from docksim_drake.model.scenario import ScenarioError
from docksim_drake.sweep.distributions import DISTRIBUTIONS, Distribution, LogUniform, Normal
from docksim_drake.sweep.store import RESERVED_COLUMNS


class SweepSpecError(ScenarioError):
    """A sweep spec that cannot be run; the message names the offending field."""


# ---------------------------------------------------------------------------
# The spec.


@dataclass
class SweepSpec:
    name: str  # The spec file's stem.
    file: typing.Optional[Path]  # Where it was read from.
    model: str  # Registered model name (docksim_drake.sweep.models).
    base_file: Path  # Base scenario file, absolute.
    base_name: str  # Scenario name in it.
    set: list = field(default_factory=list)  # Fixed (path, value) overrides, applied first.
    grid: list = field(default_factory=list)  # (path, [values]) axes.
    refine: int = 0  # Rounds of boundary refinement.
    distributions: list = field(default_factory=list)  # (path, Distribution).
    samples: int = 1  # Monte Carlo draws (per grid point); 1 without distributions.
    seed: typing.Optional[int] = None
    envelope_axes: list = field(default_factory=list)  # [(path, path), ...] for the report's envelope plots.
    description: str = ""
    text: str = ""  # The spec file as written.

    @property
    def case_count(self) -> int:
        """The cases before refinement: grid points × samples (at most MAX_CASES)."""
        return math.prod(len(values) for _, values in self.grid) * self.samples

    @property
    def paths(self) -> list[str]:
        """The swept paths, in the spec's order (grid axes first)."""
        return [p for p, _ in self.grid] + [p for p, _ in self.distributions]

    def canonical(self) -> dict:
        """What defines the cases (not the report options): the spec's identity."""
        return {
            "model": self.model,
            "base_name": self.base_name,
            "set": [[p, v] for p, v in self.set],
            "grid": [[p, list(v)] for p, v in self.grid],
            "refine": self.refine,
            "distributions": [[p, type(d).__name__, dataclasses.asdict(d)] for p, d in self.distributions],
            "samples": self.samples,
            "seed": self.seed,
        }


_TOP_KEYS = ("description", "model", "base", "set", "grid", "refine", "distributions", "samples", "seed", "report")


class _SpecLoader(yaml.SafeLoader):
    """PyYAML with the spec's distribution tags (`!Uniform {min, max}` ...)."""


def _construct_distribution(loader, tag_suffix, node):
    if not isinstance(node, yaml.MappingNode):
        raise SweepSpecError("distributions", f"!{tag_suffix} needs a mapping, e.g. !Uniform {{min: 0, max: 1}}")
    return {"_tag": tag_suffix, **loader.construct_mapping(node, deep=True)}


_SpecLoader.add_multi_constructor("!", _construct_distribution)


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _number(v, path: str, positive: bool = False) -> float:
    if not _is_number(v) or not math.isfinite(v):
        raise SweepSpecError(path, f"must be a finite number, got {v!r}")
    if positive and not v > 0:
        raise SweepSpecError(path, f"must be positive, got {v!r}")
    return float(v)


def _distribution(raw, path: str) -> Distribution:
    if not isinstance(raw, dict) or "_tag" not in raw:
        raise SweepSpecError(path, f"needs a distribution ({', '.join('!' + k for k in DISTRIBUTIONS)}), got {raw!r}")
    tag = raw["_tag"]
    if tag not in DISTRIBUTIONS:
        raise SweepSpecError(path, f"unknown distribution !{tag}; one of {', '.join('!' + k for k in DISTRIBUTIONS)}")
    cls = DISTRIBUTIONS[tag]
    names = [f.name for f in dataclasses.fields(cls)]
    for key in raw:
        if key != "_tag" and key not in names:
            raise SweepSpecError(f"{path}.{key}", f"unknown field of !{tag} (fields: {', '.join(names)})")
    required = [f.name for f in dataclasses.fields(cls) if f.default is dataclasses.MISSING]
    for key in required:
        if key not in raw:
            raise SweepSpecError(f"{path}.{key}", f"required by !{tag}")
    values = {k: (None if raw.get(k) is None else _number(raw[k], f"{path}.{k}")) for k in names if k in raw}
    d = cls(**values)
    if isinstance(d, Normal):
        if not d.std > 0:
            raise SweepSpecError(f"{path}.std", f"must be positive, got {d.std}")
        if d.min is not None and d.max is not None and not d.min < d.max:
            raise SweepSpecError(f"{path}.max", f"must exceed min ({d.min}), got {d.max}")
        lo = NormalDist(d.mean, d.std).cdf(d.min) if d.min is not None else 0.0
        hi = NormalDist(d.mean, d.std).cdf(d.max) if d.max is not None else 1.0
        if hi - lo < 1e-9:
            raise SweepSpecError(path, f"the bounds [{d.min}, {d.max}] hold no probability of N({d.mean}, {d.std}²)")
    else:
        if isinstance(d, LogUniform) and not d.min > 0:
            raise SweepSpecError(f"{path}.min", f"must be positive for !LogUniform, got {d.min}")
        if not d.min < d.max:
            raise SweepSpecError(f"{path}.max", f"must exceed min ({d.min}), got {d.max}")
    return d


def _path_parts(path: str) -> list[str]:
    return path.replace("]", "").replace("[", ".").split(".")


def field_kind(scenario, path: str) -> type:
    """The scalar type (float, int, bool or str) of the scenario field at dotted path
    `a.b[2].c`, from the dataclasses' type hints (the current value's type where a field
    has none, as in Drake's SimulatorConfig).  Raises KeyError naming the problem."""
    obj, hint = scenario, type(scenario)
    for part in _path_parts(path):
        if part.isdigit():
            if not isinstance(obj, list):
                raise KeyError(f"{part!r} indexes a field that is not a list")
            if int(part) >= len(obj):
                raise KeyError(f"index {part} out of range (the list has {len(obj)} elements)")
            args = typing.get_args(hint)
            obj, hint = obj[int(part)], (args[0] if args else type(obj[int(part)]))
            continue
        hints = typing.get_type_hints(type(obj)) if dataclasses.is_dataclass(obj) else {}
        if dataclasses.is_dataclass(obj) and part in hints:
            obj, hint = getattr(obj, part), hints[part]
        elif not dataclasses.is_dataclass(obj) and not isinstance(obj, (list, str, int, float, bool)) and hasattr(obj, part) and not part.startswith("_"):
            obj = getattr(obj, part)
            hint = type(obj)
        else:
            raise KeyError(f"no such field {part!r}")
    if typing.get_origin(hint) is typing.Union:
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        hint = args[0] if len(args) == 1 else type(obj)
    if hint not in (float, int, bool, str):
        raise KeyError(f"is not a number, flag or name (a {getattr(hint, '__name__', hint)}); sweep one element of it")
    return hint


def _convert(value, kind: type, path: str):
    """A swept value in the field's own type (5 → 5.0 for a float field), so that case
    ids do not depend on how the YAML spelled it."""
    if kind is float:
        if isinstance(value, str):  # YAML 1.1 reads 5.0e8 (no sign in the exponent) as text.
            try:
                value = float(value)
            except ValueError:
                pass
        return _number(value, path)
    if kind is int:
        if not (isinstance(value, int) and not isinstance(value, bool)):
            raise SweepSpecError(path, f"is an integer field, got {value!r}")
        return value
    if kind is bool:
        if not isinstance(value, bool):
            raise SweepSpecError(path, f"is a true/false field, got {value!r}")
        return value
    if not isinstance(value, str):
        raise SweepSpecError(path, f"is a name field, got {value!r}")
    return value


def _mapping(raw, path: str) -> dict:
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise SweepSpecError(path, f"must be a mapping of scenario paths, got {type(raw).__name__}")
    seen = {}
    for key in raw:
        if not isinstance(key, str) or not key.strip():
            raise SweepSpecError(path, f"keys must be scenario paths such as initial.closing_speed, got {key!r}")
        same = ".".join(_path_parts(key.strip()))  # a[0] and a.0 are one path.
        if same in seen:
            raise SweepSpecError(f"{path}.{key}", f"is the path {seen[same]!r} again: the last one would silently win")
        seen[same] = key
    return raw


def _int(raw, path: str, minimum: int) -> int:
    if not (isinstance(raw, int) and not isinstance(raw, bool)) or raw < minimum:
        raise SweepSpecError(path, f"must be an integer ≥ {minimum}, got {raw!r}")
    return raw


MAX_CASES = 100_000  # Cases a spec may expand to before refinement (grid points × samples).
MAX_REFINE = 10  # Rounds of boundary refinement.
MAX_SPEC_BYTES = 1_000_000  # Largest sweep spec read [bytes] (the shipped ones are ≈ 2 kB).


def read_spec_text(path: Path) -> str:
    """A spec file's text, through the checks every YAML input takes
    (typed_yaml.read_text, typed_yaml.check_structure): at most MAX_SPEC_BYTES, UTF-8,
    no NUL, one document, no duplicate key at any depth, at most 64 levels.  Raises
    SweepSpecError naming the file or the key."""
    from docksim_drake.core.typed_yaml import check_structure, read_text

    path = Path(path)
    if not path.is_file():
        raise SweepSpecError("SPEC", f"no such file {path}")
    try:
        text = read_text(path, MAX_SPEC_BYTES, "a sweep spec")
        check_structure(text, str(path), "fields")
    except SweepSpecError:
        raise
    except ScenarioError as e:
        raise SweepSpecError(e.path, str(e)[len(e.path) + 2:] if e.path else str(e)) from None
    return text


def parse_spec(text: str, *, file: typing.Optional[Path] = None, model: typing.Optional[str] = None) -> SweepSpec:
    """The spec's structure, before any scenario is loaded (`check_paths` then checks
    the paths against the base scenario).  `model` overrides the spec's `model`.  Relative base files are resolved against
    the spec file's folder."""
    from docksim_drake.sweep.models import get_model, model_names

    try:
        raw = yaml.load(text, Loader=_SpecLoader)
    except SweepSpecError:
        raise
    except yaml.YAMLError as e:
        raise SweepSpecError("SPEC", f"not valid YAML: {str(e).splitlines()[0]}") from None
    if not isinstance(raw, dict):
        raise SweepSpecError("SPEC", "must be a mapping (base, grid or distributions, ...)")
    for key in raw:
        if key not in _TOP_KEYS:
            raise SweepSpecError(str(key), f"unknown field; a spec has {', '.join(_TOP_KEYS)}")
    model = model or raw.get("model", "numerical")
    if not isinstance(model, str) or model not in model_names():
        raise SweepSpecError("model", f"unknown model {model!r}; registered: {', '.join(model_names())}")
    entry = get_model(model)
    base = raw.get("base")
    if not isinstance(base, dict):
        raise SweepSpecError("base", "required: {file: SCENARIO_FILE, name: SCENARIO_NAME}")
    for key in base:
        if key not in ("file", "name"):
            raise SweepSpecError(f"base.{key}", "unknown field; base has file and name")
    if not isinstance(base.get("name"), str):
        raise SweepSpecError("base.name", "required: the scenario's name in base.file")
    if "file" in base:
        if not isinstance(base["file"], str):
            raise SweepSpecError("base.file", f"must be a file name, got {base['file']!r}")
        base_file = Path(base["file"])
        if not base_file.is_absolute():
            base_file = (Path(file).resolve().parent if file else Path.cwd()) / base_file
    else:
        base_file = entry.default_scenario_file()
    base_file = base_file.resolve()
    if not base_file.is_file():
        raise SweepSpecError("base.file", f"no such file {base_file}")

    grid_raw = _mapping(raw.get("grid"), "grid")
    dist_raw = _mapping(raw.get("distributions"), "distributions")
    if not grid_raw and not dist_raw:
        raise SweepSpecError("grid", "a spec varies something: give grid and/or distributions")
    for path in grid_raw:
        if path in dist_raw:
            raise SweepSpecError(f"distributions.{path}", "is also a grid axis")
    set_raw = _mapping(raw.get("set"), "set")
    for path in set_raw:
        if path in grid_raw or path in dist_raw:
            raise SweepSpecError(f"set.{path}", "is also swept")
    grid = []
    for path, values in grid_raw.items():
        if not isinstance(values, list) or not values:
            raise SweepSpecError(f"grid.{path}", f"needs a non-empty list of values, got {values!r}")
        if len(set(map(repr, values))) != len(values):
            raise SweepSpecError(f"grid.{path}", "repeats a value")
        grid.append((path, values))
    distributions = [(path, _distribution(d, f"distributions.{path}")) for path, d in dist_raw.items()]
    refine = _int(raw.get("refine", 0), "refine", 0)
    if refine and distributions:
        raise SweepSpecError("refine", "refines grids only; this spec also has distributions")
    if refine:
        for path, values in grid:
            if len(values) < 2:
                raise SweepSpecError(f"grid.{path}", "refine needs at least two values on every axis")
    if distributions:
        if "samples" not in raw:
            raise SweepSpecError("samples", "required with distributions")
        if "seed" not in raw:
            raise SweepSpecError("seed", "required with distributions (the draws are reproducible)")
        samples = _int(raw["samples"], "samples", 1)
        seed = _int(raw["seed"], "seed", 0)
    else:
        for key in ("samples", "seed"):
            if key in raw:
                raise SweepSpecError(key, "only with distributions")
        samples, seed = 1, None
    if refine > MAX_REFINE:
        raise SweepSpecError(
            "refine",
            f"must be at most {MAX_REFINE} rounds, got {refine}: each round halves the grid spacing near the capture "
            f"boundary, and {MAX_REFINE} rounds already resolve it to 1/{2 ** MAX_REFINE} of the spacing",
        )
    count = math.prod(len(values) for _, values in grid) * samples
    if count > MAX_CASES:
        where = "grid" if count // samples > MAX_CASES or not distributions else "samples"
        raise SweepSpecError(
            where,
            f"the spec expands to {count:.4g} cases ({' × '.join(str(len(v)) for _, v in grid) or '1'} grid points × "
            f"{samples} samples); at most {MAX_CASES:.0e}: fewer values or samples",
        )
    description = raw.get("description", "")
    if not isinstance(description, str):
        raise SweepSpecError("description", "must be text")
    spec = SweepSpec(
        name=Path(file).stem if file else "sweep",
        file=Path(file).resolve() if file else None,
        model=model,
        base_file=base_file,
        base_name=base["name"],
        set=list(set_raw.items()),
        grid=grid,
        refine=refine,
        distributions=distributions,
        samples=samples,
        seed=seed,
        description=description.strip(),
        text=text,
    )
    report = raw.get("report") or {}
    if not isinstance(report, dict):
        raise SweepSpecError("report", "must be a mapping (envelope_axes)")
    for key in report:
        if key != "envelope_axes":
            raise SweepSpecError(f"report.{key}", "unknown field; report has envelope_axes")
    axes = report.get("envelope_axes")
    if axes is None:  # Every pair of the first three swept paths; one path: against the peak force.
        first = spec.paths[:3]
        axes = [list(pair) for pair in itertools.combinations(first, 2)] or [[first[0], None]]
    elif not isinstance(axes, list):
        raise SweepSpecError("report.envelope_axes", "must be a list of [x path, y path] pairs")
    else:
        for i, pair in enumerate(axes):
            if not (isinstance(pair, list) and len(pair) == 2 and all(p in spec.paths for p in pair) and pair[0] != pair[1]):
                raise SweepSpecError(f"report.envelope_axes[{i}]", f"must be two different swept paths, got {pair!r}")
    spec.envelope_axes = [tuple(p) for p in axes]
    return spec


def check_paths(spec: SweepSpec, base_scenario) -> None:
    """Checks every swept path against the loaded base scenario and converts the grid
    values to the fields' types (in place).  Raises SweepSpecError."""
    for section, items in (("grid", spec.grid), ("distributions", spec.distributions)):
        for i, (path, values) in enumerate(items):
            where = f"{section}.{path}"
            if path in RESERVED_COLUMNS:
                raise SweepSpecError(where, "clashes with a result column of the cases table")
            try:
                kind = field_kind(base_scenario, path)
            except KeyError as e:
                raise SweepSpecError(where, str(e.args[0])) from None
            if section == "distributions":
                if kind is not float:
                    raise SweepSpecError(where, f"distributions draw real numbers; this field is {kind.__name__}")
                continue
            converted = [_convert(v, kind, f"{where}[{k}]") for k, v in enumerate(values)]
            if kind in (float, int) and any(b <= a for a, b in zip(converted, converted[1:])):
                raise SweepSpecError(where, "values must increase strictly")
            if spec.refine and kind is not float:
                raise SweepSpecError(where, f"refine bisects real-valued axes; this field is {kind.__name__}")
            items[i] = (path, converted)


def spec_from_record(record: dict) -> SweepSpec:
    """A SweepSpec back from the record a sweep database keeps (sweep.spec_record)."""
    return SweepSpec(
        name=record["name"],
        file=None,
        model=record["model"],
        base_file=Path(record.get("base_file", "")),
        base_name=record["base_name"],
        set=[tuple(x) for x in record["set"]],
        grid=[(p, list(v)) for p, v in record["grid"]],
        refine=record["refine"],
        distributions=[(p, DISTRIBUTIONS[kind](**values)) for p, kind, values in record["distributions"]],
        samples=record["samples"],
        seed=record["seed"],
        envelope_axes=[tuple(a) for a in record.get("envelope_axes", [])],
        description=record.get("description", ""),
    )


# ---------------------------------------------------------------------------
# Cases.


@dataclass(frozen=True)
class Case:
    case_id: str
    params: tuple  # ((path, value), ...) in the spec's order.
    round: int = 0  # Refinement round (0: the grid itself, or Monte Carlo).
    sample: typing.Optional[int] = None  # Monte Carlo draw index.
    lattice: typing.Optional[tuple] = None  # (level, (index per grid axis)) of a grid point.


def case_id(params) -> str:
    """A case's id: a hash of its swept values (the same values, the same id)."""
    text = json.dumps(sorted([str(p), v] for p, v in params), separators=(",", ":"))
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def lattice_value(values: typing.Sequence[float], level: int, index: int) -> float:
    """The value of lattice index `index` at refinement `level` on a grid axis: the
    grid's own values at multiples of 2^level, bisections between them."""
    scale = 1 << level
    j, frac = divmod(index, scale)
    if frac == 0:
        return values[j]
    return values[j] + (values[j + 1] - values[j]) * (frac / scale)


def normalize_point(level: int, index: tuple) -> tuple:
    """The coarsest (level, index) naming the same lattice point."""
    while level > 0 and all(i % 2 == 0 for i in index):
        level, index = level - 1, tuple(i // 2 for i in index)
    return level, tuple(index)


def cell_corners(level: int, corner: tuple) -> list[tuple]:
    """The 2^N corner points (normalized) of the level-`level` cell with lower corner `corner`."""
    return [normalize_point(level, tuple(c + o for c, o in zip(corner, offset))) for offset in itertools.product((0, 1), repeat=len(corner))]


def split_cell(level: int, corner: tuple) -> list[tuple]:
    """The 2^N children (at level + 1, lower corners) of a cell."""
    return [tuple(2 * c + o for c, o in zip(corner, offset)) for offset in itertools.product((0, 1), repeat=len(corner))]


def base_cells(shape: typing.Sequence[int]) -> list[tuple]:
    """Lower corners of the level-0 cells of a grid of `shape` values per axis."""
    return list(itertools.product(*(range(n - 1) for n in shape)))


def disagree(flags: typing.Sequence[typing.Optional[bool]]) -> bool:
    """Whether a cell's corners disagree on docked (unknown corners, failed cases,
    count as neither)."""
    known = {bool(f) for f in flags if f is not None}
    return len(known) == 2


def refinement(shape, rounds: int, docked: typing.Callable[[tuple], typing.Optional[bool]]):
    """Yields, for each refinement round r = 1..rounds, (r, level, cells split, new
    points): the level-(r−1) candidate cells whose corners disagree are bisected on
    every axis; the candidates of round 1 are the grid's cells, those of round r + 1
    the children of round r's splits.  `docked(point)` gives a point's outcome (None
    if unknown); it is called only for points of earlier rounds, so a caller can run
    each round's points before asking for the next round."""
    candidates = base_cells(shape)
    level = 0
    for r in range(1, rounds + 1):
        split = [c for c in candidates if disagree([docked(p) for p in cell_corners(level, c)])]
        points, seen = [], set()
        children = []
        for c in split:
            for child in split_cell(level, c):
                children.append(child)
                for p in cell_corners(level + 1, child):
                    if p not in seen:
                        seen.add(p)
                        points.append(p)
        yield r, level, split, points
        candidates, level = children, level + 1


def boundary_cells(shape, rounds: int, docked) -> tuple[int, list[tuple]]:
    """(level, lower corners) of the finest cells whose corners disagree after
    `rounds` rounds of refinement: where the capture boundary lies."""
    candidates, level = base_cells(shape), 0
    for _, level_r, split, _ in refinement(shape, rounds, docked):
        candidates = [child for c in split for child in split_cell(level_r, c)]
        level = level_r + 1
    return level, [c for c in candidates if disagree([docked(p) for p in cell_corners(level, c)])]


def grid_case(spec: SweepSpec, level: int, index: tuple, round_: int, extra=()) -> Case:
    params = tuple((path, lattice_value(values, level, i)) for (path, values), i in zip(spec.grid, index)) + tuple(extra)
    return Case(case_id(params), params, round_, None, (level, tuple(index)))


def monte_carlo_params(spec: SweepSpec, sample: int) -> tuple:
    """The distributions' values for draw `sample`: one uniform number per path from
    numpy's default_rng([seed, sample]), through each distribution's inverse CDF."""
    u = np.random.default_rng([spec.seed, sample]).random(len(spec.distributions))
    return tuple((path, float(d.draw(float(ui)))) for (path, d), ui in zip(spec.distributions, u))


def initial_cases(spec: SweepSpec) -> list[Case]:
    """The cases before any refinement: the grid's points × the Monte Carlo draws."""
    shape = [len(v) for _, v in spec.grid]
    grid_points = list(itertools.product(*(range(n) for n in shape))) if spec.grid else [()]
    cases = []
    for index in grid_points:
        for sample in range(spec.samples) if spec.distributions else [None]:
            extra = monte_carlo_params(spec, sample) if sample is not None else ()
            if spec.grid:
                c = grid_case(spec, 0, index, 0, extra)
                cases.append(dataclasses.replace(c, sample=sample))
            else:
                cases.append(Case(case_id(extra), extra, 0, sample, None))
    return cases


def grid_shape(spec: SweepSpec) -> list[int]:
    return [len(v) for _, v in spec.grid]
