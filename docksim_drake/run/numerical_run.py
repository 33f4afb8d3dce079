"""The results of a numerical run (docs/architecture.md, "From scenario to report").

`docksim_drake.run.runner.DockingSim` simulates and returns a `NumericalRun`: the per-step
logs of the plant state and of the contact unit, the masses and inertias read from the
plant's Context, the status and the timing.  Here they become results: the body-axis
loads (`body_axis_loads`), the samples on the `log_period` grid (`timeseries`, the
arrays of timeseries.npz), the contents of summary.json (`summarize`), and the run
folder (`write_run`).  Nothing here runs a simulation.
"""

import dataclasses
import math
from pathlib import Path
from typing import Optional

import numpy as np

from docksim_drake.physics.contact_law import hertz_potential
from docksim_drake.physics.probe_compliance import contact_potential
from docksim_drake.physics.events import contact_onsets, crossing_time
from docksim_drake.physics.geometry import ZONE_NAMES, ZONE_NONE
from docksim_drake.core.outputs import write_csv, write_json, write_npz, write_text
from docksim_drake.physics.relative_kinematics import CONTACT_GEOMETRY as G
from docksim_drake.model.scenario import BODIES, NumericalScenario, scenario_file_text
from docksim_drake.physics.latch import LATCH_OUTPUT
from docksim_drake.physics.shaft_geometry import SHAFT_ZONE_NAMES
from docksim_drake.systems.hunt_crossley_contact import CONTACT_FORCE as F

STATUSES = ("docked", "escaped", "timeout", "interrupted", "diverged", "interlock", "captured")  # "interlock": HIL runs only; "captured": with latches.
ALL_ZONE_NAMES = ZONE_NAMES + SHAFT_ZONE_NAMES  # The tip's zones, then the shaft's (docs/physics.md §10.2).


@dataclasses.dataclass
class NumericalRun:
    scenario_name: str
    scenario: NumericalScenario
    status: str  # One of STATUSES.
    message: str  # Why a run diverged or was interrupted, else "".
    t_step: np.ndarray  # (K,) times of the integrator steps [s].
    x_step: np.ndarray  # (K, 26) plant state at the steps.
    geometry_step: np.ndarray  # (K, CONTACT_GEOMETRY.size) the contact unit's contact_geometry.
    force_step: np.ndarray  # (K, CONTACT_FORCE.size) the contact unit's contact_force.
    wall_time_s: float  # Wall time of the simulation loop [s], without the JIT compile.
    steps: int  # Integrator steps taken.
    body_layout: dict  # name -> (q_start, v_start) in the plant state.
    mass: dict  # name -> mass [kg], from the plant's Context.
    inertia: dict  # name -> principal moments (3,) about the CoM [kg m²], from the plant's Context.
    docking_threshold: float  # Docked when x_D ≤ this: R_p + docking tolerance [m].
    capture_threshold: float  # Captured when x_D ≤ this: L_cyl [m].
    stiffness: float  # K_c in the contact law's Context [N/m^n].
    exponent: float  # n [-].
    probe_compliance: tuple = (0.0, 0.0)  # The quasi-static flexible probe's (c_lat, c_ax) in series with the contact [m/N].
    shaft_geometry_step: Optional[np.ndarray] = None  # (K, CONTACT_GEOMETRY.size) the shaft detector's, when the shaft is a contact.
    shaft_force_step: Optional[np.ndarray] = None  # (K, CONTACT_FORCE.size) the shaft's contact law's.
    latch_step: Optional[np.ndarray] = None  # (K, LATCH_OUTPUT.size) the CaptureLatch's output, with a `capture` section.
    capture_threshold_latch: Optional[float] = None  # The ring's x_r: latched once P's x_D is below it [m].
    probe_on_chaser: bool = True  # False: the probe's carrier is the flexible probe's tip piece (docs/physics.md §10.1).
    drogue_on_target: bool = True  # False: the drogue's carrier is the mounted drogue body (docs/physics.md §10.4).
    probe_ends: Optional[dict] = None  # Flexible probe: its pieces' {linear, angular, kinetic, potential} at the first and last step.
    loads_step: dict = dataclasses.field(default_factory=dict)  # body_axis_loads at the steps.
    samples: dict = dataclasses.field(default_factory=dict)  # The arrays of timeseries.npz.
    compile_time_s: float = 0.0  # [s] JIT compile during the loop (a first run's), not in wall_time_s.


def finish_run(run: NumericalRun, loads: Optional[dict] = None) -> NumericalRun:
    """Completes a run from its logs: a non-finite state is `diverged`, a run told to
    continue after docking is `docked`; the body-axis loads (`loads`, else
    `body_axis_loads` of the logs) and the samples.

    A run whose logs end in non-finite steps keeps the steps before the first of them
    (so that every number of summary.json and timeseries.npz is finite; the initial
    state always is), when the loads are computed here: a caller that passes `loads`
    keeps other per-step arrays aligned with the logs and gets them untruncated."""
    finite = np.all(np.isfinite(run.x_step), axis=1) & np.all(np.isfinite(run.geometry_step), axis=1) & np.all(np.isfinite(run.force_step), axis=1)
    if not np.all(finite):
        first = int(np.argmin(finite))
        if run.status != "diverged":
            run.status = "diverged"
        if not run.message:
            run.message = f"the state is no longer finite at t = {run.t_step[first]:.6g} s"
        if loads is None:
            keep = max(first, 1)
            run.t_step, run.x_step = run.t_step[:keep], run.x_step[:keep]
            run.geometry_step, run.force_step = run.geometry_step[:keep], run.force_step[:keep]
            if run.shaft_force_step is not None:
                run.shaft_geometry_step, run.shaft_force_step = run.shaft_geometry_step[:keep], run.shaft_force_step[:keep]
            if run.latch_step is not None:
                run.latch_step = run.latch_step[:keep]
    if run.status == "timeout" and np.any(run.geometry_step[:, G["docked"]] > 0.5):
        run.status = "docked"  # Docked but told to keep going (stop_on_docking: false).
    if run.latch_step is not None and run.status in ("docked", "timeout", "escaped") and latch_closed(run):
        run.status = "captured"  # The latches closed (docs/physics.md §10.3).
    if loads is None:
        force = run.force_step
        if run.shaft_force_step is not None or run.latch_step is not None:  # Every wrench on each body (docs/physics.md §10).
            force = force.copy()
            for wrench in ("probe_wrench", "drogue_wrench"):
                if run.shaft_force_step is not None:
                    force[:, F[wrench]] += run.shaft_force_step[: len(force), F[wrench]]
                if run.latch_step is not None:
                    force[:, F[wrench]] += run.latch_step[: len(force), LATCH_OUTPUT[wrench]]
        extra = []  # With the mount: the shaft's and the latches' forces on the drogue, where they act.
        if not run.drogue_on_target:
            if run.shaft_force_step is not None:
                sf = run.shaft_force_step[: len(force)]
                extra.append((sf[:, F["p_WC"]], -sf[:, F["F_W"]]))
            if run.latch_step is not None:  # At the tip centre P, C + (R_p − δ) n.
                g = run.geometry_step[: len(force)]
                extra.append((g[:, G["p_WC"]] + g[:, [G["distance"]]] * g[:, G["n_W"]], run.latch_step[: len(force), LATCH_OUTPUT["drogue_wrench"]][:, 3:6]))
        loads = body_axis_loads(run.x_step, force, run.body_layout, probe_on_chaser=run.probe_on_chaser,
                                drogue_on_target=run.drogue_on_target, drogue_forces=extra)
    run.loads_step = loads
    run.samples = timeseries(run)
    return run


# ---------------------------------------------------------------------------
# Post-processing.


def body_columns(x: np.ndarray, layout) -> dict:
    """The per-body arrays of timeseries.npz (`<body>_position_W`, ...) from plant
    states x (N, 26)."""
    out = {}
    for name in BODIES:
        q0, v0 = layout[name]
        quat = x[:, q0 : q0 + 4]
        quat = quat / np.linalg.norm(quat, axis=1, keepdims=True)
        out[f"{name}_position_W"] = x[:, q0 + 4 : q0 + 7]
        out[f"{name}_quaternion_W"] = quat
        out[f"{name}_velocity_W"] = x[:, v0 + 3 : v0 + 6]
        out[f"{name}_angular_velocity_W"] = x[:, v0 : v0 + 3]
    return out


def rotation_matrices(quat_wxyz: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotation matrices R_WB from unit quaternions (w, x, y, z)."""
    w, x, y, z = quat_wxyz.T
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def body_axis_loads(x: np.ndarray, force: np.ndarray, layout, probe_on_chaser: bool = True, drogue_on_target: bool = True,
                    drogue_forces=()) -> dict:
    """The contact loads in each body's own axes, from plant states x (K, 26) and the
    contact unit's contact_force (K, CONTACT_FORCE.size): `F_C`, `tau_C` on the chaser
    (its torque about its CoM), `F_T`, `tau_T` on the target, (K, 3) each [N, N m].

    The unit's wrenches are about each carrier's origin in W; here the carriers are
    the bodies, whose origins are their centres of mass.  With a flexible probe
    (`probe_on_chaser` False, docs/physics.md §10.1) the probe's carrier is its tip piece:
    the chaser's torque is then the contact force's moment about the chaser's centre
    of mass, (p_WC − p_WCcm) × F_W.  With a compliant drogue mount (`drogue_on_target`
    False, §10.4) the target's is the moment of −F_W about its centre of mass, and of
    each of `drogue_forces` ((K, 3) points, (K, 3) forces on the drogue, in W: the
    shaft's and the latches' there)."""
    series = body_columns(x, layout)
    out = {}
    for body, key, wrench in (("chaser", "C", "probe_wrench"), ("target", "T", "drogue_wrench")):
        R = rotation_matrices(series[f"{body}_quaternion_W"])
        W = force[:, F[wrench]]
        if (body == "chaser" and not probe_on_chaser) or (body == "target" and not drogue_on_target):
            F_W = force[:, F["F_W"]] * (1.0 if body == "chaser" else -1.0)
            arm = force[:, F["p_WC"]] - series[f"{body}_position_W"]
            W = np.concatenate((np.cross(arm, F_W) * (np.linalg.norm(F_W, axis=1) > 0.0)[:, None], F_W), axis=1)
            if body == "target":
                for points, forces in drogue_forces:
                    W[:, 3:6] += forces
                    W[:, 0:3] += np.cross(points - series["target_position_W"], forces) * (np.linalg.norm(forces, axis=1) > 0.0)[:, None]
        out[f"F_{key}"] = np.einsum("nji,nj->ni", R, W[:, 3:6])
        out[f"tau_{key}"] = np.einsum("nji,nj->ni", R, W[:, 0:3])
    return out


def momentum(series: dict, mass: dict, inertia: dict) -> tuple[np.ndarray, np.ndarray]:
    """Total linear momentum [N s] and angular momentum about the W origin [N m s],
    (N, 3) each, from timeseries arrays and each body's mass [kg] and principal
    moments of inertia about its CoM [kg m²]."""
    P = 0.0
    H = 0.0
    for name in BODIES:
        m = mass[name]
        v = series[f"{name}_velocity_W"]
        p = series[f"{name}_position_W"]
        w = series[f"{name}_angular_velocity_W"]
        R = rotation_matrices(series[f"{name}_quaternion_W"])
        w_B = np.einsum("nji,nj->ni", R, w)
        h_W = np.einsum("nij,nj->ni", R, np.asarray(inertia[name]) * w_B)
        P = P + m * v
        H = H + np.cross(p, m * v) + h_W
    return P, H


def kinetic_energy(series: dict, body: str, mass: float, inertia) -> tuple[np.ndarray, np.ndarray]:
    """(translational (N,3), rotational (N,3)) kinetic energy of `body` per body axis [J]."""
    R = rotation_matrices(series[f"{body}_quaternion_W"])
    v_B = np.einsum("nji,nj->ni", R, series[f"{body}_velocity_W"])
    w_B = np.einsum("nji,nj->ni", R, series[f"{body}_angular_velocity_W"])
    return 0.5 * mass * v_B**2, 0.5 * np.asarray(inertia) * w_B**2


def total_kinetic_energy(series: dict, mass: dict, inertia: dict) -> np.ndarray:
    """The pair's kinetic energy (N,) [J]."""
    total = 0.0
    for body in BODIES:
        trans, rot = kinetic_energy(series, body, mass[body], inertia[body])
        total = total + trans.sum(axis=1) + rot.sum(axis=1)
    return total


def body_properties(mass: dict, inertia: dict) -> np.ndarray:
    """The `body_properties` array of timeseries.npz: one row [mass, Ixx, Iyy, Izz]
    per body of BODIES (the values in the plant's Context)."""
    return np.array([[mass[b], *np.asarray(inertia[b], dtype=float)] for b in BODIES])


def unpack_body_properties(array: np.ndarray) -> tuple[dict, dict]:
    """(mass, inertia) dicts from a `body_properties` array."""
    array = np.asarray(array, dtype=float)
    return ({b: float(array[i, 0]) for i, b in enumerate(BODIES)}, {b: array[i, 1:4].copy() for i, b in enumerate(BODIES)})


def timeseries(run: NumericalRun) -> dict:
    """The arrays of `timeseries.npz`, sampled every `log_period` from t = 0 to the
    last step (an interrupted run adds its last step as a final, closer sample).

    Samples between integrator steps are interpolated linearly (quaternions
    renormalised), the zone held from the preceding step.  The run ends on a sample,
    which is an integrator step, so first and last samples are exact states (with
    linear interpolation, total linear momentum is exact at every sample)."""
    dt = run.scenario.log_period
    t_end = run.t_step[-1] if len(run.t_step) else 0.0
    t = np.arange(0.0, t_end + 0.5 * dt, dt)
    t = t[t <= t_end + 1e-9]
    if abs(t[-1] - t_end) < 1e-9:
        t[-1] = t_end
    else:  # An interrupted run ends between samples: keep its last state too.
        t = np.append(t, t_end)
    x = np.stack([np.interp(t, run.t_step, col) for col in run.x_step.T], axis=1)
    out = {"t": t}
    out.update(body_columns(x, run.body_layout))

    def interp(cols: np.ndarray) -> np.ndarray:
        return np.stack([np.interp(t, run.t_step, c) for c in np.atleast_2d(cols.T)], axis=1)

    g, f, loads = run.geometry_step, run.force_step, run.loads_step
    out["probe_tip_in_drogue"] = interp(g[:, G["p_DP_D"]])
    penetration = interp(g[:, [G["penetration"]]])[:, 0]
    out["penetration"] = penetration
    previous = np.clip(np.searchsorted(run.t_step, t, side="right") - 1, 0, len(run.t_step) - 1)
    zone = f[previous, F["zone"]].astype(np.int64)
    zone[penetration <= 0.0] = ZONE_NONE
    out["zone"] = zone
    out["zone_names"] = np.array(ZONE_NAMES)
    apart = penetration <= 0.0

    def contact_interp(cols: np.ndarray) -> np.ndarray:
        # Zero where the sample is apart, also next to an onset or a separation, where
        # interpolating between a step apart and a step in contact would smear a force.
        values = interp(cols)
        values[apart] = 0.0
        return values

    out["contact_point_W"] = contact_interp(f[:, F["p_WC"]])
    out["contact_force_on_chaser_W"] = contact_interp(f[:, F["F_W"]])
    out["contact_force_on_chaser_C"] = contact_interp(loads["F_C"])
    out["contact_torque_on_chaser_C"] = contact_interp(loads["tau_C"])
    out["contact_force_on_target_T"] = contact_interp(loads["F_T"])
    out["contact_torque_on_target_T"] = contact_interp(loads["tau_T"])
    # Beyond the documented contract: what the report's contact-law figures need.
    out["contact_normal_W"] = contact_interp(g[:, G["n_W"]])
    out["normal_force"] = contact_interp(f[:, [F["normal_force"]]])[:, 0]
    out["friction_force"] = contact_interp(f[:, [F["friction_force"]]])[:, 0]
    out["slip_speed"] = contact_interp(f[:, [F["slip_speed"]]])[:, 0]
    # δ̇ toward the closest drogue point, also while apart (the approach speed of the
    # next impact, from which restitutions are measured).
    out["penetration_rate"] = interp(g[:, [G["penetration_rate"]]])[:, 0]
    out["body_properties"] = body_properties(run.mass, run.inertia)
    if run.shaft_geometry_step is not None:  # The shaft's own contact (docs/physics.md §10.2).
        sg, sf = run.shaft_geometry_step, run.shaft_force_step
        shaft_penetration = interp(sg[:, [G["penetration"]]])[:, 0]
        out["shaft_penetration"] = shaft_penetration
        point = interp(sf[:, F["p_WC"]])
        point[shaft_penetration <= 0.0] = 0.0
        out["shaft_contact_point_W"] = point
    return out


def _peaks(force: np.ndarray, with_axial: bool) -> dict:
    a = np.abs(force) if len(force) else np.zeros((1, 3))
    out = {"x": float(a[:, 0].max()), "y": float(a[:, 1].max()), "z": float(a[:, 2].max())}
    if with_axial:
        out["axial"] = out["x"]
        out["shear"] = float(np.hypot(a[:, 1], a[:, 2]).max())
    out["norm"] = float(np.linalg.norm(a, axis=1).max())
    return out


def summarize(run: NumericalRun) -> dict:
    """The contents of `summary.json` (exactly the keys the README documents).

    Event times, counts and peaks come from the integrator steps; momentum and
    energy from the first and last step states."""
    t, g, f, loads = run.t_step, run.geometry_step, run.force_step, run.loads_step
    pen = g[:, G["penetration"]]
    in_contact = pen > 0.0
    zones = []
    if run.shaft_geometry_step is None:
        for code in f[in_contact, F["zone"]].astype(int):
            name = ZONE_NAMES[code]
            if name not in zones:
                zones.append(name)
    else:  # Both detectors' zones, in order of first touch (the tip's first at a tie).
        shaft_pen = run.shaft_geometry_step[:, G["penetration"]]
        for k in range(len(pen)):
            for touching, code in ((pen[k] > 0.0, f[k, F["zone"]]), (shaft_pen[k] > 0.0, run.shaft_force_step[k, F["zone"]])):
                name = ALL_ZONE_NAMES[int(code)]
                if touching and name not in zones:
                    zones.append(name)
    ends = body_columns(run.x_step[[0, -1]], run.body_layout)
    P, H = momentum(ends, run.mass, run.inertia)
    ke = total_kinetic_energy(ends, run.mass, run.inertia)
    # The Hertz potential; with a quasi-static flexible probe, the contact's and the tube's in series.
    last = g[-1]
    final_potential = float(contact_potential(
        float(pen[-1]), float(last[G["distance"]]), *last[G["n_W"]], *last[G["p_AoC_W"]], run.stiffness, run.exponent, *run.probe_compliance
    ))  # fmt: skip
    if run.shaft_geometry_step is not None:
        final_potential += hertz_potential(float(run.shaft_geometry_step[-1, G["penetration"]]), run.stiffness, run.exponent)
    if run.probe_ends is not None:  # The flexible probe's pieces and springs (docs/physics.md §10).
        P, H = P + run.probe_ends["linear"], H + run.probe_ends["angular"]
        ke = ke + run.probe_ends["kinetic"]
        spring = run.probe_ends["potential"]
        final_potential += float(spring[1] - spring[0])
    sim_time = float(t[-1]) if len(t) else 0.0
    # Event times are interpolated between steps on the quantity that defines them,
    # so they do not depend on the step size (a free-flight step may be long).
    x_D = g[:, G["p_DP_D"]][:, 0]

    def first_time(flag: str, threshold: float) -> Optional[float]:
        steps = np.flatnonzero(g[:, G[flag]] > 0.5)
        if not len(steps):
            return None
        k = steps[0]
        return crossing_time(t[: k + 1], x_D[: k + 1], threshold, rising=False)

    docking_time = first_time("docked", run.docking_threshold)
    summary = {
        "scenario": run.scenario_name,
        "status": run.status,
        "reason": run.message or None,
        "docked": docking_time is not None,
        "docking_time_s": docking_time,
        "capture_time_s": first_time("captured", run.capture_threshold),
        "first_contact_time_s": crossing_time(t, pen, 0.0, rising=True),
        "impacts": contact_onsets(pen),
        "zones_touched": zones,
        "max_penetration_m": float(max(0.0, pen.max())) if len(pen) else 0.0,
        "peak_force_N": {
            "chaser": _peaks(loads["F_C"], True),
            "target": _peaks(loads["F_T"], True),
        },
        "peak_torque_Nm": {
            "chaser": _peaks(loads["tau_C"], False),
            "target": _peaks(loads["tau_T"], False),
        },
        "momentum_drift": {
            "linear_Ns": float(np.linalg.norm(P[1] - P[0])),
            "angular_Nms": float(np.linalg.norm(H[1] - H[0])),
        },
        "energy_J": {
            "initial_kinetic": float(ke[0]),
            "final_kinetic": float(ke[1]),
            "dissipated": float(ke[0] - ke[1] - final_potential),
        },
        "sim_time_s": sim_time,
        "wall_time_s": run.wall_time_s,
        "realtime_factor": sim_time / run.wall_time_s if run.wall_time_s > 0 else math.inf,
        "compile_time_s": run.compile_time_s,
        "steps": run.steps,
    }
    if run.shaft_geometry_step is not None:
        summary["shaft_contacts"] = shaft_summary(t, run.shaft_geometry_step, run.shaft_force_step)
    if run.latch_step is not None:
        summary["capture"] = capture_summary(run, docking_time is not None)
    return summary


def latch_closed(run: NumericalRun) -> bool:
    """Whether the latches closed: the latched state, or the tip centre past the ring at
    a logged step (the last step of a run stopped by the latch comes before its update)."""
    L = run.latch_step
    return bool(np.any(L[:, LATCH_OUTPUT["latched"]] > 0.5) or np.any(L[:, LATCH_OUTPUT["x_DP"]] < run.capture_threshold_latch))


def capture_summary(run: NumericalRun, docked: bool) -> dict:
    """summary.json's `capture` (docs/physics.md §10.3): whether and when the latches
    closed, whether the tip docked without them, and the largest latch force."""
    L, t = run.latch_step, run.t_step
    x = L[:, LATCH_OUTPUT["x_DP"]]
    captured = latch_closed(run)
    time = None
    if captured:
        k = int(np.flatnonzero((x < run.capture_threshold_latch) | (L[:, LATCH_OUTPUT["latched"]] > 0.5))[0])
        time = crossing_time(t[: k + 1], x[: k + 1], run.capture_threshold_latch, rising=False)
    return {
        "captured": captured,
        "latch_time_s": time,
        "docked_not_captured": bool(docked and not captured),
        "peak_latch_force_N": float(np.abs(L[:, LATCH_OUTPUT["axial_force"]]).max()) if len(L) else 0.0,
    }


def shaft_summary(t: np.ndarray, geometry: np.ndarray, force: np.ndarray) -> dict:
    """summary.json's `shaft_contacts` (docs/physics.md §10.2): the shaft's contact
    onsets, its first contact time, its largest normal force and penetration."""
    pen = geometry[:, G["penetration"]]
    return {
        "impacts": contact_onsets(pen),
        "first_contact_time_s": crossing_time(t, pen, 0.0, rising=True),
        "peak_normal_force_N": float(force[:, F["normal_force"]].max()) if len(force) else 0.0,
        "max_penetration_m": float(max(0.0, pen.max())) if len(pen) else 0.0,
    }


RUN_FILES = ("summary.json", "scenario.yaml", "timeseries.npz", "timeseries.csv")


def write_run(run: NumericalRun, out_dir: Path) -> dict:
    """Writes summary.json, scenario.yaml (the resolved scenario), timeseries.npz and
    timeseries.csv into `out_dir`, in that order, each atomically; returns the summary.

    The summary comes first: it is complete once the run has ended, so the folder holds
    a valid summary.json from the first file on, whatever stops the writing later; the
    largest file, the CSV, comes last.  (The CLI writes with signals deferred.)"""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    summary = summarize(run)
    write_json(out_dir / "summary.json", summary)
    write_text(out_dir / "scenario.yaml", scenario_file_text(run.scenario_name or "Scenario", run.scenario))
    write_npz(out_dir / "timeseries.npz", run.samples)
    write_csv(out_dir / "timeseries.csv", run.samples)
    return summary


def result_table(summary: dict) -> str:
    """A short human-readable table of a summary."""
    def fmt(v, unit="", scale=1.0, digits=4):
        return "—" if v is None else f"{v * scale:.{digits}g}{unit}"

    pf, pt = summary["peak_force_N"], summary["peak_torque_Nm"]
    rows = [
        ("status", summary["status"]),
        ("docking time", fmt(summary["docking_time_s"], " s")),
        ("capture time", fmt(summary["capture_time_s"], " s")),
        ("first contact", fmt(summary["first_contact_time_s"], " s")),
        ("impacts", str(summary["impacts"])),
        ("zones touched", ", ".join(summary["zones_touched"]) or "—"),
        ("max penetration", fmt(summary["max_penetration_m"], " mm", 1e3)),
    ]
    if summary.get("shaft_contacts") is not None:
        sc = summary["shaft_contacts"]
        rows.append(("shaft contacts / peak", f"{sc['impacts']} / {fmt(sc['peak_normal_force_N'], ' N')}"))
    if summary.get("capture") is not None:
        c = summary["capture"]
        rows.append(("latches", f"closed at {fmt(c['latch_time_s'], ' s')}" if c["captured"] else
                     ("not closed (docked, not captured)" if c["docked_not_captured"] else "not closed")))
    rows += [
        ("chaser peak axial / shear", f"{fmt(pf['chaser']['axial'], ' N')} / {fmt(pf['chaser']['shear'], ' N')}"),
        ("target peak axial / shear", f"{fmt(pf['target']['axial'], ' N')} / {fmt(pf['target']['shear'], ' N')}"),
        ("chaser / target peak torque", f"{fmt(pt['chaser']['norm'], ' N m')} / {fmt(pt['target']['norm'], ' N m')}"),
        ("momentum drift lin / ang", f"{summary['momentum_drift']['linear_Ns']:.2e} N s / {summary['momentum_drift']['angular_Nms']:.2e} N m s"),
        ("energy dissipated", fmt(summary["energy_J"]["dissipated"], " J")),
        ("simulated / wall", f"{summary['sim_time_s']:.3f} s / {summary['wall_time_s']:.3f} s ({summary['realtime_factor']:.1f}× real time, {summary['steps']} steps)"),
    ]
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"  {k:<{width}}  {v}" for k, v in rows)
