"""world.sensing (docs/sensing.md): lidar rays against analytic distances to discs, the range
sensor's range and occlusion, the local map's cells and discs and its memory rule, what the
controller is shown in a closed loop while the truth stays the whole world, perfect knowledge
bit for bit as before, the sweep axis, the pass-rate table, and bad input as one line."""

import math
import textwrap

import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st
from typer.testing import CliRunner

from seater_bench import expand, parse_scenario
from seater_bench.cli import app
from seater_bench.control.interface import Decision
from seater_bench.control.obstacle_slots import PARKED_KEEP_OUT
from seater_bench.control.rti.coverage import IMPLEMENTED
from seater_bench.errors import SeaterBenchError
from seater_bench.report.sensing_tables import has_sensing, render_sensing, sensing_table
from seater_bench.runs.runs_csv import load_results
from seater_bench.scenario.loading import load_scenario
from seater_bench.scenario.sensing_schema import Lidar, RangeSensing, sensing_refusal
from seater_bench.scenario.spec import count_runs
from seater_bench.scenario.worlds import build_world
from seater_bench.sim.closed_loop import simulate
from seater_bench.sim.sensing import LocalMap, ray_angles, scan_ranges, visible_discs
from tests.helpers import CONFIGS, ROOT, fuzz_settings, one_error_line

# Three discs seen from the origin: A ahead, B hidden behind A, C off to the left.
DISCS = (
    "[{x: 3.0, y: 0.0, diameter_m: 1.0}, {x: 6.0, y: 0.0, diameter_m: 1.0}, "
    "{x: 3.0, y: 3.0, diameter_m: 0.6}]"
)


def sensed_scenario(sensing: str, extra: str = "", max_time: float = 1.0) -> str:
    return (
        textwrap.dedent(
            f"""\
        name: sensed
        grid: {{dt_s: [0.5], horizon: [5]}}
        world:
          generator: disc_list
          discs: {DISCS}
          guidance: none
          sensing: {sensing}
        targets: [[8.0, 2.0, 0.0]]
        stop: {{max_time_s: {max_time}}}
        """
        )
        + extra
    )


class Recorder:
    """A controller that stands still and keeps the obstacle rows of every observation."""

    build_time_s = 0.0

    def __init__(self, speed: float = 0.0):
        self.seen: list[np.ndarray] = []
        self.speed = speed

    def start(self, spec):
        return None

    def compute(self, observation, state):
        self.seen.append(observation.obstacles.copy())
        return Decision(np.array([self.speed, 0.0]), state, 0.0, 0.0)


def shown(sensing: str, extra: str = "", speed: float = 0.0, max_time: float = 1.0):
    """What a Recorder driving straight at `speed` was shown each step, and the run's result."""
    spec = expand(parse_scenario(sensed_scenario(sensing, extra, max_time)))[0]
    recorder = Recorder(speed)
    result = simulate(spec, controller=recorder)
    return recorder.seen, result


# --- the lidar's rays --------------------------------------------------------------------------


def test_each_ray_meets_a_disc_at_its_analytic_distance():
    # A disc of radius 1 at distance 5 ahead: the ray at angle a meets it at
    # 5 cos a - sqrt(1 - 25 sin^2 a), for |sin a| <= 1/5; beyond, it meets nothing.
    angles = np.linspace(-0.3, 0.3, 61)
    ranges = scan_ranges(np.zeros(3), angles, np.array([[5.0, 0.0, 1.0]]))
    inside = np.abs(np.sin(angles)) <= 0.2
    expected = 5.0 * np.cos(angles[inside]) - np.sqrt(1.0 - 25.0 * np.sin(angles[inside]) ** 2)
    np.testing.assert_allclose(ranges[inside], expected, rtol=0, atol=1e-12)
    assert np.isinf(ranges[~inside]).all()
    assert ranges[30] == pytest.approx(4.0)  # straight ahead: 5 - 1


def test_a_ray_stops_at_the_nearest_disc_and_turns_with_the_heading():
    discs = np.array([[4.0, 0.0, 0.5], [2.0, 0.0, 0.5], [0.0, 3.0, 0.5]])
    assert scan_ranges(np.zeros(3), np.zeros(1), discs)[0] == pytest.approx(1.5)
    facing_left = np.array([0.0, 0.0, math.pi / 2])
    assert scan_ranges(facing_left, np.zeros(1), discs)[0] == pytest.approx(2.5)
    # From inside a disc every ray returns 0.
    assert (scan_ranges(np.array([2.0, 0.1, 0.0]), np.linspace(-1, 1, 5), discs) == 0.0).all()


def test_the_field_of_view_spans_its_ends_and_wraps_behind_the_robot():
    lidar = Lidar(kind="lidar", rays=5, fov_deg=180.0)
    np.testing.assert_allclose(ray_angles(lidar), np.linspace(-math.pi / 2, math.pi / 2, 5))
    behind = np.array([[-3.0, 0.0, 0.5]])
    all_round = ray_angles(Lidar(kind="lidar", rays=8, fov_deg=360.0))  # -pi .. pi
    assert scan_ranges(np.zeros(3), all_round, behind)[0] == pytest.approx(2.5)
    assert np.isinf(scan_ranges(np.zeros(3), ray_angles(Lidar(kind="lidar")), behind)).all()


def test_the_vectorised_scan_is_the_brute_force_one_on_random_worlds():
    rng = np.random.default_rng(7)
    for fov in (270.0, 360.0, 20.0):
        angles = ray_angles(Lidar(kind="lidar", rays=181, fov_deg=fov))
        discs = np.column_stack([rng.uniform(-8, 8, (40, 2)), rng.uniform(0.1, 0.6, 40)])
        pose = np.array([*rng.uniform(-1, 1, 2), rng.uniform(-4, 4)])
        brute = np.full(len(angles), np.inf)
        for i, angle in enumerate(angles):
            u = np.array([math.cos(pose[2] + angle), math.sin(pose[2] + angle)])
            for x, y, r in discs:
                f = pose[:2] - (x, y)
                b, q = f @ u, f @ f - r * r
                if q <= 0 or b * b - q >= 0 and -b - math.sqrt(b * b - q) >= 0:
                    brute[i] = min(brute[i], 0.0 if q <= 0 else -b - math.sqrt(b * b - q))
        np.testing.assert_allclose(scan_ranges(pose, angles, discs), brute, rtol=0, atol=1e-9)


# --- the range sensor -----------------------------------------------------------------------


def test_the_range_sensor_sees_within_range_and_not_behind_a_disc():
    discs = np.array([[3.0, 0.0, 0.5], [6.0, 0.0, 0.5], [3.0, 3.0, 0.3]])
    assert visible_discs(np.zeros(2), discs, 10.0).tolist() == [True, False, True]
    assert visible_discs(np.zeros(2), discs, 2.6).tolist() == [True, False, False]  # C: 3.94 m away
    assert visible_discs(np.zeros(2), discs, 2.4).tolist() == [False, False, False]
    # A disc half behind another is seen by its free tangent line.
    half_hidden = np.array([[3.0, 0.0, 0.5], [6.0, 1.2, 0.5]])
    assert visible_discs(np.zeros(2), half_hidden, 10.0).tolist() == [True, True]
    # A disc the robot stands in is seen.
    assert visible_discs(np.array([3.0, 0.2]), discs, 0.1)[0]


def test_the_controller_sees_what_is_in_sight_and_remembers_it():
    seen, result = shown("{kind: range, range_m: 10.0}")
    rows = seen[0]
    assert rows.shape == (3, 3)  # every row stays its disc; the hidden one is parked far away
    assert tuple(rows[1]) == PARKED_KEEP_OUT
    assert rows[0, :2].tolist() == [3.0, 0.0] and rows[2, :2].tolist() == [3.0, 3.0]
    perfect, _ = shown("perfect")
    np.testing.assert_array_equal(perfect[0][[0, 2]], rows[[0, 2]])  # the same keep-outs
    assert len(perfect[0]) == 3 and tuple(perfect[0][1]) != PARKED_KEEP_OUT


def test_the_truth_is_the_whole_world_whatever_the_controller_saw():
    # Driving straight through A and the hidden B: the same contacts and clearance every time.
    judged = [
        shown(sensing, speed=1.0, max_time=8.0)[1].metrics
        for sensing in ("perfect", "{kind: range, range_m: 10.0, memory_s: 0}", "{kind: lidar, memory_s: 0}")
    ]
    assert judged[0]["collision_count"] > 0
    for metrics in judged[1:]:
        assert metrics["collision_count"] == judged[0]["collision_count"]
        assert metrics["min_clearance_m"] == judged[0]["min_clearance_m"]


# --- the lidar's local map --------------------------------------------------------------------


def test_the_local_map_marks_cells_and_gives_their_circumscribed_discs():
    lidar = Lidar(kind="lidar", map_cell_m=0.5, map_size_m=4.0)
    local = LocalMap(lidar)
    local.update(np.array([[0.1, 0.1], [0.2, 0.3], [-0.2, 0.7], [3.0, 0.0]]), np.zeros(2), 0.0)
    radius = 0.5 / math.sqrt(2.0)
    # Two hits in one cell are one disc; the hit 3 m away is outside the 4 m window.
    np.testing.assert_allclose(local.discs(), [[-0.25, 0.75, radius], [0.25, 0.25, radius]])


def test_a_cell_is_forgotten_when_it_leaves_the_window_or_outlives_its_memory():
    remembering = LocalMap(Lidar(kind="lidar", map_cell_m=0.5, map_size_m=4.0))
    forgetting = LocalMap(Lidar(kind="lidar", map_cell_m=0.5, map_size_m=4.0, memory_s=1.0))
    for local in (remembering, forgetting):
        local.update(np.array([[0.1, 0.1]]), np.zeros(2), 0.0)
        local.update(np.array([[1.1, 0.1]]), np.zeros(2), 0.5)
        local.update(np.zeros((0, 2)), np.zeros(2), 1.2)
    assert len(remembering.discs()) == 2
    assert forgetting.discs()[:, :2].tolist() == [[1.25, 0.25]]  # the first cell, 1.2 s old, is gone
    remembering.update(np.zeros((0, 2)), np.array([5.0, 0.0]), 2.0)  # the robot moved 5 m away
    assert len(remembering.discs()) == 0


def test_the_controller_sees_the_lidars_cells_hugging_the_discs_it_can_see():
    seen, _ = shown("{kind: lidar, fov_deg: 360.0, noise_sigma_m: 0.0, map_cell_m: 0.1}")
    rows = seen[-1]
    assert rows.shape == (3, 3)  # as many rows as the controller has: the nearest cells
    spec = expand(parse_scenario(sensed_scenario("lidar")))[0]
    inflation = spec.vehicle.radius_m + spec.safety_margin_m
    np.testing.assert_allclose(rows[:, 2], inflation + 0.1 / math.sqrt(2.0))
    discs = np.array([[3.0, 0.0, 0.5], [6.0, 0.0, 0.5], [3.0, 3.0, 0.3]])
    gaps = np.hypot(rows[:, None, 0] - discs[:, 0], rows[:, None, 1] - discs[:, 1]) - discs[:, 2]
    nearest = gaps.argmin(axis=1)
    assert (np.abs(gaps.min(axis=1)) <= 0.1 / math.sqrt(2.0) + 1e-9).all()  # each cell on a surface
    assert 1 not in nearest  # none on the hidden disc


def test_the_lidar_noise_is_seeded_by_the_run():
    sensing = "{kind: lidar, noise_sigma_m: 0.05, map_cell_m: 0.05}"
    first, _ = shown(sensing)
    again, _ = shown(sensing)
    other, _ = shown(sensing, "noise: {seeds: [3]}\n")
    np.testing.assert_array_equal(np.vstack(first), np.vstack(again))
    assert not np.array_equal(np.vstack(first), np.vstack(other))


# --- perfect knowledge, the C loop, the axis -----------------------------------------------------


def test_perfect_sensing_is_the_run_as_before():
    plain, _ = shown("perfect")
    spec = expand(parse_scenario(sensed_scenario("perfect")))[0]
    assert spec.world.sensing.kind == "perfect"
    assert all(np.array_equal(rows, plain[0]) for rows in plain)  # every disc, every step
    rule = IMPLEMENTED["world.sensing"]  # the C loop has every disc: perfect, and only perfect
    assert rule(spec)
    for sensing in ("range", "lidar"):
        assert not rule(expand(parse_scenario(sensed_scenario(sensing)))[0]), sensing


@pytest.mark.slow
@pytest.mark.parametrize("variant, loop", [("fast", "compiled_rti"), ("fast-none", "compiled_rti+c_loop")])
def test_perfect_sensing_drives_the_committed_worlds_runs_bit_for_bit(variant, loop):
    # The committed runs (computed before sensing existed, or regenerated since): the same
    # commands, in Python (guide waypoints) and in the C loop (no guidance).
    committed = load_results(ROOT / "results" / f"worlds-random-{variant}")
    specs = expand(load_scenario(f"{CONFIGS / 'worlds-random.yaml'}:{variant}"))
    for spec in specs[:2]:  # world 0
        row = committed[
            (committed["world_index"] == spec.world.index)
            & (committed["dt_s"] == spec.dt_s)
            & (committed["horizon"] == spec.horizon)
            & (committed["seed"] == spec.seed)
        ]
        assert len(row) == 1
        metrics = simulate(spec).metrics
        assert metrics["controller_impl"] == loop == row["controller_impl"].iloc[0]
        assert metrics["command_hash"] == row["command_hash"].iloc[0]
        assert metrics["position_error_m"] == row["position_error_m"].iloc[0]


def test_a_sensing_list_is_an_axis_inside_the_world_axis():
    text = sensed_scenario("[perfect, {kind: range, range_m: 4.0}, lidar]").replace(
        "horizon: [5]}", "horizon: [5], world: 2}"
    )
    scenario = parse_scenario(text)
    build_world.cache_clear()
    specs = expand(scenario)
    assert count_runs(scenario) == len(specs) == 6
    kinds = [(s.world.index, s.world.sensing.kind) for s in specs]
    assert kinds == [(w, k) for w in (0, 1) for k in ("perfect", "range", "lidar")]
    assert build_world.cache_info().misses == 2  # each world built once for its sensings
    labels = [s.world.as_metrics()["world_sensing"] for s in specs[:3]]
    assert labels == ["perfect", "range 4 m", "lidar 720x270 deg 30 m sigma 0.001 m"]
    assert len({s.run_id for s in specs}) == 6


def test_the_pass_rate_table_has_a_row_per_cell_and_sensing_in_sweep_order():
    runs = pd.DataFrame(
        {
            "dt_s": [0.2] * 6,
            "horizon": [20] * 6,
            "world_sensing": ["perfect", "lidar", "perfect", "lidar", "perfect", "lidar"],
            "status": ["ok"] * 5 + ["failed"],
            "passed": [True, False, True, True, False, False],
            "fail_reasons": ["", "collision", "", "", "position;not_reached", ""],
            "collision_count": [0, 2, 0, 0, 0, np.nan],
            "time_to_goal_s": [10.0, np.nan, 12.0, 20.0, np.nan, np.nan],
        }
    )
    assert has_sensing(runs) and not has_sensing(runs[runs["world_sensing"] == "lidar"])
    table = sensing_table(runs)
    assert table["sensing"].tolist() == ["perfect", "lidar"]
    assert table["passed_runs"].tolist() == [2, 1] and table["runs"].tolist() == [3, 3]
    assert table["collided"].tolist() == [0, 1]
    assert table["time_to_goal_s"].tolist() == [11.0, 20.0]
    assert table["commonest_failure"].tolist() == ["position 1", "collision 1"]
    text = render_sensing(table, "md")
    assert "| 0.2 | 20 | perfect | 67% (2/3) |" in text


# --- bad input ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "sensing, says",
    [
        ("{kind: lidar, rays: 0}", "rays"),
        ("{kind: range, range_m: 0.1}", "below the robot's radius"),
        ("{kind: lidar, range_min_m: 0.0, range_m: 0.05}", "below the robot's radius"),
        ("{kind: lidar, noise_sigma_m: -0.01}", "noise_sigma_m"),
        ("{kind: lidar, range_min_m: 40.0}", "range_min_m"),
        ("[lidar, lidar]", "again"),
        ("sonar", "kind"),
    ],
)
def test_bad_sensing_is_refused_with_one_line_and_exit_2(tmp_path, sensing, says):
    with pytest.raises(SeaterBenchError, match=says):
        parse_scenario(sensed_scenario(sensing))
    path = tmp_path / "bad.yaml"
    path.write_text(sensed_scenario(sensing))
    one_error_line(CliRunner().invoke(app, ["validate", str(path)]), "world.sensing", says)


def test_sensing_is_refused_where_it_cannot_apply():
    with pytest.raises(SeaterBenchError, match="world.sensing: .*ROS"):
        parse_scenario(sensed_scenario("range", "transport: ros\n"))
    assert "map world" in sensing_refusal(Lidar(kind="lidar"), "map", False, "inprocess")
    assert "static" in sensing_refusal(RangeSensing(kind="range"), "random_discs", True, "inprocess")
    assert sensing_refusal(RangeSensing(kind="range"), "cellular", False, "inprocess") is None
    with pytest.raises(SeaterBenchError, match="sensing"):  # no world: a plain obstacle list is perfect
        parse_scenario("name: s\ngrid: {dt_s: [0.5], horizon: [5]}\ntargets: [[1, 0, 0]]\nsensing: lidar\n")


_NUMBERS = st.one_of(st.integers(-3, 50), st.floats(-1.0, 50.0, allow_nan=False), st.just("x"))
_BLOCKS = st.fixed_dictionaries(
    {"kind": st.sampled_from(["perfect", "range", "lidar", "sonar"])},
    optional={
        "range_m": _NUMBERS,
        "rays": st.one_of(st.integers(-2, 2000), st.just(1.5)),
        "fov_deg": _NUMBERS,
        "noise_sigma_m": _NUMBERS,
        "map_cell_m": st.sampled_from([0.0, 0.01, 0.05, 0.2, -0.1]),
        "map_size_m": _NUMBERS,
        "memory_s": st.one_of(st.none(), _NUMBERS),
    },
)


@pytest.mark.slow
@fuzz_settings(40)
@given(st.one_of(_BLOCKS, st.lists(_BLOCKS, min_size=1, max_size=3), st.sampled_from(["lidar", "range", 3])))
def test_any_sensing_section_loads_as_an_axis_or_is_one_line(section):
    import json

    try:
        scenario = parse_scenario(sensed_scenario(json.dumps(section)))
    except SeaterBenchError as exc:
        assert "\n" not in str(exc) and "sensing" in str(exc)
        return
    blocks = section if isinstance(section, list) else [section]
    specs = expand(scenario)
    assert count_runs(scenario) == len(specs) == len(blocks)
    labels = [spec.world.as_metrics()["world_sensing"] for spec in specs]
    assert len(set(labels)) == len(labels)  # distinct blocks, distinct table rows
    for spec, block in zip(specs, blocks, strict=True):
        kind = block if isinstance(block, str) else block["kind"]
        assert spec.world.sensing.kind == kind
        reach = getattr(spec.world.sensing, "range_m", math.inf)
        assert reach >= spec.vehicle.radius_m
        assert isinstance(spec.world.as_metrics()["world_sensing"], str)
