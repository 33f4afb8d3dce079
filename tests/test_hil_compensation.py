"""The loop-energy compensations on the thesis case (docs/hil_rig.md, "Compensation"):
CompensatedThesis (DefaultThesis with `prediction`) brings every impact's restitution
and peak forces closer to the numerical reference than DefaultThesis does, and injects
less energy; `passivity` lowers the first impact's excess restitution."""

import numpy as np
import pytest

from docksim_drake.physics.events import contact_intervals
from docksim_drake.run.hil_results import compare, loop_energy, summarize_hil
from docksim_drake.run.hil_run import HilSim
from docksim_drake.run.reference import reference_from_run
from docksim_drake.model.hil_scenario import DEFAULT_HIL_FILE, HilScenario, numerical_part
from docksim_drake.run.runner import simulate
from docksim_drake.model.scenario import load_scenario


def impact_peaks(samples: dict) -> list[tuple[float, float]]:
    """(peak axial, peak shear) contact force on the chaser, body axes, of each impact [N]."""
    F = samples["contact_force_on_chaser_C"]
    return [
        (float(np.abs(F[a : b + 1, 0]).max()), float(np.hypot(F[a : b + 1, 1], F[a : b + 1, 2]).max()))
        for a, b in contact_intervals(samples["penetration"])
    ]


def run(name, overrides=()):
    scenario = load_scenario(DEFAULT_HIL_FILE, name, list(overrides), schema=HilScenario)
    sim = HilSim(scenario)
    sim.reset(scenario, name)
    return sim.run()


@pytest.fixture(scope="module")
def thesis():
    scenario = load_scenario(DEFAULT_HIL_FILE, "DefaultThesis", schema=HilScenario)
    reference = reference_from_run(simulate(numerical_part(scenario), "DefaultThesis"))
    out = {"reference": reference}
    for name in ("DefaultThesis", "CompensatedThesis"):
        hil = run(name)
        summary = summarize_hil(hil, reference)
        out[name] = (hil, summary, compare(summary, hil, reference))
    return out


def test_compensated_thesis_reproduces_the_reference_and_default_thesis_is_stopped(thesis):
    """With the loop's real delays (docs/physics.md §6.6) CompensatedThesis's verdict is
    `reproduced`; DefaultThesis's names the interlock that stopped it."""
    assert thesis["CompensatedThesis"][2]["verdict"]["verdict"] == "reproduced"
    stopped = thesis["DefaultThesis"][2]["verdict"]
    assert stopped["verdict"] == "stopped" and stopped["interlock"]["reason"] == "contact_force"


def test_compensated_thesis_restores_the_reference_closer_than_default_thesis(thesis):
    reference = thesis["reference"]
    default, default_summary, _ = thesis["DefaultThesis"]
    compensated, compensated_summary, _ = thesis["CompensatedThesis"]
    assert default_summary["status"] == "interlock" and compensated_summary["status"] == "docked"
    e_ref = reference.restitution
    e_def = default_summary["hil"]["restitution"]["hil"]
    e_com = compensated_summary["hil"]["restitution"]["hil"]
    assert len(e_com) == len(e_ref) and all(v is not None for v in e_com)  # All four impacts, all complete.
    compared = 0
    for k, (d, c, r) in enumerate(zip(e_def, e_com, e_ref)):
        if d is not None:  # An impact DefaultThesis completed.
            assert abs(c - r) < abs(d - r), (k, d, c, r)
            compared += 1
        assert abs(c - r) < 0.06, (k, c, r)
    assert compared >= 1
    # Peak forces, impact by impact (DefaultThesis's last one is cut by its trip, at its peak force).
    p_ref, p_def, p_com = (impact_peaks(s) for s in (reference.samples, default.run.samples, compensated.run.samples))
    for k, (d, c, r) in enumerate(zip(p_def, p_com, p_ref)):
        for axis in (0, 1):
            assert abs(c[axis] - r[axis]) < abs(d[axis] - r[axis]), (k, axis, d, c, r)
    axial = {name: s["peak_force_N"]["chaser"]["axial"] for name, s in (("d", default_summary), ("c", compensated_summary))}
    r_axial = reference.summary["peak_force_N"]["chaser"]["axial"]
    assert abs(axial["c"] - r_axial) < abs(axial["d"] - r_axial)
    # The energy the loop injects.
    for key in ("final", "max"):
        assert compensated_summary["hil"]["loop_energy_J"][key] < default_summary["hil"]["loop_energy_J"][key]
    assert np.max(loop_energy(compensated)) < np.max(loop_energy(default))
    assert compensated_summary["docking_time_s"] == pytest.approx(reference.summary["docking_time_s"], rel=0.01)


def test_passivity_controller_lowers_the_first_impact_restitution(thesis):
    default_summary = thesis["DefaultThesis"][1]
    hil = run("DefaultThesis", [("rig.compensation", "passivity"), ("duration", 1.15)])
    summary = summarize_hil(hil, thesis["reference"])
    e_ref = thesis["reference"].restitution[0]
    e_pas = summary["hil"]["restitution"]["hil"][0]
    e_def = default_summary["hil"]["restitution"]["hil"][0]
    assert abs(e_pas - e_ref) < 0.5 * abs(e_def - e_ref)
    p = summary["hil"]["compensation"]
    assert p["mode"] == "passivity" and p["dissipated_J"] > 0.0
    assert p["loop_energy_without_J"]["final"] == pytest.approx(summary["hil"]["loop_energy_J"]["final"] + p["dissipated_J"])
