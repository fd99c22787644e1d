"""How the tool's cost grows with the number of runs: `make bench-scale`.

For each size, configs/table1.yaml:fast with as many seeds as give that many runs (60 runs a
seed), each command timed as a user runs it (the CLI in a fresh process; its own peak memory
from a small parent process that waits for it):

- the sweep on the local pool (2 workers) and on Dask processes (a LocalCluster of 2 workers),
  runs/s; the same sweep again with everything cached (resume);
- `table`, `report` and `compare A A` of the local pool's folder;
- bytes and files per run of the results folder;
- `validate` and `sweep --dry-run` of a grid of 10^6 runs;
- start-up: the fixed cost of `sweep` on a cached pair of configs (table1-fast and
  obstacles-fast, 340 runs: CLI start, code hash, checks, no run), and how long a command that
  fails on its input takes to say so (a folder with no results, a file that fails its schema),
  with the modules it imported (`--startup-only` measures these alone, `--python` with another
  interpreter: another checkout's, side by side);
- `recommend` on configs/table1.yaml:recommend-fast cold (an empty code cache) and warm
  (`--recommend-only` measures these alone).

Writes results/scale.md and results/scale.png. Run it on a quiet machine: nothing else running.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
PYTHON = [sys.executable]  # the interpreter whose seater-bench is measured (--python)
RUNS_PER_SEED = 60  # table1-fast: 20 cells x 3 targets
# A small process that runs the CLI as its child and prints: exit code, the child's peak RSS
# (MB), wall seconds (the child's stderr goes to this process's stderr).
_MEASURE = """
import resource, subprocess, sys, time
started = time.perf_counter()
done = subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
elapsed = time.perf_counter() - started
peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
sys.stderr.write(done.stderr[-2000:])
print(done.returncode, peak, elapsed)
"""
# What a command that fails on its input should not have imported.
HEAVY = (
    "casadi",
    "matplotlib",
    "pandas",
    "pyarrow",
    "seater_bench.report.html",
    "seater_bench.sim.closed_loop",
)
# Peak RSS of the CLI process alone (not its workers): measured inside it, at exit.
_CLI = (
    "import atexit, resource, sys\n"
    "atexit.register(lambda: sys.stderr.write("
    "'peak_rss_mb %.1f\\n' % (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)))\n"
    f"heavy = {HEAVY!r}\n"
    "atexit.register(lambda: sys.stderr.write('modules %d, heavy: %s\\n' % ("
    "len(sys.modules), ' '.join(m for m in heavy if m in sys.modules) or 'none')))\n"
    "from seater_bench.cli.app import main\n"
    "main()\n"
)


def cli(*args: object, cwd: Path | None = None) -> dict:
    """Run `seater-bench ARGS` in a fresh process: its wall time and its own peak memory."""
    return cli_run(*args, cwd=cwd)


def cli_run(*args: object, cwd: Path | None = None, fails: bool = False) -> dict:
    """cli(), or with fails=True a command that must exit 2 (its time to say so)."""
    command = [sys.executable, "-c", _MEASURE, PYTHON[0], "-c", _CLI, *map(str, args)]
    done = subprocess.run(command, capture_output=True, text=True, cwd=cwd, check=True)
    code, _, elapsed = done.stdout.split()
    if fails and int(code) == 2:
        modules = [line for line in done.stderr.splitlines() if line.startswith("modules ")]
        return {"seconds": float(elapsed), "modules": modules[-1] if modules else ""}
    if int(code) != 0 or fails:
        raise SystemExit(f"seater-bench {' '.join(map(str, args))} failed ({code}):\n{done.stderr}")
    peaks = [float(line.split()[1]) for line in done.stderr.splitlines() if line.startswith("peak_rss_mb")]
    return {"seconds": float(elapsed), "parent_peak_mb": peaks[-1] if peaks else math.nan}


def config_of(runs: int, folder: Path) -> tuple[Path, int]:
    """table1-fast with the seeds that give at least `runs` runs (and how many that is)."""
    from seater_bench.scenario.loading import compose_file

    scenario = compose_file(ROOT / "configs/table1.yaml:fast").data  # its extends: merged in
    seeds = math.ceil(runs / RUNS_PER_SEED)
    scenario["name"] = f"scale-{runs}"
    scenario["noise"]["seeds"] = seeds
    path = folder / f"scale-{runs}.yaml"
    path.write_text(yaml.safe_dump(scenario, sort_keys=False))
    return path, seeds * RUNS_PER_SEED


def folder_size(folder: Path) -> tuple[int, int]:
    files = [p for p in folder.rglob("*") if p.is_file()]
    return sum(p.stat().st_size for p in files), len(files)


def measure(runs: int, scratch: Path, dask: bool, workers: int) -> dict:
    config, total = config_of(runs, scratch)
    out = scratch / f"pool-{runs}"
    row: dict = {"runs": total}
    sweep = cli("sweep", config, "--out", out, "--workers", workers)
    row["pool_s"], row["pool_runs_per_s"] = sweep["seconds"], total / sweep["seconds"]
    row["sweep_parent_peak_mb"] = sweep["parent_peak_mb"]
    resume = cli("sweep", config, "--out", out, "--workers", workers)
    row["resume_s"], row["resume_parent_peak_mb"] = resume["seconds"], resume["parent_peak_mb"]
    row["table_s"] = cli("table", out)["seconds"]
    report = cli("report", out, "-o", scratch / "report.html")
    row["report_s"], row["report_mb"] = report["seconds"], (scratch / "report.html").stat().st_size / 1e6
    row["compare_s"] = cli("compare", out, out)["seconds"]
    size, files = folder_size(out)
    row["bytes_per_run"], row["files_per_run"] = size / total, files / total
    if dask:
        dask_out = scratch / f"dask-{runs}"
        run = cli("sweep", config, "--out", dask_out, "--executor", "dask", "--workers", workers)
        row["dask_s"], row["dask_runs_per_s"] = run["seconds"], total / run["seconds"]
        shutil.rmtree(dask_out)
    shutil.rmtree(out)
    return row


def first_reports(sizes: list[int], scratch: Path, workers: int) -> list[dict]:
    """For each size, a fresh sweep and two reports of it: the first draws every figure (an
    empty figure cache), the second finds them cached."""
    rows = []
    for size in sizes:
        config, total = config_of(size, scratch)
        out = scratch / f"report-{size}"
        row = {"runs": total, "sweep_s": cli("sweep", config, "--out", out, "--workers", workers)["seconds"]}
        first = cli("report", out, "-o", scratch / "report.html")
        row.update(report_first_s=first["seconds"], report_first_mb=first["parent_peak_mb"])
        row["report_again_s"] = cli("report", out, "-o", scratch / "report.html")["seconds"]
        print(json.dumps(row), flush=True)
        rows.append(row)
        shutil.rmtree(out)
    return rows


def dry_run_of_a_million(scratch: Path) -> dict:
    config, total = config_of(10**6, scratch)
    validate = cli("validate", config)
    dry = cli("sweep", config, "--out", scratch / "million", "--dry-run")
    return {
        "runs": total,
        "validate_s": validate["seconds"],
        "validate_peak_mb": validate["parent_peak_mb"],
        "dry_run_s": dry["seconds"],
        "dry_run_peak_mb": dry["parent_peak_mb"],
    }


STARTUP_REPEATS = 5


def startup(scratch: Path, repeats: int = STARTUP_REPEATS) -> dict:
    """The fixed cost of `sweep` on a cached pair of configs, and the time of commands that fail
    on their input: the median of `repeats` runs each (after one that fills the caches)."""
    import statistics

    pair = [ROOT / "configs/table1.yaml:fast", ROOT / "configs/obstacles.yaml:fast"]
    cwd = scratch / "pair"
    cwd.mkdir(exist_ok=True)
    cli("sweep", *pair, "--workers", 2, cwd=cwd)  # computes the 340 runs, or finds them cached
    empty = scratch / "empty"
    empty.mkdir(exist_ok=True)
    bad = scratch / "bad.yaml"
    bad.write_text("name: bad\ngrid:\n  dt_s: [0.5, -0.1]\n  horizon: [5]\ntargets: [[1, 0, 0]]\n")
    failing = {
        "report_no_results": ("report", empty),
        "table_no_results": ("table", empty),
        "compare_no_results": ("compare", empty, empty),
        "validate_bad_file": ("validate", bad),
        "sweep_bad_file": ("sweep", bad, "--out", scratch / "bad-out"),
        "run_bad_file": ("run", bad),
    }
    row: dict = {"cached_pair_runs": 340}
    row["cached_pair_s"] = statistics.median(
        cli("sweep", *pair, "--workers", 2, cwd=cwd)["seconds"] for _ in range(repeats)
    )
    for name, args in failing.items():
        # In the scratch folder: `python -c` puts the working directory first on sys.path.
        runs = [cli_run(*args, fails=True, cwd=scratch) for _ in range(repeats)]
        row[f"{name}_s"] = statistics.median(r["seconds"] for r in runs)
        row[f"{name}_modules"] = runs[-1]["modules"]
    return row


def recommend_cold(scratch: Path, workers: int = 2) -> dict:
    """`recommend` on configs/table1.yaml:recommend-fast: cold (an empty code cache: every
    setting's controller compiled) and warm (the same cache, a fresh results folder: every run
    computed again, nothing compiled)."""
    cache = scratch / "recommend-code-cache"
    shutil.rmtree(cache, ignore_errors=True)
    config = ROOT / "configs/table1.yaml:recommend-fast"
    previous = os.environ.get("SEATER_BENCH_CACHE_DIR")
    os.environ["SEATER_BENCH_CACHE_DIR"] = str(cache)  # the CLI's child process inherits it
    try:
        cold = cli("recommend", config, "--workers", workers, "--out", scratch / "recommend-cold")
        warm = cli("recommend", config, "--workers", workers, "--out", scratch / "recommend-warm")
    finally:
        if previous is None:
            os.environ.pop("SEATER_BENCH_CACHE_DIR", None)
        else:
            os.environ["SEATER_BENCH_CACHE_DIR"] = previous
    return {"recommend_cold_s": cold["seconds"], "recommend_warm_s": warm["seconds"], "workers": workers}


def recommend_lines(row: dict) -> list[str]:
    return [
        "",
        "## `recommend` cold and warm",
        "",
        f"configs/table1.yaml:recommend-fast, {row['workers']} workers, the CLI in a fresh process: cold "
        f"(an empty code cache) {row['recommend_cold_s']:.1f} s, warm (the code cache filled, a fresh "
        f"results folder) {row['recommend_warm_s']:.1f} s.",
    ]


def machine() -> str:
    model = next(
        (line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo") if line.startswith("model name")),
        platform.processor(),
    )
    return f"{model}, {os.cpu_count()} CPUs, Python {platform.python_version()}"


def load() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = [r["runs"] for r in rows]
    fig, axes = plt.subplots(1, 3, figsize=(14, 4), constrained_layout=True)
    axes[0].plot(runs, [r["pool_runs_per_s"] for r in rows], "o-", label="local pool")
    dask = [(r["runs"], r["dask_runs_per_s"]) for r in rows if "dask_runs_per_s" in r]
    if dask:
        axes[0].plot(*zip(*dask), "s-", label="Dask processes")
    axes[0].set_ylabel("runs / s")
    axes[0].set_ylim(bottom=0)
    for key, label in (
        ("resume_s", "resume (all cached)"),
        ("table_s", "table"),
        ("report_s", "report"),
        ("compare_s", "compare A A"),
    ):
        axes[1].plot(runs, [r[key] for r in rows], "o-", label=label)
    axes[1].set_ylabel("seconds")
    axes[1].set_yscale("log")
    axes[2].plot(runs, [r["bytes_per_run"] / 1e3 for r in rows], "o-", label="kB per run")
    axes[2].plot(runs, [r["sweep_parent_peak_mb"] for r in rows], "s-", label="sweep parent peak MB")
    for ax in axes:
        ax.set_xscale("log")
        ax.set_xlabel("runs")
        ax.grid(True, which="both", lw=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("seater-bench cost against the number of runs (table1-fast, 2 workers)")
    fig.savefig(path, dpi=100)


def startup_lines(row: dict) -> list[str]:
    """The start-up rows of the page."""
    lines = [
        "",
        "## Start-up",
        "",
        f"Median of {STARTUP_REPEATS} runs each, the CLI in a fresh process. `sweep` of the cached pair "
        f"(configs/table1.yaml:fast and configs/obstacles.yaml:fast, {row['cached_pair_runs']} runs, "
        "all reused: CLI start, code hash, checks, no pool needed): "
        f"{row['cached_pair_s']:.2f} s. A command that fails on its input:",
        "",
        "| command | input | s | modules imported |",
        "|---|---|---|---|",
    ]
    for key, command, given in (
        ("report_no_results", "report", "a folder with no results"),
        ("table_no_results", "table", "a folder with no results"),
        ("compare_no_results", "compare", "two folders with no results"),
        ("validate_bad_file", "validate", "a file that fails its schema"),
        ("sweep_bad_file", "sweep", "a file that fails its schema"),
        ("run_bad_file", "run", "a file that fails its schema"),
    ):
        lines.append(f"| `{command}` | {given} | {row[f'{key}_s']:.2f} | {row[f'{key}_modules']} |")
    return lines


def write_markdown(
    rows: list[dict],
    million: dict,
    started: str,
    ended: str,
    path: Path,
    start_up: dict | None = None,
    recommend: dict | None = None,
) -> None:
    lines = [
        "# Cost against the number of runs (`make bench-scale`)",
        "",
        f"Machine: {machine()}. Load average (1, 5, 15 min) at start {started}, at end {ended}.",
        "Each command is the CLI in a fresh process (its import time included), configs/table1.yaml:fast",
        "with more seeds, 2 workers. Parent peak: the CLI process itself, not its workers.",
        "",
        "| runs | pool runs/s | Dask runs/s | sweep parent peak MB | resume s (parent MB) | table s "
        "| report s (MB) | compare A A s | bytes/run | files/run |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        dask = f"{r['dask_runs_per_s']:.0f}" if "dask_runs_per_s" in r else "—"
        # (A row's runs/s counts the command's start-up: the marginal rate below does not.)
        lines.append(
            f"| {r['runs']} | {r['pool_runs_per_s']:.0f} | {dask} | {r['sweep_parent_peak_mb']:.0f} | "
            f"{r['resume_s']:.1f} ({r['resume_parent_peak_mb']:.0f}) | {r['table_s']:.1f} | "
            f"{r['report_s']:.1f} ({r['report_mb']:.1f}) | {r['compare_s']:.1f} | {r['bytes_per_run']:.0f} | "
            f"{r['files_per_run']:.4f} |"
        )
    marginal = [
        f"{b['runs'] - a['runs']} more runs in {b['pool_s'] - a['pool_s']:.1f} s more: "
        f"{(b['runs'] - a['runs']) / (b['pool_s'] - a['pool_s']):.0f} runs/s"
        for a, b in zip(rows, rows[1:], strict=False)
    ]
    lines += [
        "",
        "Marginal throughput of the local pool (the start-up, the reference solve and the last batches'"
        " tail cancel out): " + "; ".join(marginal) + ".",
        "",
        f"A grid of {million['runs']} runs: `validate` {million['validate_s']:.1f} s "
        f"({million['validate_peak_mb']:.0f} MB), `sweep --dry-run` {million['dry_run_s']:.1f} s "
        f"({million['dry_run_peak_mb']:.0f} MB).",
        "",
        "![cost against runs](scale.png)",
        *(startup_lines(start_up) if start_up else []),
        *(recommend_lines(recommend) if recommend else []),
        "",
    ]
    path.write_text("\n".join(lines))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="100,1000,10000,100000", help="run counts, comma-separated")
    parser.add_argument("--dask-up-to", type=int, default=10_000, help="largest size also swept on Dask")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--output", type=Path, default=ROOT / "results/scale.md")
    parser.add_argument(
        "--from-log", type=Path, help="write the page from the JSON lines a run printed (no measuring)"
    )
    parser.add_argument("--startup-only", action="store_true", help="print the start-up rows alone")
    parser.add_argument(
        "--recommend-only", action="store_true", help="print the cold and warm `recommend` times alone"
    )
    parser.add_argument(
        "--reports-only", action="store_true", help="print a first and a second report's time per --sizes"
    )
    parser.add_argument("--python", help="the interpreter whose seater-bench is measured (default: this one)")
    args = parser.parse_args()
    if args.python:
        PYTHON[0] = args.python
    if args.startup_only:
        with tempfile.TemporaryDirectory(prefix="seater-bench-startup-") as scratch:
            print(f"load average: {load()}", flush=True)
            print(json.dumps(startup(Path(scratch))), flush=True)
            print(f"load average: {load()}", flush=True)
        return
    if args.recommend_only:
        with tempfile.TemporaryDirectory(prefix="seater-bench-recommend-") as scratch:
            print(f"load average: {load()}", flush=True)
            print(json.dumps(recommend_cold(Path(scratch), args.workers)), flush=True)
            print(f"load average: {load()}", flush=True)
        return
    if args.reports_only:
        with tempfile.TemporaryDirectory(prefix="seater-bench-reports-") as scratch:
            os.environ["SEATER_BENCH_FIGURE_CACHE"] = str(Path(scratch) / "figure-cache")
            print(f"load average: {load()}", flush=True)
            first_reports([int(s) for s in args.sizes.split(",")], Path(scratch), args.workers)
            print(f"load average: {load()}", flush=True)
        return
    if args.from_log:
        lines = args.from_log.read_text().splitlines()
        found = [json.loads(line) for line in lines if line.startswith("{")]
        loads = [line.split("load average: ")[1] for line in lines if "load average: " in line]
        rows, million = [r for r in found if "pool_s" in r], next(r for r in found if "validate_s" in r)
        start_up = next((r for r in found if "cached_pair_s" in r), None)
        recommend = next((r for r in found if "recommend_cold_s" in r), None)
        plot(rows, args.output.with_suffix(".png"))
        # The log of a run: `uptime` before it and right after it, first.
        started, ended = loads[0].replace(",", ""), loads[1].replace(",", "")
        write_markdown(rows, million, started, ended, args.output, start_up, recommend)
        return
    started = load()
    rows = []
    with tempfile.TemporaryDirectory(prefix="seater-bench-scale-") as scratch:
        # The report's figure cache in the scratch folder: each size's report draws its figures
        # (a first report), and the user's cache is left alone.
        os.environ["SEATER_BENCH_FIGURE_CACHE"] = str(Path(scratch) / "figure-cache")
        # The compiled RTI builds its C once per machine and source (then cached): not a cost of
        # any size, so it is paid here, before the first measurement.
        warm_up, _ = config_of(1, Path(scratch))
        cli("sweep", warm_up, "--out", Path(scratch) / "warm-up", "--workers", args.workers)
        for size in (int(s) for s in args.sizes.split(",")):
            row = measure(size, Path(scratch), size <= args.dask_up_to, args.workers)
            print(json.dumps(row), flush=True)
            rows.append(row)
        million = dry_run_of_a_million(Path(scratch))
        print(json.dumps(million), flush=True)
        start_up = startup(Path(scratch))
        print(json.dumps(start_up), flush=True)
        recommend = recommend_cold(Path(scratch), args.workers)
        print(json.dumps(recommend), flush=True)
    ended = load()
    plot(rows, args.output.with_suffix(".png"))
    write_markdown(rows, million, started, ended, args.output, start_up, recommend)
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
