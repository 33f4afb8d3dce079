"""Sweep specs and case generation (docs/sweeps.md): the pure parts, and the one-line
errors of a bad spec."""

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from docksim_drake.cli.main import main
from docksim_drake.sweep.campaign import load_sweep_spec
from docksim_drake.sweep.report import cell_boundary, percentiles, wilson_interval
from docksim_drake.sweep.distributions import LogUniform, Normal, Uniform
from docksim_drake.sweep.spec import (
    boundary_cells,
    case_id,
    cell_corners,
    disagree,
    initial_cases,
    lattice_value,
    monte_carlo_params,
    normalize_point,
    refinement,
)

ROOT = Path(__file__).resolve().parent.parent
NUMERICAL = ROOT / "diagrams" / "numerical.yaml"


def write_spec(tmp_path, body: str, name="spec") -> Path:
    path = tmp_path / f"{name}.yaml"
    path.write_text(f"base: {{file: {NUMERICAL}, name: Defaults}}\n" + body)
    return path


# ---------------------------------------------------------------------------
# Bad specs: one line naming the field, exit code 2, nothing written.

BAD_SPECS = [
    ("grid: {initial.closing_speed: [0.1]}\nrefin: 1\n", "refin: unknown field"),
    ("grid: {initial.closing_sped: [0.1, 0.2]}\n", "grid.initial.closing_sped: no such field 'closing_sped'"),
    ("grid:\n  initial.lateral_offset[2]: [0.0, 0.01]\n", "grid.initial.lateral_offset[2]: index 2 out of range"),
    ("grid: {initial.lateral_offset: [0.0, 0.01]}\n", "grid.initial.lateral_offset: is not a number"),
    ("grid: {initial.closing_speed: [0.2, 0.1]}\n", "grid.initial.closing_speed: values must increase strictly"),
    ("grid: {initial.closing_speed: [0.1, fast]}\n", "grid.initial.closing_speed[1]: must be a finite number"),
    ("grid: {initial.closing_speed: []}\n", "grid.initial.closing_speed: needs a non-empty list"),
    ("set: {duration: -1}\ngrid: {initial.closing_speed: [0.1]}\n", "set.duration: must be positive"),
    ("distributions: {initial.closing_speed: !Uniform {min: 0.1}}\nsamples: 3\nseed: 1\n", "distributions.initial.closing_speed.max: required by !Uniform"),
    ("distributions: {initial.closing_speed: !Gamma {k: 1}}\nsamples: 3\nseed: 1\n", "distributions.initial.closing_speed: unknown distribution !Gamma"),
    ("distributions: {initial.closing_speed: !Normal {mean: 0.1, std: 0.0}}\nsamples: 3\nseed: 1\n", "distributions.initial.closing_speed.std: must be positive"),
    ("distributions: {contact.mu_static: !LogUniform {min: 0.0, max: 0.2}}\nsamples: 3\nseed: 1\n", "distributions.contact.mu_static.min: must be positive"),
    ("distributions: {initial.closing_speed: !Uniform {min: 0.05, max: 0.1}}\nseed: 1\n", "samples: required with distributions"),
    ("distributions: {initial.closing_speed: !Uniform {min: 0.05, max: 0.1}}\nsamples: 3\n", "seed: required with distributions"),
    ("distributions: {stop_on_docking: !Uniform {min: 0, max: 1}}\nsamples: 3\nseed: 1\n", "distributions.stop_on_docking: distributions draw real numbers"),
    ("grid: {initial.closing_speed: [0.1, 0.2]}\ndistributions: {contact.mu_static: !Uniform {min: 0.1, max: 0.2}}\nsamples: 2\nseed: 1\nrefine: 1\n", "refine: refines grids only"),
    ("grid: {stop_on_docking: [false, true]}\nrefine: 1\n", "grid.stop_on_docking: refine bisects real-valued axes"),
    ("grid: {initial.closing_speed: [0.1, 0.2]}\nmodel: warp_drive\n", "model: unknown model 'warp_drive'"),
    ("set: {}\n", "grid: a spec varies something"),
    ("grid: {initial.closing_speed: [0.1, 0.2]}\nreport: {envelope_axes: [[initial.closing_speed, duration]]}\n", "report.envelope_axes[0]: must be two different swept paths"),
]


@pytest.mark.parametrize("body, expected", BAD_SPECS, ids=[e.split(":")[0] for _, e in BAD_SPECS])
def test_a_bad_spec_gives_one_line_naming_the_field_and_exit_2(tmp_path, capsys, body, expected):
    spec = write_spec(tmp_path, body)
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [err[0]] and err[0].startswith(f"docksim: error: {expected}"), err
    assert not out.exists()


def test_a_bad_base_names_base(tmp_path, capsys):
    (tmp_path / "spec.yaml").write_text(f"base: {{file: {NUMERICAL}, name: Nope}}\ngrid: {{duration: [1.0]}}\n")
    assert main(["sweep", str(tmp_path / "spec.yaml"), "--no-progress", "--out", str(tmp_path / "o")]) == 2
    assert capsys.readouterr().err.startswith("docksim: error: base.name: no scenario 'Nope'")
    (tmp_path / "spec.yaml").write_text("base: {file: missing.yaml, name: Defaults}\ngrid: {duration: [1.0]}\n")
    assert main(["sweep", str(tmp_path / "spec.yaml"), "--no-progress", "--out", str(tmp_path / "o")]) == 2
    assert capsys.readouterr().err.startswith("docksim: error: base.file: no such file")
    assert main(["sweep", str(tmp_path / "none.yaml")]) == 2
    assert capsys.readouterr().err.startswith("docksim: error: SPEC: no such file")


def test_the_example_specs_load():
    for name in ("capture_envelope", "monte_carlo"):
        spec, base, _ = load_sweep_spec(ROOT / "diagrams" / "sweeps" / f"{name}.yaml")
        assert spec.base_file == NUMERICAL.resolve()
        assert len(initial_cases(spec)) == (72 if name == "capture_envelope" else 300)
    # The thesis case is a point of the envelope grid: y_D = -75 mm, yaw +7.5°.
    spec, _, _ = load_sweep_spec(ROOT / "diagrams" / "sweeps" / "capture_envelope.yaml")
    assert -0.075 in spec.grid[0][1] and 7.5 in spec.grid[1][1]


# ---------------------------------------------------------------------------
# Values and ids.


def test_grid_values_take_the_fields_type_so_ids_do_not_depend_on_spelling(tmp_path):
    a, _, _ = load_sweep_spec(write_spec(tmp_path, "grid:\n  initial.misalignment_deg[2]: [-5, 0, 5]\n", "a"))
    b, _, _ = load_sweep_spec(write_spec(tmp_path, "grid:\n  initial.misalignment_deg[2]: [-5.0, 0.0, 5.0]\n", "b"))
    assert a.grid == b.grid and all(isinstance(v, float) for v in a.grid[0][1])
    assert [c.case_id for c in initial_cases(a)] == [c.case_id for c in initial_cases(b)]
    assert case_id([("x", 1.0), ("y", 2.0)]) == case_id([("y", 2.0), ("x", 1.0)]) != case_id([("x", 2.0), ("y", 1.0)])


def test_distributions_draw_within_bounds_reproducibly_and_independently_of_the_count(tmp_path):
    body = (
        "distributions:\n"
        "  initial.closing_speed: !Uniform {min: 0.05, max: 0.15}\n"
        "  initial.lateral_offset[0]: !Normal {mean: -0.075, std: 0.02, min: -0.08, max: -0.02}\n"
        "  contact.mu_static: !LogUniform {min: 0.1, max: 0.25}\n"
        "samples: 2000\nseed: 7\n"
    )
    spec, _, _ = load_sweep_spec(write_spec(tmp_path, body))
    draws = np.array([[v for _, v in monte_carlo_params(spec, i)] for i in range(spec.samples)])
    assert draws[:, 0].min() >= 0.05 and draws[:, 0].max() <= 0.15
    assert draws[:, 1].min() >= -0.08 and draws[:, 1].max() <= -0.02
    assert draws[:, 2].min() >= 0.1 and draws[:, 2].max() <= 0.25
    # Uniform: mean 0.1; log-uniform: log of it uniform, mean of the log = mid of the logs.
    assert abs(draws[:, 0].mean() - 0.1) < 0.003
    assert abs(np.log(draws[:, 2]).mean() - 0.5 * (math.log(0.1) + math.log(0.25))) < 0.01
    # The truncated normal: mean of N(-75, 20) truncated to [-80, -20] mm is -63.4 mm (closed form below).
    a, b = (-0.08 + 0.075) / 0.02, (-0.02 + 0.075) / 0.02
    phi = lambda x: math.exp(-x * x / 2) / math.sqrt(2 * math.pi)
    Phi = lambda x: 0.5 * (1 + math.erf(x / math.sqrt(2)))
    expected = -0.075 + 0.02 * (phi(a) - phi(b)) / (Phi(b) - Phi(a))
    assert abs(draws[:, 1].mean() - expected) < 0.001
    # Draw i does not depend on how many there are; another seed gives other draws.
    spec.samples = 5
    assert [c.params for c in initial_cases(spec)] == [monte_carlo_params(spec, i) for i in range(5)]
    assert monte_carlo_params(spec, 3) == tuple((p, v) for p, v in zip(spec.paths, draws[3]))
    spec.seed = 8
    assert monte_carlo_params(spec, 3) != tuple((p, v) for p, v in zip(spec.paths, draws[3]))


def test_distribution_draws_at_the_ends_of_the_unit_interval():
    assert Uniform(1.0, 3.0).draw(0.0) == 1.0 and Uniform(1.0, 3.0).draw(0.5) == 2.0
    assert LogUniform(0.1, 10.0).draw(0.5) == pytest.approx(1.0)
    n = Normal(0.0, 1.0, -1.0, 2.0)
    assert n.draw(0.0) == pytest.approx(-1.0) and n.draw(1.0 - 1e-17) == pytest.approx(2.0)
    assert Normal(5.0, 2.0).draw(0.5) == pytest.approx(5.0)


# ---------------------------------------------------------------------------
# Refinement.


def test_lattice_points_have_one_name_and_exact_grid_values():
    values = [0.0, 0.3, 1.0]
    assert normalize_point(2, (4, 8)) == (0, (1, 2))
    assert normalize_point(2, (2, 4)) == (1, (1, 2))
    assert lattice_value(values, 0, 1) == 0.3 and lattice_value(values, 2, 4) == 0.3
    assert lattice_value(values, 1, 1) == pytest.approx(0.15) and lattice_value(values, 2, 7) == pytest.approx(0.825)
    assert set(cell_corners(1, (1, 0))) == {normalize_point(1, p) for p in [(1, 0), (1, 1), (2, 0), (2, 1)]}
    assert disagree([True, False, None]) and not disagree([True, True, None]) and not disagree([None, None])


def test_refinement_bisects_exactly_the_cells_whose_corners_disagree():
    """A 3×3 grid on [0, 1]², docked where x + 2y < 1.1: each round splits the candidate
    cells whose corners disagree and no other, and its new points lie in those cells."""
    xs, ys = [0.0, 0.5, 1.0], [0.0, 0.5, 1.0]
    outcome = lambda level, idx: lattice_value(xs, level, idx[0]) + 2 * lattice_value(ys, level, idx[1]) < 1.1
    known = {normalize_point(0, p): outcome(0, p) for p in itertools.product(range(3), range(3))}
    candidates = list(itertools.product(range(2), range(2)))
    for r, level, split, points in refinement([3, 3], 3, known.get):
        assert r == level + 1 and split
        for c in candidates:  # Split if and only if its corners disagree.
            assert (c in split) == disagree([known[p] for p in cell_corners(level, c)])
        for lvl, idx in points:  # Each new point lies in (or on the edge of) a split cell.
            fine = tuple(i * 2 ** (level + 1 - lvl) for i in idx)
            assert any(all(2 * c[k] <= fine[k] <= 2 * c[k] + 2 for k in range(2)) for c in split)
            assert (lvl, idx) not in known or lvl <= level  # New, or a corner already run.
        for p in points:
            known[p] = outcome(*p)
        for c in split:  # Complete: every corner of every child is known now.
            assert all(q in known for child in [(2 * c[0] + a, 2 * c[1] + b) for a in (0, 1) for b in (0, 1)]
                       for q in cell_corners(level + 1, child))
        candidates = [(2 * c[0] + a, 2 * c[1] + b) for c in split for a in (0, 1) for b in (0, 1)]
    # On a straight boundary the boundary cells halve in size each round.
    level, cells = boundary_cells([3, 3], 3, known.get)
    assert level == 3 and cells
    for (xa, ya), (xb, yb) in boundary_segments_of(xs, ys, level, cells, known.get):
        for x, y in ((xa, ya), (xb, yb)):  # Within a cell size of x + 2y = 1.1.
            assert abs(x + 2 * y - 1.1) <= 3 * 0.5 / 2**level


def boundary_segments_of(xs, ys, level, cells, docked):
    segments = []
    for c in cells:
        flags = [docked(p) for p in cell_corners(level, c)]
        x0, x1 = lattice_value(xs, level, c[0]), lattice_value(xs, level, c[0] + 1)
        y0, y1 = lattice_value(ys, level, c[1]), lattice_value(ys, level, c[1] + 1)
        segments += cell_boundary(x0, x1, y0, y1, flags[0], flags[2], flags[3], flags[1])
    return segments


def test_cell_boundary_marching_squares():
    assert cell_boundary(0, 1, 0, 1, True, True, True, True) == []
    assert cell_boundary(0, 1, 0, 1, True, False, False, True) == [[(0.5, 0), (0.5, 1)]]
    assert cell_boundary(0, 1, 0, 1, True, False, False, False) == [[(0.5, 0), (0, 0.5)]]
    assert len(cell_boundary(0, 1, 0, 1, True, False, True, False)) == 2  # A saddle.


def test_wilson_interval_and_percentiles():
    lo, hi = wilson_interval(5, 10)
    assert lo == pytest.approx(0.2366, abs=1e-4) and hi == pytest.approx(0.7634, abs=1e-4)
    assert wilson_interval(0, 10) == (0.0, pytest.approx(0.2775, abs=1e-4))
    assert wilson_interval(10, 10)[0] == pytest.approx(0.7225, abs=1e-4) and wilson_interval(10, 10)[1] == pytest.approx(1.0)
    assert wilson_interval(0, 0) == (None, None)
    q = percentiles(list(range(101)))
    assert q == {"P50": 50.0, "P95": 95.0, "P99": 99.0}
