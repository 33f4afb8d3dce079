"""The numerical reference of a HIL run read from a run folder (`docksim hil
--reference RUN_DIR`; README "The HIL rig" and "When things go wrong").

A reference folder takes the one validation path every run folder takes
(`report.load_run_folder`: summary.json's keys and types, timeseries.npz's arrays,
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

from docksim_drake.physics.events import impact_restitutions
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
REFERENCE_FIELDS = ("initial", "chaser", "target", "probe", "drogue", "contact")
FINISHED_STATUSES = ("docked", "escaped", "timeout")


def _dumped(value) -> str:
    from pydrake.common.yaml import yaml_dump_typed

    return yaml_dump_typed(value)


def scenario_difference(reference, expected) -> typing.Optional[str]:
    """The first of REFERENCE_FIELDS in which two numerical scenarios differ, or None."""
    for name in REFERENCE_FIELDS:
        a, b = getattr(reference, name), getattr(expected, name)
        if type(a) is not type(b) or _dumped(a) != _dumped(b):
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
        from docksim_drake.model.hil_scenario import numerical_part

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
