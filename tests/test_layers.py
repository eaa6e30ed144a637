"""The house's import direction, written down once and checked.

Every ``import smarttire...`` in the package, function-local ones included
(an import hidden in a function is an arrow too), read with :mod:`ast`: a
room imports only rooms on its own floor or below, and no modules import
each other in a circle.
"""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1] / "src" / "smarttire"

#: Floors from the ground up; a room may import its own floor and those below.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("constants", "errors", "flags", "ranges", "progress", "signal", "revolutions",
     "models", "vehicle", "timebase", "interrupt", "jsonsafe",
     "units", "pressure"),  # pure
    ("recording",),  # the data object
    ("io",),  # one module per file format
    ("smarttire",),  # the package's face: read, write, __version__
    ("features", "simulate"),  # the one front end; the simulator
    ("estimators",),  # the methods, the tracker, the runner, selection, the model file
    ("streaming",),  # the same runner fed in blocks
    ("packet", "pipeline", "prior", "in_service"),  # the sensor-side split; calibrate /
    # estimate / evaluate; the size prior and calibration in service beside them
    ("compare", "batch", "report", "sample_data"),  # sample_data: the examples' data
    ("demo",),
    ("cli",),  # the command line, one module per command group: parses and prints
    ("__main__",),  # the program: SIGINT handled from its first line, then the cli
)
#: Packages whose modules are one room each.
PACKAGES = ("io", "estimators", "simulate", "models", "report", "cli")


def _module(path: Path) -> str:
    parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _room(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "smarttire"


def _is_module(name: str) -> bool:
    return (ROOT / f"{name}.py").exists() or (ROOT / name / "__init__.py").exists()


def _imports() -> dict[str, set[str]]:
    edges: dict[str, set[str]] = defaultdict(set)
    for path in ROOT.rglob("*.py"):
        module = _module(path)
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module]
                if node.module == "smarttire":  # from smarttire import io: the io room
                    names = [f"smarttire.{a.name}" if _is_module(a.name) else "smarttire"
                             for a in node.names]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            else:
                continue
            edges[module].update(n for n in names if n.split(".")[0] == "smarttire")
    return edges


def _floor(room: str) -> int:
    for i, rooms in enumerate(LAYERS):
        if room in rooms:
            return i
    raise AssertionError(f"room {room!r} is on no floor: add it to LAYERS")


def test_every_arrow_points_down_or_along():
    up = []
    for module, targets in _imports().items():
        for target in targets:
            a, b = _room(module), _room(target)
            if a != b and _floor(b) > _floor(a):
                up.append(f"{module} -> {target}")
    assert not up, "imports that point up the layers:\n" + "\n".join(sorted(up))


def test_no_modules_import_each_other_in_a_circle():
    edges = _imports()
    known = set(edges) | {t for ts in edges.values() for t in ts}
    graph = {m: {t for t in edges.get(m, ()) if t in known and t != m} for m in known}
    # A package's __init__ that re-exports its own modules is not a circle.
    for m in graph:
        graph[m] = {t for t in graph[m] if not m.startswith(t + ".")}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    circles: list[list[str]] = []

    def visit(v: str) -> None:  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                circles.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    assert not circles, f"modules that import each other in a circle: {circles}"


def test_every_room_is_on_a_floor():
    rooms = {_room(_module(p)) for p in ROOT.rglob("*.py")}
    for room in rooms:
        _floor(room)
