"""A HIL run's results (docs/architecture.md, "The HIL diagram"; docs/hil_rig.md): the
`HilRun` that `hil_run.HilSim.run` returns, and what its logs mean: the hardware
contact in the simulation's world and its loads on each body, the loop-energy ledger,
the simulated tip in the drogue and the spacecraft's restitutions, the friction chatter,
the contact points, the compensation's and the faults' accounts, then `summarize_hil`
(summary.json's `hil` block), `compare` and `verdict` (comparison.json) and
`write_hil_run` (the run folder; summary.json first, as the numerical writer does).

What "the contact" is on the rig: the hardware contact (the contact unit fed with the
hexapod's achieved pose, in the lab L).  Its force, point and normal are reported in W
through the simulated drogue (X_WL = X_WD · X_LD⁻¹), and its loads in each body's axes
through the achieved probe attitude (the chaser's) and the table (the target's), about
each centre of mass.  What the simulation receives instead is the measured wrench.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Optional

import numpy as np

from docksim_drake.physics.events import contact_intervals, impact_restitutions
from docksim_drake.model.hil_scenario import (
    FAULT_KINDS,
    HilScenario,
    LabFrames,
    NanSample,
    fault_window,
    loop_delay,
    prediction_horizon,
    prediction_leads_of,
)
from docksim_drake.run.numerical_run import (
    NumericalRun,
    body_columns,
    rotation_matrices,
    summarize,
    total_kinetic_energy,
)
from docksim_drake.core.outputs import write_csv, write_json, write_npz, write_text
from docksim_drake.physics.relative_kinematics import CONTACT_GEOMETRY as G
from docksim_drake.model.scenario import BODIES, X_CP, X_TD, scenario_file_text
from docksim_drake.physics.contact_point import ESTIMATED_CONTACT
from docksim_drake.physics.latch import LATCH_OUTPUT
from docksim_drake.run.delay_budget import measure_loop_delay
from docksim_drake.run.reference import Reference, load_warnings, reference_peak_contact_force
from docksim_drake.systems.hunt_crossley_contact import CONTACT_FORCE as F
from docksim_drake.systems.passivity_controller import PASSIVITY_STATE
from docksim_drake.systems.stewart_platform import LEG_STATE



FAULT_BITS = {name: 1 << i for i, name in enumerate(FAULT_KINDS.values())}  # The `fault_active` bitmask of timeseries.npz.


def fault_activity(scenario: HilScenario, t: np.ndarray, period: float) -> np.ndarray:
    """The `fault_active` bitmask (FAULT_BITS) at the times t [s]."""
    k = np.floor(np.asarray(t) / period + 1e-6)
    out = np.zeros(len(k), dtype=np.int64)
    for f in scenario.rig.faults:
        k0, k1 = fault_window(f, period)
        out[(k >= k0) & (k < k1)] |= FAULT_BITS[FAULT_KINDS[type(f)]]
    return out


@dataclasses.dataclass
class HilRun:
    scenario_name: str
    scenario: HilScenario
    run: NumericalRun  # The simulated spacecraft and the hardware contact, in the numerical format.
    rig: dict  # Per-step logs of the rig (HilLoggers names): contact in L, commands, legs, wrenches.
    period: float  # Loop period [s].
    interlock: Optional[dict] = None  # {reason, time_s, value, limit} of a trip, else None.
    timing: Optional[dict] = None  # pacing.timing_summary of a paced run, else None.
    lateness: Optional[np.ndarray] = None  # Every step's lateness of a paced run [s].
    frames: Optional[LabFrames] = None  # The rig's fixed transforms the run was reset with (HilParameters.frames).
    derived: dict = dataclasses.field(default_factory=dict, repr=False, compare=False)  # `once`'s cache.

    @property
    def status(self) -> str:
        return self.run.status

    @property
    def message(self) -> str:
        """Why the run ended early (an interlock's reason, a divergence), else ""."""
        return self.run.message


def once(function):
    """A quantity of a HilRun computed once per run (the summary, the comparison and
    the time series all read it): cached in `HilRun.derived`, its arrays read-only."""

    def derived(hil: HilRun):
        if function.__name__ not in hil.derived:
            value = function(hil)
            for a in value if isinstance(value, tuple) else (value,):
                if isinstance(a, np.ndarray):
                    a.setflags(write=False)
            hil.derived[function.__name__] = value
        return hil.derived[function.__name__]

    derived.__name__, derived.__doc__, derived.__wrapped__ = function.__name__, function.__doc__, function
    return derived


# ---------------------------------------------------------------------------
# From the lab to the simulation's world, and the loads on each body.


def _poses(pose: np.ndarray):
    """(R (K,3,3), p (K,3)) of PoseVector rows."""
    q = pose[:, :4] / np.linalg.norm(pose[:, :4], axis=1, keepdims=True)
    return rotation_matrices(q), pose[:, 4:7]


def _rotate(R, v):
    return np.einsum("nij,nj->ni", R, v)


def lab_in_world(x, layout, scenario, frames) -> tuple[np.ndarray, np.ndarray]:
    """(R_WL (K,3,3), p_WL (K,3)): the lab L in the simulation's W at every step, through
    the drogue: X_WL = X_WD · X_LD⁻¹ (D is the same frame in both)."""
    series = body_columns(x, layout)
    R_WT = rotation_matrices(series["target_quaternion_W"])
    X_TD_ = X_TD(scenario)
    R_WD = R_WT @ X_TD_.rotation().matrix()
    p_WD = series["target_position_W"] + _rotate(R_WT, np.broadcast_to(X_TD_.translation(), (len(x), 3)))
    R_DL = frames.X_LD.rotation().inverse().matrix()
    R_WL = R_WD @ R_DL
    return R_WL, p_WD - _rotate(R_WL, np.broadcast_to(frames.X_LD.translation(), (len(x), 3)))


def lab_to_world(geometry_L, force_L, x, layout, scenario, frames):
    """A contact's logs (the tip's or the shaft's: CONTACT_GEOMETRY, CONTACT_FORCE)
    re-expressed from L in the simulation's W (`lab_in_world`)."""
    R_WL, p_WL = lab_in_world(x, layout, scenario, frames)

    def point(v):
        return p_WL + _rotate(R_WL, v)

    def vector(v):
        return _rotate(R_WL, v)

    g, f = geometry_L.copy(), force_L.copy()
    apart = g[:, G["penetration"]] <= 0.0
    for name in ("p_WC",):
        g[:, G[name]] = point(geometry_L[:, G[name]])
    for name in ("n_W", "v_r_W", "p_AoC_W", "p_BoC_W"):
        g[:, G[name]] = vector(geometry_L[:, G[name]])
    f[:, F["F_W"]] = vector(force_L[:, F["F_W"]])
    f[:, F["p_WC"]] = np.where(apart[:, None], 0.0, point(force_L[:, F["p_WC"]]))
    for name in ("probe_wrench", "drogue_wrench"):  # Directions only; the loads come from rig_loads.
        f[:, F[name]] = np.concatenate((vector(force_L[:, F[name]][:, :3]), vector(force_L[:, F[name]][:, 3:])), axis=1)
    return g, f


def latch_to_world(latch_L, x, layout, scenario, frames) -> np.ndarray:
    """The CaptureLatch's logs (LATCH_OUTPUT) with their wrenches' directions in W
    (`lab_in_world`); the axial force, deflection, state and x_DP are the drogue's own."""
    R_WL, _ = lab_in_world(x, layout, scenario, frames)
    out = latch_L.copy()
    for name in ("probe_wrench", "drogue_wrench"):
        w = latch_L[:, LATCH_OUTPUT[name]]
        out[:, LATCH_OUTPUT[name]] = np.concatenate((_rotate(R_WL, w[:, :3]), _rotate(R_WL, w[:, 3:])), axis=1)
    return out


def rig_loads(force_L: np.ndarray, platform_pose: np.ndarray, scenario: HilScenario, frames: LabFrames,
              shaft_force_L: Optional[np.ndarray] = None, latch_L: Optional[np.ndarray] = None) -> dict:
    """The hardware contact's loads in each body's axes about its centre of mass (the
    `body_axis_loads` of the numerical model): the chaser carried by the achieved
    platform (X_LC = X_LPl · X_PlP · X_CP⁻¹, P parallel to C), the target by the table
    (X_LT = X_LD · X_TD⁻¹).  The tip's force at its contact point, and with them the
    shaft's at its own (`shaft_force_L`, CONTACT_FORCE) and the latches' at the tip
    centre P (`latch_L`, LATCH_OUTPUT), docs/physics.md §10.2–10.3."""
    R_LPl, p_LPl = _poses(platform_pose)
    K = len(force_L)
    R_PlP = frames.X_PlP.rotation().matrix()
    R_LC = R_LPl @ R_PlP
    p_LP = p_LPl + _rotate(R_LPl, np.broadcast_to(frames.X_PlP.translation(), (K, 3)))
    p_LCo = p_LP - _rotate(R_LC, np.broadcast_to(X_CP(scenario).translation(), (K, 3)))
    X_LT = frames.X_LD @ X_TD(scenario).inverse()
    R_LT = X_LT.rotation().matrix()
    # Each force on the probe (L) and its point of application (L).
    forces = [(force_L[:, F["F_W"]], force_L[:, F["p_WC"]])]
    if shaft_force_L is not None:
        forces.append((shaft_force_L[:, F["F_W"]], shaft_force_L[:, F["p_WC"]]))
    if latch_L is not None:
        forces.append((latch_L[:, LATCH_OUTPUT["probe_wrench"]][:, 3:6], p_LP))
    F_L = np.zeros((K, 3))
    tau_C_L = np.zeros((K, 3))
    tau_T_L = np.zeros((K, 3))
    for f, p_LC in forces:
        apart = np.all(f == 0.0, axis=1)
        tau_C = np.cross(p_LC - p_LCo, f)
        tau_T = np.cross(p_LC - X_LT.translation(), -f)
        tau_C[apart] = 0.0
        tau_T[apart] = 0.0
        F_L, tau_C_L, tau_T_L = F_L + f, tau_C_L + tau_C, tau_T_L + tau_T
    return {
        "F_C": np.einsum("nji,nj->ni", R_LC, F_L),
        "tau_C": np.einsum("nji,nj->ni", R_LC, tau_C_L),
        "F_T": -F_L @ R_LT,
        "tau_T": tau_T_L @ R_LT,
    }


# ---------------------------------------------------------------------------
# The rig's own results.


@once
def loop_energy(hil: HilRun) -> np.ndarray:
    """E(t) − E(0) at every step [J] (docs/physics.md §6, the loop-energy ledger): the
    simulated spacecraft's kinetic energy minus the work the contact did on the rig's
    hardware.  Over each loop period the contact force F of its start acts while the
    hardware's relative velocity at the contact point goes from v_r[n] to v_r[n+1], so
    the period's work is F[n] · (v_r[n] + v_r[n+1]) / 2 · Δt: the work of a sampled loop's
    force along the hardware's sampled motion.  The Hertz potential and the energy the
    contact law dissipated are inside that work, so a perfect loop keeps the ledger at
    zero (within 1e-6 J over the thesis run); what remains is the energy the loop
    injected (> 0) or removed.  The shaft's contact counts as the tip's; the latches'
    axial force F_x[n] works along the tip centre's axial motion, F_x[n] (x[n+1] − x[n])
    (docs/physics.md §10.2–10.3)."""
    run, rig = hil.run, hil.rig
    ke = total_kinetic_energy(body_columns(run.x_step, run.body_layout), run.mass, run.inertia)
    power = np.zeros(max(len(run.t_step) - 1, 0))
    for geometry, force in ((rig["contact_geometry"], rig["contact_force"]), (rig.get("shaft_geometry"), rig.get("shaft_force"))):
        if geometry is not None:
            v_r = geometry[:, G["v_r_W"]]  # Both in L.
            power = power + np.einsum("ij,ij->i", force[:-1, F["F_W"]], 0.5 * (v_r[1:] + v_r[:-1]))
    work = np.concatenate(([0.0], np.cumsum(power * np.diff(run.t_step))))
    if "latch" in rig:
        latch = rig["latch"]
        work = work + np.concatenate(([0.0], np.cumsum(latch[:-1, LATCH_OUTPUT["axial_force"]] * np.diff(latch[:, LATCH_OUTPUT["x_DP"]]))))
    return ke - ke[0] - work


@once
def _simulated_tip(hil: HilRun):
    """(body columns, R_WD (K,3,3), p_WP (K,3), p_WD (K,3)) of the simulated spacecraft at
    every step: the tip centre P and the drogue frame D in W."""
    run, scenario = hil.run, hil.scenario
    series = body_columns(run.x_step, run.body_layout)
    K = len(run.t_step)
    R_WC = rotation_matrices(series["chaser_quaternion_W"])
    R_WT = rotation_matrices(series["target_quaternion_W"])
    p_WP = series["chaser_position_W"] + _rotate(R_WC, np.broadcast_to(X_CP(scenario).translation(), (K, 3)))
    X_TD_ = X_TD(scenario)
    p_WD = series["target_position_W"] + _rotate(R_WT, np.broadcast_to(X_TD_.translation(), (K, 3)))
    return series, R_WT @ X_TD_.rotation().matrix(), p_WP, p_WD


@once
def simulated_probe_in_drogue(hil: HilRun) -> np.ndarray:
    """p_DP_D (K, 3) of the simulated spacecraft at every step: what the rig is told to
    realise (the probe_tip_in_drogue_cmd of timeseries.npz)."""
    _, R_WD, p_WP, p_WD = _simulated_tip(hil)
    return np.einsum("nji,nj->ni", R_WD, p_WP - p_WD)


@once
def simulated_tip_velocity_in_drogue(hil: HilRun) -> np.ndarray:
    """v_DP_D (K, 3): the simulated tip centre's velocity as seen in the drogue frame D,
    from the plant's states (what the hardware is told to realise)."""
    series, R_WD, p_WP, _ = _simulated_tip(hil)
    v_WP = series["chaser_velocity_W"] + np.cross(series["chaser_angular_velocity_W"], p_WP - series["chaser_position_W"])
    v_WD_at_P = series["target_velocity_W"] + np.cross(series["target_angular_velocity_W"], p_WP - series["target_position_W"])
    return np.einsum("nji,nj->ni", R_WD, v_WP - v_WD_at_P)


def spacecraft_restitutions(hil: HilRun, v_D: np.ndarray) -> list[Optional[float]]:
    """e = −v_n,out / v_n,in of the simulated spacecraft at every hardware impact: their
    relative velocity at the contact along the impact's normal (the hardware contact's
    at its deepest sample, in D), before the impact's force reached the simulation (the
    sample before the hardware's onset) and after the last of it did (the first sample
    after the wrench the simulation receives has fallen below the larger of the contact
    gate and 1 % of the impact's peak, before the next impact).  With a lagging rig it
    differs from the hardware's penetration-rate restitution: it is the energy the
    spacecraft gained or lost.  `v_D` is the simulated tip's velocity in D at every step
    (`simulated_tip_velocity_in_drogue`).  None for an impact cut by the run's start or
    end, and for one during which the shaft or the latches loaded the pair too (the
    velocity change is then not the tip's alone: docs/physics.md §10.2–10.3)."""
    run, rig = hil.run, hil.rig
    g = rig["contact_geometry"]
    K = len(run.t_step)
    intervals = contact_intervals(g[:, G["penetration"]])
    if not intervals:
        return []
    others = np.zeros(K, dtype=bool)  # Steps with the shaft's or the latches' force on the pair.
    if "shaft_force" in rig:
        others |= np.any(rig["shaft_force"][:, F["F_W"]] != 0.0, axis=1)
    if "latch" in rig:
        others |= rig["latch"][:, LATCH_OUTPUT["axial_force"]] != 0.0
    R_DL = hil.frames.X_LD.rotation().inverse().matrix()
    received = np.linalg.norm(rig["measured_wrench_S"][:, 3:6], axis=1)
    received = np.where(np.isfinite(received), received, 0.0)
    out = []
    for n, (a, b) in enumerate(intervals):
        following = intervals[n + 1][0] if n + 1 < len(intervals) else K
        if a == 0 or b >= K - 1:
            out.append(None)
            continue
        deepest = a + int(np.argmax(g[a : b + 1, G["penetration"]]))
        normal = R_DL @ g[deepest, G["n_W"]]
        span = received[a:following]
        threshold = max(hil.scenario.rig.contact_gate_N, 0.01 * float(span.max()) if len(span) else 0.0)
        above = np.flatnonzero(span > threshold)
        after = a + (int(above[-1]) + 1 if len(above) else b - a + 1)
        if after >= following or after >= K:  # Still receiving the impact's force at the next impact or the run's end.
            out.append(None)
            continue
        if np.any(others[a - 1 : after + 1]):
            out.append(None)
            continue
        v_in, v_out = float(v_D[a - 1] @ normal), float(v_D[after] @ normal)
        out.append(float(-v_out / v_in) if v_in < 0.0 else None)
    return out


def friction_chatter(hil: HilRun) -> dict:
    """hil.friction_chatter: the hardware contact's friction force at the loop's Nyquist
    frequency (docs/physics.md §6.7), the RMS and the largest of |F_t[k+1] − 2F_t[k] +
    F_t[k−1]|/4 over the samples in contact with their two neighbours (a force that
    alternates ±A every sample gives A; a smooth one ≈ 0) [N]."""
    g, f = hil.rig["contact_geometry"], hil.rig["contact_force"]
    F_L = f[:, F["F_W"]]
    n = g[:, G["n_W"]]
    F_t = F_L - np.einsum("ij,ij->i", F_L, n)[:, None] * n
    touching = g[:, G["penetration"]] > 0.0
    k = np.flatnonzero(touching[1:-1] & touching[:-2] & touching[2:]) + 1
    if not len(k):
        return {"rms_N": 0.0, "max_N": 0.0, "samples": 0}
    c = np.linalg.norm(F_t[k + 1] - 2.0 * F_t[k] + F_t[k - 1], axis=1) / 4.0
    return {"rms_N": float(np.sqrt(np.mean(c**2))), "max_N": float(c.max()), "samples": int(len(k))}


def summarize_hil(hil: HilRun, reference: Optional[Reference] = None) -> dict:
    """summary.json of a HIL run: every numerical key (the hardware contact; the
    simulated spacecraft) and the `hil` block."""
    summary = summarize(hil.run)
    rig, run = hil.rig, hil.run
    iterations = rig["leg_state"][:, LEG_STATE["fk_iterations"]]
    energy = loop_energy(hil)
    simulated_tip = simulated_probe_in_drogue(hil)
    simulated_velocity = simulated_tip_velocity_in_drogue(hil)  # v_DP_D, for the spacecraft's restitution and the delays.
    error = np.linalg.norm(run.geometry_step[:, G["p_DP_D"]] - simulated_tip, axis=1)
    hardware_restitution = impact_restitutions(run.t_step, run.geometry_step[:, G["penetration"]], run.geometry_step[:, G["penetration_rate"]])
    ref_restitution = reference.restitution if reference is not None else []
    measured = rig["measured_wrench_S"]
    flags = rig["leg_state"][:, LEG_STATE["limit_flags"]]
    with np.errstate(invalid="ignore"):  # A NaN sample (fault injection) is in the log, and left out of the peaks.
        axial = np.abs(measured[:, 3])
        lateral = np.hypot(measured[:, 4], measured[:, 5])
    summary["hil"] = {
        "rig": hil.scenario.rig.name or hil.scenario_name,
        "rate_hz": hil.scenario.rig.rate_hz,
        "fk_iterations": {"max": int(iterations.max()) if len(iterations) else 0, "mean": float(iterations.mean()) if len(iterations) else 0.0},
        "tracking_error_m": {"rms": float(np.sqrt(np.mean(error**2))), "max": float(error.max())},
        # Per impact: the simulated spacecraft's (what the comparison uses), the hardware's
        # (its penetration rate) and the reference's.
        "restitution": {"hil": spacecraft_restitutions(hil, simulated_velocity), "hardware": hardware_restitution, "reference": ref_restitution},
        "friction_chatter": friction_chatter(hil),
        "loop_delay": measure_loop_delay(hil, simulated_velocity, loop_delay(hil.scenario)),
        "loop_energy_J": {"final": float(energy[-1]), "max": float(energy.max())},
        "measured_peak_force_N": {
            "axial_S": _finite_max(axial),
            "lateral_S": _finite_max(lateral),
        },
        "limits_hit": {
            name: bool(flags[:, i].max() > 0.5) for i, name in enumerate(("stroke", "velocity", "acceleration", "fk_not_converged"))
        },
        "following_error_max_m": float(rig["leg_state"][:, LEG_STATE["following_error"]].max()),
        "sensor_saturated": bool(rig["sensor_saturated"][:, 0].max() > 0.5),
        "contact_point_error_m": contact_point_error(hil),
        "compensation": compensation_summary(hil, energy),
        "faults": fault_summary(hil),
        "timing": hil.timing,
        "interlock": hil.interlock,
        "warnings": load_warnings(hil.scenario, reference) if reference is not None else [],
        "reference_peak_contact_force_N": reference_peak_contact_force(reference),
    }
    return summary


def _finite_max(values: np.ndarray) -> float:
    finite = values[np.isfinite(values)]
    return float(finite.max()) if len(finite) else 0.0


def _on_grid(t: np.ndarray, period: float) -> np.ndarray:
    """The rows of a loop log at the loop's own samples (not the sensor's extra steps)."""
    k = t / period
    return np.abs(k - np.round(k)) < 1e-6


@once
def contact_points(hil: HilRun) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(estimated p_DC (K, 3), true p_DC (K, 3), rows compared (K,)) at every loop step:
    the estimate from the sensor's reading (NaN where not valid), the hardware contact's
    point (NaN while apart), and the on-grid rows where both exist."""
    e = hil.rig["estimated_contact"]
    g = hil.rig["contact_geometry"]
    estimated = e[:, ESTIMATED_CONTACT["p_DC_D"]].copy()
    valid = e[:, ESTIMATED_CONTACT["valid"]] > 0.5
    estimated[~valid] = np.nan
    true = g[:, G["p_DC_D"]].copy()
    touching = g[:, G["penetration"]] > 0.0
    true[~touching] = np.nan
    return estimated, true, valid & touching & _on_grid(hil.run.t_step, hil.period)


def contact_point_error(hil: HilRun) -> Optional[dict]:
    """hil.contact_point_error_m: |estimated − true| over the loop steps where the
    estimate is valid and the hardware is in contact: median, p95, max and the number of
    samples; None without such a step."""
    estimated, true, rows = contact_points(hil)
    if not rows.any():
        return None
    error = np.linalg.norm(estimated[rows] - true[rows], axis=1)
    return {
        "median": float(np.median(error)),
        "p95": float(np.percentile(error, 95)),
        "max": float(error.max()),
        "samples": int(rows.sum()),
    }


def compensation_summary(hil: HilRun, energy: np.ndarray) -> dict:
    """hil.compensation: the mode and its numbers; for `passivity` the observer's final
    energy and what the controller dissipated, so that the ledger without compensation
    is (about) the ledger plus the dissipated energy."""
    scenario = hil.scenario
    mode = scenario.rig.compensation
    out = {"mode": mode, "loop_delay_s": loop_delay(scenario)}
    if mode == "prediction":
        out["horizon_s"] = prediction_horizon(scenario)
        out["leads"] = dict(zip(("velocity_s", "acceleration_s2", "jerk_s3"), prediction_leads_of(scenario)))
    if mode == "passivity":
        p = hil.rig["passivity_energy"]
        dissipated = p[:, PASSIVITY_STATE["dissipated_energy"]]
        out["observed_energy_J"] = float(p[-1, PASSIVITY_STATE["observed_energy"]])
        out["dissipated_J"] = float(dissipated[-1])
        without = energy + dissipated
        out["loop_energy_without_J"] = {"final": float(without[-1]), "max": float(without.max())}
    return out


def fault_summary(hil: HilRun) -> list[dict]:
    """hil.faults: every injected fault, its window, its numbers, and whether (and by what)
    the interlock caught it: a trip at or after its start."""
    out = []
    trip = hil.interlock
    for f in hil.scenario.rig.faults:
        entry = {"kind": FAULT_KINDS[type(f)], **dataclasses.asdict(f)}
        start = f.time_s if isinstance(f, NanSample) else f.start_s
        k0, _ = fault_window(f, hil.period)
        caught = trip is not None and trip["time_s"] >= k0 * hil.period - 1e-12
        entry["caught"] = {"reason": trip["reason"], "time_s": trip["time_s"], "after_s": trip["time_s"] - start} if caught else None
        out.append(entry)
    return out


def _tip_difference(hil: HilRun, reference: Reference) -> np.ndarray:
    """|p_DP(HIL) − p_DP(reference)| at the HIL's steps within both runs [m]."""
    t = hil.run.t_step
    t = t[t <= reference.samples["t"][-1] + 1e-12]
    return np.linalg.norm(hil.run.geometry_step[: len(t), G["p_DP_D"]] - reference.probe_tip_at(t), axis=1)


def _delta(hil: Optional[float], ref: Optional[float]) -> dict:
    out = {"hil": hil, "reference": ref, "delta": None, "relative": None}
    if hil is not None and ref is not None:
        out["delta"] = hil - ref
        out["relative"] = (hil - ref) / ref if ref != 0 else None
    return out


def compare(hil_summary: dict, hil: HilRun, reference: Reference) -> dict:
    """comparison.json: the HIL against the numerical reference on the same scenario,
    each check with its values and tolerance, and the verdict (`verdict`)."""
    reference_summary = reference.summary
    tol = hil.scenario.rig.tolerances
    h = hil_summary["hil"]
    deltas = {
        "docking_time_s": _delta(hil_summary["docking_time_s"], reference_summary["docking_time_s"]),
        "first_contact_time_s": _delta(hil_summary["first_contact_time_s"], reference_summary["first_contact_time_s"]),
        "max_penetration_m": _delta(hil_summary["max_penetration_m"], reference_summary["max_penetration_m"]),
        "peak_force_N": {
            body: {
                axis: _delta(hil_summary["peak_force_N"][body][axis], reference_summary["peak_force_N"][body][axis])
                for axis in hil_summary["peak_force_N"][body]
            }
            for body in BODIES
        },
        "restitution": [_delta(e, r) for e, r in zip(h["restitution"]["hil"], h["restitution"]["reference"])],
        "restitution_hardware": [_delta(e, r) for e, r in zip(h["restitution"]["hardware"], h["restitution"]["reference"])],
    }
    difference = _tip_difference(hil, reference)
    deltas["probe_tip_in_drogue_m"] = {"rms": float(np.sqrt(np.mean(difference**2))), "max": float(difference.max())}
    force = deltas["peak_force_N"]["chaser"]
    tip_rms = deltas["probe_tip_in_drogue_m"]["rms"]
    chatter = h["friction_chatter"]["rms_N"]
    details = {
        "same_outcome": _check(hil_summary["docked"], reference_summary["docked"], None, hil_summary["docked"] == reference_summary["docked"]),
        "docking_time": _relative_check(deltas["docking_time_s"], tol.docking_time_rel, 0.0, "s"),
        "peak_chaser_axial": _relative_check(force["axial"], tol.peak_force_rel, tol.peak_force_abs_N, "N"),
        "peak_chaser_shear": _relative_check(force["shear"], tol.peak_force_rel, tol.peak_force_abs_N, "N"),
        "probe_tip_rms": _check(tip_rms, 0.0, {"absolute": tol.tip_rms_m, "unit": "m"}, tip_rms <= tol.tip_rms_m),
        "friction_chatter": _check(chatter, 0.0, {"absolute": tol.friction_chatter_N, "unit": "N"}, chatter <= tol.friction_chatter_N),
    }
    if "capture" in hil_summary and "capture" in reference_summary:  # The latches decide capture (docs/physics.md §10.3).
        captured, reference_captured = hil_summary["capture"]["captured"], reference_summary["capture"]["captured"]
        details["same_capture"] = _check(captured, reference_captured, None, captured == reference_captured)
    checks = {name: d["passed"] for name, d in details.items()}
    result = verdict(details, hil.interlock, reference, hil_summary["impacts"])
    return {
        "scenario": hil_summary["scenario"],
        "rig": h["rig"],
        "reference": reference_summary,
        "deltas": deltas,
        "loop_energy_J": h["loop_energy_J"],
        "tolerances": dataclasses.asdict(tol),
        "checks": checks,
        "check_details": details,
        "passed": result["verdict"] == "reproduced",
        "verdict": result,
    }


def _check(hil, reference, tolerance, passed: bool) -> dict:
    numbers = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (hil, reference))
    return {"hil": hil, "reference": reference, "delta": hil - reference if numbers else None, "tolerance": tolerance, "passed": bool(passed)}


def _relative_check(delta: dict, rel: float, floor: float, unit: str) -> dict:
    """A check of `delta` (_delta) within rel·|reference|, or `floor` if larger; two
    absent values (neither docked) agree, and so do 0 and 0."""
    out = {**delta, "tolerance": {"relative": rel, "absolute": floor, "unit": unit}}
    if delta["hil"] is None or delta["reference"] is None:
        out["passed"] = delta["hil"] is None and delta["reference"] is None
    else:
        out["passed"] = bool(abs(delta["hil"] - delta["reference"]) <= max(rel * abs(delta["reference"]), floor))
    return out


def verdict(details: dict, interlock: Optional[dict], reference: Reference, impacts: int = 0) -> dict:
    """comparison.verdict: `stopped` (an interlock ended the run: which, when, against
    which limit, and the reference's value of the same quantity then and its peak in the
    same impact, the run's `impacts`-th), else `distorted` (the checks that failed, with
    their values) or `reproduced`."""
    if interlock is not None:
        stopped = dict(interlock)
        stopped["reference_value"] = _reference_value_at(reference, interlock["reason"], interlock["time_s"])
        stopped["reference_impact_peak"] = _reference_impact_peak(reference, interlock["reason"], impacts)
        return {"verdict": "stopped", "interlock": stopped, "failed": []}
    failed = [{"check": name, **{k: v for k, v in d.items() if k != "passed"}} for name, d in details.items() if not d["passed"]]
    return {"verdict": "distorted" if failed else "reproduced", "interlock": None, "failed": failed}


def _reference_value_at(reference: Reference, reason: str, t: float) -> Optional[float]:
    """The reference's value of what an interlock checks, at time t: the contact force's
    magnitude for `contact_force` (the only interlock with a counterpart in the
    numerical model), else None."""
    s = reference.samples
    if reason != "contact_force" or "contact_force_on_chaser_W" not in s:
        return None
    magnitude = np.linalg.norm(s["contact_force_on_chaser_W"], axis=1)
    return float(np.interp(t, s["t"], magnitude))


def _reference_impact_peak(reference: Reference, reason: str, impact: int) -> Optional[float]:
    """The reference's peak contact-force magnitude in its `impact`-th impact (1-based;
    None for another interlock, or where the reference has fewer impacts)."""
    s = reference.samples
    if reason != "contact_force" or "contact_force_on_chaser_W" not in s or impact < 1:
        return None
    intervals = contact_intervals(s["penetration"])
    if impact > len(intervals):
        return None
    a, b = intervals[impact - 1]
    return float(np.max(np.linalg.norm(s["contact_force_on_chaser_W"][a : b + 1], axis=1)))


def _sample_rows(t_rig: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Rows of the loop's logs at the time-series samples t (on the loop's grid)."""
    return np.clip(np.searchsorted(t_rig, t - 1e-9), 0, len(t_rig) - 1)


def _force_then_torque(wrench: np.ndarray) -> np.ndarray:
    return np.concatenate((wrench[:, 3:6], wrench[:, 0:3]), axis=1)


def hil_timeseries(hil: HilRun, reference: Optional[Reference] = None) -> dict:
    """timeseries.npz of a HIL run: every numerical array, the rig's, and the
    reference's tip path on the same times."""
    out = dict(hil.run.samples)
    rows = _sample_rows(hil.run.t_step, out["t"])
    rig = hil.rig
    out["probe_tip_in_drogue_cmd"] = simulated_probe_in_drogue(hil)[rows]
    out["leg_length_cmd"] = rig["leg_length_commands"][rows]
    out["leg_length"] = rig["leg_state"][rows][:, LEG_STATE["leg_lengths"]]
    out["leg_velocity"] = rig["leg_state"][rows][:, LEG_STATE["leg_velocities"]]
    out["true_wrench_S"] = _force_then_torque(rig["true_wrench_S"])[rows]
    out["measured_wrench_S"] = _force_then_torque(rig["measured_wrench_S"])[rows]
    energy = loop_energy(hil)
    out["loop_energy"] = energy[rows]
    estimated, true, _ = contact_points(hil)
    out["estimated_contact_point_D"] = estimated[rows]
    out["true_contact_point_D"] = true[rows]
    out["estimated_contact_zone"] = rig["estimated_contact"][rows][:, ESTIMATED_CONTACT["zone"]].astype(np.int64)
    out["following_error"] = rig["leg_state"][rows][:, LEG_STATE["following_error"]]
    if hil.scenario.rig.faults:
        out["fault_active"] = fault_activity(hil.scenario, hil.run.t_step[rows], hil.period)
    if "sample_age" in rig:
        out["sensor_sample_age"] = rig["sample_age"][rows][:, 0]
    if "passivity_energy" in rig:
        p = rig["passivity_energy"][rows]
        out["passivity_observed_energy"] = p[:, PASSIVITY_STATE["observed_energy"]]
        out["passivity_dissipated_energy"] = p[:, PASSIVITY_STATE["dissipated_energy"]]
        out["loop_energy_without_compensation"] = out["loop_energy"] + out["passivity_dissipated_energy"]
    if reference is not None:
        out["reference_probe_tip_in_drogue"] = reference.probe_tip_at(out["t"])
        if "contact_force_on_chaser_W" in reference.samples:  # For the report's impact figures and the interlock margin.
            r = reference.samples
            out["reference_contact_force"] = np.interp(out["t"], r["t"], np.linalg.norm(r["contact_force_on_chaser_W"], axis=1))
    return out


def write_hil_run(hil: HilRun, reference: Reference, out_dir: Path) -> tuple[dict, dict]:
    """Writes summary.json, comparison.json, scenario.yaml and timeseries.npz/.csv into
    `out_dir`, in that order, each atomically; returns (summary, comparison)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    summary = summarize_hil(hil, reference)
    comparison = compare(summary, hil, reference)
    samples = hil_timeseries(hil, reference)
    # summary.json first, as the numerical writer does: the run's result survives a
    # failure while the larger files are written.
    write_json(out_dir / "summary.json", summary)
    write_json(out_dir / "comparison.json", comparison)
    write_text(out_dir / "scenario.yaml", scenario_file_text(hil.scenario_name or "Scenario", hil.scenario))
    write_npz(out_dir / "timeseries.npz", samples)
    write_csv(out_dir / "timeseries.csv", samples)
    return summary, comparison
