"""`docksim rig-design` (docs/rig_design.md): the least demanding HIL rig (hexapod,
sensor, latencies, compensation) that reproduces a set of dockings.

A spec (`diagrams/rig_design/`) names the docking cases (HIL scenarios, each with its
tolerances), the rig dimensions to search (each a range of a `rig.*` field and which
end is cheaper), and the compensation modes.  For every mode the search finds the
fidelity boundary in the rig space: the most demanding corner first, then a bisection
along each dimension from it, then a coarse grid refined where a cell's corners
disagree (the capture envelope's refinement, docs/sweeps.md "Refinement", on the same
dyadic lattice).  A rig passes when every case's verdict (hil_results.compare) is
`reproduced`.  Passing is assumed monotone in the demand order: a rig at least as
demanding as a passing rig in every dimension is taken to pass, one at least as cheap
as a failing rig to fail, and neither is run; only the points left unknown are.

Every evaluated rig is one row of the `rigs` table of an SQLite file (the sweep's
machinery: `sweep.Task`, `sweep.run_task` and its executors, local processes or
dask; a rerun runs only the missing rigs).  A rig is evaluated in one worker as one
task: its cases in order, each HIL run against its numerical reference (run once per
worker and case), stopping at the first case it fails unless the spec says otherwise.
"""

from __future__ import annotations

import ast
import dataclasses
import hashlib
import itertools
import json
import math
import os
import sqlite3
import tempfile
import time
import typing
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from docksim_drake.model.scenario import ScenarioError, scenario_file_text
from docksim_drake.sweep.spec import SweepSpecError, _convert, field_kind, refinement
from docksim_drake.sweep.store import quote, utc_now
from docksim_drake.sweep.models import SweepModel

MODES = ("none", "passivity", "prediction")
BASE_NAME = "RigDesign"  # The entry of the evaluation document a task carries.


class RigDesignSpecError(SweepSpecError):
    """A rig-design spec that cannot be run; the message names the field."""


# ---------------------------------------------------------------------------
# The spec.


@dataclass
class CaseSpec:
    label: str  # How the report names it.
    file: Path  # HIL scenario file, absolute.
    name: str  # Scenario name in it.
    set: list = field(default_factory=list)  # (path, value) overrides of this case.
    tolerances: dict = field(default_factory=dict)  # rig.tolerances fields overridden for this case.
    text: str = ""  # The resolved scenario entry (rig overrides and tolerances applied), filled by prepare().


@dataclass
class Dimension:
    path: str  # A numeric rig.* field of the HIL scenario.
    min: float  # Lower end of the range, in the field's unit.
    max: float  # Upper end.
    cheap: str  # "low" or "high": which end is cheaper.
    grid: int = 3  # Coarse grid points (both ends included); the search's `grid` unless set.
    kind: type = float  # The field's type (int fields take whole values).

    @property
    def demanding(self) -> float:
        return self.max if self.cheap == "low" else self.min

    @property
    def cheapest(self) -> float:
        return self.min if self.cheap == "low" else self.max


@dataclass
class ModeSpec:
    name: str  # none | passivity | prediction.
    set: list = field(default_factory=list)  # (path, value) fixed gains of the mode.


@dataclass
class RigDesignSpec:
    name: str
    file: typing.Optional[Path]
    cases: list  # [CaseSpec]
    dimensions: list  # [Dimension]
    modes: list  # [ModeSpec]
    rig: list = field(default_factory=list)  # (path, value) fixed rig overrides of every case.
    grid: int = 3  # Coarse grid points per dimension (both ends included).
    refine: int = 2  # Refinement rounds: the finest step is (max − min) / ((grid − 1)·2^refine).
    stop_at_first_failure: bool = True  # A rig's remaining cases are skipped once one fails.
    compare: list = field(default_factory=list)  # [(label, file, name)] rigs to mark on the maps.
    table: typing.Optional[Path] = None  # A requirements.RigSpec file to set the requirements beside.
    axes: list = field(default_factory=list)  # [(path, path)] pairs for the boundary maps.
    description: str = ""
    text: str = ""
    cost: str = ""  # An expression of the searched dimensions: what a rig costs (`rig_cost`); "" orders by cheapness.

    @property
    def paths(self) -> list[str]:
        return [d.path for d in self.dimensions]

    @property
    def steps(self) -> list[int]:
        """Finest lattice steps per dimension: (grid − 1)·2^refine."""
        return [(d.grid - 1) << self.refine for d in self.dimensions]

    def step_size(self, i: int) -> float:
        """The finest step of dimension i, in its unit (the bisection's tolerance)."""
        d = self.dimensions[i]
        return (d.max - d.min) / self.steps[i]

    def canonical(self) -> dict:
        """What defines the rigs and their results (the spec's identity)."""
        return {
            "cases": [[c.label, c.name, c.text] for c in self.cases],
            "dimensions": [[d.path, d.min, d.max, d.cheap, d.grid] for d in self.dimensions],
            "modes": [[m.name, [[p, v] for p, v in m.set]] for m in self.modes],
            "grid": self.grid,
            "refine": self.refine,
            "stop_at_first_failure": self.stop_at_first_failure,
        }


_TOP = ("description", "cases", "rig", "dimensions", "modes", "search", "compare", "report", "cost")


def _map(raw, where: str) -> dict:
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise RigDesignSpecError(where, f"must be a mapping, got {type(raw).__name__}")
    return raw


def _keys(raw: dict, where: str, allowed: typing.Sequence[str]) -> None:
    for key in raw:
        if key not in allowed:
            raise RigDesignSpecError(f"{where}.{key}" if where else str(key), f"unknown field; {where or 'a spec'} has {', '.join(allowed)}")


def _relative(path: str, spec_file: typing.Optional[Path], where: str) -> Path:
    if not isinstance(path, str):
        raise RigDesignSpecError(where, f"must be a file name, got {path!r}")
    p = Path(path)
    if not p.is_absolute():
        p = (Path(spec_file).resolve().parent if spec_file else Path.cwd()) / p
    p = p.resolve()
    if not p.is_file():
        raise RigDesignSpecError(where, f"no such file {p}")
    return p


def _number(v, where: str) -> float:
    if isinstance(v, str):
        try:
            v = float(v)
        except ValueError:
            pass
    if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
        raise RigDesignSpecError(where, f"must be a finite number, got {v!r}")
    return float(v)


def _rig_path(path) -> bool:
    """A path of the rig's hardware: rig.*, or the drogue's compliant mount
    (drogue.mount, the rig's on the HIL diagram: docs/physics.md §10.4), whose numerical
    reference then runs with the same mount, one per mount."""
    path = str(path)
    return path.startswith("rig.") or path == "drogue.mount" or path.startswith("drogue.mount.")


def parse_rig_design_spec(text: str, file: typing.Optional[Path] = None) -> RigDesignSpec:
    """The spec's structure (the scenarios are loaded by `prepare_rig_design`).  Raises
    RigDesignSpecError naming the field."""
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise RigDesignSpecError("SPEC", f"not valid YAML: {str(e).splitlines()[0]}") from None
    if not isinstance(raw, dict):
        raise RigDesignSpecError("SPEC", "must be a mapping (cases, dimensions, modes, ...)")
    _keys(raw, "", _TOP)
    cases_raw = raw.get("cases")
    if not isinstance(cases_raw, list) or not cases_raw:
        raise RigDesignSpecError("cases", "required: a list of {file, name} docking cases")
    cases = []
    for i, c in enumerate(cases_raw):
        where = f"cases[{i}]"
        if not isinstance(c, dict):
            raise RigDesignSpecError(where, f"must be a mapping {{file, name, label, set, tolerances}}, got {c!r}")
        _keys(c, where, ("label", "file", "name", "set", "tolerances"))
        if not isinstance(c.get("name"), str):
            raise RigDesignSpecError(f"{where}.name", "required: the scenario's name in the file")
        if "file" not in c:
            raise RigDesignSpecError(f"{where}.file", "required: the HIL scenario file (relative to the spec)")
        label = c.get("label", c["name"])
        if not isinstance(label, str) or not label:
            raise RigDesignSpecError(f"{where}.label", f"must be a name, got {label!r}")
        if label in {k.label for k in cases}:
            raise RigDesignSpecError(f"{where}.label", f"repeats the case {label!r}")
        tol = _map(c.get("tolerances"), f"{where}.tolerances")
        from docksim_drake.model.hil_scenario import Tolerances

        names = [f.name for f in dataclasses.fields(Tolerances)]
        for k, v in tol.items():
            if k not in names:
                raise RigDesignSpecError(f"{where}.tolerances.{k}", f"unknown field; tolerances has {', '.join(names)}")
            tol[k] = _number(v, f"{where}.tolerances.{k}")
            if not tol[k] >= 0:
                raise RigDesignSpecError(f"{where}.tolerances.{k}", f"must be ≥ 0, got {v!r}")
        cases.append(CaseSpec(label, _relative(c["file"], file, f"{where}.file"), c["name"],
                              list(_map(c.get("set"), f"{where}.set").items()), tol))
    rig = list(_map(raw.get("rig"), "rig").items())
    for p, _ in rig:
        if not _rig_path(p):
            raise RigDesignSpecError(f"rig.{p}", "must be a rig.* path of the HIL scenario (or drogue.mount, the rig's compliant mount)")
    dims_raw = _map(raw.get("dimensions"), "dimensions")
    if not dims_raw:
        raise RigDesignSpecError("dimensions", "required: the rig fields to search, each {min, max, cheap}")
    dims = []
    for path, d in dims_raw.items():
        where = f"dimensions.{path}"
        if not _rig_path(path):
            raise RigDesignSpecError(where, "must be a rig.* path of the HIL scenario (or drogue.mount.*, the rig's compliant mount)")
        if path == "rig.compensation":
            raise RigDesignSpecError(where, "the compensation is searched through `modes`")
        if not isinstance(d, dict):
            raise RigDesignSpecError(where, f"needs {{min, max, cheap: low|high}}, got {d!r}")
        _keys(d, where, ("min", "max", "cheap", "grid"))
        for k in ("min", "max", "cheap"):
            if k not in d:
                raise RigDesignSpecError(f"{where}.{k}", "required")
        lo, hi = _number(d["min"], f"{where}.min"), _number(d["max"], f"{where}.max")
        if not lo < hi:
            raise RigDesignSpecError(f"{where}.max", f"must exceed min ({lo}), got {hi}")
        if d["cheap"] not in ("low", "high"):
            raise RigDesignSpecError(f"{where}.cheap", f"must be low or high (which end is cheaper), got {d['cheap']!r}")
        g = d.get("grid")
        if g is not None and (not (isinstance(g, int) and not isinstance(g, bool)) or g < 2):
            raise RigDesignSpecError(f"{where}.grid", f"must be an integer ≥ 2, got {g!r}")
        dims.append(Dimension(path, lo, hi, d["cheap"], g or 0))
    modes_raw = raw.get("modes", {"none": {}})
    if isinstance(modes_raw, list):
        modes_raw = {m: {} for m in modes_raw}
    modes_raw = _map(modes_raw, "modes")
    if not modes_raw:
        raise RigDesignSpecError("modes", f"needs at least one compensation mode ({', '.join(MODES)})")
    modes = []
    for name, m in modes_raw.items():
        where = f"modes.{name}"
        if name not in MODES:
            raise RigDesignSpecError(where, f"unknown compensation mode; one of {', '.join(MODES)}")
        m = _map(m, where)
        _keys(m, where, ("set",))
        gains = list(_map(m.get("set"), f"{where}.set").items())
        for p, _ in gains:
            if not str(p).startswith("rig.compensation_tuning."):
                raise RigDesignSpecError(f"{where}.set.{p}", "a mode sets its gains: rig.compensation_tuning.* paths")
            if p in dims_raw:
                raise RigDesignSpecError(f"{where}.set.{p}", "is also a searched dimension")
        modes.append(ModeSpec(name, gains))
    search = _map(raw.get("search"), "search")
    _keys(search, "search", ("grid", "refine", "stop_at_first_failure"))
    grid = search.get("grid", 3)
    if not (isinstance(grid, int) and not isinstance(grid, bool)) or grid < 2:
        raise RigDesignSpecError("search.grid", f"must be an integer ≥ 2, got {grid!r}")
    refine = search.get("refine", 2)
    if not (isinstance(refine, int) and not isinstance(refine, bool)) or not 0 <= refine <= 8:
        raise RigDesignSpecError("search.refine", f"must be an integer in 0..8, got {refine!r}")
    stop = search.get("stop_at_first_failure", True)
    if not isinstance(stop, bool):
        raise RigDesignSpecError("search.stop_at_first_failure", f"must be true or false, got {stop!r}")
    compare_raw = _map(raw.get("compare"), "compare")
    _keys(compare_raw, "compare", ("rigs", "table"))
    compare = []
    for i, r in enumerate(compare_raw.get("rigs") or []):
        where = f"compare.rigs[{i}]"
        if not isinstance(r, dict) or not isinstance(r.get("name"), str):
            raise RigDesignSpecError(where, f"must be {{file, name}} of a HIL scenario, got {r!r}")
        _keys(r, where, ("file", "name"))
        compare.append((r["name"], _relative(r.get("file"), file, f"{where}.file"), r["name"]))
    table = _relative(compare_raw["table"], file, "compare.table") if compare_raw.get("table") is not None else None
    report = _map(raw.get("report"), "report")
    _keys(report, "report", ("axes",))
    paths = [d.path for d in dims]
    axes = report.get("axes")
    if axes is None:
        axes = [list(p) for p in itertools.combinations(paths, 2)]
    elif not isinstance(axes, list):
        raise RigDesignSpecError("report.axes", "must be a list of [x path, y path] pairs")
    for i, pair in enumerate(axes):
        if not (isinstance(pair, list) and len(pair) == 2 and all(p in paths for p in pair) and pair[0] != pair[1]):
            raise RigDesignSpecError(f"report.axes[{i}]", f"must be two different searched dimensions, got {pair!r}")
    for d in dims:
        d.grid = d.grid or grid
    description = raw.get("description", "")
    if not isinstance(description, str):
        raise RigDesignSpecError("description", "must be text")
    cost = raw.get("cost", "")
    if not isinstance(cost, str):
        raise RigDesignSpecError("cost", f"must be an expression of the searched dimensions, got {cost!r}")
    if cost:
        check_cost(cost.strip(), dims)
    return RigDesignSpec(
        name=Path(file).stem if file else "rig_design", file=Path(file).resolve() if file else None, cases=cases,
        dimensions=dims, modes=modes, rig=rig, grid=grid, refine=refine, stop_at_first_failure=stop, compare=compare,
        table=table, axes=[tuple(a) for a in axes], description=description.strip(), text=text, cost=cost.strip(),
    )


# What a rig costs (the spec's `cost`): arithmetic on the searched dimensions' values,
# each named by its path (`rig.hexapod.acceleration_limit / 50 + 1e-6 /
# max(rig.hexapod.encoder_resolution, 1e-7)`), with numbers, + − × / **, and these
# functions.  Among the least demanding rigs (none cheaper in every dimension) the one of
# least cost is recommended; without a cost, the cheapest on average over the lattice.
COST_FUNCTIONS = {"min": min, "max": max, "abs": abs, "sqrt": math.sqrt, "log": math.log, "exp": math.exp}
_COST_OPERATORS = {
    ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b, ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b, ast.Pow: lambda a, b: a**b,
}  # fmt: skip


def _dotted(node) -> typing.Optional[str]:
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if not isinstance(node, ast.Name):
        return None
    return ".".join([node.id, *reversed(parts)])


def rig_cost(expression: str, values: dict) -> float:
    """The value of the cost `expression` for a rig's dimension `values` ({path: value});
    raises RigDesignSpecError("cost", ...) for anything but the arithmetic above."""

    def ev(node) -> float:
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
            return float(node.value)
        if isinstance(node, ast.BinOp) and type(node.op) in _COST_OPERATORS:
            return _COST_OPERATORS[type(node.op)](ev(node.left), ev(node.right))
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            v = ev(node.operand)
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, (ast.Name, ast.Attribute)):
            path = _dotted(node)
            if path not in values:
                raise RigDesignSpecError("cost", f"{path or ast.unparse(node)} is not a searched dimension ({', '.join(values)})")
            return float(values[path])
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in COST_FUNCTIONS and not node.keywords:
            return float(COST_FUNCTIONS[node.func.id](*(ev(a) for a in node.args)))
        raise RigDesignSpecError("cost", f"{ast.unparse(node)!r} is not allowed: numbers, dimension paths, + - * / **, "
                                         f"{', '.join(COST_FUNCTIONS)}")  # fmt: skip

    try:
        tree = ast.parse(expression, mode="eval")
    except SyntaxError as e:
        raise RigDesignSpecError("cost", f"not an expression: {e.msg}") from None
    try:
        value = ev(tree)
    except (ArithmeticError, ValueError, TypeError) as e:
        raise RigDesignSpecError("cost", f"cannot be evaluated at {values}: {e}") from None
    if not math.isfinite(value):
        raise RigDesignSpecError("cost", f"is not finite at {values}: {value}")
    return value


def check_cost(expression: str, dims: list) -> None:
    """Refuses a cost that cannot be evaluated on the searched range's corners or that
    grows, from the most demanding corner, toward a dimension's cheap end (it would
    recommend a rig the search orders as dearer)."""
    demanding = {d.path: d.demanding for d in dims}
    base = rig_cost(expression, demanding)
    rig_cost(expression, {d.path: d.cheapest for d in dims})
    for d in dims:
        cheaper = rig_cost(expression, {**demanding, d.path: d.cheapest})
        if cheaper > base:
            raise RigDesignSpecError("cost", f"grows toward the cheap end of {d.path} ({base:.6g} at {d.demanding:g}, "
                                             f"{cheaper:.6g} at {d.cheapest:g}): it must not rank a cheaper rig dearer")  # fmt: skip


def _load_case(case: CaseSpec, rig_set: list, where: str):
    from docksim_drake.model.hil_scenario import load_hil_scenario

    overrides = list(case.set) + list(rig_set) + [(f"rig.tolerances.{k}", v) for k, v in case.tolerances.items()]
    try:
        return load_hil_scenario(case.file, case.name, overrides)
    except ScenarioError as e:
        if e.role == "scenario name":
            raise RigDesignSpecError(f"{where}.name", e.detail) from None
        if any(e.path == p for p, _ in case.set):
            raise RigDesignSpecError(f"{where}.set.{e.path}", str(e).split(": ", 1)[-1]) from None
        if any(e.path == p for p, _ in rig_set):
            raise RigDesignSpecError(f"rig.{e.path}", str(e).split(": ", 1)[-1]) from None
        raise RigDesignSpecError(where, f"{case.name}: {e}") from None


def prepare_rig_design(spec: RigDesignSpec) -> RigDesignSpec:
    """Loads every case (its set, the spec's rig overrides and its tolerances applied),
    checks every dimension and mode gain against it, and fills the cases' resolved text.
    Raises RigDesignSpecError."""
    for i, case in enumerate(spec.cases):
        scenario = _load_case(case, spec.rig, f"cases[{i}]")
        for d in spec.dimensions:
            where = f"dimensions.{d.path}"
            try:
                kind = field_kind(scenario, d.path)
            except KeyError as e:
                raise RigDesignSpecError(where, str(e.args[0])) from None
            if kind not in (float, int):
                raise RigDesignSpecError(where, f"searches numbers; this field is {kind.__name__}")
            if kind is int:
                n = (d.grid - 1) << spec.refine
                if d.min != int(d.min) or d.max != int(d.max) or int(d.max - d.min) % n:
                    raise RigDesignSpecError(where, f"is an integer field: min and max must be whole and max − min a multiple of the "
                                                    f"finest lattice's {n} steps ((grid − 1)·2^refine), got {d.min:g}..{d.max:g}")
            d.kind = kind
        for m in spec.modes:
            for p, v in m.set:
                try:
                    kind = field_kind(scenario, p)
                except KeyError as e:
                    raise RigDesignSpecError(f"modes.{m.name}.set.{p}", str(e.args[0])) from None
                _convert(v, kind, f"modes.{m.name}.set.{p}")
        case.text = scenario_file_text(case.name, scenario)
    return spec


def load_rig_design_spec(path) -> RigDesignSpec:
    path = Path(path)
    if not path.is_file():
        raise RigDesignSpecError("SPEC", f"no such file {path}")
    return prepare_rig_design(parse_rig_design_spec(path.read_text(), file=path))


# ---------------------------------------------------------------------------
# The lattice: index k = 0 … steps per dimension, 0 the most demanding end.


def dimension_value(spec: RigDesignSpec, i: int, k: int):
    d = spec.dimensions[i]
    v = d.demanding + (d.cheapest - d.demanding) * (k / spec.steps[i])
    # 12 significant digits: 0.2, not 0.19999999999999996 (the value is also the rig's id).
    return int(round(v)) if d.kind is int else float(f"{v:.12g}")


def rig_params(spec: RigDesignSpec, mode: ModeSpec, point: tuple) -> tuple:
    """The (path, value) overrides of a rig: its mode, the mode's gains, the dimensions."""
    return (("rig.compensation", mode.name), *mode.set, *((d.path, dimension_value(spec, i, k)) for i, (d, k) in enumerate(zip(spec.dimensions, point))))


def rig_id(params) -> str:
    text = json.dumps(sorted([str(p), v] for p, v in params), separators=(",", ":"))
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def fine(point_level: tuple, spec: RigDesignSpec) -> tuple:
    """A (level, index) point of the refinement lattice as finest indices."""
    level, index = point_level
    return tuple(i << (spec.refine - level) for i in index)


class Outcomes:
    """Known outcomes of one mode's rigs at finest lattice indices, and the monotone
    inference (a rig at least as demanding as a passing one passes; one at least as cheap
    as a failing one fails)."""

    def __init__(self):
        self.evaluated: dict[tuple, bool] = {}

    def add(self, point: tuple, passed: bool) -> None:
        self.evaluated[tuple(point)] = bool(passed)

    def arrays(self):
        pts = np.array(list(self.evaluated), dtype=int).reshape(len(self.evaluated), -1)
        ok = np.array(list(self.evaluated.values()), dtype=bool)
        return pts, ok

    def outcome(self, point: tuple) -> typing.Optional[bool]:
        point = tuple(point)
        if point in self.evaluated:
            return self.evaluated[point]
        if not self.evaluated:
            return None
        pts, ok = self.arrays()
        p = np.array(point)
        passes = bool(np.any(ok & np.all(pts >= p, axis=1)))
        fails = bool(np.any(~ok & np.all(pts <= p, axis=1)))
        if passes != fails:
            return passes
        return None  # Unknown, or contradicting evidence: run it.

    def violations(self) -> list[tuple]:
        """(failing, passing) pairs of evaluated points where the passing one is at least
        as cheap as the failing one in every dimension: where monotonicity fails."""
        good = [p for p, v in self.evaluated.items() if v]
        bad = [p for p, v in self.evaluated.items() if not v]
        return [(f, g) for f in bad for g in good if all(a >= b for a, b in zip(g, f))]

    def least_demanding(self) -> list[tuple]:
        """The evaluated passing points no other passing point is cheaper than (in every
        dimension at least as cheap, in one cheaper): the fidelity boundary."""
        good = [p for p, v in self.evaluated.items() if v]
        out = []
        for p in good:
            if not any(q != p and all(a >= b for a, b in zip(q, p)) for q in good):
                out.append(p)
        return sorted(out)


def search(spec: RigDesignSpec, wave: int = 0):
    """The search of one mode, as a generator: it yields (phase, round, [points]) batches
    of finest-index points to evaluate and receives each batch's {point: passed}; it
    returns the Outcomes.  Points whose outcome the monotone inference knows are not
    yielded."""
    D, Ns = len(spec.dimensions), spec.steps
    out = Outcomes()

    def ask(points):
        return [p for p in dict.fromkeys(tuple(p) for p in points) if out.outcome(p) is None]

    def feed(results):
        for p, v in results.items():
            out.add(p, v)

    zero, top = (0,) * D, tuple(Ns)
    feed((yield "corners", 0, ask([zero, top])))
    first, last = out.evaluated[zero], out.evaluated[top]
    if first == last:
        return out  # Nothing passes, or everything does.
    if not first:
        # The cheapest rig passes and the most demanding fails: passing is not monotone
        # here (e.g. a compensation tuned for a slow rig), so no axis has a passing
        # corner to bisect from.  The grid and its refinement run every point whose
        # known neighbours contradict each other.
        lo_hi_skip = True
    else:
        lo_hi_skip = False
    # Bisection along each dimension from the passing corner, all dimensions at once:
    # lo[i] the cheapest index known to pass on axis i, hi[i] the first known to fail
    # (Ns[i] + 1 when the axis's cheapest end passes; None before its end is known).
    def axis(i, k):
        return tuple(k if j == i else 0 for j in range(D))

    lo, hi = [0] * D, [None] * D
    r = 0
    while not lo_hi_skip:
        for i in range(D):
            if hi[i] is None:
                o = out.outcome(axis(i, Ns[i]))
                if o is True:
                    lo[i], hi[i] = Ns[i], Ns[i] + 1
                elif o is False:
                    hi[i] = Ns[i]
        points = {i: (Ns[i] if hi[i] is None else (lo[i] + hi[i]) // 2) for i in range(D) if hi[i] is None or hi[i] - lo[i] > 1}
        if not points:
            break
        r += 1
        feed((yield "bisection", r, ask(axis(i, k) for i, k in points.items())))
        for i, k in points.items():
            if hi[i] is None:
                continue  # The axis's end: read at the loop's top.
            if out.outcome(axis(i, k)):
                lo[i] = k
            else:
                hi[i] = k
    if D == 1:
        return out
    # The coarse grid, then refinement of the cells whose corners disagree.
    shape = [d.grid for d in spec.dimensions]
    grid = [fine((0, idx), spec) for idx in itertools.product(*(range(n) for n in shape))]
    def waves(phase, rnd, points):
        """The points in waves of `wave` (0: all at once), the cheapest and the most
        demanding unknown points first, asking again after each wave: a passing cheap
        rig and a failing demanding one decide the most other points."""
        while True:
            todo = ask(points)
            if not todo:
                return
            if wave:
                todo.sort(key=lambda p: sum(k / n for k, n in zip(p, Ns)))
                ends = []
                while todo and len(ends) < wave:
                    ends.append(todo.pop())
                    if todo and len(ends) < wave:
                        ends.append(todo.pop(0))
                todo = ends
            feed((yield phase, rnd, todo))
            if not wave:
                return

    yield from waves("grid", 0, grid)
    gen = refinement(shape, spec.refine, lambda p: out.outcome(fine(p, spec)))
    for rnd, level, split, points in gen:
        yield from waves("refine", rnd, [fine(p, spec) for p in points])
    return out


# ---------------------------------------------------------------------------
# One rig, in a worker: the sweep model the executors run (sweep_models.SweepModel).


@dataclass
class RigEvaluation:
    """A rig's cases, each a loaded HIL scenario with the rig's values."""

    cases: list  # [(label, HilScenario)]
    stop_at_first_failure: bool = True


def evaluation_document(spec: RigDesignSpec) -> str:
    """The text a task carries: the spec's resolved cases (no file names)."""
    return json.dumps({BASE_NAME: {"stop_at_first_failure": spec.stop_at_first_failure,
                                   "cases": [{"label": c.label, "name": c.name, "text": c.text} for c in spec.cases]}})


def load_evaluation(filename, name: str = BASE_NAME, overrides=()) -> RigEvaluation:
    """The loader of the rig model: the evaluation document at `filename`, every case
    with the rig's overrides; a case the scenario schema refuses raises ScenarioError
    (the rig is `invalid`)."""
    from docksim_drake.model.hil_scenario import load_hil_scenario

    doc = json.loads(Path(filename).read_text())[name]
    cases = []
    for c in doc["cases"]:
        fd, tmp = tempfile.mkstemp(prefix="docksim-rig-", suffix=".yaml")
        try:
            with os.fdopen(fd, "w") as f:
                f.write(c["text"])
            try:
                cases.append((c["label"], load_hil_scenario(Path(tmp), c["name"], list(overrides))))
            except ScenarioError as e:
                raise ScenarioError(e.path, f"case {c['label']}: {str(e).split(': ', 1)[-1]}") from None
        finally:
            os.unlink(tmp)
    return RigEvaluation(cases, doc.get("stop_at_first_failure", True))


@dataclass
class RigResult:
    status: str  # passed | failed | interrupted
    message: str
    cases: list  # One record per case (rig_case_record; {case, verdict: skipped} for a case not run).
    wall_time_s: float


def _relative_errors(comparison: dict) -> dict:
    d = comparison["check_details"]
    out = {}
    for name in ("docking_time", "peak_chaser_axial", "peak_chaser_shear"):
        rel, tol, ref = d[name].get("relative"), d[name]["tolerance"], d[name].get("reference")
        # A check whose absolute floor governs (a head-on impact's few newtons of shear)
        # has no meaningful relative error.
        relative_governs = ref is not None and tol["relative"] * abs(ref) >= tol["absolute"]
        out[name] = abs(rel) if rel is not None and relative_governs else None
    return out


def rig_margins(hil, summary: dict) -> dict:
    """What the case asked of the rig against the rig's limits (hil_report.rig_requirements'
    quantities, from the run's logs): leg stroke, speed and acceleration, the sensor's
    measured peaks against its range, the interlock against the reference's peak, the
    loop delay measured in the assembled loop.  Each {used, available, margin}
    (margin = 1 − used/available; None where the rig has no limit)."""
    from docksim_drake.model.hil_scenario import stewart_geometry
    from docksim_drake.systems.stewart_platform import LEG_STATE

    rig = hil.scenario.rig
    h = rig.hexapod
    legs = hil.rig["leg_state"]
    t = hil.run.t_step

    def entry(used, available):
        used = None if used is None else float(used)
        margin = None if used is None or available is None or not available > 0 else 1.0 - used / float(available)
        return {"used": used, "available": None if available is None else float(available), "margin": margin}

    l0 = stewart_geometry(hil.scenario).neutral_leg_length
    v = legs[:, LEG_STATE["leg_velocities"]]
    acc = np.abs(np.diff(v, axis=0) / np.diff(t)[:, None]) if len(t) > 1 else np.zeros((1, 6))
    s = rig.sensor
    ranges = None if s.ideal or s.range is None else s.range
    measured = hil.rig["measured_wrench_S"]  # [τ, f] rows.
    with np.errstate(invalid="ignore"):
        peaks = np.nanmax(np.abs(measured), axis=0) if len(measured) else np.zeros(6)
    force_range = None if ranges is None else min(ranges[3:])
    torque_range = None if ranges is None else min(ranges[:3])
    delay = summary["hil"]["loop_delay"]
    return {
        "leg_stroke_m": entry(np.max(np.abs(legs[:, LEG_STATE["leg_lengths"]] - l0)), h.stroke),
        "leg_speed_m_s": entry(np.max(np.abs(v)), None if h.ideal else h.velocity_limit),
        "leg_acceleration_m_s2": entry(np.max(acc), None if h.ideal else h.acceleration_limit),
        "sensor_force_N": entry(np.max(peaks[3:]), force_range),
        "sensor_torque_Nm": entry(np.max(peaks[:3]), torque_range),
        "interlock_vs_reference_peak_N": entry(summary["hil"]["reference_peak_contact_force_N"], rig.interlocks.contact_force_limit),
        "loop_delay_s": {"used": None if delay is None else delay["total_s"], "available": None, "margin": None},
    }


def rig_case_record(label: str, hil, summary: dict, comparison: dict) -> dict:
    v = comparison["verdict"]
    errors = _relative_errors(comparison)
    finite = [e for e in errors.values() if e is not None]
    return {
        "case": label,
        "verdict": v["verdict"],
        "failed": [f["check"] for f in v["failed"]],
        "interlock": v["interlock"],
        "relative_errors": errors,
        "worst_relative_error": max(finite) if finite else None,
        "tip_rms_m": comparison["deltas"]["probe_tip_in_drogue_m"]["rms"],
        "loop_energy_J": summary["hil"]["loop_energy_J"]["max"],
        "loop_delay_s": (summary["hil"]["loop_delay"] or {}).get("total_s"),
        "configured_loop_delay_s": summary["hil"]["compensation"]["loop_delay_s"]["total"],
        "margins": rig_margins(hil, summary),
        "sim_wall_time_s": summary["wall_time_s"],
    }


class RigEvaluator:
    """The rig model's runner (runner.DockingSim's interface): one per worker thread; it
    keeps a HilSession per rig structure and each case's numerical reference."""

    def __init__(self, evaluation: RigEvaluation):
        self._hil = {}
        self._numerical = {}
        self._references = {}
        self.evaluation = evaluation

    @staticmethod
    def structure(evaluation: RigEvaluation):
        return "rig-design"

    def accepts(self, evaluation) -> bool:
        return True

    def reset(self, evaluation: RigEvaluation, name: str = "") -> None:
        self.evaluation = evaluation

    def _reference(self, scenario):
        from docksim_drake.model.hil_scenario import numerical_part
        from docksim_drake.model.scenario import dump_scenario
        from docksim_drake.run.hil_session import numerical_reference
        from docksim_drake.run.runner import DockingSim

        numerical = numerical_part(scenario)
        key = hashlib.sha1(dump_scenario(numerical).encode()).hexdigest()
        if key not in self._references:  # One reference per case, however many rigs run it.
            structure = repr(DockingSim.structure(numerical))
            if structure not in self._numerical:
                self._numerical[structure] = DockingSim(numerical)
            self._references[key] = numerical_reference(self._numerical[structure], numerical, "reference")
        return self._references[key]

    def run(self, hooks=()) -> RigResult:
        from docksim_drake.run.hil_results import compare, summarize_hil
        from docksim_drake.run.hil_session import HilSession

        start = time.perf_counter()
        records, status, message = [], "passed", ""
        for label, scenario in self.evaluation.cases:
            if status == "failed" and self.evaluation.stop_at_first_failure:
                records.append({"case": label, "verdict": "skipped"})
                continue
            reference = self._reference(scenario)
            key = repr(HilSession.structure(scenario))
            if key not in self._hil:
                self._hil[key] = HilSession(scenario)
            session = self._hil[key]
            # The session's reset checks the commanded path against the workspace, as for
            # `docksim hil`: a rig whose path leaves it is not run, the case is `invalid`
            # (ScenarioError naming rig.hexapod.stroke).
            session.reset(scenario, label, reference)
            try:
                hil = session.run(())
            except BaseException:
                self._hil.pop(key, None)
                raise
            if hil.run.status == "interrupted":
                return RigResult("interrupted", "", records, time.perf_counter() - start)
            summary = summarize_hil(hil, reference)
            comparison = compare(summary, hil, reference)
            record = rig_case_record(label, hil, summary, comparison)
            records.append(record)
            if record["verdict"] != "reproduced" and status == "passed":
                status, message = "failed", f"{label}: {record['verdict']}"
        return RigResult(status, message, records, time.perf_counter() - start)


def summarize_rig(result: RigResult) -> dict:
    return {"status": result.status, "message": result.message, "cases": result.cases, "wall_time_s": result.wall_time_s}


RESULT_COLUMNS = ("status", "passed", "verdicts", "worst_relative_error", "loop_energy_J", "loop_delay_s", "interlock",
                  "margins", "cases", "message", "sim_wall_time_s")


def rig_row(result: RigResult, summary: dict) -> dict:
    """The result columns of a rig's row."""
    records = [r for r in result.cases if r["verdict"] != "skipped"]
    errors = [r["worst_relative_error"] for r in records if r["worst_relative_error"] is not None]
    delays = [r["loop_delay_s"] for r in records if r["loop_delay_s"] is not None]
    trip = next(({"case": r["case"], **r["interlock"]} for r in records if r["interlock"]), None)
    margins = {}
    for r in records:  # The smallest margin of each quantity over the cases, with its case.
        for k, m in r["margins"].items():
            best = margins.get(k)
            if best is None or (m["used"] is not None and (best["used"] is None or m["used"] > best["used"])):
                margins[k] = {**m, "case": r["case"]}
    return {
        "status": result.status,
        "passed": int(result.status == "passed"),
        "verdicts": json.dumps({r["case"]: r["verdict"] for r in result.cases}),
        "worst_relative_error": max(errors) if errors else None,
        "loop_energy_J": max((r["loop_energy_J"] for r in records), default=None),
        "loop_delay_s": max(delays) if delays else None,
        "interlock": json.dumps(trip) if trip else None,
        "margins": json.dumps(margins),
        "cases": json.dumps(result.cases),
        "message": result.message,
        "sim_wall_time_s": result.wall_time_s,
    }


RIG_MODEL = SweepModel(
    name="rig",
    runner="docksim_drake.sweep.rig_design:RigEvaluator",
    load="docksim_drake.sweep.rig_design:load_evaluation",
    summarize="docksim_drake.sweep.rig_design:summarize_rig",
    row="docksim_drake.sweep.rig_design:rig_row",
    scenario_file=("diagrams", "hil.yaml"),
    command="rig-design",
)


# ---------------------------------------------------------------------------
# The database: the sweep's `sweeps` table and a `rigs` table.


RIG_COLUMNS = ("rig_id", "mode", "phase", "round", "point", "params")
RUN_COLUMNS = ("wall_time_s", "built", "worker", "error", "finished_utc", "sweep_run")
_TEXT = {"rig_id", "mode", "phase", "point", "params", "status", "verdicts", "interlock", "margins", "cases", "message",
         "worker", "error", "finished_utc"}
_INT = {"round", "passed", "built", "sweep_run"}


def inspect_rig_database(path: Path) -> None:
    """Refuses (ValueError) an existing file that is not a docksim rig-design database,
    read untouched (sweep_store.open_untouched): a file it refuses is left byte for byte
    as it was; a missing or empty file is a new database."""
    from docksim_drake.sweep.store import StoreError, open_untouched

    try:
        db = open_untouched(Path(path), "rig-design database")
        if db is None:
            return
        try:
            tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        finally:
            db.close()
    except StoreError as e:
        raise ValueError(str(e)) from None
    except sqlite3.DatabaseError as e:
        raise ValueError(f"{path}: not a rig-design database ({e})") from None
    if tables and not {"rigs", "sweeps"} <= tables:
        raise ValueError(f"{path}: an SQLite file, but not a docksim rig-design database")


class RigStore:
    """A rig-design database (docs/rig_design.md, "The database"), written by the main
    process only, one committed row per evaluated rig."""

    def __init__(self, path, dimensions: typing.Sequence[str]):
        self.path = Path(path)
        self.dimensions = list(dimensions)
        inspect_rig_database(self.path)  # A file it refuses is left byte for byte as it was.
        try:
            self.db = sqlite3.connect(str(self.path), timeout=30.0)
            self.db.execute("PRAGMA journal_mode=WAL")
            tables = {r[0] for r in self.db.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        except sqlite3.DatabaseError as e:
            raise ValueError(f"{self.path}: not a rig-design database ({e})") from None
        if tables and not {"rigs", "sweeps"} <= tables:
            raise ValueError(f"{self.path}: an SQLite file, but not a docksim rig-design database")
        self.columns = [*RIG_COLUMNS, *self.dimensions, *RESULT_COLUMNS, *RUN_COLUMNS]
        decl = ", ".join(
            f"{quote(c)} TEXT PRIMARY KEY" if c == "rig_id" else f"{quote(c)} {'TEXT' if c in _TEXT else 'INTEGER' if c in _INT else 'REAL'}"
            for c in self.columns
        )
        with self.db:
            self.db.execute(f"CREATE TABLE IF NOT EXISTS rigs ({decl})")
            self.db.execute(
                "CREATE TABLE IF NOT EXISTS sweeps (id INTEGER PRIMARY KEY AUTOINCREMENT, spec_hash TEXT, spec_name TEXT, "
                "spec_file TEXT, spec_text TEXT, spec_json TEXT, model TEXT, base_name TEXT, base_scenario TEXT, "
                "code_version TEXT, executor TEXT, started_utc TEXT, ended_utc TEXT, status TEXT, cases_run INTEGER, "
                "failures INTEGER)"
            )

    def begin(self, spec_hash: str, spec: RigDesignSpec, base_text: str, code_version: str) -> int:
        first = self.db.execute("SELECT spec_hash, spec_name, started_utc FROM sweeps ORDER BY id LIMIT 1").fetchone()
        if first is not None and first[0] != spec_hash:
            raise ValueError(f"{self.path} holds the rig design of another spec ({first[1]}, started {first[2]}): "
                             "its cases, dimensions, modes or search differ; use another database")
        with self.db:
            cur = self.db.execute(
                "INSERT INTO sweeps (spec_hash, spec_name, spec_file, spec_text, spec_json, model, base_name, base_scenario, "
                "code_version, executor, started_utc, status, cases_run, failures) VALUES (?,?,?,?,?,?,?,?,?,?,?,?,0,0)",
                (spec_hash, spec.name, str(spec.file or ""), spec.text, json.dumps(spec.canonical()), RIG_MODEL.name,
                 BASE_NAME, base_text, code_version, "", utc_now(), "running"),
            )
        return int(cur.lastrowid)

    def end(self, run_id: int, status: str, run: int, failures: int, executor: str) -> None:
        with self.db:
            self.db.execute("UPDATE sweeps SET ended_utc = ?, status = ?, cases_run = ?, failures = ?, executor = ? WHERE id = ?",
                            (utc_now(), status, run, failures, executor, run_id))

    def insert(self, row: dict) -> None:
        names = [c for c in row if c in self.columns]
        with self.db:
            self.db.execute(f"INSERT OR IGNORE INTO rigs ({', '.join(map(quote, names))}) VALUES ({', '.join('?' * len(names))})",
                            [row[c] for c in names])

    def rows(self) -> list[dict]:
        cur = self.db.execute("SELECT * FROM rigs ORDER BY rowid")
        names = [d[0] for d in cur.description]
        return [dict(zip(names, r)) for r in cur.fetchall()]

    def outcomes(self) -> dict[str, bool]:
        return {r[0]: bool(r[1]) for r in self.db.execute("SELECT rig_id, passed FROM rigs")}

    def sweeps(self) -> list[dict]:
        cur = self.db.execute("SELECT * FROM sweeps ORDER BY id")
        names = [d[0] for d in cur.description]
        return [dict(zip(names, r)) for r in cur.fetchall()]

    def close(self) -> None:
        self.db.close()


# ---------------------------------------------------------------------------
# The search, run.


@dataclass
class RigDesignResult:
    db: Path
    status: str  # finished | interrupted | failed
    rigs_total: int
    rigs_run: int
    failures: int  # Rigs that raised or were invalid.
    wall_time_s: float
    executor: str
    outcomes: dict  # mode → Outcomes
    message: str = ""


def spec_hash(spec: RigDesignSpec) -> str:
    return hashlib.sha1(json.dumps(spec.canonical(), sort_keys=True).encode()).hexdigest()


def run_rig_design(spec: RigDesignSpec, db, *, workers: typing.Optional[int] = None, scheduler: typing.Optional[str] = None,
                   progress: bool = True, log: typing.Callable[[str], None] = lambda line: None) -> RigDesignResult:
    """Runs the search of every mode of `spec` (prepared) against the database `db`
    (created if new; the rigs it holds are not run again).  Ctrl-C ends it with status
    `interrupted`, every finished rig kept.  Raises sweep.SweepError naming the option."""
    from docksim_drake.sweep.campaign import DaskExecutor, LocalExecutor, SerialExecutor, SweepError, SweepProgress, Task, WorkerLost, code_version, default_workers

    from docksim_drake.sweep.campaign import check_workers

    check_workers(workers)
    db = Path(db)
    try:
        inspect_rig_database(db)  # Before anything is created.
    except ValueError as e:
        raise SweepError("database", str(e)) from None
    db.parent.mkdir(parents=True, exist_ok=True)
    base_text = evaluation_document(spec)
    try:
        store = RigStore(db, spec.paths)
        run_id = store.begin(spec_hash(spec), spec, base_text, code_version())
    except ValueError as e:
        raise SweepError("database", str(e)) from None
    bar = SweepProgress(f"{spec.name}", enabled=progress)
    start = time.perf_counter()
    executor = None
    run_now = failures = 0
    status, message = "finished", ""
    # Refinement in waves of the workers' number (a dask cluster: all at once).
    searches = {m.name: search(spec, 0 if scheduler else (workers or default_workers())) for m in spec.modes}
    modes = {m.name: m for m in spec.modes}
    outcomes: dict[str, Outcomes] = {}

    def evaluate(batch: list[tuple]) -> dict:
        """batch: [(mode, phase, round, point)] → {(mode, point): passed}."""
        nonlocal executor, run_now, failures
        known = store.outcomes()
        results, todo, seen = {}, [], set()
        for mode, phase, rnd, point in batch:
            params = rig_params(spec, modes[mode], point)
            rid = rig_id(params)
            if rid in known:
                results[(mode, point)] = known[rid]
            elif rid not in seen:
                seen.add(rid)
                todo.append((rid, mode, phase, rnd, point, params))
            else:
                results[(mode, point)] = None  # Filled below from the same rig.
        ids = {(mode, point): rig_id(rig_params(spec, modes[mode], point)) for mode, _, _, point in batch}
        if todo:
            if executor is None:
                n = workers or default_workers()
                executor = DaskExecutor(scheduler) if scheduler else SerialExecutor() if n == 1 else LocalExecutor(n)
                log(f"docksim rig-design: {spec.name}: running on {executor.description}")
            bar.add(len(todo))
            columns = {}
            tasks = []
            for rid, mode, phase, rnd, point, params in todo:
                columns[rid] = {"rig_id": rid, "mode": mode, "phase": phase, "round": rnd, "point": json.dumps(list(point)),
                                "params": json.dumps(dict(params)), **{d.path: v for d, (_, v) in zip(spec.dimensions, params[-len(spec.dimensions):])}}
                tasks.append(Task(rid, RIG_MODEL, RIG_MODEL, BASE_NAME, base_text, params))
            for task, row, error in executor.map(tasks):
                if row is None:
                    log(f"docksim rig-design: rig {task.case_id} lost ({type(error).__name__}: {error}); a rerun runs it")
                    continue
                row.pop("case_id", None)
                row.update(columns[task.case_id], sweep_run=run_id)
                if row.get("status") in ("invalid", "error"):
                    row["passed"] = 0
                    failures += 1
                store.insert(row)
                run_now += 1
                bar.finished(row.get("status") in ("invalid", "error"))
            known = store.outcomes()
        for key, rid in ids.items():
            if rid not in known:
                raise KeyboardInterrupt  # A lost rig: the search cannot go on without it.
            results[key] = known[rid]
        return results

    try:
        pending = {}
        for mode, gen in searches.items():
            try:
                pending[mode] = next(gen)
            except StopIteration as stop:
                outcomes[mode] = stop.value
        while pending:
            batch = [(mode, phase, rnd, p) for mode, (phase, rnd, points) in pending.items() for p in points]
            for mode, (phase, rnd, points) in pending.items():
                if points:
                    log(f"docksim rig-design: {mode}: {phase}{f' round {rnd}' if rnd else ''}: {len(points)} rigs")
            results = evaluate(batch)
            nxt = {}
            for mode, (phase, rnd, points) in pending.items():
                try:
                    nxt[mode] = searches[mode].send({p: results[(mode, p)] for p in points})
                except StopIteration as stop:
                    outcomes[mode] = stop.value
            pending = nxt
    except KeyboardInterrupt:
        status = "interrupted"
    except WorkerLost as e:
        status, message = "failed", str(e)
    except BaseException:
        status = "failed"
        raise
    finally:
        bar.close()
        if executor is not None:
            executor.close(cancel=status != "finished")  # A cancelled pool's workers are ended, not waited for.
        description = executor.description if executor else "nothing to run"
        store.end(run_id, status, run_now, failures, description)
        total = len(store.outcomes())
        store.close()
    return RigDesignResult(db, status, total, run_now, failures, time.perf_counter() - start, description, outcomes, message)


def stored_outcomes(spec: RigDesignSpec, rows: list[dict]) -> dict:
    """mode → Outcomes of the rows of a database (the points as stored)."""
    out = {m.name: Outcomes() for m in spec.modes}
    for r in rows:
        if r["mode"] in out and r["point"]:
            out[r["mode"]].add(tuple(json.loads(r["point"])), bool(r["passed"]))
    return out
