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


# make test's second part runs the tests of live graphs (marker ros) and of measured times
# (serial) in two streams (`--dist loadgroup`): the ROS 2 graphs with the timing verdicts, the ROS
# 1 graphs beside them. Two graphs on loopback are isolated (ROS 1: a master per run on its own
# port; ROS 2: a domain per run) and mostly wait on each other's messages, so two streams leave
# a core free; what made recorders miss messages was a graph beside CPU-bound test workers.
_SECOND_STREAM = ("tests/test_ros2.py", "tests/test_regression.py")


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    lines = _SLOW_LIST.read_text().splitlines() if _SLOW_LIST.exists() else []
    listed = {line.strip() for line in lines if line.strip() and not line.startswith("#")}
    for item in items:
        if item.nodeid in listed:
            item.add_marker(pytest.mark.slow)
        if item.get_closest_marker("ros") or item.get_closest_marker("serial"):
            stream = "second" if item.nodeid.startswith(_SECOND_STREAM) else "first"
            item.add_marker(pytest.mark.xdist_group(stream))
