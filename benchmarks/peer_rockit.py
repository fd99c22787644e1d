"""The same OCP written in rockit (rockit-meco, FATROP's front end), the second peer of `make bench`.

rockit's discrete-time stage: the pose with the Euler update of eq. (3) (`set_next`), the controls
piecewise constant, multiple shooting on N intervals, solved by FATROP (CasADi's fatrop plugin,
which rockit feeds the stage-wise structure) to convergence at every step. Cost and constraints
are ours: sum over k = 0..N-1 of ||x_k - x^r||_Q^2 (heading error wrapped) + ||u_k||_R^2, no
terminal cost, the same input bounds, the squared keep-outs on x_1..x_N. The measured pose is a
parameter; each solve is warm-started from the previous solution (rockit's own initial guess
update), as a closed loop would.
"""

from __future__ import annotations

import time
import warnings

import numpy as np
from peer_dompc import import_failure

from seater_bench.control.protocol import Plan, StepProblem


def available() -> str | None:
    return import_failure("rockit", "rockit-meco")


def version() -> str:
    from importlib.metadata import version as package_version

    return package_version("rockit-meco")


class RockitController:
    """A rockit OCP for one spec (target and obstacles fixed, the measured pose a parameter).

    It keeps its own warm start (the previous solution), so it cannot be re-solved from a past
    step's: replayable = False, as the do-mpc peer."""

    replayable = False

    def __init__(self, spec, solver: str = "fatrop"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            import casadi as ca
            from rockit import MultipleShooting, Ocp
        started = time.perf_counter()
        cfg, vehicle, dt, n = spec.controller, spec.vehicle, spec.dt_s, spec.horizon
        ocp = Ocp(T=n * dt)
        pose = ocp.state(3)
        u = ocp.control(2)
        ocp.set_next(pose, pose + dt * ca.vertcat(u[0] * ca.cos(pose[2]), u[0] * ca.sin(pose[2]), u[1]))
        measured = ocp.parameter(3)
        ocp.subject_to(ocp.at_t0(pose) == measured)
        target = np.asarray(spec.target, float)
        error = ca.vertcat(
            pose[0] - target[0],
            pose[1] - target[1],
            ca.atan2(ca.sin(pose[2] - target[2]), ca.cos(pose[2] - target[2])),
        )
        Q, R = ca.diag(ca.DM(cfg.Q)), ca.diag(ca.DM(cfg.R))
        stage = ca.mtimes([error.T, Q, error]) + ca.mtimes([u.T, R, u])
        ocp.add_objective(ocp.sum(stage))  # k = 0..N-1 (include_last=False)
        ocp.subject_to(vehicle.v_min_mps <= (u[0] <= vehicle.v_max_mps))
        ocp.subject_to(-vehicle.omega_max_radps <= (u[1] <= vehicle.omega_max_radps))
        for obstacle, radius in zip(spec.obstacles, spec.keep_out_radii_m):
            keep_out = (pose[0] - obstacle.x) ** 2 + (pose[1] - obstacle.y) ** 2 - radius**2
            ocp.subject_to(keep_out >= 0, include_first=False)
        ocp.method(MultipleShooting(N=n))
        if solver == "fatrop":
            options = {"expand": True, "structure_detection": "auto", "fatrop.print_level": -1}
            options["print_time"] = False
        else:
            options = {"expand": True, "ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False}
        ocp.solver(solver, options)
        ocp.set_value(measured, np.asarray(spec.start, float))
        ocp.transcribe()  # rockit would do it in the first solve: charged to the build instead
        self._ocp, self._pose, self._u, self._measured = ocp, pose, u, measured
        self.horizon = n
        self.solver = solver
        self.build_time_s = time.perf_counter() - started
        self._first = True

    def solve(self, problem: StepProblem) -> Plan:
        """One solve from the measured state, warm-started from its own previous solution."""
        measured = problem.measured
        ocp = self._ocp
        ocp.set_value(self._measured, np.asarray(measured, float))
        if self._first:
            ocp.set_initial(self._pose, np.asarray(measured, float))
        cpu_started, started = time.thread_time_ns(), time.perf_counter()
        try:
            solution = ocp.solve()
            success, status = True, "Solve_Succeeded"
        except RuntimeError as exc:  # rockit raises when the solver reports failure
            solution, success, status = ocp.non_converged_solution, False, str(exc).splitlines()[-1][:80]
        elapsed = time.perf_counter() - started
        cpu = (time.thread_time_ns() - cpu_started) * 1e-9
        _, controls = solution.sample(self._u, grid="control")
        controls = np.asarray(controls, float).reshape(-1, 2)[: self.horizon]
        # Warm start of the next solve: this solution (rockit does not shift it).
        ocp.set_initial(self._pose, solution.sample(self._pose, grid="control")[1].T)
        ocp.set_initial(self._u, controls.T)
        self._first = False
        stats = solution.stats
        iterations = int(stats.get("iter_count", stats.get("iterations", {}).get("iter", -1)) or -1)
        cost = float(solution.value(ocp.objective))
        return Plan(controls, cost, success, status, iterations, elapsed, cpu_time_s=cpu)
