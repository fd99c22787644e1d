"""`make bench`: solver variants side by side on replayed states, and sweep throughput.

Part 1, per cell (dt, N, obstacles):
- a reference closed loop (the paper-style solver, seed 0, the scenario's noise) gives a sequence
  of measured states; every variant answers the same OCPs from those states, interleaved step by
  step in this one process (the order of variants rotates every step), each warm-started from
  its own previous solution shifted by one step, as in a closed loop;
- per variant: solve time median / p95 / max, iterations, failures, median relative to the
  paper-style solver (single shooting, IPOPT with default options, cold start) measured here;
- and the closed-loop metrics of each variant on the same spec and seed (speed is never bought
  with a worse result), beside the paper-style solver's.
- the second peer, rockit (FATROP), answers the same states after the interleaved variants
  (peer_rockit.py) and runs its own closed loop through closed_loop.simulate;
- a noise probe (noise_probe.py), a fixed computation as long as the compiled RTI's target
  median, interleaved like a variant: its tail is the machine's share of every variant's.
Part 2: runs per second of the Table 1 + Table 2 sweeps (fast and paper-style configs) with 1 and
2 workers, and where the time goes, from cProfile of the same runs in one process.
Part 3: solve time against N and the number of obstacles, condensed single shooting against the
structured multiple-shooting paths (benchmarks/scaling.py, results/scaling.png).

Writes results/bench.md. Timings are only comparable within one run of this script.
"""

from __future__ import annotations

import argparse
import cProfile
import gc
import io
import os
import platform
import pstats
import subprocess
import sys
import tempfile
import time
import warnings
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import baselines  # noqa: E402
import casadi  # noqa: E402
import noise_probe  # noqa: E402
import peer_dompc  # noqa: E402
import peer_rockit  # noqa: E402

from seater_bench import load_scenario, run_spec  # noqa: E402
from seater_bench.control.factory import build_controller, get_controller  # noqa: E402
from seater_bench.control.guesses import keep_outs, shifted  # noqa: E402
from seater_bench.control.nmpc_policy import NMPC  # noqa: E402
from seater_bench.control.ocp import Structure  # noqa: E402
from seater_bench.control.protocol import StepProblem  # noqa: E402
from seater_bench.scenario.schema import Controller  # noqa: E402
from seater_bench.sim.closed_loop import best_plan, simulate  # noqa: E402

PAPER = "ss-ipopt-cold"

# name -> controller fields over the scenario's (the paper's weights stay).
VARIANTS: dict[str, dict] = {
    PAPER: {"warm_start": False},
    "ss-ipopt (project default, warm)": {},
    "ss-ipopt-jit": {"jit": True},
    "ms-ipopt": {"transcription": "multiple_shooting"},
    "ms-ipopt-duals": {"transcription": "multiple_shooting", "warm_start_duals": True},
    "ms-fatrop": {"transcription": "multiple_shooting", "solver": "fatrop"},
    "ms-fatrop-duals": {"transcription": "multiple_shooting", "solver": "fatrop", "warm_start_duals": True},
    "ss-sqp-daqp (GN-SQP, 20 it)": {"solver": "sqp_gn", "qp_solver": "daqp", "sqp_max_iter": 20},
}
for _qp in ("daqp", "qpoases", "osqp", "qrqp", "piqp", "proxqp"):
    VARIANTS[f"ss-rti-{_qp}"] = {"solver": "sqp_gn", "qp_solver": _qp}
for _qp in ("hpipm", "daqp", "qpoases", "osqp", "qrqp", "piqp", "proxqp"):
    VARIANTS[f"ms-rti-{_qp}"] = {"transcription": "multiple_shooting", "solver": "sqp_gn", "qp_solver": _qp}
VARIANTS["ss-rti-daqp-duals"] = {"solver": "sqp_gn", "qp_solver": "daqp", "warm_start_duals": True}
VARIANTS["ss-rti-qpoases-jit"] = {"solver": "sqp_gn", "qp_solver": "qpoases", "jit": True}
# jit with daqp: the compiled real-time iteration (seater_bench/rti.py), its whole closed loop in C.
VARIANTS["ss-rti-daqp-jit"] = {"solver": "sqp_gn", "qp_solver": "daqp", "jit": True}
VARIANTS["ss-rti-daqp-jit-duals"] = {
    "solver": "sqp_gn",
    "qp_solver": "daqp",
    "jit": True,
    "warm_start_duals": True,
}
VARIANTS["ms-rti-hpipm-jit"] = {
    "transcription": "multiple_shooting",
    "solver": "sqp_gn",
    "qp_solver": "hpipm",
    "jit": True,
}
VARIANTS["ms-rti-piqp-jit"] = {
    "transcription": "multiple_shooting",
    "solver": "sqp_gn",
    "qp_solver": "piqp",
    "jit": True,
}
PEER = "do-mpc (ms, ipopt)"
PEER_ROCKIT = "rockit (ms, fatrop)"  # the second peer: the OCP in rockit, on FATROP
# A fixed computation as long as the compiled RTI's target median per solve,
# interleaved like a variant: the machine's own share of the tail (benchmarks/noise_probe.py).
PROBE = "noise probe"
PROBE_LENGTH_S = 50e-6
# `make bench-smoke` (CI): the paper-style solver and the fastest family, beside the peer.
SMOKE_VARIANTS = (PAPER, "ss-rti-daqp", "ss-rti-daqp-jit-duals")

CELLS = [(0.5, 20, True), (0.5, 25, True), (0.1, 25, False)]


@dataclass
class Row:
    name: str
    times: list[float] = field(default_factory=list)
    cpu_times: list[float] = field(default_factory=list)
    iterations: list[int] = field(default_factory=list)
    phases: list[tuple[float, float, float]] = field(default_factory=list)  # sqp_gn only
    failures: int = 0
    build_s: float = 0.0
    closed: dict | None = None
    note: str = ""


def cell_spec(dt: float, horizon: int, with_obstacles: bool):
    scenario = load_scenario(ROOT / "configs" / "obstacles.yaml")
    if not with_obstacles:
        scenario = scenario.model_copy(update={"obstacles": []})
    return run_spec(scenario, dt, horizon, 0, 0)


def with_controller(spec, fields: dict):
    controller = Controller.model_validate({**spec.controller.model_dump(), **fields})
    return spec.model_copy(update={"controller": controller})


class Replayer:
    """One variant answering the replayed OCPs with its own per-run warm start."""

    def __init__(self, spec):
        self.spec = spec
        self.controller = build_controller(Structure.of(spec))
        self.previous, self.duals = None, None

    def solve(self, measured, target, obstacles):
        plan = best_plan(self.controller, measured, target, obstacles, self.spec, self.previous, self.duals)
        controls = (
            plan.controls
            if plan.success
            else (shifted(self.previous) if self.previous is not None else plan.controls * 0)
        )
        self.previous = controls
        if plan.success:
            self.duals = plan.duals
        return plan


class PeerReplayer:
    def __init__(self, spec, make=None):
        self.spec = spec
        self.controller = (make or peer_dompc.DoMPCController)(spec)

    def solve(self, measured, target, obstacles):
        return self.controller.solve(StepProblem(measured, target, obstacles, self.spec.vehicle))


def closed_loop_peer(spec) -> dict:
    """The closed loop of closed_loop.simulate with do-mpc as the controller (same noise draws)."""
    return simulate(spec, controller=NMPC(peer_dompc.DoMPCController(spec))).metrics


def bench_cell(dt, horizon, with_obstacles, variants, peer_reason, rounds):
    base = cell_spec(dt, horizon, with_obstacles)
    specs = {name: with_controller(base, fields) for name, fields in variants.items()}
    reference = simulate(specs[PAPER])
    states = (
        reference.trajectory.measured_states[:-1]
        if not reference.trajectory.reached
        else reference.trajectory.measured_states[:-1]
    )
    states = states[: len(reference.trajectory.solve_times)]
    target = np.asarray(base.target, float)
    obstacles = keep_outs(base)

    rows = {name: Row(name) for name in specs}
    if peer_reason is None:
        rows[PEER] = Row(PEER)
    rows[PROBE] = Row(PROBE)
    probe = noise_probe.NoiseProbe(PROBE_LENGTH_S)
    for round_index in range(rounds):
        replayers = {}
        for name, spec in specs.items():
            started = time.perf_counter()
            replayers[name] = Replayer(spec)
            if round_index == 0:
                rows[name].build_s = time.perf_counter() - started
        if peer_reason is None:
            started = time.perf_counter()
            replayers[PEER] = PeerReplayer(base)
            if round_index == 0:
                rows[PEER].build_s = time.perf_counter() - started
        replayers[PROBE] = probe
        names = list(replayers)
        gc.collect()
        for k, measured in enumerate(states):
            offset = k % len(names)
            for name in names[offset:] + names[:offset]:
                cpu_started = time.thread_time()
                plan = replayers[name].solve(measured, target, obstacles)
                rows[name].cpu_times.append(time.thread_time() - cpu_started)
                rows[name].times.append(plan.solve_time_s)
                rows[name].iterations.append(plan.iterations)
                if plan.phases is not None:
                    rows[name].phases.append(plan.phases)
                rows[name].failures += not plan.success
    for name, spec in specs.items():
        rows[name].closed = simulate(spec).metrics
        timing = getattr(get_controller(Structure.of(spec))[0], "last_run_timing", None)
        if timing is not None:  # the closed loop ran in C: its own clock per whole step
            step = timing["step_times"]
            rows[name].note = f"{_ms(np.median(step))} / {_ms(np.percentile(step, 99))} / {_ms(step.max())}"
    if peer_reason is None:
        rows[PEER].closed = closed_loop_peer(base)
    return base, len(states), rows


def bench_rockit(base, states, rows, rounds):
    """The rockit peer on the same replayed states (after the interleaved variants) and its own
    closed loop through closed_loop.simulate."""
    target = np.asarray(base.target, float)
    row = rows[PEER_ROCKIT] = Row(PEER_ROCKIT)
    for round_index in range(rounds):
        started = time.perf_counter()
        replayer = PeerReplayer(base, peer_rockit.RockitController)
        if round_index == 0:
            row.build_s = time.perf_counter() - started
        for measured in states:
            cpu_started = time.thread_time()
            plan = replayer.solve(measured, target, None)
            row.cpu_times.append(time.thread_time() - cpu_started)
            row.times.append(plan.solve_time_s)
            row.iterations.append(plan.iterations)
            row.failures += not plan.success
    row.closed = simulate(base, controller=NMPC(peer_rockit.RockitController(base))).metrics


def _ms(seconds: float) -> str:
    return f"{seconds * 1e3:.3f}"


def cell_markdown(base, steps, rows: dict[str, Row], rounds) -> list[str]:
    rows = dict(rows)
    probe = rows.pop(PROBE, None)
    paper_median = float(np.median(rows[PAPER].times))
    peer_median = float(np.median(rows[PEER].times)) if PEER in rows else None
    paper_closed = rows[PAPER].closed
    lines = [
        f"### dt {base.dt_s:g} s, N {base.horizon}, {len(base.obstacles)} obstacles",
        "",
        f"{steps} replayed states x {rounds} round(s) per variant (the measured states of the "
        f"paper-style closed loop, target {tuple(base.target)}, seed {base.seed}, noise as in "
        "configs/obstacles.yaml). Times in ms per step; speed-up = paper-style median / variant "
        "median. CPU max: the largest CPU time of this thread over one whole solve() (the timed call plus "
        "its Python around it): a wall-clock max far above it is a step on which the process was "
        "preempted by other programs; the CPU clock does include interrupts and, in a VM, time the "
        "hypervisor took (see the noise probe below the table). Closed loop: the variant's own closed "
        "loop on the same spec and seed.",
        "",
        "| variant | median | p95 | p99 | max | CPU max | speed-up vs paper | vs do-mpc | "
        "iterations (mean) | failed steps | "
        "build [s] | closed loop: position error [m] | Δ vs paper | rotation [rad] | min clearance [m] | "
        "reached | solver failures |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    ordered = sorted(rows.values(), key=lambda r: np.median(r.times))
    for row in ordered:
        t = np.asarray(row.times)
        median = float(np.median(t))
        closed = row.closed or {}
        delta = closed.get("position_error_m", np.nan) - paper_closed["position_error_m"]
        vs_peer = f"{peer_median / median:.1f}x" if peer_median else "—"
        lines.append(
            f"| {row.name} | {_ms(median)} | {_ms(np.percentile(t, 95))} | {_ms(np.percentile(t, 99))} | "
            f"{_ms(t.max())} | "
            f"{_ms(max(row.cpu_times))} | "
            f"{paper_median / median:.1f}x | {vs_peer} | {np.mean(row.iterations):.1f} | {row.failures} | "
            f"{row.build_s:.2f} | {closed.get('position_error_m', np.nan):.4f} | {delta:+.4f} | "
            f"{closed.get('rotation_error_rad', np.nan):.4f} | {closed.get('min_clearance_m', np.nan):.4f} | "
            f"{'yes' if closed.get('reached') else 'no'} | {closed.get('solver_failures', '—')} |"
        )
    if probe is not None:
        t = np.asarray(probe.times)
        spread = " / ".join(_ms(value) for value in (np.median(t), *np.percentile(t, [95, 99]), t.max()))
        lines += [
            "",
            f"Noise probe: a fixed computation of {_ms(PROBE_LENGTH_S)} ms (the compiled RTI's target "
            f"median), interleaved with the variants: median / p95 / p99 / max {spread} ms; "
            f"{np.mean(t > 2 * PROBE_LENGTH_S):.1%} of its {len(t)} samples took over twice as long. "
            "Its spread is the machine's alone (interrupts, hypervisor, other programs), by the wall "
            "clock (CLOCK_MONOTONIC).",
        ]
    step_lines = [f"- {row.name}: {row.note}" for row in ordered if row.note]
    if step_lines:
        lines += [
            "",
            "Whole closed-loop step (measure, solve, plant step, record), median / p99 / max [ms], timed "
            "per step by the C loop of the variant's own closed loop:",
            "",
            *step_lines,
        ]
    return lines + phase_markdown(ordered)


def phase_markdown(rows: list[Row]) -> list[str]:
    """Per sqp_gn variant: where a solve's time goes (median per step, as acados' time_lin /
    time_qp): linearisation (QP data), the QP solves, and Python around them inside solve()."""
    with_phases = [row for row in rows if row.phases]
    if not with_phases:
        return [""]
    lines = [
        "",
        "Per-phase breakdown of the Gauss-Newton SQP / RTI variants (median per step, ms; share of "
        "the median total):",
        "",
        "| variant | linearisation | QP solve | Python around | total |",
        "|---|---|---|---|---|",
    ]
    for row in with_phases:
        lin, qp, python = np.median(np.asarray(row.phases), axis=0)
        total = lin + qp + python
        lines.append(
            f"| {row.name} | {_ms(lin)} ({lin / total:.0%}) | {_ms(qp)} ({qp / total:.0%}) | "
            f"{_ms(python)} ({python / total:.0%}) | {_ms(total)} |"
        )
    return lines + [""]


# --- part 2: sweep throughput -------------------------------------------------------------


def _sweep_wall(configs: list[str], workers: int, env, out: Path | None = None, cwd: Path = ROOT) -> float:
    """Wall clock of one `seater-bench sweep CONFIG... --workers W --force` (into `out`, or into
    results/<name> under `cwd`)."""
    started = time.perf_counter()
    subprocess.run(
        [
            str(Path(sys.executable).parent / "seater-bench"),
            "sweep",
            *(str(ROOT / config) for config in configs),
            "--workers",
            str(workers),
            "--force",
            *(["--out", str(out)] if out else []),
        ],
        check=True,
        cwd=cwd,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    return time.perf_counter() - started


def _verdicts(folder: Path) -> dict:
    from seater_bench.report.tables import cell_table
    from seater_bench.runs.runs_csv import load_results

    table = cell_table(load_results(folder))
    return {(row.dt_s, int(row.horizon)): row.verdict for row in table.itertuples()}


FAST_SET = (
    "fast: table1-fast + obstacles-fast (RTI, DAQP)",
    "configs/table1.yaml:fast",
    "configs/obstacles.yaml:fast",
)
PAPER_SET = ("paper-style: table1 + obstacles (IPOPT)", "configs/table1.yaml", "configs/obstacles.yaml")


def throughput(paper_workers: list[int]) -> list[str]:
    from seater_bench.runs.runs_csv import load_results

    env = {**os.environ}
    lines = [
        "## Sweep throughput: Table 1 (300 runs) + Table 2 (40 runs), 5 seeds",
        "",
        "Wall clock of `seater-bench sweep CONFIG --workers W --force` (fresh results folder, so "
        "nothing is reused; process start-up, solver builds (from the jit cache, filled by an untimed "
        "sweep before) and writing results included), one command per table, and of one command "
        "for both (`seater-bench sweep TABLE1 TABLE2 ...`: one start-up; median of three, all three "
        "in brackets). Σ run wall: the runs' own wall_time_s added up; with 2 workers on 2 idle cores "
        "it stays as with 1 worker, and grows where the workers had to share the CPU with other programs.",
        "",
        "| configs | workers | Table 1 [s] | Table 2 [s] | total [s] | one command for both [s] | runs/s "
        "(one command, else total) | Σ run wall [s] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    verdicts = {}
    with tempfile.TemporaryDirectory() as scratch:
        # Untimed first: the compiled libraries of the fast configs' 28 structures into the jit
        # cache (once per machine and code version, under a second each), as every later sweep
        # finds them.
        for config in FAST_SET[1:]:
            _sweep_wall([config], 2, env, Path(scratch) / f"warm-up-{Path(config).stem}")
        for (label, table1, table2), worker_counts in ((FAST_SET, [1, 2]), (PAPER_SET, paper_workers)):
            for workers in worker_counts:
                out1 = Path(scratch) / f"{table1.split('/')[-1]}-{workers}"
                out2 = Path(scratch) / f"{table2.split('/')[-1]}-{workers}"
                first, second = (
                    _sweep_wall([table1], workers, env, out1),
                    _sweep_wall([table2], workers, env, out2),
                )
                total = first + second
                # Both in one command, three times, each in a fresh working folder (the fast set
                # only: the paper-style one would take minutes more).
                together = []
                for repeat in range(3 if label == FAST_SET[0] else 0):
                    folder = Path(scratch) / f"together-{workers}-{repeat}"
                    folder.mkdir()
                    together.append(_sweep_wall([table1, table2], workers, env, cwd=folder))
                one = float(np.median(together)) if together else total
                each = f"{one:.2f} ({', '.join(f'{t:.2f}' for t in together)})" if together else "—"
                busy = sum(load_results(out)["wall_time_s"].sum() for out in (out1, out2))
                lines.append(
                    f"| {label} | {workers} | {first:.2f} | {second:.2f} | {total:.2f} | {each} "
                    f"| {340 / one:.0f} | {busy:.1f} |"
                )
                table2_cells = {("Table 2",) + key: v for key, v in _verdicts(out2).items()}
                verdicts.setdefault(label, {**_verdicts(out1), **table2_cells})
    if PAPER_SET[0] in verdicts:
        fast, paper = verdicts[FAST_SET[0]], verdicts[PAPER_SET[0]]
        differ = [key for key in paper if fast.get(key) != paper[key]]
        lines += [
            "",
            "Cell verdicts (PASS/FAIL per dt x N) of the fast configs against the paper-style ones: "
            + (f"the same in all {len(paper)} cells." if not differ else f"they differ in {differ}."),
        ]
    return lines + [""]


def profile_breakdown() -> list[str]:
    """cProfile of the fast Table 1 + 2 runs in this process (as one worker would run them)."""
    from seater_bench import expand
    from seater_bench import load_scenario as load
    from seater_bench.control import factory as controllers
    from seater_bench.runs.store import ResultStore
    from seater_bench.runs.sweep import execute

    specs = expand(load(ROOT / "configs/table1.yaml:fast")) + expand(
        load(ROOT / "configs/obstacles.yaml:fast")
    )
    controllers._LOCAL.__dict__.clear()  # fresh solver cache: builds are counted
    with tempfile.TemporaryDirectory() as scratch:
        store = ResultStore(scratch)
        profiler = cProfile.Profile()
        started = time.perf_counter()
        profiler.enable()
        solve_total = 0.0
        batch: tuple[list, list] = ([], [])
        for spec in specs:
            record, trajectory = execute(spec)
            batch[0].append(record)
            batch[1].append(trajectory)
            solve_total += record.metrics.get("solve_time_total_s", 0.0)
            if len(batch[0]) == 64:  # about the size of a sweep's batch of these runs
                store.commit(store.next_batch_number(), *batch)
                batch = ([], [])
        if batch[0]:
            store.commit(store.next_batch_number(), *batch)
        store.write_table([s.run_id for s in specs])
        profiler.disable()
        wall = time.perf_counter() - started
    stats = pstats.Stats(profiler, stream=io.StringIO())

    def cumulative(module_part: str, function: str) -> float:
        return sum(v[3] for k, v in stats.stats.items() if module_part in k[0] and k[2] == function)

    build = cumulative("controllers.py", "build_controller")
    metrics = cumulative("metrics.py", "compute_metrics")
    simulate_total = cumulative("closed_loop.py", "simulate")
    io_time = cumulative("store.py", "commit") + cumulative("store.py", "write_table")
    # The compiled path runs a whole loop in one C call (rti.run_closed_loop): what is not a
    # timed solve there is the C loop's plant step and bookkeeping, plus the replayed steps.
    loop = simulate_total - build - solve_total - metrics
    rows = [
        ("solver build (transcription, CasADi functions, QP setup)", build),
        ("solver calls (the timed call, sum of solve_time)", solve_total),
        ("the rest of the closed loop (Python or C: noise, plant, records, replay)", loop),
        ("metrics", metrics),
        ("I/O: batches of records and trajectories, runs.parquet and runs.csv", io_time),
        (
            "other (spec dumps, sweep bookkeeping, profiler)",
            wall - simulate_total - io_time,
        ),
    ]
    text = io.StringIO()
    pstats.Stats(profiler, stream=text).sort_stats("tottime").print_stats(12)
    top = "\n".join(line for line in text.getvalue().splitlines() if line.strip())[-2500:]
    lines = [
        "### Where the time goes (fast configs, 340 runs in one process, cProfile)",
        "",
        f"{len(specs)} runs in {wall:.1f} s under the profiler (which adds overhead to every Python call).",
        "",
        "| part | seconds | share |",
        "|---|---|---|",
    ]
    lines += [f"| {name} | {seconds:.2f} | {seconds / wall:.0%} |" for name, seconds in rows]
    lines += ["", "Top functions by own time:", "", "```", top, "```", ""]
    return lines


def machine() -> list[str]:
    model = next(
        (
            line.split(":", 1)[1].strip()
            for line in subprocess.run(["lscpu"], capture_output=True, text=True).stdout.splitlines()
            if line.startswith("Model name")
        ),
        platform.processor(),
    )
    load = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    return [f"- CPU: {model}, {os.cpu_count()} logical cores", f"- load: `{load}`"]


def main():
    # do-mpc calls numpy on CasADi values; CasADi 3.8 warns about it once per process.
    warnings.filterwarnings("ignore", category=FutureWarning)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", default=str(ROOT / "results" / "bench.md"))
    parser.add_argument(
        "--rounds", type=int, default=10, help="replays of each cell's state sequence (10: 200 samples)"
    )
    parser.add_argument("--quick", action="store_true", help="one cell, one round, no throughput")
    parser.add_argument(
        "--smoke",
        action="store_true",
        help=f"CI smoke test: one cell, {', '.join(SMOKE_VARIANTS)} and the peer, one round, no throughput",
    )
    parser.add_argument("--paper-workers", default="1,2", help="worker counts for the paper-style sweeps")
    args = parser.parse_args()

    peer_reason = peer_dompc.available()
    if peer_reason:
        print(f"skipping the do-mpc peer: {peer_reason}", flush=True)
    rockit_reason = peer_rockit.available()
    if rockit_reason:
        print(f"skipping the rockit peer: {rockit_reason}", flush=True)
    before, load_before = machine(), os.getloadavg()[0]
    peer_version = peer_dompc.version() if not peer_reason else f"— ({peer_reason})"
    lines = [
        "# Solver benchmark (`make bench`)",
        "",
        f"Generated {datetime.now(UTC).strftime('%Y-%m-%d %H:%M UTC')} by benchmarks/bench.py; CasADi "
        f"{casadi.__version__}, do-mpc {peer_version}, Python {platform.python_version()}, rockit-meco "
        f"{peer_rockit.version() if not rockit_reason else '— (' + rockit_reason + ')'}.",
        "",
        "Machine at the start:",
        *before,
        "",
        "{load_note}",
        "",
        "## Per-step solve time on the same replayed states",
        "",
    ]
    args.quick |= args.smoke
    cells = CELLS[:1] if args.quick else CELLS
    rounds = 1 if args.quick else args.rounds
    variants = {name: VARIANTS[name] for name in SMOKE_VARIANTS} if args.smoke else VARIANTS
    for dt, horizon, obstacles in cells:
        print(f"cell dt {dt}, N {horizon}, obstacles {obstacles} ...", flush=True)
        base, steps, rows = bench_cell(dt, horizon, obstacles, variants, peer_reason, rounds)
        if rockit_reason is None:
            reference = simulate(with_controller(base, VARIANTS[PAPER])).trajectory
            bench_rockit(base, reference.measured_states[:steps], rows, rounds)
        lines += cell_markdown(base, steps, rows, rounds)
    print("baselines ...", flush=True)
    lines += baselines.baselines_section(rounds=1 if args.quick else 3)
    if args.smoke:  # the profile takes seconds and drives the sweep's own execute(): guard it too
        lines += profile_breakdown()
    if not args.quick:
        print("sweep throughput ...", flush=True)
        lines += throughput([int(w) for w in args.paper_workers.split(",") if w])
        print("profile ...", flush=True)
        lines += profile_breakdown()
        print("scaling with N and obstacles ...", flush=True)
        import scaling

        lines += scaling.scaling_section(Path(args.output).with_name("scaling.png"))
    lines += ["Machine at the end:", *machine(), ""]
    # Judged by the 1-minute load: at the start against the core count (the run's own load is 1),
    # at the end against the core count itself (its 2-worker sweeps load both cores shortly before).
    cores = os.cpu_count() or 1
    quiet = load_before < cores * 0.75 and os.getloadavg()[0] <= cores
    note = (
        "Nothing else was running (load at the start and end above; the end includes the bench's own "
        "2-worker sweeps): the figures are this machine's."
        if quiet
        else "Other programs were using this machine's CPU while it ran (see the load above), so single "
        "timings are noisy: compare medians and ratios measured side by side in this run."
    )
    Path(args.output).write_text("\n".join(lines).replace("{load_note}", note))
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
