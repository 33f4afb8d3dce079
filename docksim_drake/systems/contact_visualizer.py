"""ContactVisualizer: the contact point, the contact-force arrow and the probe-tip trail
in Meshcat (docs/architecture.md, "Pictures")."""

from typing import NamedTuple, Optional, Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Cylinder, MeshcatCone, Rgba, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from docksim_drake.physics.relative_kinematics import CONTACT_GEOMETRY

CONTACT_POINT_COLOR = Rgba(0.90, 0.05, 0.10, 1.0)
FORCE_ARROW_COLOR = Rgba(1.00, 0.50, 0.00, 1.0)
TRAIL_COLOR = Rgba(0.10, 0.45, 1.00, 1.0)


class ContactView(NamedTuple):
    """Where one view draws the contact objects, in Meshcat paths.

    `path` holds `contact_point`, `contact_force` and `probe_tip_trail`, in world
    coordinates.  The trail stays fixed in W, or, with `trail_in_target`, fixed to the
    target (its path follows X_WT, the points are p_TP): the path of the tip relative
    to the drogue, as in the relative view."""

    path: str
    trail_in_target: bool = False


class ImpactIndex(NamedTuple):
    """Layout of the held force: the force the arrow shows."""

    in_contact: int = 0  # 1.0 when the previous step was in contact.
    peak: int = 1  # |F_W| of the held force [N].
    F_W: slice = slice(2, 5)  # The held force on the chaser, in W [N].
    p_WC: slice = slice(5, 8)  # Its contact point, in W [m].
    peak_time: int = 8  # When it occurred [s].
    last_contact_time: int = 9  # Last step in contact [s].


IMPACT = ImpactIndex()
IMPACT_SIZE = 10
_NEVER = -1e30


def no_held_force() -> np.ndarray:
    """The held force before any contact (IMPACT layout)."""
    held = np.zeros(IMPACT_SIZE)
    held[IMPACT.peak_time] = held[IMPACT.last_contact_time] = _NEVER
    return held


def force_arrow(p_WC: np.ndarray, F_W: np.ndarray, scale: float) -> Optional[tuple[RigidTransform, float]]:
    """Pose X_WA and shaft length [m] of the arrow of force F_W [N] at p_WC [m]:
    A's origin at p_WC, +z_A along F_W, length |F_W|·scale (scale in m/N).
    None when the force is zero (or not finite)."""
    magnitude = float(np.linalg.norm(F_W))
    if not np.isfinite(magnitude) or magnitude <= 0.0 or not np.all(np.isfinite(p_WC)):
        return None
    R_WA = RotationMatrix.MakeFromOneVector(np.asarray(F_W, dtype=float) / magnitude, 2)
    return RigidTransform(R_WA, np.asarray(p_WC, dtype=float)), magnitude * scale


def add_force_arrow(meshcat, path: str, radius: float, color: Rgba, t: float) -> None:
    """The objects of a force arrow at `path` (a unit shaft along +z and a cone head of
    length 6·radius), hidden at time t; `show_force_arrow` places it (docs/architecture.md,
    "Pictures")."""
    meshcat.SetObject(f"{path}/shaft/unit", Cylinder(radius, 1.0), color)
    meshcat.SetTransform(f"{path}/shaft/unit", RigidTransform([0.0, 0.0, 0.5]))
    h, r = 6.0 * radius, 2.5 * radius
    meshcat.SetObject(f"{path}/head/cone", MeshcatCone(h, r, r), color)
    meshcat.SetTransform(f"{path}/head/cone", RigidTransform(RotationMatrix.MakeXRotation(np.pi), [0.0, 0.0, h]))
    meshcat.SetProperty(path, "visible", False, t)


def show_force_arrow(meshcat, path: str, arrow: Optional[tuple[RigidTransform, float]], t: float) -> None:
    """The arrow at `path` at time t: `force_arrow`'s pose and length, or hidden (None)."""
    meshcat.SetProperty(path, "visible", arrow is not None, t)
    if arrow is not None:
        X_WA, length = arrow
        meshcat.SetTransform(path, X_WA, t)
        meshcat.SetProperty(f"{path}/shaft", "scale", [1.0, 1.0, max(length, 1e-6)], t)
        meshcat.SetTransform(f"{path}/head", RigidTransform([0.0, 0.0, length]), t)


def update_held_force(held: np.ndarray, t: float, in_contact: bool, F_W, p_WC, refresh: float) -> np.ndarray:
    """The next held-force state (IMPACT layout) after a step at time t [s].

    In contact, the held force is the largest one since the impact began, or since
    `refresh` [s] ago in a long contact (so that the arrow follows a sustained
    contact, and a millisecond impact between two frames is never missed)."""
    out = np.array(held, dtype=float)
    if not in_contact:
        out[IMPACT.in_contact] = 0.0
        return out
    magnitude = float(np.linalg.norm(F_W))
    restart = held[IMPACT.in_contact] < 0.5 or t - held[IMPACT.peak_time] > refresh
    if restart or magnitude > held[IMPACT.peak]:
        out[IMPACT.peak] = magnitude
        out[IMPACT.F_W] = F_W
        out[IMPACT.p_WC] = p_WC
        out[IMPACT.peak_time] = t
    out[IMPACT.in_contact] = 1.0
    out[IMPACT.last_contact_time] = t
    return out


def held_force_history(t: np.ndarray, in_contact: np.ndarray, F_W: np.ndarray, p_WC: np.ndarray, refresh: float) -> np.ndarray:
    """The held force (K, IMPACT_SIZE) after each of K integrator steps at times t,
    from the steps' contact flags, forces on the chaser F_W (K, 3) and contact points
    p_WC (K, 3): `update_held_force` applied step by step."""
    out = np.empty((len(t), IMPACT_SIZE))
    held = no_held_force()
    for k in range(len(t)):
        held = update_held_force(held, float(t[k]), bool(in_contact[k]), F_W[k], p_WC[k], refresh)
        out[k] = held
    return out


def trail_index(t: float, publish_period: float, stride: int) -> Optional[int]:
    """Index of the trail point placed at the publish at time t, or None when that
    publish places none (one point every `stride` publishes, from t = 0)."""
    n = int(round(t / publish_period))
    if abs(t - n * publish_period) > 0.25 * publish_period or n % stride:
        return None
    return n // stride


class ContactVisualizer(LeafSystem):
    """Draws, in every view given, the closest point of the drogue to the probe tip
    (the contact point while in contact), an arrow of the contact force on the drogue
    (−F on the target, what the HIL rig's F/T table measures; its tail at the contact
    point, so it stays outside the drogue), scaled to the force, and a trail of the
    probe-tip centre.

    .. pydrake_system::

        name: ContactVisualizer
        input_ports:
        - contact_geometry
        - held_force
        - body_poses

    ``contact_geometry`` is the contact unit's output (CONTACT_GEOMETRY), ``held_force``
    the force the arrow shows (IMPACT layout), ``body_poses`` a plant's
    (``list[RigidTransform]``).  The probe tip P is fixed in body ``chaser_body_index``
    at ``p_CP``.

    Impacts last milliseconds, shorter than a frame: the held force is the largest
    force of the current impact, computed from every integrator step of the run (see
    `update_held_force`, `held_force_history`), and the arrow shows it, at its contact
    point, while in contact and for ``hold`` seconds after.  Every publish (periodic at
    ``publish_period``, and forced) updates the objects, recorded when Meshcat is
    recording; one trail point is placed every ``trail_stride`` publishes, at most
    ``trail_points`` (the trail index is a function of time).
    """

    def __init__(
        self,
        meshcat,
        *,
        chaser_body_index,
        target_body_index,
        p_CP: Sequence[float],
        views: Sequence[ContactView],
        publish_period: float,
        force_scale: float = 5e-5,
        hold: float = 0.3,
        trail_stride: int = 4,
        trail_points: int = 200,
        marker_radius: float = 0.010,
        arrow_radius: float = 0.004,
        trail_radius: float = 0.004,
    ):
        super().__init__()
        if not views:
            raise ValueError("ContactVisualizer needs at least one view")
        self._meshcat = meshcat
        self._chaser_body = int(chaser_body_index)
        self._target_body = int(target_body_index)
        self._p_CP = np.asarray(p_CP, dtype=float).copy()
        self._views = tuple(ContactView(*v) for v in views)
        self._publish_period = float(publish_period)
        self._force_scale = float(force_scale)
        self._hold = float(hold)
        self._trail_stride = int(trail_stride)
        self._trail_points = int(trail_points)
        self._marker_radius = marker_radius
        self._arrow_radius = arrow_radius
        self._trail_radius = trail_radius
        self._geometry_input = self.DeclareVectorInputPort("contact_geometry", BasicVector(CONTACT_GEOMETRY.size))
        self._held_input = self.DeclareVectorInputPort("held_force", BasicVector(IMPACT_SIZE))
        self._body_poses_input = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self.DeclareInitializationPublishEvent(self._initialize)
        self.DeclarePeriodicPublishEvent(publish_period, 0.0, self._publish)
        self.DeclareForcedPublishEvent(self._publish)

    def get_contact_geometry_input_port(self):
        return self._geometry_input

    def get_held_force_input_port(self):
        return self._held_input

    def get_body_poses_input_port(self):
        return self._body_poses_input

    @staticmethod
    def trail_point_path(view: ContactView, k: int) -> str:
        return f"{view.path}/probe_tip_trail/tip_{k:04d}"

    def _initialize(self, context):
        m = self._meshcat
        t = context.get_time()
        for view in self._views:
            m.Delete(view.path)
            m.SetObject(f"{view.path}/contact_point", Sphere(self._marker_radius), CONTACT_POINT_COLOR)
            add_force_arrow(m, f"{view.path}/contact_force", self._arrow_radius, FORCE_ARROW_COLOR, t)
        return EventStatus.Succeeded()

    def _publish(self, context):
        m = self._meshcat
        t = context.get_time()
        g = self._geometry_input.Eval(context)
        poses = self._body_poses_input.Eval(context)
        X_WT = poses[self._target_body]
        p_WP = poses[self._chaser_body].multiply(self._p_CP)
        p_WC = g[CONTACT_GEOMETRY["p_WC"]]
        held = self._held_input.Eval(context)
        arrow = None
        if t - held[IMPACT.last_contact_time] <= self._hold:
            arrow = force_arrow(held[IMPACT.p_WC], -held[IMPACT.F_W], self._force_scale)
        k = trail_index(t, self._publish_period, self._trail_stride)
        place_point = k is not None and k < self._trail_points and np.all(np.isfinite(p_WP))
        for view in self._views:
            if np.all(np.isfinite(p_WC)):
                m.SetTransform(f"{view.path}/contact_point", RigidTransform(p_WC), t)
            show_force_arrow(m, f"{view.path}/contact_force", arrow, t)
            if view.trail_in_target:
                m.SetTransform(f"{view.path}/probe_tip_trail", X_WT, t)
            if place_point:
                # Created when placed, hidden before (frame 0), shown from now on.
                p = X_WT.inverse().multiply(p_WP) if view.trail_in_target else p_WP
                point = self.trail_point_path(view, k)
                m.SetObject(point, Sphere(self._trail_radius), TRAIL_COLOR)
                m.SetTransform(point, RigidTransform(p), t)
                if t > 0.0:
                    m.SetProperty(point, "visible", False, 0.0)
                m.SetProperty(point, "visible", True, t)
        return EventStatus.Succeeded()
