"""The package's layers and its import graph, read from the source without importing anything.

Each subpackage is a layer; imports point strictly down the ranks of LAYERS (no two layers share
a rank, no module is in a cycle). A lower layer loads a higher one's plug-in only by name, a
"seater_bench.module:function" string it imports with importlib (runs.transports does so for
ros): the import graph counts such a string as an import, so the code hash (runs.provenance)
covers every module a run can reach, and the layer check leaves it out.
tests/test_architecture.py asserts all of it.
"""

from __future__ import annotations

import ast
import re
from collections.abc import Iterable
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent

# Rank of each layer, lowest first, one layer a rank: a module may import its own layer and any
# of lower rank, never one of the same or a higher rank.
LAYERS = {
    "scenario": 0,  # what a study is: schema, loading, run specs, the metric registry
    "control": 1,  # the controllers: model, transcriptions, solvers, compiled code
    "sim": 2,  # one closed-loop run: plant, loop, trajectory, metrics
    "runs": 3,  # many runs: sweep, executors, transports, store, provenance
    "ros": 4,  # the same run over a ROS graph (a transport of runs), and bags
    "analysis": 5,  # the cell rule, the gate, comparisons, statistics
    "report": 6,  # tables, plots, the HTML page
    "cli": 7,  # parse, call one public function, print
    "testing": 8,  # the controller contract's checks, for a plugin author's own test suite
}
# Top-level modules below every layer, which any module may import.
SHARED = ("errors", "architecture", "files", "solver_stack", "text")
# The package's own entry points: they re-export or start the CLI and belong to no layer.
ENTRY_POINTS = ("__init__", "__main__")


def module_name(path: Path, package: Path = PACKAGE_DIR) -> str:
    """report/plots.py -> report.plots; report/__init__.py -> report; __init__.py -> __init__."""
    parts = path.relative_to(package).with_suffix("").parts
    if parts[-1] == "__init__" and len(parts) > 1:
        parts = parts[:-1]
    return ".".join(parts)


def module_files(package: Path = PACKAGE_DIR) -> dict[str, Path]:
    """Every module of the package by name (see module_name)."""
    return {module_name(path, package): path for path in sorted(package.rglob("*.py"))}


def c_sources(package: Path = PACKAGE_DIR) -> list[Path]:
    """Every C source and header shipped in the package (compiled into controllers at run time)."""
    return sorted(path for path in package.rglob("*") if path.suffix in (".c", ".h"))


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute)
        and test.attr == "TYPE_CHECKING"
        and isinstance(test.value, ast.Name)
        and test.value.id == "typing"
    )


def _imports(node: ast.AST) -> Iterable[ast.Import | ast.ImportFrom]:
    """The import statements under `node`, leaving out those under `if TYPE_CHECKING:`
    (imports for annotations, never executed). Imports are statements, so only statement
    bodies are searched, not expressions: a tenth of the nodes, which the code hash's
    start-up pays for."""
    for field, value in ast.iter_fields(node):
        if not isinstance(value, list):
            continue
        if field == "body" and isinstance(node, ast.If) and _is_type_checking(node.test):
            continue
        for child in value:
            if isinstance(child, (ast.Import, ast.ImportFrom)):
                yield child
            elif isinstance(child, (ast.stmt, ast.excepthandler, ast.match_case)):
                yield from _imports(child)


def _named_modules(text: str, package: str) -> Iterable[str]:
    """The modules a source names in quoted "<package>.module:function" strings (imports by name)."""
    for match in re.finditer(rf"""["']{re.escape(package)}\.([\w.]+):\w+["']""", text):
        yield match.group(1)


def import_graph(package: Path = PACKAGE_DIR, by_name: bool = True) -> dict[str, set[str]]:
    """Module -> the package modules it imports, at module level or inside functions (lazily),
    leaving out imports for annotations only. `from . import x` counts as importing module x.
    With by_name, a "seater_bench.module:function" string a module holds counts as importing
    that module (it is imported with importlib: see the module's docstring)."""
    modules = module_files(package)
    graph: dict[str, set[str]] = {name: set() for name in modules}
    for name, path in modules.items():
        package_parts = list(path.parent.relative_to(package).parts)
        text = path.read_text(encoding="utf-8")
        if by_name:
            graph[name] |= {named for named in _named_modules(text, package.name) if named in modules}
        for node in _imports(ast.parse(text)):
            if isinstance(node, ast.ImportFrom) and node.level:
                base = package_parts[: len(package_parts) - (node.level - 1)]
                target = ".".join([*base, *(node.module.split(".") if node.module else [])])
            elif isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == package.name:
                target = node.module.partition(".")[2] if node.module else ""
            elif isinstance(node, ast.Import):
                for alias in node.names:
                    head, _, rest = alias.name.partition(".")
                    if head == package.name:
                        graph[name].add(rest if rest in modules else "__init__")
                continue
            else:
                continue
            for alias in node.names:
                sub = f"{target}.{alias.name}" if target else alias.name
                if sub in modules:
                    graph[name].add(sub)
                elif target in modules:
                    graph[name].add(target)
                elif target == "":
                    graph[name].add("__init__")
    return graph


def reachable(graph: dict[str, set[str]], starts: Iterable[str]) -> set[str]:
    """The modules `starts` import, directly or through others, and the starts themselves."""
    seen: set[str] = set()
    todo = list(starts)
    while todo:
        name = todo.pop()
        if name not in seen:
            seen.add(name)
            todo.extend(graph[name])
    return seen


def layer_of(module: str, layers: dict[str, int] = LAYERS) -> str | None:
    """The layer a module belongs to (None for the shared modules and the entry points)."""
    head = module.split(".")[0]
    return head if head in layers else None


def layer_violations(graph: dict[str, set[str]], layers: dict[str, int] = LAYERS) -> list[str]:
    """One sentence per import that points up the layers or to another layer of the same rank,
    or leaves the package's order (check the graph without imports by name)."""
    problems = []
    for name, deps in sorted(graph.items()):
        if name in ENTRY_POINTS:
            continue
        own = layer_of(name, layers)
        if own is None and name not in SHARED:
            problems.append(f"{name} is in no layer: move it into one of {sorted(layers)}")
            continue
        for dep in sorted(deps):
            theirs = layer_of(dep, layers)
            if dep in SHARED or (dep == "__init__" and own is not None):
                continue  # errors and the like; the package's version (__init__) for provenance
            if own is None or theirs is None or layers[theirs] > layers[own]:
                problems.append(f"{name} imports {dep}: {theirs or dep} is above {own or name}")
            elif theirs != own and layers[theirs] == layers[own]:
                problems.append(f"{name} imports {dep}: {theirs} has the rank of {own}")
    return problems


def import_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of module imports (the modules in order, the first repeated at the end), or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done

    def visit(name: str, path: list[str]) -> list[str] | None:
        state[name] = 1
        for dep in sorted(graph[name]):
            if state.get(dep) == 1:
                return [*path[path.index(dep) :], dep] if dep in path else [*path, dep]
            if dep not in state:
                found = visit(dep, [*path, dep])
                if found:
                    return found
        state[name] = 2
        return None

    for name in sorted(graph):
        if name not in state:
            found = visit(name, [name])
            if found:
                return found
    return None
