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

from docksim_drake.sweep_models import RESULT_COLUMNS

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
                f"started {first['started_utc']}): the cases, the base scenario or the model differ; use another --db")
    if existing_swept and list(existing_swept) != list(swept):
        return f"{path}: its swept columns {list(existing_swept)} differ from the spec's {list(swept)}"
    return None


def inspect_database(path: typing.Union[str, Path]) -> typing.Optional[dict]:
    """What an existing database file holds, read without writing to it or creating
    anything beside it (SQLite's immutable read-only mode; a database left with its
    -wal file by a killed sweep is opened normally, it is in WAL mode already):
    {"first": the first sweep's spec_hash, spec_name, model and started_utc (or None),
    "swept": the cases table's swept columns}.  None for a missing or empty file.
    Raises StoreError for a file that is not a docksim sweep database."""
    path = Path(path)
    if not path.exists() or path.stat().st_size == 0:
        return None
    try:
        with open(path, "rb") as f:
            head = f.read(100)
    except OSError as e:
        raise StoreError(f"{path}: cannot read: {e.strerror or e}") from None
    if head[:16] != SQLITE_MAGIC:
        raise StoreError(f"{path}: not an SQLite file, so not a sweep database")
    uri = path.resolve().as_uri() + ("?mode=ro" if Path(str(path) + "-wal").exists() else "?mode=ro&immutable=1")
    try:
        db = sqlite3.connect(uri, uri=True, timeout=30.0)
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
