"""The same OCP written in do-mpc (the peer of `make bench`), behind the controllers' interface.

do-mpc's discrete-time model is the Euler step of eq. (3); its MPC transcribes it with the states
as decision variables (multiple shooting) and solves it with IPOPT, warm-started by do-mpc itself
from its previous solution. Cost and constraints are ours: lterm = ||x - x^r||_Q^2 (heading error
wrapped) + ||u||_R^2 over k = 0..N-1, no terminal cost, no rterm, the same input bounds, and the
squared keep-outs as hard nonlinear constraints. do-mpc imposes a nonlinear constraint at the
stages k = 0..N-1 on (x_k, u_k); written on the Euler successor x_k + dt f(x_k, u_k) it constrains
x_1..x_N, as ours does (the measured x_0 is a constant and may sit inside a keep-out).
"""

from __future__ import annotations

import importlib
import time
import warnings

import numpy as np

from seater_bench.control.protocol import Plan, StepProblem


def import_failure(module: str, package: str) -> str | None:
    """None if `module` imports, else why not (the bench prints it and skips that peer)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            importlib.import_module(module)
    except Exception as exc:  # noqa: BLE001 - any import failure means: skip the peer
        return f"{package} is not installed ({type(exc).__name__}: {exc}); install the [peers] extra"
    return None


def available() -> str | None:
    return import_failure("do_mpc", "do-mpc")


def version() -> str:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import do_mpc
    return do_mpc.__version__


class DoMPCController:
    """A do-mpc MPC for one spec (target and obstacles are fixed numbers in its model).

    Behind the controllers' interface, so closed_loop.simulate drives it like any other.
    It keeps its own warm start between make_step calls, so it cannot be re-solved from a past
    step's warm start: replayable = False (the replay rule then uses its wall times as they are)."""

    replayable = False

    def __init__(self, spec):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            import casadi as ca
            import do_mpc
        started = time.perf_counter()
        cfg, vehicle, dt = spec.controller, spec.vehicle, spec.dt_s
        model = do_mpc.model.Model("discrete")
        x = model.set_variable("_x", "pose", (3, 1))
        u = model.set_variable("_u", "u", (2, 1))
        model.set_rhs("pose", x + dt * ca.vertcat(u[0] * ca.cos(x[2]), u[0] * ca.sin(x[2]), u[1]))
        target = np.asarray(spec.target, float)
        error = ca.vertcat(
            x[0] - target[0], x[1] - target[1], ca.atan2(ca.sin(x[2] - target[2]), ca.cos(x[2] - target[2]))
        )
        successor = x + dt * ca.vertcat(u[0] * ca.cos(x[2]), u[0] * ca.sin(x[2]), u[1])
        for j, (obstacle, radius) in enumerate(zip(spec.obstacles, spec.keep_out_radii_m)):
            model.set_expression(
                f"keep_out_{j}",
                radius**2 - (successor[0] - obstacle.x) ** 2 - (successor[1] - obstacle.y) ** 2,
            )
        model.set_expression(
            "lterm",
            ca.mtimes([error.T, ca.diag(ca.DM(cfg.Q)), error]) + ca.mtimes([u.T, ca.diag(ca.DM(cfg.R)), u]),
        )
        model.setup()

        mpc = do_mpc.controller.MPC(model)
        mpc.settings.n_horizon = spec.horizon
        mpc.settings.t_step = dt
        mpc.settings.store_full_solution = False
        mpc.settings.nlpsol_opts = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False}
        mpc.set_objective(lterm=model.aux["lterm"], mterm=ca.DM(0))
        mpc.set_rterm(u=np.zeros(2))
        mpc.bounds["lower", "_u", "u"] = np.array([vehicle.v_min_mps, -vehicle.omega_max_radps])
        mpc.bounds["upper", "_u", "u"] = np.array([vehicle.v_max_mps, vehicle.omega_max_radps])
        for j in range(len(spec.obstacles)):
            mpc.set_nl_cons(f"keep_out_{j}", model.aux[f"keep_out_{j}"], ub=0.0)
        mpc.setup()
        self._mpc = mpc
        self.horizon = spec.horizon
        self.build_time_s = time.perf_counter() - started
        self._started = False

    def solve(self, problem: StepProblem) -> Plan:
        """One make_step from the measured state (do-mpc warm-starts from its own previous
        solution; the problem's guess and duals are ours, not its)."""
        x0 = np.asarray(problem.measured, float).reshape(3, 1)
        if not self._started:
            self._mpc.x0 = x0
            self._mpc.set_initial_guess()
            self._started = True
        cpu_started, started = time.thread_time_ns(), time.perf_counter()
        u0 = self._mpc.make_step(x0)
        elapsed = time.perf_counter() - started
        cpu = (time.thread_time_ns() - cpu_started) * 1e-9
        stats = self._mpc.solver_stats
        status = str(stats["return_status"])
        success = status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
        controls = np.tile(np.asarray(u0, float).reshape(1, 2), (self.horizon, 1))
        iterations = int(stats.get("iter_count", -1))
        return Plan(controls, float("nan"), success, status, iterations, elapsed, cpu_time_s=cpu)
