"""Output locations, checked before any work (README, "When things go wrong").

Every command that writes (`docksim numerical`, `verify`, `report`, `bench --out`, and
the HIL and sweep commands) goes through here:

- `check_folder(path)` / `check_file(path)`: can this location be written at all?  An
  empty path, a path under a file, a dangling symlink, a folder where a file must go
  (or the reverse), a read-only folder, a file system that refuses new files (`/proc`),
  too little free space or a file-size limit (`ulimit -f`) below what the command will
  write: each is an `OutputError` naming the role of the location, before anything is computed.
  Nothing is created or touched.
- `RunFolder(path, products=..., force=...)`, a context manager, claims a run folder:
  it creates it, takes a lock (`.docksim.lock`, an flock the kernel releases if the
  process dies) so that a second concurrent command into the same folder is refused,
  refuses a folder that already holds a run unless `force` (which then removes the
  earlier run's files first, so that no stale `report.html` or `plots/` survives),
  refuses a non-empty folder that is not a run folder even with `force`, and removes
  temporary files a killed run left.  On leaving, the lock goes, and a folder it
  created that is still empty goes too.
- `default_run_folder(name)`: `runs/<name>-<UTC stamp>` with the name sanitised (no
  `..`, no `/`, no absolute path, no control characters).

The library never knows the command line: `role` (core.errors.ROLES) is what the
messages name the location by; the CLI names its flag instead.
"""

from __future__ import annotations

import errno
import fcntl
import os
import re
import resource
import shutil
from datetime import datetime, timezone
from pathlib import Path
from typing import Iterable, Optional, Union

from docksim_drake.core.errors import UserError

LOCK_NAME = ".docksim.lock"
# Everything a docksim command writes into a run folder.  A folder holding any of these
# (and nothing else) holds a run; commands add their own through `products`.
RUN_PRODUCTS = frozenset(
    {
        "summary.json",
        "timeseries.npz",
        "timeseries.csv",
        "scenario.yaml",
        "recording.html",
        "preview.png",
        "report.html",
        "requirements.json",
        "plots",
        "verification.json",
        "verification.html",
        "comparison.json",
    }
)
_TMP = re.compile(r"^\..+\.tmp$")  # outputs.write_atomic's temporary files.
_SAFE_NAME = re.compile(r"[^A-Za-z0-9._+-]+")
MAX_NAME = 80


class OutputError(UserError):
    """An output location that cannot be used; the message starts with its role
    (`role`: "output folder", "output file", "run folder", "database")."""

    def __init__(self, role: str, message: str, *, mentions=()):
        super().__init__(message, subject=role, mentions=mentions)


def sanitise_name(name: str) -> str:
    """`name` as one safe path component: runs of characters other than letters,
    digits and `._+-` become `_`, leading dots and dashes go, at most 80 characters;
    "run" if nothing is left."""
    safe = _SAFE_NAME.sub("_", str(name)).lstrip(".-_")[:MAX_NAME].rstrip("._")
    return safe or "run"


def default_run_folder(name: str, root: Union[str, Path] = "runs", now: Optional[datetime] = None) -> Path:
    """`root/<sanitised name>-<UTC timestamp>`."""
    stamp = (now or datetime.now(timezone.utc)).strftime("%Y%m%dT%H%M%SZ")
    return Path(root) / f"{sanitise_name(name)}-{stamp}"


def _reason(e: OSError) -> str:
    return e.strerror or str(e)


NAME_MAX = 255  # Longest name of one path component, in bytes (Linux file systems).
PATH_MAX = 4096  # Longest path, in bytes.


def path_length_problem(text: str) -> Optional[str]:
    """Why the path `text` is longer than the file system takes (a component over
    NAME_MAX bytes, the whole over PATH_MAX), or None: asked of every path the command
    line names (cli.path_argument) and every output location, so that ENAMETOOLONG is
    never an exception halfway through a command."""
    encoded = os.fsencode(text)
    if len(encoded) >= PATH_MAX:
        return f"is {len(encoded)} bytes long; a path may be at most {PATH_MAX - 1}"
    for part in encoded.split(b"/"):
        if len(part) > NAME_MAX:
            shown = os.fsdecode(part[:24])
            return f"holds a name of {len(part)} bytes ({shown}…); a file or folder name may be at most {NAME_MAX}"
    return None


def _as_path(path, role: str) -> Path:
    text = os.fspath(path) if path is not None else ""
    if not str(text).strip():
        raise OutputError(role, "is empty; give a folder or file name")
    if "\x00" in str(text):
        raise OutputError(role, "contains a NUL character")
    problem = path_length_problem(str(text))
    if problem:
        raise OutputError(role, problem)
    return Path(text)


def _nearest_existing(path: Path, role: str) -> Path:
    """The nearest existing ancestor of `path` (itself if it exists); it must be a folder."""
    p = path
    while True:
        if os.path.lexists(p):
            break
        if p.parent == p:
            break
        p = p.parent
    if os.path.islink(p) and not p.exists():
        raise OutputError(role, f"{p} is a dangling symbolic link")
    if p != path and not p.is_dir():
        raise OutputError(role, f"cannot create {path}: {p} is not a folder")
    return p


def _check_writable(folder: Path, role: str, target: Path) -> None:
    """Can a file be created in `folder`?  Asked without creating one: a pseudo file
    system (/proc, /sys, /dev), a read-only mount, no write permission."""
    resolved = str(Path(folder).resolve())
    for pseudo in ("/proc", "/sys", "/dev"):
        if resolved == pseudo or resolved.startswith(pseudo + "/"):
            raise OutputError(role, f"{target} is on the pseudo file system {pseudo}")
    try:
        read_only = bool(os.statvfs(folder).f_flag & os.ST_RDONLY)
    except OSError as e:
        raise OutputError(role, f"cannot write in {folder}: {_reason(e)}") from None
    if read_only:
        raise OutputError(role, f"cannot write in {folder}: Read-only file system")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputError(role, f"cannot write in {folder}: Permission denied")


def _check_space(folder: Path, role: str, needed_bytes: int, largest_file_bytes: int) -> None:
    if needed_bytes > 0:
        try:
            st = os.statvfs(folder)
        except OSError:
            st = None
        if st is not None:
            free = st.f_bavail * st.f_frsize
            if free < needed_bytes:
                raise OutputError(
                    role,
                    f"only {free / 1e6:.1f} MB free in {folder}; this run may write up to "
                    f"{needed_bytes / 1e6:.1f} MB (shorten `duration` or raise `log_period`)",
                )
    if largest_file_bytes > 0:
        soft, _ = resource.getrlimit(resource.RLIMIT_FSIZE)
        if soft != resource.RLIM_INFINITY and soft < largest_file_bytes:
            raise OutputError(
                role,
                f"the file-size limit (ulimit -f) is {soft / 1e6:.1f} MB; this run may write a file of "
                f"{largest_file_bytes / 1e6:.1f} MB (shorten `duration` or raise `log_period`)",
            )


def check_folder(
    path, role: str = "output folder", *, needed_bytes: int = 0, largest_file_bytes: int = 0, must_exist: bool = False
) -> Path:
    """Checks that `path` can be (or is) a folder this process writes into; returns it.
    Raises OutputError.  Creates nothing."""
    path = _as_path(path, role)
    if os.path.islink(path) and not path.exists():
        raise OutputError(role, f"{path} is a dangling symbolic link")
    if path.exists() and not path.is_dir():
        raise OutputError(role, f"{path} exists and is not a folder")
    if path.is_dir() and not os.access(path, os.R_OK | os.X_OK):
        raise OutputError(role, f"cannot read {path}: Permission denied")
    if must_exist and not path.is_dir():
        raise OutputError(role, f"{path} is not a folder")
    base = _nearest_existing(path, role)
    _check_writable(base, role, path)
    _check_space(base, role, needed_bytes, largest_file_bytes)
    return path


def check_file(path, role: str = "output folder", *, needed_bytes: int = 0) -> Path:
    """Checks that a file can be written (atomically replaced) at `path`; returns it.
    Raises OutputError.  Creates nothing."""
    path = _as_path(path, role)
    if str(path).endswith(os.sep):
        raise OutputError(role, f"{path} names a folder; give a file name")
    if os.path.islink(path) and not path.exists():
        raise OutputError(role, f"{path} is a dangling symbolic link")
    if path.is_dir():
        raise OutputError(role, f"{path} is a folder; give a file name")
    if path.exists() and not path.is_file():
        raise OutputError(role, f"{path} exists and is not a regular file")
    base = _nearest_existing(path.parent, role)
    _check_writable(base, role, path)
    _check_space(base, role, needed_bytes, needed_bytes)
    return path


def _entries(folder: Path) -> list[str]:
    return sorted(os.listdir(folder))


class RunFolder:
    """A run folder claimed for one command (see the module docstring).

        with RunFolder(out, products=("summary.json", ...), force=args.force) as folder:
            ...  # write into folder.path

    `products` are the names this command writes (added to RUN_PRODUCTS for deciding
    what a run folder is and what `force` clears).  Raises OutputError on entering.
    """

    def __init__(
        self,
        path,
        *,
        role: str = "output folder",
        products: Iterable[str] = (),
        force: bool = False,
        reuse: bool = False,
        needed_bytes: int = 0,
        largest_file_bytes: int = 0,
    ):
        self.role = role
        self.path = check_folder(
            path, role, needed_bytes=needed_bytes, largest_file_bytes=largest_file_bytes, must_exist=reuse
        )
        self.products = RUN_PRODUCTS | frozenset(products)
        self.force = force
        self.reuse = reuse  # True: write into an existing run folder (docksim report).
        self._fd: Optional[int] = None
        self._created: list[Path] = []
        if self.path.is_dir():  # Before touching anything; again once locked.
            self._check_not_in_use()
            self._check_contents()

    # -- claiming ---------------------------------------------------------------

    def _mkdirs(self) -> None:
        missing = []
        p = self.path
        while not os.path.lexists(p):
            missing.append(p)
            if p.parent == p:
                break
            p = p.parent
        for d in reversed(missing):
            try:
                os.mkdir(d)
            except FileExistsError:
                if not d.is_dir():
                    raise OutputError(self.role, f"{d} exists and is not a folder") from None
                continue
            except OSError as e:
                raise OutputError(self.role, f"cannot create {d}: {_reason(e)}") from None
            self._created.append(d)

    def _lock(self) -> None:
        lock = self.path / LOCK_NAME
        while True:
            try:
                fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
            except OSError as e:
                raise OutputError(self.role, f"cannot write in {self.path}: {_reason(e)}") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as e:
                holder = ""
                try:
                    holder = os.pread(fd, 64, 0).decode(errors="replace").split()[0]
                except (OSError, IndexError):
                    pass
                os.close(fd)
                if e.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                    who = f" (pid {holder})" if holder else ""
                    raise OutputError(self.role, f"{self.path} is in use by another docksim command{who}") from None
                raise OutputError(self.role, f"cannot lock {lock}: {_reason(e)}") from None
            # The lock file may have been removed (and re-created) by the holder that
            # just released it: hold the lock of the file that is there now.
            try:
                same = os.fstat(fd).st_ino == os.stat(lock).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self._fd = fd

    def _check_not_in_use(self) -> None:
        """Refuses a folder whose lock another process holds (without taking it)."""
        lock = self.path / LOCK_NAME
        try:
            fd = os.open(lock, os.O_RDONLY | os.O_CLOEXEC)
        except OSError:
            return  # No lock file: not in use.
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except OSError:
            holder = os.pread(fd, 64, 0).decode(errors="replace").split()
            who = f" (pid {holder[0]})" if holder else ""
            raise OutputError(self.role, f"{self.path} is in use by another docksim command{who}") from None
        finally:
            os.close(fd)

    def _check_contents(self) -> tuple[list, list]:
        """(stale temporary files, the earlier run's entries); raises OutputError for a
        folder that holds something else, or a run without `force`."""
        entries = [e for e in _entries(self.path) if e != LOCK_NAME]
        stale = [e for e in entries if _TMP.match(e)]
        rest = [e for e in entries if not _TMP.match(e)]
        if self.reuse:
            return stale, []
        foreign = [e for e in rest if e not in self.products]
        if foreign:
            shown = ", ".join(foreign[:3]) + (" …" if len(foreign) > 3 else "")
            raise OutputError(
                self.role,
                f"{self.path} is not empty and does not hold a docksim run (it holds {shown}); "
                "choose a new or empty folder",
            )
        if rest and not self.force:
            raise OutputError(
                self.role,
                f"{self.path} already holds a run ({', '.join(rest[:3])}{' …' if len(rest) > 3 else ''}); "
                "choose another folder, or `force` to replace it",
                mentions=("force",),
            )
        return stale, rest

    def _clear(self) -> None:
        stale, rest = self._check_contents()
        for e in stale + rest:
            self._remove(self.path / e)

    def _remove(self, p: Path) -> None:
        try:
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p)
            else:
                p.unlink()
        except OSError as e:
            raise OutputError(self.role, f"cannot remove {p}: {_reason(e)}") from None

    def open(self) -> "RunFolder":
        try:
            self._mkdirs()
            self._lock()
            self._clear()
        except BaseException:
            self.close()
            raise
        return self

    def close(self) -> None:
        """Releases the lock; removes the folders this claim created if they are empty."""
        if self._fd is not None:
            try:
                os.unlink(self.path / LOCK_NAME)
            except OSError:
                pass
            os.close(self._fd)
            self._fd = None
        try:
            for e in _entries(self.path):
                if _TMP.match(e):
                    os.unlink(self.path / e)
        except OSError:
            pass
        for d in reversed(self._created):
            try:
                os.rmdir(d)
            except OSError:
                break  # Not empty: it holds the run.
        self._created = []

    def __enter__(self) -> "RunFolder":
        return self.open()

    def __exit__(self, *exc) -> None:
        self.close()

    def written(self) -> list[str]:
        """The entries of the folder (the lock aside), sorted."""
        return [e for e in _entries(self.path) if e != LOCK_NAME]
