"""DWA: the dynamic window approach.

Fox, Burgard and Thrun, "The dynamic window approach to collision avoidance", IEEE Robotics &
Automation Magazine 4(1), 1997. Each step the search space is the dynamic window: the velocities
(v, omega) the acceleration limits reach within one control period from the last command,
intersected with the vehicle's limits. A grid of v_samples x omega_samples in it is followed
at constant velocity for sim_time_s, on the exact circular arcs of the paper (evaluated at
sim_steps points, in closed form); rollouts that enter a keep-out circle are not admissible.
The others are scored, each term normalised over the window as in the paper,
    G(v, omega) = a * heading + b * clearance + c * velocity + d * goal,
with heading = 1 - |angle from the rollout end's heading to the target| / pi (near the target:
to the target's heading), clearance = the smallest distance to a keep-out edge (capped),
velocity = forward speed, and goal = minus the end's distance to the target (Nav2 DWB's
GoalDist critic; the paper scores progress by heading alone, which stalls short of a 5 cm
tolerance). The best sample is the command and the next step's window centre.

A car-like vehicle (vehicle.model: bicycle) turns no tighter than its minimum radius: for each
sampled v the omega range is the window's, clipped to |omega| <= |v| tan(max_steering) /
wheelbase (where the window lies wholly outside it, at the nearest feasible omega).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import cast

import numpy as np

from ...scenario.controller_kinds import DwaParams
from ...scenario.spec import RunSpec
from ..interface import Decision, Observation, timed
from .common import curvature_limit, wrap

# Within this distance of the target, heading scores the target's heading, not its bearing.
_NEAR_TARGET_M = 0.1


@dataclass(frozen=True)
class DwaState:
    velocity: np.ndarray  # (2,) the last command: the window's centre


def dynamic_window(
    velocity: np.ndarray, dt: float, params: DwaParams, lower: np.ndarray, upper: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The window's (low, high) corners: velocity +- accel * dt within [lower, upper]."""
    reach = np.array([params.v_accel_mps2, params.omega_accel_radps2]) * dt
    low = np.clip(velocity - reach, lower, upper)
    high = np.clip(velocity + reach, lower, upper)
    return low, high


def _normalised(values: np.ndarray) -> np.ndarray:
    span = values.max() - values.min() if len(values) else 0.0
    return (values - values.min()) / span if span > 0 else np.zeros_like(values)


def arcs(
    pose: np.ndarray, v: np.ndarray, omega: np.ndarray, step: float, steps: int
) -> tuple[np.ndarray, np.ndarray]:
    """Positions x, y (steps, *shape) on the exact arcs of constant (v, omega), broadcast to one
    shape, from pose at times j * step, j = 1..steps: the chord v t sinc(omega t / 2) at the
    mid-heading theta + omega t / 2. The angles j * a (a = omega step / 2) come from powers of
    e^(ia), one complex multiply per step (float64 sin and cos of every point cost far more),
    over omega's own shape: a unicycle's grid has one omega per row, not per sample."""
    a = 0.5 * omega * step
    rotation = np.exp(1j * a)
    powers = np.empty((steps, *np.shape(a)), complex)
    powers[0] = rotation
    for j in range(1, steps):
        np.multiply(powers[j - 1], rotation, out=powers[j])
    straight = np.abs(a) < 1e-12
    counts = np.arange(1, steps + 1).reshape(-1, *([1] * np.ndim(a)))
    # sin(j a) / a -> j as a -> 0 (a straight line)
    ratio = np.where(straight, counts, powers.imag / np.where(straight, 1.0, a)) * step
    mid = powers * complex(math.cos(pose[2]), math.sin(pose[2]))
    return pose[0] + v * (ratio * mid.real), pose[1] + v * (ratio * mid.imag)


def nearest_clearance(
    x: np.ndarray, y: np.ndarray, obstacles: np.ndarray, origin: np.ndarray, skip_beyond: float
) -> np.ndarray:
    """Each rollout's smallest distance to a keep-out edge (M,), inf without obstacles. A circle
    whose edge is more than skip_beyond from `origin` cannot change the score (the caller passes
    the rollouts' reach from there plus the clearance cap) and is skipped."""
    nearest = np.full(x.shape[1], np.inf)
    for ox, oy, radius in obstacles.tolist():
        if math.hypot(ox - origin[0], oy - origin[1]) - radius > skip_beyond:
            continue
        d2 = (x - ox) ** 2 + (y - oy) ** 2
        np.minimum(nearest, np.sqrt(d2.min(axis=0)) - radius, out=nearest)
    return nearest


class DWA:
    """The DWA baseline; one instance serves many runs (the run's state is DwaState)."""

    replayable = True  # compute() builds a new state and leaves the one it is given

    def __init__(self, params: DwaParams):
        self.params = params

    def start(self, spec: RunSpec) -> DwaState:
        return DwaState(np.zeros(2))

    def compute(self, observation: Observation, state: object) -> Decision:
        return timed(self._step, observation, cast(DwaState, state))

    def samples(self, obs: Observation, state: DwaState) -> np.ndarray:
        """The (v, omega) grid of the dynamic window, (v_samples * omega_samples, 2); for a
        bicycle, each v's omega range clipped to the turning radius."""
        v, omega = self.grid(obs, state)
        v, omega = np.broadcast_arrays(v, omega)
        return np.column_stack([v.ravel(), omega.ravel()])

    def grid(self, obs: Observation, state: DwaState) -> tuple[np.ndarray, np.ndarray]:
        """The window's v (1, v_samples) and omega (omega_samples, 1), or for a bicycle omega
        (omega_samples, v_samples): row i, column j is sample i * v_samples + j."""
        p, vehicle = self.params, obs.vehicle
        lower = np.array([vehicle.v_min_mps, -vehicle.omega_max_radps])
        upper = np.array([vehicle.v_max_mps, vehicle.omega_max_radps])
        low, high = dynamic_window(state.velocity, obs.dt_s, p, lower, upper)
        v_line = np.linspace(low[0], high[0], p.v_samples)
        kappa = curvature_limit(vehicle)
        if kappa is None:
            return v_line[None, :], np.linspace(low[1], high[1], p.omega_samples)[:, None]
        bound = kappa * np.abs(v_line)
        lo, hi = np.clip(low[1], -bound, bound), np.clip(high[1], -bound, bound)
        return v_line[None, :], lo + (hi - lo) * np.linspace(0.0, 1.0, p.omega_samples)[:, None]

    def _step(self, obs: Observation, state: DwaState) -> tuple[np.ndarray, DwaState, np.ndarray, float]:
        p, target, pose = self.params, obs.target, obs.measured
        v, omega = self.grid(obs, state)
        x, y = (
            xy.reshape(p.sim_steps, -1)
            for xy in arcs(pose, v, omega, p.sim_time_s / p.sim_steps, p.sim_steps)
        )
        v, omega = np.broadcast_arrays(v, omega)
        velocities = np.column_stack([v.ravel(), omega.ravel()])
        reach = float(np.abs(v).max()) * p.sim_time_s + p.clearance_cap_m
        nearest = nearest_clearance(x, y, obs.obstacles, pose, reach)
        admissible = nearest >= 0
        end_x, end_y, end_theta = x[-1], y[-1], pose[2] + velocities[:, 1] * p.sim_time_s
        distance = np.hypot(target[0] - end_x, target[1] - end_y)
        if math.hypot(target[0] - pose[0], target[1] - pose[1]) < _NEAR_TARGET_M:
            aim = np.full(len(end_x), target[2])
        else:
            aim = np.arctan2(target[1] - end_y, target[0] - end_x)
        heading = 1.0 - np.abs(wrap(aim - end_theta)) / np.pi
        clearance = np.minimum(nearest, p.clearance_cap_m)
        score = (
            p.heading_weight * _normalised(heading)
            + p.clearance_weight * _normalised(clearance)
            + p.velocity_weight * _normalised(velocities[:, 0])
            + p.goal_weight * _normalised(-distance)
        )
        score = np.where(admissible, score, -np.inf)
        best = int(np.argmax(score)) if admissible.any() else int(np.argmax(nearest))
        command = velocities[best].copy()
        plan = np.repeat(command[None, :], p.sim_steps, axis=0)
        return command, DwaState(command), plan, float(-score[best])


def dwa_factory(options: Mapping[str, object]) -> DWA:
    return DWA(DwaParams.model_validate(dict(options)))
