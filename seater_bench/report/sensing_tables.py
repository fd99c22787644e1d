"""A worlds sweep with a `world.sensing` axis as people read it: per (dt, N) cell and sensing
(runs.csv's `world_sensing`, in the order the sweep first ran them), the pass rate with its
Wilson interval, the runs that collided, the commonest failure and the mean time to goal of the
runs that passed (docs/sensing.md#the-pass-rate-by-sensing). Every sensing of a cell runs on the
same worlds, goals and seeds, so the rows of a cell compare like with like."""

from __future__ import annotations

from collections import Counter

import pandas as pd

from ..analysis.stats import wilson_interval
from .world_tables import finite, passed_mask, render_titled

SENSING_COLUMN = "world_sensing"
TITLE = (
    "Pass rate by sensing: per (ΔT, N) cell, what the controller saw of each world "
    "(world.sensing, docs/sensing.md); collisions and the verdict are judged on the whole world."
)
HEADER = (
    "ΔT (s)",
    "N",
    "sensing",
    "pass rate",
    "95 % CI (Wilson)",
    "collided",
    "commonest failure",
    "time to goal (s), passed",
)


def has_sensing(runs: pd.DataFrame) -> bool:
    """Whether the runs carry a sensing axis: more than one `world_sensing` among them."""
    return SENSING_COLUMN in runs and runs[SENSING_COLUMN].dropna().nunique() > 1


def _commonest_failure(group: pd.DataFrame) -> str:
    reasons: Counter[str] = Counter()
    for text in group.loc[~passed_mask(group), "fail_reasons"].fillna(""):
        reasons.update(reason for reason in str(text).split(";") if reason)
    failed_runs = int((group["status"] != "ok").sum())
    if failed_runs:
        reasons["run failed"] += failed_runs
    if not reasons:
        return "-"
    reason, count = reasons.most_common(1)[0]
    return f"{reason} {count}"


def sensing_table(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per (dt_s, horizon, sensing): runs, passed_runs, pass_rate and its Wilson
    interval (failed runs count as not passing), collided (runs with a collision), the
    commonest failure reason and the mean time to goal over the passed runs."""
    order = {label: i for i, label in enumerate(dict.fromkeys(runs[SENSING_COLUMN].dropna()))}
    tagged = runs.dropna(subset=[SENSING_COLUMN]).assign(_order=lambda f: f[SENSING_COLUMN].map(order))
    rows = []
    for (dt, horizon, _), group in tagged.groupby(["dt_s", "horizon", "_order"], sort=True):
        passed = passed_mask(group)
        count = len(group)
        low, high = wilson_interval(int(passed.sum()), count)
        collisions = pd.to_numeric(group.get("collision_count", pd.Series(dtype=float)), errors="coerce")
        times = finite(group.loc[passed, "time_to_goal_s"]) if "time_to_goal_s" in group else pd.Series()
        rows.append(
            {
                "dt_s": dt,
                "horizon": int(horizon),
                "sensing": group[SENSING_COLUMN].iloc[0],
                "runs": count,
                "passed_runs": int(passed.sum()),
                "pass_rate": passed.sum() / count,
                "pass_rate_ci_low": low,
                "pass_rate_ci_high": high,
                "collided": int((collisions.fillna(0) > 0).sum()),
                "commonest_failure": _commonest_failure(group),
                "time_to_goal_s": times.mean() if len(times) else float("nan"),
            }
        )
    return pd.DataFrame(rows)


def display_rows(table: pd.DataFrame) -> tuple[list[str], list[list[str]]]:
    body = [
        [
            f"{row.dt_s:g}",
            str(row.horizon),
            str(row.sensing),
            f"{row.pass_rate:.0%} ({row.passed_runs}/{row.runs})",
            f"{row.pass_rate_ci_low:.0%}–{row.pass_rate_ci_high:.0%}",
            str(row.collided),
            str(row.commonest_failure),
            "—" if pd.isna(row.time_to_goal_s) else f"{row.time_to_goal_s:.1f}",
        ]
        for row in table.itertuples(index=False)
    ]
    return list(HEADER), body


def render_sensing(table: pd.DataFrame, fmt: str) -> str:
    """The sensing table as 'md' (with its title), 'csv' or 'tex' text."""
    return render_titled(table, fmt, TITLE, display_rows)
