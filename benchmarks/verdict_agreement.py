"""Does the normalised real-time verdict hold under load? -> results/verdict-agreement.md

See docs/timing.md#the-normalised-rule. Table 1's dt 0.01 row (every N of
configs/table1.yaml, its 3 targets, 5 seeds; the paper's IPOPT controller) with
thresholds.real_time_clock: normalised, swept twice in fresh folders: as the machine is, then
while BUSY busy-loop processes (started here, killed in a finally) compete for the cores. Per
run and rule the real-time verdict, from the same run's metrics: wall, cpu, replay (max < dt,
always decided) and normalised (pass / marginal / fail, sim/probe.py). Per rule: agreement
among the runs decided in both sweeps, and the share of runs marginal in either.

The probe's quiet value: the quiet sweep uses each worker's lowest probe; the loaded sweep the
quiet sweep's lowest probe (passed as $SEATER_BENCH_PROBE_QUIET_S: the machine's calibrated
quiet value), or --quiet-probe S for both.

Usage: python benchmarks/verdict_agreement.py [--quick] [--workers 2] [--busy 2] [--seeds 5]
Prints the load and CPU model at the start and the end.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import realtime_agreement as plain  # noqa: E402

from seater_bench.runs.machine import load_average, machine_state  # noqa: E402
from seater_bench.sim.metrics import REAL_TIME_METRIC  # noqa: E402
from seater_bench.sim.probe import QUIET_ENV  # noqa: E402

RULES = ("wall", "cpu", "replay", "normalised")


def normalised_specs(seeds: int, horizons: list[int] | None = None):
    """The row's runs under the normalised rule (every rule's metrics are recorded anyway)."""
    return [
        spec.model_copy(
            update={"thresholds": spec.thresholds.model_copy(update={"real_time_clock": "normalised"})}
        )
        for spec in plain.row_specs(seeds, horizons)
    ]


def verdicts(runs: pd.DataFrame) -> pd.DataFrame:
    """Per run (index run_id): 'pass' / 'fail' under each measured rule, 'pass' / 'marginal' /
    'fail' under normalised, and the normalised margin (deadline / normalised max)."""
    ok = runs[runs["status"] == "ok"].set_index("run_id")
    deadline = ok["dt_s"]  # max_solve_fraction_of_dt is 1 in table1.yaml
    table = pd.DataFrame(
        {
            rule: (ok[REAL_TIME_METRIC[rule]] < deadline).map({True: "pass", False: "fail"})
            for rule in RULES[:3]
        }
    )
    table["normalised"] = ok["real_time_verdict"]
    table["margin"] = ok["real_time_margin"]
    table["cpu_margin"] = deadline / ok["solve_cpu_time_max_s"]
    table["horizon"], table["seed"], table["target"] = ok["horizon"], ok["seed"], ok["case_id"]
    return table


def agreement(quiet: pd.DataFrame, loaded: pd.DataFrame) -> pd.DataFrame:
    common = quiet.index.intersection(loaded.index)
    rows = []
    for rule in RULES:
        a, b = quiet.loc[common, rule], loaded.loc[common, rule]
        decided = (a != "marginal") & (b != "marginal")
        rows.append(
            {
                "rule": rule,
                "runs": len(common),
                "decided": int(decided.sum()),
                "agree": int((a[decided] == b[decided]).sum()),
                "agreement": float((a[decided] == b[decided]).mean()) if decided.any() else float("nan"),
                "marginal": float((~decided).mean()) if len(common) else float("nan"),
                "fail quiet": int((a == "fail").sum()),
                "fail loaded": int((b == "fail").sum()),
            }
        )
    return pd.DataFrame(rows)


def _probe(sweep: dict) -> str:
    """The sweep's median probe inflation and band half-width (over its runs)."""
    runs = sweep["runs"]
    return f"{runs['probe_inflation_median'].median():.3f} | {runs['probe_noise_rel'].median():.3f}"


def report(quiet: dict, loaded: dict, table: pd.DataFrame, per_run: pd.DataFrame, args, start, end) -> str:
    lines = [
        "# Real-time verdict under load with the normalised rule (`benchmarks/verdict_agreement.py`)",
        "",
        f"Generated {datetime.now(UTC).strftime('%Y-%m-%d %H:%M UTC')}. Table 1's dt {plain.DT} row "
        f"(every N, 3 targets, {args.seeds} seeds: {len(quiet['runs'])} runs, the paper's IPOPT controller) "
        f"swept with {args.workers} workers as the machine was and while {args.busy} busy loops ran. "
        f"CPU: {start['cpu_model']}, {start['cpu_count']} cores. Load (1/5/15 min) at the start "
        f"{start['load_average']}, at the end {end['load_average']}. Probe quiet value: {args.quiet_note}.",
        "",
        "| sweep | load at start | at end | seconds | median inflation | median band w |",
        "|---|---|---|---|---|---|",
        f"| as is | {quiet['load_start']} | {quiet['load_end']} | {quiet['seconds']:.0f} | {_probe(quiet)} |",
        f"| + {args.busy} busy loops | {loaded['load_start']} | {loaded['load_end']} "
        f"| {loaded['seconds']:.0f} "
        f"| {_probe(loaded)} |",
        "",
        *(
            [
                f"**Indicative only: the machine was shared** (load {quiet['load_start'][0]} at the start of "
                f"the 'as is' sweep, {start['cpu_count']} cores; other jobs ran throughout), so 'as is' was "
                "not quiet. Re-run this script on a quiet machine for the acceptance figures.",
                "",
            ]
            if quiet["load_start"] and quiet["load_start"][0] > (start["cpu_count"] or 1)
            else []
        ),
        "Agreement: among the runs decided (not marginal) in both sweeps, those with the same verdict; "
        "marginal: the share of runs marginal in either sweep (only the normalised rule has a band).",
        "",
        "| rule | runs | decided | agree | agreement | marginal | real_time fails (as is) | (loaded) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in table.itertuples(index=False):
        lines.append(
            f"| {r.rule} | {r.runs} | {r.decided} | {r.agree} | {r.agreement:.1%} | {r.marginal:.1%} | "
            f"{r[6]} | {r[7]} |"
        )
    lines += [
        "",
        "Per run: the verdict of each sweep with its margin (deadline / max: normalised, and the raw "
        "CPU rule's).",
        "",
        "<details><summary>runs</summary>",
        "",
        "| N | target | seed | cpu (as is / loaded) | cpu margin | normalised (as is / loaded) | margin |",
        "|---|---|---|---|---|---|---|",
    ]
    for run_id, q in per_run["quiet"].iterrows():
        if run_id not in per_run["loaded"].index:
            continue
        b = per_run["loaded"].loc[run_id]
        lines.append(
            f"| {q.horizon} | {q.target} | {q.seed} | {q.cpu} / {b.cpu} "
            f"| {q.cpu_margin:.2f} / {b.cpu_margin:.2f} "
            f"| {q.normalised} / {b.normalised} | {q.margin:.2f} / {b.margin:.2f} |"
        )
    lines += ["", "</details>", ""]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--busy", type=int, default=2, help="busy-loop processes")
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--quick", action="store_true", help="2 seeds (30 runs per sweep)")
    parser.add_argument("--horizons", default="", help="comma-separated subset of N (default: all)")
    parser.add_argument("--quiet-probe", type=float, default=None, help="the probe's quiet CPU time [s]")
    parser.add_argument("--output", default=str(ROOT / "results" / "verdict-agreement.md"))
    args = parser.parse_args()
    if args.quick:
        args.seeds = 2
    start = machine_state()
    print(f"start: load {start['load_average']}, CPU {start['cpu_model']}", flush=True)
    specs = normalised_specs(args.seeds, [int(n) for n in args.horizons.split(",") if n] or None)
    if args.quiet_probe:
        os.environ[QUIET_ENV] = str(args.quiet_probe)
    with tempfile.TemporaryDirectory() as scratch:
        print(f"{len(specs)} runs, as is ...", flush=True)
        quiet = plain.sweep(specs, Path(scratch) / "quiet", args.workers)
        if not args.quiet_probe:  # the quiet sweep's best probe: this machine's quiet value
            os.environ[QUIET_ENV] = repr(float(quiet["runs"]["probe_quiet_cpu_s"].min()))
        args.quiet_note = f"{float(os.environ[QUIET_ENV]) * 1e3:.3f} ms" + (
            " (given)"
            if args.quiet_probe
            else " (each worker's lowest probe in the quiet sweep; its minimum for the loaded one)"
        )
        print(f"{len(specs)} runs, with {args.busy} busy loops ...", flush=True)
        loops = plain.busy_loops(args.busy)
        try:
            time.sleep(1.0)  # let the loops reach full speed
            loaded = plain.sweep(specs, Path(scratch) / "loaded", args.workers)
        finally:
            plain.stop(loops)
    per_run = {"quiet": verdicts(quiet["runs"]), "loaded": verdicts(loaded["runs"])}
    table = agreement(per_run["quiet"], per_run["loaded"])
    end = machine_state()
    Path(args.output).write_text(report(quiet, loaded, table, per_run, args, start, end))
    print(table.to_string(index=False))
    print(f"end: load {load_average()}, CPU {end['cpu_model']}; wrote {args.output}", flush=True)


if __name__ == "__main__":
    main()
