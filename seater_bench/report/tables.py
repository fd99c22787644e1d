"""Tables in the paper's layouts, with pass/fail and the paper's numbers beside ours.

Tables 1-2 (`cell_table`): a cell is one (dt, N). Its numbers are means (and standard deviations)
over its runs (targets x seeds) that finished ok, each with a 95 % Student's t interval of the
mean (`<column>_ci_low`, `<column>_ci_high`). Its pass rate is the share of all its runs, failed
ones included, that passed, with a 95 % Wilson interval (`pass_rate_ci_low`, `pass_rate_ci_high`);
the cell's verdict is PASS when at least half of its runs pass (analysis.cells).

Tables 3-4 (`trial_table`, waypoint runs): one row per trial (seed, in order: trial 1 is the
first seed) with the paper's trial of the same number beside it, then the average over trials and
the minimum over trials (of the obstacle distance: the paper's "Average" row of Table 4 prints the
minimum of its trials), and the ratio of our average to the paper's.
"""

from __future__ import annotations

import re
from collections import Counter
from pathlib import Path

import pandas as pd

from ..analysis.cells import cell_verdict
from ..analysis.stats import mean_ci, wilson_interval
from ..runs.status import RunStatus
from ..scenario.goal_rule import goal_rule_of_config
from ..scenario.metric_registry import BY_NAME
from ..text import latex_table, markdown_table
from .paper import paper_cells
from .paper import paper_table as paper_numbers
from .sensing_tables import has_sensing, render_sensing, sensing_table
from .world_tables import has_worlds, quintile_table, render_quintiles


def _in_paper(name: str) -> tuple[str, str]:
    """(its column in the shipped paper CSVs, the paper's label) of a metric the paper reports."""
    metric = BY_NAME[name]
    if metric.paper_key is None or metric.paper_column is None:
        raise ValueError(f"the paper reports no metric {name}")
    return metric.paper_key, metric.paper_column


# The paper's columns of Tables 1-2: column of the paper's CSV -> (its label, the run metric we
# report under it), from the metric registry.
PAPER_COLUMNS = {
    _in_paper(name)[0]: (_in_paper(name)[1], name)
    for name in ("wall_time_s", "solve_time_max_s", "position_error_m", "rotation_error_rad")
}


def _reason_counts(reasons: pd.Series) -> str:
    counts = Counter(r for text in reasons for r in str(text).split(";") if r)
    return ", ".join(f"{name} {count}/{len(reasons)}" for name, count in counts.most_common())


def cell_table(runs: pd.DataFrame, paper_table: int | None = None) -> pd.DataFrame:
    """One row per (dt_s, horizon): our aggregates, pass rate, verdict; the paper's if given."""
    rows = []
    for (dt, horizon), cell in runs.groupby(["dt_s", "horizon"], sort=True):
        ok = cell[cell["status"] == RunStatus.OK]
        passed = ok["passed"].astype(bool)
        row = {"dt_s": dt, "horizon": horizon, "runs": len(cell), "failed_runs": len(cell) - len(ok)}
        for column, (_, metric) in PAPER_COLUMNS.items():
            row[column] = ok[metric].mean()
            row[f"{column}_std"] = ok[metric].std(ddof=0)
            row[f"{column}_ci_low"], row[f"{column}_ci_high"] = mean_ci(ok[metric])
        row["sim_time_s"] = ok["sim_time_s"].mean()
        row["solve_time_total_s"] = ok["solve_time_total_s"].mean()
        row["solve_time_max_s_worst"] = ok["solve_time_max_s"].max()
        row["pass_rate"] = passed.sum() / len(cell)
        row["pass_rate_ci_low"], row["pass_rate_ci_high"] = wilson_interval(int(passed.sum()), len(cell))
        row["verdict"] = cell_verdict(int(passed.sum()), len(cell))
        if "real_time_margin" in ok and ok["real_time_margin"].notna().any():  # the normalised rule
            row["real_time_margin_min"] = ok["real_time_margin"].min()
            row["real_time_marginal_runs"] = int((ok["real_time_verdict"] == "marginal").sum())
        failures = list(ok.loc[~passed, "fail_reasons"]) + [
            "run_" + s for s in cell.loc[cell["status"] != RunStatus.OK, "status"]
        ]
        row["failed_thresholds"] = _reason_counts(pd.Series(failures, dtype=str)) if failures else ""
        rows.append(row)
    table = pd.DataFrame(rows)
    if paper_table is None or table.empty:
        return table
    paper = paper_cells(paper_table).rename(
        columns={c: f"paper_{c}" for c in [*PAPER_COLUMNS, "verdict", "fail_reasons"]}
    )
    table = table.merge(paper, on=["dt_s", "horizon"], how="left")
    # None where the paper has no such cell.
    table["verdicts_agree"] = [
        None if pd.isna(theirs) else ours == theirs
        for ours, theirs in zip(table["verdict"], table["paper_verdict"])
    ]
    return table


# --- rendering --------------------------------------------------------------------------------


def _number(value: float, digits: int = 3) -> str:
    return "—" if pd.isna(value) else f"{value:.{digits}f}"


CI_HEADER = "95 % CI (t)"
PASS_CI_HEADER = "pass rate 95 % CI (Wilson)"


def ci_text(row: pd.Series, column: str, digits: int = 3) -> str:
    """'[low, high]' of a column's t interval; '—' where it is undefined (fewer than 2 runs).
    (A t interval of a non-negative metric can reach below 0 when the runs spread widely.)"""
    low, high = row.get(f"{column}_ci_low"), row.get(f"{column}_ci_high")
    if low is None or pd.isna(low):
        return "—"
    return f"[{low:.{digits}f}, {high:.{digits}f}]"


def pass_ci_text(row: pd.Series) -> str:
    low, high = row.get("pass_rate_ci_low"), row.get("pass_rate_ci_high")
    return "—" if low is None or pd.isna(low) else f"{low:.0%}–{high:.0%}"


MARGIN_HEADER = "real-time margin (min; marginal runs)"


def margin_text(row: pd.Series) -> str:
    """The cell's lowest deadline / normalised max and how many runs fell in the marginal band."""
    margin = row.get("real_time_margin_min")
    if margin is None or pd.isna(margin):
        return "—"
    return f"{margin:.2f}× ({int(row['real_time_marginal_runs'])} marginal)"


def _display_rows(table: pd.DataFrame) -> tuple[list[str], list[list[str]]]:
    has_paper = "paper_verdict" in table
    has_margin = "real_time_margin_min" in table  # only under thresholds.real_time_clock: normalised
    header = ["ΔT (s)", "N"]
    for title, _ in PAPER_COLUMNS.values():
        header.append(title + (" — ours (paper)" if has_paper else ""))
        header.append(CI_HEADER)
    header += [
        "pass rate",
        PASS_CI_HEADER,
        "verdict" + (" (paper)" if has_paper else ""),
        *([MARGIN_HEADER] if has_margin else []),
        "failed thresholds",
    ]
    body = []
    for _, row in table.iterrows():
        cells = [f"{row['dt_s']:g}", str(int(row["horizon"]))]
        for column in PAPER_COLUMNS:
            text = f"{_number(row[column])} ± {_number(row[f'{column}_std'])}"
            if has_paper:
                text += f" ({_number(row[f'paper_{column}'])})"
            cells.append(text)
            cells.append(ci_text(row, column))
        cells.append(f"{row['pass_rate']:.0%}")
        cells.append(pass_ci_text(row))
        verdict = row["verdict"]
        if has_paper and not pd.isna(row["paper_verdict"]):
            verdict += f" ({row['paper_verdict']}{'' if row['verdicts_agree'] else ', differs'})"
        cells.append(verdict)
        if has_margin:
            cells.append(margin_text(row))
        cells.append(row["failed_thresholds"] or "—")
        body.append(cells)
    return header, body


def to_markdown(table: pd.DataFrame) -> str:
    lines = markdown_table(*_display_rows(table))
    if "verdicts_agree" in table:
        known = table["verdicts_agree"].dropna()
        lines.append("")
        lines.append(f"Verdicts agree with the paper in {int(known.sum())} of {len(known)} cells.")
    return "\n".join(lines) + "\n"


def to_latex(table: pd.DataFrame) -> str:
    return latex_table(*_display_rows(table)) + "\n"


def render(table: pd.DataFrame, fmt: str) -> str:
    """The table (of cell_table or trial_table) as 'md', 'csv' or 'tex' text."""
    if "trial" in table and fmt in ("md", "tex"):
        return trial_markdown(table) if fmt == "md" else trial_latex(table)
    if fmt == "md":
        return to_markdown(table)
    if fmt == "tex":
        return to_latex(table)
    if fmt == "csv":
        return table.to_csv(index=False, float_format="%.6g")
    raise ValueError(f"unknown table format {fmt!r}: expected md, csv or tex")


# --- Tables 3-4: waypoint runs, one row per trial ---------------------------------------------

# The paper's columns of Tables 3-4 and the run metric under each (see docs/metrics.md).
TRIAL_COLUMNS = {
    name: _in_paper(name)[1]
    for name in (
        "position_error_m",
        "rotation_error_rad",
        "max_trajectory_error_m",
        "avg_trajectory_error_m",
        "min_obstacle_distance_m",
    )
}
# Ours only: body clearance, simulated time, odometry drift (physics plants), waypoints reached.
TRIAL_EXTRAS = {
    "min_clearance_m": "body clearance (m)",
    "sim_time_s": "sim time (s)",
    "odometry_drift_final_m": "odometry drift (m)",
    "waypoints_reached": "waypoints",
}
SUMMARY_ROWS = ("average", "minimum", "ours / paper")


def is_waypoint_results(runs: pd.DataFrame) -> bool:
    """Whether a sweep's runs are waypoint runs (they carry trajectory errors)."""
    return "max_trajectory_error_m" in runs


def trial_table(runs: pd.DataFrame, paper_table: int | None = None) -> pd.DataFrame:
    """Per (dt, N): one row per trial, then 'average' (mean over ok trials), 'minimum' (min over
    ok trials) and, with a paper table, 'ours / paper' (our average over the paper's average)."""
    has_obstacles = (
        "min_obstacle_distance_m" in runs
        and (pd.to_numeric(runs["min_obstacle_distance_m"], errors="coerce").abs() < float("inf")).any()
    )
    columns = [c for c in TRIAL_COLUMNS if c != "min_obstacle_distance_m" or has_obstacles]
    extras = [c for c in TRIAL_EXTRAS if c in runs and (c != "min_clearance_m" or has_obstacles)]
    paper = None
    if paper_table is not None:
        paper = paper_numbers(paper_table).assign(trial=lambda t: t["trial"].astype(str)).set_index("trial")
    rows = []
    for (dt, horizon), cell in runs.groupby(["dt_s", "horizon"], sort=True):
        cell = cell.sort_values("seed")
        ok = cell[cell["status"] == RunStatus.OK]
        base = {"scenario": cell["scenario"].iloc[0], "dt_s": dt, "horizon": horizon}
        for number, (_, run) in enumerate(cell.iterrows(), start=1):
            row = {**base, "trial": str(number), "seed": run["seed"], "status": run["status"]}
            for column in columns + extras:
                row[column] = run[column] if run["status"] == RunStatus.OK else float("nan")
            row["passed"] = bool(run["passed"]) if run["status"] == RunStatus.OK else False
            row["fail_reasons"] = (
                run["fail_reasons"] if run["status"] == RunStatus.OK else "run_" + run["status"]
            )
            rows.append(row)
        average = {c: ok[c].mean() for c in columns + extras}
        intervals = {}
        for c in columns:  # a 95 % t interval of each paper column's average over trials
            intervals[f"{c}_ci_low"], intervals[f"{c}_ci_high"] = mean_ci(ok[c])
        passed = int(ok["passed"].astype(bool).sum())
        rows.append(
            {**base, "trial": "average", **average, **intervals, "fail_reasons": f"{passed}/{len(cell)} pass"}
        )
        if has_obstacles:
            rows.append({**base, "trial": "minimum", **{c: ok[c].min() for c in columns + extras}})
        if paper is not None:
            ratio = {c: average[c] / paper.loc["average", c] for c in columns if c in paper}
            if has_obstacles:  # like for like: the paper's printed value is its minimum
                ratio["min_obstacle_distance_m"] = (
                    ok["min_obstacle_distance_m"].min() / paper.loc["average", "min_obstacle_distance_m"]
                )
            rows.append({**base, "trial": "ours / paper", **ratio})
    table = pd.DataFrame(rows)
    if paper is not None:
        for column in columns:
            if column in paper:
                table[f"paper_{column}"] = [
                    paper.loc[t, column] if t in paper.index else float("nan") for t in table["trial"]
                ]
        # The paper prints the minimum of its trials' obstacle distances as their "average".
        if "paper_min_obstacle_distance_m" in table:
            minimum = table["trial"] == "minimum"
            table.loc[minimum, "paper_min_obstacle_distance_m"] = paper.loc[
                "average", "min_obstacle_distance_m"
            ]
    return table


def _trial_display(cell: pd.DataFrame) -> tuple[list[str], list[list[str]]]:
    has_paper = any(c.startswith("paper_") for c in cell)
    columns = [c for c in TRIAL_COLUMNS if c in cell]
    extras = [c for c in TRIAL_EXTRAS if c in cell]
    header = ["Number", "seed"]
    header += [TRIAL_COLUMNS[c] + (" — ours (paper)" if has_paper else "") for c in columns]
    header += [TRIAL_EXTRAS[c] for c in extras] + ["verdict"]
    body = []
    for _, row in cell.iterrows():
        trial = row["trial"]
        ratio = trial == "ours / paper"
        label = trial.capitalize() if trial in ("average", "minimum") else trial
        seed = "" if trial in SUMMARY_ROWS else str(int(row["seed"]))
        cells = [label, seed]
        for column in columns:
            ours = row[column]
            if trial == "minimum" and column != "min_obstacle_distance_m":
                ours = float("nan")  # only the obstacle distance has a meaningful minimum
            text = f"{ours:.2f}×" if ratio and pd.notna(ours) else _number(ours)
            paper = row.get(f"paper_{column}")
            if has_paper and not ratio and pd.notna(paper):
                mark = "†" if column == "min_obstacle_distance_m" and trial in ("average", "minimum") else ""
                text += f" ({paper:.3f}{mark})"
            cells.append(text)
        for column in extras:
            value = row[column]
            if trial == "minimum" and column != "min_clearance_m":
                value = float("nan")
            if column == "waypoints_reached":
                cells.append("" if ratio or pd.isna(value) else f"{value:.4g}")
            else:
                cells.append("" if ratio else _number(value, 1 if column == "sim_time_s" else 3))
        if ratio or trial == "minimum":
            verdict = ""
        elif trial in SUMMARY_ROWS:
            verdict = row["fail_reasons"] if trial == "average" else ""
        else:
            verdict = "PASS" if row["passed"] else f"FAIL ({row['fail_reasons']})"
        cells.append(verdict)
        body.append(cells)
    return header, body


def trial_markdown(table: pd.DataFrame) -> str:
    lines = []
    for (dt, horizon), cell in table.groupby(["dt_s", "horizon"], sort=True):
        header, body = _trial_display(cell)
        lines.append(f"**{cell['scenario'].iloc[0]}**: ΔT = {dt:g} s, N = {horizon:g}")
        lines.append("")
        lines += markdown_table(header, body)
        lines.append("")
    if "paper_min_obstacle_distance_m" in table:
        lines.append(
            '† The paper\'s "Average" of the minimum obstacle distance (0.758) is the minimum of its '
            "three trials; compare it with our Minimum row (the ratio row does)."
        )
        lines.append("")
    if any(c.startswith("paper_") for c in table):
        lines.append(
            "Trials are numbered by seed; the paper's trial of the same number is beside ours for "
            "layout only (its seeds are unknown): compare the Average rows."
        )
    return "\n".join(lines).rstrip() + "\n"


def trial_latex(table: pd.DataFrame) -> str:
    blocks = []
    for _, cell in table.groupby(["dt_s", "horizon"], sort=True):
        blocks.append(latex_table(*_trial_display(cell)))
    return "\n\n".join(blocks) + "\n"


def one_controller(
    runs: pd.DataFrame, results: str | Path, what: str, controller: str | None = None
) -> pd.DataFrame:
    """The runs of one controller: all of them, or with `controller` the runs of that name of a
    study's controller axis. SeaterBenchError for several controllers without a name (their
    cells would pool the controllers' runs), a name the study lacks, or a name without an axis."""
    from ..errors import SeaterBenchError

    names = list(map(str, runs["controller_name"].unique())) if "controller_name" in runs else []
    if controller is not None:
        if controller not in names or not re.fullmatch(r"[A-Za-z0-9_][A-Za-z0-9_.+-]*", controller):
            have = f"its controllers: {', '.join(names)}" if names else "it has no controller axis"
            raise SeaterBenchError(f"--controller: {controller!r} is not a controller of {results} ({have})")
        return runs[runs["controller_name"] == controller].reset_index(drop=True)
    if len(names) > 1:
        raise SeaterBenchError(
            f"{results}: a study of {len(names)} controllers ({', '.join(names)}); {what} is of one "
            "controller: name it with --controller, rank them with `leaderboard`, or pair two with `compare`"
        )
    return runs


def sweep_table(
    results: str | Path, fmt: str = "md", paper: int | None = None, controller: str | None = None
) -> str:
    """The table of a sweep's results folder as text ('md', 'csv' or 'tex'): per (dt, N) cell
    (Tables 1-2) or per trial for waypoint runs (Tables 3-4), with the paper's numbers beside ours
    for `paper` (default: the scenario's paper_table, if it is a table of the same kind). A worlds
    sweep's table is followed by its pass rate by difficulty quintile (world_tables.py), after an
    empty line (in csv too: a second header and its rows). `controller`: one controller of a
    study's controller axis (one_controller). Every format states the suite's goal rule
    (scenario/goal_rule.py): a line under the table in md, a comment in tex, a column in csv."""
    from ..errors import SeaterBenchError
    from ..runs.machine import overload_note
    from ..runs.runs_csv import load_results
    from ..runs.store import ResultStore

    if fmt not in ("md", "csv", "tex"):
        raise SeaterBenchError(f"--format: expected md, csv or tex, got {fmt!r}")
    runs = load_results(results)
    runs = one_controller(runs, results, "a table", controller)
    waypoint_runs = is_waypoint_results(runs)
    allowed = (3, 4) if waypoint_runs else (1, 2)
    if paper is not None and paper not in allowed:
        kind = "waypoint trial tables" if waypoint_runs else "dt x N tables"
        raise SeaterBenchError(
            f"--paper: expected {allowed[0]} or {allowed[1]} for these results (the paper's {kind}), "
            f"got {paper}"
        )
    store = ResultStore(results, create=False)
    compare = paper if paper is not None else store.paper_table
    if compare not in allowed:
        compare = None  # a manifest naming a table of the other kind: nothing to put beside
    table = (trial_table if waypoint_runs else cell_table)(runs, compare)
    rule = goal_rule_of_config(store.manifest().get("config"))
    if fmt == "csv":  # every row says the suite's goal rule, so the CSV carries it alone
        table = table.assign(goal_rule=rule)
    text = render(table, fmt)
    if fmt == "md":
        text += f"\n{rule[0].upper()}{rule[1:]}.\n"
    elif fmt == "tex":
        text += f"% {rule}\n"
    if has_worlds(runs):  # a worlds sweep: the pass rate by difficulty quintile follows
        text += "\n" + render_quintiles(quintile_table(runs), fmt)
    if has_sensing(runs):  # a sensing axis: the pass rate by sensing follows
        text += "\n" + render_sensing(sensing_table(runs), fmt)
    # A sweep on an overloaded machine says so under the table (md; a LaTeX comment in tex).
    note = overload_note(store.manifest())
    if note and fmt == "md":
        text += f"\n{note}\n"
    elif note and fmt == "tex":
        text += f"% {note}\n"
    return text
