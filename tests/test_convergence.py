"""The default integrator settings are converged (docs/physics.md, "Integration"): halving `accuracy` and
`max_step_size` moves the docking time and the peak loads by less than 0.5 %."""

import pytest

from docksim_drake.run.numerical_run import summarize
from docksim_drake.run.runner import simulate
from docksim_drake.model.scenario import load_scenario

QUANTITIES = {
    "docking time": lambda s: s["docking_time_s"],
    "chaser peak axial force": lambda s: s["peak_force_N"]["chaser"]["axial"],
    "chaser peak shear force": lambda s: s["peak_force_N"]["chaser"]["shear"],
    "target peak shear force": lambda s: s["peak_force_N"]["target"]["shear"],
    "chaser peak torque": lambda s: s["peak_torque_Nm"]["chaser"]["norm"],
    "max penetration": lambda s: s["max_penetration_m"],
}


def test_defaults_are_converged():
    default = load_scenario(name="ThesisWorstCase")
    config = default.simulator_config
    halved = load_scenario(
        name="ThesisWorstCase",
        overrides=[
            ("simulator_config.accuracy", config.accuracy / 2),
            ("simulator_config.max_step_size", config.max_step_size / 2),
        ],
    )
    a, b = summarize(simulate(default)), summarize(simulate(halved))
    assert a["status"] == b["status"] == "docked"
    for name, get in QUANTITIES.items():
        assert get(b) == pytest.approx(get(a), rel=0.005), name
