"""Integrator settings that cannot resolve the contact are refused (README "When things
go wrong", "Integrator settings"; scenario.MAX_ACCURACY_BY_SCHEME, FIXED_STEP_SCHEMES):
every integration scheme Drake offers, at the loosest setting the schema accepts, is
either refused or gives the thesis case's peak chaser forces within 5 % of the
converged run.  A scheme Drake adds later is refused until it is measured, so this test
would catch it.

Error-controlled schemes run at their loosest accepted accuracy on the whole thesis
case (a few seconds).  Fixed steps at the fixed-step bound take ≈ 19 000 steps over the
run: by default they run to 1.3 s (the first impact, against the converged run over
the same time); --runslow runs the whole case."""

import pytest
from pydrake.systems.analysis import GetIntegrationSchemes

from docksim_drake.run.numerical_run import summarize
from docksim_drake.run.runner import simulate
from docksim_drake.model.scenario import ScenarioError, accuracy_bound, fixed_step_bound, load_scenario, takes_fixed_steps

SCHEMES = GetIntegrationSchemes()
TOLERANCE = 0.05
SHORT_DURATION = 1.3  # Past the first impact (first contact at 1.09 s).


def peaks(summary: dict) -> tuple[float, float]:
    p = summary["peak_force_N"]["chaser"]
    return p["axial"], p["shear"]


def converged(duration=None):
    overrides = [] if duration is None else [("duration", duration)]
    return summarize(simulate(load_scenario(name="ThesisWorstCase", overrides=overrides)))


@pytest.fixture(scope="module")
def reference():
    return converged()


def load_or_none(overrides):
    try:
        return load_scenario(name="ThesisWorstCase", overrides=overrides)
    except ScenarioError:
        return None


def without_error_control(scheme: str) -> bool:
    """Whether `scheme` always takes fixed steps; True for one Drake cannot even set up on
    a plain system (cenic needs a diagram with SceneGraph contact), which must be refused."""
    try:
        return takes_fixed_steps(scheme, True)
    except RuntimeError:
        assert load_or_none([("simulator_config.integration_scheme", scheme)]) is None, scheme
        return True


def assert_resolved(summary, ref, label):
    assert summary["status"] == ref["status"], (label, summary["status"], summary["reason"])
    for got, want, what in zip(peaks(summary), peaks(ref), ("axial", "shear")):
        assert got == pytest.approx(want, rel=TOLERANCE), (label, what, got, want)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_each_error_controlled_scheme_at_its_loosest_accepted_accuracy_resolves_the_contact_or_is_refused(scheme, reference):
    if without_error_control(scheme):
        pytest.skip(f"{scheme} has no error control (its fixed steps are the other test's), or is refused")
    bound = accuracy_bound(scheme)
    scenario = load_or_none([("simulator_config.integration_scheme", scheme), ("simulator_config.accuracy", bound or 1e-6)])
    if scenario is None:
        return  # Refused at any accuracy (runge_kutta5, bogacki_shampine3, cenic, an unmeasured scheme).
    assert bound is not None
    assert load_or_none([("simulator_config.integration_scheme", scheme), ("simulator_config.accuracy", 3 * bound)]) is None  # The loosest.
    assert_resolved(summarize(simulate(scenario)), reference, f"{scheme} at accuracy {bound:g}")


@pytest.mark.slow
@pytest.mark.parametrize("scheme", SCHEMES)
def test_each_scheme_with_fixed_steps_at_the_bound_resolves_the_contact_or_is_refused(scheme, runslow):
    base = load_scenario(name="ThesisWorstCase")
    step = fixed_step_bound(base).max_fixed_step
    overrides = [("simulator_config.integration_scheme", scheme), ("simulator_config.use_error_control", False),
                 ("simulator_config.max_step_size", step)]  # fmt: skip
    scenario = load_or_none(overrides)
    if scenario is None:
        return  # Refused: explicit_euler, the first-order implicit schemes with fixed steps, the unreliable ones.
    assert load_or_none(overrides[:2] + [("simulator_config.max_step_size", 1.5 * step)]) is None  # The longest step.
    duration = None if runslow else SHORT_DURATION
    if duration is not None:
        scenario = load_scenario(name="ThesisWorstCase", overrides=[*overrides, ("duration", duration)])
    assert_resolved(summarize(simulate(scenario)), converged(duration), f"{scheme} with fixed steps of {step:.3g} s")


def test_the_measured_bounds_cover_every_scheme_the_schema_accepts():
    """Every scheme that loads with error control has a measured accuracy bound; every
    scheme that loads with fixed steps is one measured with them."""
    from docksim_drake.model.scenario import FIXED_STEP_SCHEMES

    for scheme in SCHEMES:
        bound = accuracy_bound(scheme) or 1e-6
        if not without_error_control(scheme) and load_or_none([("simulator_config.integration_scheme", scheme), ("simulator_config.accuracy", bound)]):
            assert accuracy_bound(scheme) is not None, scheme
        step = fixed_step_bound(load_scenario(name="ThesisWorstCase")).max_fixed_step
        fixed = [("simulator_config.integration_scheme", scheme), ("simulator_config.use_error_control", False), ("simulator_config.max_step_size", step)]
        if load_or_none(fixed) is not None:
            assert scheme in FIXED_STEP_SCHEMES, scheme
