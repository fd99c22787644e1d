"""What `seater-bench recommend` writes into its out folder: the recommendation (JSON), every
candidate and the Pareto front (CSV), the front's plot (PNG), the scenario file that reruns the
recommended setting as an ordinary sweep, and a markdown summary (docs/recommend.md)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402
import yaml  # noqa: E402

from ..analysis.pareto import Decision  # noqa: E402
from ..analysis.recommend import Candidate, StudyResult  # noqa: E402
from ..analysis.search_space import applied, describe, rerun_config, seed_list  # noqa: E402
from ..errors import SeaterBenchError  # noqa: E402
from ..scenario.goal_rule import goal_rule  # noqa: E402
from ..scenario.schema import Scenario  # noqa: E402
from ..text import markdown_table  # noqa: E402


def _cell(value: object) -> str:
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def candidate_rows(result: StudyResult) -> pd.DataFrame:
    """One row per candidate: its setting, runs, pass rate and bounds, decision, objectives."""
    front = {c.key for c in result.front}
    chosen = result.chosen
    rows = []
    for c in result.candidates:
        low, high = c.bounds
        row: dict = {"setting": describe(c.setting, result.search)}
        row.update(
            {f"setting_{k}": json.dumps(v) if isinstance(v, list) else v for k, v in c.setting.items()}
        )
        row.update(
            runs=c.runs,
            seeds=c.seeds,
            passes=c.passes,
            pass_rate=c.pass_rate,
            pass_rate_low95=low,
            pass_rate_high95=high,
            decision=c.decision.value,
            stopped=c.stopped,
            feasible=c.feasible,
            on_front=c.key in front,
            chosen=chosen is not None and c.key == chosen.key,
        )
        row.update(dict(zip(result.objectives, c.objectives(result.objectives), strict=True)))
        rows.append(row)
    return pd.DataFrame(rows)


def recommendation(result: StudyResult, computed: int | None = None) -> dict:
    """The recommendation as JSON-able data (chosen is null when no setting met the constraint)."""

    def entry(c: Candidate | None) -> dict | None:
        if c is None:
            return None
        low, high = c.bounds
        return {
            "setting": c.setting,
            "label": describe(c.setting, result.search),
            "pass_rate": c.pass_rate,
            "pass_rate_low95": low,
            "pass_rate_high95": high,
            "margin": low - result.search.min_pass_rate,
            "guaranteed": c.guaranteed,
            "runs": c.runs,
            "cost": dict(zip(result.objectives, _clean(c.objectives(result.objectives)), strict=True)),
        }

    return {
        "min_pass_rate": result.search.min_pass_rate,
        "objectives": result.objectives,
        "chosen": entry(result.chosen),
        "best_infeasible": entry(result.best_infeasible) if result.chosen is None else None,
        "front": [entry(c) for c in result.front],
        "trials": result.trials,
        "settings_tried": len(result.candidates),
        "space_size": result.space_size,
        "runs_used": result.runs_used,
        "runs_computed": computed,
        "stopped_by": result.stopped_by,
    }


def _clean(values: tuple[float, ...]) -> list[float | None]:
    return [None if math.isnan(v) else v for v in values]


def plot_front(result: StudyResult, path: Path) -> None:
    """Every candidate in the plane of the first two objectives (or the first against the pass
    rate when there is one): grey the infeasible, blue the feasible, the front joined in red."""
    names = result.objectives
    two = len(names) >= 2

    def xy(c: Candidate) -> tuple[float, float]:
        values = c.objectives(names)
        return values[0], values[1] if two else c.pass_rate

    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    kinds = (
        ("x", "0.5", "rejected (upper bound below the target)", lambda c: c.decision == Decision.REJECT),
        (
            "o",
            "0.75",
            "set aside (dominated or out of runs)",
            lambda c: not c.feasible and c.decision != "reject",
        ),
        ("o", "tab:blue", "met the pass rate", lambda c: c.feasible),
    )
    for marker, colour, label, member in kinds:
        points = [xy(c) for c in result.candidates if member(c)]
        if points:
            xs, ys = zip(*points)
            ax.scatter(xs, ys, c=colour, marker=marker, s=28, label=label, zorder=2)
    for c in result.front:
        label = describe(c.setting, result.search)
        ax.annotate(label, xy(c), fontsize=7, xytext=(4, 4), textcoords="offset points")
    front = sorted((xy(c) for c in result.front), key=lambda p: (p[0], p[1]))
    if front:
        ax.plot(*zip(*front), "-o", color="tab:red", ms=7, mfc="none", label="Pareto front", zorder=3)
    if result.chosen is not None:
        ax.scatter(
            *xy(result.chosen), marker="*", s=260, c="gold", edgecolors="k", label="recommended", zorder=4
        )
    ax.set_xlabel(f"mean {names[0]}")
    ax.set_ylabel(f"mean {names[1]}" if two else "pass rate")
    ax.set_title(f"{len(result.candidates)} settings, {result.runs_used} runs")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def summary_markdown(
    result: StudyResult, config: str, out: Path, computed: int | None, goal: str = ""
) -> str:
    """recommend.md: the recommendation, how sure, what it cost, the front and the rerun command;
    `goal`: the scenario's goal rule in words (scenario/goal_rule.py), what a pass means."""
    search, chosen = result.search, result.chosen
    lines = [f"# Recommendation for {config}", ""]
    lines.append(
        f"Constraint: pass rate >= {search.min_pass_rate:g} on the lower 95 % Wilson bound"
        f"{' (real-time rule included)' if search.real_time else ''}; "
        f"minimised: {', '.join(result.objectives)}." + (f" A run passes by the {goal}." if goal else "")
    )
    lines.append(
        f"Tried {len(result.candidates)} settings in {result.trials} trials"
        f"{f' of a space of {result.space_size}' if result.space_size else ''}, "
        f"{result.runs_used} runs{'' if computed is None else f' ({computed} computed now)'}; "
        f"stopped by {result.stopped_by}."
    )
    lines.append("")
    if chosen is None:
        best = result.best_infeasible
        lines.append("**No setting met the constraint.**")
        if best is not None:
            low, high = best.bounds
            lines.append(
                f"Best found: {describe(best.setting, search)}: {best.passes}/{best.runs} passed "
                f"(95 % interval {low:.3f}-{high:.3f})."
            )
    else:
        low, high = chosen.bounds
        lines.append(f"**Recommended: {describe(chosen.setting, search)}**")
        lines.append("")
        lines.append(
            f"- pass rate {chosen.passes}/{chosen.runs} = {chosen.pass_rate:.3f}, lower 95 % bound "
            f"{low:.3f} (margin {low - search.min_pass_rate:+.3f}), upper {high:.3f}"
        )
        if not chosen.guaranteed:
            lines.append(
                f"- not guaranteed: its lower bound stays below {search.min_pass_rate:g} at the seed cap "
                f"({chosen.seeds} seeds); raise search.max_seeds for a guarantee"
            )
        cost = ", ".join(
            f"{n} {v:.4g}" for n, v in zip(result.objectives, chosen.objectives(result.objectives))
        )
        lines.append(f"- cost (means over its runs): {cost}")
        lines.append(
            f"- rerun it as an ordinary sweep: `seater-bench sweep {out / 'rerun.yaml'}` "
            f"(add `--out {out}` to reuse these runs)"
        )
    lines += ["", "## Pareto front", ""]
    table = candidate_rows(result)
    if len(table):
        shown = table[table["on_front"]] if table["on_front"].any() else table.head(0)
        columns = ["setting", "runs", "passes", "pass_rate_low95", *result.objectives]
        body = [[_cell(v) for v in row] for row in shown[columns].itertuples(index=False)]
        lines += markdown_table(columns, body) if body else ["(empty: no setting met the constraint)"]
    lines += ["", "![front](front.png)", ""]
    return "\n".join(lines)


def write_outputs(
    result: StudyResult, scenario: Scenario, config: str, out: Path, computed: int | None = None
) -> dict[str, Path]:
    """Write every output into `out`; return their paths by kind."""
    paths = {
        "recommendation": out / "recommendation.json",
        "candidates": out / "candidates.csv",
        "front": out / "front.csv",
        "plot": out / "front.png",
        "summary": out / "recommend.md",
    }
    try:
        out.mkdir(parents=True, exist_ok=True)
        table = candidate_rows(result)
        table.to_csv(paths["candidates"], index=False)
        (table[table["on_front"]] if len(table) else table).to_csv(paths["front"], index=False)
        paths["recommendation"].write_text(json.dumps(recommendation(result, computed), indent=2) + "\n")
        plot_front(result, paths["plot"])
        chosen = result.chosen
        if chosen is not None:
            assert scenario.search is not None
            seeds = seed_list(scenario, scenario.search)[: chosen.seeds]
            data = rerun_config(applied(scenario, chosen.setting), seeds, f"{scenario.name}-recommended")
            paths["rerun"] = out / "rerun.yaml"
            header = f"# The setting `seater-bench recommend {config}` recommends, as an ordinary sweep.\n"
            paths["rerun"].write_text(header + yaml.safe_dump(data, sort_keys=False))
        goal = goal_rule(scenario.thresholds, scenario.stop)
        paths["summary"].write_text(summary_markdown(result, config, out, computed, goal))
    except OSError as exc:
        raise SeaterBenchError(f"{out}: cannot write the recommendation: {exc.strerror}") from None
    return paths
