#!/usr/bin/env python3
"""The thesis worst case as a Drake user would model it, without docksim's analytic detector.

Same spacecraft (masses, inertias, initial poses and velocities, zero gravity) and the
same drogue profile as `docksim numerical` (docksim_drake.model.scenario, ThesisWorstCase),
but the contact is Drake's own:

* ``hydro_*``: the drogue wall as a compliant-hydroelastic tetrahedral volume mesh
  (a .vtk written into a temporary folder), the probe tip a rigid hydroelastic sphere;
  discrete plant at 1e-4 s and 1e-3 s, with the SAP solver and with TAMSI.
* ``point_*``: point contact between the tip sphere and a convex decomposition of the
  drogue wall (wedge-shaped convex pieces around the axis for the cone and the
  docking cylinder, plus a convex base plate); discrete and continuous plant.
* ``point_hull``: the whole drogue as one convex shape, to show why that fails: its
  hull fills the cavity, and the tip sphere, which reaches 5 mm past the mouth plane at
  t = 0, starts inside it.

Stiffness and dissipation are calibrated on the head-on impact (the tip straight onto
the drogue base at the thesis closing speed, reduced mass of the two spacecraft): the
hydroelastic modulus or point stiffness is iterated until the peak contact force of a
head-on run of *that* variant (same plant, same time step, same solver) equals the
Hertz peak force K_c δ_max^1.5 with δ_max = (5 m v0² / (4 K_c))^(2/5) (docs/physics.md §7, the
law docksim uses).  Hunt-Crossley dissipation d = damping_ratio · δ_max^(γ − n) is the
thesis damping law β δ^γ δ̇ (β = damping_ratio · K_c) written as K_c δ^n · d · δ̇ at
the head-on δ_max.  Friction is Drake's Coulomb/Stribeck with the thesis μ_s, μ_d.

For each variant the script prints the real-time factor, docking time, first contact,
number of impacts, zones touched (contact instants mapped to docksim's zones with
docksim_drake.physics.geometry.detect on the tip centre) and the peak chaser axial and shear
forces in chaser body axes, beside docksim's own numbers on the same scenario, and
writes them as JSON (--out) and as a markdown table (--markdown).

    python scripts/bench_drake_contact.py --quick          # a subset, seconds
    python scripts/bench_drake_contact.py --out bench.json --markdown bench.md
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import tempfile
import time
from pathlib import Path
from typing import Optional

import numpy as np
from pydrake.common import MemoryFile
from pydrake.geometry import (
    AddCompliantHydroelasticProperties,
    AddContactMaterial,
    AddRigidHydroelasticProperties,
    Convex,
    InMemoryMesh,
    Mesh,
    ProximityProperties,
    Sphere,
)
from pydrake.multibody.plant import AddMultibodyPlant, CoulombFriction, MultibodyPlantConfig
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder, TriggerType
from pydrake.systems.primitives import LogVectorOutput

from docksim_drake.physics.geometry import ZONE_NAMES, DrogueProfile, detect
from docksim_drake.physics.events import crossing_time
from docksim_drake.model.numerical_diagram import add_spacecraft_pair, set_spacecraft
from docksim_drake.run.numerical_run import rotation_matrices, summarize
from docksim_drake.run.runner import simulate
from docksim_drake.core.outputs import write_json, write_text
from docksim_drake.model.scenario import (
    DEFAULT_SCENARIO_FILE,
    X_CP,
    X_TD,
    NumericalScenario,
    contact_stiffness,
    drogue_profile,
    initial_state,
    load_scenario,
)

SCENARIO = "ThesisWorstCase"
WALL_THICKNESS = 0.008  # Drogue wall and base-plate thickness of the Drake models [m] (as models/drogue.obj).
HYDRO_SEGMENTS = 128  # Facets of the hydroelastic mesh around the drogue axis.
HYDRO_ROW_SPACING = 0.010  # Largest spacing of the mesh rows along the profile [m].
TIP_RESOLUTION = 0.002  # Resolution hint of the rigid tip sphere's hydroelastic mesh [m] (1 mm: same head-on peak within 0.1 %, twice the cost).
CONVEX_SEGMENTS = 64  # Wedge-shaped convex pieces around the axis (cone and cylinder each).
CONTACT_FORCE_FLOOR = 1e-6  # A step is "in contact" when the chaser's contact force exceeds this [N].
HEAD_ON_GAP = 0.0005  # The head-on calibration starts the tip this far from the base [m].
CHECK_PERIOD = 0.02  # Simulated time between the docked/escaped checks [s].
MAX_TIME = 4.0  # Longest simulated time of a thesis-case run [s] (docksim docks at 2.38 s).
CALIBRATION_TOLERANCE = 0.002  # Relative peak-force match the calibration iterates to.


@dataclasses.dataclass(frozen=True)
class Variant:
    """One Drake-native model of the contact."""

    name: str
    geometry: str  # "hydroelastic" | "convex_pieces" | "convex_hull".
    time_step: float  # Plant time step [s]; 0 for a continuous plant.
    approximation: str = ""  # Discrete contact approximation: "similar" (SAP solver, Hunt-Crossley) | "tamsi".
    description: str = ""


VARIANTS = (
    Variant("hydro_sap_1e-4", "hydroelastic", 1e-4, "similar", "hydroelastic mesh, SAP, 1e-4 s"),
    Variant("hydro_tamsi_1e-4", "hydroelastic", 1e-4, "tamsi", "hydroelastic mesh, TAMSI, 1e-4 s"),
    Variant("hydro_sap_1e-3", "hydroelastic", 1e-3, "similar", "hydroelastic mesh, SAP, 1e-3 s"),
    Variant("hydro_tamsi_1e-3", "hydroelastic", 1e-3, "tamsi", "hydroelastic mesh, TAMSI, 1e-3 s"),
    Variant("point_sap_1e-4", "convex_pieces", 1e-4, "similar", "point contact, convex pieces, SAP, 1e-4 s"),
    Variant("point_tamsi_1e-4", "convex_pieces", 1e-4, "tamsi", "point contact, convex pieces, TAMSI, 1e-4 s"),
    Variant("point_sap_1e-3", "convex_pieces", 1e-3, "similar", "point contact, convex pieces, SAP, 1e-3 s"),
    Variant("point_continuous", "convex_pieces", 0.0, "", "point contact, convex pieces, continuous (runge_kutta3)"),
    Variant("point_hull", "convex_hull", 1e-3, "similar", "point contact, one convex hull of the drogue, SAP, 1e-3 s"),
)
QUICK_VARIANTS = ("hydro_sap_1e-3", "point_sap_1e-3", "point_hull")


# ---------------------------------------------------------------------------
# Drogue geometry for Drake: the same profile (docs/physics.md §3.1) as a wall of thickness h.


def wall_rows(profile: DrogueProfile, thickness: float, spacing: float) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """Rows across the drogue wall in the meridian half-plane, from the axis (base
    centre) to the mouth: (inner (x, ρ) on the cavity profile, outer (x, ρ) at the
    wall's far side) [m].  Corners get a mitred offset, so the wall is `thickness`
    thick everywhere; the last row lies in the mouth plane."""
    (x0, r0), (x1, r1), (x2, r2), (x3, r3), _ = tuple(map(tuple, profile.vertices().tolist()))
    corners = [(x0, r0), (x1, r1), (x2, r2), (x3, r3)]
    # Unit normals of the base, cylinder and cone walls pointing into the material.
    dx, dr = x3 - x2, r3 - r2
    h = math.hypot(dx, dr)
    normals = [(-1.0, 0.0), (0.0, 1.0), (-dr / h, dx / h)]
    rows = []
    for k in range(3):
        (ax, ar), (bx, br) = corners[k], corners[k + 1]
        n_rows = max(1, int(math.ceil(math.hypot(bx - ax, br - ar) / spacing)))
        for i in range(n_rows + (1 if k == 2 else 0)):
            s = i / n_rows
            p = (ax + s * (bx - ax), ar + s * (br - ar))
            if i == 0 and k > 0:  # A corner: the mitre of the two walls' normals.
                m = (normals[k - 1][0] + normals[k][0], normals[k - 1][1] + normals[k][1])
                scale = thickness / (m[0] * normals[k][0] + m[1] * normals[k][1])
                offset = (scale * m[0], scale * m[1])
            elif k == 2 and i == n_rows:  # The mouth: outward in the mouth plane.
                offset = (0.0, thickness / normals[2][1])
            else:
                offset = (thickness * normals[k][0], thickness * normals[k][1])
            rows.append((p, (p[0] + offset[0], p[1] + offset[1])))
    return rows


def drogue_wall_tetrahedra(
    profile: DrogueProfile,
    thickness: float = WALL_THICKNESS,
    segments: int = HYDRO_SEGMENTS,
    spacing: float = HYDRO_ROW_SPACING,
) -> tuple[np.ndarray, np.ndarray]:
    """A tetrahedral mesh of the drogue wall (base plate, docking cylinder and cone),
    in D: (points (P, 3) [m], tetrahedra (T, 4) point indices, positive volume).
    Three vertex layers through the wall (cavity surface, mid-wall, far side) give
    Drake's pressure field interior vertices: zero on the surface, the hydroelastic
    modulus at mid-wall."""
    rows = wall_rows(profile, thickness, spacing)
    layers = 3
    points: list[tuple[float, float, float]] = []
    index = {}  # (row, layer, segment) -> point index; the axis row has one point per layer.
    angles = [2.0 * math.pi * j / segments for j in range(segments)]
    for i, (inner, outer) in enumerate(rows):
        for layer in range(layers):
            s = layer / (layers - 1)
            x = inner[0] + s * (outer[0] - inner[0])
            r = inner[1] + s * (outer[1] - inner[1])
            if r < 1e-12:
                index[(i, layer, None)] = len(points)
                points.append((x, 0.0, 0.0))
                continue
            for j, a in enumerate(angles):
                index[(i, layer, j)] = len(points)
                points.append((x, r * math.cos(a), r * math.sin(a)))

    def vid(i, layer, j):
        return index.get((i, layer, None), index.get((i, layer, j % segments)))

    P = np.asarray(points)
    hexes = []
    for i in range(len(rows) - 1):
        for layer in range(layers - 1):
            for j in range(segments):
                hexes.append([
                    vid(i, layer, j), vid(i + 1, layer, j), vid(i + 1, layer, j + 1), vid(i, layer, j + 1),
                    vid(i, layer + 1, j), vid(i + 1, layer + 1, j), vid(i + 1, layer + 1, j + 1), vid(i, layer + 1, j + 1),
                ])
    # Each hexahedron (row i..i+1, layer..layer+1, segment j..j+1) as six tetrahedra
    # around its main diagonal; those that collapse on the axis are dropped, and each
    # is ordered to have a positive volume (Drake drops negative ones).
    split = np.array([(0, 1, 2, 6), (0, 2, 3, 6), (0, 3, 7, 6), (0, 7, 4, 6), (0, 4, 5, 6), (0, 5, 1, 6)])
    T = np.asarray(hexes)[:, split].reshape(-1, 4)
    a, b, c, d = (P[T[:, k]] for k in range(4))
    vol = np.einsum("ij,ij->i", b - a, np.cross(c - a, d - a)) / 6.0
    T = T[np.abs(vol) > 1e-18]
    vol = vol[np.abs(vol) > 1e-18]
    flip = vol < 0.0
    T[flip, 0], T[flip, 1] = T[flip, 1].copy(), T[flip, 0].copy()
    return P, T


def drogue_wall_vtk(profile: DrogueProfile, **kwargs) -> str:
    """`drogue_wall_tetrahedra` as legacy-VTK text (what Drake's Mesh reads)."""
    points, tets = drogue_wall_tetrahedra(profile, **kwargs)
    lines = [
        "# vtk DataFile Version 3.0",
        "docksim-drake drogue wall (scripts/bench_drake_contact.py), frame D, metres",
        "ASCII",
        "DATASET UNSTRUCTURED_GRID",
        f"POINTS {len(points)} double",
    ]
    lines += [f"{x:.9g} {y:.9g} {z:.9g}" for x, y, z in points.tolist()]
    lines.append(f"CELLS {len(tets)} {5 * len(tets)}")
    lines += [f"4 {a} {b} {c} {d}" for a, b, c, d in tets.tolist()]
    lines.append(f"CELL_TYPES {len(tets)}")
    lines += ["10"] * len(tets)
    return "\n".join(lines) + "\n"


def _obj_of_points(points: np.ndarray, name: str) -> str:
    """OBJ text whose vertices are `points` (Drake's Convex takes their hull); one
    dummy face so that every OBJ reader accepts it."""
    lines = [f"o {name}"] + [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in points] + ["f 1 2 3"]
    return "\n".join(lines) + "\n"


def drogue_convex_pieces(
    profile: DrogueProfile, thickness: float = WALL_THICKNESS, segments: int = CONVEX_SEGMENTS
) -> list[np.ndarray]:
    """Convex pieces of the drogue wall, each an (8, 3) or (2N, 3) array of points in D
    [m] whose hull Drake uses: `segments` wedges of the docking-cylinder wall, as many
    of the cone wall (each the hull of an annular sector: its cavity face is the flat
    chord, on the true surface at the seams), and the base plate (a regular polygon
    prism under the cavity)."""
    rows = wall_rows(profile, thickness, spacing=math.inf)  # Only the corners and the mouth.
    # rows: axis, base/cylinder corner, cylinder lip, mouth.
    (_, base_outer), (c0_in, c0_out), (c1_in, c1_out), (m_in, m_out) = rows
    angles = [2.0 * math.pi * j / segments for j in range(segments + 1)]
    pieces = []
    for (a_in, a_out), (b_in, b_out) in (((c0_in, c0_out), (c1_in, c1_out)), ((c1_in, c1_out), (m_in, m_out))):
        for j in range(segments):
            pts = []
            for ang in (angles[j], angles[j + 1]):
                c, s = math.cos(ang), math.sin(ang)
                for x, r in (a_in, a_out, b_in, b_out):
                    pts.append((x, r * c, r * s))
            pieces.append(np.array(pts))
    # The base plate, from the cavity floor (x = 0) to the far side, out to the wall's outer radius.
    r_base = c0_out[1]
    pts = []
    for ang in angles[:-1]:
        c, s = math.cos(ang), math.sin(ang)
        pts += [(0.0, r_base * c, r_base * s), (base_outer[0], r_base * c, r_base * s)]
    pieces.append(np.array(pts))
    return pieces


def drogue_hull_points(profile: DrogueProfile, thickness: float = WALL_THICKNESS, segments: int = CONVEX_SEGMENTS) -> np.ndarray:
    """All points of the drogue wall: their hull is one convex shape of the whole drogue."""
    return np.concatenate(drogue_convex_pieces(profile, thickness, segments))


# ---------------------------------------------------------------------------
# Hertz head-on reference (docs/physics.md §7) and the calibrated parameters.


def reduced_mass(scenario: NumericalScenario) -> float:
    m_c, m_t = scenario.chaser.mass, scenario.target.mass
    return m_c * m_t / (m_c + m_t)


def hertz_head_on(scenario: NumericalScenario, speed: float) -> dict:
    """Peak penetration, peak force and duration of a Hertz impact of the reduced mass
    at `speed` (docs/physics.md §7), and the Hunt-Crossley dissipation equivalent to the
    thesis damping law at that peak."""
    K = contact_stiffness(scenario)
    n = scenario.contact.exponent
    m = reduced_mass(scenario)
    delta = (5.0 * m * speed**2 / (4.0 * K)) ** 0.4
    c = scenario.contact
    d = c.damping_ratio * delta ** (c.damping_exponent - n) if c.damping == "thesis" else 0.0
    return {
        "effective_mass_kg": m,
        "speed_m_s": speed,
        "peak_penetration_m": delta,
        "peak_force_N": K * delta**n,
        "duration_s": 2.943 * delta / speed,
        "hunt_crossley_dissipation_s_m": d,
    }


# ---------------------------------------------------------------------------
# The Drake-native diagram.


@dataclasses.dataclass
class DrakeModel:
    diagram: object
    plant: object
    state_logger: object
    force_logger: object
    chaser: object
    target: object


def build_model(scenario: NumericalScenario, variant: Variant, stiffness: float, dissipation: float, mesh_dir: Path) -> DrakeModel:
    """The two spacecraft of docksim (add_spacecraft_pair) plus Drake collision
    geometry: the tip sphere on the chaser and the variant's drogue on the target.
    `stiffness` is the hydroelastic modulus [Pa] or the point stiffness [N/m]."""
    builder = DiagramBuilder()
    config = MultibodyPlantConfig(
        time_step=variant.time_step,
        contact_model="hydroelastic" if variant.geometry == "hydroelastic" else "point",
        discrete_contact_approximation=variant.approximation if variant.time_step > 0 else "",
        stiction_tolerance=scenario.contact.stiction_velocity,
    )
    plant, _ = AddMultibodyPlant(config, builder)
    chaser, target = add_spacecraft_pair(plant, scenario)
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
    friction = CoulombFriction(scenario.contact.mu_static, scenario.contact.mu_dynamic)
    profile = drogue_profile(scenario)
    X_TD_ = X_TD(scenario)

    if variant.geometry == "hydroelastic":
        tip = ProximityProperties()
        AddRigidHydroelasticProperties(TIP_RESOLUTION, tip)
        AddContactMaterial(friction=friction, properties=tip)
        plant.RegisterCollisionGeometry(chaser, X_CP(scenario), Sphere(scenario.probe.tip_radius), "tip", tip)
        path = mesh_dir / "drogue_wall.vtk"
        if not path.exists():
            path.write_text(drogue_wall_vtk(profile))
        wall = ProximityProperties()
        AddCompliantHydroelasticProperties(WALL_THICKNESS, stiffness, wall)
        AddContactMaterial(dissipation=dissipation, friction=friction, properties=wall)
        plant.RegisterCollisionGeometry(target, X_TD_, Mesh(str(path)), "drogue_wall", wall)
    else:
        # Point stiffnesses combine in series and Hunt-Crossley dissipations by the
        # stiffness-weighted mean: 2k on both sides gives k and d.
        def props():
            p = ProximityProperties()
            AddContactMaterial(dissipation=dissipation, point_stiffness=2.0 * stiffness, friction=friction, properties=p)
            return p

        plant.RegisterCollisionGeometry(chaser, X_CP(scenario), Sphere(scenario.probe.tip_radius), "tip", props())
        if variant.geometry == "convex_hull":
            pieces = [drogue_hull_points(profile)]
        else:
            pieces = drogue_convex_pieces(profile)
        for k, pts in enumerate(pieces):
            shape = Convex(InMemoryMesh(mesh_file=MemoryFile(_obj_of_points(pts, f"piece{k}"), ".obj", f"piece{k}.obj")))
            plant.RegisterCollisionGeometry(target, X_TD_, shape, f"drogue_piece_{k}", props())
    plant.Finalize()

    every_step = {TriggerType.kPerStep, TriggerType.kForced}
    state_logger = LogVectorOutput(plant.get_state_output_port(), builder, publish_triggers=every_step)
    force_logger = LogVectorOutput(
        plant.get_generalized_contact_forces_output_port(chaser.model_instance()), builder, publish_triggers=every_step
    )
    diagram = builder.Build()
    return DrakeModel(diagram, plant, state_logger, force_logger, chaser, target)


def _tip_in_drogue(q_chaser: np.ndarray, q_target: np.ndarray, p_CP: np.ndarray, p_TD: np.ndarray) -> np.ndarray:
    """p_DP_D from the free-body positions [qw qx qy qz x y z] of chaser and target (N, 7)."""
    R_WC = rotation_matrices(q_chaser[:, :4] / np.linalg.norm(q_chaser[:, :4], axis=1, keepdims=True))
    R_WT = rotation_matrices(q_target[:, :4] / np.linalg.norm(q_target[:, :4], axis=1, keepdims=True))
    p_WP = q_chaser[:, 4:7] + R_WC @ p_CP
    p_WD = q_target[:, 4:7] + R_WT @ p_TD
    # D is parallel to T.
    return np.einsum("nji,nj->ni", R_WT, p_WP - p_WD)


@dataclasses.dataclass
class RunLog:
    t: np.ndarray  # (K,) step times [s].
    p_DP: np.ndarray  # (K, 3) tip centre in D [m].
    F_C: np.ndarray  # (K, 3) contact force on the chaser, chaser axes [N].
    F_W: np.ndarray  # (K, 3) the same in W [N].
    v_DP: np.ndarray  # (K, 3) rate of p_DP (finite differences) [m/s].
    status: str
    sim_time: float
    wall_time: float
    steps: int


def run_model(
    model: DrakeModel,
    scenario: NumericalScenario,
    duration: float,
    *,
    stop_on_docking: bool = True,
    simulator_config: Optional[SimulatorConfig] = None,
) -> RunLog:
    """Simulates from the scenario's initial state; checks every CHECK_PERIOD for
    docking or escape (from the plant's state, no Python system in the loop)."""
    plant = model.plant
    context = model.diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    set_spacecraft(plant, plant_context, scenario, initial_state(scenario))
    simulator = Simulator(model.diagram, context)
    if plant.time_step() == 0.0:
        ApplySimulatorConfig(simulator_config or scenario.simulator_config, simulator)
    profile = drogue_profile(scenario)
    p_CP = X_CP(scenario).translation()
    p_TD = X_TD(scenario).translation()
    R_p = scenario.probe.tip_radius
    escape_x = profile.depth + scenario.escape_distance
    x_start = (X_TD(scenario).inverse() @ plant.EvalBodyPoseInWorld(plant_context, model.target).inverse()
               @ plant.EvalBodyPoseInWorld(plant_context, model.chaser) @ p_CP)[0]
    status = "timeout"
    touched = False
    wall_start = time.perf_counter()
    try:
        simulator.Initialize()
        t = 0.0
        while t < duration - 1e-12:
            t = min(t + CHECK_PERIOD, duration)
            simulator.AdvanceTo(t)
            X_WC = plant.EvalBodyPoseInWorld(plant_context, model.chaser)
            X_WT = plant.EvalBodyPoseInWorld(plant_context, model.target)
            p_DP = (X_WT @ X_TD(scenario)).inverse() @ (X_WC @ p_CP)
            if not np.all(np.isfinite(p_DP)):
                status = "diverged"
                break
            c = detect(profile, p_DP, R_p, scenario.contact.docking_tolerance)
            touched = touched or c.penetration > 0.0 or c.captured
            if stop_on_docking and c.docked:
                status = "docked"
                break
            # Escaped as docksim's monitor defines it; also when the tip ends up further
            # out than it started (pushed back by a contact docksim's detector does not see).
            if p_DP[0] > escape_x and (touched or p_DP[0] > x_start):
                status = "escaped"
                break
    except (RuntimeError, ValueError) as e:
        status = f"diverged: {str(e).splitlines()[0]}"
    wall = time.perf_counter() - wall_start
    state = model.state_logger.FindLog(context)
    forces = model.force_logger.FindLog(context)
    n = min(state.num_samples(), forces.num_samples())
    t_log = state.sample_times()[:n]
    x = state.data()[:, :n].T
    gf = forces.data()[:, :n].T  # [τ_W (3), f_W (3)] on the chaser's free body.
    qc = model.chaser.floating_positions_start()
    qt = model.target.floating_positions_start()
    p_DP_log = _tip_in_drogue(x[:, qc : qc + 7], x[:, qt : qt + 7], p_CP, p_TD)
    R_WC = rotation_matrices(x[:, qc : qc + 4] / np.linalg.norm(x[:, qc : qc + 4], axis=1, keepdims=True))
    F_W = gf[:, 3:6]
    F_C = np.einsum("nji,nj->ni", R_WC, F_W)
    v_DP = np.gradient(p_DP_log, t_log, axis=0) if n > 1 else np.zeros_like(p_DP_log)
    if plant.time_step() > 0.0 and n > 1:
        # Sampled output ports (MultibodyPlantConfig's default): the contact force
        # logged with state k is the one that advanced state k-1 to k, i.e. the force
        # of the contact found at state k-1.  Pair each force with that state.
        t_log, p_DP_log, v_DP = t_log[:-1], p_DP_log[:-1], v_DP[:-1]
        F_W, F_C = F_W[1:], F_C[1:]
        n -= 1
    return RunLog(
        t=t_log, p_DP=p_DP_log, F_C=F_C, F_W=F_W, v_DP=v_DP, status=status,
        sim_time=float(context.get_time()), wall_time=wall, steps=int(n),
    )


def summarize_log(log: RunLog, scenario: NumericalScenario) -> dict:
    """The comparison's numbers from a run log (the same definitions as docksim's
    summary.json where they exist)."""
    profile = drogue_profile(scenario)
    R_p = scenario.probe.tip_radius
    tol = scenario.contact.docking_tolerance
    docked = np.flatnonzero([detect(profile, p, R_p, tol).docked for p in log.p_DP])
    # Like docksim's monitor, the comparison ends at the first docked step (the run
    # itself is only checked every CHECK_PERIOD).
    end = docked[0] + 1 if len(docked) else len(log.t)
    t, p_DP, F_W, F_C = log.t[:end], log.p_DP[:end], log.F_W[:end], log.F_C[:end]
    force = np.linalg.norm(F_W, axis=1)
    contact = force > CONTACT_FORCE_FLOOR
    onsets = contact & ~np.concatenate(([False], contact[:-1]))
    zones = []
    for p in p_DP[contact]:
        name = ZONE_NAMES[detect(profile, p, R_p).zone]
        if name not in zones:
            zones.append(name)
    first = int(np.argmax(contact)) if contact.any() else None
    docking_time = None
    if len(docked):
        docking_time = crossing_time(t, p_DP[:, 0], R_p + tol, rising=False)
    F = np.abs(F_C)
    return {
        "status": "docked" if docking_time is not None else log.status,
        "docking_time_s": docking_time,
        "first_contact_time_s": float(t[first]) if first is not None else None,
        "impacts": int(onsets.sum()),
        "zones_touched": zones,
        "peak_chaser_axial_N": float(F[:, 0].max()) if len(F) else 0.0,
        "peak_chaser_shear_N": float(np.hypot(F[:, 1], F[:, 2]).max()) if len(F) else 0.0,
        "sim_time_s": log.sim_time,
        "wall_time_s": log.wall_time,
        "realtime_factor": log.sim_time / log.wall_time if log.wall_time > 0 else math.inf,
        "steps": log.steps,
    }


# ---------------------------------------------------------------------------
# Head-on calibration.


def head_on_scenario(scenario: NumericalScenario, gap: float = HEAD_ON_GAP) -> NumericalScenario:
    """The tip on the drogue axis, `gap` short of the base, aligned and closing at the
    thesis speed (|v| of the chaser), the target at rest at its thesis pose."""
    head_on = load_scenario(DEFAULT_SCENARIO_FILE, "HeadOn")
    head_on = dataclasses.replace(
        scenario,
        initial=dataclasses.replace(
            head_on.initial,
            axial_gap=scenario.probe.tip_radius + gap - drogue_profile(scenario).depth,
            closing_speed=_closing_speed(scenario),
            target=scenario.initial.target,
        ),
    )
    return head_on


def _closing_speed(scenario: NumericalScenario) -> float:
    s = initial_state(scenario)
    return float(np.linalg.norm(s.v_WC - s.v_WT))


def head_on_impact(log: RunLog) -> dict:
    """Peak force, duration and restitution of the single head-on impact in `log`."""
    force = np.linalg.norm(log.F_W, axis=1)
    contact = force > CONTACT_FORCE_FLOOR
    if not contact.any():
        return {"peak_force_N": 0.0, "duration_s": 0.0, "restitution": math.nan}
    k0 = int(np.argmax(contact))
    k1 = k0 + int(np.argmin(contact[k0:])) if not contact[k0:].all() else len(contact) - 1
    v_in = -log.v_DP[max(k0 - 2, 0), 0]
    v_out = log.v_DP[min(k1 + 2, len(contact) - 1), 0]
    return {
        "peak_force_N": float(force.max()),
        "duration_s": float(log.t[k1] - log.t[k0]),
        "restitution": float(v_out / v_in) if v_in > 0 else math.nan,
    }


def calibrate(scenario: NumericalScenario, variant: Variant, mesh_dir: Path, max_iterations: int = 8) -> dict:
    """Iterates the stiffness of `variant` until its head-on peak force matches Hertz.

    A Hertz-like law F ∝ k^s at fixed energy (s = 1/2 for a linear spring, 1/3 for a
    rigid sphere into a linear pressure field) gives the first guess; a secant in
    log-log then converges in a few runs of ~30 ms simulated each."""
    ref = hertz_head_on(scenario, _closing_speed(scenario))
    F_target = ref["peak_force_N"]
    d = ref["hunt_crossley_dissipation_s_m"]
    m = ref["effective_mass_kg"]
    v0 = ref["speed_m_s"]
    R_p = scenario.probe.tip_radius
    if variant.geometry == "hydroelastic":
        # Rigid sphere into a pressure field of gradient g = E / (h/2): F = π g R δ²,
        # energy m v²/2 = π g R δ³/3  ->  F_max = (π g R)^(1/3) (3 m v² / 2)^(2/3).
        g = (F_target / (1.5 * m * v0**2) ** (2.0 / 3.0)) ** 3 / (math.pi * R_p)
        k = g * WALL_THICKNESS / 2.0
        slope = 1.0 / 3.0
    else:
        k = (F_target / v0) ** 2 / m  # Linear spring: F_max = v0 sqrt(k m).
        slope = 0.5
    duration = HEAD_ON_GAP / v0 + 3.0 * ref["duration_s"]
    head_on = head_on_scenario(scenario)
    history = []
    for _ in range(max_iterations):
        model = build_model(head_on, variant, k, d, mesh_dir)
        log = run_model(model, head_on, duration, stop_on_docking=False)
        impact = head_on_impact(log)
        history.append({"stiffness": k, **impact})
        F = impact["peak_force_N"]
        if F <= 0.0:
            raise RuntimeError(f"{variant.name}: no head-on contact in calibration")
        if abs(F / F_target - 1.0) <= CALIBRATION_TOLERANCE:
            break
        if len(history) >= 2 and history[-2]["peak_force_N"] != F:
            k0, F0 = history[-2]["stiffness"], history[-2]["peak_force_N"]
            slope = max(0.05, math.log(F / F0) / math.log(k / k0)) if k != k0 else slope
        k = k * (F_target / F) ** (1.0 / slope)
    final = history[-1]
    if abs(final["peak_force_N"] / F_target - 1.0) > CALIBRATION_TOLERANCE:
        raise RuntimeError(f"{variant.name}: head-on calibration did not converge: {history}")
    return {
        "stiffness": final["stiffness"],
        "stiffness_unit": "Pa (hydroelastic modulus)" if variant.geometry == "hydroelastic" else "N/m (point stiffness)",
        "hunt_crossley_dissipation_s_m": d,
        "head_on": {
            "peak_force_N": final["peak_force_N"],
            "duration_s": final["duration_s"],
            "restitution": final["restitution"],
        },
        "hertz": ref,
        "iterations": len(history),
    }


# ---------------------------------------------------------------------------
# The benchmark.


def docksim_reference(scenario: NumericalScenario) -> dict:
    run = simulate(scenario, SCENARIO)
    s = summarize(run)
    return {
        "name": "docksim",
        "description": "docksim: analytic detector + Hertz contact law, continuous (runge_kutta3)",
        "status": s["status"],
        "docking_time_s": s["docking_time_s"],
        "first_contact_time_s": s["first_contact_time_s"],
        "impacts": s["impacts"],
        "zones_touched": s["zones_touched"],
        "peak_chaser_axial_N": s["peak_force_N"]["chaser"]["axial"],
        "peak_chaser_shear_N": s["peak_force_N"]["chaser"]["shear"],
        "sim_time_s": s["sim_time_s"],
        "wall_time_s": s["wall_time_s"],
        "realtime_factor": s["realtime_factor"],
        "steps": s["steps"],
    }


def run_variant(scenario: NumericalScenario, variant: Variant, mesh_dir: Path, duration: float) -> dict:
    # The single hull cannot be calibrated head-on (the tip starts inside it): it takes
    # the stiffness of the convex pieces at the same time step and solver.
    calibrated = dataclasses.replace(variant, geometry="convex_pieces") if variant.geometry == "convex_hull" else variant
    calibration = calibrate(scenario, calibrated, mesh_dir)
    model = build_model(scenario, variant, calibration["stiffness"], calibration["hunt_crossley_dissipation_s_m"], mesh_dir)
    log = run_model(model, scenario, duration)
    return {"name": variant.name, "description": variant.description, **summarize_log(log, scenario), "calibration": calibration}


def _relative(value, reference):
    if value is None or reference in (None, 0):
        return None
    return value / reference - 1.0


def compare(results: list[dict], reference: dict) -> None:
    """Adds the relative peak-force errors against docksim to each result."""
    for r in results:
        r["peak_axial_error"] = _relative(r["peak_chaser_axial_N"], reference["peak_chaser_axial_N"])
        r["peak_shear_error"] = _relative(r["peak_chaser_shear_N"], reference["peak_chaser_shear_N"])


def markdown_table(reference: Optional[dict], results: list[dict]) -> str:
    """The comparison table (docksim first, errors against it), then the head-on
    calibration of each variant against the Hertz impact it was calibrated on."""

    def f(v, fmt):
        return "—" if v is None else format(v, fmt)

    def pct(v):
        return "" if v is None else f" ({v * 100:+.0f} %)"

    lines = [
        "| model | real time × | docking [s] | first contact [s] | impacts | zones touched | peak axial [N] | peak shear [N] |",
        "|---|---:|---:|---:|---:|---|---:|---:|",
    ]
    for r in ([reference] if reference else []) + results:
        docking = f(r["docking_time_s"], ".4f") if r["docking_time_s"] is not None else r["status"]
        lines.append(
            f"| {r['description']} | {f(r['realtime_factor'], '.2f')} | {docking} "
            f"| {f(r['first_contact_time_s'], '.4f')} | {r['impacts']} | {', '.join(r['zones_touched']) or '—'} "
            f"| {f(r['peak_chaser_axial_N'], '.0f')}{pct(r.get('peak_axial_error'))} "
            f"| {f(r['peak_chaser_shear_N'], '.0f')}{pct(r.get('peak_shear_error'))} |"
        )
    if results:
        hertz = results[0]["calibration"]["hertz"]
        lines += [
            "",
            f"Head-on calibration (reduced mass {hertz['effective_mass_kg']:.1f} kg at {hertz['speed_m_s']:g} m/s onto the base; "
            f"Hertz: peak {hertz['peak_force_N']:.0f} N, duration {hertz['duration_s'] * 1e3:.1f} ms, "
            f"Hunt-Crossley d = {hertz['hunt_crossley_dissipation_s_m']:.4f} s/m):",
            "",
            "| model | calibrated stiffness | head-on peak [N] | duration [ms] | restitution |",
            "|---|---:|---:|---:|---:|",
        ]
        for r in results:
            c = r["calibration"]
            h = c["head_on"]
            lines.append(
                f"| {r['description']} | {c['stiffness']:.3g} {c['stiffness_unit']} | {h['peak_force_N']:.0f} "
                f"| {h['duration_s'] * 1e3:.1f} | {h['restitution']:.3f} |"
            )
    return "\n".join(lines) + "\n"


def model_settings(profile: DrogueProfile) -> dict:
    """The Drake models' resolution, and the facet sag (how far a flat facet between
    two vertices on the true surface lies inside the cavity at mid-facet) [m]."""
    def sag(radius, segments):
        return radius * (1.0 - math.cos(math.pi / segments))

    tets = len(drogue_wall_tetrahedra(profile)[1])
    return {
        "wall_thickness_m": WALL_THICKNESS,
        "hydroelastic_segments": HYDRO_SEGMENTS,
        "hydroelastic_row_spacing_m": HYDRO_ROW_SPACING,
        "hydroelastic_tetrahedra": tets,
        "hydroelastic_facet_sag_m": {"cylinder": sag(profile.cylinder_radius, HYDRO_SEGMENTS), "mouth": sag(profile.mouth_radius, HYDRO_SEGMENTS)},
        "tip_resolution_hint_m": TIP_RESOLUTION,
        "convex_segments": CONVEX_SEGMENTS,
        "convex_pieces": len(drogue_convex_pieces(profile)),
        "convex_facet_sag_m": {"cylinder": sag(profile.cylinder_radius, CONVEX_SEGMENTS), "mouth": sag(profile.mouth_radius, CONVEX_SEGMENTS)},
        "contact_force_floor_N": CONTACT_FORCE_FLOOR,
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help=f"only {', '.join(QUICK_VARIANTS)} (seconds)")
    parser.add_argument("--variants", nargs="+", choices=[v.name for v in VARIANTS], help="run only these variants")
    parser.add_argument("--duration", type=float, default=MAX_TIME, help=f"longest simulated time [s] (default {MAX_TIME})")
    parser.add_argument("--no-docksim", action="store_true", help="skip docksim's own run (its numbers are then absent)")
    parser.add_argument("--out", type=Path, help="write the results as JSON to this file")
    parser.add_argument("--markdown", type=Path, help="write the comparison table as markdown to this file")
    args = parser.parse_args(argv)
    names = args.variants or (QUICK_VARIANTS if args.quick else [v.name for v in VARIANTS])
    variants = [v for v in VARIANTS if v.name in names]
    scenario = load_scenario(DEFAULT_SCENARIO_FILE, SCENARIO)
    reference = None if args.no_docksim else docksim_reference(scenario)
    results = []
    with tempfile.TemporaryDirectory(prefix="docksim_drake_contact_") as tmp:
        for variant in variants:
            print(f"bench_drake_contact: {variant.name} ...", file=sys.stderr, flush=True)
            r = run_variant(scenario, variant, Path(tmp), args.duration)
            results.append(r)
            print(
                f"  {r['status']}, docking {r['docking_time_s']}, first contact {r['first_contact_time_s']}, "
                f"{r['impacts']} impacts, zones {r['zones_touched']}, peak axial {r['peak_chaser_axial_N']:.0f} N, "
                f"shear {r['peak_chaser_shear_N']:.0f} N, {r['realtime_factor']:.2f}x real time",
                file=sys.stderr,
                flush=True,
            )
    if reference is not None:
        compare(results, reference)
    table = markdown_table(reference, results)
    print(table)
    out = {
        "scenario": SCENARIO,
        "mode": "quick" if args.quick else "full",
        "duration_limit_s": args.duration,
        "docksim": reference,
        "variants": results,
        "settings": model_settings(drogue_profile(scenario)),
    }
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        write_json(args.out, out)
    if args.markdown:
        args.markdown.parent.mkdir(parents=True, exist_ok=True)
        write_text(args.markdown, table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
