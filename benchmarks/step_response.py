"""How far the MuJoCo plant departs from the kinematic model: step responses from rest.

Each case holds a (v, omega) sequence from rest (each entry for 0.5 s, the paper's dt) on the
MuJoCo plant with its default parameters, and on the exact unicycle (RK4 in 50 ms steps, within
1e-6 m of the arc). Reported: the gap in position and heading at the end, the rise times of the
forward speed and yaw rate to 63 % and 90 % of the command (first 0.5 s, sampled every 10 ms),
and the odometry drift (wheel encoders vs truth) at the end.

    python benchmarks/step_response.py [--output results/step-response.md]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from seater_bench.control.model import rk4_step
from seater_bench.scenario.schema import MujocoParams, Vehicle
from seater_bench.sim.plant import MujocoPlant

W = math.pi / 4
CASES = [
    ("low speed: (0.1 m/s, 0) for 5 s", [(0.1, 0.0)] * 10, {}),
    ("low speed arc: (0.1 m/s, 0.1 rad/s) for 5 s", [(0.1, 0.1)] * 10, {}),
    ("mid: (0.3 m/s, 0.3 rad/s) for 5 s", [(0.3, 0.3)] * 10, {}),
    ("full speed: (0.6 m/s, 0) for 5 s", [(0.6, 0.0)] * 10, {}),
    ("turn on the spot: (0, pi/4) for 5 s", [(0.0, W)] * 10, {}),
    ("limits: (0.6 m/s, pi/4) for 5 s", [(0.6, W)] * 10, {}),
    ("limits reversed every 0.5 s: +-(0.6, pi/4) for 5 s", [(0.6, W), (-0.6, -W)] * 5, {}),
    ("limits on a slippery floor (mu 0.2): (0.6, pi/4) for 5 s", [(0.6, W)] * 10, {"wheel_friction": 0.2}),
]


def rise_times(params: MujocoParams, control) -> tuple[float, float, float, float]:
    plant = MujocoPlant(params, Vehicle())
    plant.reset((0.0, 0.0, 0.0))
    samples = []
    for _ in range(50):
        plant.step(np.array(control), 0.01)
        samples.append(plant.body_velocity())
    samples, times = np.array(samples), np.arange(1, 51) * 0.01

    def first(column, fraction):
        target = control[column]
        if target == 0:
            return math.nan
        reached = samples[:, column] >= fraction * target
        return float(times[np.argmax(reached)]) if reached.any() else math.inf

    return first(0, 0.63), first(0, 0.9), first(1, 0.63), first(1, 0.9)


def case_row(name, controls, overrides) -> list[str]:
    params = MujocoParams(**overrides)
    plant = MujocoPlant(params, Vehicle())
    plant.reset((0.0, 0.0, 0.0))
    exact = np.zeros(3)
    for control in controls:
        sample = plant.step(np.array(control), 0.5)
        for _ in range(10):
            exact = rk4_step(exact, np.array(control), 0.05)
    gap = math.hypot(*(sample.true[:2] - exact[:2]))
    heading = abs(math.remainder(sample.true[2] - exact[2], 2 * math.pi))
    drift = math.hypot(*(sample.odometry[:2] - sample.true[:2]))
    v63, v90, w63, w90 = rise_times(params, controls[0])

    def ms(value):
        return "—" if math.isnan(value) else (">500" if math.isinf(value) else f"{value * 1000:.0f}")

    gaps = [f"{gap * 1000:.1f}", f"{heading * 1000:.1f}"]
    return [name, *gaps, ms(v63), ms(v90), ms(w63), ms(w90), f"{drift * 1000:.2f}"]


def table() -> str:
    header = [
        "case (from rest)",
        "position gap (mm)",
        "heading gap (mrad)",
        "v: t63 (ms)",
        "v: t90 (ms)",
        "ω: t63 (ms)",
        "ω: t90 (ms)",
        "odometry drift (mm)",
    ]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(case_row(*case)) + " |" for case in CASES]
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", type=Path, help="write the markdown table here")
    args = parser.parse_args()
    text = table()
    if args.output:
        args.output.write_text(text)
    print(text, end="")


if __name__ == "__main__":
    main()
