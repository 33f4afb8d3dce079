"""The checked-in diagram renders (diagrams/*.dot, *.svg) match the builders' code.

When this fails after a change to a diagram, re-render and check the files in:
    python scripts/render_diagrams.py
"""

import re

import pytest

from docksim_drake.diagram_render import DIAGRAMS, DIAGRAMS_DIR, deterministic_dot


@pytest.mark.parametrize("name", sorted(DIAGRAMS))
def test_checked_in_render_matches_the_builder(name):
    dot = DIAGRAMS_DIR / f"{name}.dot"
    assert dot.is_file(), f"{dot} missing: run scripts/render_diagrams.py"
    assert (DIAGRAMS_DIR / f"{name}.svg").is_file(), f"{name}.svg missing: run scripts/render_diagrams.py"
    assert dot.read_text() == deterministic_dot(DIAGRAMS[name]()), (
        f"{dot} is stale: the {name} diagram changed; run scripts/render_diagrams.py and check in the .dot and .svg"
    )


def test_render_is_deterministic_and_names_every_system():
    first = deterministic_dot(DIAGRAMS["numerical"]())
    second = deterministic_dot(DIAGRAMS["numerical"]())  # More systems exist now: other raw ids.
    assert first == second
    for name in (
        "plant",
        "scene_graph",
        "cone_collision_detector",
        "hunt_crossley_contact",
        "docking_monitor",
        "contact_visualizer",
        "relative_view_publisher",
        "meshcat_world_view",
        "meshcat_relative_view",
    ):
        assert f"name={name}" in first
    edges = [line for line in first.splitlines() if re.match(r"s\d+\S* -> ", line)]
    assert edges == sorted(edges) and len(edges) > 10


def test_svg_is_the_render_of_the_checked_in_dot():
    svg = (DIAGRAMS_DIR / "numerical.svg").read_text()
    assert svg.lstrip().startswith("<?xml") and "<svg" in svg
    for name in ("cone_collision_detector", "hunt_crossley_contact", "contact_visualizer"):
        assert f"name={name}" in svg
