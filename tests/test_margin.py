"""The slowdown margin (analysis/margin.py): bisection, monotonicity in dt, cached probes, CLI."""

import math
import time
from dataclasses import replace

import numpy as np
import pytest
from typer.testing import CliRunner

from seater_bench import parse_scenario
from seater_bench.analysis.cells import CELL_PASS_RATE, CellRule
from seater_bench.analysis.margin import (
    DEFAULT_TOLERANCE,
    CellMargin,
    cell_margins,
    cells_of,
    check_points,
    margin_rows,
    probe_value,
    slowed,
    sweep_runner,
)
from seater_bench.cli import app
from seater_bench.control.nmpc_policy import NMPC
from seater_bench.control.protocol import Plan, StepProblem
from seater_bench.runs.executors import local_pool
from seater_bench.sim.closed_loop import simulate
from tests.helpers import MINIMAL_YAML, committed_runs, write

CPU_S = 2e-3  # what the fake controller reports per solve


class StraightLine:
    """Drives straight at the target with v = clip(2 (x_target - x)); reports CPU_S per solve."""

    build_time_s = 0.0

    def solve(self, problem):
        v = float(np.clip(2.0 * (problem.target[0] - problem.measured[0]), -0.6, 0.6))
        return Plan(np.tile([v, 0.0], (3, 1)), 0.0, True, "ok", 1, CPU_S, cpu_time_s=CPU_S)


def fake_runner(specs):
    return {spec.run_id: simulate(spec, controller=NMPC(StraightLine())).metrics["passed"] for spec in specs}


def scenario(cells: str, loop: str = ""):
    text = MINIMAL_YAML.replace("  dt_s: [0.5]\n  horizon: [10]\n", f"  cases: [{cells}]\n")
    return parse_scenario(text.replace("[1.5, 0.0, 0.0]", "[1.0, 0.0, 0.0]") + loop)


def test_probe_values_bisect_in_log_s():
    assert probe_value(1.0, 64.0) == 8.0 and probe_value(8.0, 64.0) == pytest.approx(22.63)


def test_margin_of_the_fake_controller_is_the_deadline_and_grows_with_dt():
    # Same horizon time N dt = 1 s. The deadline rule fails once s CPU_S >= dt: the margin
    # brackets dt / CPU_S (capped at 64), so a larger dt never lowers it.
    cells = scenario(
        "{dt_s: 0.02, horizon: 50}, {dt_s: 0.05, horizon: 20}, "
        "{dt_s: 0.1, horizon: 10}, {dt_s: 0.2, horizon: 5}"
    )
    margins = cell_margins(cells_of(cells), fake_runner, tolerance=0.05)
    assert [m.dt_s for m in margins] == [0.02, 0.05, 0.1, 0.2]
    values = [m.margin for m in margins]
    assert values == sorted(values) and values[0] >= 1.0
    for m in margins:
        deadline = m.dt_s / CPU_S
        if deadline >= 64:
            assert m.margin == 64.0 and math.isinf(m.above) and m.label == ">=64x"
        else:
            assert m.margin < deadline <= m.above <= m.margin * 1.05 + 1e-9


def test_without_the_deadline_the_loop_itself_sets_the_margin():
    cells = scenario("{dt_s: 0.05, horizon: 20}", "loop: {judge_deadline: false}\n")
    (margin,) = cell_margins(cells_of(cells), fake_runner, tolerance=0.05)
    spec = cells_of(cells)[(0.05, 20)][0]
    # The bracket is what the loop does: passes at the margin, fails just above it.
    assert simulate(slowed(spec, margin.margin), controller=NMPC(StraightLine())).metrics["passed"]
    if not math.isinf(margin.above):
        assert not simulate(slowed(spec, margin.above), controller=NMPC(StraightLine())).metrics["passed"]


def test_a_cell_that_fails_at_s_1_has_no_margin():
    cells = scenario("{dt_s: 0.001, horizon: 10}")  # 2 ms solves miss a 1 ms deadline
    (margin,) = cell_margins(cells_of(cells), fake_runner)
    assert margin == CellMargin(0.001, 10, 1, 0.0, 1.0, 1) and margin.label == "<1x"


def seed_runner(specs):
    """Run `seed` passes while its slowdown is below 2 (seed + 1): fewer pass as s grows."""
    return {spec.run_id: spec.loop.slowdown < 2.0 * (spec.seed + 1) for spec in specs}


def passing_at(s: float, runs: int) -> int:
    return sum(s < 2.0 * (seed + 1) for seed in range(runs))


def test_pass_rate_rule_bisects_on_the_wilson_lower_bound():
    cells = cells_of(scenario("{dt_s: 0.5, horizon: 5}", "noise: {seeds: 10}\n"))
    (default,) = cell_margins(cells, seed_runner, tolerance=0.01)
    (wilson,) = cell_margins(cells, seed_runner, tolerance=0.01, rule=CellRule(0.5))
    # Half of 10 runs pass below s = 12; a Wilson bound >= 0.5 needs 9 of 10 (8 give 0.49): s < 4.
    assert passing_at(default.margin, 10) >= CELL_PASS_RATE * 10 > passing_at(default.above, 10)
    assert passing_at(wilson.margin, 10) == 9 and passing_at(wilson.above, 10) == 8
    assert 3.9 < wilson.margin < 4.0 <= wilson.above and 11.8 < default.margin < 12.0
    (row,) = margin_rows([wilson])
    assert row["cell_rule"] == CellRule(0.5).label and "Wilson" in row["cell_rule"]
    assert margin_rows([default])[0]["cell_rule"] == CellRule().label


def test_cell_rule_default_is_the_tables_and_wilson_needs_more_runs():
    assert CellRule().passes(5, 10) and not CellRule().passes(4, 10) and not CellRule().passes(0, 0)
    # One passing run: the cell rule passes it, its Wilson bound (0.21) does not reach 0.5.
    assert CellRule().passes(1, 1) and not CellRule(0.5).passes(1, 1) and CellRule(0.2).passes(1, 1)


def test_margin_rule_is_printed_and_pass_rate_out_of_range_is_exit_2(tmp_path):
    config = write(tmp_path, "ok.yaml", MINIMAL_YAML)
    for bad in ("0", "1"):
        result = CliRunner().invoke(app, ["margin", str(config), "--pass-rate", bad])
        assert result.exit_code == 2 and "--pass-rate" in result.output
        assert "Traceback" not in result.output


def test_prediction_table_states_the_cell_rule():
    from seater_bench.analysis.calibrate import predicted_rows, prediction_markdown

    rows = [{k: str(v) for k, v in row.items()} for row in margin_rows([CellMargin(0.1, 5, 12, 2.0, 2.5, 4)])]
    text = prediction_markdown(predicted_rows(rows, 1.5), "robot", 1.5, "paper")
    assert CellRule().label in text
    del rows[0]["cell_rule"]  # a margin.csv from before the column: the cell rule
    assert CellRule().label in prediction_markdown(predicted_rows(rows, 1.5), "robot", 1.5, "paper")


def test_check_points_lie_one_bisection_step_beyond_the_bracket():
    assert check_points(CellMargin(0.1, 5, 12, 22.6, 25.8, 5, 0.25)) == (18.08, 32.25)
    # A bracket ending at 64 is checked beyond 64, not at its own edge.
    assert check_points(CellMargin(0.5, 15, 12, 56.2, 64.0, 4, 0.25)) == (44.96, 80.0)
    assert check_points(CellMargin(0.5, 5, 12, 64.0, math.inf, 2, 0.25)) == (51.2, None)
    assert check_points(CellMargin(0.1, 5, 12, 0.0, 1.0, 1, 0.1)) == (None, 1.0)
    assert check_points(CellMargin(0.1, 5, 12, 1.0, 1.2, 3, 0.1)) == (1.0, 1.32)
    # Every check point is a valid run.
    spec = cells_of(scenario("{dt_s: 0.5, horizon: 5}"))[(0.5, 5)][0]
    assert type(spec).model_validate(slowed(spec, 80.0).model_dump()).loop.slowdown == 80.0


def test_margin_csv_says_its_tolerance_and_the_cli_default_is_the_librarys():
    import inspect

    from seater_bench.cli.margin import margin

    (row,) = margin_rows([CellMargin(0.1, 5, 12, 22.6, 25.8, 5, 0.25)])
    assert row["tolerance"] == 0.25 and row["label"] == "22.6x"
    assert inspect.signature(margin).parameters["tolerance"].default == DEFAULT_TOLERANCE


def test_probes_are_cached_runs_of_the_sweep_engine(tmp_path):
    cells = cells_of(scenario("{dt_s: 0.5, horizon: 5}"))
    runner = sweep_runner(tmp_path / "probes", local_pool(1))
    first = cell_margins(cells, runner, tolerance=0.5)
    runs = committed_runs(tmp_path / "probes")
    assert runs == first[0].probes >= 2
    assert cell_margins(cells, runner, tolerance=0.5) == first  # every probe reused
    assert committed_runs(tmp_path / "probes") == runs
    runner.close()
    # The HTML report of the probes' folder shows the heatmap that `margin` leaves there.
    from seater_bench.report.margin_plot import plot_margins
    from seater_bench.report.sweep_data import load_sweep

    plot_margins(first, tmp_path / "probes" / "margin.png")
    captions = [figure.caption for figure in load_sweep(tmp_path / "probes").figures]
    assert any("slowdown margin" in caption for caption in captions)


@pytest.mark.parametrize(
    "args, expected",
    [
        (["missing.yaml"], "missing.yaml"),
        (["BAD", "--tolerance", "0"], "tolerance"),
        (["BAD"], "loop"),
    ],
)
def test_margin_bad_input_is_one_line_and_exit_2(tmp_path, args, expected):
    bad = write(tmp_path, "bad.yaml", MINIMAL_YAML + "loop: {compute_delay: sometimes}\n")
    args = [str(bad) if a == "BAD" else a for a in args]
    result = CliRunner().invoke(app, ["margin", *args, "--out", str(tmp_path / "out")])
    assert result.exit_code == 2
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert expected in result.output and len(lines) <= 3 and "Traceback" not in result.output


def test_the_emulated_slower_computer_really_computes_s_times():
    from seater_bench.control.slowed import SlowedController

    class Counting(StraightLine):
        calls = 0

        def solve(self, problem):
            self.calls += 1
            started = time.thread_time()
            while time.thread_time() - started < 1e-3:  # 1 ms of real CPU work per solve
                pass
            plan = super().solve(problem)
            return replace(plan, cpu_time_s=time.thread_time() - started)

    inner = Counting()
    slow = SlowedController(inner, 2.5)
    plan = slow.solve(StepProblem(np.zeros(3), np.array([1.0, 0.0, 0.0]), np.zeros((0, 3)), None))
    assert inner.calls == 2 and plan.iterations == 2
    assert plan.cpu_time_s >= 2.5e-3 and plan.solve_time_s >= plan.cpu_time_s * 0.9
    assert plan.controls[0, 0] == pytest.approx(0.6)  # the last solve's plan is applied
    with pytest.raises(ValueError):
        SlowedController(inner, 0.5)
