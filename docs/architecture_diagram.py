"""Draw docs/architecture.png: the modules of seater_bench and which imports which.

The graph is read from the code (the `from .x import y` statements), not written by hand, so
the picture cannot drift from the code: rerun this after moving things between modules.

    .venv/bin/python docs/architecture_diagram.py [--output docs/architecture.png]
"""

from __future__ import annotations

import argparse
import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "seater_bench"
# Imported by nearly every module or only the entry points: drawn as a note, not as arrows.
LEFT_OUT = {"errors", "__init__", "__main__", "report"}


def module_name(path: Path, package: Path = PACKAGE) -> str:
    """report/plots.py -> report.plots; report/__init__.py -> report; __init__.py -> __init__."""
    parts = path.relative_to(package).with_suffix("").parts
    if parts[-1] == "__init__" and len(parts) > 1:
        parts = parts[:-1]
    return ".".join(parts)


def import_graph(package: Path = PACKAGE) -> dict[str, set[str]]:
    """Module -> the package modules it imports (relative imports, resolved to module names)."""
    modules = {module_name(p, package): p for p in package.rglob("*.py")}
    graph: dict[str, set[str]] = {name: set() for name in modules}
    for name, path in modules.items():
        package_parts = list(path.parent.relative_to(package).parts)
        tree = ast.parse(path.read_text())
        # Imports for annotations only (under `if TYPE_CHECKING:`) never run: not drawn.
        typing_only = {
            id(inner)
            for node in ast.walk(tree)
            if isinstance(node, ast.If)
            and ast.unparse(node.test) in ("TYPE_CHECKING", "typing.TYPE_CHECKING")
            for statement in node.body
            for inner in ast.walk(statement)
        }
        for node in ast.walk(tree):
            if not isinstance(node, ast.ImportFrom) or node.level == 0 or id(node) in typing_only:
                continue
            base = package_parts[: len(package_parts) - (node.level - 1)]
            target = ".".join([*base, *(node.module.split(".") if node.module else [])])
            # `from .report import plots` imports the submodule report.plots
            for alias in node.names:
                sub = f"{target}.{alias.name}" if target else alias.name
                if sub in modules:
                    graph[name].add(sub)
                elif target in modules:
                    graph[name].add(target)
                elif target == "":
                    graph[name].add("__init__")
    return graph


def layers(graph: dict[str, set[str]]) -> dict[str, int]:
    """Depth of each module: 0 imports nothing of ours, else 1 + the deepest module it imports."""
    depth: dict[str, int] = {}

    def visit(name: str, stack: tuple[str, ...] = ()) -> int:
        if name in stack:
            raise ValueError(f"import cycle: {' -> '.join((*stack, name))}")
        if name not in depth:
            below = [visit(dep, (*stack, name)) for dep in graph[name]]
            depth[name] = 1 + max(below) if below else 0
        return depth[name]

    for name in graph:
        visit(name)
    return depth


def reachable(graph: dict[str, set[str]], start: str) -> set[str]:
    seen: set[str] = set()
    todo = list(graph[start])
    while todo:
        name = todo.pop()
        if name not in seen:
            seen.add(name)
            todo.extend(graph[name])
    return seen


def transitive_reduction(graph: dict[str, set[str]]) -> dict[str, set[str]]:
    """Drop a -> c where a -> b -> ... -> c already shows it: fewer arrows, same order."""
    return {
        name: {dep for dep in deps if not any(dep in reachable(graph, other) for other in deps - {dep})}
        for name, deps in graph.items()
    }


def draw(graph: dict[str, set[str]], output: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    shown = {m: {d for d in deps if d not in LEFT_OUT} for m, deps in graph.items() if m not in LEFT_OUT}
    depth = layers(shown)
    shown = transitive_reduction(shown)
    rows: dict[int, list[str]] = {}
    for name in sorted(shown):
        rows.setdefault(depth[name], []).append(name)
    top = max(rows)
    width = max(len(r) for r in rows.values())
    where: dict[str, tuple[float, float]] = {}

    def place(level: int) -> None:
        for i, name in enumerate(rows[level]):
            where[name] = ((i + 0.5) * width / len(rows[level]), level)

    # Order each row by the mean x of what it imports (fewer crossings), bottom row first.
    place(0)
    for level in range(1, top + 1):
        rows[level].sort(key=lambda n: sum(where[d][0] for d in shown[n]) / max(len(shown[n]), 1))
        place(level)
    fig, ax = plt.subplots(figsize=(1.9 * width + 1, 1.1 * (top + 1) + 1.2))
    for name, deps in shown.items():
        for dep in deps:
            (x0, y0), (x1, y1) = where[name], where[dep]
            ax.annotate(
                "",
                xy=(x1, y1 + 0.18),
                xytext=(x0, y0 - 0.18),
                arrowprops={"arrowstyle": "->", "color": "0.55", "lw": 0.8, "shrinkA": 0, "shrinkB": 0},
            )
    for name, (x, y) in where.items():
        ax.text(
            x,
            y,
            name.replace("report.", "report/") + ".py",
            ha="center",
            va="center",
            fontsize=9,
            family="monospace",
            bbox={"boxstyle": "round,pad=0.35", "fc": "#e8f0fb", "ec": "#3b6ea8"},
        )
    ax.set_xlim(-0.2, width + 0.2)
    ax.set_ylim(-0.6, top + 0.6)
    ax.axis("off")
    ax.set_title(
        "seater_bench: an arrow is an import, read from the code; arrows only point down\n"
        "(an import already implied by a longer path is not drawn; any module may import errors.py;\n"
        "__init__.py re-exports the public API)",
        fontsize=9,
    )
    fig.tight_layout()
    output.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(output, dpi=110)
    plt.close(fig)
    return output


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", type=Path, default=Path(__file__).resolve().parent / "architecture.png")
    args = parser.parse_args()
    print(draw(import_graph(), args.output))


if __name__ == "__main__":
    main()
