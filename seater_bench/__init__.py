"""seater-bench: reproduce and extend the SEATER single-shooting NMPC paper.

from seater_bench import expand, load_scenario, run_sweep, load_results

if __name__ == "__main__":  # worker processes re-import the main module
    specs = expand(load_scenario("configs/table1.yaml"))
    run_sweep(specs, "results/table1")
    runs = load_results("results/table1")  # a pandas DataFrame, one row per run
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .errors import SeaterBenchError
    from .runs.runs_csv import load_results
    from .runs.study import sweep_configs
    from .runs.sweep import run_sweep
    from .scenario.loading import load_scenario, parse_scenario
    from .scenario.schema import Scenario
    from .scenario.spec import RunSpec, count_runs, expand, run_spec

    __version__: str

# The public names and the module each comes from. They are imported on first use (PEP 562), so
# `import seater_bench.cli` or a sweep worker loads only the modules it needs (see docs/cli.md).
_EXPORTS = {
    "SeaterBenchError": "errors",
    "load_scenario": "scenario.loading",
    "parse_scenario": "scenario.loading",
    "Scenario": "scenario.schema",
    "RunSpec": "scenario.spec",
    "count_runs": "scenario.spec",
    "expand": "scenario.spec",
    "run_spec": "scenario.spec",
    "load_results": "runs.runs_csv",
    "run_sweep": "runs.sweep",
    "sweep_configs": "runs.study",
}


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("seater-bench")
    except PackageNotFoundError:  # imported from a source tree that was never installed
        return "0+unknown"


def __getattr__(name: str) -> Any:
    if name == "__version__":
        value: Any = _version()
    elif name in _EXPORTS:
        value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value  # looked up once
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS, "__version__"})


__all__ = [
    "RunSpec",
    "Scenario",
    "SeaterBenchError",
    "count_runs",
    "expand",
    "load_results",
    "load_scenario",
    "parse_scenario",
    "run_spec",
    "run_sweep",
    "sweep_configs",
    "__version__",
]
