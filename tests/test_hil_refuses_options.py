"""The options of docs/physics.md §10 but the drogue mount are the numerical diagram's:
a HIL scenario with any of them is refused by name when it is loaded, not run as if it
had none (the mount is the rig's hardware: tests/test_hardware_mount.py)."""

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
