"""The layers and the code hash, read from the source: what moves between modules stays honest."""

import ast
import functools
import importlib.util
import json
import pickle
import subprocess
import sys
from pathlib import Path

import pytest

from seater_bench import load_scenario, run_spec
from seater_bench.architecture import (
    ENTRY_POINTS,
    LAYERS,
    import_cycle,
    import_graph,
    layer_of,
    layer_violations,
)
from seater_bench.runs.provenance import result_sources

ROOT = Path(__file__).resolve().parent.parent


@functools.cache
def graph_of(by_name: bool = True) -> dict[str, set[str]]:
    """import_graph, parsed once for this module's tests (none of them changes it)."""
    return import_graph(by_name=by_name)


def diagram():
    spec = importlib.util.spec_from_file_location(
        "architecture_diagram", ROOT / "docs" / "architecture_diagram.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_import_points_down_the_layers():
    graph = graph_of()
    assert {"cli", "sim.closed_loop", "scenario.spec", "control.ocp", "runs.sweep"} <= graph.keys()
    assert "control.guesses" in graph["sim.closed_loop"]  # the graph sees real imports
    assert layer_violations(graph_of(by_name=False)) == []
    # __init__ re-exports the API lazily; leaving it out, no module is part of a cycle.
    acyclic = {name: deps - {"__init__"} for name, deps in graph.items() if name not in ENTRY_POINTS}
    assert import_cycle(acyclic) is None


def test_the_layer_check_catches_an_upward_and_a_stray_import():
    graph = {"sim.plant": {"runs.store"}, "runs.store": {"errors"}, "helpers": set(), "errors": set()}
    problems = layer_violations(graph)
    assert problems == [
        "helpers is in no layer: move it into one of " + str(sorted(LAYERS)),
        "sim.plant imports runs.store: runs is above sim",
    ]
    assert import_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]


def test_no_two_layers_share_a_rank_and_the_check_refuses_an_import_across_one():
    assert len(set(LAYERS.values())) == len(LAYERS), LAYERS
    tied = {"runs": 3, "ros": 3, "sim": 2}
    graph = {"runs.sweep": {"ros.run", "runs.store", "sim.plant"}, "ros.run": set(), "runs.store": set()}
    assert layer_violations(graph, tied) == ["runs.sweep imports ros.run: ros has the rank of runs"]
    assert [LAYERS[name] for name in ("runs", "ros", "analysis", "report")] == sorted(
        LAYERS[name] for name in ("runs", "ros", "analysis", "report")
    )  # ros plugs into runs; report shows what analysis finds


def test_runs_loads_its_ros_transport_only_by_name():
    # No import statement of runs names ros: its transport is a "module:function" string that
    # runs.transports imports when a ROS run asks for it. The graph counts that string as an
    # import (the picture draws it); the code hash covers every module anyway.
    static, graph = graph_of(by_name=False), graph_of()
    by_name = {name: graph[name] - static[name] for name in graph if graph[name] - static[name]}
    assert by_name == {"runs.transports": {"ros.run", "ros.ros2_run"}}
    runs_imports = {dep for name, deps in static.items() if layer_of(name) == "runs" for dep in deps}
    assert not any(layer_of(dep) == "ros" for dep in runs_imports)
    hashed = {path.relative_to(ROOT / "seater_bench").as_posix() for path in result_sources()}
    assert {"ros/run.py", "ros/bags.py", "ros/env.py", "ros/nodes.py"} <= hashed


def test_the_lowest_layers_import_no_solver_or_run_machinery():
    graph = graph_of()
    below_control = {name for name in graph if layer_of(name) == "scenario"}
    assert all(layer_of(dep) in (None, "scenario") for name in below_control for dep in graph[name])


def test_the_committed_module_tree_is_the_code_s():
    page = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    assert diagram().with_tree(page) == page, "docs/architecture.md is stale: run `make docs`"


def test_the_code_hash_covers_every_module_and_every_c_file():
    sources = {path.relative_to(ROOT / "seater_bench").as_posix() for path in result_sources()}
    for name in graph_of():
        file = name.replace(".", "/")
        assert f"{file}.py" in sources or f"{file}/__init__.py" in sources, name
    assert {"control/rti/rti_qp.c", "control/rti/rti_driver.c", "control/rti/rti_common.h"} <= sources


@pytest.mark.slow
def test_the_modules_real_runs_load_are_all_hashed(tmp_path):
    # A worker process gets pickled specs and runs them. Do the same with the paper's controller,
    # the compiled RTI and a waypoint run, then list the package's modules the worker loaded: each
    # must be one the code hash covers.
    specs = []
    for config in ("ci.yaml", "table1.yaml:fast", "waypoints.yaml"):
        spec = run_spec(load_scenario(ROOT / "configs" / config), dt_s=0.5, horizon=5, target_index=0, seed=0)
        specs.append(spec.model_copy(update={"stop": spec.stop.model_copy(update={"max_time_s": 1.0})}))
    (tmp_path / "specs.pickle").write_bytes(pickle.dumps(specs))
    code = """
import json, pickle, sys
from seater_bench.runs.sweep import execute
for spec in pickle.loads(open(sys.argv[1], "rb").read()):
    record, _ = execute(spec)
    assert record.status == "ok", (spec.controller.solver, record.error)
print(json.dumps(sorted(m for m in sys.modules if m.startswith("seater_bench"))))
"""
    done = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path / "specs.pickle")],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    loaded = json.loads(done.stdout.strip().splitlines()[-1])
    package = ROOT / "seater_bench"
    hashed = {
        ".".join(("seater_bench", *path.relative_to(package).with_suffix("").parts)).removesuffix(".__init__")
        for path in result_sources()
        if path.suffix == ".py"
    }
    assert "seater_bench.control.rti" in loaded and "seater_bench.sim.closed_loop" in loaded
    assert sorted(set(loaded) - hashed) == []


def imported_test_modules(path: Path) -> set[str]:
    """The modules of path's folder (tests/) that the file imports: `tests.x`, `x`, `from tests import x`."""
    own = {other.stem for other in path.parent.glob("*.py")}
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module == "tests":
            names = [f"tests.{alias.name}" for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            names = [node.module or ""]
        else:
            continue
        for name in names:
            parts = name.split(".")
            found |= {parts[1] if parts[0] == "tests" and len(parts) > 1 else parts[0]} & own
    return found


def test_no_test_module_imports_another(tmp_path):
    # Shared test data and helpers live in tests/helpers.py: a test module that imports another
    # (or conftest) runs that module's code too and ties the two together.
    tests = sorted((ROOT / "tests").glob("*.py"))
    imported = {path.name: imported_test_modules(path) - {"helpers"} for path in tests}
    assert {name: found for name, found in imported.items() if found} == {}
    # The check sees each form of import.
    (tmp_path / "test_b.py").write_text("")
    (tmp_path / "conftest.py").write_text("")
    (tmp_path / "test_a.py").write_text(
        "import os\nfrom tests.test_b import x\nfrom tests import conftest\n"
        "def f():\n    import test_b, helpers\n"
    )
    assert imported_test_modules(tmp_path / "test_a.py") == {"test_b", "conftest"}
