"""Meshcat visualization of a docking run (docs/architecture.md, "Pictures"; thesis
Chapter 4).

The scene has two views, each a Meshcat sub-tree:

* ``/drake/world`` — the world view (thesis Fig. 4.2): the bodies as they move in W.
* ``/drake/relative`` — the relative view (thesis Fig. 4.3, right): the same scene
  re-posed every frame so that the target stays at its initial pose, as the HIL rig
  sees it (its reaction table does not move).  Hidden by default.

Each view holds the bodies (a MeshcatVisualizer: cubes, probe, drogue, triads at
F1–F5), the contact point, the contact-force arrow and the probe-tip trail (a
ContactVisualizer); in the relative view the trail is fixed to the target (the tip's
path in the drogue).  `MakeDockingScene` builds all of it as a diagram of its own,
apart from the physics: `record_run` replays a finished run into it frame by frame,
`LiveView` draws a running one from the runner's step hook; neither can change a
result.  `write_recording` saves the recording as a standalone page (Meshcat's StaticHtml plus
a small bar to switch views and cameras, and URL options ``?view=``, ``?camera=``,
``?t=``); `write_preview` screenshots it with headless Chromium; `serve_run` serves a
run folder on localhost.
"""

from __future__ import annotations

import dataclasses
import functools
import html
import http.server
import json
import logging
import math
import time
from pathlib import Path
from typing import NamedTuple, Optional

import numpy as np
from pydrake.geometry import Box, Cylinder, Meshcat, MeshcatParams, MeshcatVisualizer, MeshcatVisualizerParams, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.visualization import AddFrameTriadIllustration

from docksim_drake.core.outputs import write_atomic, write_text
from docksim_drake.physics.relative_kinematics import CONTACT_GEOMETRY
from docksim_drake.systems.contact_visualizer import (
    ContactView,
    ContactVisualizer,
    held_force_history,
    no_held_force,
    update_held_force,
)
from docksim_drake.systems.hunt_crossley_contact import CONTACT_FORCE
from docksim_drake.systems.relative_view import RelativeViewPublisher

RECORDING_FPS = 64.0  # Frames per second of the recording (Drake's default) [1/s].
PUBLISH_PERIOD = 1.0 / RECORDING_FPS  # Every visualizer publishes once per frame [s].
MAX_RECORDING_FRAMES = 3840  # A minute at 64 fps; longer runs are recorded at fewer fps.
FORCE_ARROW_SCALE = 5e-5  # Length of the force arrow per newton: 5 cm per kN [m/N].
FORCE_HOLD = 0.3  # The arrow shows an impact's peak force this long after it [s].
TRAIL_MAX_POINTS = 200  # Most points in a probe-tip trail.
TRAIL_MIN_PERIOD = 4.0 * PUBLISH_PERIOD  # A trail point every 1/16 s at most [s].


def recording_period(duration: float) -> float:
    """The frame period of the recording of a run of `duration` [s]: 1/64 s, or a
    multiple of it so that the recording has at most MAX_RECORDING_FRAMES frames."""
    k = max(1, int(math.ceil(duration / (MAX_RECORDING_FRAMES * PUBLISH_PERIOD) - 1e-9)))
    return k * PUBLISH_PERIOD


WORLD_VIEW = "world"  # Meshcat path (under /drake) of the world view.
RELATIVE_VIEW = "relative"  # ... of the relative view (its scene root is RELATIVE_VIEW/scene).
VIEWS = {
    WORLD_VIEW: {"label": "World", "title": "World view (F0)"},
    RELATIVE_VIEW: {"label": "Relative (target fixed)", "title": "Relative view: target held fixed, as the HIL rig sees it"},
}


@dataclasses.dataclass(frozen=True)
class CameraPose:
    """A camera at `position_W` looking at `target_W`, in Drake's z-up W [m]."""

    position_W: tuple[float, float, float]
    target_W: tuple[float, float, float]

    def threejs(self) -> dict:
        """The same in Meshcat's three.js coordinates (y up): (x, z, −y)."""
        (x, y, z), (a, b, c) = self.position_W, self.target_W
        return {"position": [x, z, -y], "target": [a, c, -b]}


def docking_cameras(X_WD: RigidTransform, depth: float, p_WCo: np.ndarray, p_WTo: np.ndarray) -> dict[str, CameraPose]:
    """The recording's two cameras: "closeup" on the drogue (frame D, cavity `depth`
    [m]) seen from above its mouth, and "wide" on both spacecraft (CoMs p_WCo, p_WTo)."""
    R_WD = X_WD.rotation().matrix()
    axis = R_WD[:, 0]
    up = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    side = np.cross(up, axis)
    side /= np.linalg.norm(side)
    up = np.cross(axis, side)
    focus = X_WD.multiply(np.array([0.45 * depth, 0.0, 0.0]))
    # From above and to the side: the drogue axis runs across the picture, the chaser
    # on the left (for the thesis poses: x_W to the right, looking along +y_W).
    closeup_dir = 1.0 * up + 0.35 * side
    closeup = focus + (2.1 * depth) * closeup_dir / np.linalg.norm(closeup_dir)
    middle = 0.5 * (np.asarray(p_WCo) + np.asarray(p_WTo))
    span = max(float(np.linalg.norm(np.asarray(p_WCo) - np.asarray(p_WTo))), 1.0)
    wide_dir = 0.45 * up + 0.90 * side
    wide = middle + 1.3 * span * wide_dir / np.linalg.norm(wide_dir)
    as_tuple = lambda v: tuple(float(c) for c in v)  # noqa: E731
    return {
        "closeup": CameraPose(as_tuple(closeup), as_tuple(focus)),
        "wide": CameraPose(as_tuple(wide), as_tuple(middle)),
    }


CAMERA_LABELS = {"closeup": "Drogue close-up", "wide": "Both spacecraft"}


def StartLocalMeshcat(quiet: bool = False) -> Meshcat:
    """A Meshcat server bound to localhost only (Drake's default binds all interfaces);
    `quiet` drops Drake's "listening" log line (for a recording nobody watches live)."""
    params = MeshcatParams()
    params.host = "localhost"
    params.show_stats_plot = False
    if not quiet:
        return Meshcat(params)
    logger = logging.getLogger("drake")  # pydrake forwards the level to Drake's C++ log.
    previous = logger.level
    logger.setLevel(logging.WARNING)
    try:
        return Meshcat(params)
    finally:
        logger.setLevel(previous)


CHASER_COLOR = np.array([0.95, 0.80, 0.10, 1.0])  # Yellow, as thesis Fig. 4.2.
TARGET_COLOR = np.array([0.20, 0.70, 0.25, 1.0])  # Green.
PROBE_COLOR = np.array([0.75, 0.75, 0.78, 1.0])
DROGUE_COLOR = np.array([0.55, 0.62, 0.75, 0.55])  # Aluminium, translucent: the probe shows inside.


def register_spacecraft_geometry(plant, chaser, target, scenario) -> None:
    """Visual geometry only (never collision: the plant must add no contact of its
    own): the two cubes, the probe (a rod from the chaser's face to the tip, ending in
    the hemisphere) and the drogue (the mesh of its profile, models/drogue.obj, at F5)."""
    from docksim_drake.report.drogue_mesh import drogue_shape
    from docksim_drake.model.scenario import X_CP, X_TD, drogue_profile

    for body, sc, color in ((chaser, scenario.chaser, CHASER_COLOR), (target, scenario.target, TARGET_COLOR)):
        side = 2.0 * sc.half_side
        plant.RegisterVisualGeometry(body, RigidTransform(), Box(side, side, side), f"{body.name()}_body", color)
    probe = scenario.probe
    rod_start = scenario.chaser.half_side
    rod_end = probe.base_offset + probe.length
    if rod_end > rod_start:
        plant.RegisterVisualGeometry(
            chaser,
            RigidTransform(RotationMatrix.MakeYRotation(np.pi / 2), [(rod_start + rod_end) / 2, 0.0, 0.0]),
            Cylinder(0.6 * probe.tip_radius, rod_end - rod_start),
            "probe_rod",
            PROBE_COLOR,
        )
    plant.RegisterVisualGeometry(chaser, X_CP(scenario), Sphere(probe.tip_radius), "probe_tip", PROBE_COLOR)
    plant.RegisterVisualGeometry(target, X_TD(scenario), drogue_shape(drogue_profile(scenario)), "drogue", DROGUE_COLOR)


def add_frame_triads(plant, scene_graph, scenario) -> None:
    """Triads (x red, y green, z blue) at F1 chaser, F2 probe_base, F3 probe_tip,
    F4 target and F5 drogue_base; the body triads stick out of their cubes."""
    small = 0.08  # [m]
    for frame_name, length, radius in (
        ("chaser", 1.35 * scenario.chaser.half_side, 0.012),  # Its x axis runs inside the probe rod.
        ("probe_base", small, 0.002),
        ("probe_tip", small, 0.002),
        ("target", 1.25 * scenario.target.half_side, 0.004),  # Its x axis runs along the drogue axis.
        ("drogue_base", small, 0.002),
    ):
        frame = plant.GetBodyByName(frame_name).body_frame() if plant.HasBodyNamed(frame_name) else plant.GetFrameByName(frame_name)
        AddFrameTriadIllustration(
            scene_graph=scene_graph, plant=plant, frame=frame, length=length, radius=radius, opacity=1.0, name=frame_name
        )


class DockingScene(NamedTuple):
    """The scene diagram: what the pictures are drawn from, apart from the physics."""

    diagram: object  # Inputs: contact_geometry (CONTACT_GEOMETRY), held_force (IMPACT layout).
    plant: object  # The two spacecraft with their visual geometry; only its positions are used.
    contact: ContactVisualizer
    period: float  # Frame period [s].


def MakeDockingScene(scenario, meshcat: Meshcat, cameras: Optional[dict[str, CameraPose]] = None) -> DockingScene:
    """The scene of a docking run in its two views, as a diagram of its own: a plant
    of the two spacecraft with visual geometry, SceneGraph, one MeshcatVisualizer per
    view, the relative-view publisher and the ContactVisualizer.  It has no dynamics:
    a caller sets the plant's positions and the two inputs and publishes (`SceneReplay`),
    so that drawing a run never changes it.  Sets up the Meshcat scene: no grid (no
    floor in orbit), the relative view hidden, the camera at `cameras["closeup"]`."""
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.framework import DiagramBuilder

    from docksim_drake.model.numerical_diagram import add_spacecraft_pair
    from docksim_drake.model.scenario import X_CP

    period = recording_period(scenario.duration)
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    plant.set_name("plant")
    chaser, target = add_spacecraft_pair(plant, scenario)
    register_spacecraft_geometry(plant, chaser, target, scenario)
    add_frame_triads(plant, scene_graph, scenario)
    plant.Finalize()

    def visualizer(prefix: str, name: str) -> MeshcatVisualizer:
        params = MeshcatVisualizerParams()
        params.prefix = prefix
        params.publish_period = period
        system = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, params)
        system.set_name(name)
        return system

    visualizer(f"{WORLD_VIEW}/bodies", "meshcat_world_view")
    visualizer(f"{RELATIVE_VIEW}/scene/bodies", "meshcat_relative_view")
    relative_view = builder.AddNamedSystem(
        "relative_view_publisher",
        RelativeViewPublisher(meshcat, target_body_index=target.index(), path=f"{RELATIVE_VIEW}/scene", publish_period=period),
    )
    builder.Connect(plant.get_body_poses_output_port(), relative_view.get_body_poses_input_port())
    duration = scenario.duration
    stride = max(int(math.ceil(TRAIL_MIN_PERIOD / period - 1e-9)), int(math.ceil(duration / (TRAIL_MAX_POINTS * period) - 1e-9)), 1)
    trail_points = min(TRAIL_MAX_POINTS, int(math.floor(duration / (stride * period) + 1e-9)) + 1)
    contact = builder.AddNamedSystem(
        "contact_visualizer",
        ContactVisualizer(
            meshcat,
            chaser_body_index=chaser.index(),
            target_body_index=target.index(),
            p_CP=X_CP(scenario).translation(),
            views=(
                ContactView(f"{WORLD_VIEW}/contact", trail_in_target=False),
                ContactView(f"{RELATIVE_VIEW}/scene/contact", trail_in_target=True),
            ),
            publish_period=period,
            force_scale=FORCE_ARROW_SCALE,
            hold=FORCE_HOLD,
            trail_stride=stride,
            trail_points=trail_points,
        ),
    )
    builder.Connect(plant.get_body_poses_output_port(), contact.get_body_poses_input_port())
    builder.ExportInput(contact.get_contact_geometry_input_port(), "contact_geometry")
    builder.ExportInput(contact.get_held_force_input_port(), "held_force")
    diagram = builder.Build()
    diagram.set_name("docking_scene")

    meshcat.SetProperty("/Grid", "visible", False)
    meshcat.SetProperty("/Axes", "visible", False)
    meshcat.SetProperty(RELATIVE_VIEW, "visible", False)
    if cameras:
        camera = cameras.get("closeup") or next(iter(cameras.values()))
        meshcat.SetCameraPose(np.array(camera.position_W), np.array(camera.target_W))
    return DockingScene(diagram, plant, contact, period)


class SceneReplay:
    """Draws states of a run in a DockingScene: `show(t, q, geometry, held)` sets the
    scene's time, the plant's positions q (the plant state's first 14 numbers), the
    contact geometry and the held force, and publishes every visualizer (recorded when
    Meshcat is recording)."""

    def __init__(self, scene: DockingScene):
        self.scene = scene
        self.context = scene.diagram.CreateDefaultContext()
        self._plant_context = scene.plant.GetMyMutableContextFromRoot(self.context)
        self._geometry_input = scene.diagram.GetInputPort("contact_geometry")
        self._held_input = scene.diagram.GetInputPort("held_force")
        self._initialized = False

    def show(self, t: float, q: np.ndarray, geometry: np.ndarray, held: np.ndarray) -> None:
        self.context.SetTime(float(t))
        self.scene.plant.SetPositions(self._plant_context, np.asarray(q, dtype=float))
        self._geometry_input.FixValue(self.context, np.asarray(geometry, dtype=float))
        self._held_input.FixValue(self.context, np.asarray(held, dtype=float))
        if not self._initialized:  # Creates the objects and latches the initial target pose.
            self.scene.diagram.ExecuteInitializationEvents(self.context)
            self._initialized = True
        self.scene.diagram.ForcedPublish(self.context)


def frame_times(t_end: float, period: float) -> np.ndarray:
    """The recording's frame times: every `period` from 0, and the run's end [s]."""
    n = int(math.floor(t_end / period + 1e-9))
    t = np.arange(n + 1) * period
    return t if abs(t[-1] - t_end) < 1e-9 else np.append(t, t_end)


def record_run(meshcat: Meshcat, run, cameras: Optional[dict[str, CameraPose]] = None, also=()) -> DockingScene:
    """Replays a finished run (a NumericalRun) into `meshcat` as a recording, frame by
    frame from its logged steps: the physics ran without any visualizer, so the
    recording cannot have changed it.  Each of `also` (callables of the frame time [s],
    e.g. the HIL rig's scene, rig_visualization.RigReplay) draws into the same frames.
    Leaves the recording published (a live browser tab can play it) for
    `write_recording`."""
    scene = MakeDockingScene(run.scenario, meshcat, cameras)
    replay = SceneReplay(scene)
    t_step = run.t_step
    columns = scene_position_columns(scene.plant, run.body_layout)
    held = held_force_history(
        t_step,
        run.geometry_step[:, CONTACT_GEOMETRY["penetration"]] > 0.0,
        run.force_step[:, CONTACT_FORCE["F_W"]],
        run.geometry_step[:, CONTACT_GEOMETRY["p_WC"]],
        scene.period,
    )
    meshcat.DeleteRecording()  # A fresh recording, also when this Meshcat showed a run before.
    meshcat.StartRecording(frames_per_second=1.0 / scene.period, set_visualizations_while_recording=True)
    for t in frame_times(float(t_step[-1]), scene.period):
        q = np.array([np.interp(t, t_step, col) for col in run.x_step[:, columns].T])
        geometry = np.array([np.interp(t, t_step, col) for col in run.geometry_step.T])
        k = max(int(np.searchsorted(t_step, t, side="right")) - 1, 0)
        replay.show(t, q, geometry, held[k])
        for draw in also:
            draw(t)
    meshcat.StopRecording()
    meshcat.PublishRecording()
    return scene


def scene_position_columns(scene_plant, layout: dict) -> np.ndarray:
    """The indices, in a physics plant's state laid out as `layout` (name -> (q start,
    v start)), of the scene plant's positions: the two free bodies' poses.  The scene
    draws the probe rigid; a flexible probe's joints (docs/physics.md §10) are not
    drawn."""
    from docksim_drake.model.numerical_diagram import body_layout

    scene = body_layout(scene_plant)
    columns = np.empty(scene_plant.num_positions(), dtype=int)
    for name, (q0, _) in scene.items():
        columns[q0 : q0 + 7] = np.arange(layout[name][0], layout[name][0] + 7)
    return columns


class LiveView:
    """Shows a running simulation in Meshcat, once per frame of simulated time, as a
    step hook of the runner (`DockingSim.run(hooks=[live])`): it reads the physics
    diagram's exported outputs and draws them in a scene diagram of its own, so the
    steps and results are those of a run without it."""

    def __init__(self, meshcat: Meshcat, scenario, physics_diagram, cameras=None):
        self.replay = SceneReplay(MakeDockingScene(scenario, meshcat, cameras))
        self._state = physics_diagram.GetOutputPort("plant_state")
        self._geometry = physics_diagram.GetOutputPort("contact_geometry")
        self._force = physics_diagram.GetOutputPort("contact_force")
        from docksim_drake.model.numerical_diagram import body_layout

        physics_plant = physics_diagram.GetSubsystemByName("plant")
        self._columns = scene_position_columns(self.replay.scene.plant, body_layout(physics_plant))
        self._held = no_held_force()
        self._next_frame = 0.0

    def __call__(self, root_context) -> None:
        t = root_context.get_time()
        geometry = self._geometry.Eval(root_context)
        in_contact = geometry[CONTACT_GEOMETRY["penetration"]] > 0.0
        F_W = self._force.Eval(root_context)[CONTACT_FORCE["F_W"]]
        self._held = update_held_force(self._held, t, in_contact, F_W, geometry[CONTACT_GEOMETRY["p_WC"]], self.replay.scene.period)
        if t + 1e-12 >= self._next_frame:
            self.replay.show(t, self._state.Eval(root_context)[self._columns], geometry, self._held)
            self._next_frame = (math.floor(t / self.replay.scene.period + 1e-9) + 1) * self.replay.scene.period


# ---------------------------------------------------------------------------
# The saved page.

_BAR_STYLE = """
#docksim-bar { position: fixed; top: 0; left: 0; max-width: calc(100% - 270px); z-index: 10;
  background: rgba(20, 24, 32, 0.78); color: #eee; font: 13px/1.5 sans-serif; padding: 6px 10px;
  border-bottom-right-radius: 6px; }
#docksim-bar .title { font-weight: bold; margin-right: 12px; }
#docksim-bar .group { margin-right: 12px; white-space: nowrap; }
#docksim-bar button { font: inherit; margin: 0 2px; padding: 1px 8px; border: 1px solid #889;
  border-radius: 4px; background: #2c3140; color: #eee; cursor: pointer; }
#docksim-bar button.active { background: #e0e4f0; color: #111; }
#docksim-bar .legend { color: #bbb; font-size: 12px; }
"""

_BAR_SCRIPT = r"""
(function () {
  "use strict";
  var config = __CONFIG__;
  var params = new URLSearchParams(window.location.search);
  var api = window.docksim = {ready: false, view: null, camera: null, config: config,
                              commands: 0, showView: showView, setCamera: setCamera, seek: seek};
  var started = false;
  var handle = viewer.handle_command_bytearray.bind(viewer);
  viewer.handle_command_bytearray = function (data) {
    var result = handle(data);
    api.commands += 1;
    if (api.commands >= config.commands) { setTimeout(start, 0); }
    return result;
  };
  setTimeout(start, 20000);  // In case a command never arrives.
  if (config.commands === 0) { window.addEventListener("load", function () { setTimeout(start, 500); }); }

  function buttons(kind) { return document.querySelectorAll("#docksim-bar button[data-" + kind + "]"); }
  function mark(kind, name) {
    buttons(kind).forEach(function (b) { b.classList.toggle("active", b.dataset[kind] === name); });
  }
  function showView(name) {
    if (!(name in config.views)) { return; }
    Object.keys(config.views).forEach(function (key) {
      viewer.set_property(config.views[key].path, "visible", key === name);
    });
    api.view = name; mark("view", name); viewer.set_dirty();
  }
  function setCamera(name) {
    var c = config.cameras[name];
    if (!c) { return; }
    viewer.set_property(["Cameras", "default", "rotated", "<object>"], "position", c.position);
    viewer.set_camera_target(c.target);
    viewer.controls.update();
    api.camera = name; mark("camera", name); viewer.set_dirty();
  }
  function seek(t) {
    viewer.animator.pause();
    viewer.animator.seek(t);
    viewer.animator.display_progress(t);
    viewer.set_dirty();
  }
  function start() {
    if (started) { return; }
    started = true;
    buttons("view").forEach(function (b) { b.onclick = function () { showView(b.dataset.view); }; });
    buttons("camera").forEach(function (b) { b.onclick = function () { setCamera(b.dataset.camera); }; });
    showView(params.get("view") || config.default_view);
    setCamera(params.get("camera") || config.default_camera);
    if (params.has("t")) { seek(parseFloat(params.get("t"))); }
    if (params.get("ui") === "0") {
      document.getElementById("docksim-bar").style.display = "none";
      document.querySelectorAll(".dg.main").forEach(function (e) { e.style.display = "none"; });
    }
    requestAnimationFrame(function () { requestAnimationFrame(function () {
      api.ready = true;
      if (window.parent !== window) { window.parent.postMessage({docksimReady: true}, "*"); }
    }); });
  }
})();
"""

_INJECT_MARK = "<!-- docksim: view bar -->"


def _bar_html(title: str, cameras: dict[str, CameraPose], legend: str, views_shown: Optional[dict] = None) -> str:
    views = "".join(
        f'<button data-view="{key}" title="{html.escape(v["title"])}">{html.escape(v["label"])}</button>'
        for key, v in (views_shown or VIEWS).items()
    )
    cams = "".join(
        f'<button data-camera="{key}">{html.escape(CAMERA_LABELS.get(key, key))}</button>' for key in cameras
    )
    return (
        f'<div id="docksim-bar"><span class="title">{html.escape(title)}</span>'
        f'<span class="group">View: {views}</span><span class="group">Camera: {cams}</span>'
        f'<br><span class="legend">{html.escape(legend)}</span></div>'
    )


LEGEND = (
    "red dot: closest drogue point (the contact point in contact) · orange arrow: peak contact force on the "
    f"drogue in the latest impact (held {FORCE_HOLD:g} s), {FORCE_ARROW_SCALE * 1e5:g} cm per kN · blue dots: probe-tip trail · triads F1–F5: x red, y green, "
    "z blue · play/pause/scrub: Open Controls → Animations"
)


def recording_html(
    meshcat: Meshcat,
    *,
    title: str,
    cameras: dict[str, CameraPose],
    default_view: str = WORLD_VIEW,
    default_camera: str = "closeup",
    views: Optional[dict] = None,
    legend: str = LEGEND,
) -> str:
    """The recording as one standalone page (Meshcat's StaticHtml: needs no network),
    with a bar to switch views and cameras.  URL options: ``?view=world|relative``,
    ``?camera=closeup|wide``, ``?t=SECONDS`` (pause there), ``?ui=0`` (no controls).
    The page exposes ``window.docksim`` (``ready``, ``showView``, ``setCamera``,
    ``seek``) and Meshcat's ``window.viewer``.  `views` replaces VIEWS (each view the
    Meshcat sub-tree /drake/<key>), e.g. with the HIL rig's view added."""
    views = views or VIEWS
    page = meshcat.StaticHtml()
    commands = page.count("viewer.handle_command_bytearray(new Uint8Array(buffer))")
    config = {
        "commands": commands,
        "views": {key: {"path": ["drake", key], **v} for key, v in views.items()},
        "cameras": {key: c.threejs() for key, c in cameras.items()},
        "default_view": default_view,
        "default_camera": default_camera,
    }
    script = _BAR_SCRIPT.replace("__CONFIG__", json.dumps(config).replace("</", "<\\/"))
    insert = (
        f"{_INJECT_MARK}\n<style>{_BAR_STYLE}</style>\n{_bar_html(title, cameras, legend, views)}\n"
        f"<script>{script}</script>\n"
    )
    at = page.rfind("</body>")
    return page[:at] + insert + page[at:] if at >= 0 else page + insert


def write_recording(meshcat: Meshcat, path: Path, **kwargs) -> Path:
    """Writes `recording_html(meshcat, **kwargs)` to `path`, atomically."""
    write_text(Path(path), recording_html(meshcat, **kwargs))
    return Path(path)


# ---------------------------------------------------------------------------
# preview.png.

_PREVIEW_SCRIPT = r"""
(async function (panels, width, height, footer) {
  var images = [];
  docksim.seek(panels[0].t);
  for (var i = 0; i < panels.length; i++) {
    docksim.showView(panels[i].view);
    docksim.setCamera(panels[i].camera);
    images.push(viewer.capture_image(width, height));
  }
  var style = "body { margin: 0; background: #1c2029; color: #eee; font: 15px/1.4 sans-serif; }" +
    ".row { display: flex; } .panel { margin: 4px; } .label { height: 24px; padding: 2px 6px; }" +
    "img { display: block; } .footer { padding: 0 10px; color: #bbb; font-size: 13px; }";
  var cells = panels.map(function (p, i) {
    return '<div class="panel"><div class="label"></div><img width="' + width + '" height="' + height +
           '" src="' + images[i] + '"></div>';
  }).join("");
  document.head.innerHTML = "<style>" + style + "</style>";
  document.body.innerHTML = '<div class="row">' + cells + '</div><div class="footer"></div>';
  document.querySelectorAll(".label").forEach(function (e, i) { e.textContent = panels[i].label; });
  document.querySelector(".footer").textContent = footer;
  await Promise.all(Array.from(document.images).map(function (img) { return img.decode(); }));
  return true;
})
"""


def write_preview(
    recording: Path,
    png: Path,
    *,
    time_s: float,
    footer: str = "",
    panel_size: tuple[int, int] = (792, 660),
    timeout: float = 60.0,
    panels: Optional[list[dict]] = None,
) -> Path:
    """Screenshots `recording` with headless Chromium into `png` (atomically), paused
    at `time_s` [s]: on the left the world view with both spacecraft, on the right
    the relative view close on the drogue (or `panels`: {view, camera, label} each), each
    `panel_size` pixels, labelled, over a `footer` line.  Raises BrowserError."""
    from docksim_drake.report.browser import HeadlessChromium

    w, h = panel_size
    panels = [dict(p) for p in panels] if panels else [
        {"view": WORLD_VIEW, "camera": "wide", "label": f"{VIEWS[WORLD_VIEW]['title']} · t = {time_s:.3f} s"},
        {"view": RELATIVE_VIEW, "camera": "closeup", "label": f"{VIEWS[RELATIVE_VIEW]['title']} · close-up on the drogue"},
    ]
    for p in panels:
        p["t"] = time_s
    # Software WebGL renders slowly: the page loads in a small viewport (Meshcat
    # redraws as the scene arrives), each panel is rendered once at its size, and the
    # page is then replaced by the labelled panels and enlarged for the screenshot.
    with HeadlessChromium(width=320, height=240, timeout=timeout) as browser:
        browser.open(Path(recording).resolve().as_uri() + "?ui=0")
        browser.wait_for("window.docksim && window.docksim.ready")
        browser.evaluate(f"{_PREVIEW_SCRIPT}({json.dumps(panels)}, {w}, {h}, {json.dumps(footer)})")
        browser.set_viewport(len(panels) * (w + 8), h + 8 + 28 + 22)
        data = browser.screenshot()
    write_atomic(Path(png), data)
    return Path(png)


def preview_time(samples: dict, frame_period: float = PUBLISH_PERIOD) -> float:
    """The instant preview.png shows [s]: the second recorded frame (of period
    `frame_period` [s]) after the peak of the contact force (the arrow is held then,
    see FORCE_HOLD), within the run; the end of the run if there was no contact."""
    t = np.asarray(samples.get("t", [0.0]), dtype=float)
    if not len(t):
        return 0.0
    force = np.asarray(samples.get("normal_force", np.zeros_like(t)), dtype=float)
    t_end = float(t[-1])
    if not (len(force) and np.nanmax(force) > 0.0):
        return t_end
    t_peak = float(t[int(np.nanargmax(force))])
    t_frame = (math.floor(t_peak / frame_period + 1e-9) + 2) * frame_period
    return min(t_frame, math.floor(t_end / frame_period + 1e-9) * frame_period)


# ---------------------------------------------------------------------------
# docksim view.


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format, *args):  # noqa: A002 (the base class's name)
        pass


def serve_run(run_dir: Path, port: int = 0, host: str = "127.0.0.1") -> http.server.ThreadingHTTPServer:
    """An HTTP server of `run_dir` bound to `host` (localhost); call serve_forever()."""
    handler = functools.partial(_QuietHandler, directory=str(Path(run_dir).resolve()))
    return http.server.ThreadingHTTPServer((host, port), handler)


def serve_run_forever(run_dir: Path, port: int = 0) -> int:
    """`docksim view`: serves `run_dir` on localhost, prints the URL of its
    recording.html, and serves until Ctrl-C.  Raises OSError (port in use)."""
    server = serve_run(run_dir, port)
    host, bound = server.server_address[:2]
    print(f"serving {Path(run_dir).resolve()} at http://{host}:{bound}/recording.html (Ctrl-C ends)", flush=True)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()
    return 0


# ---------------------------------------------------------------------------
# docksim numerical.


def _size(path: Path) -> str:
    n = Path(path).stat().st_size
    return f"{n / 1e6:.1f} MB" if n >= 1e5 else f"{n / 1e3:.0f} kB"


def run_cameras(scenario) -> dict[str, CameraPose]:
    """The two cameras of a scenario's recording, from its initial poses."""
    from docksim_drake.model.scenario import X_TD, drogue_profile, initial_state

    s0 = initial_state(scenario)
    return docking_cameras(s0.X_WT @ X_TD(scenario), drogue_profile(scenario).depth, s0.X_WC.translation(), s0.X_WT.translation())


def write_run_visualization(meshcat: Meshcat, run, summary: dict, out_dir: Path, *, preview: bool = True) -> str:
    """Replays a finished run into `meshcat` and writes its recording.html and
    preview.png into `out_dir`; returns one line saying what was written (or why
    preview.png was skipped; with `preview` False it is neither written nor mentioned)."""
    scenario = run.scenario
    cameras = run_cameras(scenario)
    start = time.perf_counter()
    record_run(meshcat, run, cameras)
    name = run.scenario_name or "scenario"
    status = summary["status"]
    if summary.get("docking_time_s") is not None:
        status += f" at {summary['docking_time_s']:.3f} s"
    return write_recording_and_preview(
        meshcat, out_dir, summary, label=name, status=status, cameras=cameras, started=start, preview=preview,
        preview_at=preview_time(run.samples, recording_period(scenario.duration)), plays="both views",
    )


def write_recording_and_preview(
    meshcat: Meshcat,
    out_dir: Path,
    summary: dict,
    *,
    label: str,
    status: str,
    cameras: dict[str, CameraPose],
    started: float,
    preview_at: float,
    plays: str,
    preview: bool = True,
    panels: Optional[list[dict]] = None,
    **page,
) -> str:
    """Writes the recording replayed into `meshcat` as out_dir/recording.html (titled
    "label: status"; `page` goes to `recording_html`: views, defaults, legend) and its
    preview.png at `preview_at` [s] (`panels`, else the world and relative views), for a
    numerical run and a HIL run alike (README, "Seeing a run: recording.html,
    preview.png, the two views").  Returns one line saying what was written, or why
    preview.png was not (with `preview` False it is neither written nor mentioned);
    `started` is when the replay began (perf_counter)."""
    from docksim_drake.report.browser import BrowserError, find_chromium

    recording = write_recording(meshcat, Path(out_dir) / "recording.html", title=f"{label}: {status}", cameras=cameras, **page)
    line = f"recording.html ({_size(recording)}, {time.perf_counter() - started:.1f} s)"
    if not preview:  # Not asked for: the caller says so in its own words (the CLI names its flag).
        return line
    if find_chromium() is None:
        return line + "; preview.png skipped: chromium not found (apt-get install chromium, or set DOCKSIM_CHROMIUM)"
    pf = summary["peak_force_N"]["chaser"]
    footer = (
        f"docksim-drake · {label}: {status} · peak force on the chaser {pf['axial']:.0f} N axial, "
        f"{pf['shear']:.0f} N shear · open recording.html to play {plays}"
    )
    start = time.perf_counter()
    try:
        png = write_preview(recording, Path(out_dir) / "preview.png", time_s=preview_at, footer=footer, panels=panels)
    except BrowserError as e:
        return line + f"; preview.png skipped: {e}"
    except KeyboardInterrupt:
        return line + "; preview.png skipped: interrupted"
    return line + f"; preview.png ({_size(png)}, {time.perf_counter() - start:.1f} s)"
