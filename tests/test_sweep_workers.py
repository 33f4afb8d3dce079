"""Local sweep workers start once (docs/sweeps.md "Execution"): each warms up (imports,
kernels, the runner of the first case) before its first case, a kept pool serves the
next sweep of this process with its runners warm, and a cancelled pool's workers are
ended at once."""

from multiprocessing.connection import wait
from pathlib import Path

from docksim_drake.sweep import campaign as sweep
from docksim_drake.sweep.campaign import LocalExecutor, Task, load_sweep_spec, run_sweep, shutdown_pools
from docksim_drake.sweep.models import get_model
from docksim_drake.sweep.store import SweepStore

ROOT = Path(__file__).resolve().parent.parent
NUMERICAL = ROOT / "diagrams" / "numerical.yaml"
BOUNCE = """
set:
  initial.axial_gap: -0.1995
  duration: 0.04
  stop_on_docking: false
grid:
  initial.lateral_offset[0]: [-0.004, 0.0, 0.004]
  initial.closing_speed: [0.02, 0.03]
"""
RUN_COLUMNS = {"wall_time_s", "sim_wall_time_s", "built", "worker", "finished_utc", "sweep_run"}


def rows(db) -> list[dict]:
    store = SweepStore(db)
    try:
        return store.rows()
    finally:
        store.close()


def test_kept_workers_warm_up_once_and_serve_the_next_sweep(tmp_path):
    path = tmp_path / "spec.yaml"
    path.write_text(f"base: {{file: {NUMERICAL}, name: Defaults}}\n" + BOUNCE)
    spec, _, text = load_sweep_spec(path)
    try:
        first = run_sweep(spec, tmp_path / "a.sqlite", base_text=text, workers=2, progress=False, keep_workers=True)
        assert first.status == "finished" and 2 in sweep._POOLS
        pool = sweep._POOLS[2]
        pids = {p.pid for p in pool._processes.values()}
        second = run_sweep(spec, tmp_path / "b.sqlite", base_text=text, workers=2, progress=False, keep_workers=True)
        assert second.status == "finished"
        a, b = rows(tmp_path / "a.sqlite"), rows(tmp_path / "b.sqlite")
        assert len(a) == len(b) == 6
        assert all(r["built"] == 0 for r in a + b)  # Built by each worker's warm-up, before its first case.
        # The same processes: the kept pool's. Which of them takes a case is the pool's
        # choice (the first one free may take them all), so each sweep's workers are
        # held to the pool, not to each other.
        assert sweep._POOLS[2] is pool
        assert {int(r["worker"].rsplit(":", 1)[1]) for r in a + b} <= pids
        strip = lambda rs: {r["case_id"]: {k: v for k, v in r.items() if k not in RUN_COLUMNS} for r in rs}  # noqa: E731
        assert strip(a) == strip(b)
    finally:
        shutdown_pools()
    assert not sweep._POOLS


def test_a_cancelled_kept_pool_ends_its_workers_and_is_not_kept(tmp_path):
    path = tmp_path / "spec.yaml"
    path.write_text(f"base: {{file: {NUMERICAL}, name: Defaults}}\n" + BOUNCE)
    spec, _, text = load_sweep_spec(path)
    entry = get_model(spec.model)
    tasks = [Task(f"c{i}", entry, entry, spec.base_name, text, (("initial.closing_speed", 0.02 + 0.01 * i),)) for i in range(2)]
    executor = LocalExecutor(2, warm=sweep.warm_tasks(tasks), keep=True)
    try:
        assert [row["status"] for _, row, _ in executor.map(tasks)]
        processes = list(executor.pool._processes.values())
        assert processes and all(p.is_alive() for p in processes)
    finally:
        executor.close(cancel=True)
    ended = set(wait([p.sentinel for p in processes], timeout=5))  # Process.is_alive() lies once the pool reaped them.
    assert ended == {p.sentinel for p in processes}
    assert 2 not in sweep._POOLS
