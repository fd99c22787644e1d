"""The plant step with every actuator effect on against today's kinematic plant (docs/actuator.md).

Target: at most 5 us per step over the bare plant. Prints the CPU model and the load; a
measurement, not a timed test:

    .venv/bin/python benchmarks/actuator_step.py [--steps 20000]
"""

from __future__ import annotations

import argparse
import os
import time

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


def per_step_s(plant, steps: int, dt: float = 0.1, repeats: int = 5) -> float:
    """The least over `repeats` of the mean time of one step (a new command each step)."""
    commands = np.random.default_rng(0).uniform(-0.5, 0.5, (steps, 2))
    best = float("inf")
    for _ in range(repeats):
        plant.reset((0.0, 0.0, 0.0))
        started = time.perf_counter()
        for command in commands:
            plant.step(command, dt)
        best = min(best, (time.perf_counter() - started) / steps)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    steps = parser.parse_args().steps
    load = os.getloadavg()
    bare = per_step_s(KinematicPlant(), steps)
    actuated = per_step_s(ActuatedPlant(KinematicPlant(), EVERY_EFFECT, np.random.default_rng(0)), steps)
    print(f"CPU: {cpu_model()}; {os.cpu_count()} cores; load {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    print(
        f"kinematic plant: {bare * 1e6:.2f} us/step; with every actuator effect: {actuated * 1e6:.2f} us/step"
    )
    print(f"overhead: {(actuated - bare) * 1e6:.2f} us/step (target <= 5)")


if __name__ == "__main__":
    main()
