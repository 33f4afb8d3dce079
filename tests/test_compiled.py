"""The compiled hot paths (docksim_drake/core/jit.py; README, "Performance") change no result:
the HIL thesis runs give the numbers they gave before anything was compiled (to 1e-6;
the numerical thesis numbers are pinned in tests/test_runner.py), the compiled functions
and the same functions run as plain Python (NUMBA_DISABLE_JIT=1) agree, and the pieces
the speed work added (the cache directory, the finite check, the callback timer of
`docksim bench`) do what they say.  No timing is asserted anywhere."""

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource

from docksim_drake.core import jit
from docksim_drake.cli.bench import CallbackTimer, bench_sweep
from docksim_drake.run.hil_results import summarize_hil
from docksim_drake.run.hil_run import HilSim
from docksim_drake.model.hil_scenario import DEFAULT_HIL_FILE, HilScenario
from docksim_drake.model.scenario import load_scenario
from docksim_drake.systems.rig_interlock import REASON_CODE, all_finite, interlock_check


def hil_summary(name):
    scenario = load_scenario(DEFAULT_HIL_FILE, name, schema=HilScenario)
    sim = HilSim(scenario)
    sim.reset(scenario, name)
    return summarize_hil(sim.run())


def test_ideal_thesis_hil_numbers_are_those_before_compilation():
    """IdealThesis as the HIL diagram gave it before its systems were compiled."""
    s = hil_summary("IdealThesis")
    assert s["status"] == "docked" and s["impacts"] == 4
    assert s["docking_time_s"] == pytest.approx(2.3825820627759744, rel=1e-6)
    assert s["first_contact_time_s"] == pytest.approx(1.0885122880739868, rel=1e-6)
    assert s["max_penetration_m"] == pytest.approx(0.00028883270722309534, rel=1e-6)
    assert s["peak_force_N"]["chaser"]["axial"] == pytest.approx(1582.1610212718465, rel=1e-6)
    assert s["peak_force_N"]["chaser"]["shear"] == pytest.approx(3768.082123160086, rel=1e-6)
    assert s["hil"]["restitution"]["hardware"] == pytest.approx(
        [0.9994167206587647, 0.9983233481015822, 0.9977026911942655, 0.9967440756952356], rel=1e-6
    )
    assert s["hil"]["measured_peak_force_N"]["lateral_S"] == pytest.approx(3874.985039178884, rel=1e-6)
    assert abs(s["hil"]["loop_energy_J"]["final"] - -7.574056011816488e-07) < 1e-9  # Of 49 J of kinetic energy.


def test_default_thesis_hil_numbers_are_those_before_compilation():
    """DefaultThesis (latency, a 100 Hz hexapod, a noisy quantised sensor: the loop
    gains energy and the force interlock trips at the second impact), pinned with the
    loop's delays where docs/physics.md §6.6 puts them (before that fix every delay was a
    sample short and the trip came at 1.5355 s, at 4609.5 N).  The logs are taken at the
    loop period: the first-contact time is interpolated between loop samples, the
    tracking RMS and the loop-energy ledger are over loop samples."""
    s = hil_summary("DefaultThesis")
    assert s["status"] == "interlock"
    trip = s["hil"]["interlock"]
    assert trip["reason"] == "contact_force"
    assert trip["time_s"] == pytest.approx(1.5205, rel=1e-6)
    assert trip["value"] == pytest.approx(5039.140225901162, rel=1e-6)
    assert s["first_contact_time_s"] == pytest.approx(1.0908922473884812, rel=1e-6)
    assert s["max_penetration_m"] == pytest.approx(0.00034174430889044247, rel=1e-6)
    assert s["peak_force_N"]["chaser"]["axial"] == pytest.approx(2603.816566082847, rel=1e-6)
    assert s["peak_force_N"]["chaser"]["shear"] == pytest.approx(4314.287137695837, rel=1e-6)
    assert s["hil"]["restitution"]["hardware"][0] == pytest.approx(3.4272810881429123, rel=1e-6)
    assert s["hil"]["restitution"]["hil"][0] == pytest.approx(6.388886296757859, rel=1e-6)
    assert s["hil"]["tracking_error_m"]["rms"] == pytest.approx(0.0003910914220831198, rel=1e-6)
    assert s["hil"]["loop_energy_J"]["final"] == pytest.approx(0.8598435658941825, rel=1e-6)


_THESIS_RUN = """
import json
from docksim_drake.run.numerical_run import summarize
from docksim_drake.run.runner import simulate
from docksim_drake.model.scenario import load_scenario
s = summarize(simulate(load_scenario(name="ThesisWorstCase"), "ThesisWorstCase"))
print(json.dumps({k: s[k] for k in ("steps", "docking_time_s", "first_contact_time_s", "max_penetration_m",
                                    "peak_force_N", "peak_torque_Nm", "energy_J", "impacts")}))
"""


def thesis_numbers(disable_jit: bool) -> dict:
    env = dict(os.environ, NUMBA_DISABLE_JIT="1" if disable_jit else "0")
    out = subprocess.run([sys.executable, "-c", _THESIS_RUN], env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_compiled_and_plain_python_give_the_same_thesis_run():
    """The compiled functions are the pure functions: run as plain Python they take the
    same 452 steps to the same numbers (to rounding: libm and CPython round a few
    functions, hypot among them, differently in the last bit)."""
    compiled, plain = thesis_numbers(False), thesis_numbers(True)
    assert compiled["steps"] == plain["steps"] == 452
    assert compiled["impacts"] == plain["impacts"]

    def leaves(d, path=""):
        for k, v in d.items():
            if isinstance(v, dict):
                yield from leaves(v, f"{path}{k}.")
            else:
                yield f"{path}{k}", v

    plain_leaves = dict(leaves(plain))
    for key, value in leaves(compiled):
        if isinstance(value, float) and abs(value) > 1e-6:
            assert value == pytest.approx(plain_leaves[key], rel=1e-9), key


def test_the_cache_lives_under_a_hash_of_the_sources(tmp_path, monkeypatch):
    monkeypatch.setenv("DOCKSIM_CACHE_DIR", str(tmp_path))
    first = jit.cache_dir()
    assert first.parent == tmp_path and first.name == f"numba-{jit.source_hash()}"
    assert jit.source_hash() == jit.source_hash()  # Deterministic.
    old, recent = tmp_path / "numba-0000", tmp_path / "numba-1111"
    for path in (old, recent, first):
        path.mkdir()
    os.utime(old, (0.0, 0.0))
    jit.prune_stale(first)
    assert not old.exists() and recent.exists() and first.exists()


def test_all_finite_and_the_interlock_order():
    assert all_finite(np.array([0.0, -1e308, 1e308]))
    for bad in (math.nan, math.inf, -math.inf):
        assert not all_finite(np.array([1.0, bad, 2.0]))
    assert all_finite(np.zeros(0))
    inf = math.inf
    params = [4500.0, 1.0, 1.0, 1.0, 1.0, inf, inf, inf, inf, 0.005]
    force = np.zeros(25)
    wrench = np.zeros(6)
    force[12:15] = (3000.0, 4000.0, 0.0)  # |F| = 5 kN, above the limit.

    def check(legs, saturated, finite=True, age=None):
        return interlock_check(params, force, legs, saturated, wrench, age, finite)

    assert check(None, 1.0) == (REASON_CODE["contact_force"], 5000.0, 4500.0)
    assert check(None, 1.0, finite=False) == (REASON_CODE["non_finite"], 1.0, 1.0)  # A flag: NaN cannot go in JSON.
    force[12:15] = 0.0
    assert check([0.0, 1.0, 0.0, 1.0, 0.0], 1.0)[0] == REASON_CODE["leg_velocity"]
    assert check([0.0, 0.0, 0.0, 1.0, 0.0], 1.0)[0] == REASON_CODE["sensor_saturation"]
    assert check([0.0, 0.0, 0.0, 1.0, 0.0], 0.0)[0] == REASON_CODE["fk_not_converged"]
    assert check(None, 0.0) == (0, 0.0, 0.0)


class Doubler(LeafSystem):
    """y = 2 u, in Python (a system for the timer to see)."""

    def __init__(self):
        super().__init__()
        self._u = self.DeclareVectorInputPort("u", 1)
        self.DeclareVectorOutputPort("y", 1, self._calc, prerequisites_of_calc={self._u.ticket()})

    def _calc(self, context, output):
        output.SetAtIndex(0, 2.0 * self._u.Eval(context)[0])


def test_the_bench_timer_counts_every_callback_and_leaves_the_results_alone():
    timer = CallbackTimer()
    builder = DiagramBuilder()
    source = builder.AddSystem(ConstantVectorSource([1.5]))
    with timer.wrapping():
        first = builder.AddNamedSystem("first", Doubler())
        second = builder.AddNamedSystem("second", Doubler())
    plain = builder.AddNamedSystem("plain", Doubler())  # Built outside: not timed.
    builder.Connect(source.get_output_port(), first.get_input_port())
    builder.Connect(first.get_output_port(), second.get_input_port())
    builder.Connect(second.get_output_port(), plain.get_input_port())
    diagram = builder.Build()
    diagram.set_name("d")
    assert LeafSystem.DeclareVectorOutputPort is not timer._declaration  # Restored on exit.
    context = diagram.CreateDefaultContext()
    for k in range(3):
        source.get_mutable_source_value(source.GetMyMutableContextFromRoot(context)).SetAtIndex(0, float(k))
        assert plain.get_output_port().Eval(plain.GetMyContextFromRoot(context))[0] == 8.0 * k
    stats = timer.stats()
    assert set(stats) == {("::d::first", "_calc"), ("::d::second", "_calc")}
    assert all(calls == 3 and seconds > 0.0 for calls, seconds in stats.values())
    timer.reset()
    assert all(calls == 0 for calls, _ in timer.stats().values())


def test_the_sweep_bench_runs_both_worker_counts():
    result = bench_sweep(1, samples=4)
    assert result["cases"] == 4
    assert set(result["cases_per_minute"]) == {"1", "2"} and set(result["speedup"]) == {"2"}
    assert all(rate > 0.0 for rate in result["cases_per_minute"].values())
