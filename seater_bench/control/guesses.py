"""Initial guesses of the controls, the shifted warm start and the obstacle parameters of a run."""

from __future__ import annotations

import numpy as np

from ..scenario.spec import RunSpec
from .model import CONTROL_DIM


def initial_guess(name: str, previous: np.ndarray | None, spec: RunSpec) -> np.ndarray:
    """The (N, 2) initial guess called `name` (see Controller.initial_guesses)."""
    n, dt, vehicle = spec.horizon, spec.dt_s, spec.vehicle
    if name == "shifted" and previous is not None and spec.controller.warm_start:
        return shifted(previous)
    if name in ("shifted", "zero"):
        return np.zeros((n, CONTROL_DIM))
    # Back up 1 s, turn 45 degrees at full rate, then drive at full speed: of the detours tried in
    # benchmarks/table2_local_minimum.py, the one that found a way round from every pose tried.
    turn = 1.0 if name == "reverse_left" else -1.0
    t = np.arange(n) * dt
    turn_time = (np.pi / 4) / vehicle.omega_max_radps
    guess = np.zeros((n, CONTROL_DIM))
    guess[t < 1.0, 0] = vehicle.v_min_mps
    turning = (t >= 1.0) & (t < 1.0 + turn_time)
    guess[turning, 1] = turn * vehicle.omega_max_radps
    guess[t >= 1.0 + turn_time, 0] = vehicle.v_max_mps
    return guess


def keep_outs(spec: RunSpec) -> np.ndarray:
    """The (n, 3) obstacle parameters every solve takes: centre x, y and keep-out radius."""
    return np.array(
        [(o.x, o.y, r) for o, r in zip(spec.obstacles, spec.keep_out_radii_m)], dtype=float
    ).reshape(-1, 3)


def shifted(controls: np.ndarray) -> np.ndarray:
    """The previous plan moved one step forward, its last control repeated (warm start, fallback)."""
    return np.vstack([controls[1:], controls[-1:]])
