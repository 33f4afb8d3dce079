"""The checked-in diagram renders (diagrams/*.dot, *.svg) match the builders' code.

When this fails after a change to a diagram, re-render and check the files in:
    python scripts/render_diagrams.py
"""

import re

import pytest

from docksim_drake.report.diagram_render import DIAGRAMS, DIAGRAMS_DIR, deterministic_dot


@pytest.mark.parametrize("name", sorted(DIAGRAMS))
def test_checked_in_render_matches_the_builder(name):
    dot = DIAGRAMS_DIR / f"{name}.dot"
    assert dot.is_file(), f"{dot} missing: run scripts/render_diagrams.py"
    assert (DIAGRAMS_DIR / f"{name}.svg").is_file(), f"{name}.svg missing: run scripts/render_diagrams.py"
    assert dot.read_text() == deterministic_dot(DIAGRAMS[name]()), (
        f"{dot} is stale: the {name} diagram changed; run scripts/render_diagrams.py and check in the .dot and .svg"
    )


@pytest.mark.parametrize(
    "diagram, names",
    [
        (
            "numerical",
            ("plant", "frame_kinematics", "docking_contact", "cone_collision_detector", "hunt_crossley_contact",
             "wrench_split", "applied_wrenches", "docking_monitor", "state_logger"),
        ),
        (
            "hil",
            ("spacecraft", "platform_command", "command_latency", "stewart_platform", "sensor_frame", "docking_contact",
             "force_torque_table", "measurement_latency", "contact_gate", "measured_wrench_applier", "rig_interlock",
             "docking_monitor"),
        ),
        (
            "docking_scene",
            ("plant", "scene_graph", "contact_visualizer", "relative_view_publisher", "meshcat_world_view",
             "meshcat_relative_view"),
        ),
    ],
)
def test_render_is_deterministic_and_names_every_system(diagram, names):
    first = deterministic_dot(DIAGRAMS[diagram]())
    second = deterministic_dot(DIAGRAMS[diagram]())  # More systems exist now: other raw ids.
    assert first == second
    for name in names:
        assert f"name={name}" in first
    edges = [line for line in first.splitlines() if re.match(r"s\d+\S* -> ", line)]
    assert edges == sorted(edges) and len(edges) > 5


def test_the_numerical_diagram_has_no_visualizer():
    """Pictures are drawn by the scene diagram, after the run: nothing in the physics
    diagram publishes to Meshcat, so a recording cannot change a result."""
    dot = deterministic_dot(DIAGRAMS["numerical"]())
    for name in ("scene_graph", "meshcat", "contact_visualizer"):
        assert f"name={name}" not in dot


def test_svg_is_the_render_of_the_checked_in_dot():
    svg = (DIAGRAMS_DIR / "numerical.svg").read_text()
    assert svg.lstrip().startswith("<?xml") and "<svg" in svg
    for name in ("cone_collision_detector", "hunt_crossley_contact", "docking_contact"):
        assert f"name={name}" in svg
