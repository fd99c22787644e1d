import math

import pandas as pd
import pytest
from typer.testing import CliRunner

from seater_bench import expand, load_results, load_scenario, parse_scenario, run_sweep
from seater_bench.cli import app
from seater_bench.report.html import _cell_table_html
from seater_bench.report.paper import paper_cells, paper_table
from seater_bench.report.tables import MARGIN_HEADER, cell_table, render
from tests.helpers import MINIMAL_YAML, run_row


def test_one_cell_rule_decides_the_tables_compare_and_the_margin():
    from seater_bench.analysis import cells, compare, margin

    assert [cells.cell_verdict(p, 12) for p in (5, 6, 12)] == ["FAIL", "PASS", "PASS"]
    assert cells.cell_verdict(0, 0) == "FAIL"  # a cell of no runs
    import inspect

    # The margin's default rule is the cell rule itself.
    assert inspect.signature(margin.cell_margins).parameters["rule"].default == cells.CellRule()
    assert [cells.CellRule().passes(p, 12) for p in (5, 6, 12)] == [False, True, True]
    assert compare._verdict(pd.Series([True, False])) == "PASS"
    table = cell_table(pd.DataFrame([run_row(0.5, 10, s, s < 2, 0.01) for s in range(5)]))
    assert table.loc[0, "verdict"] == "FAIL"  # 2 of 5 passed


def test_cell_aggregates_by_hand():
    runs = pd.DataFrame(
        [
            run_row(0.5, 20, 0, True, 0.02),
            run_row(0.5, 20, 1, True, 0.04),
            run_row(0.5, 20, 2, False, 0.60, reasons="position;not_reached"),
            run_row(0.5, 20, 3, None, math.nan, status="crashed"),
            run_row(0.1, 15, 0, False, 0.9, reasons="position"),
        ]
    )
    table = cell_table(runs, paper_table=2).set_index(["dt_s", "horizon"])
    cell = table.loc[(0.5, 20)]
    assert cell["runs"] == 4 and cell["failed_runs"] == 1
    assert math.isclose(cell["position_error_m"], (0.02 + 0.04 + 0.60) / 3)  # ok runs only
    assert math.isclose(cell["position_error_m_std"], pd.Series([0.02, 0.04, 0.60]).std(ddof=0))
    assert cell["pass_rate"] == 0.5 and cell["verdict"] == "PASS"  # 2 of 4: at least half
    assert cell["failed_thresholds"] == "position 1/2, not_reached 1/2, run_crashed 1/2"
    assert cell["paper_position_error_m"] == 0.017 and cell["paper_verdict"] == "PASS"
    assert table.loc[(0.1, 15), "verdict"] == "FAIL" and table.loc[(0.1, 15), "verdicts_agree"]
    text = render(table.reset_index(), "md")
    assert "0.220 ± 0.269 (0.017)" in text and "Verdicts agree with the paper in 2 of 2 cells." in text
    assert r"\begin{tabular}" in render(table.reset_index(), "tex")


def test_the_normalised_rule_shows_its_margin_beside_the_verdict():
    runs = pd.DataFrame([run_row(0.1, 10, seed, True, 0.02) for seed in range(3)])
    plain = cell_table(runs)
    assert MARGIN_HEADER not in render(plain, "md") + _cell_table_html(plain)  # other rules: as it was
    runs["real_time_margin"] = [3.0, 1.02, 2.5]
    runs["real_time_verdict"] = ["pass", "marginal", "pass"]
    cell = cell_table(runs).iloc[0]
    assert cell["real_time_margin_min"] == 1.02 and cell["real_time_marginal_runs"] == 1
    text = render(cell_table(runs), "md")
    assert MARGIN_HEADER in text and "| 1.02× (1 marginal) |" in text
    assert "<td>1.02× (1 marginal)</td>" in _cell_table_html(cell_table(runs))  # the HTML report


def test_paper_data_and_derived_verdicts():
    assert paper_table(1).shape == (20, 6) and paper_table(4).iloc[-1]["min_obstacle_distance_m"] == 0.758
    verdicts = paper_cells(1).set_index(["dt_s", "horizon"])
    assert verdicts.loc[(0.01, 15), "fail_reasons"] == "real_time"  # 0.017 s >= dt 0.01
    assert verdicts.loc[(0.05, 5), "fail_reasons"] == "not_reached"  # 10.165 s total
    assert verdicts.loc[(0.5, 20), "verdict"] == "PASS"
    assert list(paper_cells(2)["verdict"]) == ["FAIL"] * 6 + ["PASS"] * 2


runner = CliRunner()


@pytest.mark.slow
def test_cli_end_to_end_sweep_table_plot(tmp_path):
    config = tmp_path / "tiny.yaml"
    config.write_text(
        MINIMAL_YAML.replace("horizon: [10]", "horizon: [5, 10]")
        + "paper_table: 2\nnoise: {control_rel: 0.1, localisation_sigma_m: 0.02, seeds: 2}\n"
    )
    out = tmp_path / "res"
    result = runner.invoke(app, ["sweep", str(config), "--out", str(out), "--workers", "2"])
    assert result.exit_code == 0, result.output
    assert "done: 4 computed, 0 reused, 0 failed" in result.output
    runs = load_results(out)
    assert len(runs) == 4 and set(runs["status"]) == {"ok"}

    result = runner.invoke(app, ["table", str(out), "--format", "csv"])
    assert result.exit_code == 0, result.output
    cells = pd.read_csv(pd.io.common.StringIO(result.output))
    for horizon, cell in cells.groupby("horizon"):
        ours = runs[runs["horizon"] == horizon]
        assert math.isclose(cell["position_error_m"].iloc[0], ours["position_error_m"].mean(), rel_tol=1e-5)
    assert set(cells["paper_verdict"]) == {"FAIL"}  # dt 0.5, N 5 and 10 in the paper's Table 2

    result = runner.invoke(app, ["table", str(out), "--output", str(tmp_path / "t.md")])
    assert result.exit_code == 0 and "| ΔT (s) |" in (tmp_path / "t.md").read_text()

    result = runner.invoke(app, ["plot", str(out)])
    assert result.exit_code == 0, result.output
    pngs = sorted(p.name for p in (out / "plots").glob("*.png"))
    assert pngs == ["heatmaps.png", "paths-dt0.5-N10.png", "paths-dt0.5-N5.png", "solve-times.png"]

    result = runner.invoke(app, ["sweep", str(config), "--out", str(out), "--dry-run"])
    assert result.exit_code == 0 and "0 to run, 4 to reuse" in result.output


def test_cli_table_errors(tmp_path):
    result = runner.invoke(app, ["table", str(tmp_path)])
    assert result.exit_code == 2 and "no results here" in result.stderr
    result = runner.invoke(app, ["table", str(tmp_path), "--format", "xls"])
    assert result.exit_code == 2 and "--format" in result.stderr


def test_python_api(tmp_path):
    config = tmp_path / "tiny.yaml"
    config.write_text(MINIMAL_YAML)
    report = run_sweep(expand(load_scenario(config)), tmp_path / "api")
    assert report.computed == 1 and load_results(tmp_path / "api")["passed"].tolist() == [True]
    assert parse_scenario(MINIMAL_YAML).name == "tiny"
