"""seater-bench: reproduce and extend the SEATER single-shooting NMPC paper.

from seater_bench import load_scenario, run_sweep, load_results

if __name__ == "__main__":  # worker processes re-import the main module
    specs = load_scenario("configs/table1.yaml").expand()
    run_sweep(specs, "results/table1")
    runs = load_results("results/table1")  # a pandas DataFrame, one row per run
"""

from .errors import SeaterBenchError
from .scenario import RunSpec, Scenario, load_scenario, parse_scenario
from .store import load_results
from .sweep import run_sweep

__version__ = "0.1.0"

__all__ = [
    "RunSpec",
    "Scenario",
    "SeaterBenchError",
    "load_results",
    "load_scenario",
    "parse_scenario",
    "run_sweep",
    "__version__",
]
