"""A whole HIL run of the thesis case on the ideal rig through `docksim hil`, and what it
shows (docs/hil_rig.md): the contact point estimated from the sensor's wrench, the HIL
report, and the Rig view of recording.html in a real headless Chromium."""

import json

import numpy as np
import pytest

from docksim_drake.report.browser import HeadlessChromium, find_chromium
from docksim_drake.cli.main import main
from docksim_drake.physics.geometry import ZONE_NAMES
from docksim_drake.report.hil_report import HIL_FIGURES
from tests.test_visualization import assert_not_blank, read_png

CHROMIUM = find_chromium()
needs_chromium = pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (CI installs Debian's chromium in .ci/run)")

# The rig's objects, under /drake/rig/ (Meshcat scene-tree paths).
RIG_OBJECTS = [
    "hexapod/base/disc",
    *(f"hexapod/legs/leg_{i}/{band}/unit" for i in range(6) for band in ("stroke_lt50", "stroke_lt80", "stroke_ge80")),
    "hexapod/platform/disc",
    "hexapod/platform/probe/rod",
    "hexapod/platform/probe/tip",
    "table/slab",
    "table/sensor/body",
    "table/sensor/triad/x-axis",
    "table/sensor/triad/y-axis",
    "table/sensor/triad/z-axis",
    "table/drogue",
    "measured_wrench/shaft/unit",
    "measured_wrench/head/cone",
    "estimated_contact_point",
]


@pytest.fixture(scope="module")
def ideal_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("ideal_thesis_hil")
    code = main(["hil", "--scenario", "IdealThesis", "--out", str(out), "--no-progress"] + ([] if CHROMIUM else ["--no-preview"]))
    assert code == 0
    return out


def test_the_estimated_contact_point_is_the_true_one_without_noise_and_with_friction(ideal_run):
    summary = json.loads((ideal_run / "summary.json").read_text())
    assert summary["status"] == "docked"
    with np.load(ideal_run / "timeseries.npz") as data:
        force = np.linalg.norm(data["measured_wrench_S"][:, 0:3], axis=1)  # Force first.
        rows = force > 10.0
        estimated, true = data["estimated_contact_point_D"][rows], data["true_contact_point_D"][rows]
        zones = {ZONE_NAMES[z] for z in data["estimated_contact_zone"][rows]}
        friction = data["friction_force"][rows]
        normal = data["normal_force"][rows]
    assert rows.sum() > 100
    assert np.all(np.isfinite(estimated)) and np.all(np.isfinite(true))
    assert np.max(np.linalg.norm(estimated - true, axis=1)) < 1e-6
    assert {"cone", "cylinder_lip", "cylinder"} <= zones
    assert np.max(friction / normal) > 0.09  # The forces are far from normal to the surface.
    error = summary["hil"]["contact_point_error_m"]
    assert error["max"] < 1e-6 and error["samples"] >= rows.sum() - 5


def test_docksim_report_on_a_hil_run_folder(ideal_run, capsys):
    assert main(["report", str(ideal_run)]) == 0
    page = (ideal_run / "report.html").read_text()
    assert "<h2>HIL rig</h2>" in page
    # The report leads with the verdict: the first section, before the numerical summary.
    assert page.index("<h2>1. HIL verdict</h2>") < page.index("<h2>2. Summary</h2>")
    assert "REPRODUCED" in page and 'id="hil_impacts"' in page
    assert (ideal_run / "plots" / "hil_impacts.png").stat().st_size > 5000
    for name in HIL_FIGURES:
        if name == "hil_lateness":  # An unpaced run has no lateness to draw: no empty figure.
            assert f'id="{name}"' not in page and not (ideal_run / "plots" / f"{name}.png").exists()
            continue
        assert f'id="{name}"' in page and (ideal_run / "plots" / f"{name}.png").stat().st_size > 5000, name
    assert 'id="contact_trajectory"' in page  # The numerical figures too, from the simulated spacecraft.
    assert "report in" in capsys.readouterr().out


@needs_chromium
def test_rig_view_in_headless_chromium(ideal_run):
    """The Rig view holds the named rig objects, is the page's default, and the page's own
    view bar switches to the spacecraft views and back, changing what is drawn."""
    assert (ideal_run / "preview.png").is_file()
    assert_not_blank(read_png((ideal_run / "preview.png").read_bytes()))
    with HeadlessChromium(width=640, height=480) as browser:
        browser.open(ideal_run / "recording.html")
        browser.wait_for("window.docksim && window.docksim.ready")
        paths = set(
            browser.evaluate(
                """(function walk(node, path, out) {
                     out.push(path);
                     for (const name in node.children) { walk(node.children[name], path + "/" + name, out); }
                     return out;
                   })(viewer.scene_tree, "", [])"""
            )
        )
        for sub in RIG_OBJECTS:
            assert f"/drake/rig/{sub}" in paths, sub
        assert "/drake/world/bodies/chaser/chaser/chaser/chaser_body" in paths

        def visible(view):
            return browser.evaluate(f"viewer.scene_tree.children.drake.children[{view!r}].object.visible")

        def frame():
            browser.evaluate("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
            return read_png(browser.screenshot()).astype(int)

        assert browser.evaluate("docksim.view") == "rig" and visible("rig") and not visible("world")
        browser.evaluate("docksim.seek(1.2)")
        rig = frame()
        browser.evaluate("document.querySelector('#docksim-bar button[data-view=world]').click()")
        assert browser.evaluate("docksim.view") == "world" and visible("world") and not visible("rig")
        world = frame()
        browser.evaluate("document.querySelector('#docksim-bar button[data-view=rig]').click()")
        assert visible("rig") and not visible("world") and not visible("relative")
        again = frame()
        assert not [m for m in browser.console if m.startswith("exception")], browser.console
    changed = np.mean(np.abs(rig[..., :3] - world[..., :3]).max(axis=2) > 40)
    assert changed > 0.05, changed  # Switching views changes what is drawn ...
    assert np.mean(np.abs(rig[..., :3] - again[..., :3]).max(axis=2) > 40) < 0.01  # ... and back.
