"""Of the options of docs/physics.md §10, the segmented probe is the numerical diagram's
alone: a HIL scenario with it is refused by name when it is loaded, not run as if it had
none.  The quasi-static probe (below), the shaft and the latches
(tests/test_hil_shaft_and_latches.py) and the drogue mount (tests/test_hardware_mount.py)
are the rig's hardware; those that load the sensor with the tip clear of the drogue are
refused with the unexpected-force interlock on."""

import pytest

from docksim_drake.model.hil_scenario import DEFAULT_HIL_FILE, HilScenario
from docksim_drake.model.scenario import load_scenario
from docksim_drake.core.typed_yaml import ScenarioError


def test_hil_refuses_the_segmented_probe():
    with pytest.raises(ScenarioError) as error:
        load_scenario(DEFAULT_HIL_FILE, "IdealThesis", [("probe.flexible", {}), ("duration", 0.01)], schema=HilScenario)
    assert str(error.value).startswith("probe.flexible") and "numerical diagram" in str(error.value)


@pytest.mark.parametrize("path, value", [("probe.shaft", {"radius": 0.02}), ("capture", {})])
def test_a_shaft_or_latches_with_the_unexpected_force_interlock_on_are_refused(path, value):
    with pytest.raises(ScenarioError) as error:
        load_scenario(DEFAULT_HIL_FILE, "IdealThesis", [(path, value), ("duration", 0.01)], schema=HilScenario)
    assert str(error.value).startswith("rig.interlocks.unexpected_force") and path in str(error.value)
    scenario = load_scenario(DEFAULT_HIL_FILE, "IdealThesis", [(path, value), ("rig.interlocks.unexpected_force", False)], schema=HilScenario)
    assert getattr(scenario.probe, "shaft", None) is not None or scenario.capture is not None


def test_the_quasi_static_probe_is_the_rigs_hardware_and_softens_its_contact():
    """The quasi-static flexible probe (docs/physics.md §10.1) is the rig's probe too: its
    tube in series with the hardware contact; its first impact is softer than the rigid
    probe's on the same ideal rig."""
    from docksim_drake.run.hil_run import HilSim

    peaks = []
    for flexible in (None, {"model": "quasi_static"}):
        scenario = load_scenario(DEFAULT_HIL_FILE, "IdealThesis", [("probe.flexible", flexible), ("duration", 1.12)], schema=HilScenario)
        sim = HilSim(scenario)
        sim.reset(scenario)
        peaks.append(sim.run().rig["contact_force"][:, 12:15])
    rigid, quasi = (float(abs(f).max()) for f in peaks)
    assert rigid > 100.0 and quasi < 0.7 * rigid
