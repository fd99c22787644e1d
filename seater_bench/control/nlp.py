"""IPOPT (the paper's solver) or FATROP on the NLP of either transcription."""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from .codegen import compiled_nlp
from .controller import NMPCController
from .interrupts import interrupts, raise_if_interrupted
from .protocol import Plan, StepProblem
from .solver_options import QUIET_FATROP, QUIET_IPOPT

# IPOPT statuses that leave a plan we apply as it is.
_ACCEPTED = {"Solve_Succeeded", "Solved_To_Acceptable_Level"}


class NLPController(NMPCController):
    """IPOPT or FATROP on the NLP of either transcription.

    `solver` is the CasADi nlpsol function that solve() calls and times. It is public so that a
    caller may wrap it (any callable with its keyword arguments and a `stats()` method), e.g. to
    inject a delay or a slower solve inside the timed region, as the timing tests do.
    """

    solver: ca.Function

    def _setup(self) -> None:
        ocp, cfg = self.ocp, self.structure.controller
        nlp = {"x": ocp.w, "f": ocp.cost, "g": ocp.g, "p": ocp.p}
        own = {f"{cfg.solver}.{k}": v for k, v in cfg.solver_options}
        if cfg.solver == "fatrop":
            options: dict[str, object] = {
                **QUIET_FATROP,
                "structure_detection": "auto",
                "equality": ocp.equality,
                "expand": True,
                **own,
            }
        else:
            options = {**QUIET_IPOPT, **own}
            if cfg.warm_start_duals:
                options.setdefault("ipopt.warm_start_init_point", "yes")
        if cfg.jit:
            plain = ca.nlpsol("nmpc", cfg.solver, nlp, options)
            library, self.compiled_now = compiled_nlp(plain, f"nmpc_{self._code_name()}")
            self.solver = ca.nlpsol("nmpc", cfg.solver, library, options)
        else:
            self.solver = ca.nlpsol("nmpc", cfg.solver, nlp, options)
        self._n_constraints = ocp.g.shape[0]
        self._single = cfg.transcription == "single_shooting"

    def _code_name(self) -> str:
        s = self.structure
        moving = "_moving" if s.moving else ""
        return f"{s.controller.transcription}_{s.controller.solver}_N{s.horizon}_obs{s.n_obstacles}{moving}"

    def solve(self, problem: StepProblem) -> Plan:
        lower, upper = self.bounds(problem.vehicle)
        guess = self._primal_guess(problem.measured, problem.initial_guess)
        obstacles = np.asarray(problem.obstacles, float).reshape(-1)
        params = np.concatenate([problem.measured, problem.target, obstacles])
        if self._single:  # exactly the arguments of the paper's setup (kept bit-identical)
            lbg: float | np.ndarray
            ubg: float | np.ndarray
            lbg, ubg = 0.0, np.inf if self._n_constraints else 0.0
        else:
            lbg, ubg = self.ocp.lbg, self.ocp.ubg
        extra = {}
        dual_guess = self._dual_guess(problem.duals)
        if dual_guess is not None:
            extra = {"lam_x0": dual_guess[0], "lam_g0": dual_guess[1]}
        interrupted = interrupts()
        cpu_started, started = time.thread_time_ns(), time.perf_counter()
        solution = self.solver(x0=guess, p=params, lbx=lower, ubx=upper, lbg=lbg, ubg=ubg, **extra)
        elapsed = time.perf_counter() - started
        cpu = (time.thread_time_ns() - cpu_started) * 1e-9
        raise_if_interrupted(interrupted)  # a Ctrl-C the solver caught (interrupts.py)
        stats = self.solver.stats()
        status = str(stats["return_status"])
        success = (
            status in _ACCEPTED if self.structure.controller.solver == "ipopt" else bool(stats["success"])
        )
        w = np.asarray(solution["x"]).reshape(-1)
        controls = w[self.ocp.control_index]
        duals_out = (np.asarray(solution["lam_x"]).reshape(-1), np.asarray(solution["lam_g"]).reshape(-1))
        iterations = int(stats.get("iter_count", -1))
        return Plan(controls, float(solution["f"]), success, status, iterations, elapsed, duals_out, cpu)
