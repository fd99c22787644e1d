"""A study of 10^6 runs, swept as slices that each resume the ones before: `make bench-million`.

configs/table1.yaml:fast with 16,670 seeds (1,000,200 runs, 60 a seed), into one results folder,
in SLICES sweeps: slice k sweeps the first k/SLICES of the seeds, so it reuses what slices 1 to
k - 1 computed and computes 100,020 runs more. Then, on the whole folder, each command as a user
runs it (the CLI in a fresh process, as benchmarks/scale.py times it): the sweep once more
(everything reused: resume), `table`, `report` and `compare A A`, and the folder's bytes and
files per run. Each CLI's own CPU seconds (user + system, without its workers) are recorded too:
the parent's cost per run, which bounds what more workers could give (the estimate for a
16-worker cluster on the page).

Writes results/scale-million.md from the JSON lines it prints (--from-log writes the page again
from a saved log). It takes about 1.5 hours on 2 cores and about 28 GB of disk in --scratch; run
it on a quiet machine.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml
from scale import _MEASURE, PYTHON, ROOT, RUNS_PER_SEED, config_of, folder_size, load, machine

SLICES = 10
SEEDS = 16_670  # 1,000,200 runs
# The CLI with its own CPU time (not its children's) and peak RSS written at exit.
_CLI = (
    "import atexit, resource, sys\n"
    "def _said():\n"
    "    own = resource.getrusage(resource.RUSAGE_SELF)\n"
    "    sys.stderr.write('own %.3f %.1f\\n' % (own.ru_utime + own.ru_stime, own.ru_maxrss / 1024))\n"
    "atexit.register(_said)\n"
    "from seater_bench.cli.app import main\n"
    "main()\n"
)


def timed(*args: object) -> dict:
    """`seater-bench ARGS` in a fresh process: wall seconds, its own CPU seconds and peak MB."""
    command = [sys.executable, "-c", _MEASURE, PYTHON[0], "-c", _CLI, *map(str, args)]
    done = subprocess.run(command, capture_output=True, text=True, check=True)
    code, _, elapsed = done.stdout.split()
    if int(code) != 0:
        raise SystemExit(f"seater-bench {' '.join(map(str, args))} failed ({code}):\n{done.stderr}")
    own = [line.split() for line in done.stderr.splitlines() if line.startswith("own ")]
    cpu, peak = (float(own[-1][1]), float(own[-1][2])) if own else (math.nan, math.nan)
    return {"seconds": float(elapsed), "parent_cpu_s": cpu, "parent_peak_mb": peak}


def slice_config(scratch: Path, seeds: int) -> Path:
    """The study's config with its first `seeds` seeds (one name: one results folder)."""
    path, _ = config_of(seeds * RUNS_PER_SEED, scratch)
    scenario = yaml.safe_load(path.read_text())
    scenario["name"] = "scale-million"
    out = scratch / f"slice-{seeds}.yaml"
    out.write_text(yaml.safe_dump(scenario, sort_keys=False))
    return out


def measure(scratch: Path, workers: int, slices: int, seeds: int, swept: int) -> list[dict]:
    """The first `swept` of the study's `slices` slices, then the commands on the folder they made."""
    folder = scratch / "million"
    rows = []
    for k in range(1, swept + 1):
        config = slice_config(scratch, math.ceil(seeds * k / slices))
        row = {"slice": k, "runs": math.ceil(seeds * k / slices) * RUNS_PER_SEED, "load": load()}
        row.update(timed("sweep", config, "--out", folder, "--workers", workers))
        rows.append(row)
        print(json.dumps(row), flush=True)
    whole = {"whole": True, "runs": rows[-1]["runs"], "of": seeds * RUNS_PER_SEED, "load": load()}
    resume = timed("sweep", config, "--out", folder, "--workers", workers)
    whole.update({f"resume_{key}": value for key, value in resume.items()})
    for name, args in (
        ("table", ("table", folder)),
        ("report", ("report", folder, "-o", scratch / "report.html")),
        ("compare", ("compare", folder, folder)),
    ):
        whole.update({f"{name}_{key}": value for key, value in timed(*args).items()})
    whole["report_mb"] = (scratch / "report.html").stat().st_size / 1e6
    size, files = folder_size(folder)
    whole["bytes_per_run"], whole["files_per_run"] = size / whole["runs"], files / whole["runs"]
    print(json.dumps(whole), flush=True)
    rows.append(whole)
    return rows


def write_markdown(rows: list[dict], started: str, ended: str, output: Path, workers: int) -> None:
    slices = [r for r in rows if "slice" in r]
    whole = next(r for r in rows if r.get("whole"))
    step = slices[0]["runs"]
    lines = [
        "# A study of 10^6 runs, in slices (`make bench-million`)",
        "",
        f"Machine: {machine()}. Load average (1, 5, 15 min) at start {started}, at end {ended}.",
        f"configs/table1.yaml:fast with {whole['of'] // RUNS_PER_SEED} seeds ({whole['of']} runs), "
        f"{workers} workers, `store.trajectories: all`, into one folder in slices of {step} runs: slice k "
        "sweeps the first k slices' seeds, reusing what the slices before it computed"
        + (
            f"; the first {len(slices)} slices were swept ({whole['runs']} runs), the rest is estimated below"
            if whole["runs"] < whole["of"]
            else ""
        )
        + ". Each command is the CLI in a fresh process; parent: the CLI process alone (CPU: user + system).",
        "",
        "| slice | runs in the folder after it | wall s | new runs/s | parent CPU s | parent CPU ms/new run "
        "| parent peak MB | load at start |",
        "|---|---|---|---|---|---|---|---|",
    ]
    # What each slice computed: the runs it added to the folder.
    added = [row["runs"] - before for row, before in zip(slices, [0] + [r["runs"] for r in slices])]
    for row, new in zip(slices, added):
        lines.append(
            f"| {row['slice']} | {row['runs']} | {row['seconds']:.0f} | {new / row['seconds']:.0f} | "
            f"{row['parent_cpu_s']:.0f} | {1e3 * row['parent_cpu_s'] / new:.3f} | "
            f"{row['parent_peak_mb']:.0f} | {row['load'].split()[0]} |"
        )
    rates = [new / row["seconds"] for row, new in zip(slices, added)]
    lines += [
        "",
        f"New runs per second, first slice {rates[0]:.0f}, last {rates[-1]:.0f}: the last slice's cost "
        f"per run is {rates[0] / rates[-1]:.2f}x the first's (a flat curve: within 1.3x).",
        "",
        f"On the whole folder ({whole['runs']} runs; load {whole['load']} before):",
        "",
        "| command | wall s | parent CPU s | parent peak MB |",
        "|---|---|---|---|",
    ]
    for name, label in (
        ("resume", "`sweep` again, everything reused"),
        ("table", "`table`"),
        ("report", f"`report` (a first report: {whole['report_mb']:.1f} MB page)"),
        ("compare", "`compare A A`"),
    ):
        lines.append(
            f"| {label} | {whole[f'{name}_seconds']:.1f} | {whole[f'{name}_parent_cpu_s']:.1f} | "
            f"{whole[f'{name}_parent_peak_mb']:.0f} |"
        )
    # A worker's CPU a run: the slices' wall time on `workers` busy cores, less the parent's share.
    computed = sum(added)
    wall = sum(r["seconds"] for r in slices)
    parent = sum(r["parent_cpu_s"] for r in slices)
    worker_ms = 1e3 * (wall * workers - parent) / computed
    # The first slice's parent has no runs before it: its cost a run is a single sweep's.
    first_ms = 1e3 * slices[0]["parent_cpu_s"] / slices[0]["runs"]
    last_ms = 1e3 * slices[-1]["parent_cpu_s"] / added[-1]
    cluster = min(16 / worker_ms, 1 / first_ms) * 1e3
    lines += [
        "",
        f"Bytes per run {whole['bytes_per_run']:.0f}, files per run {whole['files_per_run']:.4f}.",
        "",
        "**What a 16-worker Dask cluster would take** (from these figures, not measured): a run "
        f"costs a worker about {worker_ms:.1f} ms of CPU (the slices' {wall:.0f} s on {workers} cores, "
        f"less the parent's {parent:.0f} s, over {computed} runs), so 16 workers would compute about "
        f"{16e3 / worker_ms:.0f} runs/s. The parent's CPU a new run grows with the runs already in the "
        f"folder: {first_ms:.2f} ms in the first slice, {last_ms:.2f} ms in slice {len(slices)}. At the "
        f"first slice's cost (one sweep of the whole study) it settles {1e3 / first_ms:.0f} runs/s, so "
        f"16 workers would run the {whole['of']} runs at about {cluster:.0f} runs/s: "
        f"{whole['of'] / cluster / 60:.0f} min, against {whole['of'] * wall / computed / 3600:.1f} h on "
        f"these {workers} workers at these slices' wall time a run. Swept in slices, the parent would "
        f"bound the later ones: at slice {len(slices)}'s {last_ms:.2f} ms a run it settles "
        f"{1e3 / last_ms:.0f} runs/s. Dask's own cost a task is left out (the Dask rows of "
        "results/scale.md measure it on 2 workers).",
    ]
    output.write_text("\n".join(lines) + "\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--slices", type=int, default=SLICES)
    parser.add_argument("--seeds", type=int, default=SEEDS, help="seeds of the whole study (60 runs each)")
    parser.add_argument(
        "--stop-after", type=int, help="sweep only the first slices (default: all), then the commands on them"
    )
    parser.add_argument("--scratch", type=Path, help="where the folder goes (default: a temporary one)")
    parser.add_argument("--output", type=Path, default=ROOT / "results/scale-million.md")
    parser.add_argument("--from-log", type=Path, help="write the page from the JSON lines a run printed")
    args = parser.parse_args()
    if args.from_log:
        lines = args.from_log.read_text().splitlines()
        rows = [json.loads(line) for line in lines if line.startswith("{")]
        loads = [line.split("load average: ")[1] for line in lines if line.startswith("load average: ")]
        write_markdown(rows, loads[0], loads[-1], args.output, args.workers)
        return
    started = load()
    print(f"load average: {started}", flush=True)
    scratch = Path(tempfile.mkdtemp(prefix="seater-bench-million-", dir=args.scratch))
    # The report's figure cache in the scratch folder: a first report, the user's cache untouched.
    os.environ["SEATER_BENCH_FIGURE_CACHE"] = str(scratch / "figure-cache")
    try:
        # The compiled RTI's C is built once per machine and source: paid before the first slice.
        warm_up, _ = config_of(1, scratch)
        timed("sweep", warm_up, "--out", scratch / "warm-up", "--workers", args.workers)
        swept = min(args.stop_after or args.slices, args.slices)
        rows = measure(scratch, args.workers, args.slices, args.seeds, swept)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    ended = load()
    print(f"load average: {ended}", flush=True)
    write_markdown(rows, started, ended, args.output, args.workers)
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
