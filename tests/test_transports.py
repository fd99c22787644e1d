"""The transport registry of runs: a run goes through the transport its spec names."""

import pytest

from seater_bench import SeaterBenchError, expand, parse_scenario
from seater_bench.runs import transports
from seater_bench.runs.sweep import execute
from seater_bench.runs.transports import BUILT_IN, register_transport, transport
from seater_bench.sim.closed_loop import simulate
from tests.helpers import MINIMAL_YAML


def test_a_built_in_transport_is_imported_by_name_on_first_use(monkeypatch):
    from seater_bench.ros.ros2_run import simulate_ros2  # nor rclpy
    from seater_bench.ros.run import simulate_ros  # no ROS needed to import it

    monkeypatch.setattr(transports, "_TRANSPORTS", {"inprocess": transports._TRANSPORTS["inprocess"]})
    assert BUILT_IN == {
        "ros": "seater_bench.ros.run:simulate_ros",
        "ros2": "seater_bench.ros.ros2_run:simulate_ros2",
    }
    assert transport("ros") is simulate_ros
    assert transport("ros2") is simulate_ros2
    with pytest.raises(SeaterBenchError, match="transport 'pigeon' is not registered; expected one of"):
        transport("pigeon")


def test_a_run_goes_through_the_transport_registered_under_its_name(monkeypatch, tmp_path):
    spec = expand(parse_scenario(MINIMAL_YAML))[0].model_copy(update={"transport": "ros"})
    calls = []

    def fake(spec, timeout_s=None, bag_path=None):
        calls.append((timeout_s, bag_path))
        return simulate(spec.model_copy(update={"transport": "inprocess"}), timeout_s=timeout_s)

    monkeypatch.setattr(transports, "_TRANSPORTS", dict(transports._TRANSPORTS))
    register_transport("ros", fake)
    record, trajectory = execute(spec, timeout_s=60.0, bag_dir=str(tmp_path))
    assert record.status == "ok" and trajectory is not None
    assert calls == [(60.0, tmp_path / f"{spec.run_id}.bag")]
