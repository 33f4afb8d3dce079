"""The HIL loop's delay budget, measured in the assembled closed loop (docs/physics.md
§6.6, docs/hil_rig.md "The loop's delays").

The stimulus is the run's first impact: a pulse of contact force that starts in the
hardware contact and travels around the loop, through the sensor to the simulation and
back through the command to the hexapod.  Every stage's input and output are logged at
the loop's samples, so each stage's delay is the shift of the pulse between them: the
difference of the pulse's centroids Σ k·s_k / Σ s_k, in loop samples.  For a pure delay
of N samples this is N exactly; for a linear stage of unit DC gain (the anti-alias
filter, the leg servo) it is its low-frequency group delay Σ k·h_k, the figure the
small-lag rule of docs/physics.md §6.3 uses; for the sensor's sample-and-hold it is the
average age of the held reading.

The pulses: for the force stages, the force channel of the wrench that the impact moves
most, less its mean before the impact (the sensor's bias); for the motion stages, the
change per sample of the probe tip's velocity along the direction the impact changes
most; for the simulation's own step, |Δ(m_T v_T)|/T, the target's momentum change per
sample.  The added latencies are pure delays, found as the whole shift that maps one
log onto the other (exactly, on an ideal rig).

Nothing here reads the configuration: `configured` delays (hil_scenario.loop_delay) are
reported beside the measured ones, for the reader to compare.
"""

from __future__ import annotations

import math
from typing import Optional

import numpy as np

from docksim_drake.physics.events import contact_intervals
from docksim_drake.run.numerical_run import body_columns, rotation_matrices
from docksim_drake.physics.relative_kinematics import CONTACT_GEOMETRY as G
from docksim_drake.physics.vectors import FRAME_KINEMATICS

# The stages in loop order, from the simulation's state back to it.
STAGES = (
    "platform_command",  # The simulated pose to the platform command (memoryless).
    "command_latency",  # The added command delay.
    "hexapod",  # The command the hexapod receives to its achieved pose: its own sample and its servo.
    "contact",  # The achieved pose to the hardware contact's force (memoryless).
    "sensor_filter",  # The true wrench to the signal before the sample-and-hold (the anti-alias filter).
    "sensor_hold",  # That signal to the sensor's reading (its own sample rate).
    "measurement_latency",  # The reading to what the simulation receives.
    "loop_period",  # What the simulation receives to its state (the discrete plant's step).
)

MOTION_TAIL_S = 0.04  # How long after the impact the motion stages are followed (the leg servo's tail) [s].
FORCE_TAIL_SAMPLES = 60  # ... and the force stages (the filter's and the hold's tails) [loop samples].
LEAD_SAMPLES = 20  # Samples before the impact, for the baseline.
MAX_SHIFT = 64  # The longest pure delay looked for [loop samples].


def centroid(pulse: np.ndarray) -> Optional[float]:
    """Σ k·s_k / Σ s_k of a pulse (None if it sums to zero)."""
    total = float(np.sum(pulse))
    if not abs(total) > 0.0 or not math.isfinite(total):
        return None
    return float(np.sum(np.arange(len(pulse)) * pulse) / total)


def _shift(u: np.ndarray, y: np.ndarray) -> Optional[float]:
    cu, cy = centroid(u), centroid(y)
    return None if cu is None or cy is None else cy - cu


def pure_delay(u: np.ndarray, y: np.ndarray, window: slice) -> Optional[float]:
    """The whole number of samples d ≤ MAX_SHIFT for which y[k] = u[k − d] fits best over
    the rows of `window` where y is non-zero (a contact gate downstream zeroes the rest);
    None where nothing fits."""
    rows = np.arange(window.start, window.stop)
    rows = rows[np.any(y[rows] != 0.0, axis=1) & (rows >= MAX_SHIFT)]
    if not len(rows):
        return None
    scale = float(np.max(np.abs(y[rows]))) or 1.0
    errors = [float(np.mean(np.abs(y[rows] - u[rows - d]))) / scale for d in range(MAX_SHIFT + 1)]
    d = int(np.argmin(errors))
    return float(d) if errors[d] < 0.05 else None


def _force_pulses(signals: list[np.ndarray], window: slice, lead: slice) -> list[np.ndarray]:
    """The pulses of several wrench logs (WrenchVector rows) over `window`: the force
    channel the first signal's pulse moves most, signed so that its pulse is positive,
    less each signal's mean over `lead` (the bias and the noise before the impact)."""
    forces = [s[window, 3:6] - np.mean(s[lead, 3:6], axis=0) for s in signals]
    channel = int(np.argmax(np.max(np.abs(forces[0]), axis=0)))
    sign = 1.0 if forces[0][np.argmax(np.abs(forces[0][:, channel])), channel] > 0 else -1.0
    return [sign * f[:, channel] for f in forces]


def _tip_velocities(kinematics: np.ndarray, p_PlP: np.ndarray) -> np.ndarray:
    """The probe tip's velocities (K, 3) in L of platform motions (FRAME_KINEMATICS rows)."""
    q = kinematics[:, FRAME_KINEMATICS["quaternion"]]
    R = rotation_matrices(q / np.linalg.norm(q, axis=1, keepdims=True))
    return kinematics[:, FRAME_KINEMATICS["v"]] + np.cross(kinematics[:, FRAME_KINEMATICS["w"]], np.einsum("nij,j->ni", R, p_PlP))


def _velocity_pulses(signals: list[np.ndarray], window: slice) -> list[np.ndarray]:
    """The pulses of several velocity logs (K, 3) over `window`: the change per sample
    Δv_k = v[k] − v[k−1] of the channel the first signal's impact changes most, signed so
    that its pulse is positive (a velocity step's centroid is its delay)."""
    changes = [s[window] - s[window.start - 1 : window.stop - 1] for s in signals]
    channel = int(np.argmax(np.abs(np.sum(changes[0], axis=0))))
    sign = 1.0 if np.sum(changes[0][:, channel]) > 0 else -1.0
    return [sign * c[:, channel] for c in changes]


def measure_loop_delay(hil, simulated_tip_velocity_D: np.ndarray, configured: dict) -> Optional[dict]:
    """hil.loop_delay of summary.json: every stage's delay measured on the run's first
    impact (module docstring), in samples and seconds, beside its configured value
    (`configured`: hil_scenario.loop_delay, seconds); None without an impact.

    `hil` is a hil_results.HilRun; `simulated_tip_velocity_D` the simulated tip's velocity in
    the drogue frame at every step (hil_results.simulated_tip_velocity_in_drogue)."""
    rig, run, T = hil.rig, hil.run, hil.period
    penetration = rig["contact_geometry"][:, G["penetration"]]
    impacts = contact_intervals(penetration)
    if not impacts:
        return None
    a, b = impacts[0]
    following = impacts[1][0] if len(impacts) > 1 else len(penetration)
    if a < LEAD_SAMPLES + 1 or b >= len(penetration) - 2:
        return None  # An impact at the run's start or end: no clean pulse.
    lead = slice(a - LEAD_SAMPLES, a)
    motion = slice(a - 3, min(b + int(round(MOTION_TAIL_S / T)), following))
    forces = slice(a - 3, min(b + FORCE_TAIL_SAMPLES, following))
    shifts: dict[str, Optional[float]] = {}

    # Motion: the simulated tip's velocity (carried from D into L), the command's, what
    # the hexapod receives, the achieved motion.
    frames = hil.frames
    p_PlP = frames.X_PlP.translation()
    simulated_L = simulated_tip_velocity_D @ frames.X_LD.rotation().matrix().T
    command = _tip_velocities(rig["platform_command"], p_PlP)
    received = _tip_velocities(rig["hexapod_command"], p_PlP)
    achieved = _tip_velocities(rig["platform_kinematics"], p_PlP)
    simulated_pulse, command_pulse, achieved_pulse = _velocity_pulses([simulated_L, command, achieved], motion)
    received_pulse = _velocity_pulses([simulated_L, received], motion)[1]
    shifts["platform_command"] = _shift(simulated_pulse, command_pulse)
    shifts["command_latency"] = pure_delay(rig["platform_command"], rig["hexapod_command"], motion)
    shifts["hexapod"] = _shift(received_pulse, achieved_pulse)
    # The contact: the achieved pose's penetration to the hardware's force, both of the
    # same sample: the first sample with a force, against the first in contact.
    force_onset = np.flatnonzero(np.linalg.norm(rig["contact_force"][a - 1 : b + 2, 12:15], axis=1) > 0.0)
    shifts["contact"] = float(force_onset[0] - 1) if len(force_onset) else None
    true, filtered, reading = _force_pulses([rig["true_wrench_S"], rig["filtered_wrench_S"], rig["sensor_reading_S"]], forces, lead)
    shifts["sensor_filter"] = _shift(true, filtered)
    shifts["sensor_hold"] = _shift(filtered, reading)
    shifts["measurement_latency"] = pure_delay(rig["sensor_reading_S"], rig["measured_wrench_S"], forces)
    # The simulation's step: the force it receives (its magnitude) to the target's
    # momentum change per sample (the received wrench acts on the target at S).
    target = body_columns(run.x_step, run.body_layout)["target_velocity_W"] * run.mass["target"]
    dp = np.linalg.norm(target[forces] - target[forces.start - 1 : forces.stop - 1], axis=1) / T
    received_force = np.linalg.norm(rig["measured_wrench_S"][forces, 3:6], axis=1)
    shifts["loop_period"] = _shift(received_force, dp)

    configured_samples = {
        "platform_command": 0.0,
        "command_latency": configured["command_latency"] / T,
        "hexapod": (configured["hexapod_sample"] + configured["servo_lag"]) / T,
        "contact": 0.0,
        "sensor_filter": configured["sensor_filter"] / T,
        "sensor_hold": configured["sensor_hold"] / T,
        "measurement_latency": configured["measurement_latency"] / T,
        "loop_period": 1.0,
    }
    stages = []
    for name in STAGES:
        d = shifts[name]
        stages.append(
            {
                "stage": name,
                "samples": d,
                "seconds": None if d is None else d * T,
                "configured_samples": configured_samples[name],
            }
        )
    measured_total = [s["samples"] for s in stages]
    total = None if any(d is None for d in measured_total) else float(sum(measured_total))
    return {
        "stimulus": {"impact": 1, "time_s": float(run.t_step[a])},
        "stages": stages,
        "total_samples": total,
        "total_s": None if total is None else total * T,
        "configured_total_samples": float(sum(configured_samples.values())),
    }
