"""Sweeps (docs/sweeps.md): many cases of one base scenario through a build-once runner,
in local worker processes or on a dask.distributed cluster, every finished case one
committed row of an SQLite file; a rerun runs only the missing cases.

    spec = load_sweep_spec("diagrams/sweeps/capture_envelope.yaml")
    result = run_sweep(spec, "runs/envelope/sweep.sqlite", workers=2)

Each worker keeps one runner per distinct structure (`Runner.structure(scenario)`,
for the numerical model its contact laws) and resets it per case: the swept numbers
are numeric Parameters and states in the runner's Context, so only a change of law
builds another diagram.  The main process alone writes the database.
"""

from __future__ import annotations

import hashlib
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import typing
from dataclasses import dataclass
from pathlib import Path

from docksim_drake.core.errors import UserError
from docksim_drake.model.scenario import ScenarioError, scenario_file_text
from docksim_drake.sweep.models import SweepModel, get_model, reference_paths, resolve
from docksim_drake.sweep.spec import (
    Case,
    SweepSpec,
    SweepSpecError,
    case_id,
    check_paths,
    grid_case,
    grid_shape,
    initial_cases,
    parse_spec,
    read_spec_text,
    refinement,
)
from docksim_drake.sweep.store import StoreError, SweepStore, utc_now


class SweepError(UserError, ValueError):
    """A sweep that cannot start (a bad database, no cluster); the message starts with
    the role of the input at fault (`role`: "database", "workers", "dask scheduler")."""

    def __init__(self, role: str, message: str):
        super().__init__(message, subject=role)


class WorkerLost(RuntimeError):
    """A worker process died (a case crashed it); the finished rows are kept."""


# ---------------------------------------------------------------------------
# Loading a spec.


def load_sweep_spec(path, model: typing.Optional[str] = None) -> tuple[SweepSpec, object, str]:
    """(spec, base scenario, base scenario text) of a spec file; `model` overrides the
    spec's.  The base scenario is loaded with the model's loader (its `set` applied)
    and every swept path checked against it.  Raises SweepSpecError."""
    path = Path(path)
    spec = parse_spec(read_spec_text(path), file=path, model=model)
    return prepare(spec)


def prepare(spec: SweepSpec) -> tuple[SweepSpec, object, str]:
    entry = get_model(spec.model)
    try:
        base = resolve(entry.load)(spec.base_file, spec.base_name, list(spec.set))
    except ScenarioError as e:
        where = {"scenario file": "base.file", "scenario name": "base.name"}.get(e.role)  # The spec's fields of those roles.
        if where:
            raise SweepSpecError(where, e.detail) from None
        if any(e.path == p for p, _ in spec.set):
            raise SweepSpecError(f"set.{e.path}", str(e).split(": ", 1)[-1]) from None
        raise SweepSpecError("base", f"{spec.base_name} with the spec's set: {e}") from None
    check_paths(spec, base)
    text = scenario_file_text(spec.base_name, base)
    return spec, base, text


def spec_record(spec: SweepSpec) -> dict:
    """The parsed spec as the database keeps it (the report reads it back)."""
    record = spec.canonical()
    record.update(name=spec.name, envelope_axes=[list(a) for a in spec.envelope_axes], description=spec.description,
                  base_file=str(spec.base_file))
    return record


def spec_hash(spec: SweepSpec, base_text: str) -> str:
    text = json.dumps(spec.canonical(), sort_keys=True) + "\n" + base_text
    return hashlib.sha1(text.encode()).hexdigest()


def code_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    def v(name):
        try:
            return version(name)
        except PackageNotFoundError:
            return "?"

    text = f"docksim-drake {v('docksim-drake')}"
    root = Path(__file__).resolve().parents[2]
    if (root / ".git").exists():
        try:
            commit = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"], capture_output=True, text=True, timeout=5).stdout.strip()
            dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"], capture_output=True, text=True, timeout=5).stdout.strip()
            if commit:
                text += f" (git {commit}{', modified' if dirty else ''})"
        except (OSError, subprocess.SubprocessError):
            pass
    return text + f", drake {v('drake')}"


# ---------------------------------------------------------------------------
# One case, in a worker.


@dataclass(frozen=True)
class Task:
    """Everything a worker needs for one case, as plain data."""

    case_id: str
    model: SweepModel  # The model that runs it.
    loader: SweepModel  # The model whose loader reads the base scenario.
    base_name: str
    base_text: str  # The resolved base scenario (spec's `set` applied), a scenario file's text.
    params: tuple  # ((path, value), ...)
    to_reference: typing.Optional[str] = None  # "module:function" for a reference case.


_local = threading.local()  # Per worker thread: {(runner, structure): runner}.


def _runner(model: SweepModel, scenario) -> tuple[object, bool]:
    cache = getattr(_local, "runners", None)
    if cache is None:
        cache = _local.runners = {}
    cls = resolve(model.runner)
    key = (model.runner, repr(cls.structure(scenario)))
    if key not in cache:
        cache[key] = cls(scenario)
        return cache[key], True
    return cache[key], False


def _drop_runner(model: SweepModel, scenario) -> None:
    cache = getattr(_local, "runners", {})
    try:
        cache.pop((model.runner, repr(resolve(model.runner).structure(scenario))), None)
    except Exception:  # noqa: BLE001 - the structure itself failed; nothing cached for it.
        pass


# Loaders that are `scenario.load_scenario` (the base entry, then `with_overrides` of the
# case's values): for them a worker loads the base once and applies each case's values.
_OVERRIDE_LOADERS = ("docksim_drake.model.scenario:load_scenario", "docksim_drake.model.hil_scenario:load_hil_scenario")
_bases: dict = {}  # Per worker process: (loader, base name, base text) → the base scenario, loaded once.


def _load_text(task: Task, params):
    fd, name = tempfile.mkstemp(prefix="docksim-sweep-", suffix=".yaml")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(task.base_text)
        return resolve(task.loader.load)(Path(name), task.base_name, list(params))
    finally:
        os.unlink(name)


def _load(task: Task):
    """The case's scenario.  The base scenario is parsed once per worker (docs/sweeps.md
    "Execution") when the loader allows it; a base that does not load alone (a case's
    values may make it valid) is loaded with each case's values, as before."""
    if task.loader.load not in _OVERRIDE_LOADERS:
        return _load_text(task, task.params)
    from docksim_drake.model.scenario import with_overrides

    key = (task.loader.load, task.base_name, task.base_text)
    base = _bases.get(key)
    if base is None:
        try:
            base = _load_text(task, ())
        except ScenarioError:
            return _load_text(task, task.params)
        if len(_bases) >= 8:
            _bases.clear()
        _bases[key] = base
    return with_overrides(base, task.params)


def run_task(task: Task) -> dict:
    """Runs one case and returns its row (results, or its error): a scenario the
    loader refuses is `invalid`, any other exception `error`; only Ctrl-C propagates."""
    start = time.perf_counter()
    row = {"case_id": task.case_id, "worker": f"{socket.gethostname()}:{os.getpid()}", "built": 0, "error": None}
    scenario = None
    try:
        scenario = _load(task)
        if task.to_reference:
            scenario = resolve(task.to_reference)(scenario)
        runner, built = _runner(task.model, scenario)
        row["built"] = int(built)
        try:
            runner.reset(scenario, task.case_id)
            run = runner.run(())
        except BaseException:
            _drop_runner(task.model, scenario)
            raise
        if getattr(run, "status", "") == "interrupted":
            raise KeyboardInterrupt
        summary = resolve(task.model.summarize)(run)
        row.update(resolve(task.model.row)(run, summary))
    except KeyboardInterrupt:
        raise
    except ScenarioError as e:
        row.update(status="invalid", error=str(e))
    except Exception as e:  # noqa: BLE001 - a failing case is a result: recorded, and the sweep goes on.
        first = (str(e).splitlines() or [""])[0]
        row.update(status="error", error=f"{type(e).__name__}: {first}")
    row["wall_time_s"] = time.perf_counter() - start
    row["finished_utc"] = utc_now()
    return row


# ---------------------------------------------------------------------------
# Executors: in process, local processes, a dask cluster.


def default_workers() -> int:
    """The cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # Not on Linux.
        return os.cpu_count() or 1


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # The main process handles Ctrl-C.


def _warm(warm: tuple = ()) -> None:
    """Builds the runner of each task of `warm` (the first case of each model) in this
    worker's cache and initializes its simulator once, so that the imports, the compiled
    kernels' loading and the diagram build are paid once per worker, before its first
    case (docs/sweeps.md "Execution").  A warm-up that fails is left for the case itself
    to report."""
    for task in warm:
        scenario = None
        try:
            scenario = _load(task)
            if task.to_reference:
                scenario = resolve(task.to_reference)(scenario)
            runner, _ = _runner(task.model, scenario)
            runner.reset(scenario, task.case_id)
            simulator = getattr(runner, "simulator", None)
            if simulator is not None:
                simulator.Initialize()  # The kernels of the first evaluations, loaded.
        except Exception:  # noqa: BLE001 - the case that needs it reports the error.
            if scenario is not None:
                _drop_runner(task.model, scenario)


def _warm_worker(warm: tuple = ()) -> None:
    """A local worker's initializer: SIGINT ignored (the main process handles Ctrl-C),
    then `_warm`, in parallel with the other workers' start-up."""
    _ignore_sigint()
    _warm(warm)


def warm_tasks(tasks) -> tuple:
    """The first task of each model among `tasks`: what a worker warms up on."""
    first: dict = {}
    for task in tasks:
        first.setdefault(task.model.runner, task)
    return tuple(first.values())


_POOLS: dict = {}  # workers → a kept ProcessPoolExecutor (LocalExecutor(keep=True)), for this process's later sweeps.


def shutdown_pools() -> None:
    """Ends the worker pools kept for later sweeps (LocalExecutor(keep=True))."""
    while _POOLS:
        _, pool = _POOLS.popitem()
        pool.shutdown(wait=True, cancel_futures=True)


class SerialExecutor:
    description = "in process"

    def map(self, tasks):
        for task in tasks:
            yield task, run_task(task), None

    def close(self, cancel: bool = False) -> None:
        pass


class LocalExecutor:
    """A standard-library process pool (spawned workers, which ignore SIGINT and warm up
    on `warm`, see _warm_worker) whose workers take cases until the sweep ends.  With
    `keep`, the pool outlives `close()` for this process's later sweeps of the same
    worker count (their runners and kernels stay warm; `shutdown_pools` ends it), unless
    the sweep was cancelled."""

    def __init__(self, workers: int, warm: tuple = (), keep: bool = False):
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        self.workers = workers
        self.keep = keep
        self.description = f"{workers} local worker processes"
        pool = _POOLS.pop(workers, None) if keep else None
        if pool is not None and getattr(pool, "_broken", False):
            pool.shutdown(wait=False, cancel_futures=True)
            pool = None
        if pool is None:
            pool = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                                       initializer=_warm_worker, initargs=(tuple(warm),))
        self.pool = pool

    def map(self, tasks):
        from concurrent.futures import as_completed
        from concurrent.futures.process import BrokenProcessPool

        futures = {self.pool.submit(run_task, t): t for t in tasks}
        for f in as_completed(futures):
            try:
                yield futures[f], f.result(), None
            except BrokenProcessPool as e:
                raise WorkerLost(f"a worker process died ({e}); the finished cases are kept, rerun to go on") from None

    def close(self, cancel: bool = False) -> None:
        if not cancel:
            if self.keep and not getattr(self.pool, "_broken", False):
                _POOLS[self.workers] = self.pool  # Idle now: the next sweep's.
                return
            self.pool.shutdown(wait=True)
            return
        terminate = getattr(self.pool, "terminate_workers", None)  # Python ≥ 3.14.
        if terminate is not None:
            self.pool.shutdown(wait=False, cancel_futures=True)
            terminate()
            return
        # Taken before shutdown: it forgets them (Python 3.11 sets _processes to None), and
        # a cancelled pool's workers would finish their case before the process can exit.
        processes = list((getattr(self.pool, "_processes", None) or {}).values())
        self.pool.shutdown(wait=False, cancel_futures=True)
        _end_processes(processes)


def _end_processes(processes, grace_s: float = 2.0) -> None:
    """Ends worker processes now: SIGTERM, then SIGKILL for those still running after
    `grace_s` (a worker in a case defers SIGTERM to the case's end, docksim_drake.core.signals).
    Their ends are read from each process's sentinel: the pool's manager thread may reap
    them first, after which `Process.is_alive()` cannot tell."""
    from multiprocessing.connection import wait

    def running(ps):
        ended = set(wait([p.sentinel for p in ps], timeout=0)) if ps else set()
        return [p for p in ps if p.sentinel not in ended]

    for signal_them in (lambda p: p.terminate(), lambda p: p.kill()):
        left = running(processes)
        for p in left:
            try:
                signal_them(p)
            except (OSError, ValueError):  # Already reaped, or closed.
                pass
        if left:
            wait([p.sentinel for p in left], timeout=grace_s)


class DaskExecutor:
    """The cases as tasks of a running dask.distributed scheduler."""

    def __init__(self, address: str):
        try:
            from distributed import Client
        except ImportError:
            raise SweepError("dask scheduler", "needs dask.distributed: pip install 'docksim-drake[cluster]'") from None
        try:
            self.client = Client(address, timeout="20s")
        except (OSError, TimeoutError, ValueError) as e:
            raise SweepError("dask scheduler", f"cannot connect to {address}: {e}") from None
        n = len(self.client.scheduler_info().get("workers", {}))
        self.description = f"dask scheduler {address} ({n} workers)"
        self._futures = []

    def map(self, tasks):
        from distributed import as_completed

        tasks = list(tasks)
        try:  # Each worker process loads the modules and kernels once (their threads then build their runners).
            self.client.run(_warm, warm_tasks(tasks), wait=False)
        except Exception:  # noqa: BLE001 - a warm-up is an optimisation; the cases report their own errors.
            pass
        futures = {}
        for t in tasks:
            futures[self.client.submit(run_task, t, pure=False, key=f"docksim-case-{t.case_id}-{os.urandom(4).hex()}")] = t
        self._futures = list(futures)
        for f in as_completed(list(futures)):
            try:
                yield futures[f], f.result(), None
            except Exception as e:  # noqa: BLE001 - a lost worker: the case stays missing, a rerun runs it.
                yield futures[f], None, e

    def close(self, cancel: bool = False) -> None:
        if cancel and self._futures:
            self.client.cancel(self._futures)
        self.client.close()


# ---------------------------------------------------------------------------
# Progress.


class SweepProgress:
    """A tqdm bar on stderr: cases done, failures, cases per minute, ETA."""

    def __init__(self, label: str, enabled: bool = True):
        self.done = 0
        self.failed = 0
        self.start = time.perf_counter()
        self._bar = None
        if enabled:
            from tqdm import tqdm

            self._bar = tqdm(total=0, desc=label, unit="case", file=sys.stderr, mininterval=0.5,
                             bar_format="{desc}: {n_fmt}/{total_fmt} cases |{bar}| [{elapsed}, ETA {remaining}{postfix}]")
            self._bar.set_postfix_str("0 failed")

    def add(self, n: int) -> None:
        if self._bar is not None and n:
            self._bar.total += n
            self._bar.refresh()

    def finished(self, failed: bool) -> None:
        self.done += 1
        self.failed += int(failed)
        if self._bar is not None:
            minutes = (time.perf_counter() - self.start) / 60.0
            rate = self.done / minutes if minutes > 0 else 0.0
            self._bar.set_postfix_str(f"{self.failed} failed, {rate:.1f} cases/min", refresh=False)
            self._bar.update(1)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None


# ---------------------------------------------------------------------------
# The sweep.


@dataclass
class SweepResult:
    db: Path
    status: str  # finished | interrupted | failed
    cases_total: int  # Rows in the database (cases and references).
    cases_run: int  # Run by this invocation.
    failures: int  # Of those, status error or invalid.
    lost: int  # Cases whose worker was lost (not stored; a rerun runs them).
    wall_time_s: float
    executor: str
    message: str = ""

    @property
    def cases_per_min(self) -> float:
        return 60.0 * self.cases_run / self.wall_time_s if self.wall_time_s > 0 else 0.0


def _reference_case(spec: SweepSpec, case: Case) -> Case:
    model = get_model(spec.model)
    keep = set(reference_paths(model, spec.paths))
    params = tuple((p, v) for p, v in case.params if p in keep)
    return Case("r" + case_id(params), params, case.round, None, None)


def _rows_for(spec: SweepSpec, cases: list[Case]) -> list[tuple[Task, dict]]:
    """(case, its row's case columns, the model that runs it, the reference conversion)
    of each case, preceded by its reference case if the model has one."""
    entry = get_model(spec.model)
    out = []
    seen = set()
    for case in cases:
        columns = {
            "kind": "case",
            "model": entry.name,
            "round": case.round,
            "sample": case.sample,
            "lattice": json.dumps([case.lattice[0], list(case.lattice[1])]) if case.lattice else None,
            "reference_id": None,
            "params": json.dumps(dict(case.params)),
            **dict(case.params),
        }
        if entry.reference:
            ref = _reference_case(spec, case)
            columns["reference_id"] = ref.case_id
            if ref.case_id not in seen:
                seen.add(ref.case_id)
                ref_columns = {
                    "kind": "reference",
                    "model": entry.reference,
                    "round": ref.round,
                    "sample": None,
                    "lattice": None,
                    "reference_id": None,
                    "params": json.dumps(dict(ref.params)),
                    **dict(ref.params),
                }
                out.append((ref, ref_columns, get_model(entry.reference), entry.to_reference))
        out.append((case, columns, entry, None))
    return out


MAX_WORKERS = 1024  # Local worker processes.


def check_workers(workers: typing.Optional[int]) -> None:
    if workers is not None and not 1 <= workers <= MAX_WORKERS:
        raise SweepError("workers", f"must be at least 1 and at most {MAX_WORKERS}, got {workers}")


def check_database(spec: SweepSpec, db: Path, base_text: str) -> None:
    """An existing database, checked before anything is created or written (nothing is
    written to a database that is refused): a docksim sweep database of this spec
    (sweep_store.inspect_database, foreign_problem), and writable, since a resume writes
    to it (a read-only mount, an immutable file, no permission).  Raises SweepError."""
    from docksim_drake.sweep.store import foreign_problem, inspect_database

    try:
        held = inspect_database(db)
    except StoreError as e:
        raise SweepError("database", str(e)) from None
    except OSError as e:
        raise SweepError("database", f"{db}: cannot read: {e.strerror or e}") from None
    if held is None and not db.exists():
        return
    if held is not None:
        problem = foreign_problem(held["first"], held["swept"], spec_hash(spec, base_text), spec.paths, db)
        if problem:
            raise SweepError("database", problem)
    try:
        os.close(os.open(db, os.O_WRONLY | os.O_APPEND))  # Opened for writing, nothing written.
    except OSError as e:
        raise SweepError("database", f"cannot resume {db}: {e.strerror or e}") from None


def run_sweep(
    spec: SweepSpec,
    db: typing.Union[str, Path],
    *,
    base_text: typing.Optional[str] = None,
    workers: typing.Optional[int] = None,
    scheduler: typing.Optional[str] = None,
    progress: bool = True,
    log: typing.Callable[[str], None] = lambda line: None,
    executor=None,
    keep_workers: bool = False,
) -> SweepResult:
    """Runs the cases of `spec` missing from the database `db` (created if new), with
    `workers` local processes (default: the core count; 1: in this process) or on the
    dask scheduler at `scheduler`; refinement rounds follow the grid.  Ctrl-C ends the
    sweep with status `interrupted`, every finished row kept.  `executor`: one already
    connected (DaskExecutor), used instead of making one.  `keep_workers`: the local
    worker processes are kept for this process's later sweeps (LocalExecutor(keep=True),
    warm).  Everything is checked before
    anything is created (check_workers, check_database, the scheduler's connection).
    Raises SweepSpecError, SweepError."""
    if base_text is None:
        spec, _, base_text = prepare(spec)
    check_workers(workers)
    db = Path(db)
    check_database(spec, db, base_text)
    given = executor
    if given is None and scheduler:  # Connected before anything is created.
        given = DaskExecutor(scheduler)
    db.parent.mkdir(parents=True, exist_ok=True)
    try:
        store = SweepStore(db)
        run_id = store.begin(
            spec_hash=spec_hash(spec, base_text), spec_name=spec.name, spec_file=str(spec.file or ""), spec_text=spec.text,
            spec_json=spec_record(spec), model=spec.model, base_name=spec.base_name, base_scenario=base_text,
            code_version=code_version(), executor="", swept=spec.paths,
        )
    except StoreError as e:
        if given is not None:
            given.close()
        raise SweepError("database", str(e)) from None
    entry = get_model(spec.model)
    executor = given
    announced: list = []
    bar = SweepProgress(spec.name, enabled=progress)
    start = time.perf_counter()
    run_now = failures = lost = 0
    status, message = "finished", ""

    def execute(cases: list[Case]) -> None:
        nonlocal executor, run_now, failures, lost
        done = store.done_ids()
        todo = [item for item in _rows_for(spec, cases) if item[0].case_id not in done]
        if not todo:
            return
        columns_of = {}
        tasks = []
        for case, columns, model, to_reference in todo:
            columns_of[case.case_id] = columns
            tasks.append(Task(case.case_id, model, entry, spec.base_name, base_text, case.params, to_reference))
        if executor is None:
            if scheduler:
                executor = DaskExecutor(scheduler)
            elif (workers or default_workers()) == 1:
                executor = SerialExecutor()
            else:  # No more workers than cases, unless refinement rounds will bring more.
                n = workers or default_workers()
                executor = LocalExecutor(n if spec.refine else min(n, len(todo)), warm=warm_tasks(tasks), keep=keep_workers)
        if not announced:
            announced.append(True)
            log(f"docksim sweep: {spec.name}: running on {executor.description}")
        bar.add(len(todo))
        for task, row, error in executor.map(tasks):
            if row is None:
                lost += 1
                log(f"docksim sweep: case {task.case_id} lost ({type(error).__name__}: {error}); a rerun runs it")
                continue
            row.update(columns_of[task.case_id], sweep_run=run_id)
            store.insert(row)
            run_now += 1
            failed = row.get("status") in ("error", "invalid")
            failures += int(failed)
            bar.finished(failed)

    try:
        execute(initial_cases(spec))
        if spec.refine:
            shape = grid_shape(spec)
            docked = _docked_lookup(store)

            def point_docked(point):
                return docked(grid_case(spec, point[0], point[1], 0).case_id)

            for r, level, split, points in refinement(shape, spec.refine, point_docked):
                cases = [grid_case(spec, p[0], p[1], r) for p in points]
                log(f"docksim sweep: refinement round {r}: {len(split)} cells whose corners disagree, {len(cases)} points")
                execute(cases)
                docked = _docked_lookup(store)
    except KeyboardInterrupt:
        status = "interrupted"
    except WorkerLost as e:
        status, message = "failed", str(e)
    except BaseException:
        status = "failed"
        raise
    finally:
        bar.close()
        if executor is not None:
            executor.close(cancel=status != "finished")
        wall = time.perf_counter() - start
        store.end(run_id, status, run_now, failures)
        with store.db:
            store.db.execute("UPDATE sweeps SET executor = ? WHERE id = ?", (executor.description if executor else "nothing to run", run_id))
        total = len(store.done_ids())
        store.close()
    return SweepResult(db, status, total, run_now, failures, lost, wall, executor.description if executor else "nothing to run", message)


def _docked_lookup(store: SweepStore):
    flags = {r["case_id"]: (None if r["docked"] is None else bool(r["docked"])) for r in store.rows("case")}
    return lambda cid: flags.get(cid)
