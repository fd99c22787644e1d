"""Two results folders side by side: per (dt, N) cell, what changed from A to B and how sure it is.

Runs are matched by case_id (the run's task: everything in its spec but the controller), so the
paper-style controller and the fast one, or one config on two commits, are compared run by run on
the same start, target, noise seed and cell. Per cell and metric:

- mean_a, mean_b: the metric's mean over the matched pairs where both runs finished ok and the
  metric is finite; diff = mean_b - mean_a;
- ci_low, ci_high: a 95 % percentile bootstrap interval of diff, resampling the pairs (paired
  differences d_i = b_i - a_i) from a generator seeded by (seed, dt, N), so it is deterministic;
- the cell's verdict in A and in B (analysis.cells: the tables' rule, on the matched runs), whether
  they agree, and which runs changed verdict (target, seed: PASS -> FAIL or FAIL -> PASS).

Timing metrics (wall and solve time) come from whatever machine ran each folder: a difference in
them is a difference in controller *and* machine load unless both ran together.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from pydantic import ValidationError

from ..errors import SeaterBenchError
from ..runs.runs_csv import load_results
from ..runs.status import RunStatus
from ..runs.store import ResultStore
from ..scenario.goal_rule import goal_rule_of_config
from ..scenario.metric_registry import BY_NAME, TIMING_METRICS
from .cells import cell_verdict
from .stats import BOOTSTRAP_RESAMPLES, bootstrap_mean_ci

# Compared where both folders have them and some value is finite (clearance is inf without obstacles).
METRICS = (
    "position_error_m",
    "rotation_error_rad",
    "steps",
    "min_clearance_m",
    "max_trajectory_error_m",
    "avg_trajectory_error_m",
    "wall_time_s",
    "solve_time_total_s",
    "solve_time_max_s",
    "solve_time_median_s",
)
KEY = ["dt_s", "horizon"]
METRIC_COLUMNS = [
    *KEY,
    *("metric", "pairs", "mean_a", "mean_b", "diff", "ci_low", "ci_high", "significant", "timing", "change"),
]


@dataclass(frozen=True)
class Comparison:
    """What compare() found. `cells`: one row per (dt, N); `metrics`: one row per (dt, N, metric);
    `changed`: one row per matched run whose verdict differs; `unmatched`: runs of A or B without
    a partner (by case_id)."""

    label_a: str
    label_b: str
    cells: pd.DataFrame
    metrics: pd.DataFrame
    changed: pd.DataFrame
    unmatched_a: int
    unmatched_b: int
    # Labels of the sides with no finished ('ok') run among the matched ones: no metric compared.
    unfinished: list[str] = field(default_factory=list)
    # Finished runs of A and of B whose trajectory their folder does not store (store.trajectories):
    # their metrics are compared all the same; compare draws no trajectory.
    without_trajectory: tuple[int, int] = (0, 0)
    # The suite's goal rule (scenario/goal_rule.py): matched runs share their task, thresholds
    # included, so A's manifest says it for both; unknown for a runs frame.
    goal_rule: str = "goal rule: unknown"

    @property
    def unfinished_note(self) -> str:
        """'' or the statement that no metric could be compared, and why."""
        if not self.unfinished:
            return ""
        sides = " and ".join(self.unfinished)
        return f"no metric compared: {sides} {'has' if len(self.unfinished) == 1 else 'have'} no finished run"

    def summary(self) -> str:
        agree = int(self.cells["verdicts_agree"].sum())
        moved = self.metrics[self.metrics["significant"]]
        text = (
            f"{self.label_b} vs {self.label_a}: {int(self.cells['matched'].sum())} matched runs in "
            f"{len(self.cells)} cells; verdicts agree in {agree} of {len(self.cells)} cells; "
            f"{len(self.changed)} runs changed verdict; {len(moved)} of {len(self.metrics)} metric "
            "means moved beyond their 95 % CI of no change"
        )
        if self.unmatched_a or self.unmatched_b:
            text += f"; unmatched runs: {self.unmatched_a} in A, {self.unmatched_b} in B"
        if self.unfinished:
            text += f"; {self.unfinished_note}"
        if any(self.without_trajectory):
            a, b = self.without_trajectory
            text += f"; finished runs without a stored trajectory: {a} in A, {b} in B (metrics compared)"
        return text


def _frame(source: str | Path | pd.DataFrame | StudySide) -> tuple[pd.DataFrame, str]:
    if isinstance(source, tuple):  # one controller of a study folder (study_sides)
        runs, label, _ = source
    elif isinstance(source, pd.DataFrame):
        runs = source
        label = str(runs["scenario"].iloc[0]) if len(runs) else "runs"
    else:
        runs = refresh_case_ids(load_results(source), Path(source) / "manifest.json")
        label = Path(source).name
    if "case_id" not in runs:
        raise SeaterBenchError(f"{label}: runs.csv has no case_id column (made by an older seater-bench)")
    duplicated = runs["case_id"][runs["case_id"].duplicated()]
    if len(duplicated) and CONTROLLER_NAME in runs and runs[CONTROLLER_NAME].nunique() > 1:
        raise SeaterBenchError(
            f"{label}: a study of {runs[CONTROLLER_NAME].nunique()} controllers (its controller axis); "
            "give it alone to compare them, or with other folders to `leaderboard`"
        )
    if len(duplicated):
        raise SeaterBenchError(
            f"{label}: case_id {duplicated.iloc[0]} appears more than once; one folder must hold one "
            "run per task"
        )
    return runs, label


CONTROLLER_NAME = "controller_name"  # runs.csv's column of a study with a controller axis


def split_by_controller(runs: pd.DataFrame) -> list[tuple[str | None, pd.DataFrame]]:
    """A study's runs per controller of its axis (named_axes.py), in the order they ran; the
    runs alone, named None, without one."""
    if CONTROLLER_NAME not in runs:
        return [(None, runs)]
    return [(str(name), part) for name, part in runs.groupby(CONTROLLER_NAME, sort=False)]


# One controller's runs of a study folder: (runs, label, the folder).
StudySide = tuple[pd.DataFrame, str, Path]


def study_sides(folder: str | Path) -> list[StudySide]:
    """The runs of a study folder per controller, each labelled `folder:name`; SeaterBenchError
    for a folder without a controller axis of at least two controllers."""
    runs = refresh_case_ids(load_results(folder), Path(folder) / "manifest.json")
    sides = [(part, f"{Path(folder).name}:{name}", Path(folder)) for name, part in split_by_controller(runs)]
    if len(sides) < 2:
        raise SeaterBenchError(
            f"{folder}: one results folder compares the controllers of its controller axis; this one "
            "has none (give two folders, A and B)"
        )
    return sides


def refresh_case_ids(runs: pd.DataFrame, manifest_path: Path) -> pd.DataFrame:
    """runs with each case_id recomputed by this version of seater-bench, from the scenario in the
    manifest, for every run whose recomputed run_id equals its stored one (the very same spec).

    Why: a case_id is a hash, and its formula has changed once (unused fields left out); a folder
    written before that carries the old ids and would match nothing. A run whose run_id no longer
    matches (another model version, another spec) keeps its stored case_id."""
    from ..scenario.schema import Scenario
    from ..scenario.spec import iter_planned

    # A damaged manifest raises here (ResultStore.manifest); one without a config is an older one.
    config = ResultStore(manifest_path.parent, create=False).manifest().get("config")
    try:
        scenario = Scenario.model_validate(config)
        # The scenario's own runs, as a sweep plans them (a few microseconds a run, no spec built).
        fresh = {planned.run_id: planned.case_id() for planned in iter_planned(scenario)}
    except (ValueError, ValidationError, SeaterBenchError):
        return runs  # not a scenario this version reads: the stored ids are all there is
    return runs.assign(
        case_id=[fresh.get(r, c) for r, c in zip(runs["run_id"], runs["case_id"], strict=True)]
    )


def _verdict(passed: pd.Series) -> str:
    return cell_verdict(int(passed.sum()), len(passed))


def _passed(frame: pd.DataFrame) -> pd.Series:
    return (frame["status"] == RunStatus.OK) & frame["passed"].fillna(False).astype(bool)


def compare(
    a: str | Path | pd.DataFrame | StudySide,
    b: str | Path | pd.DataFrame | StudySide,
    seed: int = 0,
    resamples: int = BOOTSTRAP_RESAMPLES,
) -> Comparison:
    """Compare results B against A (folders, runs frames, or a study folder's controllers as
    study_sides gives them), matched by case_id; see the module."""
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SeaterBenchError(f"--seed: expected a whole number >= 0, got {seed!r}")
    runs_a, label_a = _frame(a)
    runs_b, label_b = _frame(b)
    if label_a == label_b:
        label_a, label_b = f"A ({label_a})", f"B ({label_b})"
    metrics = [
        m
        for m in METRICS
        if m in runs_a
        and m in runs_b
        and np.isfinite(pd.to_numeric(runs_a[m], errors="coerce").astype(float)).any()
    ]
    columns = ["case_id", *KEY, "target_index", "seed", "status", "passed", "fail_reasons", *metrics]
    pairs = runs_a[columns].merge(
        runs_b[["case_id", "status", "passed", "fail_reasons", *metrics]], on="case_id", suffixes=("_a", "_b")
    )
    if pairs.empty:
        raise SeaterBenchError(
            f"{label_a} and {label_b} have no run in common (no case_id matches): they ran different "
            "tasks (cells, targets, seeds, noise or model version)"
        )
    cell_rows, metric_rows = [], []
    for (dt, horizon), cell in pairs.groupby(KEY, sort=True):
        pass_a = _passed(cell.rename(columns={"status_a": "status", "passed_a": "passed"}))
        pass_b = _passed(cell.rename(columns={"status_b": "status", "passed_b": "passed"}))
        verdict_a, verdict_b = _verdict(pass_a), _verdict(pass_b)
        cell_rows.append(
            {
                "dt_s": dt,
                "horizon": horizon,
                "matched": len(cell),
                "pass_rate_a": pass_a.mean(),
                "pass_rate_b": pass_b.mean(),
                "verdict_a": verdict_a,
                "verdict_b": verdict_b,
                "verdicts_agree": verdict_a == verdict_b,
                "runs_changed": int((pass_a != pass_b).sum()),
            }
        )
        both_ok = cell[(cell["status_a"] == RunStatus.OK) & (cell["status_b"] == RunStatus.OK)]
        for number, metric in enumerate(metrics):
            a_values = pd.to_numeric(both_ok[f"{metric}_a"], errors="coerce").astype(float).to_numpy()
            b_values = pd.to_numeric(both_ok[f"{metric}_b"], errors="coerce").astype(float).to_numpy()
            finite = np.isfinite(a_values) & np.isfinite(b_values)
            if not finite.any():
                continue
            a_values, b_values = a_values[finite], b_values[finite]
            # The generator depends on the cell and metric, not on which other cells exist.
            rng_seed = [seed, int(round(dt * 1e6)), int(horizon), number]
            low, high = bootstrap_mean_ci(b_values - a_values, rng_seed, resamples)
            metric_rows.append(
                {
                    "dt_s": dt,
                    "horizon": horizon,
                    "metric": metric,
                    "pairs": int(finite.sum()),
                    "mean_a": float(a_values.mean()),
                    "mean_b": float(b_values.mean()),
                    "diff": float((b_values - a_values).mean()),
                    "ci_low": low,
                    "ci_high": high,
                    # The interval excludes 0: B's mean differs from A's beyond resampling noise.
                    "significant": bool(low > 0 or high < 0),
                    "timing": metric in TIMING_METRICS,
                    "change": _direction(metric, low, high),
                }
            )
    changed = pairs[
        _passed(pairs.rename(columns={"status_a": "status", "passed_a": "passed"})).to_numpy()
        != _passed(pairs.rename(columns={"status_b": "status", "passed_b": "passed"})).to_numpy()
    ]
    changed = changed.assign(
        change=[
            f"{_run_verdict(r.status_a, r.passed_a, r.fail_reasons_a)} -> "
            f"{_run_verdict(r.status_b, r.passed_b, r.fail_reasons_b)}"
            for r in changed.itertuples()
        ]
    )[["case_id", *KEY, "target_index", "seed", "change"]].reset_index(drop=True)
    matched = set(pairs["case_id"])
    unfinished = [
        label
        for label, side in ((label_a, "a"), (label_b, "b"))
        if not (pairs[f"status_{side}"] == RunStatus.OK).any()
    ]
    return Comparison(
        label_a,
        label_b,
        pd.DataFrame(cell_rows),
        pd.DataFrame(metric_rows, columns=METRIC_COLUMNS),
        changed,
        int((~runs_a["case_id"].isin(matched)).sum()),
        int((~runs_b["case_id"].isin(matched)).sum()),
        unfinished,
        (_without_trajectory(a, runs_a), _without_trajectory(b, runs_b)),
        _goal_rule_of(a),
    )


def _goal_rule_of(source: str | Path | pd.DataFrame | StudySide) -> str:
    if isinstance(source, pd.DataFrame):
        return goal_rule_of_config(None)
    if isinstance(source, tuple):
        source = source[2]
    return goal_rule_of_config(ResultStore(source, create=False).manifest().get("config"))


def _without_trajectory(source: str | Path | pd.DataFrame | StudySide, runs: pd.DataFrame) -> int:
    """Finished runs of a results folder whose trajectory it does not store (0 for a frame, or a
    folder without batches: committed results, whose trajectories were never in it)."""
    if isinstance(source, pd.DataFrame):
        return 0
    if isinstance(source, tuple):
        source = source[2]
    store = ResultStore(source, create=False)
    if not store.batch_files():
        return 0
    ok = [str(r) for r in runs.loc[runs["status"] == RunStatus.OK, "run_id"]]
    return int(len(ok) - store.index().has_trajectory(ok).sum())


def _direction(metric: str, low: float, high: float) -> str:
    """'better' / 'worse' when the interval excludes 0 and the registry says which way is better;
    'changed' when it excludes 0 and neither way is; '' inside the noise."""
    if not (low > 0 or high < 0):
        return ""
    direction = BY_NAME[metric].direction if metric in BY_NAME else 0
    if direction == 0:
        return "changed"
    return "better" if (low > 0) == (direction > 0) else "worse"


def _run_verdict(status: str, passed: object, reasons: str) -> str:
    if status != RunStatus.OK:
        return f"run {status}"
    return "PASS" if bool(passed) else f"FAIL ({reasons})" if reasons else "FAIL"


# --- text -------------------------------------------------------------------------------------


def _signed(value: float) -> str:
    return f"{value:+.3g}"


def metric_text(row: pd.Series) -> str:
    """'diff [low, high]' of one metric row, e.g. '-0.012 [-0.02, -0.004]'."""
    return f"{_signed(row['diff'])} [{_signed(row['ci_low'])}, {_signed(row['ci_high'])}]"


def to_markdown(comparison: Comparison) -> str:
    a, b = comparison.label_a, comparison.label_b
    lines = [
        f"**{b} vs {a}** (runs matched by case id; difference = B − A, 95 % paired bootstrap CI)",
        "",
        "| ΔT (s) | N | matched runs | pass rate A → B | verdict A → B | runs that changed verdict |",
        "|---|---|---|---|---|---|",
    ]
    for row in comparison.cells.itertuples():
        agree = "" if row.verdicts_agree else " (differs)"
        lines.append(
            f"| {row.dt_s:g} | {row.horizon} | {row.matched} | {row.pass_rate_a:.0%} → {row.pass_rate_b:.0%} "
            f"| {row.verdict_a} → {row.verdict_b}{agree} | {row.runs_changed} |"
        )
    lines += [
        "",
        "| ΔT (s) | N | metric | mean A | mean B | B − A [95 % CI] | beyond noise (B is) |",
        "|---|---|---|---|---|---|---|",
    ]
    for _, row in comparison.metrics.iterrows():
        timing = " (timing)" if row["timing"] else ""
        lines.append(
            f"| {row['dt_s']:g} | {row['horizon']} | {row['metric']}{timing} | {row['mean_a']:.4g} | "
            f"{row['mean_b']:.4g} | {metric_text(row)} | {row['change'] or 'no'} |"
        )
    if len(comparison.changed):
        lines += [
            "",
            "Runs that changed verdict:",
            "",
            "| ΔT (s) | N | target | seed | A → B |",
            "|---|---|---|---|---|",
        ]
        for row in comparison.changed.itertuples():
            lines.append(f"| {row.dt_s:g} | {row.horizon} | {row.target_index} | {row.seed} | {row.change} |")
    rule = comparison.goal_rule
    lines += ["", comparison.summary() + ".", "", f"{rule[0].upper()}{rule[1:]}."]
    return "\n".join(lines) + "\n"


def to_csv(comparison: Comparison) -> str:
    """One row per (dt, N, metric), with the cell's verdicts beside it."""
    frame = comparison.metrics.merge(comparison.cells, on=KEY, how="left")
    frame = frame.assign(goal_rule=comparison.goal_rule)
    return frame.to_csv(index=False, float_format="%.6g")
