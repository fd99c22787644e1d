"""The paper's NMPC (eq. 4-8), transcribed as an NLP and solved with CasADi.

Single shooting: the decision vector is w = [u_0, ..., u_{N-1}] only; the predicted states are
rolled out symbolically from the measured state with the Euler model (eq. 3). Stage cost
l = ||x_k - x^r||_Q^2 + ||u_k||_R^2 summed over k = 0..N-1 (heading error wrapped), plus an
optional terminal cost on x_N. Obstacles are circular keep-outs on the predicted positions.

Two deliberate departures from a literal reading of the paper:
- the obstacle constraint is imposed on x_1..x_N, not x_0: x_0 is the measured state, a
  constant, and localisation noise could put it inside a keep-out, making every NLP infeasible;
- it is written squared, (x - x_ob)^2 + (y - y_ob)^2 - r^2 >= 0, which is equivalent for r > 0
  and, unlike sqrt(.), differentiable where the distance is zero.

Start pose, target and obstacle positions/radii are NLP parameters, so one built solver serves
every run with the same structure. Built solvers live in one per-process cache (`get_controller`).
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .scenario import Controller, RunSpec, Vehicle
from .vehicle import CONTROL_DIM, STATE_DIM, euler_step, rate_casadi, wrap_angle_casadi

# IPOPT statuses that leave a plan we apply as it is.
_ACCEPTED = {"Solve_Succeeded", "Solved_To_Acceptable_Level"}
_QUIET_IPOPT = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False}


@dataclass(frozen=True)
class Structure:
    """What fixes the shape of the NLP; one built solver per distinct Structure."""

    dt_s: float
    horizon: int
    n_obstacles: int
    controller: Controller

    @classmethod
    def of(cls, spec: RunSpec) -> Structure:
        return cls(spec.dt_s, spec.horizon, len(spec.obstacles), spec.controller)


@dataclass(frozen=True)
class Plan:
    controls: np.ndarray  # (N, 2): u_0..u_{N-1}
    cost: float  # value of the NLP objective at the returned plan
    success: bool
    status: str
    iterations: int
    solve_time_s: float  # wall clock of the solver call only


def _stage_error(state, target):
    error = state - target
    return ca.vertcat(error[0], error[1], wrap_angle_casadi(error[2]))


def _single_shooting(structure: Structure):
    """Decision vector, cost, constraints and parameter vector of the single-shooting NLP."""
    n, n_obs, cfg = structure.horizon, structure.n_obstacles, structure.controller
    U = ca.SX.sym("U", CONTROL_DIM, n)
    P = ca.SX.sym("P", 2 * STATE_DIM + 3 * n_obs)  # x0, target, (x, y, keep-out radius) per obstacle
    x0, target = P[0:3], P[3:6]
    obstacles = ca.reshape(P[6:], 3, n_obs)
    Q, R = ca.diag(ca.DM(cfg.Q)), ca.diag(ca.DM(cfg.R))

    state, cost, constraints = x0, 0, []
    for k in range(n):
        error = _stage_error(state, target)
        cost += ca.mtimes([error.T, Q, error]) + ca.mtimes([U[:, k].T, R, U[:, k]])
        state = euler_step(state, U[:, k], structure.dt_s, rate=rate_casadi)
        for j in range(n_obs):
            ox, oy, radius = obstacles[0, j], obstacles[1, j], obstacles[2, j]
            constraints.append((state[0] - ox) ** 2 + (state[1] - oy) ** 2 - radius**2)
    if cfg.terminal_Q is not None:
        error = _stage_error(state, target)
        cost += ca.mtimes([error.T, ca.diag(ca.DM(cfg.terminal_Q)), error])
    return ca.reshape(U, -1, 1), cost, ca.vertcat(*constraints), P


class NMPCController:
    """A built NLP solver for one Structure; `solve` answers one OCP."""

    def __init__(self, structure: Structure):
        self.structure = structure
        started = time.perf_counter()
        w, cost, g, p = _single_shooting(structure)
        options = {**_QUIET_IPOPT, **{f"ipopt.{k}": v for k, v in structure.controller.solver_options}}
        self._solver = ca.nlpsol("nmpc", "ipopt", {"x": w, "f": cost, "g": g, "p": p}, options)
        self._n_constraints = g.shape[0]
        self.build_time_s = time.perf_counter() - started

    def solve(
        self,
        measured: np.ndarray,
        target: np.ndarray,
        obstacles: np.ndarray,
        vehicle: Vehicle,
        initial_guess: np.ndarray | None,
    ) -> Plan:
        """Solve the OCP from `measured`; obstacles is (n, 3): x, y, keep-out radius."""
        n = self.structure.horizon
        lower = np.tile([vehicle.v_min_mps, -vehicle.omega_max_radps], n)
        upper = np.tile([vehicle.v_max_mps, vehicle.omega_max_radps], n)
        guess = np.zeros(2 * n) if initial_guess is None else np.asarray(initial_guess).reshape(-1)
        params = np.concatenate([measured, target, np.asarray(obstacles, float).reshape(-1)])
        started = time.perf_counter()
        solution = self._solver(
            x0=guess, p=params, lbx=lower, ubx=upper, lbg=0.0, ubg=np.inf if self._n_constraints else 0.0
        )
        elapsed = time.perf_counter() - started
        stats = self._solver.stats()
        status = stats["return_status"]
        controls = np.asarray(solution["x"]).reshape(n, CONTROL_DIM)
        cost = float(solution["f"])
        return Plan(controls, cost, status in _ACCEPTED, status, int(stats.get("iter_count", -1)), elapsed)


# The solver cache. Per thread, not only per process: a CasADi solver object must not be called
# from two threads at once, and thread-based executors (a Dask worker's threads) would do that.
_LOCAL = threading.local()


def get_controller(structure: Structure) -> tuple[NMPCController, bool]:
    """The solver cache: build once per Structure (per thread), reuse for every later run.

    Returns the controller and whether this call built it (so its build time is charged once)."""
    cache = _LOCAL.__dict__.setdefault("controllers", {})
    built_now = structure not in cache
    if built_now:
        cache[structure] = NMPCController(structure)
    return cache[structure], built_now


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


def shifted(controls: np.ndarray) -> np.ndarray:
    """The previous plan moved one step forward, its last control repeated (warm start, fallback)."""
    return np.vstack([controls[1:], controls[-1:]])
