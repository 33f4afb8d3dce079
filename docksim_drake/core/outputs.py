"""Atomic writers for run folders (README, "Outputs"): a file appears whole or not at
all, and no temporary file stays behind, whatever ends the write."""

import contextlib
import io
import json
import os
import tempfile
from pathlib import Path

import numpy as np

_UMASK = os.umask(0)
os.umask(_UMASK)

# Column suffixes of the vector arrays in timeseries.csv.
_SUFFIXES = {3: ("x", "y", "z"), 4: ("w", "x", "y", "z")}
# Arrays of timeseries.npz that are not one row per sample (npz only, never CSV columns).
NOT_PER_SAMPLE = frozenset({"zone_names", "body_properties"})


@contextlib.contextmanager
def atomic_file(path: Path):
    """A binary file object that becomes `path` when the block ends normally, through a
    temporary file in the same folder; removed if anything ends the block early."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.chmod(tmp, 0o666 & ~_UMASK)
        with os.fdopen(fd, "wb") as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_atomic(path: Path, data: bytes) -> None:
    """Write `data` to `path` through a temporary file in the same folder."""
    with atomic_file(path) as f:
        f.write(data)


def write_json(path: Path, obj) -> None:
    write_atomic(path, (json.dumps(obj, indent=2, allow_nan=False) + "\n").encode())


def write_text(path: Path, text: str) -> None:
    write_atomic(path, text.encode())


def write_npz(path: Path, arrays: dict) -> None:
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    write_atomic(path, buf.getvalue())


def csv_columns(arrays: dict) -> tuple[list[str], np.ndarray]:
    """Header names and the (N, M) table of every per-sample array in `arrays`."""
    n = len(arrays["t"])
    names, cols = [], []
    for key, value in arrays.items():
        value = np.asarray(value)
        if key in NOT_PER_SAMPLE or value.ndim == 0 or value.shape[0] != n or value.dtype.kind not in "fiub":
            continue  # Not per-sample (e.g. zone_names).
        if value.ndim == 1:
            names.append(key)
            cols.append(value[:, None].astype(float))
        else:
            width = value.shape[1]
            if key.endswith("wrench_S") and width == 6:  # Force then torque, as timeseries.npz stores them.
                suffixes = ("fx", "fy", "fz", "tx", "ty", "tz")
            else:
                suffixes = _SUFFIXES.get(width, tuple(str(i) for i in range(width)))
            names.extend(f"{key}_{s}" for s in suffixes)
            cols.append(value.astype(float))
    return names, np.concatenate(cols, axis=1) if cols else np.zeros((n, 0))


CSV_CHUNK_ROWS = 20_000


def write_csv(path: Path, arrays: dict) -> None:
    """The per-sample arrays as CSV, streamed to the file in chunks of rows (the whole
    text never sits in memory)."""
    names, table = csv_columns(arrays)
    int_cols = {i for i, name in enumerate(names) if name == "zone"}
    fmt = ["%d" if i in int_cols else "%.10g" for i in range(len(names))]
    with atomic_file(path) as f:
        f.write((",".join(names) + "\n").encode())
        for start in range(0, len(table), CSV_CHUNK_ROWS):
            buf = io.StringIO()
            np.savetxt(buf, table[start : start + CSV_CHUNK_ROWS], delimiter=",", fmt=fmt)
            f.write(buf.getvalue().encode())
