"""The schema of a run folder's summary.json and timeseries.npz (README, "Outputs"),
checked before anything reads them (`docksim report`): keys, types, shapes, dtypes,
zone codes, and a strictly increasing time axis.  A tampered or foreign file is a
ReportError naming the file and the key, never a crash halfway through a report."""

from __future__ import annotations

import math
from typing import Any, Optional

import numpy as np

from docksim_drake.core.errors import UserError
from docksim_drake.physics.geometry import ZONE_NAMES
from docksim_drake.physics.shaft_geometry import SHAFT_ZONE_NAMES
from docksim_drake.model.scenario import BODIES
from docksim_drake.run.numerical_run import STATUSES


class ReportError(UserError, ValueError):
    """A run folder the report cannot be made from; the message names the folder or
    file at fault (`path`)."""

    def __init__(self, path: str, message: str, *, role: Optional[str] = None, mentions=()):
        super().__init__(message, subject=path, role=role, mentions=mentions)
        self.path = path


ScenarioError = ReportError  # The name the checks below raise.

_NUMBER = "number"
_OPTIONAL_NUMBER = "number or null"
_COUNT = "count"


def _axes(*names):
    return {n: _NUMBER for n in names}


# summary.json: key → a type name, or a nested schema.  `reason` is optional (run
# folders written before it existed have none).
SUMMARY_SCHEMA: dict[str, Any] = {
    "scenario": "text",
    "status": "status",
    "docked": "boolean",
    "docking_time_s": _OPTIONAL_NUMBER,
    "capture_time_s": _OPTIONAL_NUMBER,
    "first_contact_time_s": _OPTIONAL_NUMBER,
    "impacts": _COUNT,
    "zones_touched": "zones",
    "max_penetration_m": _NUMBER,
    "peak_force_N": {b: _axes("x", "y", "z", "axial", "shear", "norm") for b in BODIES},
    "peak_torque_Nm": {b: _axes("x", "y", "z", "norm") for b in BODIES},
    "momentum_drift": _axes("linear_Ns", "angular_Nms"),
    "energy_J": _axes("initial_kinetic", "final_kinetic", "dissipated"),
    "sim_time_s": _NUMBER,
    "wall_time_s": _NUMBER,
    "realtime_factor": _NUMBER,
    "steps": _COUNT,
}
OPTIONAL_SUMMARY_KEYS = {
    "reason": "text or null",
    "compile_time_s": _NUMBER,  # The JIT compile during the loop, not in wall_time_s (README "Performance").
    # Runs with the shaft as a contact (docs/physics.md §10.2).
    "shaft_contacts": {
        "impacts": _COUNT,
        "first_contact_time_s": _OPTIONAL_NUMBER,
        "peak_normal_force_N": _NUMBER,
        "max_penetration_m": _NUMBER,
    },
    # Runs with latches (docs/physics.md §10.3).
    "capture": {
        "captured": "boolean",
        "latch_time_s": _OPTIONAL_NUMBER,
        "docked_not_captured": "boolean",
        "peak_latch_force_N": _NUMBER,
    },
}

# timeseries.npz: array → (trailing shape, dtype kinds).  Per-sample arrays have N rows.
_V3 = ((3,), "f")
PER_SAMPLE_ARRAYS: dict[str, tuple] = {
    "t": ((), "f"),
    **{f"{b}_{q}": ((4,) if q == "quaternion_W" else (3,), "f") for b in BODIES for q in ("position_W", "quaternion_W", "velocity_W", "angular_velocity_W")},
    "probe_tip_in_drogue": _V3,
    "penetration": ((), "f"),
    "zone": ((), "iu"),
    "contact_point_W": _V3,
    "contact_force_on_chaser_W": _V3,
    "contact_force_on_chaser_C": _V3,
    "contact_torque_on_chaser_C": _V3,
    "contact_force_on_target_T": _V3,
    "contact_torque_on_target_T": _V3,
    "normal_force": ((), "f"),
    "friction_force": ((), "f"),
    "slip_speed": ((), "f"),
    "penetration_rate": ((), "f"),
}
OPTIONAL_PER_SAMPLE_ARRAYS = {
    "contact_normal_W": _V3,
    # Only with the shaft as a contact (probe.shaft, docs/physics.md §10.2).
    "shaft_penetration": ((), "f"),
    "shaft_contact_point_W": _V3,
}


class Nullable:
    """A schema entry that may be null."""

    def __init__(self, spec):
        self.spec = spec


class ListOf:
    """A schema entry that is a list, each item of `spec`."""

    def __init__(self, spec):
        self.spec = spec


def _check_value(value, spec, where: str, label: str) -> None:
    def bad(expected: str):
        raise ScenarioError(label, f"{where} must be {expected}, got {value!r:.80}")

    if isinstance(spec, Nullable):
        if value is not None:
            _check_value(value, spec.spec, where, label)
        return
    if isinstance(spec, ListOf):
        if not isinstance(value, list):
            bad("a list")
        for i, item in enumerate(value):
            _check_value(item, spec.spec, f"{where}[{i}]", label)
        return
    if isinstance(spec, dict):
        if not isinstance(value, dict):
            bad("an object")
        for key, sub in spec.items():
            if key not in value:
                raise ScenarioError(label, f"no key {where}.{key}")
            _check_value(value[key], sub, f"{where}.{key}", label)
        return
    is_number = isinstance(value, (int, float)) and not isinstance(value, bool)
    if spec == _NUMBER:
        if not is_number or not math.isfinite(value) and not (where.endswith("realtime_factor") and value == math.inf):
            bad("a finite number")
    elif spec == _OPTIONAL_NUMBER:
        if value is not None and (not is_number or not math.isfinite(value)):
            bad("a finite number or null")
    elif spec == _COUNT:
        if not isinstance(value, int) or isinstance(value, bool) or value < 0:
            bad("a whole number ≥ 0")
    elif spec == "text":
        if not isinstance(value, str):
            bad("text")
    elif spec == "text or null":
        if value is not None and not isinstance(value, str):
            bad("text or null")
    elif spec == "boolean":
        if not isinstance(value, bool):
            bad("true or false")
    elif spec == "status":
        if value not in STATUSES:
            bad(f"one of {', '.join(STATUSES)}")
    elif spec == "zones":
        if not isinstance(value, list) or not all(isinstance(z, str) and z in ZONE_NAMES + SHAFT_ZONE_NAMES for z in value):
            bad(f"a list of zone names ({', '.join(ZONE_NAMES + SHAFT_ZONE_NAMES)})")


def check_summary(summary, label: str = "summary.json") -> None:
    """Raises ScenarioError(label, ...) unless `summary` has summary.json's schema."""
    if not isinstance(summary, dict):
        raise ScenarioError(label, "must be a JSON object")
    for key, spec in SUMMARY_SCHEMA.items():
        if key not in summary:
            raise ScenarioError(label, f"no key {key!r} (not written by docksim numerical?)")
        _check_value(summary[key], spec, key, label)
    for key, spec in OPTIONAL_SUMMARY_KEYS.items():
        if key in summary:
            _check_value(summary[key], spec, key, label)


def check_timeseries(series: dict, label: str = "timeseries.npz") -> int:
    """Raises ScenarioError(label, ...) unless `series` (the arrays of a
    timeseries.npz) has its schema; returns the number of samples N."""
    for key in PER_SAMPLE_ARRAYS:
        if key not in series:
            raise ScenarioError(label, f"no array {key!r} (not written by docksim numerical?)")
    for key in ("zone_names", "body_properties"):
        if key not in series:
            raise ScenarioError(label, f"no array {key!r} (not written by docksim numerical?)")
    t = series["t"]
    if t.ndim != 1:
        raise ScenarioError(label, f"array 't' must be one-dimensional, has shape {t.shape}")
    n = len(t)
    if n < 2:
        raise ScenarioError(label, f"needs at least 2 samples, has {n}")
    for key, (shape, kinds) in {**PER_SAMPLE_ARRAYS, **{k: v for k, v in OPTIONAL_PER_SAMPLE_ARRAYS.items() if k in series}}.items():
        a = series[key]
        if a.shape != (n, *shape):
            raise ScenarioError(label, f"array {key!r} must have shape {(n, *shape)}, has {a.shape}")
        if a.dtype.kind not in kinds:
            kind = "whole numbers" if kinds == "iu" else "floating-point numbers"
            raise ScenarioError(label, f"array {key!r} must hold {kind}, holds {a.dtype}")
    if not np.all(np.isfinite(t)):
        raise ScenarioError(label, "array 't' must be finite")
    if not np.all(np.diff(t) > 0):
        k = int(np.argmax(~(np.diff(t) > 0)))
        raise ScenarioError(label, f"array 't' must increase strictly; sample {k + 1} ({t[k + 1]!r} s) follows {t[k]!r} s")
    names = series["zone_names"]
    if names.ndim != 1 or names.dtype.kind != "U" or not len(names):
        raise ScenarioError(label, f"array 'zone_names' must be a list of names, has {names.dtype} {names.shape}")
    zone = series["zone"]
    if zone.min() < 0 or zone.max() >= len(names):
        bad = int(zone[(zone < 0) | (zone >= len(names))][0])
        raise ScenarioError(label, f"array 'zone' holds the code {bad}, which names no zone (0 … {len(names) - 1})")
    props = series["body_properties"]
    if props.shape != (len(BODIES), 4) or props.dtype.kind != "f" or not np.all(np.isfinite(props)) or not np.all(props > 0):
        raise ScenarioError(
            label, f"array 'body_properties' must be ({len(BODIES)}, 4) positive masses and inertias, got {props.dtype} {props.shape}"
        )
    return n


# ---------------------------------------------------------------------------
# A HIL run folder (docksim hil; README "The HIL rig"): summary.json's `hil` block,
# comparison.json and the rig's arrays, checked as the numerical ones are.

_BOTH = _axes("final", "max")
HIL_SUMMARY_SCHEMA: dict[str, Any] = {
    "rig": "text",
    "rate_hz": _NUMBER,
    "fk_iterations": {"max": _COUNT, "mean": _NUMBER},
    "tracking_error_m": _axes("rms", "max"),
    "restitution": {"hil": ListOf(_OPTIONAL_NUMBER), "reference": ListOf(_OPTIONAL_NUMBER)},
    "loop_energy_J": _BOTH,
    "contact_point_error_m": Nullable(_axes("median", "p95")),
    "compensation": {"mode": "text"},
    "faults": ListOf({"kind": "text", "caught": Nullable({"reason": "text", "time_s": _NUMBER})}),
    "timing": Nullable({"steps": _COUNT, "overruns": _COUNT, "p50_us": _OPTIONAL_NUMBER, "p99_us": _OPTIONAL_NUMBER,
                        "max_us": _OPTIONAL_NUMBER, "histogram": Nullable({"edges_us": ListOf(_NUMBER), "counts": ListOf(_COUNT)})}),
    "interlock": Nullable({"reason": "text", "time_s": _NUMBER, "value": _OPTIONAL_NUMBER, "limit": _NUMBER}),
}
# The compensation's numbers, where its mode writes them.
OPTIONAL_COMPENSATION_KEYS = {"observed_energy_J": _NUMBER, "dissipated_J": _NUMBER, "loop_energy_without_J": _BOTH, "horizon_s": _NUMBER}
HIL_PER_SAMPLE_ARRAYS: dict[str, tuple] = {
    "probe_tip_in_drogue_cmd": _V3,
    "leg_length_cmd": ((6,), "f"),
    "leg_length": ((6,), "f"),
    "leg_velocity": ((6,), "f"),
    "true_wrench_S": ((6,), "f"),
    "measured_wrench_S": ((6,), "f"),
    "loop_energy": ((), "f"),
    "estimated_contact_point_D": _V3,
    "true_contact_point_D": _V3,
}
OPTIONAL_HIL_ARRAYS = {
    "estimated_contact_zone": ((), "iu"),
    "reference_probe_tip_in_drogue": _V3,
    "fault_active": ((), "iu"),
    "sensor_sample_age": ((), "f"),
    "passivity_observed_energy": ((), "f"),
    "passivity_dissipated_energy": ((), "f"),
    "loop_energy_without_compensation": ((), "f"),
}
COMPARISON_SCHEMA: dict[str, Any] = {"passed": "boolean"}


def check_hil_summary(summary: dict, label: str = "summary.json") -> None:
    """Raises ScenarioError(label, ...) unless summary.json's `hil` block has its schema."""
    h = summary["hil"]
    if not isinstance(h, dict):
        raise ScenarioError(label, f"hil must be an object, got {h!r:.80}")
    for key, spec in HIL_SUMMARY_SCHEMA.items():
        if key not in h:
            raise ScenarioError(label, f"no key hil.{key} (not written by docksim hil?)")
        _check_value(h[key], spec, f"hil.{key}", label)
    for key, spec in OPTIONAL_COMPENSATION_KEYS.items():
        if key in h["compensation"]:
            _check_value(h["compensation"][key], spec, f"hil.compensation.{key}", label)


def check_hil_timeseries(series: dict, n: int, label: str = "timeseries.npz") -> None:
    """Raises ScenarioError(label, ...) unless the rig's arrays of a HIL timeseries.npz
    have their shapes and dtypes (N samples)."""
    for key in HIL_PER_SAMPLE_ARRAYS:
        if key not in series:
            raise ScenarioError(label, f"no array {key!r} (a HIL run folder not written by docksim hil?)")
    arrays = {**HIL_PER_SAMPLE_ARRAYS, **{k: v for k, v in OPTIONAL_HIL_ARRAYS.items() if k in series}}
    for key, (shape, kinds) in arrays.items():
        a = series[key]
        if a.shape != (n, *shape):
            raise ScenarioError(label, f"array {key!r} must have shape {(n, *shape)}, has {a.shape}")
        if a.dtype.kind not in kinds:
            kind = "whole numbers" if kinds == "iu" else "floating-point numbers"
            raise ScenarioError(label, f"array {key!r} must hold {kind}, holds {a.dtype}")


def check_comparison(comparison, label: str = "comparison.json") -> None:
    """Raises ScenarioError(label, ...) unless comparison.json is an object with a
    boolean `passed` and, if it has them, `checks` of booleans."""
    if not isinstance(comparison, dict):
        raise ScenarioError(label, "must be a JSON object")
    for key, spec in COMPARISON_SCHEMA.items():
        if key not in comparison:
            raise ScenarioError(label, f"no key {key!r} (not written by docksim hil?)")
        _check_value(comparison[key], spec, key, label)
    checks = comparison.get("checks")
    if checks is not None and not (isinstance(checks, dict) and all(isinstance(v, bool) for v in checks.values())):
        raise ScenarioError(label, f"checks must be an object of true/false, got {checks!r:.80}")
