"""Scenario files (README "Scenario files"): loading, overrides, both initial-condition forms, and
one-line errors naming the field (exit code 2, no run folder)."""

import math
import textwrap

import numpy as np
import pytest
from pydrake.math import RollPitchYaw

from docksim_drake.cli.main import main
from docksim_drake.model.scenario import (
    DEFAULT_SCENARIO_FILE,
    Approach,
    ScenarioError,
    WorldPoses,
    initial_probe_in_drogue,
    initial_state,
    load_scenario,
    parse_set,
    scenario_names,
)


def test_named_scenarios_exist_and_load():
    names = scenario_names()
    for required in ("Defaults", "ThesisWorstCase", "HeadOn", "OffNominal"):
        assert required in names
    for name in names:
        load_scenario(name=name)  # Validates too.
    assert isinstance(load_scenario(name="ThesisWorstCase").initial, WorldPoses)
    assert isinstance(load_scenario(name="HeadOn").initial, Approach)
    assert isinstance(load_scenario(name="OffNominal").initial, Approach)


def test_thesis_world_poses_are_the_thesis_tables():
    s = load_scenario(name="ThesisWorstCase")
    c, t = s.initial.chaser, s.initial.target
    X_WC = c.X_W.GetDeterministicValue()
    np.testing.assert_allclose(X_WC.translation(), [-3.0651, -0.3331, 0.0])
    np.testing.assert_allclose(RollPitchYaw(X_WC.rotation()).vector(), [0, 0, math.radians(7.5)], atol=1e-12)
    np.testing.assert_allclose(c.v_B, [0.1, 0, 0])
    np.testing.assert_allclose(
        t.X_W.GetDeterministicValue().rotation().matrix(), RollPitchYaw(0, math.pi, 0).ToRotationMatrix().matrix(), atol=1e-12
    )
    assert (s.chaser.mass, s.target.mass) == (350.0, 759.0)
    assert s.chaser.inertia == [118.0, 96.0, 92.0] and s.target.inertia == [720.0, 791.0, 990.0]


def test_thesis_case_starts_20_mm_before_the_mouth_75_mm_off_axis():
    p_DP = initial_probe_in_drogue(load_scenario(name="ThesisWorstCase")).translation()
    assert p_DP[0] - 0.225 == pytest.approx(0.020, abs=1e-4)
    assert math.hypot(p_DP[1], p_DP[2]) == pytest.approx(0.075, abs=1e-4)


def sets(*items):
    """`--set` arguments as the CLI parses them."""
    return [parse_set(item) for item in items]


def test_approach_form_reproduces_the_thesis_world_poses():
    world = initial_state(load_scenario(name="ThesisWorstCase"))
    s = load_scenario(
        name="Defaults",
        overrides=sets(
            "initial.axial_gap=0.0200135",
            "initial.lateral_offset=[-0.0750497, 0.0]",
            "initial.misalignment_deg=[0, 0, 7.5]",
            "initial.closing_speed=0.1",
        ),
    )
    approach = initial_state(s)
    np.testing.assert_allclose(approach.X_WC.translation(), world.X_WC.translation(), atol=1e-6)
    np.testing.assert_allclose(approach.X_WC.rotation().matrix(), world.X_WC.rotation().matrix(), atol=1e-12)
    np.testing.assert_allclose(approach.v_WC, world.v_WC, atol=1e-15)
    assert approach.X_WT.IsNearlyEqualTo(world.X_WT, 1e-15)


def test_overrides_are_typed():
    s = load_scenario(
        overrides=sets("simulator_config.accuracy=1e-7", "contact.damping=none", "stop_on_docking=false", "chaser.inertia[2]=100")
    )
    assert s.simulator_config.accuracy == 1e-7
    assert s.contact.damping == "none"
    assert s.stop_on_docking is False
    assert s.chaser.inertia == [118.0, 96.0, 100.0]


@pytest.mark.parametrize(
    "overrides, field",
    [
        (["chaser.mass=-1"], "chaser.mass"),
        (["target.mass=0"], "target.mass"),
        (["chaser.inertia=[1, 1, 5]"], "chaser.inertia"),
        (["target.inertia=[-1, 2, 2]"], "target.inertia"),
        (["probe.tip_radius=0.035"], "probe.tip_radius"),
        (["probe.tip_radius=0"], "probe.tip_radius"),
        (["drogue.mouth_radius=0.03"], "drogue.mouth_radius"),
        (["chaser.mass=nan"], "chaser.mass"),
        (["contact.friction=coulomb"], "contact.friction"),
        (["simulator_config.integration_scheme=euler_forward"], "simulator_config.integration_scheme"),
        (["simulator_config.integration_scheme=runge_kutta5"], "simulator_config.integration_scheme"),
        (["initial.chaser.X_W.translation=[-2.918, -0.30, 0]"], "initial"),  # Starts inside the cone wall.
        (["chaser.massx=1"], "chaser.massx"),
        (["duration=soon"], "duration"),
    ],
)
def test_bad_values_name_the_field(overrides, field):
    with pytest.raises(ScenarioError) as e:
        load_scenario(overrides=sets(*overrides))
    assert str(e.value).startswith(f"{field}:")
    assert "\n" not in str(e.value)


def run_cli(capsys, *args):
    code = main(list(args))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.mark.parametrize(
    "body, field",
    [
        ("chaser: {mass: 350.0, colour: yellow}", "Bad.chaser.colour"),
        ("chaser: {mass: -350.0}", "chaser.mass"),
        ("chaser: {inertia: [10.0, 10.0, 30.0]}", "chaser.inertia"),
        ("probe: {tip_radius: 0.040}", "probe.tip_radius"),
        ("initial: !Approach {axial_gap: 0.02, lateral_ofset: [0.0, 0.0]}", "Bad.initial.lateral_ofset"),
        ("initial: !WorldPoses {chaser: {X_W: {translation: [-3, 0, 0]}, v_B: [0.1, 0]}}", "initial.chaser.v_B"),
    ],
)
def test_malformed_scenario_file_exit_2_one_line_no_run_folder(tmp_path, capsys, body, field):
    f = tmp_path / "bad.yaml"
    f.write_text(textwrap.dedent(f"Defaults: {{}}\nBad:\n  {body}\n"))
    out = tmp_path / "run"
    code, stdout, stderr = run_cli(capsys, "numerical", "--scenario-file", str(f), "--scenario", "Bad", "--out", str(out))
    assert code == 2
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith(f"docksim: error: {field}:"), lines[0]
    assert "Traceback" not in stderr
    assert not out.exists()


def test_unknown_scenario_and_missing_file(tmp_path, capsys):
    code, _, err = run_cli(capsys, "numerical", "--scenario", "Nope", "--out", str(tmp_path / "r"))
    assert code == 2 and "--scenario" in err and "ThesisWorstCase" in err
    code, _, err = run_cli(capsys, "numerical", "--scenario-file", str(tmp_path / "none.yaml"))
    assert code == 2 and err.startswith("docksim: error: --scenario-file:")
    assert not (tmp_path / "r").exists()


def test_bad_set_syntax(capsys):
    code, _, err = run_cli(capsys, "numerical", "--set", "chaser.mass")
    assert code == 2 and err.startswith("docksim: error: --set:")


def test_default_file_is_the_checked_in_one():
    assert DEFAULT_SCENARIO_FILE.name == "numerical.yaml" and DEFAULT_SCENARIO_FILE.parent.name == "diagrams"
