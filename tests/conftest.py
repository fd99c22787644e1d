import textwrap

import pytest

from seater_bench import parse_scenario

# The paper's three obstacles (Table 2) and a minimal valid scenario to build tests from.
PAPER_OBSTACLES = [
    {"x": 0.8, "y": 0.3, "diameter_m": 0.2},
    {"x": 0.8, "y": -0.3, "diameter_m": 0.2},
    {"x": 1.0, "y": 0.0, "diameter_m": 0.2},
]

MINIMAL_YAML = textwrap.dedent(
    """\
    name: tiny
    grid:
      dt_s: [0.5]
      horizon: [10]
    start: [0.0, 0.0, 0.0]
    targets:
      - [1.5, 0.0, 0.0]
    """
)


@pytest.fixture
def minimal_scenario():
    return parse_scenario(MINIMAL_YAML, "minimal.yaml")
