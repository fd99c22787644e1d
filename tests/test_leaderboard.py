import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats as scipy_stats

from seater_bench.analysis import leaderboard as lb
from seater_bench.errors import SeaterBenchError

ROOT = Path(__file__).resolve().parents[1]
# The committed baselines on Table 1: one study folder with a controller axis of four.
TABLE1 = ROOT / "results" / "baselines-table1"

# 4 tasks (rows) x 3 controllers (columns), no ties. Ranks by hand:
#   t1 1 2 3 | t2 1 3 2 | t3 2 1 3 | t4 1 2 3  -> rank sums 5, 8, 11; average ranks 1.25, 2, 2.75.
# chi2_F = 12 / (N k (k+1)) * sum R_j^2 - 3 N (k+1) = 12 / 48 * (25 + 64 + 121) - 48 = 4.5,
# p = exp(-4.5 / 2) (chi2 with 2 degrees of freedom); F_F = 3 * 4.5 / (4 * 2 - 4.5) = 27 / 7.
SCORES = pd.DataFrame(
    [[0.9, 0.8, 0.7], [0.9, 0.7, 0.8], [0.8, 0.9, 0.6], [0.9, 0.8, 0.5]],
    index=pd.Index(["t1", "t2", "t3", "t4"], name="task"),
    columns=["A", "B", "C"],
)


def test_ranks_and_friedman_of_a_hand_computed_3_by_4_example():
    ranks = lb.rank_matrix(SCORES)
    assert ranks.to_numpy().tolist() == [[1, 2, 3], [1, 3, 2], [2, 1, 3], [1, 2, 3]]
    assert ranks.mean().tolist() == [1.25, 2.0, 2.75]
    result = lb.friedman(SCORES)
    assert result is not None and (result.k, result.n) == (3, 4)
    assert result.statistic == pytest.approx(4.5)
    assert result.p_value == pytest.approx(math.exp(-2.25))
    assert result.iman_davenport == pytest.approx(27 / 7)
    assert result.iman_davenport_p == pytest.approx(scipy_stats.f.sf(27 / 7, 2, 6))
    scipy = scipy_stats.friedmanchisquare(*(SCORES[c] for c in SCORES))
    assert (result.statistic, result.p_value) == pytest.approx((scipy.statistic, scipy.pvalue))


def test_ties_get_average_ranks_and_the_tie_corrected_friedman_of_scipy():
    tied = SCORES.copy()
    tied.loc["t4"] = [0.9, 0.8, 0.8]  # B and C share ranks 2 and 3: 2.5 each
    assert lb.rank_matrix(tied).loc["t4"].tolist() == [1, 2.5, 2.5]
    # Rank sums 5, 8.5, 10.5: 12/48 * 207.5 - 48 = 3.875, over the tie correction
    # 1 - sum(t^3 - t) / (N k (k^2 - 1)) = 1 - 6 / 96.
    result = lb.friedman(tied)
    assert result is not None and result.statistic == pytest.approx(3.875 / (1 - 6 / 96))
    assert result.statistic == pytest.approx(
        scipy_stats.friedmanchisquare(*(tied[c] for c in tied)).statistic
    )
    all_tied = pd.DataFrame(np.ones((4, 3)), columns=["A", "B", "C"])
    none = lb.friedman(all_tied)
    assert none is not None and (none.statistic, none.p_value) == (0.0, 1.0)
    assert lb.friedman(SCORES[["A", "B"]]) is None  # two controllers: no Friedman test


def test_nemenyi_critical_difference_is_demsar_s_formula_and_table():
    # CD = q_alpha sqrt(k (k + 1) / (6 N)); Demšar's Table 5(a), q_0.05 at k = 3 is 2.343.
    assert lb.nemenyi_critical_difference(3, 4) == pytest.approx(2.343 * math.sqrt(3 * 4 / (6 * 4)))
    # His worked example (section 3.2.4): four classifiers on 14 data sets, CD = 1.25 at 0.05
    # (q = 2.569), 1.12 at 0.10 (q = 2.291); F_F = 3.69 from chi2_F = 9.28.
    assert lb.nemenyi_critical_difference(4, 14) == pytest.approx(1.25, abs=5e-3)
    assert lb.nemenyi_critical_difference(4, 14, alpha=0.10) == pytest.approx(1.12, abs=5e-3)
    assert lb.iman_davenport(9.28, 14, 4)[0] == pytest.approx(3.69, abs=5e-3)
    # The table is the Studentized range statistic (infinite degrees of freedom) over sqrt 2.
    for alpha, row in lb.NEMENYI_Q.items():
        for k, q in enumerate(row, start=2):
            expected = scipy_stats.studentized_range.ppf(1 - alpha, k, 1e5) / math.sqrt(2)
            assert q == pytest.approx(expected, abs=2e-3), (alpha, k)
    for bad in ((1, 4), (11, 4), (3, 0)):
        with pytest.raises(SeaterBenchError):
            lb.nemenyi_critical_difference(*bad)


def test_cliques_holm_and_top_stability():
    ranks = pd.Series({"A": 1.25, "B": 2.0, "C": 2.75, "D": 3.9})
    assert lb.cliques(ranks, 1.66) == [["A", "B", "C"], ["C", "D"]]
    assert lb.cliques(ranks, 0.5) == []
    assert lb.holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    stability = lb.top_stability(lb.rank_matrix(SCORES), seed=0, resamples=500)
    # A is best in 3 of 4 tasks, B in t3: a resample of only t3 (1/256) or mostly t3 puts B on top.
    assert stability["A"] > 0.9 and stability["C"] == 0.0
    assert stability["A"] + stability["B"] >= 1.0
    alone = SCORES.assign(A=1.0)
    assert lb.top_stability(lb.rank_matrix(alone), seed=0, resamples=50)["A"] == 1.0


def _runs(controller, passes, spl=0.8, status="ok"):
    """One run per (task, seed): 2 cells x 2 seeds; passes[i] is the i-th run's verdict."""
    rows = []
    for i, ok in enumerate(passes):
        rows.append(
            {
                "controller": controller,
                "case_id": f"case{i}",
                "dt_s": 0.1 * (1 + i // 2),
                "horizon": 10,
                "target_index": 0,
                "seed": i % 2,
                "status": status if i == 0 else "ok",
                "passed": ok,
                "fail_reasons": "" if ok else "real_time",
                "spl": spl if ok else 0.0,
                "collision_count": 0,
                "real_time_clock": "cpu",
                "solve_cpu_time_median_s": 0.001 * (i + 1),
                "solve_cpu_time_max_s": 0.01 * (i + 1),
            }
        )
    return pd.DataFrame(rows)


def test_a_leaderboard_of_three_controllers_says_n_valid_of_n_runs():
    runs = pd.concat(
        [
            _runs("good", [True] * 4),
            _runs("half", [True, False, True, False]),
            _runs("bad", [False] * 4, status="error"),
        ]
    )
    result = lb.leaderboard(runs, seed=0, resamples=200)
    assert result.overall is None and len(result.suites) == 1
    board = result.suites[0]
    assert list(board.summary.index) == ["good", "half", "bad"]
    assert board.average_ranks.tolist() == [1.0, 2.0, 3.0]
    assert board.top == ["good"] and board.stability["good"] == 1.0
    good, bad = board.summary.loc["good"], board.summary.loc["bad"]
    assert (good["passed"], good["runs"], good["pass_rate_ci_high"]) == (4, 4, 1.0)
    assert bad["spl_valid"] == 3 and bad["runs"] == 4  # the errored run has no valid value
    assert bad["real_time_failures"] == 3 and bad["real_time_valid"] == 3
    assert good["solve_p50_s"] == pytest.approx(0.0025) and good["solve_clock"] == "cpu"
    assert board.missing_columns == ["time_efficiency"]
    pair = board.pairs.set_index(["a", "b"]).loc[("good", "half")]
    assert pair["cases"] == 4 and pair["pass_diff"] == -0.5
    assert pair["pass_ci_low"] <= -0.5 <= pair["pass_ci_high"] <= 0
    assert 0 <= pair["wilcoxon_p"] <= pair["wilcoxon_p_holm"] <= 1
    assert board.critical_difference == pytest.approx(lb.nemenyi_critical_difference(3, 2))
    again = lb.leaderboard(runs, seed=0, resamples=200).suites[0]
    pd.testing.assert_frame_equal(board.pairs, again.pairs)  # seeded: the same intervals


def test_suites_overall_and_what_a_leaderboard_refuses():
    one = pd.concat([_runs("x", [True] * 4), _runs("y", [False] * 4)]).assign(suite="s1")
    two = pd.concat([_runs("x", [True] * 4), _runs("y", [True] * 4)])
    two = two.assign(suite="s2", case_id="two" + two["case_id"])
    lone = _runs("x", [True] * 4).assign(suite="s3", case_id=lambda f: "lone" + f["case_id"])
    result = lb.leaderboard(pd.concat([one, two, lone]), resamples=50)
    assert [b.name for b in result.suites] == ["s1", "s2"] and result.single == ["s3"]
    assert result.overall is not None and len(result.overall.scores) == 4  # 2 tasks of each suite
    missing = pd.concat([_runs("x", [True] * 4), _runs("y", [True] * 4).iloc[:2]])
    assert lb.leaderboard(missing, resamples=50).suites[0].tasks_left_out == 1
    with pytest.raises(SeaterBenchError, match="more than once"):
        lb.leaderboard(pd.concat([one, one]))
    with pytest.raises(SeaterBenchError, match="at least 2 controllers"):
        lb.leaderboard(lone)
    with pytest.raises(SeaterBenchError, match="--seed"):
        lb.leaderboard(one, seed=-1)


def test_the_committed_table1_baselines_load_as_one_suite_of_four_controllers():
    from seater_bench.report.leaderboard_output import load_study, to_csv, to_markdown

    runs = load_study([TABLE1])
    assert set(runs["suite"]) == {"baselines-table1"}
    assert sorted(set(runs["controller"])) == ["dwa", "mppi", "nmpc-fast", "pure-pursuit"]
    result = lb.leaderboard(runs, resamples=200)
    board = result.suites[0]
    assert len(board.scores) == 18 and board.tasks_left_out == 0  # 6 cells x 3 targets
    assert board.summary.index[-1] == "mppi" and set(board.top) == {"dwa", "nmpc-fast"}
    assert board.friedman is not None and board.friedman.p_value < 0.05
    text = to_markdown(result)
    assert "(90/90)" in text and "time efficiency (valid/runs)" in text and "Demšar" in text
    assert to_csv(result).splitlines()[0].startswith("board,controller,average_rank")
    # The suite's goal rule, from its folders' manifests: the paper's (base/thresholds.yaml).
    rule = "goal rule: reach within 0.05 m and 0.05 rad before 10 s (the run ends there), ending"
    assert result.goal_rules["baselines-table1"].startswith(rule)
    assert "\nGoal rule: reach within 0.05 m" in text and to_csv(result).splitlines()[0].endswith(
        ",goal_rule"
    )


def test_the_critical_difference_diagram_is_a_png(tmp_path):
    import io

    from seater_bench.report.cd_diagram import plot_cd_diagram

    runs = pd.concat([_runs("good", [True] * 4), _runs("half", [True, False] * 2), _runs("bad", [False] * 4)])
    board = lb.leaderboard(runs, resamples=20).suites[0]
    buffer = io.BytesIO()
    plot_cd_diagram(board, buffer, "three controllers")
    assert buffer.getvalue().startswith(b"\x89PNG")
    plot_cd_diagram(board, tmp_path / "cd.png")
    assert (tmp_path / "cd.png").stat().st_size > 1000


def test_the_cli_ranks_n_folders_by_leaderboard_and_by_compare(tmp_path):
    from typer.testing import CliRunner

    from seater_bench.cli import app

    runner = CliRunner()
    result = runner.invoke(app, ["leaderboard", str(TABLE1), "--diagram", str(tmp_path / "cd.png")])
    assert result.exit_code == 0, result.output
    assert "## Suite baselines-table1" in result.output and "Friedman" in result.output
    assert (tmp_path / "cd.png").read_bytes().startswith(b"\x89PNG")
    csv = runner.invoke(app, ["compare", str(TABLE1), "-o", str(tmp_path / "board.csv")])
    assert csv.exit_code == 0, csv.output
    frame = pd.read_csv(tmp_path / "board.csv")
    assert set(frame["controller"]) == {"dwa", "pure-pursuit", "mppi", "nmpc-fast"}
    assert frame["runs"].eq(90).all()
    for args in (
        ["compare", str(ROOT / "results" / "table1")],  # no controller axis: nothing to compare
        ["leaderboard", str(ROOT / "results" / "table1")],
        ["compare", str(TABLE1), str(ROOT / "results" / "table1")],  # a study of four as side A
        ["leaderboard", str(TABLE1), "-f", "tex"],
    ):
        bad = runner.invoke(app, args)
        assert bad.exit_code == 2 and "Traceback" not in bad.output, args
        assert len([line for line in bad.stderr.splitlines() if line.strip()]) == 1, bad.stderr


def _two_controller_study(folder: Path) -> Path:
    """A study folder of two of TABLE1's controllers (its runs.csv rows of those, its manifest)."""
    import shutil

    folder.mkdir()
    runs = pd.read_csv(TABLE1 / "runs.csv", dtype=str, keep_default_na=False)
    runs[runs["controller_name"].isin(["mppi", "dwa"])].to_csv(folder / "runs.csv", index=False)
    shutil.copy(TABLE1 / "manifest.json", folder / "manifest.json")
    manifest = (folder / "manifest.json").read_text().replace('"total": 360', '"total": 180')
    (folder / "manifest.json").write_text(manifest)
    return folder


def test_compare_of_a_study_folder_of_two_controllers_pairs_them_by_case_id(tmp_path):
    from seater_bench.analysis.compare import compare, study_sides

    sides = study_sides(_two_controller_study(tmp_path / "two"))
    assert [label for _, label, _ in sides] == ["two:mppi", "two:dwa"]
    result = compare(*sides, resamples=50)
    assert result.cells["matched"].sum() == 90 and result.unmatched_a == result.unmatched_b == 0
    by_cell = result.cells.set_index(["dt_s", "horizon"])["pass_rate_b"]
    dwa = pd.read_csv(TABLE1 / "runs.csv").query("controller_name == 'dwa'")
    expected = dwa.groupby(["dt_s", "horizon"])["passed"].mean()
    assert np.allclose(by_cell.loc[expected.index], expected)


def test_a_study_folder_and_a_folder_of_one_controller_on_its_tasks_make_one_suite():
    from seater_bench.report.leaderboard_output import load_study

    runs = load_study([ROOT / "results" / "baselines-worlds-random", ROOT / "results" / "worlds-random-fast"])
    suites = runs.groupby("suite")["controller"].unique()
    assert set(suites["baselines-worlds-random"]) == {"mppi", "dwa", "pure-pursuit", "worlds-random-fast"}


def test_the_report_gets_a_controllers_section_with_the_diagram_drawn():
    from seater_bench.report.html import build_report
    from seater_bench.report.leaderboard_section import controllers_section

    page = build_report([TABLE1])
    for name in ("nmpc-fast", "mppi", "dwa", "pure-pursuit"):  # a sweep per controller, none pooled
        assert '<h2 id="sweep-' in page and f"baselines-table1:{name} — paper Table 1</h2>" in page
    section = page[page.index('<h2 id="controllers">') : page.index('<h2 id="manifest">')]
    assert "Suite baselines-table1" in section and "Friedman" in section and "(90/90)" in section
    assert section.count('<img src="data:image/png;base64,') == 1
    assert controllers_section([ROOT / "results" / "table1"]) == ""  # one folder, one controller
    assert controllers_section([ROOT / "results" / "table1", ROOT / "results" / "worlds-random-fast"]) == ""
