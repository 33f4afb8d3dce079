"""A sweep's SQLite file (docs/sweeps.md, "The database"): standard-library sqlite3 in
WAL mode, written by the sweep's main process only, one committed row per finished case.

- `cases`: one row per case: `case_id` (a hash of its swept values, stable under a
  rerun), `kind` (`case`, or `reference` for a reference model's run), `model`,
  `round` (refinement round), `sample` (Monte Carlo draw), `lattice` (grid point),
  `reference_id`, `params` (JSON), one column per swept path (named by the path,
  e.g. "initial.lateral_offset[0]"), the result columns of sweep_models.RESULT_COLUMNS,
  `wall_time_s` (the whole case in its worker: load, reset, run, summary), `built`
  (1 if the case built a runner), `worker`, `error`, `finished_utc`, `sweep_run`.
- `sweeps`: one row per invocation: the spec (as written and as parsed), its hash, the
  model, the resolved base scenario, the code version, the executor, start and end.

A database holds one spec: running another spec against it is refused.
"""

from __future__ import annotations

import json
import sqlite3
import typing
from datetime import datetime, timezone
from pathlib import Path

from docksim_drake.run.numerical_run import STATUSES as RUN_STATUSES
from docksim_drake.sweep.distributions import DISTRIBUTIONS
from docksim_drake.sweep.models import RESULT_COLUMNS

CASE_COLUMNS = ("case_id", "kind", "model", "round", "sample", "lattice", "reference_id", "params")
RUN_COLUMNS = ("wall_time_s", "built", "worker", "error", "finished_utc", "sweep_run")
RESERVED_COLUMNS = frozenset(CASE_COLUMNS + RESULT_COLUMNS + RUN_COLUMNS)

_TYPES = {
    "round": "INTEGER",
    "sample": "INTEGER",
    "docked": "INTEGER",
    "impacts": "INTEGER",
    "steps": "INTEGER",
    "built": "INTEGER",
    "sweep_run": "INTEGER",
}
_TEXT = {"case_id", "kind", "model", "lattice", "reference_id", "params", "status", "zones_touched", "restitution",
         "message", "worker", "error", "finished_utc"}


class StoreError(ValueError):
    """A database that cannot hold this sweep; the message says why."""


def quote(name: str) -> str:
    """An SQL identifier for any column name (swept paths have dots and brackets)."""
    return '"' + name.replace('"', '""') + '"'


def utc_now() -> str:
    return datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%S.%fZ")


def _column_type(name: str) -> str:
    if name in _TYPES:
        return _TYPES[name]
    return "TEXT" if name in _TEXT else "REAL"


SQLITE_MAGIC = b"SQLite format 3\x00"


def foreign_problem(first: typing.Optional[dict], existing_swept: typing.Sequence[str], spec_hash: str,
                    swept: typing.Sequence[str], path) -> typing.Optional[str]:
    """Why a database whose first sweep is `first` and whose cases table has the swept
    columns `existing_swept` cannot hold this spec's sweep, or None: the one check of
    SweepStore.begin and of inspect_database's callers (sweep.check_database)."""
    if first is not None and first["spec_hash"] != spec_hash:
        return (f"{path} holds the sweep of another spec ({first['spec_name']}, model {first['model']}, "
                f"started {first['started_utc']}): the cases, the base scenario or the model differ; use another database")
    if existing_swept and list(existing_swept) != list(swept):
        return f"{path}: its swept columns {list(existing_swept)} differ from the spec's {list(swept)}"
    return None


def open_untouched(path: Path, what: str):
    """An existing SQLite file opened without writing to it or creating anything beside
    it (SQLite's immutable read-only mode; one left with its -wal file by a killed run
    is opened read-only, it is in WAL mode already), or None for a missing or empty file.
    Raises StoreError naming `what` (e.g. "sweep database") for a file that is not SQLite."""
    if not path.exists() or path.stat().st_size == 0:
        return None
    try:
        with open(path, "rb") as f:
            head = f.read(100)
    except OSError as e:
        raise StoreError(f"{path}: cannot read: {e.strerror or e}") from None
    if head[:16] != SQLITE_MAGIC:
        raise StoreError(f"{path}: not an SQLite file, so not a {what}")
    uri = path.resolve().as_uri() + ("?mode=ro" if Path(str(path) + "-wal").exists() else "?mode=ro&immutable=1")
    try:
        return sqlite3.connect(uri, uri=True, timeout=30.0)
    except sqlite3.DatabaseError as e:
        raise StoreError(f"{path}: not a {what} ({e})") from None


def inspect_database(path: typing.Union[str, Path]) -> typing.Optional[dict]:
    """What an existing database file holds, read untouched (`open_untouched`):
    {"first": the first sweep's spec_hash, spec_name, model and started_utc (or None),
    "swept": the cases table's swept columns}.  None for a missing or empty file.
    Raises StoreError for a file that is not a docksim sweep database."""
    path = Path(path)
    db = open_untouched(path, "sweep database")
    if db is None:
        return None
    try:
        try:
            tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type='table'")}
            if not tables:
                return None
            if not {"cases", "sweeps"} <= tables:
                raise StoreError(f"{path}: an SQLite file, but not a docksim sweep database")
            sweep_columns = {r[1] for r in db.execute("PRAGMA table_info(sweeps)")}
            needed = {"spec_hash", "spec_name", "model", "started_utc"}
            if not needed <= sweep_columns:
                raise StoreError(f"{path}: its sweeps table lacks {sorted(needed - sweep_columns)}: not a docksim sweep database")
            row = db.execute("SELECT spec_hash, spec_name, model, started_utc FROM sweeps ORDER BY id LIMIT 1").fetchone()
            columns = [r[1] for r in db.execute("PRAGMA table_info(cases)")]
        finally:
            db.close()
    except sqlite3.DatabaseError as e:
        raise StoreError(f"{path}: not a sweep database ({e})") from None
    first = None if row is None else dict(zip(("spec_hash", "spec_name", "model", "started_utc"), row))
    return {"first": first, "swept": [c for c in columns if c not in RESERVED_COLUMNS]}


class SweepStore:
    """The sweep database, opened by the main process."""

    def __init__(self, path: typing.Union[str, Path]):
        self.path = Path(path)
        try:
            self.db = sqlite3.connect(str(self.path), timeout=30.0)
            self.db.execute("PRAGMA journal_mode=WAL")
            self.db.execute("PRAGMA synchronous=NORMAL")
            tables = {r[0] for r in self.db.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        except sqlite3.DatabaseError as e:
            raise StoreError(f"{self.path}: not a sweep database ({e})") from None
        if tables and not {"cases", "sweeps"} <= tables:
            raise StoreError(f"{self.path}: an SQLite file, but not a docksim sweep database")
        self.swept: list[str] = []
        if "cases" in tables:
            columns = [r[1] for r in self.db.execute("PRAGMA table_info(cases)")]
            self.swept = [c for c in columns if c not in RESERVED_COLUMNS]

    def close(self) -> None:
        self.db.close()

    # -- Writing.

    def create(self, swept: typing.Sequence[str]) -> None:
        """Creates the tables (if new) with one column per swept path."""
        columns = [*CASE_COLUMNS, *swept, *RESULT_COLUMNS, *RUN_COLUMNS]
        decl = ", ".join(
            f"{quote(c)} TEXT PRIMARY KEY" if c == "case_id" else (quote(c) if c in swept else f"{quote(c)} {_column_type(c)}")
            for c in columns
        )
        with self.db:
            self.db.execute(f"CREATE TABLE IF NOT EXISTS cases ({decl})")
            self.db.execute(
                "CREATE TABLE IF NOT EXISTS sweeps (id INTEGER PRIMARY KEY AUTOINCREMENT, spec_hash TEXT, spec_name TEXT, "
                "spec_file TEXT, spec_text TEXT, spec_json TEXT, model TEXT, base_name TEXT, base_scenario TEXT, "
                "code_version TEXT, executor TEXT, started_utc TEXT, ended_utc TEXT, status TEXT, cases_run INTEGER, "
                "failures INTEGER)"
            )
        self.swept = list(swept)

    def begin(self, *, spec_hash: str, spec_name: str, spec_file: str, spec_text: str, spec_json: dict, model: str,
              base_name: str, base_scenario: str, code_version: str, executor: str, swept: typing.Sequence[str]) -> int:
        """Records a new invocation; refuses a database of another spec."""
        problem = foreign_problem(self.first_sweep(), self.swept, spec_hash, swept, self.path)
        if problem:
            raise StoreError(problem)
        self.create(swept)
        with self.db:
            cur = self.db.execute(
                "INSERT INTO sweeps (spec_hash, spec_name, spec_file, spec_text, spec_json, model, base_name, base_scenario, "
                "code_version, executor, started_utc, status, cases_run, failures) VALUES (?,?,?,?,?,?,?,?,?,?,?,?,0,0)",
                (spec_hash, spec_name, spec_file, spec_text, json.dumps(spec_json), model, base_name, base_scenario,
                 code_version, executor, utc_now(), "running"),
            )
        return int(cur.lastrowid)

    def insert(self, row: dict) -> None:
        """Commits one finished case (a rerun's duplicate of a stored id is ignored)."""
        names = [c for c in row if c in RESERVED_COLUMNS or c in self.swept]
        sql = f"INSERT OR IGNORE INTO cases ({', '.join(map(quote, names))}) VALUES ({', '.join('?' * len(names))})"
        with self.db:
            self.db.execute(sql, [row[c] for c in names])

    def end(self, run_id: int, status: str, cases_run: int, failures: int) -> None:
        with self.db:
            self.db.execute(
                "UPDATE sweeps SET ended_utc = ?, status = ?, cases_run = ?, failures = ? WHERE id = ?",
                (utc_now(), status, cases_run, failures, run_id),
            )

    # -- Reading.

    def done_ids(self) -> set[str]:
        if not self.swept and not self._has("cases"):
            return set()
        return {r[0] for r in self.db.execute("SELECT case_id FROM cases")}

    def _has(self, table: str) -> bool:
        return self.db.execute("SELECT 1 FROM sqlite_master WHERE type='table' AND name=?", (table,)).fetchone() is not None

    def rows(self, kind: typing.Optional[str] = None) -> list[dict]:
        if not self._has("cases"):
            return []
        cur = self.db.execute("SELECT * FROM cases" + (" WHERE kind = ?" if kind else "") + " ORDER BY rowid", (kind,) if kind else ())
        names = [d[0] for d in cur.description]
        return [dict(zip(names, r)) for r in cur.fetchall()]

    def sweeps(self) -> list[dict]:
        if not self._has("sweeps"):
            return []
        cur = self.db.execute("SELECT * FROM sweeps ORDER BY id")
        names = [d[0] for d in cur.description]
        out = [dict(zip(names, r)) for r in cur.fetchall()]
        for s in out:
            s["spec_json"] = json.loads(s["spec_json"])
        return out

    def first_sweep(self) -> typing.Optional[dict]:
        s = self.sweeps()
        return s[0] if s else None


# ---------------------------------------------------------------------------
# Reading a database for the report (docksim report DB): read-only, and checked
# before any figure, so that a tampered file is one line naming the table, row and
# column, never a crash (README "When things go wrong").

# A run's statuses (`captured` with latches, `interlock` a HIL run's), and a case's failures.
CASE_STATUSES = (*RUN_STATUSES, "invalid", "error")
FAILED_STATUSES = ("error", "invalid")
SWEEP_COLUMNS = ("spec_hash", "spec_name", "spec_json", "model", "base_name", "base_scenario", "code_version", "executor",
                 "started_utc", "ended_utc", "status", "cases_run", "failures")
_JSON_COLUMNS = ("params", "lattice", "zones_touched", "restitution")
_WHOLE = ("docked", "impacts", "steps", "round", "sample", "built", "sweep_run")


def _number_or_none(v) -> bool:
    return v is None or (isinstance(v, (int, float)) and not isinstance(v, bool) and v == v and abs(v) != float("inf"))


def check_spec_record(record, where: str) -> None:
    """Raises StoreError unless `record` has the shape of sweep.spec_record's output."""
    def bad(key, expected):
        raise StoreError(f"{where}.{key}: must be {expected}, got {record.get(key)!r:.60}" if isinstance(record, dict) else f"{where}: must be a JSON object")

    if not isinstance(record, dict):
        bad("", "")
    for key in ("name", "model", "base_name"):
        if not isinstance(record.get(key), str):
            bad(key, "text")
    for key, minimum in (("refine", 0), ("samples", 1)):
        v = record.get(key)
        if not isinstance(v, int) or isinstance(v, bool) or v < minimum:
            bad(key, f"a whole number ≥ {minimum}")
    if record.get("seed") is not None and (not isinstance(record["seed"], int) or isinstance(record["seed"], bool)):
        bad("seed", "a whole number or null")
    pairs = lambda v, ok: isinstance(v, list) and all(isinstance(x, list) and len(x) == 2 and isinstance(x[0], str) and ok(x[1]) for x in v)  # noqa: E731
    if not pairs(record.get("set"), lambda v: True):
        bad("set", "a list of [path, value]")
    if not pairs(record.get("grid"), lambda v: isinstance(v, list) and v and all(isinstance(x, (int, float, str, bool)) for x in v)):
        bad("grid", "a list of [path, [values]]")
    dists = record.get("distributions")
    if not (isinstance(dists, list) and all(isinstance(d, list) and len(d) == 3 and isinstance(d[0], str) and d[1] in DISTRIBUTIONS
                                            and isinstance(d[2], dict) and all(_number_or_none(x) for x in d[2].values()) for d in dists)):
        bad("distributions", f"a list of [path, {' | '.join(DISTRIBUTIONS)}, {{numbers}}]")
    for path, kind, values in dists:
        try:
            DISTRIBUTIONS[kind](**values)
        except TypeError as e:
            raise StoreError(f"{where}.distributions: {path}: {e}") from None
    axes = record.get("envelope_axes", [])
    if not (isinstance(axes, list) and all(isinstance(a, list) and len(a) == 2 and isinstance(a[0], str) and (a[1] is None or isinstance(a[1], str)) for a in axes)):
        bad("envelope_axes", "a list of [path, path or null]")
    if not record["grid"] and not dists:
        raise StoreError(f"{where}: sweeps nothing (no grid, no distributions)")


def _check_case_row(r: dict, n: int, swept: typing.Sequence[str], label: str) -> None:
    where = f"{label}: cases row {n} ({r.get('case_id')!r:.20})"
    status = r["status"]
    if status not in CASE_STATUSES:
        raise StoreError(f"{where}: status must be one of {', '.join(CASE_STATUSES)}, got {status!r:.40}")
    for key in _JSON_COLUMNS:
        v = r[key]
        if v is None and key != "params":
            continue
        if not isinstance(v, str):
            raise StoreError(f"{where}: {key} must be JSON text, got {v!r:.40}")
        try:
            r[key + "\0"] = json.loads(v)
        except (ValueError, RecursionError):
            raise StoreError(f"{where}: {key} is not valid JSON: {v!r:.40}") from None
    if not isinstance(r["params\0"], dict):
        raise StoreError(f"{where}: params must be a JSON object of the swept values, got {r['params']!r:.40}")
    lattice = r.get("lattice\0")
    if lattice is not None and not (isinstance(lattice, list) and len(lattice) == 2 and isinstance(lattice[1], list)
                                    and all(isinstance(i, int) for i in lattice[1])):
        raise StoreError(f"{where}: lattice must be [level, [index per axis]], got {r['lattice']!r:.40}")
    restitution = r.get("restitution\0")
    if restitution is not None and not (isinstance(restitution, list) and all(_number_or_none(x) for x in restitution)):
        raise StoreError(f"{where}: restitution must be a JSON list of numbers, got {r['restitution']!r:.40}")
    if not _number_or_none(r["wall_time_s"]):
        raise StoreError(f"{where}: wall_time_s must be a finite number, got {r['wall_time_s']!r:.40}")
    for key in _WHOLE:
        if r.get(key) is not None and (not isinstance(r[key], int) or isinstance(r[key], bool)):
            raise StoreError(f"{where}: {key} must be a whole number, got {r[key]!r:.40}")
    if status in FAILED_STATUSES:
        return
    if r["docked"] not in (0, 1):
        raise StoreError(f"{where}: docked must be 0 or 1 for a {status} case, got {r['docked']!r:.40}")
    for key in RESULT_COLUMNS:
        if key in ("status", "docked", "zones_touched", "restitution", "message") or key in _WHOLE:
            continue
        v = r[key]
        required = key.startswith("peak_") or key in ("max_penetration_m", "sim_time_s")
        if (v is None and required) or not _number_or_none(v):
            raise StoreError(f"{where}: {key} must be a finite number for a {status} case, got {v!r:.40}")
    for key in swept:
        v = r.get(key)
        if not (isinstance(v, (int, float, str)) or v is None) or (isinstance(v, float) and not _number_or_none(v)):
            raise StoreError(f"{where}: the swept {key} must be a finite number or a name, got {v!r:.40}")


def read_sweep_database(path: typing.Union[str, Path]) -> tuple[list[dict], list[dict], list[dict]]:
    """(sweeps, case rows, reference rows) of a sweep database, read without writing to
    it (inspect_database's read-only mode) and checked row by row: the tables and their
    columns, each sweep's spec_json (check_spec_record; returned parsed), each case's
    status, JSON columns (returned as the JSON text they are) and numbers.  Raises
    StoreError naming the file, the table, the row and the column."""
    path = Path(path)
    label = str(path)
    held = inspect_database(path)
    if held is None:
        raise StoreError(f"{label}: an empty SQLite file, not a sweep database")
    uri = path.resolve().as_uri() + ("?mode=ro" if Path(str(path) + "-wal").exists() else "?mode=ro&immutable=1")
    try:
        db = sqlite3.connect(uri, uri=True, timeout=30.0)
        try:
            columns = {t: [r[1] for r in db.execute(f"PRAGMA table_info({t})")] for t in ("cases", "sweeps")}
            for table, needed in (("cases", CASE_COLUMNS + RESULT_COLUMNS + RUN_COLUMNS), ("sweeps", SWEEP_COLUMNS)):
                missing = [c for c in needed if c not in columns[table]]
                if missing:
                    raise StoreError(f"{label}: the {table} table has no column {missing[0]!r} (not written by docksim sweep?)")
            cur = db.execute("SELECT * FROM sweeps ORDER BY id")
            names = [d[0] for d in cur.description]
            sweeps = [dict(zip(names, r)) for r in cur.fetchall()]
            cur = db.execute("SELECT * FROM cases ORDER BY rowid")
            names = [d[0] for d in cur.description]
            cases = [dict(zip(names, r)) for r in cur.fetchall()]
        finally:
            db.close()
    except sqlite3.DatabaseError as e:
        raise StoreError(f"{label}: not a sweep database ({e})") from None
    if not sweeps:
        raise StoreError(f"{label}: no sweep recorded in it")
    for n, s in enumerate(sweeps):
        where = f"{label}: sweeps row {n + 1}"
        if not isinstance(s["spec_json"], str):
            raise StoreError(f"{where}: spec_json must be JSON text, got {s['spec_json']!r:.40}")
        try:
            s["spec_json"] = json.loads(s["spec_json"])
        except (ValueError, RecursionError):
            raise StoreError(f"{where}: spec_json is not valid JSON: {s['spec_json']!r:.40}") from None
        check_spec_record(s["spec_json"], f"{where}: spec_json")
        for key in ("spec_name", "model", "started_utc"):
            if not isinstance(s[key], str):
                raise StoreError(f"{where}: {key} must be text, got {s[key]!r:.40}")
    swept = [c for c in columns["cases"] if c not in RESERVED_COLUMNS]
    for n, r in enumerate(cases):
        if r["kind"] not in ("case", "reference"):
            raise StoreError(f"{label}: cases row {n + 1}: kind must be case or reference, got {r['kind']!r:.40}")
        _check_case_row(r, n + 1, swept, label)
    for r in cases:
        for key in _JSON_COLUMNS:
            r.pop(key + "\0", None)
    return sweeps, [r for r in cases if r["kind"] == "case"], [r for r in cases if r["kind"] == "reference"]
