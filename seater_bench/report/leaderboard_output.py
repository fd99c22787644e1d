"""A study given as results folders, its leaderboard as Markdown or CSV.

Each folder's runs are labelled with a controller and a suite. A study folder with a controller
axis (runs.csv's `controller_name`, docs/scenarios.md#controllers-and-vehicles-as-axes) gives one
controller per name, and its folder's name is the suite (results/baselines-table1: suite
`baselines-table1`, controllers `nmpc-fast`, `mppi`, ...). Runs that share a case id ran the same
tasks: they form one suite (connected components of "shares a case id"); a suite of folders of
one controller each is named by the longest common prefix of their names at a '-'
(results/worlds-x-fast and results/worlds-x-dwa: suite `worlds-x`, controllers `fast` and
`dwa`), and a folder alone in its suite keeps its whole name. A folder of one controller beside a
study folder on the same tasks is a controller named by its folder. The statistics are
analysis.leaderboard's.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from ..analysis.compare import refresh_case_ids, split_by_controller
from ..analysis.leaderboard import ALPHA, AVERAGED, Board, Leaderboard
from ..errors import SeaterBenchError
from ..runs.runs_csv import load_results
from ..runs.store import ResultStore
from ..scenario.goal_rule import goal_rule_of_config

SOLVE_NOTE = (
    "Solve time p50: the median over runs of each run's median solve time; p99: the 99th percentile "
    "over runs of each run's slowest solve (the runs keep no per-step times, so this bounds the "
    "steps' p99 from above), on the real-time rule's clock (thread CPU unless every run used wall)."
)
NEMENYI_NOTE = (
    "Post-hoc test: Nemenyi, CD = q_α √(k(k+1)/6N) with q_α from Table 5(a) of Demšar, "
    "'Statistical Comparisons of Classifiers over Multiple Data Sets', JMLR 7:1-30, 2006; "
    "controllers joined by a bar in the diagram are not significantly different at α = 0.05. "
    "The pairs table adds the Wilcoxon signed-rank test on the per-task pass rates, Holm-corrected."
)


def _components(case_sets: list[set[str]]) -> list[int]:
    """Suite number of each folder: connected components of 'shares a case id'."""
    parent = list(range(len(case_sets)))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for i in range(len(case_sets)):
        for j in range(i):
            if case_sets[i] & case_sets[j]:
                parent[root(i)] = root(j)
    roots = [root(i) for i in range(len(case_sets))]
    numbers = {r: n for n, r in enumerate(dict.fromkeys(roots))}
    return [numbers[r] for r in roots]


def _common_prefix(names: list[str]) -> str:
    """The longest common prefix of the names ending before a '-' ('' if none)."""
    if len(names) < 2:
        return ""
    prefix = os.path.commonprefix(names)
    if all(len(n) > len(prefix) and n[len(prefix)] == "-" for n in names):
        return prefix
    cut = prefix.rfind("-")
    return prefix[:cut] if cut > 0 else ""


def load_study(folders: Sequence[str | Path]) -> pd.DataFrame:
    """The runs of every folder, with `controller` and `suite` columns (see the module). A study
    folder with a controller axis (a `controller_name` column) is split by it: each name is a
    controller, and the folder's name is the suite of everything that shares a case id with it."""
    paths = [Path(f) for f in folders]
    names = [p.name for p in paths]
    if len(set(names)) < len(names):
        twice = next(n for n in names if names.count(n) > 1)
        raise SeaterBenchError(f"{twice}: two results folders of the same name; give each controller once")
    # One entry per controller: (its runs, its folder's name, its name in a study folder or None).
    entries: list[tuple[pd.DataFrame, str, str | None]] = []
    for path in paths:
        runs = refresh_case_ids(load_results(path), path / "manifest.json")
        if "case_id" not in runs:
            raise SeaterBenchError(f"{path}: runs.csv has no case_id column (made by an older seater-bench)")
        config = ResultStore(path, create=False).manifest().get("config")
        runs = runs.assign(goal_rule=goal_rule_of_config(config))
        entries += [(frame, path.name, controller) for controller, frame in split_by_controller(runs)]
    suites = _components([set(frame["case_id"]) for frame, _, _ in entries])
    labelled = []
    for number in dict.fromkeys(suites):
        members = [entries[i] for i, s in enumerate(suites) if s == number]
        studies = [folder for _, folder, controller in members if controller is not None]
        prefix = "" if studies else _common_prefix([folder for _, folder, _ in members])
        suite = studies[0] if studies else prefix
        suite = suite or (members[0][1] if len(members) == 1 else f"suite {number + 1}")
        for frame, folder, controller in members:
            if controller is None:
                controller = folder[len(prefix) + 1 :] if prefix else folder
            labelled.append(frame.copy().assign(controller=controller, suite=suite))  # copy: defragmented
    return pd.concat(labelled, ignore_index=True)


# --- text -------------------------------------------------------------------------------------


def _valid(value: object, valid: object, runs: object, fmt: str) -> str:
    number = float(value)  # type: ignore[arg-type]
    text = "—" if not math.isfinite(number) else format(number, fmt)
    return f"{text} ({valid}/{runs})"


def summary_cells(board: Board) -> tuple[list[str], list[list[str]]]:
    """The summary table's header and rows, as text (shared by Markdown and HTML)."""
    present = [(c, label) for c, label in AVERAGED if c not in board.missing_columns]
    header = ["rank", "controller", "avg rank", "pass rate [95 % Wilson]"]
    header += [f"{label} (valid/runs)" for _, label in present]
    header += ["real-time failures", "solve p50 (ms)", "solve p99 (ms)", "on top"]
    body = []
    for place, (controller, row) in enumerate(board.summary.iterrows(), start=1):
        n = row["runs"]
        cells = [
            str(place),
            str(controller),
            "—" if not math.isfinite(float(row["average_rank"])) else f"{row['average_rank']:.2f}",
            f"{row['pass_rate']:.0%} ({row['passed']}/{n}) [{row['pass_rate_ci_low']:.0%}, "
            f"{row['pass_rate_ci_high']:.0%}]",
        ]
        cells += [_valid(row[c], row[f"{c}_valid"], n, ".3g") for c, _ in present]
        cells.append(f"{row['real_time_failures']} ({row['real_time_valid']}/{n})")
        for name in ("solve_p50_s", "solve_p99_s"):
            cells.append(_valid(float(row[name]) * 1e3, row[f"{name}_valid"], n, ".3g"))
        cells.append(f"{board.stability.get(controller, math.nan):.0%}")
        body.append(cells)
    return header, body


def pair_cells(board: Board) -> tuple[list[str], list[list[str]]]:
    header = ["B vs A", "cases", "pass B − A [95 % CI]"]
    spl = "spl_diff" in board.pairs
    header += ["SPL B − A [95 % CI] (pairs)"] if spl else []
    header += ["Wilcoxon p (Holm)", "Nemenyi |Δ avg rank| ≥ CD"]
    ranks = board.average_ranks
    body = []
    for row in board.pairs.to_dict("records"):
        cells = [
            f"{row['b']} vs {row['a']}",
            str(row["cases"]),
            f"{row['pass_diff'] * 100:+.1f} pp "
            f"[{row['pass_ci_low'] * 100:+.1f}, {row['pass_ci_high'] * 100:+.1f}]",
        ]
        if spl:
            cells.append(
                f"{row['spl_diff']:+.3f} [{row['spl_ci_low']:+.3f}, {row['spl_ci_high']:+.3f}] "
                f"({row['spl_pairs']})"
            )
        cells.append(
            f"{row['wilcoxon_p']:.3g} ({row['wilcoxon_p_holm']:.3g})" if "wilcoxon_p" in row else "—"
        )
        cd = board.critical_difference
        gap = abs(float(ranks[row["a"]]) - float(ranks[row["b"]]))
        cells.append("—" if cd is None else ("yes" if gap >= cd else "no") + f" ({gap:.2f})")
        body.append(cells)
    return header, body


def test_lines(board: Board) -> list[str]:
    """Sentences: tasks, Friedman, the critical difference, the groups, stability, what is left out."""
    k, n = len(board.average_ranks), len(board.scores)
    lines = [
        f"{k} controllers on {n} tasks that every one of them ran (a task: the runs of one "
        "cell, target and world over the seeds; its score: the pass rate)"
        + (
            f"; {board.tasks_left_out} tasks some controller did not run are left out"
            if board.tasks_left_out
            else ""
        )
        + "."
    ]
    f = board.friedman
    if f is None:
        lines.append("Friedman test: needs at least 3 controllers and 2 tasks; not run.")
    else:
        lines.append(
            f"Friedman χ²_F = {f.statistic:.3g} (k = {f.k}, N = {f.n}, tie-corrected), p = {f.p_value:.3g}; "
            f"Iman–Davenport F_F = {f.iman_davenport:.3g}, p = {f.iman_davenport_p:.3g}."
        )
    if board.critical_difference is not None:
        groups = "; ".join(", ".join(g) for g in board.groups) or "none (every pair differs)"
        lines.append(
            f"Nemenyi critical difference at α = {ALPHA}: CD = {board.critical_difference:.3f}; "
            f"groups not significantly different: {groups}."
        )
    top = board.top
    share = ", ".join(
        f"{c} {board.stability[c]:.0%}" for c in board.stability.sort_values(ascending=False).index
    )
    lines.append(
        f"Top: {' and '.join(top)}{' (tied)' if len(top) > 1 else ''}. Stability (share of bootstrap "
        f"resamples of the tasks in which each controller has the best average rank, ties counted for "
        f"each): {share}."
    )
    if board.missing_columns:
        lines.append(f"Left out, no such column in these runs: {', '.join(board.missing_columns)}.")
    return lines


def to_markdown(result: Leaderboard) -> str:
    from ..text import markdown_table

    out: list[str] = []
    for board in result.boards:
        title = "Overall (every suite's tasks)" if board is result.overall else f"Suite {board.name}"
        out += [f"## {title}", ""]
        if board.name in result.goal_rules:
            rule = result.goal_rules[board.name]
            out += [f"{rule[0].upper()}{rule[1:]}.", ""]
        out += markdown_table(*summary_cells(board))
        out += [""] + [f"- {line}" for line in test_lines(board)] + [""]
        if len(board.pairs):
            out += markdown_table(*pair_cells(board)) + [""]
    if result.single:
        out += [f"Suites with one controller, not ranked: {', '.join(result.single)}.", ""]
    out += [SOLVE_NOTE, "", NEMENYI_NOTE]
    return "\n".join(out) + "\n"


def to_csv(result: Leaderboard) -> str:
    """One row per (board, controller): the summary, the average rank and the on-top share."""
    frames = [
        b.summary.assign(board=b.name, on_top=b.stability.reindex(b.summary.index)).reset_index()
        for b in result.boards
    ]
    frame = pd.concat(frames, ignore_index=True)
    frame = frame[["board", *[c for c in frame.columns if c != "board"]]]
    if result.goal_rules:
        frame["goal_rule"] = frame["board"].map(result.goal_rules)
    return frame.to_csv(index=False, float_format="%.6g")


def diagram_paths(result: Leaderboard, path: Path) -> list[tuple[Board, Path]]:
    """Where write_diagrams puts each board's diagram: `path` itself for a single suite, else
    `path` with '-<board name>' before its suffix."""
    if len(result.boards) == 1:
        return [(result.boards[0], path)]
    return [(b, path.with_name(f"{path.stem}-{_slug(b.name)}{path.suffix or '.png'}")) for b in result.boards]


def _slug(text: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "-" for c in text).strip("-") or "board"


def write_diagrams(result: Leaderboard, path: Path) -> list[Path]:
    """Each board's critical-difference diagram as PNG (see diagram_paths); the paths written."""
    from .cd_diagram import plot_cd_diagram

    written = []
    for board, target in diagram_paths(result, path):
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
            plot_cd_diagram(board, target, board.name)
        except OSError as exc:
            raise SeaterBenchError(f"{target}: cannot write the diagram: {exc.strerror}") from None
        written.append(target)
    return written
