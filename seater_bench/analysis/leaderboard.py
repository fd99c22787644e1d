"""A leaderboard of several controllers on the same tasks: summary, ranks, Friedman, critical difference.

Input: one runs frame with a `controller` column (and optionally `suite`); every other column is a
run's, as load_results gives it. Runs of different controllers on the same task share a case_id.

- A *task* is the set of a suite's runs with the same (dt_s, horizon, target_index, world_index)
  (those of these columns the runs have): a cell and target, or a world and goal, over its seeds.
  A controller's *score* on a task is its pass rate there (a run passes when it finished ok and
  passed; a failed, crashed or timed-out run counts as not passing).
- Ranks: within each task the controllers are ranked by score, 1 the best, ties given the average
  of the ranks they span; a controller's average rank is the mean over the tasks every controller
  ran (complete blocks; tasks some controller lacks are left out and counted).
- Friedman test (scipy.stats.friedmanchisquare, which corrects for ties) of "every controller is
  as good as every other", and Iman and Davenport's F form of it,
  F_F = (N - 1) chi2 / (N (k - 1) - chi2) with (k - 1, (k - 1)(N - 1)) degrees of freedom.
- Post-hoc: the Nemenyi test. Two controllers differ when their average ranks differ by at least
  the critical difference CD = q_alpha sqrt(k (k + 1) / (6 N)), q_alpha from Table 5(a) of
  Demšar, "Statistical Comparisons of Classifiers over Multiple Data Sets", JMLR 7:1-30, 2006
  (the Studentized range statistic divided by sqrt 2). Beside it, for each pair, the Wilcoxon
  signed-rank test on the per-task scores (scipy.stats.wilcoxon) with Holm's step-down correction
  over all pairs, which Demšar (section 3.2.2 and 4) finds more powerful than Nemenyi.
- Paired differences: for each pair (A, B), over the cases both ran, the mean of the per-case
  differences of passing (B - A, in pass-rate points) and of SPL, with a 95 % percentile bootstrap
  interval resampling the cases (analysis.stats.bootstrap_mean_ci, seeded by the pair).
- Stability: the tasks resampled with replacement `resamples` times; for each controller the share
  of resamples in which its average rank is the best (a tie for the best counts for each).

No printing, no file I/O: report.leaderboard_output loads folders and renders.
"""

from __future__ import annotations

import itertools
import math
import warnings
from dataclasses import dataclass, field
from types import ModuleType

import numpy as np
import pandas as pd

from ..errors import SeaterBenchError
from ..runs.status import RunStatus
from .stats import BOOTSTRAP_RESAMPLES, bootstrap_mean_ci, wilson_interval

TASK_COLUMNS = ("dt_s", "horizon", "target_index", "world_index")
ALPHA = 0.05
# Demšar 2006, Table 5(a): critical values q_alpha of the two-tailed Nemenyi test, k = 2 ... 10.
NEMENYI_Q = {
    0.05: (1.960, 2.343, 2.569, 2.728, 2.850, 2.949, 3.031, 3.102, 3.164),
    0.10: (1.645, 2.052, 2.291, 2.459, 2.589, 2.693, 2.780, 2.855, 2.920),
}
# Averages of the summary: (column of the runs, label); left out when the runs have no such column.
AVERAGED = (("time_efficiency", "time efficiency"), ("spl", "SPL"), ("collision_count", "collisions"))
SOLVE_P50_QUANTILE, SOLVE_P99_QUANTILE = 0.50, 0.99


def _scipy_stats() -> ModuleType:
    """scipy.stats, imported on first use: a second of the report's start-up, which a report of
    one controller (no leaderboard) does not need."""
    from scipy import stats

    return stats


def nemenyi_critical_difference(k: int, n: int, alpha: float = ALPHA) -> float:
    """CD = q_alpha sqrt(k (k + 1) / (6 N)) (Demšar 2006, eq. after Table 5; q from Table 5(a))."""
    if alpha not in NEMENYI_Q:
        raise SeaterBenchError(f"alpha: Demšar's table has 0.05 and 0.10, got {alpha}")
    if not 2 <= k <= len(NEMENYI_Q[alpha]) + 1:
        raise SeaterBenchError(f"the Nemenyi table covers 2 to 10 controllers, got {k}")
    if n < 1:
        raise SeaterBenchError("the critical difference needs at least one task")
    return NEMENYI_Q[alpha][k - 2] * math.sqrt(k * (k + 1) / (6.0 * n))


def passed(runs: pd.DataFrame) -> pd.Series:
    """True for a run that finished ok and passed."""
    return (runs["status"] == RunStatus.OK) & runs["passed"].fillna(False).astype(bool)


def task_columns(runs: pd.DataFrame) -> list[str]:
    """The columns that name a task: the suite and those of TASK_COLUMNS the runs have values in."""
    present = [c for c in TASK_COLUMNS if c in runs and runs[c].notna().any()]
    return ["suite", *present] if "suite" in runs else present


def task_scores(runs: pd.DataFrame) -> pd.DataFrame:
    """Pass rate per task (rows, a MultiIndex of task_columns) and controller (columns); NaN
    where a controller has no run of the task."""
    key = task_columns(runs)
    frame = runs.assign(_passed=passed(runs).astype(float))
    scores = frame.pivot_table(index=key, columns="controller", values="_passed", aggfunc="mean")
    return scores.reindex(columns=list(dict.fromkeys(runs["controller"])))


def rank_matrix(scores: pd.DataFrame) -> pd.DataFrame:
    """Ranks within each task (row): 1 for the highest score, ties get the average rank."""
    values = scores.to_numpy(dtype=float)
    ranks = np.array([_scipy_stats().rankdata(-row) for row in values]).reshape(values.shape)
    return pd.DataFrame(ranks, index=scores.index, columns=scores.columns)


@dataclass(frozen=True)
class Friedman:
    statistic: float  # chi2_F, tie-corrected (scipy)
    p_value: float
    iman_davenport: float  # F_F
    iman_davenport_p: float
    k: int
    n: int


def friedman(scores: pd.DataFrame) -> Friedman | None:
    """The Friedman test over complete tasks; None for fewer than 3 controllers or 2 tasks (scipy's
    test needs both). Every task a tie of all controllers: chi2 = 0, p = 1 (no evidence)."""
    n, k = scores.shape
    if k < 3 or n < 2:
        return None
    columns = [scores[c].to_numpy(dtype=float) for c in scores.columns]
    if all(np.ptp(row) == 0 for row in scores.to_numpy(dtype=float)):
        return Friedman(0.0, 1.0, 0.0, 1.0, k, n)
    result = _scipy_stats().friedmanchisquare(*columns)
    chi2, p = float(result.statistic), float(result.pvalue)
    f, f_p = iman_davenport(chi2, n, k)
    return Friedman(chi2, p, f, f_p, k, n)


def iman_davenport(chi2: float, n: int, k: int) -> tuple[float, float]:
    """F_F = (N - 1) chi2 / (N (k - 1) - chi2) and its p-value on F(k - 1, (k - 1)(N - 1))
    (Demšar 2006, section 3.2.2); (inf, 0) when chi2 reaches N (k - 1) (one ranking in every task)."""
    denominator = n * (k - 1) - chi2
    if denominator <= 0:
        return math.inf, 0.0
    f = (n - 1) * chi2 / denominator
    return f, float(_scipy_stats().f.sf(f, k - 1, (k - 1) * (n - 1)))


def holm(p_values: list[float]) -> list[float]:
    """Holm's step-down adjusted p-values (each at most 1, monotone in the sorted order)."""
    order = sorted(range(len(p_values)), key=lambda i: p_values[i])
    adjusted = [1.0] * len(p_values)
    running = 0.0
    for step, i in enumerate(order):
        running = max(running, min(1.0, (len(p_values) - step) * p_values[i]))
        adjusted[i] = running
    return adjusted


def _wilcoxon(a: np.ndarray, b: np.ndarray) -> float:
    """Two-sided Wilcoxon signed-rank p of b - a (zero differences dropped); 1 when all are zero."""
    if np.all(a == b):
        return 1.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # scipy's note that ties force the normal approximation
        return float(_scipy_stats().wilcoxon(b, a, zero_method="wilcox").pvalue)


def cliques(average_ranks: pd.Series, cd: float) -> list[list[str]]:
    """Maximal groups of controllers (in rank order) whose average ranks lie within `cd` of each
    other: the thick bars of the critical-difference diagram. Groups of one are left out."""
    ordered = average_ranks.sort_values()
    names, values = list(ordered.index), ordered.to_numpy(dtype=float)
    groups: list[list[str]] = []
    for i in range(len(names)):
        j = i
        while j + 1 < len(names) and values[j + 1] - values[i] < cd:
            j += 1
        group = names[i : j + 1]
        if len(group) > 1 and not any(set(group) <= set(g) for g in groups):
            groups.append(group)
    return groups


@dataclass(frozen=True)
class Board:
    """One leaderboard: of a suite, or overall. Controllers in `summary` are in rank order."""

    name: str
    summary: pd.DataFrame  # one row per controller
    scores: pd.DataFrame  # complete tasks x controllers: pass rates
    ranks: pd.DataFrame  # the same shape: ranks
    average_ranks: pd.Series
    friedman: Friedman | None
    critical_difference: float | None  # Nemenyi at ALPHA
    groups: list[list[str]]  # not significantly different (Nemenyi)
    pairs: pd.DataFrame  # one row per pair of controllers
    stability: pd.Series  # per controller: share of task resamples with it on top
    tasks_left_out: int  # tasks some controller did not run
    missing_columns: list[str]  # summary columns the runs lack (time_efficiency ...)

    @property
    def top(self) -> list[str]:
        """The controller(s) with the best average rank."""
        if self.average_ranks.empty:
            return []
        best = float(self.average_ranks.min())
        return [str(c) for c, r in self.average_ranks.items() if r <= best + 1e-12]


def _mean_valid(values: pd.Series) -> tuple[float, int]:
    x = pd.to_numeric(values, errors="coerce").astype(float).to_numpy()
    x = x[np.isfinite(x)]
    return (float(x.mean()) if len(x) else math.nan), len(x)


def _solve_columns(runs: pd.DataFrame) -> tuple[str, str]:
    """(per-run median, per-run max) solve time columns of the real-time rule's clock."""
    clocks = set(runs.get("real_time_clock", pd.Series(dtype=str)).dropna().astype(str))
    if clocks == {"wall"}:
        return "solve_time_median_s", "solve_time_max_s"
    return "solve_cpu_time_median_s", "solve_cpu_time_max_s"


def summary_row(runs: pd.DataFrame) -> dict[str, object]:
    """One controller's runs: pass rate with its Wilson interval, each average with its number of
    valid values (finite, of runs that finished ok), real-time failures, solve-time p50 / p99."""
    ok = runs[runs["status"] == RunStatus.OK]
    k, n = int(passed(runs).sum()), len(runs)
    low, high = wilson_interval(k, n)
    row: dict[str, object] = {
        "runs": n,
        "passed": k,
        "pass_rate": k / n if n else math.nan,
        "pass_rate_ci_low": low,
        "pass_rate_ci_high": high,
    }
    for column, _ in AVERAGED:
        if column in runs:
            row[column], row[f"{column}_valid"] = _mean_valid(ok[column])
    reasons = ok["fail_reasons"].fillna("").astype(str) if "fail_reasons" in ok else pd.Series(dtype=str)
    row["real_time_failures"] = int(reasons.str.split(";").map(lambda r: "real_time" in r).sum())
    row["real_time_valid"] = len(ok)
    median_column, max_column = _solve_columns(ok)
    for name, column, q in (
        ("solve_p50_s", median_column, SOLVE_P50_QUANTILE),
        ("solve_p99_s", max_column, SOLVE_P99_QUANTILE),
    ):
        values = pd.to_numeric(ok.get(column, pd.Series(dtype=float)), errors="coerce").astype(float)
        values = values[np.isfinite(values)]
        row[name] = float(np.quantile(values, q)) if len(values) else math.nan
        row[f"{name}_valid"] = len(values)
    row["solve_clock"] = "wall" if median_column == "solve_time_median_s" else "cpu"
    return row


def _pair_rows(
    runs: pd.DataFrame, scores: pd.DataFrame, order: list[str], seed: int, resamples: int
) -> pd.DataFrame:
    rows = []
    by_controller = {c: group.set_index("case_id") for c, group in runs.groupby("controller", sort=False)}
    for i, j in itertools.combinations(range(len(order)), 2):
        a, b = order[i], order[j]
        common = by_controller[a].index.intersection(by_controller[b].index)
        ra, rb = by_controller[a].loc[common], by_controller[b].loc[common]
        row: dict[str, object] = {"a": a, "b": b, "cases": len(common)}
        d_pass = passed(rb).astype(float).to_numpy() - passed(ra).astype(float).to_numpy()
        row["pass_diff"] = float(d_pass.mean()) if len(d_pass) else math.nan
        row["pass_ci_low"], row["pass_ci_high"] = bootstrap_mean_ci(d_pass, [seed, i, j, 0], resamples)
        if "spl" in runs:
            both_ok = ((ra["status"] == RunStatus.OK) & (rb["status"] == RunStatus.OK)).to_numpy()
            d_spl = (
                pd.to_numeric(rb["spl"], errors="coerce").to_numpy(dtype=float)
                - pd.to_numeric(ra["spl"], errors="coerce").to_numpy(dtype=float)
            )[both_ok]
            d_spl = d_spl[np.isfinite(d_spl)]
            row["spl_pairs"] = len(d_spl)
            row["spl_diff"] = float(d_spl.mean()) if len(d_spl) else math.nan
            row["spl_ci_low"], row["spl_ci_high"] = bootstrap_mean_ci(d_spl, [seed, i, j, 1], resamples)
        if len(scores) >= 1:
            row["wilcoxon_p"] = _wilcoxon(scores[a].to_numpy(dtype=float), scores[b].to_numpy(dtype=float))
        rows.append(row)
    frame = pd.DataFrame(rows)
    if "wilcoxon_p" in frame:
        frame["wilcoxon_p_holm"] = holm(list(frame["wilcoxon_p"]))
    return frame


def top_stability(ranks: pd.DataFrame, seed: int, resamples: int = BOOTSTRAP_RESAMPLES) -> pd.Series:
    """Per controller: the share of `resamples` resamples of the tasks (rows of `ranks`, with
    replacement, numpy default_rng(seed)) in which its average rank is the best (ties count for each)."""
    matrix = ranks.to_numpy(dtype=float)
    if len(matrix) == 0:
        return pd.Series(math.nan, index=ranks.columns)
    rng = np.random.default_rng(seed)
    averages = matrix[rng.integers(0, len(matrix), size=(resamples, len(matrix)))].mean(axis=1)
    on_top = averages <= averages.min(axis=1, keepdims=True) + 1e-12
    return pd.Series(on_top.mean(axis=0), index=ranks.columns)


def board(runs: pd.DataFrame, name: str, seed: int = 0, resamples: int = BOOTSTRAP_RESAMPLES) -> Board:
    """The leaderboard of these runs (one suite, or every suite's tasks together)."""
    for column in ("controller", "case_id", "status", "passed"):
        if column not in runs:
            raise SeaterBenchError(f"{name}: the runs have no {column} column")
    controllers = list(dict.fromkeys(runs["controller"]))
    if len(controllers) < 2:
        raise SeaterBenchError(f"{name}: a leaderboard needs at least 2 controllers, got {len(controllers)}")
    all_scores = task_scores(runs)
    scores = all_scores.dropna()
    ranks = rank_matrix(scores)
    average = ranks.mean() if len(ranks) else pd.Series(math.nan, index=scores.columns)
    summary = pd.DataFrame({c: summary_row(g) for c, g in runs.groupby("controller", sort=False)}).T
    summary.index.name = "controller"
    numeric = [c for c in summary.columns if c != "solve_clock"]
    summary[numeric] = summary[numeric].apply(pd.to_numeric)
    summary.insert(0, "average_rank", average.reindex(summary.index))
    summary = summary.sort_values(["average_rank", "pass_rate"], ascending=[True, False], kind="stable")
    order = [str(c) for c in summary.index]
    k, n = len(controllers), len(scores)
    cd = nemenyi_critical_difference(k, n) if n >= 1 and 2 <= k <= 10 else None
    return Board(
        name=name,
        summary=summary,
        scores=scores[order],
        ranks=ranks[order],
        average_ranks=average.reindex(order),
        friedman=friedman(scores[order]),
        critical_difference=cd,
        groups=cliques(average.reindex(order), cd) if cd is not None else [],
        pairs=_pair_rows(runs, scores, order, seed, resamples),
        stability=top_stability(ranks[order], seed, resamples),
        tasks_left_out=len(all_scores) - len(scores),
        missing_columns=[c for c, _ in AVERAGED if c not in runs],
    )


@dataclass(frozen=True)
class Leaderboard:
    suites: list[Board]
    overall: Board | None  # every suite's tasks together; None with one suite (it is the suite's)
    single: list[str]  # suites with one controller: nothing to rank, left out
    # Each board's goal rule (scenario/goal_rule.py), from the runs' goal_rule column if given.
    goal_rules: dict[str, str] = field(default_factory=dict)

    @property
    def boards(self) -> list[Board]:
        return [*self.suites, *([self.overall] if self.overall is not None else [])]


def leaderboard(runs: pd.DataFrame, seed: int = 0, resamples: int = BOOTSTRAP_RESAMPLES) -> Leaderboard:
    """Per suite (the `suite` column; one suite if there is none) and, with several, overall."""
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SeaterBenchError(f"--seed: expected a whole number >= 0, got {seed!r}")
    if "suite" not in runs:
        runs = runs.assign(suite="all")
    duplicated = runs.duplicated(["controller", "case_id"])
    if duplicated.any():
        row = runs[duplicated].iloc[0]
        raise SeaterBenchError(
            f"controller {row['controller']}: case_id {row['case_id']} appears more than once; a "
            "controller must have one run per task and seed"
        )
    groups = dict(list(runs.groupby("suite", sort=False)))
    single = [str(s) for s, g in groups.items() if g["controller"].nunique() < 2]
    ranked = [s for s in groups if str(s) not in single]
    if not ranked:
        raise SeaterBenchError("a leaderboard needs a suite that at least 2 controllers ran")
    suites = [board(groups[s], str(s), seed, resamples) for s in ranked]
    kept = runs[runs["suite"].isin(ranked)]
    overall = board(kept, "overall", seed, resamples) if len(suites) > 1 else None
    rules: dict[str, str] = {}
    if "goal_rule" in runs:  # load_study's column: what each suite's folders were judged by
        for name, group in [*((s, groups[s]) for s in ranked), ("overall", kept)]:
            rules[str(name)] = "; ".join(sorted(set(group["goal_rule"].astype(str))))
    return Leaderboard(suites, overall, single, rules)
