import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from seater_bench import expand, parse_scenario
from seater_bench.sim import polyline
from seater_bench.sim.metrics import (
    polyline_distance,
    polyline_distances,
    position_error,
    rotation_error,
    verdict,
)
from tests.helpers import MINIMAL_YAML


def test_errors_by_hand():
    assert position_error(np.array([1.2, 0.4, 0.0]), (1.5, 0.0, 0.0)) == 0.5  # 3-4-5 triangle / 10
    assert math.isclose(rotation_error(np.array([0, 0, 3.0]), (0, 0, -3.0)), 2 * math.pi - 6.0)


def test_clearance_between_samples():
    # Samples at (0, 0.1) and (2, 0.1) are both 1 m from the obstacle at (1, 0), but the segment
    # between them passes 0.1 m from its centre.
    samples = np.array([[0.0, 0.1], [2.0, 0.1]])
    assert math.isclose(polyline_distance(samples, (1.0, 0.0)), 0.1)
    assert min(np.hypot(samples[:, 0] - 1.0, samples[:, 1])) > 1.0


def test_clearance_beyond_segment_end_uses_the_endpoint():
    assert math.isclose(polyline_distance(np.array([[0.0, 0.0], [1.0, 0.0]]), (2.0, 0.0)), 1.0)
    assert math.isclose(polyline_distance(np.array([[0.0, 0.0]]), (3.0, 4.0)), 5.0)


coordinates = st.floats(-5, 5, allow_nan=False)
points_2d = st.lists(st.tuples(coordinates, coordinates), min_size=1, max_size=12)


def _reference_distance(points: list, centre: tuple) -> float:
    """The segment formula in plain Python, one segment at a time."""
    (cx, cy), best = centre, math.inf
    if len(points) == 1:
        return math.sqrt((points[0][0] - cx) ** 2 + (points[0][1] - cy) ** 2)
    for (ax, ay), (bx, by) in zip(points, points[1:]):
        abx, aby = bx - ax, by - ay
        length2 = abx * abx + aby * aby
        s = min(max(((cx - ax) * abx + (cy - ay) * aby) / (length2 if length2 > 0 else 1.0), 0.0), 1.0)
        best = min(best, math.sqrt((ax + s * abx - cx) ** 2 + (ay + s * aby - cy) ** 2))
    return best


@given(points_2d, st.lists(st.tuples(coordinates, coordinates), max_size=9), st.integers(1, 40))
def test_polyline_distances_of_many_centres_in_any_passes(points, centres, pairs_per_pass):
    """All centres at once, in passes of any size, give each centre's segment-by-segment distance."""
    reference = [_reference_distance(points, centre) for centre in centres]
    original = polyline._PAIRS_PER_PASS
    try:
        polyline._PAIRS_PER_PASS = pairs_per_pass
        distances = polyline_distances(np.array(points), np.array(centres).reshape(-1, 2))
    finally:
        polyline._PAIRS_PER_PASS = original
    assert len(distances) == len(centres)
    for got, expected in zip(distances, reference):
        assert math.isclose(got, expected, rel_tol=1e-12, abs_tol=1e-12)


@given(coordinates, coordinates, coordinates, coordinates, coordinates, coordinates)
def test_segment_distance_is_symmetric_in_direction(ax, ay, bx, by, cx, cy):
    forward = polyline_distance(np.array([[ax, ay], [bx, by]]), (cx, cy))
    backward = polyline_distance(np.array([[bx, by], [ax, ay]]), (cx, cy))
    assert math.isclose(forward, backward, abs_tol=1e-9)
    assert forward <= math.hypot(ax - cx, ay - cy) + 1e-9


def _spec():
    return expand(parse_scenario(MINIMAL_YAML, "x.yaml"))[0]  # dt 0.5, thresholds 0.4 / 0.4


def _metrics(**changes):
    base = {
        "position_error_m": 0.1,
        "rotation_error_rad": 0.1,
        "solve_time_max_s": 0.01,
        "solve_cpu_time_max_s": 0.01,
        "solve_time_replay_max_s": 0.01,
        "reached": True,
        "min_clearance_m": 0.2,
    }
    return {**base, **changes}


def test_verdict_edges():
    spec = _spec()
    assert verdict(_metrics(), spec).passed
    assert verdict(_metrics(position_error_m=0.4), spec).passed  # threshold itself passes
    assert verdict(_metrics(position_error_m=0.4000001), spec).reasons == ("position",)
    assert verdict(_metrics(rotation_error_rad=0.41), spec).reasons == ("rotation",)
    # Real time on the default clock (this thread's CPU time): strictly < dt.
    assert verdict(_metrics(solve_cpu_time_max_s=0.5), spec).reasons == ("real_time",)
    assert verdict(_metrics(solve_cpu_time_max_s=0.4999), spec).passed
    assert verdict(_metrics(solve_time_max_s=0.5), spec).passed  # a preempted wall clock: not tested
    assert verdict(_metrics(reached=False), spec).reasons == ("not_reached",)
    assert verdict(_metrics(min_clearance_m=0.0), spec).passed  # touching is not overlapping
    assert verdict(_metrics(min_clearance_m=-1e-6), spec).reasons == ("collision",)
    assert verdict(_metrics(position_error_m=math.nan), spec).reasons == ("non_finite",)
    both = verdict(_metrics(position_error_m=1.0, reached=False), spec)
    assert not both.passed and both.reasons == ("position", "not_reached")


def test_verdict_respects_disabled_thresholds():
    scenario = parse_scenario(
        MINIMAL_YAML + "thresholds:\n  require_goal_reached: false\n  require_no_collision: false\n"
    )
    spec = expand(scenario)[0]
    assert verdict(_metrics(reached=False, min_clearance_m=-0.1), spec).passed
