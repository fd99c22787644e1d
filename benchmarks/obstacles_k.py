"""The fast controller in many-obstacle worlds with `controller.max_obstacles: K`.

1. Solve time: the compiled RTI (configs/obstacles.yaml:fast's controller, dt 0.5, N 20) with
   K = 8 in a field of ~200 random discs, against the paper's three-obstacle cell of
   configs/obstacles.yaml:fast, in alternating rounds so that both see the same machine load;
   the median per-step CPU solve time of each and their ratio (target <= 2x). Also the
   per-step wall time of the compiled loop, which includes choosing the K (not timed as solve).
2. Choosing K: K in {4, 8, 16} (and every obstacle) on cluttered 6 x 4 m fields (WORLDS seeded
   fields of 40 discs, one noise seed each), at (dt 0.5, N 20) and (dt 0.2, N 25): pass rate,
   collisions and the median solve time.

Writes markdown (default results/obstacles-k.md) with the CPU model and the load before and
after. Timings are comparable only within one run of this script.
`--smoke`: one round and two worlds (its numbers mean nothing).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from seater_bench import load_scenario, run_spec  # noqa: E402
from seater_bench.control.factory import get_controller  # noqa: E402
from seater_bench.control.ocp import Structure  # noqa: E402
from seater_bench.runs.machine import cpu_model  # noqa: E402
from seater_bench.scenario.schema import Obstacle  # noqa: E402
from seater_bench.scenario.spec import RunSpec  # noqa: E402
from seater_bench.sim.closed_loop import simulate  # noqa: E402

FAST = f"{ROOT}/configs/obstacles.yaml:fast"
SEEDS = 5


def with_controller(spec: RunSpec, **fields: object) -> RunSpec:
    return spec.model_copy(update={"controller": spec.controller.model_copy(update=fields)})


def random_discs(
    seed: int, count: int, low: tuple[float, float], high: tuple[float, float], keep_clear: list
) -> tuple[Obstacle, ...]:
    """`count` draws of 0.2 m discs, those within 0.6 m of a point of keep_clear dropped."""
    rng = np.random.default_rng(seed)
    centres = rng.uniform(low, high, (count, 2))
    clear = [c for c in centres if all(np.hypot(c[0] - x, c[1] - y) > 0.6 for x, y in keep_clear)]
    return tuple(Obstacle(x=float(x), y=float(y), diameter_m=0.2) for x, y in clear)


def run(spec: RunSpec) -> dict:
    """One closed loop: its metrics, per-step CPU solve times and (compiled loop) step times."""
    result = simulate(spec)
    controller, _ = get_controller(Structure.of(spec))
    timing = getattr(controller, "last_run_timing", {})
    return {
        "metrics": result.metrics,
        "cpu": np.asarray(result.trajectory.cpu_solve_times, dtype=float),
        "step": np.asarray(timing.get("step_times", []), dtype=float),
    }


def solve_time_ratio(rounds: int) -> list[str]:
    scenario = load_scenario(FAST)
    cell = [run_spec(scenario, 0.5, 20, 0, seed) for seed in range(SEEDS)]
    target = cell[0].target
    # ~200 discs in a 20 x 10 m field around the straight line (0, 0) -> (8, 0).
    discs = random_discs(209, 230, (-6.0, -5.0), (14.0, 5.0), [(0.0, 0.0), target[:2]])
    world = [
        with_controller(spec.model_copy(update={"obstacles": discs}), max_obstacles=8)
        for spec in (s.model_copy(update={"target": (8.0, 0.0, 0.0)}) for s in cell)
    ]
    samples: dict[str, dict[str, list]] = {name: {"cpu": [], "step": []} for name in ("cell", "world")}
    for _ in range(rounds):  # alternating, so both see the same load
        for name, specs in (("cell", cell), ("world", world)):
            for spec in specs:
                measured = run(spec)
                samples[name]["cpu"].append(measured["cpu"])
                samples[name]["step"].append(measured["step"])
    median = {name: float(np.median(np.concatenate(s["cpu"]))) for name, s in samples.items()}
    step = {name: float(np.median(np.concatenate(s["step"]))) for name, s in samples.items()}
    steps = {name: sum(len(a) for a in s["cpu"]) for name, s in samples.items()}
    return [
        "## K = 8 among ~200 discs against the paper's three-obstacle cell",
        "",
        f"Compiled RTI, dt 0.5 s, N 20; {SEEDS} seeds x {rounds} alternating rounds each. World: "
        f"{len(discs)} discs of 0.2 m in a 20 x 10 m field, target (8, 0); cell: "
        "configs/obstacles.yaml:fast (3 discs, target (1.5, 0)).",
        "",
        "| | solved steps | median CPU solve (us) | median wall step incl. choosing K (us) |",
        "|---|---|---|---|",
        *(
            f"| {label} | {steps[name]} | {median[name] * 1e6:.1f} | {step[name] * 1e6:.1f} |"
            for name, label in (("cell", "3-obstacle cell (K unset)"), ("world", "200-disc world, K = 8"))
        ),
        "",
        f"**Median solve time ratio (world K = 8 / cell): {median['world'] / median['cell']:.2f}x** "
        "(target <= 2x).",
        "",
    ]


def choose_k(worlds: int) -> list[str]:
    base = run_spec(load_scenario(FAST), 0.5, 20, 0, 0)
    target = (5.0, 0.0, 0.0)
    fields = [
        random_discs(1000 + w, 40, (0.0, -2.0), (6.0, 2.0), [(0.0, 0.0), target[:2]]) for w in range(worlds)
    ]
    lines = [
        "## K for a cluttered field",
        "",
        f"{worlds} fields of up to 40 discs of 0.2 m in 6 x 4 m (fewer after clearing 0.6 m round start "
        "and goal), start (0, 0), target (5, 0), one noise seed each; the compiled RTI.",
        "",
        "| dt, N | K | passed | reached | runs with a collision | median CPU solve (us) | p95 (us) |",
        "|---|---|---|---|---|---|---|",
    ]
    for dt, n in ((0.5, 20), (0.2, 25)):
        for k in (4, 8, 16, None):
            runs = []
            for w, discs in enumerate(fields):
                spec = base.model_copy(
                    update={"dt_s": dt, "horizon": n, "obstacles": discs, "target": target}
                )
                spec = spec.model_copy(
                    update={"seed": w, "stop": spec.stop.model_copy(update={"max_time_s": 30.0})}
                )
                runs.append(run(with_controller(spec, max_obstacles=k)))
            cpu = np.concatenate([r["cpu"] for r in runs])
            passed = sum(bool(r["metrics"]["passed"]) for r in runs)
            reached = sum(bool(r["metrics"]["reached"]) for r in runs)
            collided = sum(r["metrics"]["collision_count"] > 0 for r in runs)
            label = "every" if k is None else str(k)
            median_us, p95_us = np.median(cpu) * 1e6, np.percentile(cpu, 95) * 1e6
            lines.append(
                f"| {dt}, {n} | {label} | {passed}/{len(runs)} | {reached}/{len(runs)} "
                f"| {collided}/{len(runs)} | {median_us:.1f} | {p95_us:.1f} |"
            )
    return [*lines, ""]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", type=Path, default=ROOT / "results" / "obstacles-k.md")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--worlds", type=int, default=20)
    parser.add_argument("--smoke", action="store_true")
    args = parser.parse_args()
    rounds, worlds = (1, 2) if args.smoke else (args.rounds, args.worlds)
    write_page(args.output, "controller.max_obstacles", lambda: solve_time_ratio(rounds) + choose_k(worlds))


def write_page(output: Path, title: str, measure: Callable[[], list[str]]) -> None:
    """A measured page: `# <title>: measured`, the script, CPU and the load before and after
    `measure` (its markdown lines), then those lines."""
    load_before = os.getloadavg()
    body = measure()
    load_after = os.getloadavg()
    header = [
        f"# {title}: measured",
        "",
        f"`benchmarks/{Path(sys.argv[0]).name}`; CPU: {cpu_model()}, {os.cpu_count()} cores; "
        f"load average (1, 5, 15 min) before {tuple(round(v, 2) for v in load_before)}, "
        f"after {tuple(round(v, 2) for v in load_after)} (a shared machine: compare within this page).",
        "",
    ]
    output.write_text("\n".join(header + body))
    print(f"wrote {output}")


if __name__ == "__main__":
    main()
