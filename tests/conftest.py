import pytest

from seater_bench import parse_scenario
from tests.helpers import MINIMAL_YAML


@pytest.fixture
def minimal_scenario():
    return parse_scenario(MINIMAL_YAML, "minimal.yaml")


@pytest.fixture(autouse=True)
def _no_figure_cache_across_tests(monkeypatch, tmp_path_factory):
    """The report's figure cache (report/figure_cache.py) in a folder of this test session, not
    the user's: no test reads a figure another run of the suite drew."""
    monkeypatch.setenv("SEATER_BENCH_FIGURE_CACHE", str(tmp_path_factory.getbasetemp() / "figure-cache"))
