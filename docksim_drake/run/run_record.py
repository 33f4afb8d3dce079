"""Reading a run folder (the README's "Results"): `load_run_folder` reads and checks
summary.json, timeseries.npz, scenario.yaml and, in a HIL run folder, comparison.json,
against the schema of `run_schema`, and returns a `RunRecord`; the reports and the HIL
run's reference read run folders through it alone.  The writer of run folders is
`run_folder.RunFolder`."""

from __future__ import annotations

import dataclasses
import json
import typing
import zipfile
from pathlib import Path

import numpy as np

from docksim_drake.core.outputs import NOT_PER_SAMPLE
from docksim_drake.model.hil_scenario import HilScenario, numerical_part
from docksim_drake.model.scenario import NumericalScenario, ScenarioError, load_scenario, scenario_names
from docksim_drake.model.scenario import BODIES
from docksim_drake.run.run_schema import (
    ReportError,
    check_comparison,
    check_hil_summary,
    check_hil_timeseries,
    check_summary,
    check_timeseries,
)


# Arrays of timeseries.npz every run folder has (the report reads them).
REQUIRED_ARRAYS = (
    "t",
    *(f"{b}_{q}" for b in BODIES for q in ("position_W", "quaternion_W", "velocity_W", "angular_velocity_W")),
    "probe_tip_in_drogue",
    "penetration",
    "zone",
    "zone_names",
    "contact_point_W",
    "contact_force_on_chaser_W",
    "contact_force_on_chaser_C",
    "contact_torque_on_chaser_C",
    "contact_force_on_target_T",
    "contact_torque_on_target_T",
    "normal_force",
    "friction_force",
    "slip_speed",
    "penetration_rate",
    "body_properties",
)


@dataclasses.dataclass
class RunRecord:
    """What a run folder holds, read and checked (`load_run_folder`)."""

    path: Path
    summary: dict
    series: dict
    scenario: NumericalScenario
    scenario_name: str
    scenario_text: str
    finite_until: typing.Optional[float] = None  # Time of the first non-finite sample, if any [s].
    hil_scenario: typing.Optional[HilScenario] = None  # A HIL run folder's HilScenario (summary.json has `hil`); `scenario` is its numerical part.



def load_run_folder(run_dir: typing.Union[str, Path]) -> RunRecord:
    """Reads a run folder; raises ReportError naming the folder or file at fault, or
    ScenarioError naming the field of its scenario.yaml."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ReportError(str(run_dir), "not a folder")
    for name in ("summary.json", "timeseries.npz", "scenario.yaml"):
        if not (run_dir / name).is_file():
            raise ReportError(str(run_dir), f"not a run folder: no {name}")
    try:
        summary = json.loads((run_dir / "summary.json").read_text())
    except (OSError, ValueError, UnicodeDecodeError, RecursionError) as e:
        raise ReportError(str(run_dir / "summary.json"), f"not valid JSON: {str(e).splitlines()[0] if str(e) else type(e).__name__}") from None
    check_summary(summary, str(run_dir / "summary.json"))
    if "hil" in summary:  # A HIL run folder (docksim hil): its block, its arrays, comparison.json.
        check_hil_summary(summary, str(run_dir / "summary.json"))
    npz = run_dir / "timeseries.npz"
    try:
        with np.load(npz, allow_pickle=False) as data:
            series = {k: data[k] for k in data.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError, AttributeError) as e:
        raise ReportError(str(npz), f"cannot read: {str(e).splitlines()[0] if str(e) else type(e).__name__}") from None
    n = check_timeseries(series, str(npz))
    if "hil" in summary:
        check_hil_timeseries(series, n, str(npz))
        comparison_file = run_dir / "comparison.json"
        if comparison_file.exists():
            try:
                comparison = json.loads(comparison_file.read_text())
            except (OSError, ValueError, UnicodeDecodeError, RecursionError) as e:
                raise ReportError(str(comparison_file), f"not valid JSON: {str(e).splitlines()[0] if str(e) else type(e).__name__}") from None
            check_comparison(comparison, str(comparison_file))
    # A diverged run may end in non-finite samples: the report covers the run until then.
    bad = np.zeros(n, dtype=bool)
    for k in REQUIRED_ARRAYS:
        a = series[k]
        if k not in NOT_PER_SAMPLE and a.dtype.kind == "f":
            bad |= ~np.isfinite(a.reshape(n, -1)).all(axis=1)
    finite_until = None
    if bad.any():
        first = int(np.argmax(bad))
        if first < 2:
            raise ReportError(str(npz), "has fewer than 2 finite samples")
        finite_until = float(series["t"][first])
        series = {k: (v[:first] if k not in NOT_PER_SAMPLE and np.ndim(v) >= 1 and len(v) == n else v) for k, v in series.items()}
    scenario_file = run_dir / "scenario.yaml"
    hil = isinstance(summary.get("hil"), dict)  # A HIL run folder (docksim hil).
    try:
        names = scenario_names(scenario_file)
        if len(names) != 1:
            raise ScenarioError("", f"must hold exactly one scenario, holds {len(names)}")
        if hil:
            hil_scenario = load_scenario(scenario_file, names[0], schema=HilScenario)
            scenario = numerical_part(hil_scenario)
        else:
            hil_scenario = None
            scenario = load_scenario(scenario_file, names[0])
    except ScenarioError as e:
        raise ScenarioError(str(scenario_file), str(e)) from None
    return RunRecord(run_dir, summary, series, scenario, names[0], scenario_file.read_text(), finite_until, hil_scenario)
