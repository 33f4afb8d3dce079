"""Hardware requirements of the HIL rig derived from a run (README, "Results report"; thesis Table 5.1).

The rig reproduces the motion of the probe tip P relative to the drogue D: a Stewart
platform carries the probe, the drogue sits on a fixed force/torque table.  From a run's
time series this module derives what that rig must do (work envelope, rotation range,
contact force, speed, acceleration, loop rate, positioning accuracy) and checks it
against a rig specification loaded from YAML (`RigSpec`).

Everything is computed in SI units; `derive_requirements()` reports each value in the
unit a test engineer reads (mm, deg, N, m/s, m/s², ms, Hz), named in its `unit` field.
"""

import dataclasses
import math
import typing
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_load_typed

from docksim_drake.physics.events import Contact, find_contacts
from docksim_drake.core.resources import data_path
from docksim_drake.model.scenario import R_DC_ALIGNED, X_CP, X_TD, NumericalScenario, ScenarioError

# Defaults of the derivation (also the `docksim report` defaults).
DEFAULT_SAFETY_FACTOR = 1.5  # On the peak contact force [-].
DEFAULT_SAMPLES_PER_CONTACT = 20  # Loop samples within the shortest contact [-].
DEFAULT_ACCURACY_FRACTION = 0.1  # Positioning accuracy as a fraction of the peak penetration [-].
DEFAULT_RIG_FILE = data_path("models", "rig_thesis_table_5_1.yaml")

AXES = ("x", "y", "z")


@dataclass
class RigSpec:
    """What a candidate HIL rig (hexapod + F/T table) can do.  A field left out (null)
    is not checked.  Axes are those of the drogue frame D (x_D along the drogue axis)."""

    name: str = ""  # Human-readable name of the rig or of the document its numbers come from.
    work_envelope: typing.Optional[list[float]] = None  # Travel of the probe tip (the TCP) along x, y, z of D [m].
    rotation_range_deg: typing.Optional[list[float]] = None  # Rotation travel of the probe about x, y, z [deg].
    contact_force: typing.Optional[float] = None  # Largest contact force the platform and the F/T sensor take [N].
    speed: typing.Optional[float] = None  # Largest TCP speed [m/s].
    acceleration: typing.Optional[float] = None  # Largest TCP acceleration [m/s²].
    positioning_accuracy: typing.Optional[float] = None  # TCP positioning accuracy in every axis [m].
    loop_rate: typing.Optional[float] = None  # Rate of the control and measurement loop [Hz].
    # The rig's dynamics (a vendor's datasheet; docs/rig_design.md, "Checking a datasheet"):
    leg_bandwidth_hz: typing.Optional[float] = None  # The legs' closed-loop natural frequency (servo bandwidth) [Hz].
    loop_delay_s: typing.Optional[float] = None  # Total loop delay, pose command to the measured wrench in the simulation, servo lag included [s].
    sensor_rate_hz: typing.Optional[float] = None  # The F/T sensor's output sample rate [Hz].


def load_rig(filename: typing.Union[str, Path]) -> RigSpec:
    """Loads and validates a rig specification; raises ScenarioError naming the file
    and the offending field."""
    filename = Path(filename)
    if not filename.is_file():
        raise ScenarioError("rig file", f"no such file {filename}")
    try:
        raw = yaml.safe_load(filename.read_text())
    except (yaml.YAMLError, UnicodeDecodeError) as e:
        raise ScenarioError(str(filename), f"not valid YAML: {str(e).splitlines()[0]}") from None
    if not isinstance(raw, dict) or not raw:
        raise ScenarioError(str(filename), "must be a mapping of rig fields (see models/rig_thesis_table_5_1.yaml)")
    known = {f.name for f in dataclasses.fields(RigSpec)}
    for key in raw:
        if key not in known:
            raise ScenarioError(f"{filename}: {key}", f"unknown field; the fields are {', '.join(sorted(known))}")
    try:
        rig = yaml_load_typed(schema=RigSpec, filename=str(filename), defaults=RigSpec())
    except (RuntimeError, ValueError, TypeError, AssertionError) as e:
        # Find the field that fails on its own, so that the message names it.
        for key in raw:
            try:
                yaml_load_typed(schema=RigSpec, data=yaml.safe_dump({key: raw[key]}), defaults=RigSpec())
            except (RuntimeError, ValueError, TypeError, AssertionError) as e_key:
                raise ScenarioError(f"{filename}: {key}", f"bad value {raw[key]!r}: {str(e_key).splitlines()[0]}") from None
        raise ScenarioError(str(filename), str(e).splitlines()[0]) from None
    _validate_rig(rig, filename)
    return rig


def _validate_rig(rig: RigSpec, filename: Path) -> None:
    def bad(field_name: str, message: str):
        raise ScenarioError(f"{filename}: {field_name}", message)

    for name in ("work_envelope", "rotation_range_deg"):
        v = getattr(rig, name)
        if v is None:
            continue
        if len(v) != 3:
            bad(name, f"needs 3 numbers (x, y, z), got {len(v)}")
        if not all(math.isfinite(a) and a > 0 for a in v):
            bad(name, f"every axis must be a positive number, got {v}")
    for name in ("contact_force", "speed", "acceleration", "positioning_accuracy", "loop_rate", "leg_bandwidth_hz", "loop_delay_s", "sensor_rate_hz"):
        v = getattr(rig, name)
        if v is not None and not (math.isfinite(v) and v > 0):
            bad(name, f"must be a positive number, got {v}")


# ---------------------------------------------------------------------------
# Kinematics of the probe tip relative to the drogue.


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.cross(a, b)


def _rotate(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """R @ v per sample: (N,3,3) × (N,3)."""
    return np.einsum("nij,nj->ni", R, v)


def _rotate_T(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """R^T @ v per sample."""
    return np.einsum("nji,nj->ni", R, v)


@dataclass
class ProbeMotion:
    """Motion of the probe tip P relative to the drogue frame D, per sample (SI)."""

    p_DP_D: np.ndarray  # (N,3) tip centre in D [m].
    v_DP_D: np.ndarray  # (N,3) d/dt of p_DP_D, observed in D [m/s].
    a_DP_D: np.ndarray  # (N,3) d²/dt² of p_DP_D, observed in D [m/s²].
    rpy_deg: np.ndarray  # (N,3) roll-pitch-yaw of the probe relative to the aligned pose [deg].
    p_DC_D: np.ndarray  # (N,3) contact point (closest drogue point) in D [m].


def rpy_from_rotation(R: np.ndarray) -> np.ndarray:
    """(N,3) Drake roll-pitch-yaw [rad] of rotation matrices R = Rz(y) Ry(p) Rx(r)."""
    roll = np.arctan2(R[:, 2, 1], R[:, 2, 2])
    pitch = np.arcsin(np.clip(-R[:, 2, 0], -1.0, 1.0))
    yaw = np.arctan2(R[:, 1, 0], R[:, 0, 0])
    return np.stack([roll, pitch, yaw], axis=1)


def probe_motion(series: dict, scenario: NumericalScenario) -> ProbeMotion:
    """The tip's position, velocity and acceleration in D and the probe's orientation.

    Velocities come from the two bodies' logged states; accelerations from the logged
    contact forces and torques through the Newton–Euler equations of each free body
    (the contact is the only load: no gravity), so they are exact at every sample and
    need no numerical differentiation."""
    from docksim_drake.run.numerical_run import rotation_matrices, unpack_body_properties  # Lazy: keeps `docksim --help` fast.

    mass, inertia = unpack_body_properties(series["body_properties"])  # As in the run's plant Context.
    R_WC = rotation_matrices(series["chaser_quaternion_W"])
    R_WT = rotation_matrices(series["target_quaternion_W"])
    w_C = series["chaser_angular_velocity_W"]
    w_T = series["target_angular_velocity_W"]
    r_CP = _rotate(R_WC, np.broadcast_to(X_CP(scenario).translation(), w_C.shape))  # C → P, in W.
    r_TD = _rotate(R_WT, np.broadcast_to(X_TD(scenario).translation(), w_T.shape))  # T → D, in W.
    p_WP = series["chaser_position_W"] + r_CP
    p_WD = series["target_position_W"] + r_TD
    v_WP = series["chaser_velocity_W"] + _cross(w_C, r_CP)
    v_WD = series["target_velocity_W"] + _cross(w_T, r_TD)
    r = p_WP - p_WD
    r_dot = v_WP - v_WD
    v_DP_D = _rotate_T(R_WT, r_dot - _cross(w_T, r))

    # Newton–Euler for each body: a = F/m, I ω̇ = τ − ω × I ω in body axes.
    def body_accelerations(body: str, R_WB, w_W, F_B, tau_B):
        I = np.asarray(inertia[body], float)
        w_B = _rotate_T(R_WB, w_W)
        alpha_B = (tau_B - _cross(w_B, I * w_B)) / I
        return _rotate(R_WB, F_B) / mass[body], _rotate(R_WB, alpha_B)

    a_C, alpha_C = body_accelerations(
        "chaser", R_WC, w_C, series["contact_force_on_chaser_C"], series["contact_torque_on_chaser_C"]
    )
    a_T, alpha_T = body_accelerations(
        "target", R_WT, w_T, series["contact_force_on_target_T"], series["contact_torque_on_target_T"]
    )
    a_WP = a_C + _cross(alpha_C, r_CP) + _cross(w_C, _cross(w_C, r_CP))
    a_WD = a_T + _cross(alpha_T, r_TD) + _cross(w_T, _cross(w_T, r_TD))
    r_ddot = a_WP - a_WD
    a_DP_D = _rotate_T(
        R_WT, r_ddot - _cross(alpha_T, r) - 2.0 * _cross(w_T, r_dot) + _cross(w_T, _cross(w_T, r))
    )

    # D is parallel to T and P to C: R_DP = R_WT^T R_WC; relative to the aligned pose.
    R_DC = np.einsum("nji,njk->nik", R_WT, R_WC)
    R_dev = np.einsum("ij,njk->nik", R_DC_ALIGNED.matrix().T, R_DC)
    rpy = np.degrees(np.unwrap(rpy_from_rotation(R_dev), axis=0))
    p_DC_D = _rotate_T(R_WT, series["contact_point_W"] - p_WD)
    return ProbeMotion(series["probe_tip_in_drogue"], v_DP_D, a_DP_D, rpy, p_DC_D)


# ---------------------------------------------------------------------------
# Contacts.


def _f(v: float, digits: int) -> str:
    """Fixed-point text without a "-0.0" for float noise."""
    text = f"{v:.{digits}f}"
    return text[1:] if text.startswith("-") and float(text) == 0.0 else text


def _side(y: float, z: float) -> str:
    """The side of the drogue a contact point is on, by its azimuth about x_D."""
    if math.hypot(y, z) < 1e-9:
        return "axis"
    az = math.degrees(math.atan2(z, y))
    return ("+y", "+z", "−y", "−z")[int(((az + 45.0) % 360.0) // 90.0)]


def contact_table(series: dict, motion: ProbeMotion, contacts: list[Contact]) -> list[dict]:
    """One row per contact, in display units (ms, mm, N, m/s)."""
    zone_names = [str(z) for z in series["zone_names"]]
    F = np.linalg.norm(series["contact_force_on_chaser_W"], axis=1)
    rows = []
    for i, c in enumerate(contacts):
        sl = slice(c.first, c.last + 1)
        k = c.first + int(np.argmax(series["penetration"][sl]))
        zones = []
        for code in series["zone"][sl]:
            name = zone_names[int(code)]
            if name != "none" and name not in zones:
                zones.append(name)
        y, z = motion.p_DC_D[k, 1], motion.p_DC_D[k, 2]
        rows.append(
            {
                "index": i + 1,
                "t_on_s": c.t_on,
                "t_off_s": c.t_off,
                "duration_ms": c.duration * 1e3,
                "complete": c.complete,
                "zones": zones,
                "side": _side(y, z),
                "contact_point_D_mm": [float(v) * 1e3 for v in motion.p_DC_D[k]],
                "peak_penetration_mm": float(series["penetration"][k]) * 1e3,
                "peak_force_N": float(F[sl].max()),
                "approach_speed_m_s": float(max(0.0, series["penetration_rate"][sl].max())),
            }
        )
    return rows


# ---------------------------------------------------------------------------
# Requirements.


def _req(label, value, unit, derivation, rig_field=None, rig_axis=None, rig_scale=1.0, rig_is_max=True, **extra):
    return {
        "label": label,
        "value": value,
        "unit": unit,
        "derivation": derivation,
        "rig_field": rig_field,
        "rig_axis": rig_axis,
        "rig_scale": rig_scale,
        "rig_is_max": rig_is_max,
        **extra,
    }


def _envelope_requirements(motion: ProbeMotion) -> dict:
    """The work envelope per axis of D: the range of the probe-tip centre p_DP."""
    reqs = {}
    p = motion.p_DP_D
    for i, ax in enumerate(AXES):
        lo, hi = float(p[:, i].min()), float(p[:, i].max())
        reqs[f"work_envelope_{ax}"] = _req(
            f"Work envelope, {ax}_D",
            (hi - lo) * 1e3,
            "mm",
            f"Range (max − min) of the probe-tip centre's {ax} coordinate in the drogue frame D over the run "
            f"(timeseries `probe_tip_in_drogue`): {_f(lo * 1e3, 1)} mm to {_f(hi * 1e3, 1)} mm.",
            "work_envelope",
            i,
            1e3,
            min_mm=lo * 1e3,
            max_mm=hi * 1e3,
        )
    return reqs


def _rotation_requirements(motion: ProbeMotion) -> dict:
    """The rotation range per axis: the range of the probe's roll, pitch and yaw."""
    reqs = {}
    names = ("roll (about x)", "pitch (about y)", "yaw (about z)")
    for i, ax in enumerate(AXES):
        a = motion.rpy_deg[:, i]
        lo, hi = float(a.min()), float(a.max())
        reqs[f"rotation_range_{ax}"] = _req(
            f"Rotation range, {names[i]}",
            hi - lo,
            "deg",
            f"Range of the probe's {names[i].split()[0]} angle relative to the aligned pose (roll-pitch-yaw of the "
            f"chaser axes relative to the drogue axis, as in `initial.misalignment_deg`): {_f(lo, 2)}° to {_f(hi, 2)}°.",
            "rotation_range_deg",
            i,
            1.0,
            min_deg=lo,
            max_deg=hi,
        )
    return reqs


def _force_requirement(series: dict, t: np.ndarray, safety_factor: float) -> dict:
    """The peak contact force, times the safety factor."""
    reqs = {}
    F = np.linalg.norm(series["contact_force_on_chaser_W"], axis=1)
    k = int(np.argmax(F)) if len(F) else 0
    F_peak = float(F[k]) if len(F) else 0.0
    reqs["peak_contact_force"] = _req(
        "Peak contact force × safety factor",
        F_peak * safety_factor,
        "N",
        f"Largest magnitude of the contact force (on the probe, equal and opposite on the drogue), "
        f"{F_peak:.0f} N at t = {t[k]:.4f} s, times the safety factor {safety_factor:g}.",
        "contact_force",
        peak_N=F_peak,
        safety_factor=safety_factor,
    )
    return reqs


def _motion_requirements(motion: ProbeMotion, t: np.ndarray) -> dict:
    """The peak speed and acceleration of the probe tip relative to the drogue."""
    reqs = {}
    speed = np.linalg.norm(motion.v_DP_D, axis=1)
    k = int(np.argmax(speed))
    reqs["peak_probe_speed"] = _req(
        "Peak probe-tip speed relative to the drogue",
        float(speed[k]),
        "m/s",
        f"Largest |d/dt p_DP| observed in D (the TCP speed the platform must reach), from the two bodies' "
        f"logged states; at t = {t[k]:.4f} s (at t = 0: {speed[0]:.4f} m/s).",
        "speed",
    )
    accel = np.linalg.norm(motion.a_DP_D, axis=1)
    k = int(np.argmax(accel))
    reqs["peak_probe_acceleration"] = _req(
        "Peak probe-tip acceleration relative to the drogue",
        float(accel[k]),
        "m/s²",
        f"Largest |d²/dt² p_DP| observed in D, from the bodies' states and the logged contact forces and "
        f"torques (Newton–Euler of each body); at t = {t[k]:.4f} s (= {accel[k] / 9.80665:.1f} g).",
        "acceleration",
    )
    return reqs


def _contact_requirements(contacts: list[Contact], table: list[dict], samples_per_contact: int) -> dict:
    """The shortest complete contact and the loop rate that samples it `samples_per_contact` times."""
    reqs = {}
    complete = [(i, c) for i, c in enumerate(contacts) if c.complete]
    if complete:
        i, c = min(complete, key=lambda ic: ic[1].duration)
        shortest = c.duration
        dur_text = (
            f"Shortest of the {len(complete)} complete contacts (penetration δ > 0, onset and release "
            f"interpolated between samples): contact {i + 1}, from t = {c.t_on:.4f} s, on the "
            f"{', '.join(table[i]['zones']) or 'drogue'}."
        )
        rate = samples_per_contact / shortest
        rate_text = (
            f"{samples_per_contact} samples within the shortest contact ({shortest * 1e3:.2f} ms): "
            f"{samples_per_contact} / {shortest * 1e3:.2f} ms.  With N samples a half-sine force pulse's "
            f"sampled peak is within {100 * (1 - math.cos(math.pi / (2 * samples_per_contact))):.1f} % of the true peak."
        )
    else:
        shortest, rate = None, None
        why = "no contact" if not contacts else "no complete contact (the run starts or ends in contact)"
        dur_text = f"Undefined: {why} in the run."
        rate_text = f"Undefined: {why} in the run."
    reqs["shortest_contact_duration"] = _req(
        "Shortest contact duration", None if shortest is None else shortest * 1e3, "ms", dur_text
    )
    reqs["loop_rate"] = _req("Loop rate", rate, "Hz", rate_text, "loop_rate", samples_per_contact=samples_per_contact)
    return reqs


def _accuracy_requirement(series: dict, t: np.ndarray, scenario: NumericalScenario, accuracy_fraction: float) -> dict:
    """The positioning accuracy: a fraction of the peak penetration."""
    reqs = {}
    pen = float(max(0.0, series["penetration"].max())) if len(t) else 0.0
    if pen > 0.0:
        err = 100.0 * ((1.0 + accuracy_fraction) ** scenario.contact.exponent - 1.0)
        acc = accuracy_fraction * pen
        acc_text = (
            f"{accuracy_fraction:g} × the peak penetration ({pen * 1e3:.4f} mm): a position error of this size "
            f"changes the Hertz force K_c δ^{scenario.contact.exponent:g} at the peak by up to {err:.0f} %."
        )
    else:
        acc, acc_text = None, "Undefined: no contact in the run."
    reqs["positioning_accuracy"] = _req(
        "Positioning accuracy",
        None if acc is None else acc * 1e3,
        "mm",
        acc_text,
        "positioning_accuracy",
        rig_scale=1e3,
        rig_is_max=False,
        accuracy_fraction=accuracy_fraction,
    )
    return reqs


def derive_requirements(
    series: dict,
    scenario: NumericalScenario,
    *,
    safety_factor: float = DEFAULT_SAFETY_FACTOR,
    samples_per_contact: int = DEFAULT_SAMPLES_PER_CONTACT,
    accuracy_fraction: float = DEFAULT_ACCURACY_FRACTION,
) -> tuple[dict, list[dict]]:
    """The requirements the run puts on the rig, and the table of its contacts.

    Returns ({key: requirement}, contacts).  Each requirement has `label`, `value` (in
    `unit`; None when the run does not define it, e.g. no contact), `unit` and
    `derivation` (a sentence saying how the value follows from the run)."""
    check_options(safety_factor, samples_per_contact, accuracy_fraction)
    t = series["t"]
    motion = probe_motion(series, scenario)
    contacts = find_contacts(t, series["penetration"])
    table = contact_table(series, motion, contacts)
    reqs = {
        **_envelope_requirements(motion),
        **_rotation_requirements(motion),
        **_force_requirement(series, t, safety_factor),
        **_motion_requirements(motion, t),
        **_contact_requirements(contacts, table, samples_per_contact),
        **_accuracy_requirement(series, t, scenario, accuracy_fraction),
    }
    return reqs, table


DEFAULT_RESTITUTION_TOLERANCE = 0.05  # The impact restitution error a loop delay may cause [-].
SERVO_DAMPING_RATIO = 0.7  # ζ assumed for the leg bandwidth a delay budget implies [-] (the default rig's, diagrams/hil.yaml).
LOOP_DELAY_RULE = 5.57  # e_HIL/e ≈ exp(5.57 τ/T_c) for a Hertz impact (docs/physics.md §6.2) [-].


def dynamic_requirements(
    reqs: dict,
    hil_scenario=None,
    hil_summary: typing.Optional[dict] = None,
    comparison: typing.Optional[dict] = None,
    samples_per_contact: int = DEFAULT_SAMPLES_PER_CONTACT,
    restitution_tolerance: float = DEFAULT_RESTITUTION_TOLERANCE,
) -> dict:
    """The rig's dynamic requirements from one run (docs/rig_design.md, "Checking a
    datasheet"): the leg bandwidth, the total loop delay and the sensor's sample rate.

    A HIL run whose verdict is `reproduced` shows its own rig sufficient: the bandwidth of
    its legs, the loop delay measured in its assembled loop (hil.loop_delay) and its
    sensor's rate.  Otherwise (a numerical run, or a HIL run that did not reproduce) they
    follow from the shortest complete contact T_c: the delay that changes an impact's
    restitution by `restitution_tolerance`, τ = T_c·ln(1 + ε)/5.57 (docs/physics.md §6.2);
    the legs whose servo lag 2ζ/ω_n alone is that delay (§6.3, ζ = 0.7); the sensor
    rate giving `samples_per_contact` readings in the contact (as the loop rate)."""
    out = {}
    shortest = reqs.get("shortest_contact_duration", {}).get("value")  # [ms]
    verdict = ((comparison or {}).get("verdict") or {}).get("verdict")
    if hil_scenario is not None and verdict == "reproduced":
        rig = hil_scenario.rig
        h, s = rig.hexapod, rig.sensor
        delay = (hil_summary or {}).get("hil", {}).get("loop_delay") or {}
        f_n = None if h.ideal else h.servo.natural_frequency_hz
        rate = rig.rate_hz if s.ideal or s.sample_rate_hz is None else s.sample_rate_hz
        shown = f"this HIL run reproduced the reference (verdict `reproduced`) with"
        out["leg_bandwidth"] = _req(
            "Leg bandwidth (servo natural frequency)", f_n, "Hz",
            f"{shown} legs of {f_n:g} Hz (ζ {h.servo.damping_ratio:g})" if f_n is not None else
            "The run's hexapod is ideal (no servo): it shows no bandwidth sufficient; run `docksim rig-design`.",
            "leg_bandwidth_hz")
        total = delay.get("total_s")
        out["loop_delay"] = _req(
            "Total loop delay", None if total is None else total * 1e3, "ms",
            f"{shown} a loop delay of {total * 1e3:.3f} ms, measured in its assembled loop on the first impact (hil.loop_delay)"
            if total is not None else "Undefined: the run has no clean first impact to measure the loop delay on.",
            "loop_delay_s", rig_scale=1e3, rig_is_max=False)
        out["sensor_rate"] = _req("F/T sensor sample rate", rate, "Hz", f"{shown} a sensor sampling at {rate:g} Hz", "sensor_rate_hz")
        return out
    why = "" if verdict is None else f" (this HIL run's verdict is `{verdict}`: its rig is not shown sufficient)"
    if shortest is None:
        text = f"Undefined: no complete contact in the run{why}."
        out["loop_delay"] = _req("Total loop delay", None, "ms", text, "loop_delay_s", rig_scale=1e3, rig_is_max=False)
        out["leg_bandwidth"] = _req("Leg bandwidth (servo natural frequency)", None, "Hz", text, "leg_bandwidth_hz")
        out["sensor_rate"] = _req("F/T sensor sample rate", None, "Hz", text, "sensor_rate_hz")
        return out
    T_c = shortest * 1e-3
    tau = T_c * math.log(1.0 + restitution_tolerance) / LOOP_DELAY_RULE
    f_n = 2.0 * SERVO_DAMPING_RATIO / (2.0 * math.pi * tau)
    out["loop_delay"] = _req(
        "Total loop delay", tau * 1e3, "ms",
        f"The delay τ that changes the shortest contact's ({shortest:.2f} ms) restitution by {100 * restitution_tolerance:g} %: "
        f"e_HIL/e ≈ exp(5.57 τ/T_c) (docs/physics.md §6.2), τ = T_c·ln(1 + {restitution_tolerance:g})/5.57{why}.",
        "loop_delay_s", rig_scale=1e3, rig_is_max=False)
    out["leg_bandwidth"] = _req(
        "Leg bandwidth (servo natural frequency)", f_n, "Hz",
        f"Legs whose servo lag 2ζ/ω_n (ζ = {SERVO_DAMPING_RATIO:g}, docs/physics.md §6.3) is the whole delay budget "
        f"{tau * 1e3:.3f} ms, without compensation{why}.",
        "leg_bandwidth_hz")
    out["sensor_rate"] = _req(
        "F/T sensor sample rate", samples_per_contact / T_c, "Hz",
        f"{samples_per_contact} readings within the shortest contact ({shortest:.2f} ms), as the loop rate{why}.",
        "sensor_rate_hz")
    return out


def check_options(safety_factor: float, samples_per_contact: int, accuracy_fraction: float) -> None:
    if not (math.isfinite(safety_factor) and safety_factor >= 1.0):
        raise ScenarioError("safety factor", f"must be a number ≥ 1, got {safety_factor}")
    if isinstance(samples_per_contact, bool) or not isinstance(samples_per_contact, (int, np.integer)) or samples_per_contact < 1:
        raise ScenarioError("samples per contact", f"must be a whole number ≥ 1, got {samples_per_contact}")
    if not (math.isfinite(accuracy_fraction) and 0.0 < accuracy_fraction <= 1.0):
        raise ScenarioError("accuracy fraction", f"must be in (0, 1], got {accuracy_fraction}")


def check_rig(reqs: dict, rig: typing.Optional[RigSpec]) -> dict:
    """The requirements with `rig_value` (in the requirement's unit), `criterion` and
    `pass` (True/False; None when the rig does not specify it or the run does not
    define the requirement).  Returns the dict written to requirements.json."""
    out = {}
    for key, r in reqs.items():
        r = dict(r)
        field_name, axis, scale, is_max = (r.pop(k) for k in ("rig_field", "rig_axis", "rig_scale", "rig_is_max"))
        rig_value = None
        if rig is not None and field_name is not None:
            v = getattr(rig, field_name)
            if v is not None and axis is not None:
                v = v[axis]
            rig_value = None if v is None else float(v) * scale
        if field_name is None:
            r["criterion"] = "informative (sets the loop rate)"
        else:
            r["criterion"] = "rig ≥ required" if is_max else "rig ≤ required"
        if rig_value is None or r["value"] is None:
            r["pass"] = None
        elif is_max:
            r["pass"] = bool(rig_value >= r["value"] * (1.0 - 1e-12))
        else:
            r["pass"] = bool(rig_value <= r["value"] * (1.0 + 1e-12))
        r["rig_value"] = rig_value
        # Key order for a reader: what, how much, against what, verdict, why.
        out[key] = {k: r[k] for k in ("label", "value", "unit", "rig_value", "criterion", "pass", "derivation")}
        out[key].update({k: v for k, v in r.items() if k not in out[key]})
    return out


def overall_pass(checked: dict) -> typing.Optional[bool]:
    """False if any checked requirement fails, True if all checked pass, None if none checked."""
    verdicts = [r["pass"] for r in checked.values() if r["pass"] is not None]
    if not verdicts:
        return None
    return all(verdicts)
