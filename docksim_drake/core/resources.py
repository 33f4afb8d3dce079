"""Where the package's data lives: the scenario files (`diagrams/`) and the models
(`models/`: the drogue mesh, the rig specifications).

In the repository both folders sit at the top level, beside the package; a wheel
carries them inside the package (`docksim_drake/diagrams`, `docksim_drake/models`,
mapped by pyproject.toml's `force-include`).  `data_dir` finds whichever is there, so a
wheel install works from any working directory and an editable install reads the
repository's own files.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

_FOLDERS = ("diagrams", "models")


def data_dir(folder: str) -> Path:
    """The `diagrams` or `models` folder of this installation."""
    if folder not in _FOLDERS:
        raise ValueError(f"unknown data folder {folder!r}; one of {', '.join(_FOLDERS)}")
    packaged = Path(str(resources.files("docksim_drake"))) / folder
    if packaged.is_dir():
        return packaged
    return Path(__file__).resolve().parents[2] / folder


def data_path(folder: str, name: str) -> Path:
    """A file of the `diagrams` or `models` folder, e.g. data_path("diagrams", "numerical.yaml")."""
    return data_dir(folder) / name
