"""A HIL run through the library checks what `docksim hil` checks (docs/hil_rig.md,
"Before the run"): a scenario whose commanded path leaves the hexapod's workspace is
refused with the same typed error, by `run_hil` and `HilSession` as by the command line,
before the loop runs."""

from __future__ import annotations

import numpy as np
import pytest

from docksim_drake.cli import main as cli
from docksim_drake.core.resources import data_path
from docksim_drake.model.hil_scenario import load_hil_scenario, stewart_geometry
from docksim_drake.model.scenario import ScenarioError
from docksim_drake.run import hil_session
from docksim_drake.run.hil_run import HilSim
from docksim_drake.run.hil_session import HilSession, run_hil

HIL_FILE = data_path("diagrams", "hil.yaml")
# The thesis case's path needs a stroke of about 0.15 m (docs/hil_rig.md): 0.13 m
# accepts the start (checked at load) and not the path (leg 5 near t = 2.1 s).
SHORT_STROKE = [("rig.hexapod.stroke", 0.13)]


def short_stroke():
    return load_hil_scenario(HIL_FILE, "IdealThesis", SHORT_STROKE)


def test_run_hil_refuses_a_path_outside_the_workspace(monkeypatch):
    ran = []
    monkeypatch.setattr(HilSim, "run", lambda self, *a, **k: ran.append(1))
    with pytest.raises(ScenarioError) as e:
        run_hil(short_stroke(), name="IdealThesis")
    assert str(e.value).startswith("rig.hexapod.stroke: the reference path leaves the hexapod's workspace: leg ")
    assert ran == []  # Refused before the loop.


def test_the_refused_path_really_leaves_the_stroke():
    # Independent of the check: the legs' lengths along the commanded path, from the
    # platform poses, against the stroke's limits.
    scenario = short_stroke()
    session = HilSession(scenario)
    with pytest.raises(ScenarioError):
        session.reset(scenario, "IdealThesis")
    path, _ = hil_session.reference_platform_path(scenario, session.reference.samples)
    geometry = stewart_geometry(scenario)
    l0, stroke = geometry.neutral_leg_length, scenario.rig.hexapod.stroke  # The stops at l0 ± stroke.
    lo, hi = l0 - stroke, l0 + stroke
    base, top = np.asarray(geometry.base_joints), np.asarray(geometry.platform_joints)
    lengths = np.array([[np.linalg.norm(X.multiply(top[i]) - base[i]) for i in range(6)] for X in path])
    assert lengths.max() > hi or lengths.min() < lo
    # ... and the default stroke holds it: the same session runs it.
    default = load_hil_scenario(HIL_FILE, "IdealThesis", [("duration", 0.01)])
    session.reset(default, "IdealThesis", session.reference)
    assert session.warnings == []


def test_the_command_line_prints_the_same_error(tmp_path, capsys):
    out = tmp_path / "run"
    code = cli.main(["hil", "--scenario", "IdealThesis", "--set", "rig.hexapod.stroke=0.13", "--out", str(out), "--no-progress"])
    assert code == 2
    err = capsys.readouterr().err
    assert "rig.hexapod.stroke: the reference path leaves the hexapod's workspace: leg " in err
    assert not out.exists() or not any(p.name == "summary.json" for p in out.iterdir())
