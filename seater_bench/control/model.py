"""Unicycle kinematics of the SEATER differential-drive vehicle (paper eq. 1-3).

The same model exists twice: as numpy (the simulated plant) and as CasADi expressions
(the controller's prediction model). Both are written from `_rate` so they cannot drift apart.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Union, overload

import casadi as ca
import numpy as np

STATE_DIM = 3  # x [m], y [m], theta [rad]
CONTROL_DIM = 2  # v [m/s], omega [rad/s]

# A state or control: a numpy vector (the plant) or a CasADi column (the controller's model).
Vector = Union[np.ndarray, "ca.SX", "ca.MX"]
Rate = Callable[[Vector, Vector], Vector]


@overload
def wrap_angle(angle: float) -> float: ...
@overload
def wrap_angle(angle: np.ndarray) -> np.ndarray: ...
def wrap_angle(angle: float | np.ndarray) -> float | np.ndarray:
    """Wrap an angle (float or numpy array) to (-pi, pi]."""
    wrapped = np.mod(np.asarray(angle, dtype=float) + math.pi, 2.0 * math.pi) - math.pi
    # np.mod maps +pi to -pi; the convention here is (-pi, pi].
    wrapped = np.where(wrapped <= -math.pi, wrapped + 2.0 * math.pi, wrapped)
    return float(wrapped) if np.ndim(wrapped) == 0 else wrapped


def wrap_angle_casadi(angle: ca.SX | ca.MX) -> ca.SX | ca.MX:
    """Wrapped angle as a CasADi expression, atan2(sin a, cos a): smooth except at +-pi."""
    return ca.atan2(ca.sin(angle), ca.cos(angle))


def _rate(state: Vector, control: Vector, cos: Callable, sin: Callable, stack: Callable) -> Vector:
    """Eq. (1): [x', y', theta'] = [v cos(theta), v sin(theta), omega]."""
    theta, v, omega = state[2], control[0], control[1]
    return stack(v * cos(theta), v * sin(theta), omega)


def rate_numpy(state: np.ndarray, control: np.ndarray) -> np.ndarray:
    return _rate(state, control, np.cos, np.sin, lambda *c: np.array(c, dtype=float))


def rate_casadi(state: ca.SX | ca.MX, control: ca.SX | ca.MX) -> ca.SX | ca.MX:
    return _rate(state, control, ca.cos, ca.sin, ca.vertcat)


def euler_step(state: Vector, control: Vector, dt: float, rate: Rate = rate_numpy) -> Vector:
    """Eq. (3): x(k+1) = x(k) + dt * f(x(k), u(k))."""
    return state + dt * rate(state, control)


def rk4_step(state: Vector, control: Vector, dt: float, rate: Rate = rate_numpy) -> Vector:
    """Classic fourth-order Runge-Kutta step with the control held constant over dt."""
    k1 = rate(state, control)
    k2 = rate(state + 0.5 * dt * k1, control)
    k3 = rate(state + 0.5 * dt * k2, control)
    k4 = rate(state + dt * k3, control)
    return state + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)


INTEGRATORS = {"euler": euler_step, "rk4": rk4_step}
