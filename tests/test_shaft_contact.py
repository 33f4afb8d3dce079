"""The probe shaft against the drogue's mouth (docs/physics.md §10.2): the closest-point
function against closed forms and brute force written here, the diagram with it, and
nothing changed without it."""

import math

import numpy as np
import pytest

from docksim_drake.run.numerical_run import summarize
from docksim_drake.run.run_schema import check_summary
from docksim_drake.run.runner import DockingSim, StructureError, simulate
from docksim_drake.model.scenario import load_scenario
from docksim_drake.physics.shaft_geometry import ZONE_SHAFT_FACE, ZONE_SHAFT_MOUTH_LIP, shaft_closest_floats
from docksim_drake.core.typed_yaml import ScenarioError

R_MOUTH, R_FACE, X0, R_S = 0.133, 0.86, 0.225, 0.02


def closest(a, b):
    return shaft_closest_floats(R_MOUTH, R_FACE, X0, *a, *b, R_S)


def test_shaft_parallel_to_the_axis_meets_the_lip_at_its_radial_gap():
    # An axis at ρ = 0.1 through the mouth plane: the lip is R_mouth − ρ away, in the plane.
    d, pen, cx, cy, cz, nx, ny, nz, zone, t, sx, sy, sz = closest((0.40, 0.06, 0.08), (0.20, 0.06, 0.08))
    assert d == pytest.approx(R_MOUTH - 0.1, abs=1e-9)
    assert pen == pytest.approx(R_S - d, abs=1e-12)
    assert zone == ZONE_SHAFT_MOUTH_LIP
    assert (cx, math.hypot(cy, cz)) == pytest.approx((X0, R_MOUTH), abs=1e-12)
    assert sx == pytest.approx(X0, abs=1e-6)
    assert np.dot((nx, ny, nz), (0.0, 0.6, 0.8)) == pytest.approx(-1.0, abs=1e-9)  # From the lip toward the axis.


def test_shaft_lying_over_the_face_is_its_height_above_it():
    d, _, cx, _, _, nx, ny, nz, zone, *_ = closest((X0 + 0.03, 0.2, 0.0), (X0 + 0.03, 0.5, 0.1))
    assert d == pytest.approx(0.03, abs=1e-12)
    assert zone == ZONE_SHAFT_FACE and cx == X0
    assert (nx, ny, nz) == pytest.approx((1.0, 0.0, 0.0), abs=1e-12)


def test_shaft_through_the_lip_ring_reaches_zero_distance():
    # Crossing the mouth plane exactly at ρ = R_mouth.
    d, *_ = closest((X0 + 0.1, R_MOUTH - 0.05, 0.0), (X0 - 0.1, R_MOUTH + 0.05, 0.0))
    assert d == pytest.approx(0.0, abs=1e-9)


def test_random_shafts_against_dense_brute_force():
    rng = np.random.default_rng(7)
    s = np.linspace(0.0, 1.0, 20001)
    for _ in range(300):
        a = np.array([rng.uniform(0.1, 0.5), *rng.uniform(-0.3, 0.3, 2)])
        b = a + rng.normal(size=3) * 0.1
        p = a[None, :] + s[:, None] * (b - a)[None, :]
        rho = np.hypot(p[:, 1], p[:, 2])
        # The annulus, directly: the plane's height and the radial excess outside [R_mouth, R_face].
        excess = np.maximum.reduce([R_MOUTH - rho, rho - R_FACE, np.zeros_like(rho)])
        brute = np.sqrt((p[:, 0] - X0) ** 2 + excess**2).min()
        d = closest(a, b)[0]
        spacing = np.linalg.norm(b - a) / 20000
        assert brute - spacing / 2 - 1e-12 <= d <= brute + 1e-12


FIRST_SECONDS = [("duration", 2.4)]


def test_shaft_strike_touches_the_lip_and_conserves_momentum():
    summary = summarize(simulate(load_scenario(name="ShaftStrike", overrides=FIRST_SECONDS), "ShaftStrike"))
    check_summary(summary)
    shaft = summary["shaft_contacts"]
    assert shaft["impacts"] >= 1 and shaft["peak_normal_force_N"] > 100.0
    assert "shaft_mouth_lip" in summary["zones_touched"]
    assert summary["momentum_drift"]["linear_Ns"] < 1e-9 and summary["momentum_drift"]["angular_Nms"] < 1e-9
    assert summary["energy_J"]["dissipated"] > 0.0
    # The shaft's force is in the bodies' loads.
    assert summary["peak_force_N"]["chaser"]["norm"] >= shaft["peak_normal_force_N"]


def test_without_the_shaft_the_same_approach_passes_through_the_lip_unseen():
    summary = summarize(simulate(load_scenario(name="ShaftStrike", overrides=FIRST_SECONDS + [("probe.shaft", None)])))
    assert "shaft_contacts" not in summary
    assert not any(z.startswith("shaft") for z in summary["zones_touched"])


def test_default_runs_have_no_shaft_key_and_shaft_is_structure():
    scenario = load_scenario(name="ThesisWorstCase")
    assert scenario.probe.shaft is None
    sim = DockingSim(scenario)
    with pytest.raises(StructureError, match="probe.shaft"):
        sim.reset(load_scenario(name="ShaftStrike"))


def test_reset_writes_the_shaft_numbers():
    base = load_scenario(name="ShaftStrike", overrides=FIRST_SECONDS)
    thinner = load_scenario(name="ShaftStrike", overrides=FIRST_SECONDS + [("probe.shaft.radius", 0.015)])
    sim = DockingSim(base)
    sim.reset(thinner)
    reused = sim.run()
    fresh = simulate(thinner)
    assert reused.steps == fresh.steps
    np.testing.assert_array_equal(reused.shaft_geometry_step, fresh.shaft_geometry_step)


@pytest.mark.parametrize(
    "overrides, path",
    [
        ([("probe.shaft.radius", 0.03)], "probe.shaft.radius"),
        ([("probe.shaft.radius", 0.0)], "probe.shaft.radius"),
        ([("probe.flexible", {})], "probe.shaft"),
    ],
)
def test_bad_shaft_fields_are_named(overrides, path):
    with pytest.raises(ScenarioError) as error:
        load_scenario(name="ShaftStrike", overrides=overrides)
    assert str(error.value).startswith(path)
