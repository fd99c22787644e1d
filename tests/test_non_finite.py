"""No wrong result: a NaN or an infinity in any metric the verdict reads fails the run with the
reason non_finite, never a pass."""

import math

import pandas as pd
import pytest

from seater_bench import expand, parse_scenario
from seater_bench.sim.closed_loop import simulate
from seater_bench.sim.metrics import NON_FINITE_REASON, REAL_TIME_METRIC, _least, verdict
from tests.helpers import MINIMAL_YAML

OBSTACLE = "obstacles: [{x: 0.75, y: -1.0, diameter_m: 0.2}]\n"


def spec_of(clock="cpu", obstacles=True):
    text = MINIMAL_YAML + (OBSTACLE if obstacles else "")
    text += f"thresholds: {{real_time_clock: {clock}}}\n"
    return expand(parse_scenario(text))[0]


def passing_metrics():
    """The metrics of a run that passes on every clock."""
    return {
        "position_error_m": 0.01,
        "rotation_error_rad": 0.01,
        "reached": True,
        "min_clearance_m": 0.5,
        **dict.fromkeys(REAL_TIME_METRIC.values(), 0.001),
        "real_time_verdict": "pass",
    }


# Every metric the verdict reads, with the clock under which it reads it.
READ = [
    ("position_error_m", "cpu"),
    ("rotation_error_rad", "cpu"),
    *((metric, clock) for clock, metric in REAL_TIME_METRIC.items()),
    ("min_clearance_m", "cpu"),
]


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize(("metric", "clock"), READ)
def test_a_non_finite_input_of_the_verdict_fails_the_run(metric, clock, value):
    spec = spec_of(clock)
    metrics = passing_metrics()
    assert verdict(metrics, spec).passed
    metrics[metric] = value
    result = verdict(metrics, spec)
    assert not result.passed and NON_FINITE_REASON in result.reasons, result


def test_no_obstacle_is_an_infinite_clearance_and_still_passes():
    metrics = passing_metrics() | {"min_clearance_m": math.inf}
    assert verdict(metrics, spec_of(obstacles=False)).passed
    assert not verdict(metrics, spec_of(obstacles=True)).passed


def test_a_nan_clearance_is_not_hidden_by_the_minimum():
    assert math.isnan(_least([1.0, math.nan])) and math.isnan(_least([math.nan, 1.0]))
    assert _least([]) == math.inf and _least([2.0, 1.0]) == 1.0


def test_an_obstacle_crossing_at_1e300_mps_fails_non_finite():
    text = MINIMAL_YAML + "obstacles: [{x: 0.75, y: -1.0, diameter_m: 0.2, velocity: [0.0, 1.0e300]}]\n"
    metrics = simulate(expand(parse_scenario(text))[0]).metrics
    assert metrics["passed"] is False and NON_FINITE_REASON in metrics["fail_reasons"].split(";")


def test_a_runs_warnings_are_kept_in_its_record_not_printed(tmp_path):
    from tests.helpers import run_command

    text = MINIMAL_YAML + "obstacles: [{x: 0.75, y: -1.0, diameter_m: 0.2, velocity: [0.0, 1.0e300]}]\n"
    (tmp_path / "fast.yaml").write_text(text)
    out = tmp_path / "out"
    outcome = run_command(tmp_path, "sweep", "fast.yaml", "--out", str(out), "--workers", "1")
    assert outcome.returncode == 0 and not outcome.timed_out, outcome.stderr
    assert "WARNING" not in outcome.stderr and "Warning" not in outcome.stderr, outcome.stderr
    (run,) = pd.read_csv(out / "runs.csv").to_dict("records")
    assert run["warnings_count"] > 0 and run["first_warning"], run
    assert "non_finite" in run["fail_reasons"]
