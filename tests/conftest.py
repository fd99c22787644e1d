import pytest

from seater_bench import parse_scenario
from tests.helpers import MINIMAL_YAML


@pytest.fixture
def minimal_scenario():
    return parse_scenario(MINIMAL_YAML, "minimal.yaml")
