"""controller.max_obstacles: the K obstacles nearest to the predicted path, on every solver."""

import csv
from pathlib import Path

import numpy as np
import pytest

from seater_bench import SeaterBenchError, expand, load_scenario, parse_scenario
from seater_bench.control.factory import build_controller
from seater_bench.control.guesses import keep_outs, shifted
from seater_bench.control.model import euler_step
from seater_bench.control.nmpc_policy import NMPC
from seater_bench.control.obstacle_slots import (
    EMPTY_SLOT,
    PARKED_KEEP_OUT,
    assign_slots,
    nearest,
    predicted_path,
    slot_keep_outs,
)
from seater_bench.control.ocp import Structure
from seater_bench.control.protocol import StepProblem
from seater_bench.sim.closed_loop import simulate
from tests.helpers import MINIMAL_YAML, MS, SQP_CONVERGED, cluttered, spec_with

ROOT = Path(__file__).resolve().parent.parent
LINE = np.array([(0.0, 0.0), (2.0, 0.0)])


def test_the_nearest_to_the_path_are_chosen_by_their_edge_ties_to_the_lower_index():
    obstacles = np.array(
        [
            (5.0, 5.0, 0.1),  # far
            (1.0, 0.1, 0.2),  # on the line: -0.1
            (0.5, -1.0, 0.5),  # 0.5
            (1.5, 1.5, 1.45),  # centre 1.5 away, but its edge 0.05 from the line
            (1.0, -0.1, 0.2),  # -0.1: ties with obstacle 1
        ]
    )
    assert list(nearest(obstacles, LINE, 3)) == [1, 4, 3]
    assert list(nearest(obstacles, LINE, 10)) == [1, 4, 3, 2, 0]
    assert list(nearest(obstacles[:0], LINE, 3)) == []


def test_an_obstacle_still_chosen_keeps_its_slot_and_newcomers_fill_the_free_ones():
    assert list(assign_slots(np.array([3, 7, EMPTY_SLOT]), np.array([7, 2, 5]))) == [2, 7, 5]
    assert list(assign_slots(np.array([3, 7, 1]), np.array([1, 3]))) == [3, EMPTY_SLOT, 1]


def test_an_empty_slot_is_parked_where_its_constraint_holds_everywhere():
    obstacles = np.array([(1.0, 0.0, 0.3), (2.0, 0.0, 0.3)])
    parameters = slot_keep_outs(obstacles, np.array([1, EMPTY_SLOT, 0]))
    np.testing.assert_array_equal(parameters, [obstacles[1], PARKED_KEEP_OUT, obstacles[0]])
    assert PARKED_KEEP_OUT[2] == 0.0 and min(PARKED_KEEP_OUT[:2]) >= 1e3


def test_the_predicted_path_is_the_line_to_the_target_then_the_shifted_plan_rolled_out():
    measured, target = np.array([0.1, 0.2, 0.3]), np.array([1.5, 0.0, 0.0])
    np.testing.assert_array_equal(predicted_path(measured, None, target, 0.5), [(0.1, 0.2), (1.5, 0.0)])
    plan = np.random.default_rng(0).uniform(-0.5, 0.5, (6, 2))
    states = [measured]
    for control in shifted(plan):
        states.append(euler_step(states[-1], control, 0.5))
    np.testing.assert_allclose(
        predicted_path(measured, plan, target, 0.5), np.array(states)[:, :2], atol=1e-15
    )


def test_the_structure_has_k_slots_whatever_the_number_of_obstacles():
    spec = spec_with({"max_obstacles": 5}, obstacles=True)
    assert Structure.of(spec).n_obstacles == 5
    assert Structure.of(spec_with({}, obstacles=True)).n_obstacles == 3


def test_max_obstacles_must_be_a_positive_integer():
    with pytest.raises(SeaterBenchError, match=r"controller\.max_obstacles"):
        parse_scenario(MINIMAL_YAML + "controller: {max_obstacles: 0}\n")


def test_the_committed_table1_has_the_run_ids_of_today_and_max_obstacles_is_in_them():
    with open(ROOT / "results" / "table1" / "runs.csv", newline="") as file:
        recorded = {row["run_id"] for row in csv.DictReader(file)}
    expanded = {spec.run_id for spec in expand(load_scenario(ROOT / "configs" / "table1.yaml"))}
    assert len(recorded) == 300 and expanded == recorded
    one = expand(load_scenario(ROOT / "configs" / "table1.yaml"))[0]
    with_k = one.model_copy(update={"controller": one.controller.model_copy(update={"max_obstacles": 8})})
    assert with_k.run_id != one.run_id


COMPILED = {"solver": "sqp_gn", "qp_solver": "daqp", "jit": True}


@pytest.mark.parametrize(
    "variant",
    [
        pytest.param({}, id="ss-ipopt"),
        pytest.param(MS, id="ms-ipopt"),
        pytest.param({**MS, "solver": "fatrop"}, id="ms-fatrop", marks=pytest.mark.slow),
        pytest.param(SQP_CONVERGED, id="ss-gn-sqp"),
        pytest.param(
            {**MS, **SQP_CONVERGED, "qp_solver": "hpipm"}, id="ms-gn-sqp-hpipm", marks=pytest.mark.slow
        ),
        pytest.param(COMPILED, id="compiled-rti", marks=pytest.mark.slow),
    ],
)
def test_the_optimum_with_every_obstacle_is_the_optimum_with_k_slots_on_every_solver(
    variant, tmp_path, monkeypatch
):
    # The three paper obstacles in five slots, two parked: their constraints are inactive, so
    # from the optimum of the full NLP each solver stays there. (From a cold start an interior
    # point method may take another path through this nonconvex problem with the extra
    # constraints, and end on the other side of an obstacle: no test of the slots.)
    monkeypatch.setenv("SEATER_BENCH_CACHE_DIR", str(tmp_path))
    every = spec_with(variant, obstacles=True)
    slotted = spec_with({**variant, "max_obstacles": 5}, obstacles=True)
    start, target, obstacles = np.array([0.2, -0.1, 0.3]), np.array(every.target), keep_outs(every)
    full = build_controller(Structure.of(every))
    optimum = full.solve(StepProblem(start, target, obstacles, every.vehicle, None)).controls
    seen = slot_keep_outs(obstacles, np.array([2, EMPTY_SLOT, 0, 1, EMPTY_SLOT]))
    plans = [
        full.solve(StepProblem(start, target, obstacles, every.vehicle, optimum)),
        build_controller(Structure.of(slotted)).solve(
            StepProblem(start, target, seen, every.vehicle, optimum)
        ),
    ]
    assert plans[0].success and plans[1].success
    # HPIPM's default tolerances leave u_{N-1} (seen only by x_N's keep-outs) ~1e-4 from either.
    tolerance = 1e-3 if variant.get("qp_solver") == "hpipm" else 1e-6
    np.testing.assert_allclose(plans[1].controls, plans[0].controls, rtol=0, atol=tolerance)


class Recording:
    """The cached controller of a spec, recording what each solve was given."""

    def __init__(self, spec):
        self.inner = build_controller(Structure.of(spec))
        self.build_time_s, self.calls = 0.0, []

    def solve(self, problem):
        self.calls.append((np.array(problem.measured), np.array(problem.obstacles), problem.initial_guess))
        return self.inner.solve(problem)


def test_each_solve_sees_the_k_obstacles_nearest_its_predicted_path():
    spec = cluttered({"solver": "sqp_gn", "qp_solver": "daqp", "max_obstacles": 4})
    recording = Recording(spec)
    result = simulate(spec, controller=NMPC(recording))
    every, target = keep_outs(spec), np.array(spec.target)
    steps = result.metrics["steps"]
    assert len(every) > 20 and steps > 5
    for k, (measured, seen, guess) in enumerate(recording.calls[:steps]):
        assert seen.shape == (4, 3)
        # The initial guess is the shifted previous plan: the predicted path is its rollout.
        path = [measured]
        for control in guess:
            path.append(euler_step(path[-1], control, spec.dt_s))
        path = np.array(path)[:, :2] if k else np.array([measured[:2], target[:2]])
        nearest_four = {tuple(row) for row in every[nearest(every, path, 4)]}
        assert {tuple(row) for row in seen} == nearest_four, k
    # The metrics know every obstacle, not only the four.
    clearances = [
        name for name in result.metrics if name.startswith("obstacle_") and name.endswith("_clearance_m")
    ]
    assert len(clearances) == len(every)
