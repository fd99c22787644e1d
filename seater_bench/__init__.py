"""seater-bench: reproduce and extend the SEATER single-shooting NMPC paper."""

from .errors import SeaterBenchError
from .scenario import RunSpec, Scenario, load_scenario, parse_scenario

__version__ = "0.1.0"

__all__ = ["RunSpec", "Scenario", "SeaterBenchError", "load_scenario", "parse_scenario", "__version__"]
