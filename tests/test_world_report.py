"""A worlds sweep in the tables and the report: the difficulty score and its
orientation, the pass rate per difficulty quintile with Wilson bounds, means that say how many
runs they cover, and one real small worlds sweep through `seater-bench table` and `report`."""

import base64
import io
import math
import re
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from seater_bench.cli import app
from seater_bench.report.world_tables import (
    DIFFICULTY_METRICS,
    has_worlds,
    quintile_table,
    reference_cell,
    render_quintiles,
    series_cells,
    world_scores,
)

runner = CliRunner()
CONFIGS = Path(__file__).resolve().parent.parent / "configs"
Z = 1.959963984540054


def _wilson(k: int, n: int) -> tuple[float, float]:
    """docs/report.md's formula, written out again here."""
    p = k / n
    centre = p + Z * Z / (2 * n)
    half = Z * math.sqrt(p * (1 - p) / n + Z * Z / (4 * n * n))
    return (centre - half) / (1 + Z * Z / n), (centre + half) / (1 + Z * Z / n)


def _world(index: int) -> dict:
    """World `index` of ten, each harder than the one before on every metric."""
    return {
        "world_index": index,
        "world_generator": "random_discs",
        "world_closest_obstacle_m": 2.0 - 0.1 * index,
        "world_average_visibility_m": 5.0 - 0.3 * index,
        "world_dispersion": 1.0 + 0.2 * index,
        "world_characteristic_dimension_m": 3.0 - 0.2 * index,
        "world_tortuosity": 1.0 + 0.05 * index,
    }


# Passes per quintile of the (0.5, 20) cell: worlds 2q and 2q + 1, two seeds each.
PASSES = {1: 4, 2: 3, 3: 2, 4: 1, 5: 0}


def _runs() -> pd.DataFrame:
    """Two cells on ten worlds, two seeds each. In the (0.5, 20) cell, quintile q passes
    PASSES[q] of its 4 runs, and world 9, seed 1 failed (status error: no metrics)."""
    rows = []
    for dt, horizon in ((0.5, 20), (0.2, 10)):
        for index in range(10):
            quintile = index // 2 + 1
            for seed in (0, 1):
                position = 2 * (index % 2) + seed  # 0..3 within its quintile
                passed = position < PASSES[quintile] if dt == 0.5 else True
                row = {
                    "run_id": f"{dt}-{horizon}-{index}-{seed}",
                    "scenario": "w",
                    "dt_s": dt,
                    "horizon": horizon,
                    "target_index": 0,
                    "seed": seed,
                    "status": "ok",
                    "passed": passed,
                    "fail_reasons": "" if passed else "not_reached",
                    "position_error_m": 0.1 * (position + 1),
                    "time_to_goal_s": 20.0 + position if passed else math.nan,
                    "spl": 0.9 if passed else 0.0,
                    "barn_score": 0.4 if passed else 0.0,
                    **_world(index),
                }
                if dt == 0.5 and index == 9 and seed == 1:
                    row.update(status="error", passed=math.nan, position_error_m=math.nan, spl=math.nan)
                    row.update(barn_score=math.nan, time_to_goal_s=math.nan, fail_reasons="")
                rows.append(row)
    return pd.DataFrame(rows)


def test_score_is_the_mean_percentile_rank_and_quintiles_split_the_worlds():
    scores = world_scores(_runs())
    assert list(scores["world_index"]) == list(range(10))  # easiest first
    assert scores["difficulty"].tolist() == pytest.approx([i / 9 for i in range(10)], abs=1e-12)
    assert list(scores["quintile"]) == [1, 1, 2, 2, 3, 3, 4, 4, 5, 5]


@pytest.mark.parametrize(("metric", "larger_is_harder"), list(DIFFICULTY_METRICS.items()))
def test_each_metric_counts_in_its_harder_direction(metric, larger_is_harder):
    """Two worlds equal but in one metric: the one harder on it scores 0.6, the other 0.4 (a tie
    on the other four is rank 0.5 each)."""
    base = {**_world(0), "target_index": 0}
    changed = {**base, "world_index": 1, metric: base[metric] * 1.5}
    scores = world_scores(pd.DataFrame([base, changed])).set_index("world_index")["difficulty"]
    harder, easier = (1, 0) if larger_is_harder else (0, 1)
    assert scores[harder] == pytest.approx(0.6) and scores[easier] == pytest.approx(0.4)
    assert DIFFICULTY_METRICS == {
        "world_closest_obstacle_m": False,
        "world_average_visibility_m": False,
        "world_dispersion": True,
        "world_characteristic_dimension_m": False,
        "world_tortuosity": True,
    }


def test_quintile_pass_rates_have_their_wilson_bounds():
    table = quintile_table(_runs())
    cell = table[(table["dt_s"] == 0.5) & (table["horizon"] == 20)].set_index("quintile")
    assert list(cell.index) == [1, 2, 3, 4, 5]
    assert cell["runs"].tolist() == [4] * 5 and cell["worlds"].tolist() == [2] * 5
    assert cell["passed_runs"].tolist() == [4, 3, 2, 1, 0]
    assert cell["pass_rate"].tolist() == [1.0, 0.75, 0.5, 0.25, 0.0]
    for quintile, passes in PASSES.items():
        low, high = _wilson(passes, 4)
        assert cell.loc[quintile, "pass_rate_ci_low"] == pytest.approx(max(0.0, low), abs=1e-12)
        assert cell.loc[quintile, "pass_rate_ci_high"] == pytest.approx(min(1.0, high), abs=1e-12)
    # docs/report.md: 2 of 4 gives [0.150, 0.850]; k = 0 and k = n are exact.
    assert (
        round(cell.loc[3, "pass_rate_ci_low"], 3) == 0.150
        and round(cell.loc[3, "pass_rate_ci_high"], 3) == 0.850
    )
    assert cell.loc[5, "pass_rate_ci_low"] == 0.0 and cell.loc[1, "pass_rate_ci_high"] == 1.0
    assert cell["difficulty_low"].tolist() == pytest.approx([0, 2 / 9, 4 / 9, 6 / 9, 8 / 9])
    assert cell["difficulty_high"].tolist() == pytest.approx([1 / 9, 3 / 9, 5 / 9, 7 / 9, 1])
    other = table[table["dt_s"] == 0.2]
    assert other["pass_rate"].tolist() == [1.0] * 5


def test_means_say_how_many_runs_they_cover_failed_runs_included():
    table = quintile_table(_runs())
    cell = table[table["dt_s"] == 0.5].set_index("quintile")
    # Quintile 5: one of its 4 runs failed, so 3 position errors (0.1, 0.2, 0.3) of 4 runs.
    assert cell.loc[5, "failed_runs"] == 1 and cell.loc[5, "position_error_m_valid"] == 3
    assert cell.loc[5, "position_error_m"] == pytest.approx(0.2)
    # Time to goal only of the runs that reached it: quintile 2 passes positions 0, 1, 2.
    assert cell.loc[2, "time_to_goal_s_valid"] == 3 and cell.loc[2, "time_to_goal_s"] == pytest.approx(21.0)
    assert cell.loc[5, "time_to_goal_s_valid"] == 0 and math.isnan(cell.loc[5, "time_to_goal_s"])
    assert cell.loc[5, "spl_valid"] == 3 and cell.loc[5, "barn_score"] == 0.0
    text = render_quintiles(table, "md")
    q5 = next(line for line in text.splitlines() if line.startswith("| 0.5 | 20 | Q5 (hardest)"))
    assert "0% (0/4)" in q5 and "0.200 (3/4)" in q5 and "— (0/4)" in q5 and "0%–49%" in q5
    assert "(n valid / n runs)" in text
    csv = pd.read_csv(io.StringIO(render_quintiles(table, "csv")))
    assert len(csv) == 10 and {"pass_rate_ci_low", "spl_valid", "difficulty_high"} <= set(csv)
    assert render_quintiles(table, "tex").count(r"\\") == 11  # header and 10 rows


def test_fewer_worlds_than_quintiles_make_fewer_groups():
    runs = _runs()
    scores = world_scores(runs[runs["world_index"] < 3])
    assert list(scores["quintile"]) == [1, 2, 3]
    assert scores["difficulty"].tolist() == pytest.approx([0, 0.5, 1])
    assert not has_worlds(runs.drop(columns=["world_index"])) and has_worlds(runs)


def test_reference_and_series_cells():
    grid = [(dt, n) for dt in (0.1, 0.2, 0.5) for n in (10, 20)]
    assert reference_cell(grid) == (0.5, 20) and series_cells(grid) == sorted(grid)
    wide = [(dt, n) for dt in (0.1, 0.2, 0.5) for n in (5, 10, 25)]
    assert reference_cell(wide) == (0.5, 25) and series_cells(wide) == [(0.5, 5), (0.5, 25)]


# --- one real small worlds sweep through the CLI -----------------------------------------------

FAST = (
    "controller: {transcription: single_shooting, Q: [1.0, 5.0, 0.1], R: [0.5, 0.05], solver: sqp_gn,\n"
    "  qp_solver: daqp, sqp_max_iter: 1, jit: true, warm_start: true, warm_start_duals: true,\n"
    "  max_obstacles: 8}\n"
)


@pytest.fixture(scope="module")
def worlds_sweep(tmp_path_factory):
    """Five random-disc worlds, ΔT 0.5 × N 10 and 20, one seed, the fast controller."""
    import yaml

    from seater_bench.scenario.loading import compose_file

    root = tmp_path_factory.mktemp("worlds")
    scenario = compose_file(CONFIGS / "worlds-random.yaml").data  # its extends: merged in
    # Whatever grid and controller the committed config has: this one's are the test's.
    scenario["controller"] = yaml.safe_load(FAST)["controller"]
    scenario["grid"] = {"dt_s": [0.5], "horizon": [10, 20], "world": 5}
    config = root / "w.yaml"
    config.write_text(yaml.safe_dump(scenario, sort_keys=False))
    out = root / "out"
    result = runner.invoke(app, ["sweep", str(config), "--out", str(out), "--workers", "2"])
    assert result.exit_code == 0, result.output
    return out


@pytest.mark.slow
def test_table_of_a_worlds_sweep_prints_the_quintiles(worlds_sweep):
    result = runner.invoke(app, ["table", str(worlds_sweep)])
    assert result.exit_code == 0, result.output
    cell_part, world_part = result.output.split("Pass rate by world difficulty")
    assert "| 0.5 | 20 |" in cell_part
    rows = [line for line in world_part.splitlines() if line.startswith("| 0.5 |")]
    assert len(rows) == 10  # 2 cells x 5 quintiles of one world each
    assert sum("Q5 (hardest)" in row for row in rows) == 2
    csv = runner.invoke(app, ["table", str(worlds_sweep), "--format", "csv"]).output
    cells, quintiles = csv.strip().split("\n\n")
    assert len(quintiles.splitlines()) == 11 and quintiles.startswith("dt_s,horizon,quintile,")


@pytest.mark.slow
def test_report_of_a_worlds_sweep_has_the_worlds_section(worlds_sweep, tmp_path):
    page_path = tmp_path / "r.html"
    result = runner.invoke(app, ["report", str(worlds_sweep), "--output", str(page_path)])
    assert result.exit_code == 0, result.output
    page = page_path.read_text()
    assert "Worlds: pass rate by difficulty" in page and "(n valid / n runs)" in page
    images = [base64.b64decode(d) for d in re.findall(r'src="data:image/png;base64,([^"]+)"', page)]
    assert all(png.startswith(b"\x89PNG\r\n\x1a\n") for png in images)
    # heatmaps, solve times, difficulty against outcome, and the easiest, median and hardest world
    # of the ΔT 0.5, N 20 cell; no per-cell path plots (they would mix five worlds).
    assert len(images) == 6, re.findall(r"<figcaption>([^<]*)", page)
    for name in ("easiest", "median", "hardest"):
        assert f"the {name} world of the ΔT 0.5 s, N 20 cell" in page
    assert "Paths per cell" not in page
    assert "At ΔT 0.5 s, N 20, over 5 worlds:" in page  # the finding
