"""Does the slowdown margin predict? (docs/delay.md#checking-the-margin)

For every cell of a grid: the margin predicted with compute_delay scaled (each command waits
s x its own solve, analysis/margin.py) and the margin of an emulated slower computer (the
controller really computes each solve floor(s) times plus the rest busy, control/slowed.py;
compute_delay scaled with s = 1, so the loop waits for what it computed), both by the same
bisection. They agree when their brackets, widened by one bisection step, overlap. Then what
a fixed delay does to the paper's chosen cell (dt 0.5, N 20) with the paper's controller.

    .venv/bin/python benchmarks/margin_validation.py [--paper] [--seeds 1] [--calibrate] [--out FILE]

Cells: Table 1's dt 0.1 and 0.5 rows and Table 2's cells (--rows adds rows), with the fast
controller (configs/*.yaml:fast) unless --paper. In-process, one core. Measured: the numbers
vary with the machine and its load (printed with them).
"""

from __future__ import annotations

import argparse
import functools
import os
import platform
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from seater_bench.analysis.cells import CELL_PASS_RATE
from seater_bench.analysis.margin import (
    DEFAULT_TOLERANCE,
    CellMargin,
    cell_margins,
    cells_of,
    check_points,
    slowed,
)
from seater_bench.control.factory import get_controller
from seater_bench.control.nmpc_policy import NMPC
from seater_bench.control.ocp import Structure
from seater_bench.control.slowed import SlowedController
from seater_bench.scenario.loading import load_scenario
from seater_bench.scenario.schema import Scenario
from seater_bench.scenario.spec import RunSpec
from seater_bench.sim.closed_loop import simulate

ROOT = Path(__file__).resolve().parent.parent


def _passed(job: tuple[RunSpec, bool]) -> tuple[str, bool, float]:
    """One run: predicted (compute_delay scaled at the spec's slowdown) or, emulated, the
    controller really computing each solve `slowdown` times with the loop waiting for it.
    Also its median solve time by the clock the delay uses (recorded slowed in both cases)."""
    spec, emulate = job
    if emulate:
        controller, _ = get_controller(Structure.of(spec))
        slow = NMPC(SlowedController(controller, spec.loop.slowdown))
        metrics = simulate(slowed(spec, 1.0), controller=slow).metrics
    else:
        metrics = simulate(spec).metrics
    clock = "solve_cpu_time_median_s" if spec.thresholds.real_time_clock == "cpu" else "solve_time_median_s"
    return spec.run_id, bool(metrics["passed"]), float(metrics.get(clock, float("nan")))


class Runs:
    """Runs specs in `workers` processes (each builds or loads its controller once)."""

    def __init__(self, workers: int):
        self.pool = ProcessPoolExecutor(workers) if workers > 1 else None

    def timed(self, specs: list[RunSpec], emulate: bool = False) -> dict[str, tuple[bool, float]]:
        """Whether each run passed, and its median (slowed) solve time, by run id."""
        jobs = [(spec, emulate) for spec in specs]
        done = self.pool.map(_passed, jobs) if self.pool else map(_passed, jobs)
        return {run_id: (passed, median) for run_id, passed, median in done}

    def __call__(self, specs: list[RunSpec], emulate: bool = False) -> dict[str, bool]:
        return {run_id: passed for run_id, (passed, _) in self.timed(specs, emulate).items()}


def slowdown_ratio(
    emulated: dict[str, tuple[bool, float]], predicted: dict[str, tuple[bool, float]]
) -> float:
    """How much slower the emulated computer was than asked: the median over the runs of the
    emulated run's median solve time over the predicted run's (which is s x its own solve)."""
    ratios = [emulated[i][1] / predicted[i][1] for i in emulated if predicted[i][1] > 0]
    return float(statistics.median(ratios)) if ratios else 1.0


def agree(a: CellMargin, b: CellMargin, tolerance: float) -> bool:
    """Brackets [margin, above) widened by one bisection step (a factor 1 + tolerance) overlap."""
    step = 1.0 + tolerance
    return a.margin / step <= b.above and b.margin / step <= a.above


def with_seeds(scenario: Scenario, seeds: int) -> Scenario:
    return scenario.model_copy(update={"noise": scenario.noise.model_copy(update={"seeds": seeds})})


def bracket(m: CellMargin) -> str:
    return f"{m.label} [{m.margin:.3g}, {m.above:.3g})"


def same_rate(a: int, b: int, runs: int, level: float = 0.05) -> bool:
    """Whether a/runs and b/runs passing could be one pass rate: Fisher's exact test, two-sided,
    does not reject at `level` (the stated tolerance of "the same verdict at the same s")."""
    from scipy.stats import fisher_exact

    return bool(fisher_exact([[a, runs - a], [b, runs - b]]).pvalue >= level)


def check(
    config: str, rows: set[float] | None, seeds: int, tolerance: float, runs: Runs, calibrate: bool = False
) -> list[list[str]]:
    """Predicted margin by bisection, then the emulated slower computer at the two check
    points (analysis.margin.check_points) on the same runs (same seeds), the prediction beside
    it at the same s; agree: the emulated cell passes (>= half its runs) where it must and
    fails where it must.

    calibrate: the emulation is as slow as its repeats take, which is not exactly s x a loop
    step's solve (a repeat runs with the caches another repeat left); measure how much slower
    it was than asked (slowdown_ratio) and, if by more than 2 %, run the emulation again asking
    for s / ratio, so that it is the computer s x slower that the prediction describes."""
    scenario = with_seeds(load_scenario(ROOT / config), seeds)
    cells = {c: s for c, s in cells_of(scenario).items() if rows is None or c[0] in rows}
    lines = []
    margins = cell_margins(cells, runs, tolerance)
    for m in margins:
        specs = cells[(m.dt_s, m.horizon)]
        points = check_points(m)
        shown, ok, same, holds = [], True, True, True
        for s, must_pass in zip(points, (True, False)):
            if s is None:
                shown.append("-")
                continue
            at = [slowed(spec, s) for spec in specs]
            predicted_runs, emulated_runs = runs.timed(at), runs.timed(at, emulate=True)
            ratio = slowdown_ratio(emulated_runs, predicted_runs)
            text = f"s {s:.3g}: {_count(emulated_runs)}/{len(specs)}"
            if calibrate and abs(ratio - 1.0) > 0.02 and s / ratio >= 1.0:
                asked = float(f"{s / ratio:.4g}")
                emulated_runs = runs.timed([slowed(spec, asked) for spec in specs], emulate=True)
                again = _count(emulated_runs)
                text += f"; {ratio:.3f}x as slow as asked, so again at {asked:.3g}: {again}/{len(specs)}"
            else:
                text += f" ({ratio:.3f}x as slow as asked)"
            emulated, predicted = _count(emulated_runs), _count(predicted_runs)
            passes = emulated >= CELL_PASS_RATE * len(specs)
            ok &= passes == must_pass
            # The prediction re-run at its own check point: does it hold its bracket?
            holds &= (predicted >= CELL_PASS_RATE * len(specs)) == must_pass
            same &= same_rate(emulated, predicted, len(specs))
            shown.append(f"{text} (predicted {predicted}/{len(specs)})")
        line = [config, f"{m.dt_s:g}", str(m.horizon), str(m.runs), bracket(m), *shown]
        print(" | ".join(line), file=sys.stderr, flush=True)
        lines.append(
            line + ["yes" if ok else "**no**", "yes" if same else "**no**", "yes" if holds else "**no**"]
        )
    return lines


def _count(outcome: dict[str, tuple[bool, float]]) -> int:
    return sum(passed for passed, _ in outcome.values())


def validate(
    config: str, rows: set[float] | None, seeds: int, tolerance: float, runs: Runs
) -> list[list[str]]:
    """Both margins by their own bisection (the first method: two bisections, each on its own
    noise); agree when the brackets, widened by one step, overlap."""
    scenario = with_seeds(load_scenario(ROOT / config), seeds)
    cells = {c: s for c, s in cells_of(scenario).items() if rows is None or c[0] in rows}
    lines = []
    ours = cell_margins(cells, runs, tolerance)
    theirs = cell_margins(cells, lambda specs: runs(specs, emulate=True), tolerance)
    for p, e in zip(ours, theirs, strict=True):
        ok = agree(p, e, tolerance)
        line = [config, f"{p.dt_s:g}", str(p.horizon), str(p.runs), bracket(p), bracket(e)]
        print(" | ".join(line), file=sys.stderr, flush=True)
        lines.append(line + ["yes" if ok else "**no**"])
    return lines


def chosen_cell(config: str, delays: list[float]) -> list[list[str]]:
    """Pass rate and mean position error of (dt 0.5, N 20) under each fixed compute delay."""
    scenario = load_scenario(ROOT / config)
    specs = cells_of(scenario)[(0.5, 20)]
    lines = []
    for delay in delays:
        loop = {"compute_delay": "fixed", "delay_s": delay} if delay else {}
        results = [simulate(s.model_copy(update={"loop": s.loop.model_copy(update=loop)})) for s in specs]
        passed = sum(bool(r.metrics["passed"]) for r in results)
        error = sum(r.metrics["position_error_m"] for r in results) / len(results)
        overruns = sum(r.metrics.get("overruns", 0) for r in results)
        reasons = sorted({x for r in results for x in str(r.metrics["fail_reasons"]).split(";") if x})
        lines.append(
            [
                config,
                f"{delay:g}",
                f"{passed}/{len(results)}",
                f"{error:.3f}",
                str(overruns),
                ", ".join(reasons),
            ]
        )
    return lines


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def table(header: list[str], lines: list[list[str]]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join(out + ["| " + " | ".join(line) + " |" for line in lines])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--paper", action="store_true", help="the paper's IPOPT controller (slow)")
    parser.add_argument("--seeds", type=int, default=1)
    parser.add_argument("--tolerance", type=float, default=DEFAULT_TOLERANCE)
    parser.add_argument("--rows", default="0.1,0.5", help="Table 1's dt rows")
    parser.add_argument("--no-chosen", action="store_true", help="skip the (0.5, 20) delay study")
    parser.add_argument("--no-table2", action="store_true", help="Table 1's rows only")
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--workers", type=int, default=1, help="processes for the runs")
    parser.add_argument(
        "--calibrate",
        action="store_true",
        help="run the emulation again where its repeats made it more than 2 %% slower or faster "
        "than asked (see check)",
    )
    parser.add_argument(
        "--bisect-both",
        action="store_true",
        help="the first method: bisect the emulated margin too (slow, and noisier) instead of "
        "checking the prediction's bracket",
    )
    args = parser.parse_args()
    runs = Runs(args.workers)
    method = validate if args.bisect_both else functools.partial(check, calibrate=args.calibrate)

    suffix = "" if args.paper else ":fast"
    started, load0 = time.perf_counter(), os.getloadavg()
    rows = {float(r) for r in args.rows.split(",")}
    lines = method(f"configs/table1.yaml{suffix}", rows, args.seeds, args.tolerance, runs)
    if not args.no_table2:
        lines += method(f"configs/obstacles.yaml{suffix}", None, args.seeds, args.tolerance, runs)
    header = (
        ["config", "dt", "N", "runs", "predicted", "emulated", "agree"]
        if args.bisect_both
        else [
            "config",
            "dt",
            "N",
            "runs",
            "predicted",
            "emulated where it must pass",
            "emulated where it must fail",
            "agree",
            "same pass rate at the same s",
            "prediction holds at its check points",
        ]
    )
    agreeing = sum(line[-1 if args.bisect_both else -3] == "yes" for line in lines)
    same = sum(line[-2] == "yes" for line in lines)
    holding = sum(line[-1] == "yes" for line in lines)
    text = [
        "# Slowdown margin: prediction against an emulated slower computer "
        f"({'paper' if args.paper else 'fast'} controller)",
        "",
        f"`benchmarks/margin_validation.py {' '.join(sys.argv[1:])}`; "
        f"bisection tolerance {args.tolerance:g} (one step: a factor {1 + args.tolerance:g}). "
        "Predicted: compute_delay scaled (each command waits s x its own solve). Emulated: each solve "
        "really computed s times (control/slowed.py). Brackets are [largest passing s, smallest failing s). "
        + (
            ""
            if args.bisect_both
            else "Checked: the emulated cell (same runs, same seeds) at one bisection step below the "
            "bracket must pass (>= half its runs), at one step above it must fail. "
        )
        + (
            "Calibrated (--calibrate): where the emulation was more than 2 % slower or faster than "
            "asked (its runs' median solve time over the prediction's, median over the cell), it was "
            "run again asking s / that ratio, and the second run decides. "
            if args.calibrate
            else ""
        )
        + "Measured: varies with the machine and its load.",
        "",
        table(header, lines),
        "",
        f"**Agreement: {agreeing} of {len(lines)} cells** within one bisection step."
        + (
            ""
            if args.bisect_both
            else f" **Same pass rate at the same s** (Fisher's exact test, p >= 0.05, at both check "
            f"points): {same} of {len(lines)} cells. **The prediction re-run at its own check points "
            f"holds its bracket** in {holding} of {len(lines)} cells (a measured prediction varies "
            "from one run to the next)."
        ),
    ]
    if not args.no_chosen:
        delays = [0.0, 0.1, 0.2, 0.3, 0.5, 0.7, 1.0]
        chosen = chosen_cell("configs/table1.yaml", delays) + chosen_cell("configs/obstacles.yaml", delays)
        text += [
            "",
            "## What a fixed compute delay does to the paper's chosen cell "
            "(dt 0.5, N 20, paper's IPOPT controller)",
            "",
            "Every command acts `delay` seconds after its measurement (the previous one holds meanwhile); "
            "deterministic. A delay >= dt overruns: the next solve waits for the first sample "
            "after delivery.",
            "",
            table(
                ["config", "delay [s]", "passed", "mean position error [m]", "overruns", "fail reasons"],
                chosen,
            ),
        ]
    elapsed = time.perf_counter() - started
    text += [
        "",
        f"Machine: {cpu_model()}, {os.cpu_count()} cores; load average "
        f"{load0[0]:.2f} at the start, {os.getloadavg()[0]:.2f} at the end (its own {args.workers} "
        "workers count in it); "
        f"{elapsed:.0f} s in all.",
        "",
    ]
    report = "\n".join(text)
    print(report)
    if args.out is not None:
        args.out.write_text(report)


if __name__ == "__main__":
    main()
