import shutil
from pathlib import Path

import pandas as pd
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from seater_bench.analysis.regression import (
    IMPROVED,
    NOT_COMPARABLE,
    REGRESSED,
    UNCHANGED,
    compare_run,
    compare_speed,
    compare_with_baseline,
)
from seater_bench.cli import app
from seater_bench.scenario.schema import RegressionTolerances
from tests.helpers import CONFIGS

# The gate's verdicts read solve-time ratios: beside other test workers they move (make test
# runs this module after its parallel part).
pytestmark = pytest.mark.serial
runner = CliRunner()
TOLERANCES = RegressionTolerances()


def _row(**changes):
    row = {
        "case_id": "c1",
        "run_id": "r1",
        "dt_s": 0.5,
        "horizon": 20,
        "target_index": 0,
        "seed": 0,
        "status": "ok",
        "fail_reasons": "",
        "reached": True,
        "passed": True,
        "position_error_m": 0.02,
        "rotation_error_rad": 0.03,
        "min_clearance_m": 0.05,
        "min_obstacle_distance_m": 0.3,
        "steps": 12,
        "solver_failures": 0,
        "solve_time_ratio": 1.5,
    }
    return pd.Series({**row, **changes})


def test_compare_run_rules():
    base = _row()
    assert (
        compare_run(_row(position_error_m=0.0209), base, TOLERANCES)[0] == UNCHANGED
    )  # within 1e-3 + 1e-3*0.02
    outcome, changes = compare_run(_row(position_error_m=0.03), base, TOLERANCES)
    assert outcome == REGRESSED and changes == ["position_error_m 0.02 -> 0.03"]
    assert compare_run(_row(position_error_m=0.01), base, TOLERANCES)[0] == IMPROVED
    assert (
        compare_run(_row(min_clearance_m=0.03), base, TOLERANCES)[0] == REGRESSED
    )  # less clearance is worse
    assert (
        compare_run(_row(steps=14), base, TOLERANCES)[0] == UNCHANGED
        and compare_run(_row(steps=15), base, TOLERANCES)[0] == REGRESSED
    )
    flipped = compare_run(_row(passed=False, fail_reasons="real_time"), base, TOLERANCES)
    assert flipped == (REGRESSED, ["passed True -> False", "newly fails real_time"])
    assert compare_run(_row(status="crashed"), base, TOLERANCES) == (REGRESSED, ["status ok -> crashed"])
    inf = float("inf")
    assert compare_run(_row(min_clearance_m=inf), _row(min_clearance_m=inf), TOLERANCES)[0] == UNCHANGED


def test_gate_compares_the_reference_ratio_per_cell_on_its_median():
    # solve_time_ratio = a run's p95 CPU solve time / a reference NLP timed in the same worker.
    def runs(ratios, dt=0.5):
        return pd.DataFrame(
            [_row(case_id=f"{dt}-{i}", dt_s=dt, solve_time_ratio=r) for i, r in enumerate(ratios)]
        )

    base = runs([1.5, 1.5, 1.5, 1.5])
    slower = compare_speed(runs([3.0, 2.9, 3.1, 3.0]), base, TOLERANCES)  # a 2x slower controller
    assert slower == [("median of 4", "dt 0.5 N 20", REGRESSED, "solve_time_ratio 1.5 -> 3")]
    # One run's ratio is noisy (+-35 % between identical sweeps): the cell's median is not.
    noisy = compare_speed(runs([2.9, 1.4, 1.6, 1.5]), base, TOLERANCES)
    assert noisy[0][2] == UNCHANGED
    assert compare_speed(runs([0.5, 0.5, 0.6, 0.5]), base, TOLERANCES)[0][2] == IMPROVED
    # Cells are compared apart: a slowdown confined to one cell shows in that cell.
    other = runs([1.5] * 4, dt=0.1)
    two = compare_speed(pd.concat([runs([3.0] * 4), other]), pd.concat([base, other]), TOLERANCES)
    assert [row[2] for row in two] == [UNCHANGED, REGRESSED]
    unmeasured = compare_speed(runs([float("nan")] * 4), base, TOLERANCES)
    assert unmeasured == []  # not measured on one side: no row, nothing to fail on


def test_unmatched_runs_are_not_comparable():
    baseline = pd.DataFrame([_row(), _row(case_id="c2", run_id="r2")])
    current = pd.DataFrame([_row(), _row(case_id="c3", run_id="r3")])
    rows = compare_with_baseline(current, baseline, TOLERANCES).rows
    outcomes = dict(zip(rows["run_id"], rows["outcome"]))
    # Per run, and one row for the matched cell's solve-time ratio.
    assert outcomes == {"r1": UNCHANGED, "r3": NOT_COMPARABLE, "r2": NOT_COMPARABLE, "median of 1": UNCHANGED}


# --- end to end on (a copy of) configs/ci.yaml --------------------------------------------------

CI_CONFIG = CONFIGS / "ci.yaml"


def _ci_config(edit=lambda config: None) -> dict:
    """configs/ci.yaml with the real-time rule relaxed: these tests are about what the gate does
    with deterministic metrics, and on a loaded test machine a preempted solve can miss its dt
    (the rule itself is covered by test_compare_run_rules)."""
    config = yaml.safe_load(CI_CONFIG.read_text())
    config.setdefault("thresholds", {})["max_solve_fraction_of_dt"] = 1000.0
    # Likewise the measured solve-time ratio (covered by tests/test_timing.py), and the dt 0.01
    # cell, which is there for the real-time rule and would only make these sweeps slower.
    config.setdefault("regression", {})["solve_time_ratio"] = {"rel": 1000.0}
    config["grid"]["cases"] = [case for case in config["grid"]["cases"] if case["dt_s"] != 0.01]
    edit(config)
    return config


def _sweep(config: Path, out: Path):
    result = runner.invoke(app, ["sweep", str(config), "--out", str(out), "--force", "--workers", "2"])
    assert result.exit_code == 0, result.output


def _check(results: Path, baseline: Path, *extra):
    return runner.invoke(app, ["check", str(results), "--baseline", str(baseline), *extra])


@pytest.fixture(scope="module")
def ci_baseline(tmp_path_factory):
    folder = tmp_path_factory.mktemp("ci")
    _sweep(_variant(folder, "ci", lambda config: None), folder / "base")
    baseline = folder / "baseline" / "ci.csv"
    result = _check(folder / "base", baseline, "--update-baseline")
    assert result.exit_code == 0 and "baseline written" in result.output
    return folder, baseline


def _variant(folder: Path, name: str, edit) -> Path:
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(_ci_config(edit)))
    return path


@pytest.mark.slow
def test_unchanged_rerun_passes(ci_baseline):
    folder, baseline = ci_baseline
    _sweep(folder / "ci.yaml", folder / "again")
    result = _check(folder / "again", baseline, "--report", str(folder / "report.md"))
    assert result.exit_code == 0, result.output
    assert "0 regressed, 0 improved, 12 unchanged, 0 not comparable" in result.output
    assert "**PASS**" in (folder / "report.md").read_text()


@pytest.fixture(scope="module")
def weights_results(ci_baseline):
    """The ci sweep with heading weight 0.1 -> 0.01 and position weight 1 -> 0.5: a real controller change."""
    folder, _ = ci_baseline
    config = _variant(
        folder, "weights", lambda c: c.setdefault("controller", {}).update({"Q": [0.5, 5.0, 0.01]})
    )
    _sweep(config, folder / "weights")
    return folder / "weights"


@pytest.mark.slow
def test_changed_controller_weight_is_caught(ci_baseline, weights_results):
    folder, baseline = ci_baseline
    report = folder / "weights.md"
    result = _check(weights_results, baseline, "--report", str(report))
    assert result.exit_code == 1, result.output
    text = report.read_text()
    assert "**FAIL**" in text and ", 0 not comparable;" in text  # compared, not skipped
    regressed = [line for line in text.splitlines() if line.startswith("| regressed |")]
    assert regressed and all("controller changed" in line for line in regressed)
    assert any("rotation_error_rad" in line or "position_error_m" in line for line in regressed)


@pytest.mark.slow
def test_moved_obstacles_are_not_comparable(ci_baseline):
    folder, baseline = ci_baseline

    def move(config):
        config["obstacles"][2]["x"] = 1.1

    _sweep(_variant(folder, "moved", move), folder / "moved")
    result = _check(folder / "moved", baseline)
    assert result.exit_code == 1
    # Obstacle-free cases keep their task (and id); the obstacle cell's 4 runs, old and new, are unmatched.
    assert "8 unchanged, 8 not comparable" in result.output


@pytest.mark.slow
def test_missing_baseline_is_a_usage_error(ci_baseline, tmp_path):
    folder, _ = ci_baseline
    result = _check(folder / "base", tmp_path / "none.csv")
    assert result.exit_code == 2 and "no baseline here" in result.stderr
    result = _check(tmp_path / "nothing", tmp_path / "none.csv")
    assert result.exit_code == 2


@pytest.mark.slow
def test_update_baseline_says_what_changed(ci_baseline, weights_results, tmp_path):
    _, baseline = ci_baseline
    copy = tmp_path / "ci.csv"
    shutil.copy(baseline, copy)
    result = _check(weights_results, copy, "--update-baseline")
    assert result.exit_code == 0 and "regressed" in result.output and "baseline written" in result.output
    assert _check(weights_results, copy).exit_code == 0


def test_tolerances_from_manifest_and_override(tmp_path):
    from seater_bench import SeaterBenchError
    from seater_bench.analysis.regression import load_tolerances
    from seater_bench.runs.store import ResultStore

    (tmp_path / "manifest.json").write_text('{"config": {"regression": {"steps": {"abs": 3}}}}')
    manifest = ResultStore(tmp_path, create=False)
    override = tmp_path / "ci.tolerances.yaml"
    assert load_tolerances(manifest, override).steps.abs == 3
    override.write_text("position_error_m: {abs: 0.05}\n")
    tolerances = load_tolerances(manifest, override)
    assert tolerances.position_error_m.abs == 0.05 and tolerances.steps.abs == 3
    override.write_text("position_eror_m: {abs: 0.05}\n")
    with pytest.raises(SeaterBenchError, match="ci.tolerances.yaml: position_eror_m: Extra inputs"):
        load_tolerances(manifest, override)


_VALUES = st.sampled_from([0.02, 0.0205, 0.03, 0.01, float("nan"), float("inf"), -float("inf")])


@given(
    st.lists(
        st.fixed_dictionaries(
            {
                "position_error_m": _VALUES,
                "min_clearance_m": _VALUES,
                "steps": st.sampled_from([12, 13, 20]),
                "passed": st.booleans(),
                "status": st.sampled_from(["ok", "crashed"]),
                "fail_reasons": st.sampled_from(["", "real_time", "collision;real_time"]),
                "run_id": st.sampled_from(["r1", "r2"]),
            }
        ),
        min_size=1,
        max_size=8,
    )
)
@settings(max_examples=60, deadline=None)
def test_the_table_comparison_agrees_with_compare_run_row_by_row(changes):
    """compare_with_baseline skips rows that cannot have moved without calling compare_run:
    whatever the values (NaN and infinities included), each row's outcome is compare_run's."""
    baseline = pd.DataFrame([_row(case_id=f"c{i}") for i in range(len(changes))])
    current = pd.DataFrame([_row(case_id=f"c{i}", **change) for i, change in enumerate(changes)])
    rows = compare_with_baseline(current, baseline, TOLERANCES).rows
    for i in range(len(changes)):
        outcome, moved = compare_run(current.iloc[i], baseline.iloc[i], TOLERANCES)
        if current.iloc[i]["run_id"] != baseline.iloc[i]["run_id"]:
            moved.append("controller changed")
        assert (rows.iloc[i]["outcome"], rows.iloc[i]["changes"]) == (outcome, "; ".join(moved))


def test_identical_flags_exactly_the_run_whose_command_hash_changed():
    runs = pd.DataFrame([_row(case_id=f"c{i}", run_id=f"r{i}", command_hash=f"{i:016x}") for i in range(3)])
    changed = runs.copy()
    changed.loc[1, "command_hash"] = "ffffffffffffffff"  # one run's commands are not the same bits
    assert compare_with_baseline(changed, runs, TOLERANCES).count(REGRESSED) == 0  # not asked for
    comparison = compare_with_baseline(changed, runs, TOLERANCES, identical=True)
    rows = comparison.rows.iloc[: len(comparison.rows) - comparison.cells]  # the runs, not the cells
    assert rows["outcome"].tolist() == [UNCHANGED, REGRESSED, UNCHANGED]
    assert "command_hash 0000000000000001 -> ffffffffffffffff: not bit-identical" in rows["changes"][1]
    assert compare_with_baseline(runs, runs, TOLERANCES, identical=True).count(REGRESSED) == 0


def test_identical_holds_from_1_to_2_workers_and_fails_on_other_commands(tmp_path):
    from tests.helpers import TINY, tiny_sweep

    one, config = tiny_sweep(tmp_path)  # 1 worker
    baseline = tmp_path / "ci.csv"
    result = runner.invoke(app, ["check", str(one), "--baseline", str(baseline), "--update-baseline"])
    assert result.exit_code == 0, result.output
    two = tmp_path / "two"
    result = runner.invoke(app, ["sweep", str(config), "--out", str(two), "--workers", "2"])
    assert result.exit_code == 0, result.output
    result = runner.invoke(app, ["check", str(two), "--baseline", str(baseline), "--identical"])
    assert result.exit_code == 0, result.output  # other processes, the same bits
    # The same task (case ids match), a controller that commands otherwise: two SQP iterations.
    other = tmp_path / "other.yaml"
    other.write_text(TINY.replace("sqp_max_iter: 1", "sqp_max_iter: 2"))
    moved = tmp_path / "moved"
    result = runner.invoke(app, ["sweep", str(other), "--out", str(moved), "--workers", "1"])
    assert result.exit_code == 0, result.output
    result = runner.invoke(app, ["check", str(moved), "--baseline", str(baseline), "--identical"])
    assert result.exit_code == 1 and "4 regressed" in " ".join(result.output.split()), result.output


def test_identical_needs_the_hash_in_the_baseline(tmp_path):
    from tests.helpers import tiny_sweep

    folder, _ = tiny_sweep(tmp_path)
    baseline = tmp_path / "ci.csv"
    runner.invoke(app, ["check", str(folder), "--baseline", str(baseline), "--update-baseline"])
    frame = pd.read_csv(baseline).drop(columns=["command_hash"])
    frame.to_csv(baseline, index=False)
    result = runner.invoke(app, ["check", str(folder), "--baseline", str(baseline), "--identical"])
    assert result.exit_code == 2
    assert "no column command_hash" in result.output and "Traceback" not in result.output
