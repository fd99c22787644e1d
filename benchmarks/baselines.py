"""`make bench`'s baseline rows: MPPI (1000 samples x 20 steps), DWA (20 x 20 velocity samples)
and regulated pure pursuit on a bench cell, and what the plugin path adds per step.

Each baseline answers the same replayed measured states (a closed loop of its own on the cell
first, then one unmeasured and at least `rounds` measured replays of its states, each through
a fresh run of the controller, and more until 0.3 s were measured); the row is the
median per-step thread CPU and wall time the controller reports (its own work, docs/timing.md).
The plugin overhead: the time of the closed loop's call (sim.steering.Steering.solve) minus the
controller's own, for pure pursuit built in and the same class loaded as `module:Factory`.
The section ends with the baselines' four targets side by side (quiet machine), with the CPU model
and the load average at the start and the end.

    python benchmarks/baselines.py [--rounds 3]     # prints the Markdown section
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from seater_bench import load_scenario, run_spec  # noqa: E402
from seater_bench.control.kinds import controller_for  # noqa: E402
from seater_bench.runs.machine import cpu_model  # noqa: E402
from seater_bench.scenario.schema import Controller  # noqa: E402
from seater_bench.sim.closed_loop import simulate  # noqa: E402
from seater_bench.sim.steering import Steering  # noqa: E402

BASELINES = {
    "MPPI 1000 x 20": {"kind": "mppi", "params": {"samples": 1000, "horizon_steps": 20}},
    "DWA 20 x 20": {"kind": "dwa", "params": {"v_samples": 20, "omega_samples": 20}},
    "pure pursuit": {"kind": "pure_pursuit"},
    "pure pursuit (plugin)": {
        "kind": "plugin",
        "params": {"factory": "seater_bench.control.baselines.pure_pursuit:pure_pursuit_factory"},
    },
}


def cell(dt: float = 0.1, horizon: int = 20, obstacles: bool = True):
    scenario = load_scenario(ROOT / "configs" / "obstacles.yaml")
    if not obstacles:
        scenario = scenario.model_copy(update={"obstacles": []})
    return run_spec(scenario, dt, horizon, 0, 0)


def with_kind(spec, fields: dict):
    return spec.model_copy(update={"controller": Controller.model_validate(fields)})


def replay(
    spec, states: np.ndarray, rounds: int, min_seconds: float = 0.3
) -> tuple[list[float], list[float], list[float]]:
    """Per-step (CPU, wall, loop-call wall) of fresh runs over the same states: `rounds` of
    them, and more until `min_seconds` were measured, after one unmeasured run. A cheap
    controller's round lasts about a millisecond, so one burst of another program's work
    doubled a 1-round row; the medians over a few hundred rounds do not move."""
    cpu, wall, call = [], [], []
    done, measured_s = -1, 0.0
    while done < rounds or measured_s < min_seconds:
        steering = Steering(spec, controller_for(spec)[0])  # a fresh run of the controller
        for measured in states:
            started = time.perf_counter()
            plan, _ = steering.solve(measured)
            if done >= 0:
                call.append(time.perf_counter() - started)
                measured_s += call[-1]
                cpu.append(plan.cpu_time_s)
                wall.append(plan.solve_time_s)
        done += 1
    return cpu, wall, call


# The baselines' targets: (row, microseconds per step, what is measured).
TARGETS = (
    ("MPPI 1000 x 20", 1000.0, "CPU median per step"),
    ("DWA 20 x 20", 500.0, "CPU median per step"),
    ("pure pursuit", 20.0, "CPU median per step"),
)
PLUGIN_TARGET_US = 5.0


def _load() -> str:
    return f"{os.getloadavg()[0]:.2f}"


def baselines_section(rounds: int = 3, dt: float = 0.1, horizon: int = 20) -> list[str]:
    base, load_start = cell(dt, horizon), _load()
    lines = [
        f"## Baselines (dt {dt} s, N {horizon}, the paper's three obstacles)",
        "",
        "Median per step over the replayed states of each baseline's own closed loop "
        f"(at least {rounds} rounds and 0.3 s, after one unmeasured round); CPU: {cpu_model()}, "
        f"{os.cpu_count()} cores; load average at the start `{load_start}`. "
        "Loop overhead: the closed loop's call minus the controller's own wall time.",
        "",
        "| controller | steps | CPU median (µs) | wall median (µs) | loop overhead median (µs) |",
        "|---|---|---|---|---|",
    ]
    overhead, cpu_median = {}, {}
    for name, fields in BASELINES.items():
        spec = with_kind(base, fields)
        states = simulate(spec).trajectory.measured_states[:-1]
        cpu, wall, call = replay(spec, states, rounds)
        overhead[name] = statistics.median(c - w for c, w in zip(call, wall))
        cpu_median[name] = statistics.median(cpu)
        lines.append(
            f"| {name} | {len(states)} | {1e6 * cpu_median[name]:.1f} | "
            f"{1e6 * statistics.median(wall):.1f} | {1e6 * overhead[name]:.2f} |"
        )
    extra = overhead["pure pursuit (plugin)"] - overhead["pure pursuit"]
    lines += [
        "",
        f"The plugin path adds {1e6 * extra:+.2f} µs per step over the built-in pure pursuit.",
        "",
        "The baselines' targets (for a quiet machine; judge this run by its load):",
        "",
        "| target | limit (µs) | measured (µs) | met |",
        "|---|---|---|---|",
    ]
    measured = [(f"{name}: {what}", limit, 1e6 * cpu_median[name]) for name, limit, what in TARGETS]
    measured.append(("plugin path over the built-in: loop overhead", PLUGIN_TARGET_US, 1e6 * extra))
    lines += [
        f"| {what} | {limit:g} | {value:.1f} | {'yes' if value <= limit else 'no'} |"
        for what, limit, value in measured
    ]
    lines += ["", f"Load average at the end: `{_load()}` (start `{load_start}`).", ""]
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    print("\n".join(baselines_section(parser.parse_args().rounds)))


if __name__ == "__main__":
    main()
