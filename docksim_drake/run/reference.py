"""The numerical reference of a HIL run (docs/hil_rig.md, "The verdict"; README "The HIL
rig"): the `Reference` (a numerical run's summary and time series), made from a run in
this process (`reference_from_run`) or read from a run folder (`load_reference`,
`docksim hil --reference RUN_DIR`), and what it says before the HIL run: the path the
rig will be commanded along (`reference_platform_path`), the wrench an exact rig's
sensor would read, the warnings (`load_warnings`).

A reference folder takes the one validation path every run folder takes
(`run_record.load_run_folder`: summary.json's keys and types, timeseries.npz's arrays,
shapes, dtypes and strictly increasing time axis, scenario.yaml through the scenario
schema), and then what makes it a reference *for this HIL scenario*:

- it is a numerical run folder (written by `docksim numerical`), not a HIL one;
- its run finished (`docked`, `escaped` or `timeout`): a `diverged` or `interrupted`
  run, or one with non-finite samples, is no reference;
- its scenario is the numerical part of the HIL scenario: the same initial conditions,
  bodies, probe, drogue and contact (`REFERENCE_FIELDS`).  The run settings (duration,
  stop_on_docking, escape_distance, log_period, simulator_config, watchdog) may differ:
  the comparison covers the times both runs have.

Anything else is a ReportError naming the file, or a ScenarioError naming the field,
raised before any work.
"""

from __future__ import annotations

import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from docksim_drake.model.hil_scenario import HilScenario, LabFrames, numerical_part
from docksim_drake.model.scenario import X_TD
from docksim_drake.physics.events import impact_restitutions
from docksim_drake.run.numerical_run import NumericalRun, rotation_matrices, summarize
from docksim_drake.run.run_record import load_run_folder
from docksim_drake.run.run_schema import ReportError


@dataclass
class Reference:
    """The numerical reference of a HIL run: its summary and its time series (the
    arrays of timeseries.npz), computed in the same process or read from a run folder."""

    summary: dict
    samples: dict

    @property
    def restitution(self) -> list[Optional[float]]:
        s = self.samples
        return impact_restitutions(s["t"], s["penetration"], s["penetration_rate"])

    def probe_tip_at(self, t: np.ndarray) -> np.ndarray:
        """p_DP (len(t), 3) resampled at the times t (clamped to the run)."""
        s = self.samples
        return np.stack([np.interp(t, s["t"], c) for c in s["probe_tip_in_drogue"].T], axis=1)

# The sections of a scenario that decide the physics: a reference must agree on each.
REFERENCE_FIELDS = ("initial", "chaser", "target", "probe", "drogue", "contact", "capture")
FINISHED_STATUSES = ("docked", "escaped", "timeout", "captured")


def _dumped(value) -> str:
    from pydrake.common.yaml import yaml_dump_typed

    return yaml_dump_typed(value)


def scenario_difference(reference, expected) -> typing.Optional[str]:
    """The first of REFERENCE_FIELDS in which two numerical scenarios differ, or None."""
    for name in REFERENCE_FIELDS:
        a, b = getattr(reference, name), getattr(expected, name)
        if type(a) is not type(b) or (a is not None and _dumped(a) != _dumped(b)):
            return name
    return None


def load_reference(run_dir: typing.Union[str, Path], scenario=None):
    """The `Reference` in the numerical run folder `run_dir`, checked as the
    module docstring says against the HIL scenario `scenario` (None: not compared).
    Raises ReportError or ScenarioError (both user errors) naming the file or field."""
    run_dir = Path(run_dir)
    run = load_run_folder(run_dir)
    summary_file = str(run_dir / "summary.json")
    if run.hil_scenario is not None:
        raise ReportError(str(run_dir), "a HIL run folder, not a numerical reference (a numerical run writes one)", role="reference")
    status = run.summary["status"]
    if status not in FINISHED_STATUSES:
        reason = run.summary.get("reason")
        raise ReportError(
            summary_file,
            f"the reference run ended {status}" + (f" ({reason})" if reason else "")
            + f"; a reference must be a finished run ({', '.join(FINISHED_STATUSES)})",
            role="reference",
        )
    if run.finite_until is not None:
        raise ReportError(str(run_dir / "timeseries.npz"), f"holds non-finite samples from t = {run.finite_until:g} s; a reference must be finite",
                          role="reference")
    if scenario is not None:
        field = scenario_difference(run.scenario, numerical_part(scenario))
        if field is not None:
            raise ReportError(
                str(run_dir / "scenario.yaml"),
                f"the reference's {field} differs from the HIL scenario's: a reference must be a run of the HIL scenario's "
                f"numerical part (the same {', '.join(REFERENCE_FIELDS)}); give no `reference` to run it now",
                role="reference",
                mentions=("reference",),
            )
    keys = ("t", "penetration", "penetration_rate", "probe_tip_in_drogue", "chaser_quaternion_W", "target_quaternion_W",
            # The interlock's and the sensor's margins against the reference (hil_run).
            "contact_force_on_chaser_W", "contact_force_on_target_T", "contact_point_W", "target_position_W")
    return Reference(run.summary, {k: run.series[k] for k in keys})


def reference_wrench_at_sensor(scenario: HilScenario, samples: dict) -> Optional[np.ndarray]:
    """The reference's contact wrench on the drogue at the sensor frame S, S axes
    (WrenchVector rows [τ, f]): what an exact rig's sensor would read; None where the
    reference lacks the arrays."""
    need = ("contact_force_on_target_T", "contact_point_W", "target_position_W", "target_quaternion_W")
    if not all(k in samples for k in need):
        return None
    X_TS = LabFrames(scenario).X_TS
    R_TS = X_TS.rotation().matrix()
    F_S = samples["contact_force_on_target_T"] @ R_TS  # R_TS^T · F_T, row by row.
    R_WT = rotation_matrices(samples["target_quaternion_W"])
    p_TC = np.einsum("nji,nj->ni", R_WT, samples["contact_point_W"] - samples["target_position_W"])
    p_SC = (p_TC - X_TS.translation()) @ R_TS
    touching = np.any(F_S != 0.0, axis=1)
    tau_S = np.where(touching[:, None], np.cross(p_SC, F_S), 0.0)
    return np.concatenate((tau_S, F_S), axis=1)


def reference_peak_contact_force(reference: Optional[Reference]) -> Optional[float]:
    """The reference's largest contact-force magnitude over its whole run [N] (None
    without a reference or its force)."""
    if reference is None or "contact_force_on_chaser_W" not in reference.samples:
        return None
    return float(np.max(np.linalg.norm(reference.samples["contact_force_on_chaser_W"], axis=1), initial=0.0))


def load_warnings(scenario: HilScenario, reference: Reference) -> list[str]:
    """What the reference says the rig will meet before the HIL run starts: a peak
    contact force above the rig's force interlock, a wrench at the sensor beyond its
    range (each a line naming the field; a warning, not an error: the run shows what
    the rig does then)."""
    out = []
    s, rig = reference.samples, scenario.rig
    limit = rig.interlocks.contact_force_limit
    peak = reference_peak_contact_force(reference)
    if limit is not None and peak is not None:
        if peak > limit:
            out.append(
                f"rig.interlocks.contact_force_limit: the reference's peak contact force {peak:.0f} N exceeds the interlock's "
                f"{limit:.0f} N: the run will stop at it"
            )
    sensor = rig.sensor
    if not sensor.ideal and sensor.range is not None:
        wrench = reference_wrench_at_sensor(scenario, s)
        if wrench is not None and len(wrench):
            peaks = np.max(np.abs(wrench), axis=0)
            names = ("tx", "ty", "tz", "fx", "fy", "fz")
            over = [i for i in range(6) if peaks[i] >= sensor.range[i]]
            if over:
                what = ", ".join(f"{names[i]} {peaks[i]:.0f} ≥ {sensor.range[i]:g}" for i in over)
                out.append(f"rig.sensor.range: the reference's wrench at the sensor exceeds its full scale ({what}): the reading saturates")
    return out


def reference_from_run(run: NumericalRun) -> Reference:
    """The Reference of a numerical run made in this process."""
    return Reference(summarize(run), run.samples)


def reference_platform_path(scenario: HilScenario, samples: dict, stride: int = 10):
    """The platform poses X_HPl in the hexapod base that the rig is commanded along the
    reference run (every `stride`-th sample), and their times: what
    `stewart.check_path` checks before a HIL run."""
    frames = LabFrames(scenario)
    R_WC = rotation_matrices(samples["chaser_quaternion_W"][::stride])
    R_WT = rotation_matrices(samples["target_quaternion_W"][::stride])
    R_TD = X_TD(scenario).rotation().matrix()
    R_DC = np.einsum("nji,njk->nik", R_WT @ R_TD, R_WC)  # P is parallel to C.
    X_HL = frames.X_LH.inverse()
    path = []
    for R, p in zip(R_DC, samples["probe_tip_in_drogue"][::stride]):
        path.append(X_HL @ frames.platform_pose(RigidTransform(RotationMatrix(R), p)))
    return path, samples["t"][::stride]
