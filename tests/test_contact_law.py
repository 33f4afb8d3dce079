"""Contact laws (docs/physics.md, "Contact force") as pure functions."""

import math

import numpy as np
import pytest

from docksim_drake.physics.contact_law import (
    DAMPING_LAWS,
    ContactCoefficients,
    ContactLaws,
    contact_force,
    effective_modulus,
    friction_coefficient,
    hertz_potential,
    hertz_stiffness,
    normal_force,
)

VESPEL = (3.275e9, 0.41)
ALUMINIUM = (68e9, 0.33)
K_C = hertz_stiffness(*VESPEL, *ALUMINIUM, 0.025)


def test_thesis_materials_give_the_spec_stiffness():
    assert effective_modulus(*VESPEL, *ALUMINIUM) == pytest.approx(3.744e9, rel=1e-3)
    assert K_C == pytest.approx(7.89e8, rel=2e-3)


def test_no_force_when_apart():
    for law in DAMPING_LAWS:
        assert normal_force(-1e-6, 0.1, K_C, 1.5, law, restitution=0.5, impact_speed=0.1) == 0.0


def test_elastic_part_is_hertz():
    delta = 2e-4
    assert normal_force(delta, 0.05, K_C, 1.5, "none") == pytest.approx(K_C * delta**1.5)


@pytest.mark.parametrize(
    "law, factor",
    [
        ("hunt_crossley", lambda e, v: 3 * (1 - e) / (2 * v)),
        ("lankarani_nikravesh", lambda e, v: 3 * (1 - e * e) / (4 * v)),
        ("flores", lambda e, v: 8 * (1 - e) / (5 * e * v)),
    ],
)
def test_restitution_laws(law, factor):
    delta, rate, e, v_i = 1e-4, 0.03, 0.6, 0.08
    elastic = K_C * delta**1.5
    expected = elastic * (1 + factor(e, v_i) * rate)
    assert normal_force(delta, rate, K_C, 1.5, law, restitution=e, impact_speed=v_i) == pytest.approx(expected)


def test_thesis_damping_law():
    delta, rate = 1e-4, -0.04
    expected = K_C * delta**1.5 + 0.01 * K_C * delta**1.4 * rate
    assert normal_force(delta, rate, K_C, 1.5, "thesis") == pytest.approx(expected)


def test_normal_force_never_pulls():
    # Fast separation with strong damping: the damping term would make f_n < 0.
    assert normal_force(1e-5, -10.0, K_C, 1.5, "hunt_crossley", restitution=0.1, impact_speed=0.01) == 0.0


def test_adams_step_shape():
    args = dict(friction_law="adams_step", mu_static=0.15, mu_dynamic=0.10, stiction_velocity=2.5e-4, transition_velocity=5e-4)
    assert friction_coefficient(0.0, **args) == pytest.approx(0.0, abs=1e-15)
    assert friction_coefficient(2.5e-4, **args) == pytest.approx(0.15)
    assert friction_coefficient(5e-4, **args) == pytest.approx(0.10)
    assert friction_coefficient(1.0, **args) == 0.10
    # Continuous and monotone on each branch.
    s = np.linspace(0.0, 1e-3, 2001)
    mu = np.array([friction_coefficient(v, **args) for v in s])
    assert np.max(np.abs(np.diff(mu))) < 1e-3
    peak = np.argmax(mu)
    assert s[peak] == pytest.approx(2.5e-4, abs=1e-6)
    assert np.all(np.diff(mu[: peak + 1]) >= -1e-15) and np.all(np.diff(mu[peak:]) <= 1e-15)


def test_thesis_sine_shape():
    args = dict(friction_law="thesis_sine", mu_static=0.15, mu_dynamic=0.10, stiction_velocity=2.5e-4, transition_velocity=5e-4)
    assert friction_coefficient(0.0, **args) == 0.0
    assert friction_coefficient(5e-4 * 2 / 3, **args) == pytest.approx(0.15)  # sin(π/2)
    assert friction_coefficient(1e-3, **args) == 0.10
    assert friction_coefficient(0.5, **args) == 0.10  # Keeps its value above v_d (thesis error §12.1).


def test_friction_opposes_slip_in_any_direction():
    laws, params = ContactLaws(damping="none"), ContactCoefficients(stiffness=K_C)
    n = (0.0, 0.0, 1.0)
    delta = 1e-4
    f_n_expected = K_C * delta**1.5
    for angle in np.linspace(0, 2 * math.pi, 7):
        v_t = 0.01 * np.array([math.cos(angle), math.sin(angle), 0.0])
        F, f_n, f_t = contact_force(laws, params, delta, n, tuple(v_t), 0.0)
        F = np.array(F)
        assert f_n == pytest.approx(f_n_expected)
        assert F[2] == pytest.approx(f_n_expected)
        assert f_t == pytest.approx(0.10 * f_n_expected)
        np.testing.assert_allclose(F[:2], -0.10 * f_n_expected * v_t[:2] / 0.01, rtol=1e-12, atol=1e-12)


def test_no_friction_without_slip_and_penetration_rate_sign():
    laws, params = ContactLaws(damping="thesis"), ContactCoefficients(stiffness=K_C)
    # Approaching the wall (v_r · n < 0): δ̇ > 0, damping adds to the force.
    F_in, f_in, f_t = contact_force(laws, params, 1e-4, (1.0, 0.0, 0.0), (-0.05, 0.0, 0.0))
    F_out, f_out, _ = contact_force(laws, params, 1e-4, (1.0, 0.0, 0.0), (0.05, 0.0, 0.0))
    assert f_t == 0.0 and f_in > K_C * 1e-4**1.5 > f_out


def test_hertz_potential_is_the_integral_of_the_force():
    delta = 3e-4
    x = np.linspace(0, delta, 20001)
    f = K_C * x**1.5
    assert hertz_potential(delta, K_C) == pytest.approx(np.sum((f[1:] + f[:-1]) / 2 * np.diff(x)), rel=1e-7)
    assert hertz_potential(delta, K_C) == pytest.approx(0.4 * K_C * delta**2.5)


def test_unknown_law_is_refused():
    with pytest.raises(ValueError, match="damping law"):
        ContactLaws(damping="kelvin").check()
    with pytest.raises(ValueError, match="friction law"):
        ContactLaws(friction="coulomb").check()


def test_force_is_capped_beyond_the_maximum_penetration():
    laws, params = ContactLaws("none", "none"), ContactCoefficients(stiffness=K_C, max_penetration=0.025)
    _, at_cap, _ = contact_force(laws, params, 0.025, (1.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    _, beyond, _ = contact_force(laws, params, 1e100, (1.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert beyond == at_cap == pytest.approx(K_C * 0.025**1.5)
    _, below, _ = contact_force(laws, params, 1e-4, (1.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert below == pytest.approx(K_C * 1e-4**1.5)
