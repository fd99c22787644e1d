"""The plant step with every actuator effect on against today's kinematic plant (docs/actuator.md).

Target: at most 5 us per step over the bare plant. Prints the CPU model and the load; a
measurement, not a timed test:

    .venv/bin/python benchmarks/actuator_step.py [--steps 20000] [--against REV]

--against REV also times sim/actuator.py as it was at git revision REV, interleaved with today's
(each repeat times the bare plant, REV's and today's in turn, so load hits them alike).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import time
import types
from pathlib import Path

import numpy as np

from seater_bench.runs.machine import cpu_model
from seater_bench.scenario.actuator_schema import Actuator
from seater_bench.sim.actuator import ActuatedPlant
from seater_bench.sim.plant import KinematicPlant

EVERY_EFFECT = Actuator(
    deadband=0.01,
    gain=0.9,
    delay_s=0.25,
    tau_s=0.3,
    accel_max_per_s2=1.0,
    decel_max_per_s2=2.0,
    noise_sigma=0.02,
)


def one_pass(plant, commands: np.ndarray, dt: float) -> float:
    """The mean time of one step over the commands (a new command each step)."""
    plant.reset((0.0, 0.0, 0.0))
    started = time.perf_counter()
    for command in commands:
        plant.step(command, dt)
    return (time.perf_counter() - started) / len(commands)


def per_step_s(plants: dict, steps: int, dt: float = 0.1, repeats: int = 5) -> dict[str, float]:
    """The least over `repeats` of each plant's mean step time, the plants timed in turn."""
    commands = np.random.default_rng(0).uniform(-0.5, 0.5, (steps, 2))
    best = {name: float("inf") for name in plants}
    for _ in range(repeats):
        for name, plant in plants.items():
            best[name] = min(best[name], one_pass(plant, commands, dt))
    return best


def actuator_at(revision: str) -> types.ModuleType:
    """seater_bench/sim/actuator.py as it was at a git revision, as a module of its own."""
    root = Path(__file__).resolve().parent.parent
    source = subprocess.run(
        ["git", "show", f"{revision}:seater_bench/sim/actuator.py"],
        cwd=root, check=True, capture_output=True, text=True,
    ).stdout  # fmt: skip
    source = source.replace("from ..", "from seater_bench.").replace("from .", "from seater_bench.sim.")
    module = types.ModuleType(f"actuator_at_{revision}")
    exec(compile(source, f"{revision}:seater_bench/sim/actuator.py", "exec"), module.__dict__)
    return module


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--against", help="also time sim/actuator.py at this git revision")
    args = parser.parse_args()
    load = os.getloadavg()
    plants = {
        "kinematic plant": KinematicPlant(),
        "with every actuator effect": ActuatedPlant(KinematicPlant(), EVERY_EFFECT, np.random.default_rng(0)),
    }
    if args.against:
        then = actuator_at(args.against)
        old = then.ActuatedPlant(KinematicPlant(), EVERY_EFFECT, np.random.default_rng(0))
        plants[f"with every actuator effect at {args.against}"] = old
    best = per_step_s(plants, args.steps)
    end = os.getloadavg()
    print(f"CPU: {cpu_model()}; {os.cpu_count()} cores; load {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    print(f"load at the end: {end[0]:.2f} {end[1]:.2f} {end[2]:.2f}")
    bare = best.pop("kinematic plant")
    print(f"kinematic plant: {bare * 1e6:.2f} us/step")
    for name, seconds in best.items():
        overhead = (seconds - bare) * 1e6
        print(f"{name}: {seconds * 1e6:.2f} us/step, overhead {overhead:.2f} us/step (target <= 5)")


if __name__ == "__main__":
    main()
