"""The kinematic bicycle (docs/vehicles.md): the steering rule that turns a (v, omega) command
into a steering angle, the model's rate for the OCP, and the per-run adapter that lets an NMPC
whose controls are (v, delta) answer the closed loop in (v, omega) like every other controller.

The plant (sim/plant.py) and the adapter apply the same `steer` rule, so the steering angle the
OCP starts from (its parameter delta_{-1}) is the plant's own, step for step.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from ..scenario.schema import Vehicle
from .protocol import OCPSolver, Plan, StepProblem

# Below this speed [m/s] a command's omega says nothing about the steering: it is held.
STANDSTILL_MPS = 1e-6


@dataclass(frozen=True)
class BicycleGeometry:
    """What the OCP's shape and dynamics need of a bicycle (part of the solver's Structure)."""

    wheelbase_m: float
    max_steering_rad: float
    max_steering_rate_radps: float

    @classmethod
    def of(cls, vehicle: Vehicle) -> BicycleGeometry | None:
        if not vehicle.is_bicycle:
            return None
        return cls(vehicle.wheelbase_m, vehicle.max_steering_rad, vehicle.max_steering_rate_radps)


def implied_steering(v: float, omega: float, wheelbase_m: float, held: float) -> float:
    """delta with v tan(delta) / L = omega; `held` when the vehicle stands (omega is then moot)."""
    if abs(v) < STANDSTILL_MPS:
        return held
    return math.atan(omega * wheelbase_m / v)


def steer(previous: float, command: np.ndarray, dt: float, vehicle: Vehicle) -> float:
    """The steering angle the plant holds over the next dt: the command's implied angle, clamped
    to the lock and moved from `previous` by at most max_steering_rate * dt."""
    wanted = implied_steering(float(command[0]), float(command[1]), vehicle.wheelbase_m, previous)
    lock = vehicle.max_steering_rad
    wanted = min(max(wanted, -lock), lock)
    step = vehicle.max_steering_rate_radps * dt
    return min(max(wanted, previous - step), previous + step)


def yaw_rate(v: float | np.ndarray, delta: float | np.ndarray, wheelbase_m: float) -> float | np.ndarray:
    """theta' = v tan(delta) / L."""
    return v * np.tan(delta) / wheelbase_m


def rate_casadi_bicycle(wheelbase_m: float) -> Callable:
    """[x', y', theta'] = [v cos(theta), v sin(theta), v tan(delta) / L], control (v, delta)."""

    def rate(state: ca.SX, control: ca.SX) -> ca.SX:
        theta, v, delta = state[2], control[0], control[1]
        return ca.vertcat(v * ca.cos(theta), v * ca.sin(theta), v * ca.tan(delta) / wheelbase_m)

    return rate


def to_steering(controls: np.ndarray, wheelbase_m: float, held: float) -> np.ndarray:
    """(N, 2) (v, omega) -> (v, delta); stages at standstill keep the stage before's angle."""
    out = np.array(controls, dtype=float).reshape(-1, 2)
    for k in range(len(out)):
        held = implied_steering(out[k, 0], out[k, 1], wheelbase_m, held)
        out[k, 1] = held
    return out


def to_yaw_rate(controls: np.ndarray, wheelbase_m: float) -> np.ndarray:
    """(N, 2) (v, delta) -> (v, omega)."""
    out = np.array(controls, dtype=float)
    out[:, 1] = yaw_rate(out[:, 0], out[:, 1], wheelbase_m)
    return out


class BicycleRun:
    """One run's NMPC on a bicycle: the cached solver (controls (v, delta), shared, stateless)
    behind the closed loop's (v, omega) interface, with the run's steering angle as its state.

    The OCP's last parameter is delta_{-1}, the plant's steering angle; solve() passes it after the
    obstacles' parameters (the solvers flatten `obstacles` into p[6:]). The loop reports each
    command it sends (`commanded`) and the adapter steers with it as the plant does."""

    def __init__(self, inner: OCPSolver, vehicle: Vehicle, dt_s: float):
        self.inner, self.vehicle, self.dt_s = inner, vehicle, dt_s
        self.delta = 0.0  # the plant starts with its wheels straight
        self.build_time_s = inner.build_time_s
        self.replayable = getattr(inner, "replayable", True)

    def solve(self, problem: StepProblem) -> Plan:
        wheelbase, guess = problem.vehicle.wheelbase_m, problem.initial_guess
        steering_guess = None if guess is None else to_steering(guess, wheelbase, self.delta)
        params = np.append(np.asarray(problem.obstacles, float).reshape(-1), self.delta)
        plan = self.inner.solve(replace(problem, obstacles=params, initial_guess=steering_guess))
        return replace(plan, controls=to_yaw_rate(plan.controls, wheelbase))

    def commanded(self, command: np.ndarray) -> None:
        self.delta = steer(self.delta, command, self.dt_s, self.vehicle)
