"""Where the controller expects each moving obstacle at every stage of its horizon
(`controller.obstacle_prediction`, docs/moving-obstacles.md).

Each step the controller observes every obstacle's centre with N(0, sigma^2) noise on x and y
(sigma = the run's localisation sigma, drawn from its own stream of the run's seed, so the
robot's noise draws are those of a run without moving obstacles). Stage k = 1..N of the OCP
keeps out of the obstacle's predicted centre at t + k dt:
- `constant_velocity`: observed centre + k dt v, v the least-squares slope of the last
  HISTORY observed centres (0 at the first step);
- `oracle`: the true centre at t + k dt (the track itself, without noise);
- `static`: the observed centre at every stage (what a controller without prediction does).
The parameters of obstacle j are (x, y, r, x_1, y_1, ..., x_N, y_N): (x, y) its centre now (the
obstacle slots of controller.max_obstacles choose by it), r its keep-out radius.
"""

from __future__ import annotations

import numpy as np

from ..scenario.spec import RunSpec
from ..scenario.tracks import positions
from .guesses import keep_outs
from .obstacle_slots import ObstacleSlots, slot_keep_outs

HISTORY = 5  # observations the velocity estimate fits: fewer is noisier, more lags a turn


def obstacle_rng(spec: RunSpec) -> np.random.Generator:
    """The run's third stream: SeedSequence(seed).spawn(3)[2] (the first two are the robot's)."""
    return np.random.default_rng(np.random.SeedSequence(spec.seed).spawn(3)[2])


def fitted_velocity(history: np.ndarray, dt: float) -> np.ndarray:
    """(M, 2) least-squares slope of (H, M, 2) centres observed dt apart (0 for H < 2)."""
    h = len(history)
    if h < 2:
        return np.zeros(history.shape[1:])
    t = (np.arange(h) - (h - 1) / 2) * dt
    return np.tensordot(t, history, axes=(0, 0)) / float(t @ t)


class ObstaclePredictor:
    """One run's predictions, one call per control step (step k: time k dt)."""

    def __init__(self, spec: RunSpec):
        self.spec, self.mode = spec, spec.controller.obstacle_prediction
        self.radii = keep_outs(spec)[:, 2]
        self.rng = obstacle_rng(spec)
        self.history: list[np.ndarray] = []
        self.step = 0

    def parameters(self, centres: np.ndarray | None = None, step: int | None = None) -> np.ndarray:
        """(M, 3 + 2N): this step's parameters of every obstacle (see the module docstring).
        centres: the true centres now as received (a ROS run); default: from the tracks. step:
        the sample this solve measured at (a delayed loop skips samples); default: the next."""
        spec, n = self.spec, self.spec.horizon
        self.step = self.step if step is None else step
        t = self.step * spec.dt_s
        self.step += 1
        true_now = positions(spec.obstacles, np.array([t]))[:, 0] if centres is None else None
        now = true_now if true_now is not None else np.asarray(centres, dtype=float)
        observed = now + self.rng.normal(0.0, 1.0, now.shape) * spec.localisation_sigma_m
        self.history = [*self.history[-(HISTORY - 1) :], observed]
        stages = np.arange(1, n + 1) * spec.dt_s
        if self.mode == "oracle":
            current, future = now, positions(spec.obstacles, t + stages)
        elif self.mode == "static":
            current, future = observed, np.repeat(observed[:, None, :], n, axis=1)
        else:
            velocity = fitted_velocity(np.array(self.history), spec.dt_s)
            current = observed
            future = observed[:, None, :] + stages[None, :, None] * velocity[:, None, :]
        return np.column_stack([current, self.radii, future.reshape(len(now), 2 * n)])


def slot_rows(rows: np.ndarray, slots: ObstacleSlots, choose_args: tuple) -> np.ndarray:
    """controller.max_obstacles with moving obstacles: the K slots chosen by the obstacles'
    centres now, each slot's full row (parked slots: PARKED_KEEP_OUT at every stage)."""
    slots.keep_outs = rows[:, :3]
    slots.choose(*choose_args)
    return slot_keep_outs(rows, slots.slots)
