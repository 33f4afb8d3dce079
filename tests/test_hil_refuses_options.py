"""The options of docs/physics.md §10 but the drogue mount and the quasi-static probe
are the numerical diagram's: a HIL scenario with any of them is refused by name when it
is loaded, not run as if it had none (the mount is the rig's hardware:
tests/test_hardware_mount.py; the quasi-static probe too: below)."""

import pytest

from docksim_drake.model.hil_scenario import DEFAULT_HIL_FILE, HilScenario
from docksim_drake.model.scenario import load_scenario
from docksim_drake.core.typed_yaml import ScenarioError


@pytest.mark.parametrize(
    "path, value",
    [("probe.flexible", {}), ("probe.shaft", {"radius": 0.02}), ("capture", {})],
)
def test_hil_refuses(path, value):
    with pytest.raises(ScenarioError) as error:
        load_scenario(DEFAULT_HIL_FILE, "IdealThesis", [(path, value), ("duration", 0.01)], schema=HilScenario)
    assert str(error.value).startswith(path) and "numerical diagram" in str(error.value)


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
