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
"""

from __future__ import annotations

import hashlib
import os
import shutil
import time
from pathlib import Path

import numba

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
            return numba.njit(cache=True, **options)(f)
        finally:
            numba.config.CACHE_DIR = saved

    return decorate if function is None else decorate(function)
