"""Validate `seater-bench recommend` against the exhaustive grids of Tables 1 and 2
(docs/recommend.md#validation): for each sampler seed, a study over the table's (dt, N) cells
with a run budget of 30 % of the full grid; then

- runs used against the full grid's runs;
- whether the chosen setting's exhaustive pass rate (all the grid's runs of that cell) meets
  min_pass_rate;
- the share of the exhaustive Pareto front's cells (cells whose exhaustive pass rate meets it,
  front of the mean objectives) with a cell of the study's front within one grid step.

Paper's controller (IPOPT): the runs are the committed exhaustive sweeps' (results/table1,
results/obstacles runs.csv): a study's run is looked up there by its run id, which is the cached
answer a store holding that sweep would give (the ids are checked to match the current specs);
a run outside the committed grid (Table 2's grid is not a full product) is computed for real.
Fast controller (--fast): the exhaustive sweep and the first study are run for real and timed;
the other sampler seeds' studies are answered from that sweep's runs.

    .venv/bin/python benchmarks/recommend_validation.py [--seeds 10] [--fast] [--out results]
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from seater_bench.analysis.pareto import pareto_front  # noqa: E402
from seater_bench.analysis.recommend import StudyResult, run_passed, run_study  # noqa: E402
from seater_bench.analysis.search_space import grid_steps  # noqa: E402
from seater_bench.analysis.trial_runs import SweepEvaluator  # noqa: E402
from seater_bench.report.recommend_output import plot_front  # noqa: E402
from seater_bench.runs.executors import local_pool  # noqa: E402
from seater_bench.runs.study import sweep_configs  # noqa: E402
from seater_bench.scenario.loading import load_scenario  # noqa: E402
from seater_bench.scenario.schema import Scenario  # noqa: E402
from seater_bench.scenario.search_schema import Search  # noqa: E402
from seater_bench.scenario.spec import iter_specs  # noqa: E402

OBJECTIVES = ["position_error_m", "time_to_goal_s"]
BUDGET = 0.30
PAPER_CHOICE = {"dt_s": 0.5, "horizon": 20}
TABLES = {
    "table1": ("configs/table1.yaml", "results/table1/runs.csv", "configs/table1.yaml:fast"),
    "table2": ("configs/obstacles.yaml", "results/obstacles/runs.csv", "configs/obstacles.yaml:fast"),
}


def with_search(scenario: Scenario, sampler_seed: int) -> Scenario:
    """The table's scenario with a search over its grid's dt and N values."""
    cases = scenario.grid.all_cases()
    full = sum(1 for _ in iter_specs(scenario))
    search = Search(
        dt_s=sorted({c.dt_s for c in cases}),
        horizon=sorted({c.horizon for c in cases}),
        minimise=OBJECTIVES,
        min_pass_rate=0.95,
        max_runs=math.floor(BUDGET * full),
        trials=200,
        sampler_seed=sampler_seed,
    )
    return scenario.model_copy(update={"search": search})


class Lookup:
    """An Evaluator answering from a committed exhaustive sweep's runs.csv by run id, and
    computing a run it lacks for real (into `scratch`)."""

    def __init__(self, runs_csv: Path, scratch: Path) -> None:
        table = pd.read_csv(runs_csv)
        self.rows = {row["run_id"]: row for row in table.to_dict("records")}
        self.fallback = SweepEvaluator(scratch, local_pool(2))
        self.computed = 0

    def __call__(self, specs: list) -> list:
        missing = [s for s in specs if s.run_id not in self.rows]
        live = dict(zip((s.run_id for s in missing), self.fallback(missing) if missing else [], strict=True))
        self.computed += len(missing)
        out = []
        for spec in specs:
            row = self.rows.get(spec.run_id)
            if row is None:
                out.append(live[spec.run_id])
            else:
                out.append(None if row["status"] != "ok" else {**row, "passed": bool(row["passed"])})
        return out


def exhaustive(runs: pd.DataFrame, target: float, real_time: bool = True) -> pd.DataFrame:
    """Per (dt, N) cell of a full sweep: pass rate, the objectives' means, on the exhaustive front."""
    runs = runs.copy()
    runs["ok"] = [run_passed(None if r["status"] != "ok" else r, real_time) for r in runs.to_dict("records")]
    cells = runs.groupby(["dt_s", "horizon"]).agg(
        runs=("ok", "size"), pass_rate=("ok", "mean"), **{o: (o, "mean") for o in OBJECTIVES}
    )
    cells = cells.reset_index()
    feasible = cells[cells["pass_rate"] >= target]
    front = pareto_front(feasible[OBJECTIVES].to_numpy().tolist())
    cells["front"] = False
    cells.loc[feasible.index[front], "front"] = True
    return cells


def judge(result: StudyResult, cells: pd.DataFrame, full: int) -> dict:
    """The three checks of one study against the exhaustive cells."""
    search = result.search
    chosen = result.chosen
    row: dict = {"runs_used": result.runs_used, "full_grid": full, "share": result.runs_used / full}
    if chosen is None:
        row.update(chosen="none", chosen_exhaustive_pass_rate=math.nan)
        row["chosen_ok"] = not (cells["pass_rate"] >= search.min_pass_rate).any()  # right if none can
    else:
        match = cells[
            (cells["dt_s"] == chosen.setting["dt_s"]) & (cells["horizon"] == chosen.setting["horizon"])
        ]
        rate = float(match["pass_rate"].iloc[0]) if len(match) else math.nan
        row.update(chosen=f"dt {chosen.setting['dt_s']} N {chosen.setting['horizon']}")
        row.update(chosen_exhaustive_pass_rate=rate, chosen_ok=rate >= search.min_pass_rate)
    exhaustive_front = cells[cells["front"]][["dt_s", "horizon"]].to_dict("records")
    found = [c.setting for c in result.front]
    near = [any(grid_steps(point, f, search) <= 1 for f in found) for point in exhaustive_front]
    row["front_points"] = len(exhaustive_front)
    row["front_found_within_1_step"] = sum(near)
    row["front_share"] = sum(near) / len(near) if near else 1.0
    row["front_exact"] = sum(any(grid_steps(p, f, search) == 0 for f in found) for p in exhaustive_front)
    row["paper_choice_on_exhaustive_front"] = PAPER_CHOICE in exhaustive_front
    return row


def validate_ipopt(name: str, seeds: int, out: Path) -> pd.DataFrame:
    config, runs_csv, _ = TABLES[name]
    base = load_scenario(ROOT / config)
    specs = list(iter_specs(base))
    committed = pd.read_csv(ROOT / runs_csv)
    assert {s.run_id for s in specs} == set(committed["run_id"]), f"{runs_csv} is not the current grid's runs"
    cells = exhaustive(committed, 0.95)
    cells.to_csv(out / f"recommend-{name}-exhaustive.csv", index=False)
    rows = []
    with tempfile.TemporaryDirectory() as scratch:
        lookup = Lookup(ROOT / runs_csv, Path(scratch) / "live")
        for seed in range(seeds):
            started = time.perf_counter()
            result = run_study(with_search(base, seed), lookup)
            row = {
                "table": name,
                "controller": "ipopt (paper)",
                "sampler_seed": seed,
                **judge(result, cells, len(specs)),
            }
            row["seconds"] = time.perf_counter() - started
            rows.append(row)
            if seed == 0:
                plot_front(result, out / f"recommend-{name}.png")
        lookup.fallback.close()
        rows[-1]["computed_outside_grid"] = lookup.computed
    return pd.DataFrame(rows)


def validate_fast(name: str, workers: int, seeds: int, out: Path) -> pd.DataFrame:
    _, _, config = TABLES[name]
    base = load_scenario(ROOT / config)
    with tempfile.TemporaryDirectory() as scratch:
        started = time.perf_counter()
        [sweep] = sweep_configs(
            [ROOT / config], out=Path(scratch) / "grid", make_executor=local_pool(workers)
        )
        grid_seconds = time.perf_counter() - started
        cells = exhaustive(pd.read_csv(Path(scratch) / "grid" / "runs.csv"), 0.95)
        cells.to_csv(out / f"recommend-{name}-fast-exhaustive.csv", index=False)
        evaluator = SweepEvaluator(Path(scratch) / "study", local_pool(workers))
        started = time.perf_counter()
        result = run_study(with_search(base, 0), evaluator)
        evaluator.close()
        seconds = time.perf_counter() - started
        again = SweepEvaluator(Path(scratch) / "study", local_pool(workers))
        run_study(with_search(base, 0), again)
        again.close()
        row = {
            "table": name,
            "controller": "rti (fast)",
            "sampler_seed": 0,
            **judge(result, cells, sweep.runs),
        }
        row.update(
            seconds=seconds,
            grid_seconds=grid_seconds,
            computed=evaluator.computed,
            rerun_computed=again.computed,
        )
        rows = [row]
        # More sampler seeds, answered from the exhaustive grid just run (as for IPOPT).
        lookup = Lookup(Path(scratch) / "grid" / "runs.csv", Path(scratch) / "live")
        for seed in range(1, seeds):
            result = run_study(with_search(base, seed), lookup)
            rows.append(
                {
                    "table": name,
                    "controller": "rti (fast)",
                    "sampler_seed": seed,
                    **judge(result, cells, sweep.runs),
                }
            )
        lookup.fallback.close()
    return pd.DataFrame(rows)


def summary(table: pd.DataFrame) -> str:
    """results/recommend-validation.md's table: per table and controller, over its studies."""
    lines = [
        "| table | controller | studies | runs used (max) of the grid | chosen meets 0.95 exhaustively "
        "| exhaustive front found within 1 step (mean) | studies with >= 80 % of it | chosen settings |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for (name, controller), group in table.groupby(["table", "controller"], sort=False):
        chosen = ", ".join(f"{k} x{v}" for k, v in group["chosen"].value_counts().items())
        lines.append(
            f"| {name} | {controller} | {len(group)} "
            f"| {group['runs_used'].mean():.1f} ({group['runs_used'].max()}) "
            f"of {group['full_grid'].iloc[0]} = {group['share'].mean():.0%} ({group['share'].max():.0%}) "
            f"| {group['chosen_ok'].sum()}/{len(group)} | {group['front_share'].mean():.0%} "
            f"| {(group['front_share'] >= 0.8).sum()}/{len(group)} | {chosen} |"
        )
    return "\n".join(lines) + "\n"


def report(table: pd.DataFrame, out: Path) -> str:
    """results/recommend-validation.md: the checks' summary, then each table's exhaustive cells."""
    text = [
        "# `seater-bench recommend` against the exhaustive Tables 1 and 2",
        "",
        "Written by `make recommend-validation` (benchmarks/recommend_validation.py); method and",
        "reading: [docs/recommend.md](../docs/recommend.md#validation). Per study: min_pass_rate 0.95 on",
        "the lower Wilson bound, minimise mean position error and time to goal, at most the grid's 5",
        "seeds per cell, a budget of 30 % of the grid's runs. IPOPT: the committed sweeps' runs looked",
        "up by run id, one study per sampler seed; RTI: one study and its exhaustive grid run for real.",
        "Every study: recommend-validation.csv.",
        "",
        summary(table),
    ]
    for name in TABLES:
        cells = pd.read_csv(out / f"recommend-{name}-exhaustive.csv")
        text += [f"## {name}: the exhaustive cells (IPOPT, committed sweep)", ""]
        header = ["dt_s", "horizon", "runs", "pass_rate", *OBJECTIVES, "front"]
        text.append("| " + " | ".join(header) + " |")
        text.append("|" + "---|" * len(header))
        for row in cells[header].itertuples(index=False):
            text.append("| " + " | ".join(f"{v:.4g}" if isinstance(v, float) else str(v) for v in row) + " |")
        text += ["", f"![{name}: the front of sampler seed 0](recommend-{name}.png)", ""]
    return "\n".join(text)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10, help="sampler seeds per table (IPOPT lookup)")
    parser.add_argument("--fast", action="store_true", help="also run the fast controller for real")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=ROOT / "results")
    args = parser.parse_args()
    frames = [validate_ipopt(name, args.seeds, args.out) for name in TABLES]
    if args.fast:
        frames += [validate_fast(name, args.workers, args.seeds, args.out) for name in TABLES]
    table = pd.concat(frames, ignore_index=True)
    table.to_csv(args.out / "recommend-validation.csv", index=False)
    (args.out / "recommend-validation.md").write_text(report(table, args.out))
    print(table.drop(columns=[c for c in table.columns if c.startswith("paper")]).to_string())


if __name__ == "__main__":
    main()
