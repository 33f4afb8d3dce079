"""Meshcat visualization (README "Seeing a run"): the systems at Calc level with a
recording fake Meshcat, the replay of a finished run, the saved page and its preview,
`docksim view`, and a real headless Chromium opening recording.html from disk (skipped
only when chromium is not installed)."""

import struct
import threading
import urllib.request
import zlib

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RollPitchYaw

from docksim_drake.report.browser import HeadlessChromium, find_chromium
from docksim_drake.cli.main import main
from docksim_drake.run.numerical_run import summarize
from docksim_drake.physics.relative_kinematics import CONTACT_GEOMETRY
from docksim_drake.run.runner import simulate
from docksim_drake.model.scenario import X_CP, load_scenario
from docksim_drake.systems.contact_visualizer import (
    IMPACT,
    ContactView,
    ContactVisualizer,
    force_arrow,
    held_force_history,
    no_held_force,
    trail_index,
    update_held_force,
)
from docksim_drake.systems.relative_view import RelativeViewPublisher, relative_view_pose
from docksim_drake.report.visualization import (
    FORCE_ARROW_SCALE,
    PUBLISH_PERIOD,
    RECORDING_FPS,
    StartLocalMeshcat,
    preview_time,
    serve_run,
    write_run_visualization,
)

CHROMIUM = find_chromium()
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None, reason="chromium is not installed (CI installs Debian's chromium in .ci/run)"
)

# The objects the viewer must show, under /drake/<view>/ (Meshcat scene-tree paths).
SCENE_OBJECTS = {
    "chaser": "bodies/chaser/chaser/chaser/chaser_body",
    "target": "bodies/target/target/target/target_body",
    "probe rod": "bodies/chaser/chaser/chaser/probe_rod",
    "probe tip": "bodies/chaser/chaser/chaser/probe_tip",
    "drogue": "bodies/target/target/target/drogue",
    "contact marker": "contact/contact_point",
    "force arrow": "contact/contact_force",
    "triad F1": "bodies/chaser/chaser/_frames/chaser/x-axis",
    "triad F2": "bodies/chaser/chaser/_frames/probe_base/y-axis",
    "triad F3": "bodies/chaser/chaser/_frames/probe_tip/z-axis",
    "triad F4": "bodies/target/target/_frames/target/x-axis",
    "triad F5": "bodies/target/target/_frames/drogue_base/x-axis",
}
VIEW_ROOTS = {"world": "world", "relative": "relative/scene"}


def read_png(data: bytes) -> np.ndarray:
    """(H, W, channels) uint8 of an 8-bit RGB/RGBA non-interlaced PNG."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, chunks, header = 8, [], None
    while pos < len(data):
        (length,), kind = struct.unpack(">I", data[pos : pos + 4]), data[pos + 4 : pos + 8]
        body = data[pos + 8 : pos + 8 + length]
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            chunks.append(body)
        pos += 12 + length
    width, height, depth, color, _, _, interlace = header
    assert depth == 8 and color in (2, 6) and interlace == 0, header
    channels = 3 if color == 2 else 4
    raw = zlib.decompress(b"".join(chunks))
    stride = width * channels
    out = np.zeros((height, stride), dtype=np.int32)
    previous = np.zeros(stride, dtype=np.int32)
    for y in range(height):
        kind = raw[y * (stride + 1)]
        line = np.frombuffer(raw, np.uint8, stride, y * (stride + 1) + 1).astype(np.int32)
        if kind == 0:
            cur = line
        elif kind == 2:
            cur = (line + previous) & 0xFF
        else:  # Sub (1), Average (3), Paeth (4) depend on the pixel to the left.
            cur = np.zeros(stride, dtype=np.int32)
            for x in range(stride):
                a = cur[x - channels] if x >= channels else 0
                b = previous[x]
                c = previous[x - channels] if x >= channels else 0
                if kind == 1:
                    pred = a
                elif kind == 3:
                    pred = (a + b) // 2
                else:
                    p = a + b - c
                    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                    pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                cur[x] = (line[x] + pred) & 0xFF
        out[y] = cur
        previous = cur
    return out.reshape(height, width, channels).astype(np.uint8)


def color_fractions(image: np.ndarray) -> dict:
    """Fractions of the pixels that are chaser yellow, target green, drogue blue-grey
    and arrow orange."""
    rgb = image[..., :3].astype(float) / 255.0
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return {
        "yellow": float(np.mean((r > 0.55) & (g > 0.45) & (b < 0.35) & (r - g < 0.35))),
        "green": float(np.mean((g > r + 0.2) & (g > b + 0.2))),
        "drogue": float(np.mean((b > r + 0.06) & (b > g + 0.02) & (b > 0.5))),
        "orange": float(np.mean((r > 0.8) & (g > 0.3) & (g < 0.7) & (b < 0.25))),
    }


def assert_not_blank(image: np.ndarray) -> None:
    assert image.shape[0] > 100 and image.shape[1] > 100
    assert float(image[..., :3].astype(float).std()) > 10.0  # Not one flat colour.


# ---------------------------------------------------------------------------
# Pure functions.


def test_force_arrow_points_along_the_force_and_scales_with_it():
    p_WC, F_W = np.array([0.1, -0.2, 0.3]), np.array([0.0, -3000.0, 4000.0])
    X_WA, length = force_arrow(p_WC, F_W, FORCE_ARROW_SCALE)
    assert np.allclose(X_WA.translation(), p_WC)
    assert np.allclose(X_WA.rotation().matrix()[:, 2], F_W / 5000.0)
    assert length == pytest.approx(5000.0 * FORCE_ARROW_SCALE)
    assert force_arrow(p_WC, np.zeros(3), FORCE_ARROW_SCALE) is None
    assert force_arrow(p_WC, np.array([np.nan, 0.0, 0.0]), FORCE_ARROW_SCALE) is None


def test_held_force_keeps_the_peak_of_an_impact_and_restarts_with_the_next():
    held = np.zeros(10)
    held[IMPACT.peak_time] = held[IMPACT.last_contact_time] = -1e30
    p1, p2 = np.array([1.0, 0.0, 0.0]), np.array([2.0, 0.0, 0.0])
    held = update_held_force(held, 1.000, True, np.array([0.0, 100.0, 0.0]), p1, refresh=0.05)
    held = update_held_force(held, 1.002, True, np.array([0.0, 900.0, 0.0]), p2, refresh=0.05)
    held = update_held_force(held, 1.004, True, np.array([0.0, 200.0, 0.0]), p1, refresh=0.05)
    assert held[IMPACT.peak] == pytest.approx(900.0)
    assert np.allclose(held[IMPACT.p_WC], p2) and held[IMPACT.peak_time] == pytest.approx(1.002)
    held = update_held_force(held, 1.010, False, np.zeros(3), p1, refresh=0.05)
    assert held[IMPACT.in_contact] == 0.0 and held[IMPACT.last_contact_time] == pytest.approx(1.004)
    assert held[IMPACT.peak] == pytest.approx(900.0)  # Still shown after the impact.
    held = update_held_force(held, 1.100, True, np.array([50.0, 0.0, 0.0]), p1, refresh=0.05)
    assert held[IMPACT.peak] == pytest.approx(50.0)  # A new impact starts afresh.
    held = update_held_force(held, 1.200, True, np.array([10.0, 0.0, 0.0]), p1, refresh=0.05)
    assert held[IMPACT.peak] == pytest.approx(10.0)  # A long contact is followed.


def test_held_force_history_is_the_per_step_update():
    t = np.array([0.0, 1.0, 1.002, 1.2])
    contact = np.array([False, True, True, False])
    F = np.array([[0.0, 0, 0], [0, 100.0, 0], [0, 900.0, 0], [0, 0, 0]])
    p = np.arange(12.0).reshape(4, 3)
    history = held_force_history(t, contact, F, p, refresh=0.05)
    held = no_held_force()
    for k in range(4):
        held = update_held_force(held, t[k], contact[k], F[k], p[k], refresh=0.05)
        np.testing.assert_array_equal(history[k], held)
    assert history[-1][IMPACT.peak] == 900.0


def test_trail_index_places_a_point_every_stride_publishes():
    placed = [trail_index(n * PUBLISH_PERIOD, PUBLISH_PERIOD, 4) for n in range(10)]
    assert placed == [0, None, None, None, 1, None, None, None, 2, None]
    assert trail_index(0.5 * PUBLISH_PERIOD, PUBLISH_PERIOD, 4) is None


def test_relative_view_pose_holds_the_target_at_its_initial_pose():
    X_WT0 = RigidTransform(RollPitchYaw(0.0, np.pi, 0.0), [0.0, 0.0, 0.0])
    X_WT = RigidTransform(RollPitchYaw(0.1, np.pi - 0.2, 0.05), [0.03, -0.02, 0.01])
    X_VW = relative_view_pose(X_WT0, X_WT)
    assert np.allclose((X_VW @ X_WT).GetAsMatrix4(), X_WT0.GetAsMatrix4())
    assert np.allclose(relative_view_pose(X_WT0, X_WT0).GetAsMatrix4(), np.eye(4))


# ---------------------------------------------------------------------------
# The systems, at Calc level, with a fake Meshcat that records every call.


class FakeMeshcat:
    def __init__(self):
        self.objects, self.transforms, self.properties, self.deleted = {}, [], [], []

    def SetObject(self, path, shape, rgba=None):
        self.objects[path] = shape

    def SetTransform(self, path, X, time_in_recording=None):
        self.transforms.append((path, RigidTransform(X), time_in_recording))

    def SetProperty(self, path, name, value, time_in_recording=None):
        self.properties.append((path, name, value, time_in_recording))

    def Delete(self, path):
        self.deleted.append(path)

    def last_transform(self, path):
        return [X for p, X, _ in self.transforms if p == path][-1]

    def last_property(self, path, name):
        return [v for p, n, v, _ in self.properties if p == path and n == name][-1]


X_WT0 = RigidTransform(RollPitchYaw(0.0, np.pi, 0.0), [0.0, 0.0, 0.0])
X_WC0 = RigidTransform(RollPitchYaw(0.0, 0.0, 0.13), [-3.0, -0.33, 0.0])


def poses(X_WC, X_WT):
    return AbstractValue.Make([RigidTransform(), X_WC, X_WT])


def test_relative_view_publisher_latches_the_initial_target_pose():
    meshcat = FakeMeshcat()
    system = RelativeViewPublisher(meshcat, target_body_index=2, path="relative/scene", publish_period=PUBLISH_PERIOD)
    context = system.CreateDefaultContext()
    port = system.get_body_poses_input_port()
    port.FixValue(context, poses(X_WC0, X_WT0))
    system.ExecuteInitializationEvents(context)
    X_WT = RigidTransform(RollPitchYaw(0.0, np.pi - 0.1, 0.02), [0.05, 0.01, 0.0])
    port.FixValue(context, poses(X_WC0, X_WT))
    context.SetTime(0.5)
    system.ForcedPublish(context)
    path, X_VW, t = meshcat.transforms[-1]
    assert path == "relative/scene" and t == 0.5
    assert np.allclose((X_VW @ X_WT).GetAsMatrix4(), X_WT0.GetAsMatrix4())
    assert np.allclose(system.initial_target_pose(context).GetAsMatrix4(), X_WT0.GetAsMatrix4())


def contact_visualizer(meshcat):
    system = ContactVisualizer(
        meshcat,
        chaser_body_index=1,
        target_body_index=2,
        p_CP=X_CP(load_scenario()).translation(),
        views=(ContactView("world/contact"), ContactView("relative/scene/contact", trail_in_target=True)),
        publish_period=PUBLISH_PERIOD,
        force_scale=FORCE_ARROW_SCALE,
        hold=0.3,
        trail_stride=4,
        trail_points=10,
    )
    return system, system.CreateDefaultContext()


def fix_inputs(system, context, p_WC, held=None, X_WC=X_WC0, X_WT=X_WT0):
    g = np.zeros(CONTACT_GEOMETRY.size)
    g[CONTACT_GEOMETRY["p_WC"]] = p_WC
    system.get_contact_geometry_input_port().FixValue(context, g)
    system.get_held_force_input_port().FixValue(context, no_held_force() if held is None else held)
    system.get_body_poses_input_port().FixValue(context, poses(X_WC, X_WT))


def test_contact_visualizer_creates_its_objects_in_every_view():
    meshcat = FakeMeshcat()
    system, context = contact_visualizer(meshcat)
    fix_inputs(system, context, [-1.0, 0.05, 0.0])
    system.ExecuteInitializationEvents(context)
    for view in ("world/contact", "relative/scene/contact"):
        assert f"{view}/contact_point" in meshcat.objects
        assert f"{view}/contact_force/shaft/unit" in meshcat.objects
        assert f"{view}/contact_force/head/cone" in meshcat.objects
        assert meshcat.last_property(f"{view}/contact_force", "visible") is False


def test_contact_visualizer_draws_the_held_impact_force_on_the_drogue():
    meshcat = FakeMeshcat()
    system, context = contact_visualizer(meshcat)
    p_WC, F_W = np.array([-1.0, 0.05, 0.0]), np.array([300.0, -3000.0, 0.0])
    fix_inputs(system, context, p_WC)
    system.ExecuteInitializationEvents(context)
    # In contact at t = 1 s, and apart again at the next frames: the held force.
    t = np.array([1.0, 1.0 + 4 * PUBLISH_PERIOD])
    held = held_force_history(t, np.array([True, False]), np.array([F_W, np.zeros(3)]), np.array([p_WC, [-1.0, 0.0, 0.02]]), 0.05)
    fix_inputs(system, context, [-1.0, 0.0, 0.02], held[-1])
    context.SetTime(t[-1])
    system.ForcedPublish(context)
    for view in ("world/contact", "relative/scene/contact"):
        arrow = f"{view}/contact_force"
        assert meshcat.last_property(arrow, "visible") is True
        X_WA = meshcat.last_transform(arrow)
        assert np.allclose(X_WA.translation(), p_WC)
        assert np.allclose(X_WA.rotation().matrix()[:, 2], -F_W / np.linalg.norm(F_W))  # On the drogue.
        length = np.linalg.norm(F_W) * FORCE_ARROW_SCALE
        assert meshcat.last_property(f"{arrow}/shaft", "scale") == pytest.approx([1.0, 1.0, length])
        assert np.allclose(meshcat.last_transform(f"{arrow}/head").translation(), [0.0, 0.0, length])
        # The marker follows the closest point now, not the held one.
        assert np.allclose(meshcat.last_transform(f"{view}/contact_point").translation(), [-1.0, 0.0, 0.02])
    context.SetTime(1.5)  # Past the hold.
    system.ForcedPublish(context)
    assert meshcat.last_property("world/contact/contact_force", "visible") is False


def test_contact_visualizer_trail_is_fixed_in_w_or_in_the_target():
    meshcat = FakeMeshcat()
    system, context = contact_visualizer(meshcat)
    X_WT = RigidTransform(RollPitchYaw(0.0, np.pi, 0.1), [0.2, 0.1, 0.0])
    fix_inputs(system, context, [-1.0, 0.05, 0.0], X_WT=X_WT)
    system.ExecuteInitializationEvents(context)
    context.SetTime(8 * PUBLISH_PERIOD)  # Trail point 2.
    system.ForcedPublish(context)
    p_WP = X_WC0 @ X_CP(load_scenario()).translation()
    world = "world/contact/probe_tip_trail/tip_0002"
    relative = "relative/scene/contact/probe_tip_trail/tip_0002"
    assert world in meshcat.objects and relative in meshcat.objects
    assert np.allclose(meshcat.last_transform(world).translation(), p_WP)
    assert np.allclose(meshcat.last_transform(relative).translation(), X_WT.inverse() @ p_WP)
    assert np.allclose(
        meshcat.last_transform("relative/scene/contact/probe_tip_trail").GetAsMatrix4(), X_WT.GetAsMatrix4()
    )
    # Hidden from the start of the recording until placed.
    shown = [(v, t) for p, n, v, t in meshcat.properties if p == world and n == "visible"]
    assert shown == [(False, 0.0), (True, 8 * PUBLISH_PERIOD)]
    context.SetTime(9 * PUBLISH_PERIOD)  # Not a trail instant: nothing new.
    before = len(meshcat.objects)
    system.ForcedPublish(context)
    assert len(meshcat.objects) == before


# ---------------------------------------------------------------------------
# A real run: recording.html, preview.png, docksim view, and the browser.


@pytest.fixture(scope="module")
def thesis_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("thesis_run")
    meshcat = StartLocalMeshcat(quiet=True)
    run = simulate(load_scenario(), "ThesisWorstCase")
    summary = summarize(run)
    line = write_run_visualization(meshcat, run, summary, out, preview=CHROMIUM is not None)
    return {"out": out, "run": run, "summary": summary, "line": line, "meshcat": meshcat}


def test_run_writes_a_standalone_recording(thesis_run):
    out = thesis_run["out"]
    page = (out / "recording.html").read_text()
    assert page.lstrip().lower().startswith("<!doctype html") or page.lstrip().startswith("<html")
    assert 'src="http' not in page and "src='http" not in page  # Offline: nothing to fetch.
    assert "window.docksim" in page and 'data-view="relative"' in page
    assert thesis_run["line"].startswith("recording.html (")
    assert not list(out.glob(".*.tmp"))  # Written atomically.


def test_preview_is_skipped_with_a_reason_without_chromium(thesis_run, tmp_path, monkeypatch):
    monkeypatch.setenv("DOCKSIM_CHROMIUM", str(tmp_path / "no-such-browser"))
    line = write_run_visualization(thesis_run["meshcat"], thesis_run["run"], thesis_run["summary"], tmp_path)
    assert "preview.png skipped: chromium not found" in line
    assert (tmp_path / "recording.html").is_file() and not (tmp_path / "preview.png").exists()


def test_preview_time_is_a_recorded_frame_after_the_peak_force(thesis_run):
    samples = thesis_run["run"].samples
    t = preview_time(samples)
    t_peak = samples["t"][np.argmax(samples["normal_force"])]
    assert t_peak < t <= t_peak + 3.0 / RECORDING_FPS
    assert t * RECORDING_FPS == pytest.approx(round(t * RECORDING_FPS))


def test_docksim_view_serves_the_run_folder(thesis_run):
    server = serve_run(thesis_run["out"])
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        host, port = server.server_address[:2]
        assert host == "127.0.0.1"
        with urllib.request.urlopen(f"http://{host}:{port}/recording.html", timeout=10) as response:
            assert response.status == 200
            assert b"window.docksim" in response.read()
    finally:
        server.shutdown()
        server.server_close()
        thread.join(timeout=5)


def test_docksim_view_rejects_a_folder_without_recording(tmp_path, capsys):
    assert main(["view", str(tmp_path)]) == 2
    assert "no recording.html" in capsys.readouterr().err


def test_numerical_cli_writes_the_recording(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["numerical", "--out", str(out), "--no-progress", "--no-report", "--no-preview", "--set", "duration=0.3"])
    assert code == 0
    assert (out / "recording.html").is_file() and not (out / "preview.png").exists()
    assert "preview.png skipped: --no-preview" in capsys.readouterr().err


@needs_chromium
def test_preview_png_is_not_blank_and_shows_the_docking(thesis_run):
    image = read_png((thesis_run["out"] / "preview.png").read_bytes())
    assert_not_blank(image)
    colors = color_fractions(image)
    assert colors["yellow"] > 0.005 and colors["green"] > 0.05, colors  # Chaser, target.
    assert colors["drogue"] > 0.01 and colors["orange"] > 0.0002, colors  # Drogue close-up, force arrow.


@needs_chromium
def test_recording_in_headless_chromium(thesis_run):
    """Opens recording.html from disk: the scene tree holds the named objects in both
    views, the relative view is hidden until switched to, the animation spans the run,
    the arrow and the trail animate, and the screenshot is not blank."""
    page = thesis_run["out"] / "recording.html"
    sim_time = thesis_run["summary"]["sim_time_s"]
    t_show = preview_time(thesis_run["run"].samples)
    with HeadlessChromium(width=900, height=600) as browser:
        browser.open(page)
        browser.wait_for("window.docksim && window.docksim.ready")
        # Every path of the scene tree, walked without creating nodes.
        paths = set(
            browser.evaluate(
                """(function walk(node, path, out) {
                     out.push(path);
                     for (const name in node.children) { walk(node.children[name], path + "/" + name, out); }
                     return out;
                   })(viewer.scene_tree, "", [])"""
            )
        )
        for view, root in VIEW_ROOTS.items():
            for label, sub in SCENE_OBJECTS.items():
                assert f"/drake/{root}/{sub}" in paths, f"{label} missing from the {view} view"
            assert any(p.startswith(f"/drake/{root}/contact/probe_tip_trail/tip_") for p in paths)

        def visible(path):
            return browser.evaluate(
                "(function (p) { let n = viewer.scene_tree; for (const k of p.split('/').slice(1)) {"
                " n = n.children[k]; if (!n) return null; } return n.object.visible; })"
                f"({path!r})"
            )

        def trail_shown(t):
            browser.evaluate(f"docksim.seek({t})")
            return browser.evaluate(
                "Object.values(viewer.scene_tree.children.drake.children.world.children.contact"
                ".children.probe_tip_trail.children).filter(n => n.object.visible).length"
            )

        assert visible("/drake/world") is True and visible("/drake/relative") is False
        assert browser.evaluate("viewer.animator.duration") == pytest.approx(sim_time, abs=2.0 / RECORDING_FPS)
        assert 0 < trail_shown(0.5) < trail_shown(2.0)
        browser.evaluate("docksim.seek(0.5)")  # Before the first contact.
        assert visible("/drake/world/contact/contact_force") is False
        browser.evaluate("docksim.showView('world'); docksim.setCamera('wide')")
        browser.evaluate(f"docksim.seek({t_show})")
        assert visible("/drake/world/contact/contact_force") is True
        browser.evaluate("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
        world = read_png(browser.screenshot())
        browser.evaluate("docksim.showView('relative'); docksim.setCamera('closeup')")
        assert visible("/drake/world") is False and visible("/drake/relative") is True
        browser.evaluate("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
        relative = read_png(browser.screenshot())
        assert not [m for m in browser.console if m.startswith("exception")], browser.console
    assert_not_blank(world)
    colors = color_fractions(world)
    assert colors["yellow"] > 0.005 and colors["green"] > 0.02, colors
    assert_not_blank(relative)
    assert color_fractions(relative)["drogue"] > 0.01


def test_long_runs_are_recorded_at_fewer_frames_per_second():
    from docksim_drake.report.visualization import MAX_RECORDING_FRAMES, recording_period

    assert recording_period(10.0) == PUBLISH_PERIOD
    for duration in (60.0, 61.0, 1000.0, 1e4):
        period = recording_period(duration)
        assert duration / period <= MAX_RECORDING_FRAMES
        assert period / PUBLISH_PERIOD == pytest.approx(round(period / PUBLISH_PERIOD))  # Whole frames of 1/64 s.
