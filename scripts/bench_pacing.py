"""Benchmark of the real-time pacing mechanism alone (not a test; docs/hil_rig.md,
"Real-time pacing"), on a loop as cheap as a fused HIL loop: a Drake diagram with one
10 kHz discrete system (a ZeroOrderHold fed back through a gain) and a step hook
burning WORK_US of CPU per loop step.  Drake's set_target_realtime_rate with
pacing.LatenessMonitor ("before") against pacing.DeadlinePacer with pacing.gc_paused
("after"), alternated in one process; lateness p50/p99/max and overruns of each.

    python scripts/bench_pacing.py [DURATION_S [WORK_US]]
"""
import os, sys, time
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, EventStatus
from pydrake.systems.primitives import Gain, ZeroOrderHold
from docksim_drake.run.pacing import DeadlinePacer, LatenessMonitor, gc_paused, timing_summary

T = 1e-4
duration = float(sys.argv[1]) if len(sys.argv) > 1 else 1.0
work_us = float(sys.argv[2]) if len(sys.argv) > 2 else 20.0
b = DiagramBuilder()
zoh = b.AddSystem(ZeroOrderHold(T, 6))
g = b.AddSystem(Gain(0.999, 6))
b.Connect(zoh.get_output_port(), g.get_input_port()); b.Connect(g.get_output_port(), zoh.get_input_port())
d = b.Build()

def burn(root_context):
    end = time.perf_counter_ns() + int(work_us * 1e3)
    while time.perf_counter_ns() < end:
        pass

def run(mode):
    sim = Simulator(d)
    hooks = [burn]
    if mode == "before":
        mon = LatenessMonitor(sim, 1.0); hooks.append(mon); sim.set_target_realtime_rate(1.0)
    else:
        mon = DeadlinePacer(T, 1.0); hooks.append(mon)
    def on_step(c):
        for h in hooks: h(c)
        return EventStatus.DidNothing()
    sim.set_monitor(on_step)
    ctx = __import__("contextlib").nullcontext() if mode == "before" else gc_paused()
    with ctx:
        sim.Initialize(); sim.AdvanceTo(duration)
    return timing_summary(mon.lateness)

run("after")
for mode in ("before", "after", "before", "after"):
    t = run(mode)
    print(f"{mode:6s} 10 kHz, {work_us:g} us work/step: steps {t['steps']} p50 {t['p50_us']:.1f} p99 {t['p99_us']:.1f} max {t['max_us']:.1f} us, "
          f"overruns {t['overruns']} ({100 * t['overrun_fraction']:.2f} %), load {os.getloadavg()[0]:.2f}", flush=True)
