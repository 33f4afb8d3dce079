"""The probe shaft and the soft-capture latches on the HIL rig (docs/physics.md §10.2–10.3,
"On the rig"), measured in the assembled HIL diagram: the sensor reads the latches'
pass-through force of the latch's own statics (written here), the run ends `captured`
at the numerical model's time, the shaft's strikes reach the sensor and the interlock's
force limit, and the ideal rig reproduces the numerical model's ShaftStrike and
HeadOnCapture.  (Both loops agree on them sample for sample: tests/test_fused_loop.py.)"""

import math

import numpy as np
import pytest

from docksim_drake.model.hil_scenario import DEFAULT_HIL_FILE, HilScenario, numerical_part, load_hil_scenario
from docksim_drake.model.scenario import load_scenario, parse_set
from docksim_drake.physics.relative_kinematics import CONTACT_GEOMETRY as G
from docksim_drake.report.hil_report import verdict_text
from docksim_drake.run.hil_results import compare, summarize_hil
from docksim_drake.run.hil_run import HilSim
from docksim_drake.run.reference import reference_from_run
from docksim_drake.run.runner import simulate
from docksim_drake.systems.hunt_crossley_contact import CONTACT_FORCE as F


def hil_run(name, sets=()):
    scenario = load_hil_scenario(None, name, [parse_set(s) for s in sets])
    sim = HilSim(scenario)
    sim.reset(scenario, name)
    return sim.run()


@pytest.mark.parametrize("loop", ["modular", "fused"])
def test_the_sensor_reads_the_latches_pass_through_force_and_the_run_ends_captured(loop):
    """Head on along the axis the tip never touches the drogue before the latches close,
    so the ideal sensor reads the latches alone: their largest force is the pass-through
    force (F₀ + kΔ)·tan(α + φ) of the latch's statics (Δ = R_l − R_r, φ = atan μ), less at
    most what the chamfer's slope k·tan α·tan(α + φ) gives over one loop step's travel."""
    hil = hil_run("IdealHeadOnCapture", [f"rig.loop={loop}"])
    assert hil.status == "captured"
    c = hil.scenario.capture
    alpha, phi = math.radians(c.ramp_angle_deg), math.atan(c.friction)
    reach = c.latch_radius - c.ring_radius
    passing = (c.preload + c.stiffness * reach) * math.tan(alpha + phi)
    step_travel = hil.scenario.initial.closing_speed * hil.period
    bound = c.stiffness * math.tan(alpha) * math.tan(alpha + phi) * step_travel
    assert hil.run.geometry_step[:, G["penetration"]].max() < 0.0  # The tip never touches: the sensor reads the latches.
    measured = np.linalg.norm(hil.rig["measured_wrench_S"][:, 3:6], axis=1)
    assert passing - bound <= measured.max() <= passing * (1.0 + 1e-9)
    assert 25.0 < passing < 25.3  # The defaults' 25.2 N (docs/physics.md §10.3).
    # The run ends on the step the tip centre passes the ring's back face, x_D < x_r.
    x = hil.rig["latch"][:, -1]
    assert x[-1] < c.ring_depth <= x[-2]


def compared_with_the_numerical_model(name, numerical_name):
    """(HilRun, its summary, the reference's summary) of the HIL preset `name`, checked
    `reproduced` against the numerical model's run of its numerical part."""
    scenario = load_scenario(DEFAULT_HIL_FILE, name, schema=HilScenario)
    hil = hil_run(name)
    reference = reference_from_run(simulate(numerical_part(scenario), numerical_name))
    summary = summarize_hil(hil, reference)
    comparison = compare(summary, hil, reference)
    assert comparison["verdict"]["verdict"] == "reproduced", verdict_text(comparison)
    return hil, summary, reference.summary, comparison


def test_the_ideal_rig_reproduces_head_on_capture():
    hil, summary, reference, comparison = compared_with_the_numerical_model("IdealHeadOnCapture", "HeadOnCapture")
    assert comparison["check_details"]["same_capture"]["passed"] and summary["status"] == reference["status"] == "captured"
    assert summary["capture"]["latch_time_s"] == pytest.approx(reference["capture"]["latch_time_s"], abs=2 * hil.period)
    assert abs(summary["hil"]["loop_energy_J"]["final"]) < 1e-4  # The latches' work is in the ledger.


@pytest.mark.slow
def test_the_ideal_rig_reproduces_the_shaft_strike():
    hil, summary, reference, _ = compared_with_the_numerical_model("IdealShaftStrike", "ShaftStrike")
    shaft, ref_shaft = summary["shaft_contacts"], reference["shaft_contacts"]
    assert shaft["impacts"] == ref_shaft["impacts"] == 3 and summary["status"] == reference["status"] == "escaped"
    assert shaft["first_contact_time_s"] == pytest.approx(ref_shaft["first_contact_time_s"], abs=hil.period)
    assert shaft["peak_normal_force_N"] == pytest.approx(ref_shaft["peak_normal_force_N"], rel=0.005)
    assert abs(summary["hil"]["loop_energy_J"]["max"]) < 1e-3  # The shaft's work is in the ledger.


@pytest.mark.parametrize("loop", ["modular", "fused"])
def test_the_force_interlock_sees_the_shafts_load_with_the_tips(loop):
    """With the contact-force limit at the thesis rig's 4.5 kN the shaft strike trips it,
    on the step where the tip's and the shaft's forces together (summed here from the
    logs) first exceed it, with the value of that sum."""
    limit = 4500.0
    hil = hil_run("IdealShaftStrike", [f"rig.loop={loop}", f"rig.interlocks.contact_force_limit={limit}", "duration=2.5"])
    assert hil.status == "interlock" and hil.interlock["reason"] == "contact_force"
    total = np.linalg.norm(hil.rig["contact_force"][:, F["F_W"]] + hil.rig["shaft_force"][:, F["F_W"]], axis=1)
    k = int(np.argmax(total > limit))
    assert total[k] > limit and k == len(total) - 1  # The run's last step is the first over the limit.
    assert hil.interlock["value"] == pytest.approx(total[k], rel=1e-12)
    assert hil.rig["shaft_geometry"][k, G["penetration"]] > 0.0  # The shaft is in contact then ...
    assert np.linalg.norm(hil.rig["contact_force"][k, F["F_W"]]) < limit  # ... and the tip alone would not have tripped.


def test_a_reference_without_the_hil_scenarios_latches_is_refused(tmp_path, capsys):
    """The latches decide the physics: a numerical reference run without them is not a
    reference of a HIL scenario with them (`docksim hil --reference`, exit 2 naming it)."""
    from docksim_drake.cli.main import main

    reference = tmp_path / "reference"
    assert main(["numerical", "--scenario", "HeadOnCapture", "--out", str(reference), "--no-progress", "--no-report", "--no-preview",
                 "--set", "duration=0.05", "--set", "capture=null"]) == 0  # fmt: skip
    out = tmp_path / "hil"
    code = main(["hil", "--scenario", "IdealHeadOnCapture", "--out", str(out), "--reference", str(reference), "--set", "duration=0.05",
                 "--no-progress", "--no-report", "--no-recording"])  # fmt: skip
    assert code == 2 and not out.exists()
    assert "the reference's capture differs" in capsys.readouterr().err


def test_the_spacecrafts_restitution_leaves_out_impacts_the_shaft_loads_too():
    """`hil.restitution.hil` is the tip's impact seen in the spacecraft's velocity: an
    impact during which the shaft also pushed the pair has no such number (None); the
    last of `IdealShaftStrike`'s four tip impacts, after the strikes, keeps its own, as
    the hardware's restitution of the same impact."""
    hil = hil_run("IdealShaftStrike")
    restitution = summarize_hil(hil)["hil"]["restitution"]
    shaft = np.flatnonzero(np.any(hil.rig["shaft_force"][:, F["F_W"]] != 0.0, axis=1))
    penetration = hil.rig["contact_geometry"][:, G["penetration"]]
    onsets = np.flatnonzero((penetration[1:] > 0.0) & (penetration[:-1] <= 0.0)) + 1
    assert len(restitution["hil"]) == len(onsets) == 4
    assert onsets[0] < shaft[0] and shaft[-1] < onsets[-1]  # The strikes fall within the first three tip contacts' spans.
    assert restitution["hil"][:3] == [None, None, None]
    assert restitution["hil"][3] == pytest.approx(restitution["hardware"][3], abs=0.01)
