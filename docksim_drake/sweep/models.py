"""The models a sweep can run (docs/sweeps.md, "Models"): one registration each.

A `SweepModel` names, as "module:attribute" strings (so that a task pickles as text
and a worker on another machine imports what it needs):

- `runner`: a build-once runner class with the interface of `runner.DockingSim`:
  constructor from a scenario, `structure(scenario)` (what forces another runner),
  `accepts(scenario)`, `reset(scenario, name)`, `run(hooks) -> run`;
- `load(filename, name, overrides) -> scenario`: its scenario loader (schema included);
- `summarize(run) -> dict`: its summary (the keys of summary.json);
- `row(run, summary) -> dict`: the result columns of the sweep's `cases` table;
- `reference`: the model whose runs are this model's reference (a HIL rig against
  the numerical model), with `to_reference(scenario)` turning a scenario of this model
  into one of the reference model.

A second model is one more `register_model(SweepModel(...))` at the end of this file.
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import typing
from dataclasses import dataclass
from pathlib import Path


from docksim_drake.core.resources import data_path


@dataclass(frozen=True)
class SweepModel:
    name: str
    runner: str  # "module:Class", the build-once runner.
    load: str  # "module:function" (filename, name, overrides) -> scenario.
    summarize: str  # "module:function" (run) -> summary dict.
    row: str  # "module:function" (run, summary) -> result columns.
    scenario_file: tuple  # The default base scenario file, as data_path arguments.
    command: str  # The `docksim` subcommand that runs one of its scenario files.
    reference: typing.Optional[str] = None  # Model name of the reference, if any.
    to_reference: str = "docksim_drake.model.hil_scenario:numerical_part"

    def default_scenario_file(self) -> Path:
        return data_path(*self.scenario_file)


def resolve(name: str):
    """The object a "module:attribute" string names."""
    module, _, attr = name.partition(":")
    return getattr(importlib.import_module(module), attr)


MODELS: dict[str, SweepModel] = {}


def register_model(model: SweepModel) -> None:
    MODELS[model.name] = model


def get_model(name: str) -> SweepModel:
    return MODELS[name]


def model_names() -> list[str]:
    return list(MODELS)


# ---------------------------------------------------------------------------
# Result columns.

BODY_AXES = ("x", "y", "z", "axial", "shear", "norm")
RESULT_COLUMNS = (
    "status",
    "docked",
    "docking_time_s",
    "capture_time_s",
    "first_contact_time_s",
    "impacts",
    "zones_touched",
    "max_penetration_m",
    *(f"peak_{body}_{axis}_N" for body in ("chaser", "target") for axis in BODY_AXES),
    "peak_torque_chaser_Nm",
    "peak_torque_target_Nm",
    "energy_dissipated_J",
    "restitution",
    "loop_energy_J",
    "sim_time_s",
    "steps",
    "sim_wall_time_s",
    "message",
)


def summary_columns(summary: dict) -> dict:
    """The columns every model's summary (the numerical keys) gives."""
    pf, pt = summary["peak_force_N"], summary["peak_torque_Nm"]
    out = {
        "status": summary["status"],
        "docked": bool(summary["docked"]),
        "docking_time_s": summary["docking_time_s"],
        "capture_time_s": summary["capture_time_s"],
        "first_contact_time_s": summary["first_contact_time_s"],
        "impacts": int(summary["impacts"]),
        "zones_touched": json.dumps(summary["zones_touched"]),
        "max_penetration_m": summary["max_penetration_m"],
        "peak_torque_chaser_Nm": pt["chaser"]["norm"],
        "peak_torque_target_Nm": pt["target"]["norm"],
        "energy_dissipated_J": summary["energy_J"]["dissipated"],
        "restitution": None,
        "loop_energy_J": None,
        "sim_time_s": summary["sim_time_s"],
        "steps": int(summary["steps"]),
        "sim_wall_time_s": summary["wall_time_s"],
    }
    for body in ("chaser", "target"):
        for axis in BODY_AXES:
            out[f"peak_{body}_{axis}_N"] = pf[body][axis]
    return out


def numerical_row(run, summary: dict) -> dict:
    """The columns of a numerical run; `restitution` has one entry per impact, null for
    one cut by the run's start or end (docs/physics.md §4.3), as the HIL's."""
    from docksim_drake.physics.events import impact_restitutions
    from docksim_drake.physics.relative_kinematics import CONTACT_GEOMETRY as G

    out = summary_columns(summary)
    g = run.geometry_step
    out["restitution"] = json.dumps(impact_restitutions(run.t_step, g[:, G["penetration"]], g[:, G["penetration_rate"]]))
    out["message"] = run.message
    return out


def hil_row(run, summary: dict) -> dict:
    """The columns of a HIL run: the numerical ones, and from the summary's `hil`
    block the rig's restitution per impact and the energy its loop injected."""
    out = summary_columns(summary)
    hil = summary["hil"]
    e = hil["restitution"]
    e = e["hil"] if isinstance(e, dict) else e  # hil_results.summarize_hil: {"hil": [...], "reference": [...]}.
    out["restitution"] = json.dumps([None if v is None else float(v) for v in e])
    energy = hil["loop_energy_J"]
    out["loop_energy_J"] = energy["final"] if isinstance(energy, dict) else energy  # {"final", "max"} there.
    out["message"] = getattr(run, "message", "")
    return out


def reference_paths(model: SweepModel, paths: typing.Iterable[str]) -> list[str]:
    """The swept paths that exist in the reference model's scenarios (the others, a
    rig's fields, do not change the reference)."""
    from docksim_drake.model.scenario import NumericalScenario

    top = {f.name for f in dataclasses.fields(NumericalScenario)}
    return [p for p in paths if p.replace("[", ".").split(".")[0] in top]


register_model(
    SweepModel(
        name="numerical",
        runner="docksim_drake.run.runner:DockingSim",
        load="docksim_drake.model.scenario:load_scenario",
        summarize="docksim_drake.run.numerical_run:summarize",
        row="docksim_drake.sweep.models:numerical_row",
        scenario_file=("diagrams", "numerical.yaml"),
        command="numerical",
    )
)
register_model(
    SweepModel(
        name="hil",
        runner="docksim_drake.run.hil_session:HilSession",  # The reference and the workspace check, then the loop.
        load="docksim_drake.model.hil_scenario:load_hil_scenario",
        summarize="docksim_drake.run.hil_results:summarize_hil",
        row="docksim_drake.sweep.models:hil_row",
        scenario_file=("diagrams", "hil.yaml"),
        command="hil",
        reference="numerical",
    )
)
