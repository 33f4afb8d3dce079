"""Benchmark of `docksim sweep` (not a test): cases per minute of one spec with 1 and
with N worker processes, the speed-up, and a check that the runs gave the same rows.

    python scripts/bench_sweep.py [SPEC.yaml] [--workers 1 2] [--repeat R] [--samples N]

Default spec: diagrams/sweeps/monte_carlo.yaml (300 cases; `--samples` takes fewer).
Each run starts from an empty database in a temporary folder; the wall time includes
starting the workers.  The worker counts alternate `--repeat` times and the best rate of
each is kept: on a machine shared with other jobs, the best run is the least disturbed.
With `--keep-workers` the worker processes are kept from run to run
(run_sweep(keep_workers=True)), as the in-process runner of one worker is: only the
first run of each count pays the workers' start-up.
"""

import argparse
import sys
import tempfile
from pathlib import Path

from docksim_drake.core.resources import data_path
from docksim_drake.sweep.campaign import load_sweep_spec, run_sweep, shutdown_pools
from docksim_drake.sweep.store import SweepStore

# Columns that say where and how fast a case ran, not what it gave.
RUN_COLUMNS = {"wall_time_s", "sim_wall_time_s", "built", "worker", "finished_utc", "sweep_run"}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("spec", nargs="?", type=Path, default=data_path("diagrams", "sweeps/monte_carlo.yaml"))
    p.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    p.add_argument("--repeat", type=int, default=1)
    p.add_argument("--samples", type=int, help="Monte Carlo draws to run (default: the spec's)")
    p.add_argument("--keep-workers", action="store_true", help="keep the worker processes from run to run")
    args = p.parse_args(argv)
    spec, _, text = load_sweep_spec(args.spec)
    if args.samples:
        spec.samples = args.samples
    rates, rows = {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        for k, n in [(k, n) for k in range(args.repeat) for n in args.workers]:
            db = Path(tmp) / f"w{n}-{k}.sqlite"
            result = run_sweep(spec, db, base_text=text, workers=n, progress=False, keep_workers=args.keep_workers)
            rates[n] = max(rates.get(n, 0.0), result.cases_per_min)
            store = SweepStore(db)
            rows[n] = {r["case_id"]: {k: v for k, v in r.items() if k not in RUN_COLUMNS} for r in store.rows()}
            walls = sorted(r["wall_time_s"] for r in store.rows())
            store.close()
            print(f"{spec.name}: {n} worker(s): {result.cases_run} cases in {result.wall_time_s:.1f} s = "
                  f"{result.cases_per_min:.1f} cases/min ({result.executor}; median case {walls[len(walls) // 2]:.3f} s)")
    shutdown_pools()
    base = args.workers[0]
    for n in args.workers[1:]:
        print(f"best of {args.repeat}: {rates[base]:.1f} cases/min with {base}, {rates[n]:.1f} with {n} worker(s): "
              f"speed-up {rates[n] / rates[base]:.2f}×; same rows: {rows[n] == rows[base]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
