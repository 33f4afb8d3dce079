"""The flexible probe (docs/physics.md §10): the chain's statics and dynamics against
closed forms written here, the numerical diagram with it, and the rigid default kept."""

import math

import numpy as np
import pytest

from docksim_drake.model.numerical_diagram import MakeNumericalDiagram
from docksim_drake.run.numerical_run import summarize
from docksim_drake.run.runner import DockingSim, StructureError, simulate
from docksim_drake.model.scenario import FlexibleProbe, load_scenario
from docksim_drake.core.typed_yaml import ScenarioError
from docksim_drake.report.verification import flexible_probe as case

# Just past the first impact of FlexibleThesis (first contact at 1.089 s).
FIRST_IMPACT = [("duration", 1.105)]


def tube(E=68e9, Do=0.040, Di=0.030, rho=2700.0):
    I = math.pi * (Do**4 - Di**4) / 64.0
    A = math.pi * (Do**2 - Di**2) / 4.0
    return E * I, rho * A


@pytest.mark.parametrize("segments", [1, 3, 8])
def test_static_tip_deflection_is_the_midpoint_chain_closed_form(segments):
    # Joints at the middles of N segments, each k = E I / h: a tip force F bends joint m
    # (at (m + ½) h from the base) by F (L − x_m)/k, so δ = F L³/(3 E I) (1 − 1/(4N²)).
    scenario = load_scenario(name="FlexibleThesis")
    EI, _ = tube()
    L = scenario.probe.length
    deflection, _ = case.chain_linearisation(scenario, segments)
    expected = L**3 / (3 * EI) * (1 - 1 / (4 * segments**2))
    assert deflection == pytest.approx(expected, rel=1e-9)


def test_one_segment_frequency_is_a_spring_on_a_rigid_half_rod():
    # N = 1: one joint at L/2 with k = E I / L carries a rod of length L/2; about the
    # joint its inertia is m (l²/3 + r²/4), m = ρ A l, and ω² = k / J.
    scenario = load_scenario(name="FlexibleThesis")
    EI, mu = tube()
    L, l = scenario.probe.length, scenario.probe.length / 2
    m = mu * l
    J = m * (l**2 / 3 + (0.020**2 + 0.015**2) / 4)
    _, omega = case.chain_linearisation(scenario, 1)
    assert omega == pytest.approx(math.sqrt(EI / L / J), rel=1e-9)


def test_chain_against_euler_bernoulli_at_eight_segments():
    scenario = load_scenario(name="FlexibleThesis")
    EI, mu = tube()
    L = scenario.probe.length
    deflection, omega = case.chain_linearisation(scenario, 8)
    assert deflection == pytest.approx(L**3 / (3 * EI), rel=1e-2)
    assert omega == pytest.approx(1.8751040687**2 * math.sqrt(EI / (mu * L**4)), rel=2e-2)


def test_verification_case_passes_its_gated_rows():
    result = case.case_flexible_probe(quick=True)
    gated = [r for r in result.rows if r["passed"] is not None]
    assert gated and all(r["passed"] for r in gated)
    assert any("N = 8" in r["quantity"] and r["passed"] for r in gated)


def test_rigid_default_has_no_probe_bodies():
    scenario = load_scenario(name="ThesisWorstCase")
    assert scenario.probe.flexible is None
    built = MakeNumericalDiagram(scenario)
    assert built.plant.num_bodies() == 3 and built.plant.num_positions() == 14


def test_first_impact_conserves_momentum_and_is_softer_than_rigid():
    flexible = simulate(load_scenario(name="FlexibleThesis", overrides=FIRST_IMPACT), "flexible")
    rigid = simulate(load_scenario(name="ThesisWorstCase", overrides=FIRST_IMPACT), "rigid")
    sf, sr = summarize(flexible), summarize(rigid)
    assert sf["impacts"] >= 1 and sr["impacts"] >= 1
    # The probe's pieces are counted: the pair plus the probe conserves momentum.
    assert sf["momentum_drift"]["linear_Ns"] < 1e-8
    assert sf["momentum_drift"]["angular_Nms"] < 1e-8
    assert sf["energy_J"]["dissipated"] > 0.0
    # The bending probe lengthens the impact and lowers its peak.
    assert sf["peak_force_N"]["chaser"]["norm"] < 0.8 * sr["peak_force_N"]["chaser"]["norm"]
    # The kinetic energy counts the probe's mass: ½ m v² of 0.1 m/s on top of the pair's.
    _, mu = tube()
    probe_mass = mu * load_scenario(name="FlexibleThesis").probe.length * (1 - 1 / 16)  # The stub h/2 is the chaser's.
    assert sf["energy_J"]["initial_kinetic"] == pytest.approx(sr["energy_J"]["initial_kinetic"] + 0.5 * probe_mass * 0.01, rel=1e-9)


def test_reset_writes_the_probe_numbers():
    base = load_scenario(name="FlexibleThesis", overrides=FIRST_IMPACT)
    stiffer = load_scenario(name="FlexibleThesis", overrides=FIRST_IMPACT + [("probe.flexible.outer_diameter", 0.046)])
    sim = DockingSim(base)
    sim.reset(stiffer)
    reused = sim.run()
    fresh = simulate(stiffer)
    assert reused.steps == fresh.steps
    np.testing.assert_array_equal(reused.x_step, fresh.x_step)


def test_segment_count_is_structure():
    sim = DockingSim(load_scenario(name="ThesisWorstCase"))
    with pytest.raises(StructureError, match="probe.flexible.segments"):
        sim.reset(load_scenario(name="FlexibleThesis"))


@pytest.mark.parametrize(
    "path, value, message",
    [
        ("probe.flexible.segments", 0, "whole number"),
        ("probe.flexible.inner_diameter", 0.040, "outer_diameter"),
        ("probe.flexible.outer_diameter", -0.01, "positive"),
        ("probe.flexible.density", 0.0, "positive"),
        ("probe.flexible.damping_ratio", -0.1, "non-negative"),
    ],
)
def test_bad_flexible_fields_are_named(path, value, message):
    with pytest.raises(ScenarioError, match=message) as error:
        load_scenario(name="FlexibleThesis", overrides=[(path, value)])
    assert path in str(error.value)


def test_defaults_of_the_schema_are_the_preset_probe():
    assert load_scenario(name="FlexibleThesis").probe.flexible == FlexibleProbe()


def test_chaser_torque_is_about_its_centre_of_mass():
    # The probe's contact acts on the tip piece; the chaser's torque in the summary is
    # still the contact force's moment about the chaser's CoM, as for the rigid probe.
    run = simulate(load_scenario(name="FlexibleThesis", overrides=FIRST_IMPACT), "flexible")
    from docksim_drake.systems.hunt_crossley_contact import CONTACT_FORCE as F

    k = int(np.argmax(np.linalg.norm(run.force_step[:, F["F_W"]], axis=1)))
    q0 = run.body_layout["chaser"][0]
    p_Wc = run.x_step[k, q0 + 4 : q0 + 7]
    tau_W = np.cross(run.force_step[k, F["p_WC"]] - p_Wc, run.force_step[k, F["F_W"]])
    assert np.linalg.norm(run.loads_step["tau_C"][k]) == pytest.approx(np.linalg.norm(tau_W), rel=1e-12)
    assert np.linalg.norm(tau_W) > 100.0  # About 2 m of lever arm.


# -- The quasi-static probe: the tube's tip compliance in series with the contact --------

QUASI_STATIC = [("probe.flexible.model", "quasi_static")]


def _series_potential(delta, K, n, c):
    """K x^(n+1)/(n+1) + (δ − x)²/(2c) with K x^n = (δ − x)/c, by bisection (written here)."""
    lo, hi = 0.0, delta
    for _ in range(200):
        x = 0.5 * (lo + hi)
        lo, hi = (x, hi) if K * x**n < (delta - x) / c else (lo, x)
    x = 0.5 * (lo + hi)
    return K * x ** (n + 1) / (n + 1) + (delta - x) ** 2 / (2 * c)


def test_a_quasi_static_probe_keeps_the_energy_of_an_elastic_docking_with_its_tube_as_a_spring():
    """Undamped and frictionless, the thesis approach through its first impact: the
    kinetic energy of both bodies plus the contact's and the tube's elastic energy in
    series (computed here, from the tube's L³/3EI and L/EA along the normal and the
    probe's axis) stays the initial kinetic energy at every integrator step, and the
    impact is softer than the rigid probe's."""
    from docksim_drake.physics.relative_kinematics import CONTACT_GEOMETRY as G
    from docksim_drake.run.numerical_run import body_columns, rotation_matrices, total_kinetic_energy

    sets = [("contact.damping", "none"), ("contact.friction", "none"), *FIRST_IMPACT]
    run = simulate(load_scenario(name="FlexibleThesis", overrides=[*QUASI_STATIC, *sets]))
    rigid = summarize(simulate(load_scenario(name="ThesisWorstCase", overrides=sets)))
    assert run.steps < 2000  # No chain in the plant: the rigid probe's steps, or about.
    f = run.scenario.probe.flexible
    EI, _ = tube(f.youngs_modulus, f.outer_diameter, f.inner_diameter)
    EA = f.youngs_modulus * math.pi * (f.outer_diameter**2 - f.inner_diameter**2) / 4.0
    L = run.scenario.probe.length
    c_lat, c_ax = L**3 / (3 * EI), L / EA
    series = body_columns(run.x_step, run.body_layout)
    axis = rotation_matrices(series["chaser_quaternion_W"])[:, :, 0]  # The probe along the chaser's x.
    energy = np.asarray(total_kinetic_energy(series, run.mass, run.inertia), dtype=float).copy()
    for k in range(len(run.t_step)):
        delta = run.geometry_step[k, G["penetration"]]
        if delta > 0.0:
            cos = float(run.geometry_step[k, G["n_W"]] @ axis[k])
            energy[k] += _series_potential(delta, run.stiffness, run.exponent, c_lat + (c_ax - c_lat) * cos * cos)
    assert (run.geometry_step[:, G["penetration"]] > 0.0).sum() > 10
    np.testing.assert_allclose(energy, energy[0], rtol=2e-5)
    s = summarize(run)
    assert s["peak_force_N"]["chaser"]["norm"] < 0.7 * rigid["peak_force_N"]["chaser"]["norm"]


@pytest.mark.slow
def test_the_quasi_static_probe_gives_the_chains_peaks_and_docking_on_the_thesis_case(runslow):
    """The quasi-static probe against the segment chain (FlexibleThesis): the peaks
    within 10 % (through the first impact; --runslow: in full, and the docking time
    within 0.5 %)."""
    overrides = [] if runslow else FIRST_IMPACT
    chain = summarize(simulate(load_scenario(name="FlexibleThesis", overrides=overrides)))
    quasi = summarize(simulate(load_scenario(name="FlexibleThesis", overrides=[*QUASI_STATIC, *overrides])))
    if runslow:
        assert quasi["docked"] and chain["docked"]
        assert quasi["docking_time_s"] == pytest.approx(chain["docking_time_s"], rel=5e-3)
    for axis in ("axial", "shear"):
        assert quasi["peak_force_N"]["chaser"][axis] == pytest.approx(chain["peak_force_N"]["chaser"][axis], rel=0.1)


def test_an_unknown_probe_model_is_named():
    with pytest.raises(ScenarioError, match="probe.flexible.model"):
        load_scenario(name="FlexibleThesis", overrides=[("probe.flexible.model", "beam")])
