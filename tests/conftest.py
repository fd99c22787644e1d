from pathlib import Path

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


# Tests measured slow on a quiet machine (`make slow-list`, tests/slow_tests.txt): marked `slow`
# here, so `make test-fast` leaves them to `make test`, as it does those marked in their module.
_SLOW_LIST = Path(__file__).with_name("slow_tests.txt")


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    lines = _SLOW_LIST.read_text().splitlines() if _SLOW_LIST.exists() else []
    listed = {line.strip() for line in lines if line.strip() and not line.startswith("#")}
    for item in items:
        if item.nodeid in listed:
            item.add_marker(pytest.mark.slow)
