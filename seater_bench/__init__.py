"""seater-bench: reproduce and extend the SEATER single-shooting NMPC paper.

from seater_bench import expand, load_scenario, run_sweep, load_results

if __name__ == "__main__":  # worker processes re-import the main module
    specs = expand(load_scenario("configs/table1.yaml"))
    run_sweep(specs, "results/table1")
    runs = load_results("results/table1")  # a pandas DataFrame, one row per run
"""

from importlib.metadata import PackageNotFoundError, version

from .errors import SeaterBenchError
from .loading import load_scenario, parse_scenario
from .schema import Scenario
from .spec import RunSpec, count_runs, expand, run_spec
from .store import load_results
from .sweep import run_sweep

try:
    __version__ = version("seater-bench")
except PackageNotFoundError:  # imported from a source tree that was never installed
    __version__ = "0+unknown"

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
    "__version__",
]
