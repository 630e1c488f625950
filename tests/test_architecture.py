"""The package's architecture, checked on every run: layers, no cycles, small modules.

Every module of ``study`` is parsed with :mod:`ast` (imports inside functions count too).
A module may import its own subpackage and lower layers only: never a higher layer, never
another subpackage of its own layer (compensation and export do not import each other),
never ``study`` itself (the entry point that imports everything). No module over
:data:`MAX_MODULE_LINES` lines, no function or method over :data:`MAX_FUNCTION_LINES`
(the ``def`` line to the end, docstring included). The limits and the layers are
constants of this file, on purpose: nothing outside it switches them off.

``docs/make_architecture.py`` draws the subpackage graph from :func:`import_graph`.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "study"
MAX_MODULE_LINES = 400
MAX_FUNCTION_LINES = 60
#: Top-level modules and subpackages by layer; a module imports its own unit and lower layers.
LAYERS = {
    "errors": -1,  # the exceptions: below everything, validation raises them
    "resources": 0,
    "validation": 0,
    "kinematics": 1,
    "models": 2,
    "measurements": 3,
    "calibration": 4,
    "compensation": 5,
    "export": 5,
    "simulation": 6,
    "vision": 7,
    "planning": 7,
    "experiment": 8,
    "viz": 9,
    "cli": 10,
}
#: Entry points, above every layer: they may import anything, nothing may import them.
ENTRY_POINTS = ("study/__init__.py", "study/__main__.py")


def modules(package: Path = PACKAGE) -> Iterator[tuple[str, Path]]:
    """Every module of the package as ``(dotted name, path)``, sorted."""
    for path in sorted(package.rglob("*.py")):
        parts = path.relative_to(package.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        yield ".".join(parts), path


def _is_package(path: Path) -> bool:
    return path.name == "__init__.py"


def imported_modules(name: str, path: Path) -> list[tuple[int, str]]:
    """The ``study`` modules a module imports, anywhere in it, as ``(line, dotted name)``.

    ``from X import y`` counts as an import of ``X.y`` (a module or a name in ``X``:
    both belong to ``X``'s unit). Relative imports are resolved against ``name``.
    """
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    package = name if _is_package(path) else name.rpartition(".")[0]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            out += [(node.lineno, f"{module}.{alias.name}") for alias in node.names]
    return sorted((line, target) for line, target in out if target.split(".")[0] == "study")


def unit_of(dotted: str) -> str:
    """The layer unit of a ``study`` module: its subpackage or top-level module; ``study`` for the entry point."""
    parts = dotted.split(".")
    return parts[1] if len(parts) > 1 and parts[1] != "__main__" else "study"


def import_graph(package: Path = PACKAGE) -> dict[str, set[str]]:
    """Unit -> the other units it imports (the picture of ``docs/architecture.md``)."""
    graph: dict[str, set[str]] = {}
    for name, path in modules(package):
        unit = unit_of(name)
        graph.setdefault(unit, set())
        for _, target in imported_modules(name, path):
            if unit_of(target) != unit:
                graph[unit].add(unit_of(target))
    return graph


def layer_violations(package: Path = PACKAGE) -> list[str]:
    """Every import that points up, sideways, into an entry point, or to an unknown unit."""
    problems = []
    for name, path in modules(package):
        where = path.relative_to(package.parent)
        if str(where) in ENTRY_POINTS:
            continue
        unit = unit_of(name)
        if unit not in LAYERS:
            problems.append(f"{where}: {unit!r} has no layer in tests/test_architecture.py LAYERS")
            continue
        for line, target in imported_modules(name, path):
            other = unit_of(target)
            if other == unit:
                continue
            if other not in LAYERS:
                problems.append(
                    f"{where}:{line}: imports {target} (the entry point or an unlayered unit)"
                )
            elif LAYERS[other] >= LAYERS[unit]:
                kind = "sideways" if LAYERS[other] == LAYERS[unit] else "upward"
                problems.append(
                    f"{where}:{line}: {kind} import of {target} "
                    f"({unit} is layer {LAYERS[unit]}, {other} is layer {LAYERS[other]})"
                )
    return problems


def _module_edges(package: Path) -> dict[str, set[str]]:
    """Module -> the package modules it imports (``from X import y`` resolved to a module)."""
    names = {name for name, _ in modules(package)}
    edges: dict[str, set[str]] = {}
    for name, path in modules(package):
        targets = set()
        for _, target in imported_modules(name, path):
            while target and target not in names:
                target = target.rpartition(".")[0]
            # A package's __init__ importing its own modules, and a module importing its own
            # package's __init__ for a sibling, is how re-exports work: not a cycle.
            if target and target != name and not name.startswith(target + "."):
                targets.add(target)
        edges[name] = targets
    return edges


def strongly_connected(edges: dict[str, set[str]]) -> list[list[str]]:
    """Tarjan's strongly connected components of a graph, iterative: linear in nodes and edges.

    Returns the components of more than one node (a self-import is not an edge here), each
    sorted, in order of their smallest node.
    """
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    for root in sorted(edges):
        if root in index:
            continue
        work = [(root, iter(sorted(edges.get(root, ()))))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is None:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        component.append(member)
                        if member == node:
                            break
                    if len(component) > 1:
                        found.append(sorted(component))
            elif child not in index:
                index[child] = low[child] = len(index)
                stack.append(child)
                on_stack.add(child)
                work.append((child, iter(sorted(edges.get(child, ())))))
            elif child in on_stack:
                low[node] = min(low[node], index[child])
    return sorted(found)


def _shortest_cycle(edges: dict[str, set[str]], component: list[str]) -> list[str]:
    """A shortest cycle through the component's smallest node, inside the component (BFS)."""
    start, inside = component[0], set(component)
    parent: dict[str, str] = {}
    frontier = [start]
    while frontier:
        following = []
        for node in frontier:
            for nxt in sorted(edges.get(node, ()) & inside):
                if nxt == start:
                    path = [node]
                    while path[-1] != start:
                        path.append(parent[path[-1]])
                    return [*reversed(path), start]
                if nxt not in parent:
                    parent[nxt] = node
                    following.append(nxt)
        frontier = following
    raise AssertionError(f"{start} is in a strongly connected component but on no cycle")


def cycles_of(edges: dict[str, set[str]]) -> list[list[str]]:
    """One cycle per strongly connected component: every module caught in a cycle is named.

    Each cycle is a shortest one that starts and ends at its component's smallest module;
    :func:`cycle_report` names the component's other members too. Linear time in modules
    and imports (Tarjan, then one BFS inside each component).
    """
    return [_shortest_cycle(edges, component) for component in strongly_connected(edges)]


def import_cycles(package: Path = PACKAGE) -> list[list[str]]:
    """A cycle of module imports for each group of modules that import each other in a ring."""
    return cycles_of(_module_edges(package))


def cycle_report(edges: dict[str, set[str]]) -> list[str]:
    """One line per strongly connected component: a cycle, then every module of the component."""
    return [
        " -> ".join(_shortest_cycle(edges, component))
        + f" (modules in the ring: {', '.join(component)})"
        for component in strongly_connected(edges)
    ]


def size_violations(package: Path = PACKAGE) -> list[str]:
    """Every module over MAX_MODULE_LINES and function or method over MAX_FUNCTION_LINES."""
    problems = []
    for _, path in modules(package):
        where = path.relative_to(package.parent)
        text = path.read_text(encoding="utf-8")
        lines = len(text.splitlines())
        if lines > MAX_MODULE_LINES:
            problems.append(f"{where}: {lines} lines (at most {MAX_MODULE_LINES})")
        for node in ast.walk(ast.parse(text, filename=str(path))):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                length = node.end_lineno - node.lineno + 1
                if length > MAX_FUNCTION_LINES:
                    problems.append(
                        f"{where}:{node.lineno}: {node.name}() is {length} lines (at most {MAX_FUNCTION_LINES})"
                    )
    return problems


def _report(title: str, problems: list[str]) -> str:
    return f"{len(problems)} {title}:\n  " + "\n  ".join(problems)


def test_imports_point_down_the_layers() -> None:
    problems = layer_violations()
    assert not problems, _report("imports against the layers", problems)


def test_no_import_cycles() -> None:
    cycles = cycle_report(_module_edges(PACKAGE))
    assert not cycles, _report("import cycles", cycles)


def test_modules_and_functions_are_small() -> None:
    problems = size_violations()
    assert not problems, _report("size limits exceeded", problems)


def test_the_checks_see_the_package() -> None:
    """The walk finds every layer unit that exists and the imports between them."""
    graph = import_graph()
    assert {"kinematics", "models", "calibration", "cli"} <= set(graph)
    assert "kinematics" in graph["models"] and "models" not in graph["kinematics"]


def test_the_checks_catch_what_they_forbid(tmp_path: Path) -> None:
    """A made-up package with one of each violation: every one is reported."""
    study = tmp_path / "study"
    files = {
        "__init__.py": "from study.cli import main\n",
        "errors.py": "",
        "kinematics/__init__.py": "from ._a import f\n",
        "kinematics/_a.py": "def f():\n    from study.models import g\n" + "    x = 1\n" * 60,
        "kinematics/_b.py": "from ._c import h\n",
        "kinematics/_c.py": "from ._b import k\n",
        "models/__init__.py": "from study.errors import E\n",
        "compensation/__init__.py": "from study.export import w\n",
        "export/__init__.py": "import study\n",
        "cli/__init__.py": "",
        "extra.py": "\n" * (MAX_MODULE_LINES + 1),
    }
    for name, text in files.items():
        (study / name).parent.mkdir(parents=True, exist_ok=True)
        (study / name).write_text(text)
    layers = "\n".join(layer_violations(study))
    assert "study/kinematics/_a.py:2: upward import of study.models.g" in layers
    assert "study/compensation/__init__.py:1: sideways import of study.export.w" in layers
    assert "study/export/__init__.py:1: imports study (the entry point" in layers
    assert "study/extra.py: 'extra' has no layer" in layers
    assert "study/models/" not in layers  # a downward import is fine
    assert import_cycles(study) == [
        ["study.kinematics._b", "study.kinematics._c", "study.kinematics._b"]
    ]
    sizes = "\n".join(size_violations(study))
    assert "study/kinematics/_a.py:1: f() is 62 lines" in sizes
    assert f"study/extra.py: {MAX_MODULE_LINES + 1} lines" in sizes


def _layered_graph(width: int, depth: int) -> dict[str, set[str]]:
    """``depth`` layers of ``width`` nodes, every node importing every node of the next layer.

    It has ``width ** depth`` paths from top to bottom: a search that walks paths (the old
    checker) never ends on it, a linear one answers at once.
    """
    name = "study.m{:03d}_{:03d}".format
    return {
        name(layer, i): {name(layer + 1, j) for j in range(width)} if layer + 1 < depth else set()
        for layer in range(depth)
        for i in range(width)
    }


def test_the_cycle_search_is_linear_and_names_the_ring() -> None:
    """A planted back edge at the bottom of a dense layered graph is found, with its modules."""
    edges = _layered_graph(width=30, depth=40)  # 1 200 modules, 35 100 imports, 30**40 paths
    assert cycles_of(edges) == []
    edges["study.m039_000"].add("study.m037_005")
    (cycle,) = cycles_of(edges)
    assert cycle == ["study.m037_005", "study.m038_000", "study.m039_000", "study.m037_005"]
    (component,) = strongly_connected(edges)
    # The ring closes through every middle-layer module the back edge's target imports.
    assert component == [
        "study.m037_005",
        *(f"study.m038_{j:03d}" for j in range(30)),
        "study.m039_000",
    ]
    (line,) = cycle_report(edges)
    assert line.startswith("study.m037_005 -> study.m038_000 -> study.m039_000 -> study.m037_005 (")
    assert "study.m038_029" in line
