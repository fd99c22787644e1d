"""Solve time of the compiled RTI with moving obstacles against static ones (the target:
the median solve with 3 moving obstacles within 1.3x of the static 3-obstacle cell).

The cell: configs/obstacles.yaml:fast at (dt 0.5, N 20), 5 seeds. Its moving twin: the same
three discs, each going 0.1 m sideways and back at 0.1 m/s (a path that bounces), so the scene
stays the cell's while every stage has its own keep-out centre (the default constant_velocity
prediction). Three
controllers, in alternating rounds so that all see the same machine load:
- the compiled RTI on the static cell (the whole loop in C);
- the compiled RTI on the moving cell (per-stage centres in rti_driver.c, the loop in C);
- the moving cell on the path it fell back to before rti_driver.c took per-stage centres: the
  same Gauss-Newton SQP with jit QP data and CasADi's daqp plugin, in the Python loop.
The median per-step thread-CPU solve time of each and the ratios to the static cell. The
scenes differ (the moving discs let some runs through, in fewer steps), so a second table solves
the same states twice: each step of the static cell's runs through the static build and through
the moving build with every stage's centre at the disc's (the same QP, checked to give the same
plan), alternating step by step: what taking per-stage centres costs the solver itself.

Writes markdown (default results/moving-bench.md) with the CPU model and the load before and
after. Timings are comparable only within one run of this script. `--smoke`: one round.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from seater_bench import load_scenario, run_spec  # noqa: E402
from seater_bench.control.factory import get_controller  # noqa: E402
from seater_bench.control.guesses import keep_outs, shifted  # noqa: E402
from seater_bench.control.nmpc_policy import NMPC  # noqa: E402
from seater_bench.control.ocp import Structure  # noqa: E402
from seater_bench.control.sqp import GaussNewtonSQP  # noqa: E402
from seater_bench.scenario.spec import RunSpec  # noqa: E402
from seater_bench.sim.closed_loop import simulate  # noqa: E402
from seater_bench.sim.steering import best_plan  # noqa: E402

sys.path.insert(0, str(ROOT / "benchmarks"))
from obstacles_k import write_page  # noqa: E402

FAST = f"{ROOT}/configs/obstacles.yaml:fast"
SEEDS = 5
# Per disc of the cell (0.8, 0.3), (0.8, -0.3), (1.0, 0.0): where it is 1 s on, then back (bounce).
SIDEWAYS_M = (0.1, -0.1, 0.1)
ROWS = (
    ("static", "compiled RTI, 3 static obstacles (the cell)"),
    ("moving", "compiled RTI, 3 moving obstacles"),
    ("fallback", "3 moving obstacles, the former fallback (daqp plugin, Python loop)"),
)


def moving_twin(spec: RunSpec) -> RunSpec:
    obstacles = tuple(
        o.model_copy(update={"path": ((1.0, o.x, o.y + dy),), "at_end": "bounce"})
        for o, dy in zip(spec.obstacles, SIDEWAYS_M)
    )
    return spec.model_copy(update={"obstacles": obstacles})


def measure(rounds: int) -> list[str]:
    cell = [run_spec(load_scenario(FAST), 0.5, 20, 0, seed) for seed in range(SEEDS)]
    specs = {"static": cell, "moving": [moving_twin(s) for s in cell]}
    specs["fallback"] = specs["moving"]
    fallbacks = {"fallback": NMPC(GaussNewtonSQP(Structure.of(specs["fallback"][0])))}  # built once
    samples: dict[str, list[np.ndarray]] = {name: [] for name, _ in ROWS}
    passed: dict[str, int] = dict.fromkeys(samples, 0)
    for _ in range(rounds):  # alternating, so all see the same load
        for name, _label in ROWS:
            for spec in specs[name]:
                result = simulate(spec, controller=fallbacks.get(name))
                samples[name].append(np.asarray(result.trajectory.cpu_solve_times, dtype=float))
                passed[name] += bool(result.metrics["passed"])
    median = {name: float(np.median(np.concatenate(s))) for name, s in samples.items()}
    p95 = {name: float(np.percentile(np.concatenate(s), 95)) for name, s in samples.items()}
    steps = {name: sum(len(a) for a in s) for name, s in samples.items()}
    runs = SEEDS * rounds
    return [
        "## 3 moving obstacles against the static 3-obstacle cell",
        "",
        f"dt 0.5 s, N 20; {SEEDS} seeds x {rounds} alternating rounds each. Cell: "
        "configs/obstacles.yaml:fast (3 discs, target (1.5, 0)); moving: the same discs, each "
        f"going {SIDEWAYS_M} m sideways and back at 0.1 m/s, constant_velocity prediction.",
        "",
        "| | solved steps | runs passed | median CPU solve (us) | p95 (us) | median / static cell |",
        "|---|---|---|---|---|---|",
        *(
            f"| {label} | {steps[name]} | {passed[name]}/{runs} | {median[name] * 1e6:.1f} "
            f"| {p95[name] * 1e6:.1f} | {median[name] / median['static']:.2f}x |"
            for name, label in ROWS
        ),
        "",
        f"**Median solve time ratio (compiled moving / compiled static): "
        f"{median['moving'] / median['static']:.2f}x** (target <= 1.3x).",
        "",
    ]


def same_states(rounds: int) -> list[str]:
    cell = [run_spec(load_scenario(FAST), 0.5, 20, 0, seed) for seed in range(SEEDS)]
    static, _ = get_controller(Structure.of(cell[0]))
    moving, _ = get_controller(Structure.of(moving_twin(cell[0])))
    rows = keep_outs(cell[0])
    held = np.column_stack([rows, np.tile(rows[:, :2], cell[0].horizon)])  # every stage: the centre now
    cpu: dict[str, list[float]] = {"static": [], "moving": []}
    for round_ in range(rounds):
        for spec in cell:
            states = simulate(spec).trajectory.measured_states[:-1]
            plan, duals = None, None
            for k, measured in enumerate(states):
                solved = {}
                for name in ("static", "moving") if (k + round_) % 2 == 0 else ("moving", "static"):
                    controller, obstacles = (static, rows) if name == "static" else (moving, held)
                    solved[name] = best_plan(
                        controller, measured, np.array(spec.target), obstacles, spec, plan, duals
                    )
                    cpu[name].append(solved[name].cpu_time_s)
                assert np.array_equal(solved["static"].controls, solved["moving"].controls)
                plan = solved["static"].controls if solved["static"].success else shifted(plan)
                duals = solved["static"].duals if solved["static"].success else duals
    median = {name: float(np.median(values)) for name, values in cpu.items()}
    return [
        "## The same states through both builds",
        "",
        f"Every step of the static cell's runs ({SEEDS} seeds x {rounds} rounds) solved by the static build "
        "(x, y, r per disc) and by the moving build (3 + 2N per disc, every stage at the disc), from "
        "the same warm start, in alternating order; both give the same plan at every step. "
        "Through CompiledRTI.solve (ctypes), so a few microseconds above the C loop's times.",
        "",
        "| build | solves | median CPU solve (us) | p95 (us) | median / static |",
        "|---|---|---|---|---|",
        *(
            f"| {name} | {len(values)} | {median[name] * 1e6:.1f} | {np.percentile(values, 95) * 1e6:.1f} "
            f"| {median[name] / median['static']:.2f}x |"
            for name, values in cpu.items()
        ),
        "",
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", type=Path, default=ROOT / "results" / "moving-bench.md")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--smoke", action="store_true")
    args = parser.parse_args()
    rounds = 1 if args.smoke else args.rounds
    write_page(
        args.output, "Moving obstacles on the compiled RTI", lambda: measure(rounds) + same_states(rounds)
    )


if __name__ == "__main__":
    main()
