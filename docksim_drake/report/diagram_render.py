"""Renders of the Drake diagrams (the thesis's Figure 3.6, true to the code).

`deterministic_dot(diagram)` is Drake's `GetGraphvizString()` made reproducible: the
system ids (process-wide counters) are renumbered in order of appearance and the
edges sorted (Drake lists them in pointer order).  `render_diagram(diagram, name)`
writes `diagrams/<name>.dot` and, with Graphviz's `dot`, `diagrams/<name>.svg`.
`DIAGRAMS` names the builders whose renders are checked in; a later diagram (the HIL
rig) adds itself there.  `scripts/render_diagrams.py` is the command line.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path
from typing import Callable, Optional

from docksim_drake.core.outputs import write_atomic, write_text
from docksim_drake.core.resources import data_dir

DIAGRAMS_DIR = data_dir("diagrams")
# The plant as two nodes (inputs, outputs), so that the loop reads left to right.
GRAPHVIZ_OPTIONS = {"plant/split": "I/O"}

_ID = re.compile(r"\b(clusters|cluster|_|s)(\d+)(diagram|subsystems|in|out)?\b")


def deterministic_dot(diagram, options: Optional[dict] = None, max_depth: Optional[int] = None) -> str:
    """`diagram.GetGraphvizString()` with stable ids and sorted edges."""
    text = diagram.GetGraphvizString(max_depth=max_depth, options=GRAPHVIZ_OPTIONS if options is None else options)
    numbers: dict[str, int] = {}

    def renumber(m: re.Match) -> str:
        n = numbers.setdefault(m.group(2), len(numbers))
        return f"{m.group(1)}{n}{m.group(3) or ''}"

    lines = [_ID.sub(renumber, line) for line in text.splitlines()]
    is_edge = [" -> " in line and not line.startswith(("meshcat", "label")) for line in lines]
    edges = sorted(line for line, e in zip(lines, is_edge) if e)
    out, placed = [], False
    for line, e in zip(lines, is_edge):
        if not e:
            out.append(line)
        elif not placed:
            out.extend(edges)
            placed = True
    return "\n".join(out) + "\n"


def dot_executable() -> Optional[str]:
    return shutil.which("dot")


def render_svg(dot_text: str) -> bytes:
    """SVG of a Graphviz text, by `dot -Tsvg`.  Raises RuntimeError without Graphviz."""
    exe = dot_executable()
    if exe is None:
        raise RuntimeError("Graphviz's dot not found (apt-get install graphviz)")
    result = subprocess.run([exe, "-Tsvg"], input=dot_text.encode(), capture_output=True, check=False)
    if result.returncode != 0:
        raise RuntimeError(f"dot failed: {result.stderr.decode(errors='replace').strip()}")
    return result.stdout


def render_diagram(diagram, name: str, out_dir: Path = DIAGRAMS_DIR, *, svg: bool = True, **kwargs) -> list[Path]:
    """Writes `<out_dir>/<name>.dot` (and `.svg`) of a builder's Diagram; returns the paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    text = deterministic_dot(diagram, **kwargs)
    dot_path = out_dir / f"{name}.dot"
    write_text(dot_path, text)
    paths = [dot_path]
    if svg:
        svg_path = out_dir / f"{name}.svg"
        write_atomic(svg_path, render_svg(text))
        paths.append(svg_path)
    return paths


def numerical_diagram():
    """The numerical diagram of the thesis scenario as `docksim numerical` runs it (the
    contact unit drawn as a cluster inside it)."""
    from docksim_drake.model.numerical_diagram import MakeNumericalDiagram
    from docksim_drake.model.scenario import load_scenario

    return MakeNumericalDiagram(load_scenario()).diagram


def docking_scene_diagram():
    """The scene diagram that draws a numerical run in Meshcat (replayed after it)."""
    from docksim_drake.model.scenario import load_scenario
    from docksim_drake.report.visualization import MakeDockingScene, StartLocalMeshcat

    return MakeDockingScene(load_scenario(), StartLocalMeshcat(quiet=True)).diagram


def hil_diagram():
    """The HIL diagram of the DefaultThesis preset (every rig stage present) as `docksim
    hil` runs it."""
    from docksim_drake.model.hil_diagram import MakeHilDiagram
    from docksim_drake.model.hil_scenario import DEFAULT_HIL_FILE, HilScenario
    from docksim_drake.model.scenario import load_scenario

    return MakeHilDiagram(load_scenario(DEFAULT_HIL_FILE, "DefaultThesis", schema=HilScenario)).diagram


# name -> builder of the Diagram rendered to diagrams/<name>.dot/.svg.
DIAGRAMS: dict[str, Callable[[], object]] = {
    "numerical": numerical_diagram,
    "docking_scene": docking_scene_diagram,
    "hil": hil_diagram,
}
