"""Which `world.guidance`: none, waypoints and path, on the first worlds of the
shipped world configs, with the fast controller (configs/worlds-*.yaml:fast: compiled RTI on
DAQP, K = 8) and the paper's IPOPT (configs/worlds-*.yaml, K = 8, fewer worlds: it is slow in
clutter). Per family, guidance and (dt, N): runs passed, the commonest failure, collisions and
the median run time.

Writes markdown (default results/guidance.md) with the CPU model and the load before and after.
Two processes (`--workers`); every run is deterministic but its timing.
`--smoke`: one world, one cell (its numbers mean nothing).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from seater_bench import parse_scenario  # noqa: E402
from seater_bench.runs.machine import cpu_model  # noqa: E402
from seater_bench.scenario.loading import compose_file  # noqa: E402
from seater_bench.scenario.spec import iter_specs  # noqa: E402
from seater_bench.sim.closed_loop import RunTimeout, simulate  # noqa: E402

GUIDANCE = ("none", "waypoints", "path")
# (config, worlds, cells) per controller: IPOPT gets fewer worlds and one cell.
FAST_PLAN = [
    ("worlds-corridor.yaml:fast", 6, [(0.5, 20), (0.2, 20)]),
    ("worlds-random.yaml:fast", 9, [(0.5, 20), (0.2, 20)]),
    ("worlds-barn.yaml:fast", 6, [(0.5, 20), (0.2, 20)]),
]
IPOPT_PLAN = [
    ("worlds-corridor.yaml", 2, [(0.5, 20)]),
    ("worlds-random.yaml", 2, [(0.5, 20)]),
    ("worlds-barn.yaml", 2, [(0.5, 20)]),
]
TIMEOUT_S = 60.0  # of one run's wall time; a run past it counts as failed (timeout)


def scenario_text(config: str, guidance: str, worlds: int, cell: tuple[float, int]) -> str:
    data = compose_file(ROOT / "configs" / config).data  # its extends: merged in
    data["world"]["guidance"] = guidance
    data["grid"].update(dt_s=[cell[0]], horizon=[cell[1]], world=worlds)
    return yaml.safe_dump(data)


def one(job: tuple[str, str, int, tuple[float, int]]) -> tuple:
    config, guidance, worlds, cell = job
    rows = []
    for spec in iter_specs(parse_scenario(scenario_text(config, guidance, worlds, cell), config)):
        started = time.perf_counter()
        try:
            metrics = simulate(spec, timeout_s=TIMEOUT_S).metrics
            outcome = (bool(metrics["passed"]), str(metrics["fail_reasons"]), metrics["min_clearance_m"] < 0)
        except RunTimeout:
            outcome = (False, "timeout", False)
        rows.append((*outcome, time.perf_counter() - started))
    return job, rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", type=Path, default=ROOT / "results" / "guidance.md")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--smoke", action="store_true")
    parser.add_argument("--only", choices=("fast", "ipopt"), help="one controller's rows")
    args = parser.parse_args()
    # IPOPT's slow jobs first, so that the pool does not end on one of them
    plans = {"IPOPT (the paper's)": IPOPT_PLAN, "fast (RTI, DAQP, jit)": FAST_PLAN}
    if args.only:
        plans = {label: plan for label, plan in plans.items() if label.lower().startswith(args.only)}
    if args.smoke:
        plans = {"fast (RTI, DAQP, jit)": [("worlds-corridor.yaml:fast", 1, [(0.5, 20)])]}
    jobs = [
        (label, (config, guidance, worlds, cell))
        for label, plan in plans.items()
        for config, worlds, cells in plan
        for cell in cells
        for guidance in GUIDANCE
    ]
    load_before, started = os.getloadavg(), time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        done = dict(pool.map(one, [job for _, job in jobs]))
    elapsed = time.perf_counter() - started
    lines = [
        "# Which world.guidance (benchmarks/guidance.py)",
        "",
        f"CPU: {cpu_model()}; {args.workers} workers; load average before "
        f"{load_before[0]:.2f}, after {os.getloadavg()[0]:.2f}; {elapsed:.0f} s wall.",
        "Worlds 0.. of each config (every density of worlds-random in turn), one noise seed; "
        "`passed` as the sweeps' rule; a run still going after "
        f"{TIMEOUT_S:g} s of wall time counts as failed (timeout).",
        "",
        "| controller | config | dt, N | guidance | passed | commonest failure | collisions | median run s |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for label, job in jobs:
        rows = done[job]
        config, guidance, _, (dt, horizon) = job
        passed = sum(row[0] for row in rows)
        reasons = Counter(reason for row in rows if not row[0] for reason in row[1].split(";") if reason)
        worst = ", ".join(f"{name} {count}" for name, count in reasons.most_common(1)) or "-"
        median = sorted(row[3] for row in rows)[len(rows) // 2]
        lines.append(
            f"| {label} | {config} | {dt:g}, {horizon} | {guidance} | {passed} / {len(rows)} | {worst} | "
            f"{sum(row[2] for row in rows)} | {median:.2f} |"
        )
    args.output.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
