"""The HIL rig in Meshcat (docs/hil_rig.md, "The rig in Meshcat"): a Rig view beside the
spacecraft views of a HIL run's recording.html.

As for the spacecraft (docksim_drake/report/visualization.py), the rig's scene is a diagram of
its own (`MakeRigScene`: the RigVisualizer, drawing under /drake/rig in the lab frame L),
apart from the physics; `RigReplay` replays a finished HIL run into it frame by frame
from the run's logs, in the same Meshcat recording as the spacecraft
(`visualization.record_run(..., also=[replay])`), so the page's view bar switches
between World, Relative and Rig.  `write_hil_visualization` writes recording.html and a
preview.png of the rig at the peak force beside the relative view.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import NamedTuple, Optional

import numpy as np
from pydrake.systems.framework import DiagramBuilder

from docksim_drake.physics.contact_point import ESTIMATED_CONTACT
from docksim_drake.systems.contact_visualizer import held_force_history
from docksim_drake.systems.rig_visualizer import RigLayout, RigVisualizer
from docksim_drake.systems.stewart_platform import LEG_STATE
from docksim_drake.report.visualization import (
    FORCE_ARROW_SCALE,
    FORCE_HOLD,
    LEGEND,
    RELATIVE_VIEW,
    VIEWS,
    CameraPose,
    preview_time,
    record_run,
    recording_period,
    run_cameras,
    write_recording_and_preview,
)

RIG_VIEW = "rig"
HIL_VIEWS = {
    **VIEWS,
    RIG_VIEW: {"label": "Rig (lab)", "title": "The HIL rig in the lab: hexapod, reaction table, measured wrench"},
}
RIG_FORCE_SCALE = 2.0 * FORCE_ARROW_SCALE  # The rig is larger than the drogue close-up: 10 cm per kN [m/N].
RIG_LEGEND = (
    "Rig view: legs green below half their stroke, amber to 80 %, red beyond · orange arrow: measured force on the "
    f"drogue (peak of the latest impact, held {FORCE_HOLD:g} s), {RIG_FORCE_SCALE * 1e5:g} cm per kN, drawn at the "
    "contact point estimated from the wrench (red dot) · S triad: x red, y green, z blue"
)


def rig_layout(scenario) -> RigLayout:
    """The RigVisualizer's layout of a HIL scenario."""
    from docksim_drake.report.drogue_mesh import drogue_shape
    from docksim_drake.model.hil_scenario import LabFrames, stewart_geometry
    from docksim_drake.model.scenario import drogue_profile

    frames = LabFrames(scenario)
    g = stewart_geometry(scenario)
    return RigLayout(
        X_LH=frames.X_LH,
        base_joints_H=np.array(g.base_joints),
        platform_joints_Pl=np.array(g.platform_joints),
        base_radius=g.base_radius,
        platform_radius=g.platform_radius,
        neutral_leg_length=g.neutral_leg_length,
        stroke=scenario.rig.hexapod.stroke,
        X_PlP=frames.X_PlP,
        tip_radius=scenario.probe.tip_radius,
        X_LS=frames.X_LS,
        X_SD=frames.X_SD,
        drogue_shape=drogue_shape(drogue_profile(scenario)),
    )


def rig_camera(scenario) -> CameraPose:
    """A camera on the whole rig, from the side and a little above (Meshcat's z is L's)."""
    from docksim_drake.model.hil_scenario import LabFrames

    frames = LabFrames(scenario)
    base, top = frames.X_LH.translation(), frames.X_LS.translation()
    focus = base + 0.55 * (top - base)
    span = max(float(np.linalg.norm(top - base)), 1.0)
    return CameraPose(tuple(float(v) for v in focus + span * np.array([0.95, -0.95, 0.25])), tuple(float(v) for v in focus))


class RigScene(NamedTuple):
    diagram: object  # Inputs: platform_pose, leg_lengths, held_wrench, estimated_point.
    visualizer: RigVisualizer
    period: float  # Frame period [s].


def MakeRigScene(scenario, meshcat, period: Optional[float] = None) -> RigScene:
    """The rig's scene as a diagram of its own (no dynamics): a caller fixes its inputs
    and publishes (`RigReplay`)."""
    period = recording_period(scenario.duration) if period is None else period
    builder = DiagramBuilder()
    visualizer = builder.AddNamedSystem(
        "rig_visualizer",
        RigVisualizer(meshcat, rig_layout(scenario), path=RIG_VIEW, publish_period=period, force_scale=RIG_FORCE_SCALE, hold=FORCE_HOLD),
    )
    for name in ("platform_pose", "leg_lengths", "held_wrench", "estimated_point"):
        builder.ExportInput(visualizer.GetInputPort(name), name)
    diagram = builder.Build()
    diagram.set_name("rig_scene")
    meshcat.SetProperty(RIG_VIEW, "visible", False)
    return RigScene(diagram, visualizer, period)


class RigReplay:
    """Draws a finished HIL run (a hil_results.HilRun) in a RigScene: called with a frame
    time [s], it shows the rig's state at the last loop step at or before it."""

    def __init__(self, scene: RigScene, hil):

        self.scene = scene
        self.context = scene.diagram.CreateDefaultContext()
        rig = hil.rig
        self._t = hil.run.t_step
        self._pose = rig["platform_kinematics"][:, :7]
        self._legs = rig["leg_state"][:, LEG_STATE["true_leg_lengths"]]
        frames = hil.frames
        R_LS = frames.X_LS.rotation().matrix()
        reading = rig["sensor_reading_S"]
        F_L = reading[:, 3:6] @ R_LS.T  # The force on the drogue, in L.
        e = rig["estimated_contact"]
        valid = e[:, ESTIMATED_CONTACT["valid"]] > 0.5
        p_D = np.where(valid[:, None], e[:, ESTIMATED_CONTACT["p_DC_D"]], 0.0)
        X_LD = frames.X_LD
        p_L = p_D @ X_LD.rotation().matrix().T + X_LD.translation()
        self._point = np.where(valid[:, None], p_L, np.nan)
        anchor = np.where(valid[:, None], p_L, frames.X_LS.translation())
        threshold = hil.scenario.rig.contact_point_threshold_N
        self._held = held_force_history(self._t, np.linalg.norm(F_L, axis=1) > threshold, F_L, anchor, scene.period)
        self._inputs = {name: scene.diagram.GetInputPort(name) for name in ("platform_pose", "leg_lengths", "held_wrench", "estimated_point")}
        self._initialized = False

    def __call__(self, t: float) -> None:
        k = max(int(np.searchsorted(self._t, t + 1e-12, side="right")) - 1, 0)
        self.context.SetTime(float(t))
        self._inputs["platform_pose"].FixValue(self.context, self._pose[k])
        self._inputs["leg_lengths"].FixValue(self.context, self._legs[k])
        self._inputs["held_wrench"].FixValue(self.context, self._held[k])
        self._inputs["estimated_point"].FixValue(self.context, self._point[k])
        if not self._initialized:
            self.scene.diagram.ExecuteInitializationEvents(self.context)
            self._initialized = True
        self.scene.diagram.ForcedPublish(self.context)


def record_hil_run(meshcat, hil, cameras: Optional[dict[str, CameraPose]] = None) -> tuple:
    """Replays a HIL run's spacecraft (the World and Relative views) and its rig (the Rig
    view) into one Meshcat recording; returns the two scenes."""
    period = recording_period(hil.run.scenario.duration)
    rig = MakeRigScene(hil.scenario, meshcat, period)
    replay = RigReplay(rig, hil)
    docking = record_run(meshcat, hil.run, cameras, also=[replay])
    return docking, rig


def hil_cameras(hil) -> dict[str, CameraPose]:
    return {**run_cameras(hil.run.scenario), RIG_VIEW: rig_camera(hil.scenario)}


def write_hil_visualization(meshcat, hil, summary: dict, out_dir: Path, *, preview: bool = True) -> str:
    """Replays a HIL run into `meshcat` and writes recording.html (World, Relative and Rig
    views) and preview.png (the rig at the peak force beside the relative view) into
    `out_dir`; returns one line saying what was written (or why preview.png was not; with
    `preview` False it is neither written nor mentioned)."""
    cameras = hil_cameras(hil)
    start = time.perf_counter()
    record_hil_run(meshcat, hil, cameras)
    name = hil.scenario_name or "scenario"
    status = summary["status"]
    if summary.get("docking_time_s") is not None:
        status += f" at {summary['docking_time_s']:.3f} s"
    if summary.get("hil", {}).get("interlock"):
        i = summary["hil"]["interlock"]
        status += f" ({i['reason']} at {i['time_s']:.4f} s)"
    t = preview_time(hil.run.samples, recording_period(hil.run.scenario.duration))
    panels = [
        {"view": RIG_VIEW, "camera": RIG_VIEW, "label": f"{HIL_VIEWS[RIG_VIEW]['title']} · t = {t:.3f} s (peak force)"},
        {"view": RELATIVE_VIEW, "camera": "closeup", "label": f"{VIEWS[RELATIVE_VIEW]['title']} · close-up on the drogue"},
    ]
    return write_recording_and_preview(
        meshcat, out_dir, summary, label=f"{name} (HIL)", status=status, cameras=cameras, started=start, preview=preview,
        preview_at=t, plays="the rig and both spacecraft views", panels=panels,
        views=HIL_VIEWS, default_view=RIG_VIEW, default_camera=RIG_VIEW, legend=LEGEND + " · " + RIG_LEGEND,
    )
