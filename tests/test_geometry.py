"""The analytic drogue detector (docs/physics.md §3): every zone, and properties against a
brute-force closest point on a densely sampled profile."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from docksim_drake.physics.geometry import (
    ZONE_BASE,
    ZONE_CONE,
    ZONE_CYLINDER,
    ZONE_CYLINDER_LIP,
    ZONE_FACE,
    ZONE_MOUTH_LIP,
    ZONE_NAMES,
    DrogueProfile,
    closest_point_meridian,
    detect,
    is_free,
    sample_surface,
    signed_distance_meridian,
)

PROFILE = DrogueProfile(
    cylinder_radius=0.035, cylinder_length=0.030, cone_length=0.195, mouth_radius=0.133, face_radius=0.86
)
R_P = 0.025
CONE_HALF_ANGLE = math.atan2(0.133 - 0.035, 0.195)


def test_zone_names_match_codes():
    assert ZONE_NAMES[ZONE_CONE] == "cone"
    assert ZONE_NAMES[ZONE_CYLINDER_LIP] == "cylinder_lip"
    assert ZONE_NAMES[ZONE_CYLINDER] == "cylinder"
    assert ZONE_NAMES[ZONE_BASE] == "base"
    assert ZONE_NAMES[ZONE_MOUTH_LIP] == "mouth_lip"
    assert ZONE_NAMES[ZONE_FACE] == "face"


def test_base_on_axis():
    c = detect(PROFILE, (0.024, 0.0, 0.0), R_P, docking_tolerance=0.001)
    assert c.zone == ZONE_BASE
    assert c.distance == pytest.approx(0.024)
    assert c.penetration == pytest.approx(0.001)
    np.testing.assert_allclose(c.p_DC, (0.0, 0.0, 0.0), atol=1e-15)
    np.testing.assert_allclose(c.n_D, (1.0, 0.0, 0.0))
    assert c.captured and c.docked


def test_cylinder_wall_in_minus_z():
    # Tip centre in the docking cylinder, 30 mm off axis toward −z: 5 mm from the wall.
    c = detect(PROFILE, (0.027, 0.0, -0.030), R_P)
    assert c.zone == ZONE_CYLINDER
    assert c.distance == pytest.approx(0.005)
    np.testing.assert_allclose(c.p_DC, (0.027, 0.0, -0.035), atol=1e-15)
    np.testing.assert_allclose(c.n_D, (0.0, 0.0, 1.0), atol=1e-15)
    assert c.captured and not c.docked


def test_cone_wall_distance_is_perpendicular():
    x, rho = 0.150, 0.060
    wall = 0.035 + (x - 0.030) * math.tan(CONE_HALF_ANGLE)
    c = detect(PROFILE, (x, rho, 0.0), R_P)
    assert c.zone == ZONE_CONE
    assert c.distance == pytest.approx((wall - rho) * math.cos(CONE_HALF_ANGLE), rel=1e-12)
    # The normal points inward (−ρ) and toward the mouth (+x), at the cone angle.
    np.testing.assert_allclose(c.n_D, (math.sin(CONE_HALF_ANGLE), -math.cos(CONE_HALF_ANGLE), 0.0), atol=1e-12)
    assert not c.captured


def test_cylinder_lip_is_the_ring_edge():
    # Inside the ring, in the fan between the two walls' normals (where the thesis's
    # probe strikes it on its way into the cylinder).
    p = (0.030 + 0.001, 0.035 - 0.004, 0.0)
    c = detect(PROFILE, p, R_P)
    assert c.zone == ZONE_CYLINDER_LIP
    np.testing.assert_allclose(c.p_DC, (0.030, 0.035, 0.0), atol=1e-15)
    d = np.subtract(p, c.p_DC)
    assert c.distance == pytest.approx(np.linalg.norm(d))
    np.testing.assert_allclose(c.n_D, d / np.linalg.norm(d))


def test_mouth_lip_and_face():
    lip = detect(PROFILE, (0.225 + 0.010, 0.0, 0.133 - 0.005), R_P)
    assert lip.zone == ZONE_MOUTH_LIP
    np.testing.assert_allclose(lip.p_DC, (0.225, 0.0, 0.133), atol=1e-15)
    assert lip.distance == pytest.approx(math.hypot(0.010, 0.005))
    face = detect(PROFILE, (0.225 + 0.020, 0.3, 0.0), R_P)
    assert face.zone == ZONE_FACE
    assert face.distance == pytest.approx(0.020)
    np.testing.assert_allclose(face.n_D, (1.0, 0.0, 0.0))


def test_inside_material_is_negative_with_outward_normal():
    # 2 mm inside the cylinder wall.
    c = detect(PROFILE, (0.015, 0.037, 0.0), R_P)
    assert c.zone == ZONE_CYLINDER
    assert c.distance == pytest.approx(-0.002)
    assert c.penetration == pytest.approx(R_P + 0.002)
    np.testing.assert_allclose(c.n_D, (0.0, -1.0, 0.0), atol=1e-15)  # Back toward the free side.


def test_on_axis_any_radial_direction_is_fine():
    c = detect(PROFILE, (0.1, 0.0, 0.0), R_P)
    assert c.zone == ZONE_CONE
    assert np.linalg.norm(c.n_D) == pytest.approx(1.0)
    assert math.isfinite(c.distance)


def test_non_finite_input_gives_nan_not_an_exception():
    c = detect(PROFILE, (math.nan, 0.0, 0.0), R_P)
    assert math.isnan(c.penetration)


_SURFACE = sample_surface(PROFILE, spacing=2e-5)
_SPACING_ERROR = 1e-5  # Half the sample spacing bounds the brute-force error.


def _brute_force_distance(x: float, rho: float) -> float:
    return float(np.min(np.hypot(_SURFACE[:, 0] - x, _SURFACE[:, 1] - rho)))


def _distance_to_profile(q_x: float, q_rho: float) -> float:
    """Exact distance from (x, ρ) to the profile polyline, by segment projection."""
    V = PROFILE.vertices()
    best = math.inf
    for a, b in zip(V[:-1], V[1:]):
        e = b - a
        t = np.clip(np.dot((q_x, q_rho) - a, e) / np.dot(e, e), 0.0, 1.0)
        best = min(best, float(np.linalg.norm(a + t * e - (q_x, q_rho))))
    return best


tip_positions = st.tuples(
    st.floats(-0.05, 0.30), st.floats(-0.20, 0.20), st.floats(-0.20, 0.20)
)


@settings(max_examples=400, deadline=None)
@given(tip_positions)
def test_distance_is_the_brute_force_minimum(p):
    c = detect(PROFILE, p, R_P)
    x, rho = p[0], math.hypot(p[1], p[2])
    assert abs(c.distance) == pytest.approx(_brute_force_distance(x, rho), abs=_SPACING_ERROR)
    assert (c.distance >= 0) == is_free(PROFILE, x, rho) or abs(c.distance) < 1e-12


@settings(max_examples=400, deadline=None)
@given(tip_positions)
def test_normal_is_unit_and_points_from_contact_point_to_tip(p):
    c = detect(PROFILE, p, R_P)
    n = np.array(c.n_D)
    assert np.linalg.norm(n) == pytest.approx(1.0, abs=1e-12)
    # p_DP = p_DC + d n: the tip centre is the distance d along the normal.
    np.testing.assert_allclose(np.add(c.p_DC, c.distance * n), p, atol=1e-12)


@settings(max_examples=400, deadline=None)
@given(tip_positions)
def test_contact_point_lies_on_the_surface(p):
    c = detect(PROFILE, p, R_P)
    x, y, z = c.p_DC
    assert _distance_to_profile(x, math.hypot(y, z)) < 1e-12
    # And in the tip centre's meridian half-plane (same radial direction).
    rho = math.hypot(p[1], p[2])
    if rho > 1e-9 and math.hypot(y, z) > 1e-9:
        assert p[1] * z - p[2] * y == pytest.approx(0.0, abs=1e-12)
        assert p[1] * y + p[2] * z > 0.0


def _meridian_points(n: int, seed: int) -> np.ndarray:
    """(x, ρ) near every feature, on the axis, on the walls and vertices, and beyond."""
    rng = np.random.default_rng(seed)
    V = PROFILE.vertices()
    near = V[rng.integers(0, len(V), n)] + rng.normal(0.0, 0.01, (n, 2))
    background = np.column_stack((rng.uniform(-0.05, 0.3, n), rng.uniform(0.0, 0.9, n)))
    on_walls = np.concatenate([a + np.linspace(0.0, 1.0, 9)[:, None] * (b - a) for a, b in zip(V[:-1], V[1:])])
    axis = np.column_stack((np.linspace(-0.05, 0.3, 15), np.zeros(15)))
    return np.abs(np.concatenate((near, background, on_walls, V, axis)))


def test_signed_distance_meridian_is_the_closest_point_distance():
    q = _meridian_points(2000, 7)
    expected = np.array([closest_point_meridian(PROFILE, x, rho)[2] for x, rho in q])
    d = signed_distance_meridian(PROFILE, q[:, 0], q[:, 1])
    assert d.shape == (len(q),)
    np.testing.assert_allclose(d, expected, rtol=0.0, atol=1e-15)
    # The sign is is_free's away from the surface (on it, the distance is 0 either way).
    off = np.abs(expected) > 1e-12
    assert np.array_equal(d[off] > 0.0, [is_free(PROFILE, x, rho) for x, rho in q[off]])


def test_signed_distance_meridian_broadcasts_a_grid():
    x, rho = np.linspace(-0.02, 0.25, 7), np.linspace(0.0, 0.2, 5)
    X, R = np.meshgrid(x, rho)
    D = signed_distance_meridian(PROFILE, X, R)
    assert D.shape == (5, 7)
    np.testing.assert_array_equal(D, signed_distance_meridian(PROFILE, x[None, :], rho[:, None]))
    assert signed_distance_meridian(PROFILE, 0.1, 0.0) == pytest.approx(closest_point_meridian(PROFILE, 0.1, 0.0)[2])
    assert signed_distance_meridian(PROFILE, 0.1, 0.0).shape == ()
