"""RigVisualizer: the HIL rig in Meshcat (the hexapod, the reaction table, the wrench)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from pydrake.geometry import Box, Cylinder, Rgba, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from docksim_drake.systems.contact_visualizer import IMPACT, IMPACT_SIZE, add_force_arrow, force_arrow, show_force_arrow
from docksim_drake.physics.vectors import POSE_SIZE, rigid_transform

BASE_COLOR = Rgba(0.35, 0.37, 0.42, 1.0)
PLATFORM_COLOR = Rgba(0.60, 0.62, 0.68, 1.0)
PROBE_COLOR = Rgba(0.75, 0.75, 0.78, 1.0)
TABLE_COLOR = Rgba(0.45, 0.33, 0.22, 1.0)
SENSOR_COLOR = Rgba(0.15, 0.15, 0.18, 1.0)
DROGUE_COLOR = Rgba(0.55, 0.62, 0.75, 0.55)
WRENCH_COLOR = Rgba(1.00, 0.50, 0.00, 1.0)
ESTIMATE_COLOR = Rgba(0.90, 0.05, 0.10, 1.0)
AXIS_COLORS = (Rgba(0.9, 0.1, 0.1, 1.0), Rgba(0.1, 0.8, 0.1, 1.0), Rgba(0.1, 0.2, 0.95, 1.0))

# Legs are coloured by the fraction of their stroke they use, |l − l0| / stroke: one
# object per band (Meshcat animates visibility, not colour), shown while the leg is in it.
STROKE_BANDS = (
    (0.5, "stroke_lt50", Rgba(0.20, 0.70, 0.25, 1.0)),  # Below half the stroke: green.
    (0.8, "stroke_lt80", Rgba(0.95, 0.70, 0.10, 1.0)),  # Half to 80 %: amber.
    (float("inf"), "stroke_ge80", Rgba(0.90, 0.15, 0.10, 1.0)),  # 80 % and beyond: red.
)


def stroke_band(fraction: float) -> int:
    """The STROKE_BANDS index of a leg using `fraction` of its stroke."""
    for i, (upper, _, _) in enumerate(STROKE_BANDS):
        if fraction < upper:
            return i
    return len(STROKE_BANDS) - 1


class RigLayout(NamedTuple):
    """Where the rig's parts are, in the lab L [m] (constructor data of the visualizer)."""

    X_LH: RigidTransform  # The hexapod base.
    base_joints_H: np.ndarray  # (6, 3) p_HB_i.
    platform_joints_Pl: np.ndarray  # (6, 3) p_PlA_i.
    base_radius: float
    platform_radius: float
    neutral_leg_length: float
    stroke: float
    X_PlP: RigidTransform  # The probe tip on the platform.
    tip_radius: float
    X_LS: RigidTransform  # The sensor frame on the table.
    X_SD: RigidTransform  # The drogue on the sensor.
    drogue_shape: object  # A Drake Shape (the drogue's mesh).


def leg_transform(p_LB: np.ndarray, p_LA: np.ndarray) -> tuple[RigidTransform, float]:
    """The pose of a leg's frame (origin at the base joint B, +z toward the platform joint
    A) and its length [m]."""
    d = np.asarray(p_LA, dtype=float) - np.asarray(p_LB, dtype=float)
    length = float(np.linalg.norm(d))
    R = RotationMatrix.MakeFromOneVector(d / length, 2) if length > 0.0 else RotationMatrix()
    return RigidTransform(R, np.asarray(p_LB, dtype=float)), length


class RigVisualizer(LeafSystem):
    """Draws the HIL rig in Meshcat under `path` (docs/hil_rig.md, "The rig in Meshcat"):
    the hexapod's base, its six legs as cylinders between their joints coloured by the
    stroke they use (STROKE_BANDS), the moving platform with the probe, the reaction table
    with the sensor frame S (a triad) and the drogue, the measured-wrench arrow and the
    estimated contact point.

    .. pydrake_system::

        name: RigVisualizer
        input_ports:
        - platform_pose
        - leg_lengths
        - held_wrench
        - estimated_point

    ``platform_pose`` is the achieved X_LPl (PoseVector); ``leg_lengths`` the legs'
    lengths [m] (for their stroke band); ``held_wrench`` the force the arrow shows, on the
    drogue, in L (the IMPACT layout of the contact visualizer: impacts are shorter than a
    frame, so each one's peak is held); ``estimated_point`` the estimated contact point in
    L [m] (NaN: none).  Objects are created at initialization; every publish (periodic at
    `publish_period`, and forced) moves them, recorded when Meshcat is recording.
    """

    def __init__(self, meshcat, layout: RigLayout, *, path: str = "rig", publish_period: float, force_scale: float = 5e-5, hold: float = 0.3):
        super().__init__()
        self._meshcat = meshcat
        self._layout = layout
        self._path = path
        self._force_scale = float(force_scale)
        self._hold = float(hold)
        self._arrow_radius = 0.006
        H = layout.X_LH
        self._p_LB = np.array([H.multiply(b) for b in layout.base_joints_H])
        self._pose_input = self.DeclareVectorInputPort("platform_pose", BasicVector(POSE_SIZE))
        self._legs_input = self.DeclareVectorInputPort("leg_lengths", BasicVector(6))
        self._held_input = self.DeclareVectorInputPort("held_wrench", BasicVector(IMPACT_SIZE))
        self._point_input = self.DeclareVectorInputPort("estimated_point", BasicVector(3))
        self.DeclareInitializationPublishEvent(self._initialize)
        self.DeclarePeriodicPublishEvent(publish_period, 0.0, self._publish)
        self.DeclareForcedPublishEvent(self._publish)

    @property
    def path(self) -> str:
        return self._path

    def leg_path(self, i: int) -> str:
        return f"{self._path}/hexapod/legs/leg_{i}"

    def _initialize(self, context):
        m, L, p = self._meshcat, self._layout, self._path
        t = context.get_time()
        m.Delete(p)
        # The base: a disc just below the base joints.
        m.SetObject(f"{p}/hexapod/base/disc", Cylinder(L.base_radius + 0.08, 0.04), BASE_COLOR)
        m.SetTransform(f"{p}/hexapod/base", L.X_LH)
        m.SetTransform(f"{p}/hexapod/base/disc", RigidTransform([0.0, 0.0, -0.02]))
        for i in range(6):
            leg = self.leg_path(i)
            for upper, name, color in STROKE_BANDS:
                m.SetObject(f"{leg}/{name}/unit", Cylinder(0.022, 1.0), color)
                m.SetTransform(f"{leg}/{name}/unit", RigidTransform([0.0, 0.0, 0.5]))
                m.SetProperty(f"{leg}/{name}", "visible", name == STROKE_BANDS[0][1], t)
        # The platform (its frame moves), the probe on it: a rod from the platform to the
        # tip centre P, and the tip.
        m.SetObject(f"{p}/hexapod/platform/disc", Cylinder(L.platform_radius + 0.05, 0.03), PLATFORM_COLOR)
        m.SetTransform(f"{p}/hexapod/platform/disc", RigidTransform([0.0, 0.0, -0.015]))
        p_PlP = L.X_PlP.translation()
        rod, length = leg_transform(np.zeros(3), p_PlP)
        m.SetObject(f"{p}/hexapod/platform/probe/rod", Cylinder(0.6 * L.tip_radius, max(length, 1e-6)), PROBE_COLOR)
        m.SetTransform(f"{p}/hexapod/platform/probe/rod", RigidTransform(rod.rotation(), 0.5 * p_PlP))
        m.SetObject(f"{p}/hexapod/platform/probe/tip", Sphere(L.tip_radius), PROBE_COLOR)
        m.SetTransform(f"{p}/hexapod/platform/probe/tip", RigidTransform(p_PlP))
        # The reaction table: a slab behind the sensor, the sensor S with its triad, the drogue at D.
        m.SetTransform(f"{p}/table", L.X_LS)
        m.SetObject(f"{p}/table/slab", Box(0.06, 0.9, 0.9), TABLE_COLOR)
        m.SetTransform(f"{p}/table/slab", RigidTransform([-0.05, 0.0, 0.0]))
        m.SetObject(f"{p}/table/sensor/body", Cylinder(0.06, 0.04), SENSOR_COLOR)
        m.SetTransform(f"{p}/table/sensor/body", RigidTransform(RotationMatrix.MakeYRotation(np.pi / 2), [0.0, 0.0, 0.0]))
        for axis, name, color in zip(range(3), ("x-axis", "y-axis", "z-axis"), AXIS_COLORS):
            direction = np.eye(3)[axis]
            X, _ = leg_transform(np.zeros(3), direction)
            m.SetObject(f"{p}/table/sensor/triad/{name}", Cylinder(0.004, 0.12), color)
            m.SetTransform(f"{p}/table/sensor/triad/{name}", RigidTransform(X.rotation(), 0.06 * direction))
        m.SetObject(f"{p}/table/drogue", L.drogue_shape, DROGUE_COLOR)
        m.SetTransform(f"{p}/table/drogue", L.X_SD)
        # The measured wrench: an arrow of the force on the drogue, and the estimated point.
        add_force_arrow(m, f"{p}/measured_wrench", self._arrow_radius, WRENCH_COLOR, t)
        m.SetObject(f"{p}/estimated_contact_point", Sphere(0.008), ESTIMATE_COLOR)
        m.SetProperty(f"{p}/estimated_contact_point", "visible", False, t)
        return EventStatus.Succeeded()

    def _publish(self, context):
        m, L, p = self._meshcat, self._layout, self._path
        t = context.get_time()
        X_LPl = rigid_transform(self._pose_input.Eval(context))
        m.SetTransform(f"{p}/hexapod/platform", X_LPl, t)
        lengths = self._legs_input.Eval(context)
        for i in range(6):
            X, length = leg_transform(self._p_LB[i], X_LPl.multiply(L.platform_joints_Pl[i]))
            leg = self.leg_path(i)
            m.SetTransform(leg, X, t)
            band = stroke_band(abs(lengths[i] - L.neutral_leg_length) / L.stroke)
            for k, (_, name, _) in enumerate(STROKE_BANDS):
                m.SetProperty(f"{leg}/{name}", "visible", k == band, t)
                m.SetProperty(f"{leg}/{name}", "scale", [1.0, 1.0, max(length, 1e-6)], t)
        held = self._held_input.Eval(context)
        arrow = None
        if t - held[IMPACT.last_contact_time] <= self._hold:
            arrow = force_arrow(held[IMPACT.p_WC], held[IMPACT.F_W], self._force_scale)
        show_force_arrow(m, f"{p}/measured_wrench", arrow, t)
        point = self._point_input.Eval(context)
        shown = bool(np.all(np.isfinite(point)))
        m.SetProperty(f"{p}/estimated_contact_point", "visible", shown, t)
        if shown:
            m.SetTransform(f"{p}/estimated_contact_point", RigidTransform(point), t)
        return EventStatus.Succeeded()
