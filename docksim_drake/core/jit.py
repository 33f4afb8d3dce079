"""Compiled hot paths (README, "Performance"): numba's `njit` with docksim's options.

The functions on the simulation's hot paths (the drogue detector, the contact law, the
HIL rig's kinematics) are plain Python on floats and small float64 arrays, decorated
with `njit` from here.  The compiled function *is* the pure function: there is no second
implementation, the unit tests call it as they called the Python one, and with the
environment variable ``NUMBA_DISABLE_JIT=1`` it runs as ordinary Python (for a
debugger, or to check that both give the same numbers).

Compiled code is cached on disk, so that only the first run after an install or a
change compiles (a few seconds).  Numba's own cache checks only the modification time
of the file that defines a function, not the module constants it reads from other files
(vector layouts, zone codes) nor the compiled functions it calls there; a stale cache
would silently use old indices.  So docksim's cache lives in a directory named after a
hash of every source file of the package: any change to any of them compiles afresh.
The directory is ``$DOCKSIM_CACHE_DIR`` (default ``$XDG_CACHE_HOME/docksim-drake``,
else ``~/.cache/docksim-drake``) ``/numba-<hash>``; when it cannot be written, numba
falls back to its own locations.  Other numba users in the process keep their settings.
Directories of other sources unused for `STALE_DAYS` are removed.

A first run (README, "Performance"): `cold_kernels` names the functions whose cache
index is missing (they compile at their first call), `compile_estimate_s` how long that
took last time, and `CompileClock` measures the time numba spends compiling (its
``numba:compile`` events) while it runs, so that the runners keep it out of a run's wall
time and real-time factor and report it apart.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import time
from pathlib import Path

import numba
from numba.core import event as numba_event

PACKAGE_DIR = Path(__file__).resolve().parents[1]  # The package, docksim_drake/.


def source_hash() -> str:
    """A short hash of every .py file of the package (their paths and contents)."""
    digest = hashlib.sha256()
    for path in sorted(PACKAGE_DIR.rglob("*.py")):
        digest.update(path.relative_to(PACKAGE_DIR).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def cache_dir() -> Path:
    """Where docksim's compiled functions are cached (module docstring)."""
    base = os.environ.get("DOCKSIM_CACHE_DIR")
    if not base:
        xdg = os.environ.get("XDG_CACHE_HOME")
        base = str(Path(xdg) / "docksim-drake") if xdg else str(Path.home() / ".cache" / "docksim-drake")
    return Path(base) / f"numba-{source_hash()}"


STALE_DAYS = 7.0


def prune_stale(directory: Path, days: float = STALE_DAYS) -> None:
    """Removes the other ``numba-*`` directories beside `directory` untouched for `days`."""
    try:
        siblings = list(directory.parent.glob("numba-*"))
    except OSError:
        return
    limit = time.time() - days * 86400.0
    for path in siblings:
        try:
            if path != directory and path.is_dir() and path.stat().st_mtime < limit:
                shutil.rmtree(path, ignore_errors=True)
        except OSError:
            pass


_CACHE_DIR = str(cache_dir())
prune_stale(Path(_CACHE_DIR))


def njit(function=None, **options):
    """``numba.njit(cache=True, **options)`` with the cache in `cache_dir()`; usable as
    ``@njit`` or ``@njit(error_model="numpy")``."""

    def decorate(f):
        # Numba picks a function's cache location when it is decorated, from
        # numba.config.CACHE_DIR; set it for docksim's functions only.
        saved = numba.config.CACHE_DIR
        numba.config.CACHE_DIR = _CACHE_DIR
        try:
            dispatcher = numba.njit(cache=True, **options)(f)
        finally:
            numba.config.CACHE_DIR = saved
        KERNELS.append(dispatcher)
        return dispatcher

    return decorate if function is None else decorate(function)


KERNELS: list = []  # Every function `njit` compiled (a plain function under NUMBA_DISABLE_JIT=1).


def cold_kernels() -> list[str]:
    """The names of docksim's compiled functions (of the modules imported so far) that
    have no index in the on-disk cache: they compile at their first call.  Empty when
    everything loads from the cache, or under NUMBA_DISABLE_JIT=1."""
    cold = []
    for kernel in KERNELS:
        cache_file = getattr(getattr(kernel, "_cache", None), "_cache_file", None)
        index = getattr(cache_file, "_index_path", None)
        if index is not None and not os.path.exists(index):
            cold.append(getattr(kernel, "__qualname__", repr(kernel)))
    return cold


COMPILE_RECORD = "compile_seconds.json"  # Beside the numba-<hash> directories: the last compile's time.
DEFAULT_COMPILE_S_PER_KERNEL = 0.25  # [s] The estimate before any compile was recorded (measured: 0.17–0.34 s a function).


def compile_estimate_s(kernels: int) -> float:
    """How long compiling `kernels` functions should take [s]: the last recorded
    compile's time per function (`record_compile`), else DEFAULT_COMPILE_S_PER_KERNEL."""
    per_kernel = DEFAULT_COMPILE_S_PER_KERNEL
    try:
        record = json.loads((Path(_CACHE_DIR).parent / COMPILE_RECORD).read_text())
        if record["kernels"] > 0 and record["seconds"] > 0.0:
            per_kernel = float(record["seconds"]) / int(record["kernels"])
    except (OSError, ValueError, KeyError, TypeError):
        pass
    return kernels * per_kernel


def record_compile(seconds: float, kernels: int) -> None:
    """Keeps a compile's time and number of functions for `compile_estimate_s`."""
    if kernels <= 0 or not seconds > 0.0:
        return
    try:
        (Path(_CACHE_DIR).parent / COMPILE_RECORD).write_text(json.dumps({"seconds": seconds, "kernels": kernels}))
    except OSError:
        pass


class CompileClock(numba_event.Listener):
    """The wall time numba spends compiling while the clock runs (a context manager;
    nested compiles counted once), in `seconds`.  Loading a function from the cache is
    not compiling.  `on_start`, if given, is called when the first compile begins."""

    def __init__(self, on_start=None):
        self.seconds = 0.0
        self.compiles = 0
        self._on_start = on_start
        self._depth = 0
        self._since = 0.0

    def on_start(self, event) -> None:
        if self._depth == 0:
            if self.compiles == 0 and self._on_start is not None:
                self._on_start()
            self._since = time.perf_counter()
        self._depth += 1

    def on_end(self, event) -> None:
        self._depth -= 1
        if self._depth == 0:
            self.seconds += time.perf_counter() - self._since
            self.compiles += 1

    def __enter__(self) -> "CompileClock":
        numba_event.register("numba:compile", self)
        return self

    def __exit__(self, *exc) -> None:
        numba_event.unregister("numba:compile", self)
