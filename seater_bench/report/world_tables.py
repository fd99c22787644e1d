"""Worlds sweeps as people read them: one difficulty score per world, the
worlds' quintiles of it, and per (dt, N) cell the pass rate (Wilson interval) and the navigation
means in each quintile (docs/report.md#worlds-pass-rate-by-difficulty).

The difficulty score of a world is the mean, over BARN's five difficulty metrics, of the world's
percentile rank among the sweep's worlds, each metric oriented so that larger is harder (closest
obstacle, visibility and characteristic dimension: smaller is harder; dispersion and tortuosity:
larger is harder). Rank r (1..n, ties averaged) of n worlds gives (r - 1) / (n - 1): 0 the easiest
world of the sweep on that metric, 1 the hardest (0.5 for a sweep of one world). A world with
several goals counts once per goal: each goal has its own path and its own five numbers.

Quintiles are taken over the worlds, not the runs: the worlds sorted by score (ties by world
index, then goal) are split into 5 groups as equal as possible (numpy.array_split: the first
groups one larger), fewer when there are fewer worlds. Every run on a world belongs to its
world's quintile, failed runs included.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pandas as pd

from ..analysis.stats import wilson_interval
from ..runs.status import RunStatus
from ..text import latex_table, markdown_table

# BARN's five metrics (docs/metrics.md#world-difficulty) -> whether a larger value is harder.
DIFFICULTY_METRICS = {
    "world_closest_obstacle_m": False,
    "world_average_visibility_m": False,
    "world_dispersion": True,
    "world_characteristic_dimension_m": False,
    "world_tortuosity": True,
}
QUINTILES = 5
# The means of each (cell, quintile), over its finished runs with a finite value.
MEANS = {
    "position_error_m": "position error (m)",
    "time_to_goal_s": "time to goal (s)",
    "spl": "SPL",
    "barn_score": "BARN score",
}
WORLD_KEY = ["world_index", "target_index"]  # one world and goal: one path, one difficulty
# The cell the plots and the findings single out when a sweep has it: the paper's choice.
PAPER_CELL = (0.5, 20)


def has_worlds(runs: pd.DataFrame) -> bool:
    """Whether a sweep's runs carry their worlds (a scenario with a `world:` section)."""
    return (
        "world_index" in runs
        and all(c in runs for c in DIFFICULTY_METRICS)
        and bool(runs["world_index"].notna().any())
    )


def world_scores(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per world and goal of the runs: world_index, target_index, the five metrics,
    `difficulty` (the score, 0 easiest .. 1 hardest) and `quintile` (1 easiest .. at most 5),
    sorted from the easiest world to the hardest."""
    worlds = (
        runs.dropna(subset=["world_index"])
        .drop_duplicates(WORLD_KEY)[WORLD_KEY + list(DIFFICULTY_METRICS)]
        .reset_index(drop=True)
    )
    worlds["world_index"] = worlds["world_index"].astype(int)
    count = len(worlds)
    ranks = pd.DataFrame(index=worlds.index)
    for column, larger_is_harder in DIFFICULTY_METRICS.items():
        # Ascending ranks give the largest value rank n: flip the metrics where smaller is harder.
        values = pd.to_numeric(worlds[column], errors="coerce")
        rank = values.rank(method="average", ascending=larger_is_harder)
        ranks[column] = (rank - 1) / (count - 1) if count > 1 else 0.5
    worlds["difficulty"] = ranks.mean(axis=1)
    worlds = worlds.sort_values(["difficulty", *WORLD_KEY], kind="stable").reset_index(drop=True)
    groups = np.array_split(np.arange(count), min(QUINTILES, count))
    worlds["quintile"] = 0
    for number, members in enumerate(groups, start=1):
        worlds.loc[members, "quintile"] = number
    return worlds


def passed_mask(runs: pd.DataFrame) -> pd.Series:
    """Runs that finished ok and passed (a failed run never passes)."""
    return (runs["status"] == RunStatus.OK) & runs["passed"].fillna(False).astype(bool)


def finite(values: pd.Series) -> pd.Series:
    numbers = pd.to_numeric(values, errors="coerce")
    return numbers[np.isfinite(numbers)]


def quintile_table(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per (dt_s, horizon, quintile): the quintile's difficulty range over all its worlds,
    how many worlds and runs the cell has in it, the pass rate (all runs, failed ones as not
    passing) with its Wilson interval, and each of MEANS over the runs that finished ok with a
    finite value, with that count (`<metric>_valid`; `runs` is the count they are out of)."""
    scores = world_scores(runs)
    ranges = scores.groupby("quintile")["difficulty"].agg(["min", "max"])
    tagged = runs.dropna(subset=["world_index"]).astype({"world_index": int})
    tagged = tagged.merge(scores[[*WORLD_KEY, "quintile"]], on=WORLD_KEY, how="inner")
    rows = []
    for (dt, horizon, quintile), group in tagged.groupby(["dt_s", "horizon", "quintile"], sort=True):
        ok = group[group["status"] == RunStatus.OK]
        passed = int(passed_mask(group).sum())
        row = {
            "dt_s": dt,
            "horizon": horizon,
            "quintile": int(quintile),
            "difficulty_low": ranges.loc[quintile, "min"],
            "difficulty_high": ranges.loc[quintile, "max"],
            "worlds": len(group.drop_duplicates(WORLD_KEY)),
            "runs": len(group),
            "failed_runs": len(group) - len(ok),
            "passed_runs": passed,
            "pass_rate": passed / len(group),
        }
        row["pass_rate_ci_low"], row["pass_rate_ci_high"] = wilson_interval(passed, len(group))
        for metric in MEANS:
            values = finite(ok[metric]) if metric in ok else pd.Series(dtype=float)
            row[metric] = values.mean() if len(values) else float("nan")
            row[f"{metric}_valid"] = len(values)
        rows.append(row)
    return pd.DataFrame(rows)


# --- rendering --------------------------------------------------------------------------------

TITLE = (
    "Pass rate by world difficulty: per (ΔT, N) cell, the worlds' quintiles of the difficulty score "
    "(mean percentile rank of BARN's five metrics, 0 easiest, 1 hardest; "
    "docs/metrics.md#the-difficulty-score-tables-and-report). "
    "Means are over the runs that finished ok with a value, shown as (n valid / n runs)."
)


def quintile_label(quintile: int, count: int) -> str:
    """'Q1 (easiest)' .. 'Q5 (hardest)' of `count` groups."""
    if count == 1:
        return "Q1 (all)"
    return f"Q{quintile}" + (" (easiest)" if quintile == 1 else " (hardest)" if quintile == count else "")


def mean_text(row: pd.Series, metric: str) -> str:
    """'0.123 (8/10)': the mean and how many of the runs it covers; '— (0/10)' without a value."""
    valid, total = int(row[f"{metric}_valid"]), int(row["runs"])
    value = row[metric]
    return f"{'—' if pd.isna(value) else f'{value:.3f}'} ({valid}/{total})"


def display_rows(table: pd.DataFrame) -> tuple[list[str], list[list[str]]]:
    count = int(table["quintile"].max()) if len(table) else 0
    header = ["ΔT (s)", "N", "quintile", "difficulty", "worlds", "pass rate", "pass rate 95 % CI (Wilson)"]
    header += list(MEANS.values())
    body = []
    for _, row in table.iterrows():
        cells = [
            f"{row['dt_s']:g}",
            str(int(row["horizon"])),
            quintile_label(int(row["quintile"]), count),
            f"{row['difficulty_low']:.2f}–{row['difficulty_high']:.2f}",
            str(int(row["worlds"])),
            f"{row['pass_rate']:.0%} ({int(row['passed_runs'])}/{int(row['runs'])})",
            f"{row['pass_rate_ci_low']:.0%}–{row['pass_rate_ci_high']:.0%}",
        ]
        cells += [mean_text(row, metric) for metric in MEANS]
        body.append(cells)
    return header, body


def render_quintiles(table: pd.DataFrame, fmt: str) -> str:
    """The quintile table as 'md' (with its title), 'csv' or 'tex' text."""
    return render_titled(table, fmt, TITLE, display_rows)


def render_titled(
    table: pd.DataFrame,
    fmt: str,
    title: str,
    rows: Callable[[pd.DataFrame], tuple[list[str], list[list[str]]]],
) -> str:
    """A table of the report as 'md' (its title, then the header and body of `rows`), 'csv' (its
    columns as they are) or 'tex' (the title as a comment)."""
    if fmt == "csv":
        return table.to_csv(index=False, float_format="%.6g")
    if fmt == "tex":
        return f"% {title}\n" + latex_table(*rows(table)) + "\n"
    return title + "\n\n" + "\n".join(markdown_table(*rows(table))) + "\n"


def reference_cell(cells: list[tuple[float, int]]) -> tuple[float, int] | None:
    """The cell the world pictures are of: the paper's (0.5, 20) if the sweep has it, else the
    largest ΔT at its longest horizon."""
    if not cells:
        return None
    if PAPER_CELL in cells:
        return PAPER_CELL
    dt = max(c[0] for c in cells)
    return dt, max(h for d, h in cells if d == dt)


MAX_SERIES = 6


def series_cells(cells: list[tuple[float, int]]) -> list[tuple[float, int]]:
    """The cells drawn as marker series: every cell of a sweep of at most MAX_SERIES, else the
    reference cell and the shortest horizon at its ΔT."""
    cells = sorted(cells)
    if len(cells) <= MAX_SERIES:
        return cells
    reference = reference_cell(cells)
    assert reference is not None
    short = (reference[0], min(h for d, h in cells if d == reference[0]))
    return sorted({reference, short})
