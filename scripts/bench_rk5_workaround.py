#!/usr/bin/env python3
"""runge_kutta5 / bogacki_shampine3 on the thesis case, with and without the stale-cache
workaround of docs/upstream/rk5_stale_cache.md, beside runge_kutta3.

docksim refuses both schemes (docksim_drake/model/scenario.py, UNRELIABLE_SCHEMES); this
script builds docksim's own diagram (MakeNumericalDiagram) and runs it outside that
check.  `--caching` picks:

* ``on``: Drake's default; wrong after every rejected step (Drake 1.51).
* ``off``: ``diagram_context.DisableCaching()``.
* ``workaround``: caching disabled only for the cache entries that lie between the
  continuous state and the time derivatives (every entry of the plant, the detector
  and the contact system; `disable_derivative_chain_caching`); results are bit-for-bit
  those of ``off``.

Prints docking time, peak chaser axial/shear, relative energy error of the undamped,
frictionless case, steps, rejected steps, derivative evaluations and the median wall
time of `--repeat` runs.

    python scripts/bench_rk5_workaround.py [--repeat 5]
"""

import argparse
import statistics
import sys

from pydrake.systems.analysis import SimulatorConfig
from pydrake.systems.framework import CacheIndex

from docksim_drake.run.numerical_run import summarize
from docksim_drake.run.runner import DockingSim
from docksim_drake.model.scenario import DEFAULT_SCENARIO_FILE, load_scenario

UNDAMPED = (("contact.damping", "none"), ("contact.friction", "none"))


def cache_entries(system):
    """All cache entries of `system`.  pydrake binds no num_cache_entries(); a
    LeafSystem declares its output ports' entries after its other entries (true of
    MultibodyPlant and of docksim's systems), so the last output port's entry is the
    last entry."""
    n = 1 + max(int(system.get_output_port(i).cache_entry().cache_index()) for i in range(system.num_output_ports()))
    return [system.get_cache_entry(CacheIndex(i)) for i in range(n)]


def disable_derivative_chain_caching(sim) -> None:
    """The workaround: no cache entry between the continuous state and the time
    derivatives keeps a value across the integrator's silent restore of a rejected
    step.  (Entries that depend on time are invalidated by its SetTime already.)"""
    for system in (sim.plant, sim.contact.detector, sim.contact.contact):
        context = system.GetMyContextFromRoot(sim.context)
        for entry in cache_entries(system):
            entry.disable_caching(context)


def run(scheme: str, accuracy: float, caching: str, overrides=()) -> dict:
    scenario = load_scenario(DEFAULT_SCENARIO_FILE, "ThesisWorstCase", list(overrides))
    # Set after loading: load_scenario's validation refuses these schemes.
    scenario.simulator_config = SimulatorConfig(
        integration_scheme=scheme, accuracy=accuracy, max_step_size=0.02, use_error_control=True
    )
    sim = DockingSim(scenario)
    sim.reset(scenario, "ThesisWorstCase")
    if caching == "off":
        sim.context.DisableCaching()
    elif caching == "workaround":
        disable_derivative_chain_caching(sim)
    run = sim.run()
    integrator = sim.simulator.get_integrator()
    s = summarize(run)
    return {
        "docking_time_s": s["docking_time_s"],
        "peak_axial_N": s["peak_force_N"]["chaser"]["axial"],
        "peak_shear_N": s["peak_force_N"]["chaser"]["shear"],
        "energy_error": -s["energy_J"]["dissipated"] / s["energy_J"]["initial_kinetic"],
        "steps": integrator.get_num_steps_taken(),
        "rejected": integrator.get_num_step_shrinkages_from_error_control(),
        "derivatives": integrator.get_num_derivative_evaluations(),
        "wall_s": run.wall_time_s,
    }


CASES = (
    ("runge_kutta3", 1e-6, "on"),
    ("runge_kutta3", 1e-6, "workaround"),  # The same trajectory: the cost of the workaround alone.
    ("runge_kutta3", 1e-7, "on"),
    ("runge_kutta5", 1e-6, "on"),
    ("runge_kutta5", 1e-6, "workaround"),
    ("runge_kutta5", 1e-7, "on"),
    ("runge_kutta5", 1e-7, "off"),
    ("runge_kutta5", 1e-7, "workaround"),
    ("runge_kutta5", 1e-8, "workaround"),
    ("runge_kutta5", 1e-9, "workaround"),
    ("bogacki_shampine3", 1e-6, "workaround"),
    ("bogacki_shampine3", 1e-7, "on"),
    ("bogacki_shampine3", 1e-7, "workaround"),
)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="runs per case for the median wall time (default 5)")
    args = parser.parse_args(argv)
    print(
        f"{'scheme':<18} {'accuracy':>8} {'caching':<10} {'docking [s]':>11} {'axial [N]':>9} {'shear [N]':>9} "
        f"{'energy err':>10} {'steps':>5} {'rej':>4} {'derivs':>6} {'wall [s]':>8}"
    )
    for scheme, accuracy, caching in CASES:
        runs = [run(scheme, accuracy, caching) for _ in range(args.repeat)]
        r = runs[0]
        wall = statistics.median(x["wall_s"] for x in runs)
        energy = run(scheme, accuracy, caching, UNDAMPED)["energy_error"]
        print(
            f"{scheme:<18} {accuracy:>8.0e} {caching:<10} {r['docking_time_s']:>11.6f} {r['peak_axial_N']:>9.1f} "
            f"{r['peak_shear_N']:>9.1f} {energy:>10.2e} {r['steps']:>5} {r['rejected']:>4} {r['derivatives']:>6} {wall:>8.3f}",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
