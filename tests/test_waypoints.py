import math
import textwrap

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from seater_bench import SeaterBenchError, expand, load_scenario, parse_scenario
from seater_bench.cli import app
from seater_bench.runs.executors import local_pool
from seater_bench.runs.store import ResultStore
from seater_bench.runs.sweep import run_sweep
from seater_bench.scenario.metric_registry import TIMING_METRICS
from seater_bench.sim.closed_loop import next_waypoint, simulate
from seater_bench.sim.metrics import planned_path, trajectory_errors
from tests.helpers import CONFIGS, MINIMAL_YAML, ROOT

# A short L-shaped path with a quarter turn on the spot: about 10 s of simulated time.
SHORT_PATH = textwrap.dedent(
    """\
    name: short-path
    paper_table: 3
    grid:
      cases: [{dt_s: 0.5, horizon: 10}]
    start: [0.0, 0.0, 0.0]
    waypoints:
      - [1.0, 0.0, 0.0]
      - [1.0, 0.0, 1.57]
      - [1.0, 1.0, 1.57]
    noise: {control_rel: 0.15, localisation_sigma_m: 0.04, seeds: [0, 1]}
    stop: {max_time_s: 30.0}
    """
)


def short_path(plant: str = "") -> list:
    return expand(parse_scenario(SHORT_PATH + plant, "short.yaml"))


def test_trajectory_errors_by_hand():
    planned = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]])
    samples = np.array([[0.0, 0.1], [1.0, -0.2], [2.5, 1.0], [2.0, 2.0]])
    np.testing.assert_allclose(trajectory_errors(samples, planned), [0.1, 0.2, 0.5, 0.0])


def test_a_waypoint_scenario_expands_to_one_run_per_seed_with_the_last_waypoint_as_goal():
    specs = short_path()
    assert [s.seed for s in specs] == [0, 1]
    spec = specs[0]
    assert spec.target == (1.0, 1.0, 1.57) and spec.is_waypoint_run
    np.testing.assert_array_equal(planned_path(spec), [[0, 0], [1, 0], [1, 0], [1, 1]])
    assert spec.run_id != spec.model_copy(update={"waypoints": spec.waypoints[1:]}).run_id


def test_switching_rule():
    spec = short_path()[0]  # acceptance 0.2 m and 0.3 rad by default
    assert next_waypoint(0, np.array([0.75, 0.0, 0.0]), spec) == 0  # 0.25 m short
    # Within 0.2 m, heading ok: waypoint 0 is passed; waypoint 1 at the same place wants 1.57 rad.
    assert next_waypoint(0, np.array([0.81, 0.0, 0.0]), spec) == 1
    assert next_waypoint(0, np.array([0.9, 0.0, 0.5]), spec) == 0  # heading 0.5 rad off
    assert next_waypoint(1, np.array([1.0, 0.0, 1.4]), spec) == 2  # turned on the spot
    # The last waypoint is the goal: never passed, however close.
    assert next_waypoint(2, np.array([1.0, 1.0, 1.57]), spec) == 2


def test_targets_or_waypoints_not_both():
    with pytest.raises(SeaterBenchError, match=r"bad.yaml:6: targets: give either targets or waypoints"):
        parse_scenario(MINIMAL_YAML + "waypoints: [[1.0, 1.0, 0.0]]\n", "bad.yaml")
    covered = SHORT_PATH + "obstacles: [{x: 1.0, y: 1.0, diameter_m: 0.2}]\n"
    with pytest.raises(SeaterBenchError, match=r"obstacles\[0\]: .* overlaps the vehicle at waypoints\[2\]"):
        parse_scenario(covered, "bad.yaml")


@pytest.mark.parametrize(
    "plant",
    ["", pytest.param("plant: {type: mujoco, localisation: odometry}\n", marks=pytest.mark.mujoco)],
)
def test_a_waypoint_run_completes_on_each_plant(plant):
    spec = short_path(plant)[0]
    result = simulate(spec)
    m = result.metrics
    assert m["reached"] and m["waypoints_reached"] == 3 and m["passed"], m
    assert (
        m["position_error_m"] < 0.2 and 0 < m["avg_trajectory_error_m"] <= m["max_trajectory_error_m"] < 0.3
    )
    steered = result.trajectory.waypoint_index
    assert steered[0] == 0 and steered[-1] == 2 and np.all(np.diff(steered) >= 0)
    if plant:
        assert "odometry_drift_final_m" in m
        assert not np.array_equal(result.trajectory.odometry_states, result.trajectory.true_states)


@pytest.mark.slow
def test_kinematic_results_of_committed_sweeps_are_unchanged():
    # The plant interface and waypoint support must not move a bit of an existing result: two
    # committed runs of Table 2 (dt 0.5, N 20) are simulated again and compared exactly.
    committed = pd.read_csv(ROOT / "results/obstacles/runs.csv").set_index("run_id")
    specs = [s for s in expand(load_scenario(CONFIGS / "obstacles.yaml")) if (s.dt_s, s.horizon) == (0.5, 20)]
    assert all(spec.run_id in committed.index for spec in specs)  # the run ids are unchanged too
    for spec in specs[:2]:
        metrics, row = simulate(spec).metrics, committed.loc[spec.run_id]
        for name, value in metrics.items():
            if name in TIMING_METRICS or name in ("passed", "fail_reasons"):  # real_time is timing
                continue
            if name not in row.index:  # a metric added since the results were committed
                continue
            missing = value == "" or (isinstance(value, float) and math.isnan(value))  # CSV: empty
            assert (missing and pd.isna(row[name])) or value == row[name], name


@pytest.mark.mujoco
@pytest.mark.slow
def test_mujoco_sweeps_are_identical_on_one_and_two_workers(tmp_path):
    specs = short_path("plant: {type: mujoco, localisation: odometry}\n")
    for workers in (1, 2):
        run_sweep(specs, ResultStore(tmp_path / str(workers)), local_pool(workers), max_in_flight=workers)
    for spec in specs:
        one = ResultStore(tmp_path / "1").load_trajectory(spec.run_id)
        two = ResultStore(tmp_path / "2").load_trajectory(spec.run_id)
        for name in ("true_states", "odometry_states", "measured_states", "applied"):
            np.testing.assert_array_equal(one[name], two[name], err_msg=name)


@pytest.mark.slow
def test_sweep_table_and_plot_of_a_waypoint_scenario(tmp_path):
    config = tmp_path / "short.yaml"
    config.write_text(SHORT_PATH)
    out = tmp_path / "results"
    runner = CliRunner()
    result = runner.invoke(app, ["sweep", str(config), "--out", str(out), "--workers", "1"])
    assert result.exit_code == 0, result.output
    result = runner.invoke(app, ["table", str(out)])
    assert result.exit_code == 0, result.output
    assert "| Average |" in result.output and "Maximum Trajectory Error (m) — ours (paper)" in result.output
    assert "(0.075)" in result.output  # the paper's Table 3 average position error, beside ours
    result = runner.invoke(app, ["table", str(out), "--paper", "2"])
    assert result.exit_code == 2 and "expected 3 or 4" in result.stderr
    result = runner.invoke(app, ["plot", str(out)])
    assert result.exit_code == 0, result.output
    png = out / "plots" / "paths-dt0.5-N10.png"
    assert png.read_bytes()[:4] == b"\x89PNG" and not (out / "plots" / "heatmaps.png").exists()
