"""The package's folders are its layers (docs/architecture.md §1): a module imports only
from its own layer or from the layers below it, and no modules import each other in a
loop.  Read from the source with `ast`, so an import inside a function counts too."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "docksim_drake"

# Lowest first; the package's own __init__ (its version) sits with core.
LAYERS = ("core", "physics", "systems", "model", "run", "report", "sweep", "cli")


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in PACKAGE.rglob("*.py")}


def imports_of(name: str, path: Path, known: set[str]) -> set[str]:
    """The package's modules that `name` imports (a name imported from a package
    counts as that package's submodule where one exists)."""
    out = set()
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(up + ([base] if base else []))
            targets = [base] + [f"{base}.{a.name}" for a in node.names]
        else:
            continue
        for t in targets:
            while t and t not in known:
                t = t.rpartition(".")[0]
            if t and t != name and t.startswith("docksim_drake"):
                out.add(t)
    return out


def layer_of(name: str) -> int:
    parts = name.split(".")
    if len(parts) == 1:
        return 0
    assert parts[1] in LAYERS, f"{name}: in no layer of {LAYERS} (a module beside the layers)"
    return LAYERS.index(parts[1])


GRAPH = {n: imports_of(n, p, set(modules())) for n, p in modules().items()}


def test_every_module_is_in_a_layer():
    loose = [n for n in GRAPH if n.count(".") == 1 and n.split(".")[1] not in LAYERS]
    assert loose == [], f"modules beside the layers: {loose}"


@pytest.mark.parametrize("name", sorted(GRAPH))
def test_imports_only_go_down(name):
    up = sorted(d for d in GRAPH[name] if layer_of(d) > layer_of(name))
    assert up == [], f"{name} ({LAYERS[layer_of(name)]}) imports from a higher layer: {up}"


def test_no_import_cycle():
    # Tarjan's strongly connected components; every component must be one module.
    index, low, stack, on, cycles, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in GRAPH[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for v in sorted(GRAPH):
        if v not in index:
            visit(v)
    assert cycles == [], f"modules that import each other in a loop: {cycles}"


def test_the_graph_is_read():
    # The check above is only as good as the graph: a known downward import is in it.
    assert "docksim_drake.physics.geometry" in GRAPH["docksim_drake.model.scenario"]
    assert "docksim_drake.model.scenario" in GRAPH["docksim_drake.run.run_record"]
