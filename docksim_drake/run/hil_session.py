"""One HIL run as docs/hil_rig.md ("Before the run") promises it: the numerical reference
(run now, or one given), the warnings it gives, the whole commanded path checked against
the hexapod's workspace, and only then the rig's loop.

`HilSession` is the build-once runner of that sequence (the runner protocol of the
sweeps: `structure`, `accepts`, `reset`, `run`): its `reset` runs or takes the reference
and refuses a path that leaves the workspace with a `ScenarioError` naming
`rig.hexapod.stroke`; its `run` is `HilSim.run`.  `run_hil` is one session for one
scenario.  The command line, the HIL sweeps and the rig design go through it, so none of
them can skip the check; `HilSim` alone is the bare loop (tests, the benchmark).
"""

from __future__ import annotations

import time
from typing import Optional, Sequence

from docksim_drake.model.hil_scenario import HilScenario, numerical_part, stewart_geometry
from docksim_drake.model.scenario import NumericalScenario, ScenarioError
from docksim_drake.physics.stewart import check_path
from docksim_drake.run.hil_results import HilRun
from docksim_drake.run.hil_run import HilSim
from docksim_drake.run.reference import load_warnings, reference_from_run, reference_platform_path
from docksim_drake.run.reference import Reference
from docksim_drake.run.runner import DockingSim, StepHook

WORKSPACE_FIELD = "rig.hexapod.stroke"  # The field a path outside the workspace is refused under.


def check_commanded_path(scenario: HilScenario, reference: Reference) -> None:
    """Raises ScenarioError(rig.hexapod.stroke) unless the path the rig will be
    commanded along (the reference's probe tip in the drogue, every 10th sample) keeps
    every leg of the hexapod within its stroke (`stewart.check_path`)."""
    path, times = reference_platform_path(scenario, reference.samples)
    check = check_path(stewart_geometry(scenario), path, scenario.rig.hexapod.stroke, times=times)
    if not check.ok:
        raise ScenarioError(WORKSPACE_FIELD, f"the reference path leaves the hexapod's workspace: {check.message}")


def numerical_reference(sim: DockingSim, numerical: NumericalScenario, name: str = "") -> Reference:
    """The Reference of `numerical` (a HIL scenario's numerical part) run now in `sim`,
    a DockingSim that accepts it; Ctrl-C during the run raises KeyboardInterrupt."""
    sim.reset(numerical, name)
    run = sim.run(())
    if run.status == "interrupted":
        raise KeyboardInterrupt
    return reference_from_run(run)


class HilSession:
    """A HIL diagram and a numerical diagram for the references, built once; `reset`
    prepares a scenario's run (reference, warnings, workspace), `run` runs it."""

    def __init__(self, scenario: HilScenario):
        self.sim = HilSim(scenario)
        self._numerical: Optional[DockingSim] = None
        self.reference: Optional[Reference] = None
        self.reference_wall_time_s: Optional[float] = None  # None: the reference was given.
        self.warnings: list[str] = []

    @staticmethod
    def structure(scenario: HilScenario):
        return HilSim.structure(scenario)

    def accepts(self, scenario: HilScenario) -> bool:
        return self.sim.accepts(scenario)

    def _run_reference(self, scenario: HilScenario, name: str) -> Reference:
        numerical = numerical_part(scenario)
        if self._numerical is None or not self._numerical.accepts(numerical):
            self._numerical = DockingSim(numerical)
        start = time.perf_counter()
        reference = numerical_reference(self._numerical, numerical, name)
        self.reference_wall_time_s = time.perf_counter() - start
        return reference

    def reset(self, scenario: HilScenario, name: str = "", reference: Optional[Reference] = None) -> None:
        """The reference (`reference`, or the numerical model run now), its warnings
        (`warnings`), the commanded path checked (ScenarioError naming
        rig.hexapod.stroke), then `HilSim.reset`.  Ctrl-C during the reference raises
        KeyboardInterrupt."""
        self.reference_wall_time_s = None
        self.reference = reference if reference is not None else self._run_reference(scenario, name)
        self.warnings = load_warnings(scenario, self.reference)
        check_commanded_path(scenario, self.reference)
        self.sim.reset(scenario, name)

    def run(self, hooks: Sequence[StepHook] = (), realtime_rate: float = 0.0) -> HilRun:
        return self.sim.run(hooks, realtime_rate=realtime_rate)


def run_hil(
    scenario: HilScenario,
    reference: Optional[Reference] = None,
    *,
    name: str = "",
    hooks: Sequence[StepHook] = (),
    realtime_rate: float = 0.0,
) -> tuple[HilRun, Reference]:
    """Runs one HIL scenario the checked way (`HilSession`) and returns the run and its
    reference."""
    session = HilSession(scenario)
    session.reset(scenario, name, reference)
    return session.run(hooks, realtime_rate), session.reference
