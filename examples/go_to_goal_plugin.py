"""A controller plugin for seater-bench, as a user's package would ship it (docs/extending.md).

A proportional go-to-goal law behind the one controller contract (seater_bench/control/interface.py):
Factory(options) builds the controller once; start(spec) gives each run its state;
compute(observation, state) returns a Decision, timed by `timed`; `replayable = True` lets the loop
time its slowest steps again, as it does the NMPC's. seater_bench.testing.ControllerContract
checks it (tests/test_controller_contract.py). Use it from a scenario as

    controller:
      kind: plugin
      params: {factory: "go_to_goal_plugin:Factory", options: {gain: 0.8}}

with this folder on PYTHONPATH, or register `Factory` under the entry-point group
`seater_bench.controllers` in your package's pyproject.toml and write `factory: <its name>`.
"""

from __future__ import annotations

import math

import numpy as np

from seater_bench.control.interface import Decision, Observation, timed

__version__ = "1.0"  # hashed into the run id when no installed distribution owns this module


class GoToGoal:
    """Steer towards the target's position, then turn to its heading."""

    replayable = True  # compute() keeps no state, so a step computed again is the same step

    def __init__(self, gain: float):
        self.gain = gain

    def start(self, spec) -> None:
        return None  # no state between steps

    def compute(self, observation: Observation, state: None) -> Decision:
        return timed(self._law, observation, state)

    def _law(self, obs: Observation, state: None):
        dx, dy = obs.target[0] - obs.measured[0], obs.target[1] - obs.measured[1]
        distance = math.hypot(dx, dy)
        # Close to the goal the bearing is noise: aim for the target heading instead.
        bearing = math.atan2(dy, dx) if distance > 0.02 else obs.target[2]
        error = math.remainder(bearing - obs.measured[2], math.tau)
        vehicle = obs.vehicle
        v = np.clip(self.gain * distance * math.cos(error), vehicle.v_min_mps, vehicle.v_max_mps)
        omega = np.clip(2 * self.gain * error, -vehicle.omega_max_radps, vehicle.omega_max_radps)
        return np.array([v, omega]), None, None, distance  # command, state, plan, cost


def Factory(options) -> GoToGoal:  # noqa: N802 - the name a scenario writes
    gain = float(options.get("gain", 0.8))
    if not gain > 0:
        raise ValueError(f"gain must be > 0, got {gain}")
    return GoToGoal(gain)
