"""How stable is the real-time verdict under load, per clock? -> results/realtime-agreement.md

Sweeps Table 1's dt 0.01 row (every N, the 3 targets, 5 seeds: from configs/table1.yaml) twice
in fresh folders: once as the machine is, once while BUSY busy-loop processes (started and
stopped here) compete for the cores. Each run's real-time verdict is taken under each rule of
thresholds.real_time_clock from the same run's metrics (wall: solve_time_max_s, cpu:
solve_cpu_time_max_s, replay: solve_time_replay_max_s, each < fraction * dt), and the two sweeps
are compared run by run (matched by run_id). The load average at the start and end of each sweep
is written beside the figures: "quiet" is only as quiet as the machine was.

Usage: python benchmarks/realtime_agreement.py [--workers 2] [--busy 2] [--seeds 5]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from seater_bench import expand, load_scenario  # noqa: E402
from seater_bench.runs.executors import local_pool  # noqa: E402
from seater_bench.runs.machine import load_average, machine_state  # noqa: E402
from seater_bench.runs.runs_csv import load_results  # noqa: E402
from seater_bench.runs.store import ResultStore  # noqa: E402
from seater_bench.runs.sweep import run_sweep  # noqa: E402
from seater_bench.sim.metrics import REAL_TIME_METRIC  # noqa: E402

RULES = ("wall", "cpu", "replay")
DT = 0.01


def row_specs(seeds: int, horizons: list[int] | None = None):
    """Table 1's dt 0.01 row: every N (or `horizons`), all targets, `seeds` seeds."""
    scenario = load_scenario(ROOT / "configs" / "table1.yaml")
    grid = {"dt_s": [DT], "horizon": horizons or list(scenario.grid.horizon)}
    data = scenario.model_dump(mode="json")
    data.update(grid=grid, noise={**data["noise"], "seeds": seeds}, name="table1-dt0.01")
    return expand(type(scenario).model_validate(data))


def rule_verdicts(runs: pd.DataFrame) -> pd.DataFrame:
    """Per run (index run_id): True where the real-time rule of each clock holds."""
    ok = runs[runs["status"] == "ok"].set_index("run_id")
    deadline = ok["dt_s"]  # max_solve_fraction_of_dt is 1 in table1.yaml
    return pd.DataFrame({rule: ok[REAL_TIME_METRIC[rule]] < deadline for rule in RULES})


def agreement(quiet: pd.DataFrame, loaded: pd.DataFrame) -> pd.DataFrame:
    """Per rule: runs compared, runs whose verdict agrees, real-time failures in each sweep."""
    common = quiet.index.intersection(loaded.index)
    rows = []
    for rule in RULES:
        a, b = quiet.loc[common, rule], loaded.loc[common, rule]
        rows.append(
            {
                "rule": rule,
                "runs": len(common),
                "agree": int((a == b).sum()),
                "agreement": float((a == b).mean()) if len(common) else float("nan"),
                "real_time failures (quiet)": int((~a).sum()),
                "real_time failures (loaded)": int((~b).sum()),
            }
        )
    return pd.DataFrame(rows)


def busy_loops(count: int) -> list[subprocess.Popen]:
    code = "while True:\n    pass\n"
    return [subprocess.Popen([sys.executable, "-c", code]) for _ in range(count)]


def stop(processes: list[subprocess.Popen]) -> None:
    for process in processes:
        process.terminate()
    for process in processes:
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait(timeout=10)


def sweep(specs, folder: Path, workers: int) -> dict:
    started = time.perf_counter()
    load_start = load_average()
    run_sweep(specs, ResultStore(folder), local_pool(workers), max_in_flight=workers, force=True)
    return {
        "runs": load_results(folder),
        "seconds": time.perf_counter() - started,
        "load_start": load_start,
        "load_end": load_average(),
    }


def report(quiet: dict, loaded: dict, table: pd.DataFrame, args, busy: int) -> str:
    state = machine_state()
    lines = [
        "# Real-time verdict under load, per clock (`benchmarks/realtime_agreement.py`)",
        "",
        f"Generated {datetime.now(UTC).strftime('%Y-%m-%d %H:%M UTC')}. Table 1's dt {DT} row "
        f"(N = every horizon of configs/table1.yaml, 3 targets, {args.seeds} seeds: "
        f"{len(quiet['runs'])} runs) swept twice with {args.workers} workers: as the machine was, and "
        f"while {busy} busy-loop processes ran. CPU: {state['cpu_model']}, {state['cpu_count']} cores, "
        f"governor {state['frequency_governor'] or 'not readable'}.",
        "",
        "| sweep | load average at start (1/5/15 min) | at end | seconds |",
        "|---|---|---|---|",
        f"| as is | {quiet['load_start']} | {quiet['load_end']} | {quiet['seconds']:.0f} |",
        f"| + {busy} busy loops | {loaded['load_start']} | {loaded['load_end']} | {loaded['seconds']:.0f} |",
        "",
        *(
            [
                f"**The machine was shared**: the load at the start of the 'as is' sweep "
                f"({quiet['load_start'][0]}) exceeded its {state['cpu_count']} cores, so 'as is' was not "
                "quiet. Re-run this script on a quiet machine for the headline figures.",
                "",
            ]
            if quiet["load_start"] and quiet["load_start"][0] > (state["cpu_count"] or 1)
            else []
        ),
        "Per run, the real-time verdict (max solve time < dt) under each clock; agreement = runs "
        "whose verdict is the same in both sweeps.",
        "",
        "| rule | runs | agree | agreement | real_time failures (as is) | real_time failures (loaded) |",
        "|---|---|---|---|---|---|",
    ]
    for row in table.itertuples(index=False):
        lines.append(f"| {row.rule} | {row.runs} | {row.agree} | {row.agreement:.1%} | {row[4]} | {row[5]} |")
    worst = []
    for label, result in (("as is", quiet), ("loaded", loaded)):
        runs = result["runs"]
        ok = runs[runs["status"] == "ok"]
        worst.append(
            "| "
            + " | ".join(
                [label]
                + [f"{ok[c].max() * 1e3:.2f}" for c in REAL_TIME_METRIC.values()]
                + [f"{ok['solve_time_median_s'].median() * 1e3:.2f}"]
            )
            + " |"
        )
    lines += [
        "",
        "Largest per-run max over the sweep, per clock (ms), and the median of the runs' median "
        "wall solve time:",
        "",
        "| sweep | wall max | CPU max | replay max | median of medians (wall) |",
        "|---|---|---|---|---|",
        *worst,
        "",
    ]
    return "\n".join(lines)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--busy", type=int, default=os.cpu_count() or 2, help="busy-loop processes")
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--horizons", default="", help="comma-separated subset of N (default: all)")
    parser.add_argument("--output", default=str(ROOT / "results" / "realtime-agreement.md"))
    args = parser.parse_args()
    specs = row_specs(args.seeds, [int(n) for n in args.horizons.split(",") if n] or None)
    with tempfile.TemporaryDirectory() as scratch:
        print(f"{len(specs)} runs, as is ...", flush=True)
        quiet = sweep(specs, Path(scratch) / "quiet", args.workers)
        print(f"{len(specs)} runs, with {args.busy} busy loops ...", flush=True)
        loops = busy_loops(args.busy)
        try:
            time.sleep(1.0)  # let the loops reach full speed
            loaded = sweep(specs, Path(scratch) / "loaded", args.workers)
        finally:
            stop(loops)
    table = agreement(rule_verdicts(quiet["runs"]), rule_verdicts(loaded["runs"]))
    Path(args.output).write_text(report(quiet, loaded, table, args, args.busy))
    print(table.to_string(index=False))
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
