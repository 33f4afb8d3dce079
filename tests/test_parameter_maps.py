"""One scenario-to-parameters map per diagram (docs/architecture.md §6): a reset
derives the scenario's values (the drogue profile, the contact stiffness, the lab
frames) once, and writes every system's record from them.  Counted with a profiler
hook on the functions' code objects, so a call through any import counts."""

from __future__ import annotations

import sys
from collections import Counter
from contextlib import contextmanager

import pytest

from docksim_drake.core.resources import data_path
from docksim_drake.model import scenario as scenario_module
from docksim_drake.model.hil_scenario import LabFrames, load_hil_scenario
from docksim_drake.model.scenario import load_scenario
from docksim_drake.run.hil_run import HilSim
from docksim_drake.run.runner import DockingSim

WATCHED = {
    scenario_module.drogue_profile.__code__: "drogue_profile",
    scenario_module.contact_stiffness.__code__: "contact_stiffness",
}


@contextmanager
def counting(watched: dict):
    calls = Counter()

    def profile(frame, event, arg):
        if event == "call" and frame.f_code in watched:
            calls[watched[frame.f_code]] += 1

    previous = sys.getprofile()
    sys.setprofile(profile)
    try:
        yield calls
    finally:
        sys.setprofile(previous)


def test_counting_sees_a_call():
    # The counter itself: one direct call is one count.
    scenario = load_scenario(data_path("diagrams", "numerical.yaml"), "ThesisWorstCase")
    with counting(WATCHED) as calls:
        scenario_module.drogue_profile(scenario)
    assert calls == {"drogue_profile": 1}


def test_a_numerical_reset_derives_the_profile_and_the_stiffness_once():
    scenario = load_scenario(data_path("diagrams", "numerical.yaml"), "ThesisWorstCase")
    sim = DockingSim(scenario)
    with counting(WATCHED) as calls:
        sim.reset(scenario, "ThesisWorstCase")
    assert calls == {"drogue_profile": 1, "contact_stiffness": 1}


@pytest.mark.parametrize("name", ["ShaftStrike", "HeadOnCapture", "CompliantMountThesis"])
def test_a_numerical_reset_with_the_extensions_derives_them_once(name):
    scenario = load_scenario(data_path("diagrams", "numerical.yaml"), name)
    sim = DockingSim(scenario)
    with counting(WATCHED) as calls:
        sim.reset(scenario, name)
    assert calls == {"drogue_profile": 1, "contact_stiffness": 1}


HIL_WATCHED = {**WATCHED, LabFrames.__init__.__code__: "LabFrames"}


@pytest.mark.parametrize("name, loop", [("IdealThesis", "fused"), ("DefaultThesis", "fused"), ("DefaultThesis", "modular"),
                                        ("CompensatedThesis", "modular")])  # fmt: skip
def test_a_hil_reset_derives_the_lab_frames_and_the_profile_once(name, loop):
    scenario = load_hil_scenario(data_path("diagrams", "hil.yaml"), name, [("rig.loop", loop)])
    sim = HilSim(scenario)
    with counting(HIL_WATCHED) as calls:
        sim.reset(scenario, name)
    assert calls == {"LabFrames": 1, "drogue_profile": 1, "contact_stiffness": 1}
    # ... and the run's results read those frames, not new ones.
    assert sim.parameters.frames is not None


def test_the_hexapod_section_maps_onto_the_platforms_parameters_with_one_set_of_defaults():
    from docksim_drake.model.hil_scenario import HilScenario, stewart_parameters
    from docksim_drake.systems.stewart_platform import StewartParameters

    assert stewart_parameters(HilScenario()) == StewartParameters()


def test_what_a_reset_writes_is_what_the_systems_read_back():
    import numpy as np

    from docksim_drake.model.hil_parameters import hil_parameters
    from docksim_drake.model.numerical_diagram import numerical_parameters

    scenario = load_scenario(data_path("diagrams", "numerical.yaml"), "OffNominal")
    sim = DockingSim(scenario)
    sim.reset(scenario, "OffNominal")
    expected = numerical_parameters(scenario)
    got = sim.contact.GetParams(sim.contact.GetMyContextFromRoot(sim.context))
    assert got._replace(X_BD=None) == expected.contact._replace(X_BD=None)
    np.testing.assert_allclose(got.X_BD.GetAsMatrix4(), expected.contact.X_BD.GetAsMatrix4(), rtol=0, atol=1e-15)
    assert sim.monitor.GetParams(sim.monitor.GetMyContextFromRoot(sim.context)) == expected.monitor

    hil = load_hil_scenario(data_path("diagrams", "hil.yaml"), "DefaultThesis", [("rig.loop", "modular")])
    rig = HilSim(hil)
    rig.reset(hil, "DefaultThesis")
    p, b = hil_parameters(hil), rig.built
    assert b.stewart.GetParams(b.stewart.GetMyContextFromRoot(rig.context)) == p.stewart
    np.testing.assert_array_equal(b.interlock.GetParams(b.interlock.GetMyContextFromRoot(rig.context)), p.interlock)
    table = b.force_torque_table
    np.testing.assert_array_equal(table.GetParams(table.GetMyContextFromRoot(rig.context)), hil.rig.sensor.bias)
    np.testing.assert_array_equal(b.applier.GetParams(b.applier.GetMyContextFromRoot(rig.context)), p.X_TS)
