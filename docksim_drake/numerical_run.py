"""Running the numerical diagram and turning its logs into results (SPEC §8).

`simulate()` runs a scenario and returns a `NumericalRun`: the per-step logs, the
samples on the `log_period` grid, the status and the timing.  `summarize()` and
`timeseries()` make the contents of `summary.json` and `timeseries.npz`;
`write_run()` writes them atomically into a run folder.
"""

import dataclasses
import math
import sys
import time
from pathlib import Path
from typing import Optional

import numpy as np
from pydrake.multibody.math import SpatialVelocity
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import EventStatus

from docksim_drake.contact_law import hertz_potential
from docksim_drake.geometry import ZONE_NAMES, ZONE_NONE
from docksim_drake.numerical_diagram import MakeNumericalDiagram
from docksim_drake.outputs import write_csv, write_json, write_npz, write_text
from docksim_drake.scenario import NumericalScenario, contact_stiffness, dump_scenario, initial_state
from docksim_drake.systems.cone_collision_detector import GEOMETRY
from docksim_drake.systems.docking_monitor import DOCKED, ESCAPED
from docksim_drake.systems.hunt_crossley_contact import INFO

STATUSES = ("docked", "escaped", "timeout", "interrupted", "diverged")
BODIES = ("chaser", "target")


@dataclasses.dataclass
class NumericalRun:
    scenario_name: str
    scenario: NumericalScenario
    status: str  # One of STATUSES.
    message: str  # Why a run diverged, else "".
    t_step: np.ndarray  # (K,) times of the integrator steps [s].
    x_step: np.ndarray  # (K, 26) plant state at the steps.
    info_step: np.ndarray  # (K, INFO_SIZE) contact_info at the steps.
    geometry_step: np.ndarray  # (K, GEOMETRY_SIZE) contact_geometry at the steps.
    samples: dict  # The arrays of timeseries.npz.
    wall_time_s: float  # Wall time of the simulation loop [s].
    steps: int  # Integrator steps taken.
    body_layout: dict  # name -> (q_start, v_start) in the plant state.


def set_initial_conditions(plant, plant_context, scenario: NumericalScenario) -> None:
    s = initial_state(scenario)
    for name, X_WB, w, v in (("chaser", s.X_WC, s.w_WC, s.v_WC), ("target", s.X_WT, s.w_WT, s.v_WT)):
        body = plant.GetBodyByName(name)
        plant.SetFreeBodyPose(plant_context, body, X_WB)
        plant.SetFreeBodySpatialVelocity(plant_context, body, SpatialVelocity(w=w, v=v))


def _progress_bar(total: float, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(
        total=total,
        unit="s sim",
        bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s simulated [{elapsed}<{remaining}]",
        file=sys.stderr,
        mininterval=0.2,
    )


def simulate(
    scenario: NumericalScenario,
    scenario_name: str = "",
    *,
    progress: bool = False,
    meshcat=None,
) -> NumericalRun:
    """Simulates `scenario` until docked, escaped, or `duration`.

    Ctrl-C (KeyboardInterrupt) and an integrator failure end the run early with status
    `interrupted` or `diverged`; everything simulated until then is kept.
    """
    diagram, loggers = MakeNumericalDiagram(scenario, meshcat)
    plant = diagram.GetSubsystemByName("plant")
    monitor = diagram.GetSubsystemByName("docking_monitor")
    context = diagram.CreateDefaultContext()
    set_initial_conditions(plant, plant.GetMyContextFromRoot(context), scenario)
    simulator = Simulator(diagram, context)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    integrator = simulator.get_mutable_integrator()
    if meshcat is not None:
        from docksim_drake.visualization import recording_period

        meshcat.DeleteRecording()  # A fresh recording, also when this Meshcat ran before.
        fps = 1.0 / recording_period(scenario.duration)  # The visualizers publish once per frame.
        meshcat.StartRecording(frames_per_second=fps, set_visualizations_while_recording=True)

    status, message = "timeout", ""
    bar = _progress_bar(scenario.duration, progress)
    if bar is not None:
        shown = [0.0]

        def show_progress(root_context):
            t = root_context.get_time()
            if t - shown[0] >= 0.01 * scenario.duration:
                bar.update(t - shown[0])
                shown[0] = t
            return EventStatus.DidNothing()

        simulator.set_monitor(show_progress)
    wall_start = time.perf_counter()
    try:
        simulator.Initialize()
        simulator.AdvanceTo(scenario.duration)
        # Finish the last log period, so that the last sample is an integrator step
        # (each AdvanceTo takes at least one step before the monitor stops it again).
        t_last = math.ceil(simulator.get_context().get_time() / scenario.log_period - 1e-9) * scenario.log_period
        t_last = min(t_last, scenario.duration)
        while simulator.get_context().get_time() < t_last - 1e-12:
            simulator.AdvanceTo(t_last)
        outcome = monitor.outcome(monitor.GetMyContextFromRoot(simulator.get_context()))
        if outcome == ESCAPED:
            status = "escaped"
        elif outcome == DOCKED:
            status = "docked"
    except KeyboardInterrupt:
        status = "interrupted"
    except (RuntimeError, ValueError, ArithmeticError) as e:
        status, message = "diverged", str(e).splitlines()[0]
    wall = time.perf_counter() - wall_start
    if bar is not None:
        bar.update(simulator.get_context().get_time() - shown[0])
        bar.close()
    if meshcat is not None:
        meshcat.StopRecording()
        meshcat.PublishRecording()

    sim_context = simulator.get_context()
    logs = [lg.FindLog(sim_context) for lg in loggers]
    n = min(log.num_samples() for log in logs)
    t_step = logs[0].sample_times()[:n].copy()
    x_step, info_step, geometry_step = (log.data()[:, :n].T.copy() for log in logs)
    if status != "diverged" and not np.all(np.isfinite(x_step)):
        status, message = "diverged", "non-finite state"
    layout = {
        name: (
            plant.GetBodyByName(name).floating_positions_start(),
            plant.GetBodyByName(name).floating_velocities_start_in_v() + plant.num_positions(),
        )
        for name in BODIES
    }
    if status == "timeout" and np.any(geometry_step[:, GEOMETRY.docked] > 0.5):
        status = "docked"  # Docked but told to keep going (stop_on_docking: false).
    run = NumericalRun(
        scenario_name=scenario_name,
        scenario=scenario,
        status=status,
        message=message,
        t_step=t_step,
        x_step=x_step,
        info_step=info_step,
        geometry_step=geometry_step,
        samples={},
        wall_time_s=wall,
        steps=integrator.get_num_steps_taken(),
        body_layout=layout,
    )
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


def momentum(series: dict, scenario: NumericalScenario) -> tuple[np.ndarray, np.ndarray]:
    """Total linear momentum [N s] and angular momentum about the W origin [N m s],
    (N, 3) each, from timeseries arrays."""
    P = 0.0
    H = 0.0
    for name in BODIES:
        sc = getattr(scenario, name)
        m = sc.mass
        v = series[f"{name}_velocity_W"]
        p = series[f"{name}_position_W"]
        w = series[f"{name}_angular_velocity_W"]
        R = rotation_matrices(series[f"{name}_quaternion_W"])
        w_B = np.einsum("nji,nj->ni", R, w)
        h_W = np.einsum("nij,nj->ni", R, np.asarray(sc.inertia) * w_B)
        P = P + m * v
        H = H + np.cross(p, m * v) + h_W
    return P, H


def kinetic_energy(series: dict, scenario: NumericalScenario, body: str) -> tuple[np.ndarray, np.ndarray]:
    """(translational (N,3), rotational (N,3)) kinetic energy per body axis [J]."""
    sc = getattr(scenario, body)
    R = rotation_matrices(series[f"{body}_quaternion_W"])
    v_B = np.einsum("nji,nj->ni", R, series[f"{body}_velocity_W"])
    w_B = np.einsum("nji,nj->ni", R, series[f"{body}_angular_velocity_W"])
    return 0.5 * sc.mass * v_B**2, 0.5 * np.asarray(sc.inertia) * w_B**2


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

    g, info = run.geometry_step, run.info_step
    out["probe_tip_in_drogue"] = interp(g[:, GEOMETRY.p_DP_D])
    penetration = interp(g[:, [GEOMETRY.penetration]])[:, 0]
    out["penetration"] = penetration
    previous = np.clip(np.searchsorted(run.t_step, t, side="right") - 1, 0, len(run.t_step) - 1)
    zone = info[previous, INFO.zone].astype(np.int64)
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

    out["contact_point_W"] = contact_interp(info[:, INFO.p_WC])
    out["contact_force_on_chaser_W"] = contact_interp(info[:, INFO.F_W])
    out["contact_force_on_chaser_C"] = contact_interp(info[:, INFO.F_C])
    out["contact_torque_on_chaser_C"] = contact_interp(info[:, INFO.tau_C])
    out["contact_force_on_target_T"] = contact_interp(info[:, INFO.F_T])
    out["contact_torque_on_target_T"] = contact_interp(info[:, INFO.tau_T])
    # Beyond the documented contract: what the report's contact-law figures need.
    out["contact_normal_W"] = contact_interp(g[:, GEOMETRY.n_W])
    out["normal_force"] = contact_interp(info[:, [INFO.normal_force]])[:, 0]
    out["friction_force"] = contact_interp(info[:, [INFO.friction_force]])[:, 0]
    out["slip_speed"] = contact_interp(info[:, [INFO.slip_speed]])[:, 0]
    out["penetration_rate"] = contact_interp(info[:, [INFO.penetration_rate]])[:, 0]
    return out


def crossing_time(t: np.ndarray, value: np.ndarray, threshold: float, rising: bool) -> Optional[float]:
    """First time `value` crosses `threshold` (upward if `rising`), interpolated
    linearly between the two integrator steps around the crossing; None if never."""
    beyond = value > threshold if rising else value <= threshold
    idx = np.flatnonzero(beyond)
    if not len(idx):
        return None
    k = idx[0]
    if k == 0:
        return float(t[0])
    v0, v1 = value[k - 1], value[k]
    s = (threshold - v0) / (v1 - v0) if v1 != v0 else 1.0
    return float(t[k - 1] + min(max(s, 0.0), 1.0) * (t[k] - t[k - 1]))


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
    t, g, info = run.t_step, run.geometry_step, run.info_step
    pen = g[:, GEOMETRY.penetration]
    in_contact = pen > 0.0
    onsets = in_contact & ~np.concatenate(([False], in_contact[:-1]))
    zones = []
    for code in info[in_contact, INFO.zone].astype(int):
        name = ZONE_NAMES[code]
        if name not in zones:
            zones.append(name)
    ends = body_columns(run.x_step[[0, -1]], run.body_layout)
    P, H = momentum(ends, run.scenario)
    ke = [0.0, 0.0]  # Initial and final total kinetic energy [J].
    for body in BODIES:
        trans, rot = kinetic_energy(ends, run.scenario, body)
        ke = [ke[i] + float(trans[i].sum() + rot[i].sum()) for i in (0, 1)]
    final_potential = hertz_potential(float(pen[-1]), contact_stiffness(run.scenario), run.scenario.contact.exponent)
    sim_time = float(t[-1]) if len(t) else 0.0
    # Event times are interpolated between steps on the quantity that defines them,
    # so they do not depend on the step size (a free-flight step may be long).
    x_D = g[:, GEOMETRY.p_DP_D][:, 0]
    sc = run.scenario
    docking_time = None
    docked_steps = np.flatnonzero(g[:, GEOMETRY.docked] > 0.5)
    if len(docked_steps):
        k = docked_steps[0]
        docking_time = crossing_time(
            t[: k + 1], x_D[: k + 1], sc.probe.tip_radius + sc.contact.docking_tolerance, rising=False
        )
    capture_time = None
    captured_steps = np.flatnonzero(g[:, GEOMETRY.captured] > 0.5)
    if len(captured_steps):
        k = captured_steps[0]
        capture_time = crossing_time(t[: k + 1], x_D[: k + 1], sc.drogue.cylinder_length, rising=False)
    return {
        "scenario": run.scenario_name,
        "status": run.status,
        "docked": docking_time is not None,
        "docking_time_s": docking_time,
        "capture_time_s": capture_time,
        "first_contact_time_s": crossing_time(t, pen, 0.0, rising=True),
        "impacts": int(onsets.sum()),
        "zones_touched": zones,
        "max_penetration_m": float(max(0.0, pen.max())) if len(pen) else 0.0,
        "peak_force_N": {
            "chaser": _peaks(info[:, INFO.F_C], True),
            "target": _peaks(info[:, INFO.F_T], True),
        },
        "peak_torque_Nm": {
            "chaser": _peaks(info[:, INFO.tau_C], False),
            "target": _peaks(info[:, INFO.tau_T], False),
        },
        "momentum_drift": {
            "linear_Ns": float(np.linalg.norm(P[1] - P[0])),
            "angular_Nms": float(np.linalg.norm(H[1] - H[0])),
        },
        "energy_J": {
            "initial_kinetic": ke[0],
            "final_kinetic": ke[1],
            "dissipated": ke[0] - ke[1] - final_potential,
        },
        "sim_time_s": sim_time,
        "wall_time_s": run.wall_time_s,
        "realtime_factor": sim_time / run.wall_time_s if run.wall_time_s > 0 else math.inf,
        "steps": run.steps,
    }


def write_run(run: NumericalRun, out_dir: Path) -> dict:
    """Writes summary.json, timeseries.npz, timeseries.csv and scenario.yaml (the
    resolved scenario) into `out_dir`, each atomically; returns the summary."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    summary = summarize(run)
    write_text(out_dir / "scenario.yaml", f"{run.scenario_name or 'Scenario'}:\n" + _indent(dump_scenario(run.scenario)))
    write_npz(out_dir / "timeseries.npz", run.samples)
    write_csv(out_dir / "timeseries.csv", run.samples)
    write_json(out_dir / "summary.json", summary)
    return summary


def _indent(text: str) -> str:
    return "".join(f"  {line}\n" for line in text.splitlines())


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
        ("chaser peak axial / shear", f"{fmt(pf['chaser']['axial'], ' N')} / {fmt(pf['chaser']['shear'], ' N')}"),
        ("target peak axial / shear", f"{fmt(pf['target']['axial'], ' N')} / {fmt(pf['target']['shear'], ' N')}"),
        ("chaser / target peak torque", f"{fmt(pt['chaser']['norm'], ' N m')} / {fmt(pt['target']['norm'], ' N m')}"),
        ("momentum drift lin / ang", f"{summary['momentum_drift']['linear_Ns']:.2e} N s / {summary['momentum_drift']['angular_Nms']:.2e} N m s"),
        ("energy dissipated", fmt(summary["energy_J"]["dissipated"], " J")),
        ("simulated / wall", f"{summary['sim_time_s']:.3f} s / {summary['wall_time_s']:.3f} s ({summary['realtime_factor']:.1f}× real time, {summary['steps']} steps)"),
    ]
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"  {k:<{width}}  {v}" for k, v in rows)
