"""The paper's NMPC (eq. 4-8), transcribed as an NLP and solved with CasADi.

Single shooting (the paper): the decision vector is w = [u_0, ..., u_{N-1}] only; the predicted
states are rolled out symbolically from the measured state with the Euler model (eq. 3). Stage
cost l = ||x_k - x^r||_Q^2 + ||u_k||_R^2 summed over k = 0..N-1 (heading error wrapped), plus an
optional terminal cost on x_N. Obstacles are circular keep-outs on the predicted positions.

Multiple shooting: w = [x_0, u_0, x_1, u_1, ..., x_N] in stage-wise order, with the dynamics
x_{k+1} - f(x_k, u_k) = 0 and x_0 - x_measured = 0 as equality constraints, ordered stage by stage
(dynamics of stage k, then the path constraints of stage k: x_0 = measured at k = 0, the keep-outs
of x_k at k >= 1, the keep-outs of x_N last) - the layout FATROP's and HPIPM's structure detection
expects. The same cost and keep-outs as single shooting, so both give the same optimum.

Solvers: IPOPT (the paper's), FATROP (multiple shooting only), and a Gauss-Newton SQP whose QPs
go to a CasADi conic plugin; with one iteration per control step it is the real-time iteration
(RTI). The Gauss-Newton Hessian 2 J_r' J_r of the least-squares cost ||r(w)||^2 is positive
semi-definite by construction, so every QP is convex (the exact Hessian of the Lagrangian is not:
a full-Newton SQP diverges on the obstacle case).

Two deliberate departures from a literal reading of the paper:
- the obstacle constraint is imposed on x_1..x_N, not x_0: x_0 is the measured state, a
  constant, and localisation noise could put it inside a keep-out, making every NLP infeasible;
- it is written squared, (x - x_ob)^2 + (y - y_ob)^2 - r^2 >= 0, which is equivalent for r > 0
  and, unlike sqrt(.), differentiable where the distance is zero.

Start pose, target and obstacle positions/radii are NLP parameters, so one built solver serves
every run with the same structure. Built solvers live in one per-thread cache
(`controllers.get_controller`);
they keep no state between solves: the warm start (primal guess and duals) is passed in and
returned with each `Plan`, so a run's result never depends on what the cache solved before.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from .codegen import compiled_function, compiled_nlp
from .schema import Controller, Vehicle
from .spec import RunSpec
from .vehicle import CONTROL_DIM, STATE_DIM, euler_step, rate_casadi, wrap_angle_casadi

# IPOPT statuses that leave a plan we apply as it is.
_ACCEPTED = {"Solve_Succeeded", "Solved_To_Acceptable_Level"}
_QUIET_IPOPT: dict[str, object] = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False}
_QUIET_FATROP: dict[str, object] = {"fatrop.print_level": -1, "print_time": False}
# Quiet, non-raising options per QP plugin (merged under the scenario's solver_options).
_QP_DEFAULTS: dict[str, dict[str, object]] = {
    "qpoases": {"printLevel": "none"},
    "qrqp": {"print_iter": False, "print_header": False, "print_info": False},
    "osqp": {"osqp": {"verbose": False, "eps_abs": 1e-6, "eps_rel": 1e-6}},
    "hpipm": {},
    "daqp": {},
    "piqp": {},
    # proxqp's default eps_abs (1e-3) stops short of the feasibility we accept below.
    "proxqp": {"proxqp": {"eps_abs": 1e-9}},
}
# A QP solution is accepted when it is finite and violates its linearised constraints by no more
# than this (the constraints are squared distances in m^2, the dynamics in m and rad).
_QP_FEASIBILITY_TOL = 1e-6
# Added to the Gauss-Newton Hessian's diagonal: states without a cost (x_N in multiple shooting
# with no terminal cost) would otherwise make it singular, which some QP solvers reject.
_GN_REGULARISATION = 1e-8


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
    cost: float  # value of the NLP objective at the returned plan (sqp_gn: its Gauss-Newton model)
    success: bool
    status: str
    iterations: int
    solve_time_s: float  # wall clock of the solver call only
    # Multipliers (of the bounds on w, of the constraints g) of this solution, in the NLP's own
    # layout: what the next step's dual warm start starts from. None if the solver gives none.
    duals: tuple[np.ndarray, np.ndarray] | None = None
    # This thread's CPU time over the same solver call (time.thread_time_ns): what preemption by
    # other programs does not inflate. NaN from a controller that does not measure it.
    cpu_time_s: float = math.nan
    # sqp_gn only: wall seconds in linearisation (QP data), in the QP solves, and in Python
    # around them within solve() (guess, copies, convergence tests). None for other solvers.
    phases: tuple[float, float, float] | None = None


def _stage_error(state: ca.SX, target: ca.SX) -> ca.SX:
    error = state - target
    return ca.vertcat(error[0], error[1], wrap_angle_casadi(error[2]))


@dataclass
class OCP:
    """One transcription: symbols and expressions, and the index maps the solvers need."""

    w: ca.SX  # decision vector
    p: ca.SX  # parameters: x0, target, (x, y, keep-out radius) per obstacle
    cost: ca.SX
    residual: ca.SX  # cost == ||residual||^2 (the Gauss-Newton form)
    g: ca.SX  # constraints, lbg <= g <= ubg
    lbg: np.ndarray
    ubg: np.ndarray
    equality: list[bool]  # per constraint: an equality (FATROP's structure detection needs it)
    control_index: np.ndarray  # (N, 2) positions of u_k in w
    shift_w: np.ndarray  # w-index of the same quantity one stage later (itself at the last stage)
    shift_g: np.ndarray  # same for the constraints
    guess: ca.Function  # (controls (2N), x_measured) -> w: states rolled out from the controls
    hpipm_structure: dict | None  # N, nx, nu, ng for HPIPM (multiple shooting only)


def _labels_to_shift(labels: list[tuple]) -> np.ndarray:
    """Index of (kind, stage + 1, i) for each (kind, stage, i); itself when there is none."""
    where = {label: index for index, label in enumerate(labels)}
    return np.array(
        [where.get((kind, stage + 1, i), index) for index, (kind, stage, i) in enumerate(labels)], dtype=int
    )


def _weights(cfg: Controller) -> tuple[ca.DM, ca.DM]:
    return ca.DM(np.sqrt(cfg.Q)), ca.DM(np.sqrt(cfg.R))


def _keep_outs(state: ca.SX, obstacles: ca.SX, n_obs: int) -> list[ca.SX]:
    return [
        (state[0] - obstacles[0, j]) ** 2 + (state[1] - obstacles[1, j]) ** 2 - obstacles[2, j] ** 2
        for j in range(n_obs)
    ]


def single_shooting_layout(n: int, n_obs: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """control_index, shift_w and shift_g of single shooting (no symbols needed)."""
    w_labels = [("u", k, i) for k in range(n) for i in range(CONTROL_DIM)]
    g_labels = [("obs", k, j) for k in range(1, n + 1) for j in range(n_obs)]
    control_index = np.arange(CONTROL_DIM * n).reshape(n, CONTROL_DIM)
    return control_index, _labels_to_shift(w_labels), _labels_to_shift(g_labels)


def single_shooting_ocp(structure: Structure) -> OCP:
    """The paper's NLP: controls are the decision vector; the states are rolled out once from the
    measured state (eq. 3), giving the cost (eq. 5), its least-squares residual and the keep-outs."""
    n, n_obs, cfg = structure.horizon, structure.n_obstacles, structure.controller
    U = ca.SX.sym("U", CONTROL_DIM, n)
    P = ca.SX.sym("P", 2 * STATE_DIM + 3 * n_obs)  # x0, target, (x, y, keep-out radius) per obstacle
    x0, target = P[0:3], P[3:6]
    obstacles = ca.reshape(P[6:], 3, n_obs)
    Q, R = ca.diag(ca.DM(cfg.Q)), ca.diag(ca.DM(cfg.R))
    sqrt_q, sqrt_r = _weights(cfg)

    state, cost, constraints, residual = x0, 0, [], []
    for k in range(n):
        error = _stage_error(state, target)
        cost += ca.mtimes([error.T, Q, error]) + ca.mtimes([U[:, k].T, R, U[:, k]])
        residual += [sqrt_q * error, sqrt_r * U[:, k]]
        state = euler_step(state, U[:, k], structure.dt_s, rate=rate_casadi)
        constraints += _keep_outs(state, obstacles, n_obs)
    if cfg.terminal_Q is not None:
        error = _stage_error(state, target)
        cost += ca.mtimes([error.T, ca.diag(ca.DM(cfg.terminal_Q)), error])
        residual.append(ca.DM(np.sqrt(cfg.terminal_Q)) * error)
    w, g = ca.reshape(U, -1, 1), ca.vertcat(*constraints)
    control_index, shift_w, shift_g = single_shooting_layout(n, n_obs)
    controls, measured = ca.SX.sym("u", CONTROL_DIM * n), ca.SX.sym("x0", STATE_DIM)
    return OCP(
        w=w,
        p=P,
        cost=cost,
        residual=ca.vertcat(*residual),
        g=g,
        lbg=np.zeros(g.shape[0]),
        ubg=np.full(g.shape[0], np.inf),
        equality=[False] * g.shape[0],
        control_index=control_index,
        shift_w=shift_w,
        shift_g=shift_g,
        guess=ca.Function("guess", [controls, measured], [controls]),
        hpipm_structure=None,
    )


def multiple_shooting_ocp(structure: Structure) -> OCP:
    n, n_obs, cfg, dt = structure.horizon, structure.n_obstacles, structure.controller, structure.dt_s
    P = ca.SX.sym("P", 2 * STATE_DIM + 3 * n_obs)
    x0, target = P[0:3], P[3:6]
    obstacles = ca.reshape(P[6:], 3, n_obs)
    Q, R = ca.diag(ca.DM(cfg.Q)), ca.diag(ca.DM(cfg.R))
    sqrt_q, sqrt_r = _weights(cfg)
    X = [ca.SX.sym(f"x{k}", STATE_DIM) for k in range(n + 1)]
    U = [ca.SX.sym(f"u{k}", CONTROL_DIM) for k in range(n)]

    w, w_labels, g, g_labels, equality, ng = [], [], [], [], [], []
    cost, residual = 0, []
    for k in range(n):
        w += [X[k], U[k]]
        w_labels += [("x", k, i) for i in range(STATE_DIM)] + [("u", k, i) for i in range(CONTROL_DIM)]
        error = _stage_error(X[k], target)
        cost += ca.mtimes([error.T, Q, error]) + ca.mtimes([U[k].T, R, U[k]])
        residual += [sqrt_q * error, sqrt_r * U[k]]
        g.append(X[k + 1] - euler_step(X[k], U[k], dt, rate=rate_casadi))
        g_labels += [("dyn", k, i) for i in range(STATE_DIM)]
        equality += [True] * STATE_DIM
        path = [X[0] - x0] if k == 0 else _keep_outs(X[k], obstacles, n_obs)
        kind = "x0" if k == 0 else "obs"
        size = STATE_DIM if k == 0 else n_obs
        g += path
        g_labels += [(kind, k, i) for i in range(size)]
        equality += [k == 0] * size
        ng.append(size)
    w.append(X[n])
    w_labels += [("x", n, i) for i in range(STATE_DIM)]
    g += _keep_outs(X[n], obstacles, n_obs)
    g_labels += [("obs", n, j) for j in range(n_obs)]
    equality += [False] * n_obs
    ng.append(n_obs)
    if cfg.terminal_Q is not None:
        error = _stage_error(X[n], target)
        cost += ca.mtimes([error.T, ca.diag(ca.DM(cfg.terminal_Q)), error])
        residual.append(ca.DM(np.sqrt(cfg.terminal_Q)) * error)
    g = ca.vertcat(*g)
    lbg = np.zeros(g.shape[0])
    ubg = np.where(equality, 0.0, np.inf)

    stride = STATE_DIM + CONTROL_DIM
    control_index = np.array([[k * stride + STATE_DIM + i for i in range(CONTROL_DIM)] for k in range(n)])
    controls, measured = ca.SX.sym("u", CONTROL_DIM * n), ca.SX.sym("x0", STATE_DIM)
    state, rolled = measured, []
    for k in range(n):
        u = controls[CONTROL_DIM * k : CONTROL_DIM * (k + 1)]
        rolled += [state, u]
        state = euler_step(state, u, dt, rate=rate_casadi)
    rolled.append(state)
    return OCP(
        w=ca.vertcat(*w),
        p=P,
        cost=cost,
        residual=ca.vertcat(*residual),
        g=g,
        lbg=lbg,
        ubg=ubg,
        equality=equality,
        control_index=control_index,
        shift_w=_labels_to_shift(w_labels),
        shift_g=_labels_to_shift(g_labels),
        guess=ca.Function("guess", [controls, measured], [ca.vertcat(*rolled)]),
        hpipm_structure={
            "N": n,
            "nx": [STATE_DIM] * (n + 1),
            "nu": [CONTROL_DIM] * n + [0],
            "ng": ng,
        },
    )


def transcribe(structure: Structure) -> OCP:
    if structure.controller.transcription == "multiple_shooting":
        return multiple_shooting_ocp(structure)
    return single_shooting_ocp(structure)


def _nested(options: Sequence[tuple[str, object]]) -> dict[str, Any]:
    """solver_options pairs as a dict; a dotted key a.b goes to a nested dict {a: {b: value}}."""
    result: dict[str, Any] = {}  # values, or {option: value} under a plugin name
    for key, value in options:
        head, _, rest = key.partition(".")
        if rest:
            result.setdefault(head, {})[rest] = value
        else:
            result[key] = value
    return result


@contextlib.contextmanager
def _quiet_stdout() -> Iterator[None]:
    """Send C-level stdout to /dev/null: IPOPT prints option errors there whatever print_level."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def _probe_solver(cfg: Controller, pairs: tuple) -> str | None:
    """Build (and for IPOPT and the QP solvers, run) `cfg`'s solver with the option pairs on a
    one-variable problem, mapped as the real build maps them; the solver's complaint, or None."""
    x = ca.MX.sym("x")
    try:
        with _quiet_stdout():
            if cfg.solver == "sqp_gn":
                assert cfg.qp_solver is not None  # the schema requires one for sqp_gn
                options = {**_QP_DEFAULTS[cfg.qp_solver], **_nested(pairs)}
                structure = {"h": ca.Sparsity.dense(1, 1), "a": ca.Sparsity(0, 1)}
                ca.conic("probe", cfg.qp_solver, structure, options)(h=1.0, g=1.0)
            else:
                quiet = _QUIET_IPOPT if cfg.solver == "ipopt" else _QUIET_FATROP
                own = {f"{cfg.solver}.{k}": v for k, v in pairs}
                solver = ca.nlpsol("probe", cfg.solver, {"x": x, "f": x**2}, {**quiet, **own})
                if cfg.solver == "ipopt":
                    solver(x0=1.0)
    except RuntimeError as exc:
        return str(exc).strip().splitlines()[-1].split(": ", 1)[-1]
    return None


def solver_option_problem(cfg: Controller) -> str | None:
    """Why the solver rejects `cfg.solver_options` (naming the first bad option), or None.
    A few milliseconds; hpipm's options need the OCP's stage structure and are checked at build."""
    if not cfg.solver_options or cfg.qp_solver == "hpipm":
        return None
    problem = _probe_solver(cfg, cfg.solver_options)
    if problem is None:
        return None
    solver = cfg.qp_solver if cfg.solver == "sqp_gn" else cfg.solver
    for key, value in cfg.solver_options:
        alone = _probe_solver(cfg, ((key, value),))
        if alone is not None:
            return f"{solver} rejects {key}: {value!r} ({alone})"
    return f"{solver} rejects these options together ({problem})"


class NMPCController:
    """A built solver for one Structure; `solve` answers one OCP. Keeps no state between solves."""

    def __init__(self, structure: Structure):
        self.structure = structure
        started = time.perf_counter()
        self.ocp = self._transcribe()
        self.compiled_now = False  # whether this build compiled code (False: none, or cached)
        self._bounds: dict[Vehicle, tuple[np.ndarray, np.ndarray]] = {}
        self._last_vehicle: Vehicle | None = None
        self._setup()
        self.build_time_s = time.perf_counter() - started

    def _transcribe(self) -> OCP:
        return transcribe(self.structure)

    def _setup(self) -> None:
        raise NotImplementedError

    def bounds(self, vehicle: Vehicle) -> tuple[np.ndarray, np.ndarray]:
        """Bounds on w: the input limits on every u_k, none on states."""
        if vehicle is self._last_vehicle:  # the same run asking again: skip hashing the model
            return self._bounds[vehicle]
        self._last_vehicle = vehicle
        if vehicle not in self._bounds:
            n_w = len(self.ocp.shift_w)  # one entry per element of w
            lower, upper = np.full(n_w, -np.inf), np.full(n_w, np.inf)
            lower[self.ocp.control_index] = [vehicle.v_min_mps, -vehicle.omega_max_radps]
            upper[self.ocp.control_index] = [vehicle.v_max_mps, vehicle.omega_max_radps]
            self._bounds[vehicle] = (lower, upper)
        return self._bounds[vehicle]

    def _primal_guess(self, measured: np.ndarray, initial_guess: np.ndarray | None) -> np.ndarray:
        n = self.structure.horizon
        controls = np.zeros(2 * n) if initial_guess is None else np.asarray(initial_guess).reshape(-1)
        if self.structure.controller.transcription == "single_shooting":
            return controls
        return np.asarray(self.ocp.guess(controls, measured)).reshape(-1)

    def _load_inputs(
        self,
        inputs: list[np.ndarray],
        measured: np.ndarray,
        target: np.ndarray,
        obstacles: np.ndarray,
        vehicle: Vehicle,
        initial_guess: np.ndarray | None,
        duals: tuple[np.ndarray, np.ndarray] | None,
    ) -> None:
        """One solve's arguments into bound arrays: w (the primal guess), p, lbw, ubw, lam_w, lam_g."""
        w_in, p_in, lbw_in, ubw_in, lam_w_in, lam_g_in = inputs
        lower, upper = self.bounds(vehicle)
        w_in[:] = self._primal_guess(measured, initial_guess)
        p_in[:3], p_in[3:6], p_in[6:] = measured, target, np.asarray(obstacles, float).reshape(-1)
        lbw_in[:], ubw_in[:] = lower, upper
        dual_guess = self._dual_guess(duals)
        if dual_guess is None:
            lam_w_in[:], lam_g_in[:] = 0.0, 0.0
        else:
            lam_w_in[:], lam_g_in[:] = dual_guess

    def _dual_guess(
        self, duals: tuple[np.ndarray, np.ndarray] | None
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """The previous solution's multipliers shifted one stage, if dual warm start is on."""
        if duals is None or not self.structure.controller.warm_start_duals:
            return None
        lam_w, lam_g = duals
        return lam_w[self.ocp.shift_w], lam_g[self.ocp.shift_g]

    def solve(
        self,
        measured: np.ndarray,
        target: np.ndarray,
        obstacles: np.ndarray,
        vehicle: Vehicle,
        initial_guess: np.ndarray | None,
        duals: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> Plan:
        """Solve the OCP from `measured`; obstacles is (n, 3): x, y, keep-out radius.

        initial_guess: (N, 2) controls; duals: the previous Plan's duals (used only with
        warm_start_duals), shifted here by one stage."""
        raise NotImplementedError


class NLPController(NMPCController):
    """IPOPT or FATROP on the NLP of either transcription."""

    def _setup(self) -> None:
        ocp, cfg = self.ocp, self.structure.controller
        nlp = {"x": ocp.w, "f": ocp.cost, "g": ocp.g, "p": ocp.p}
        own = {f"{cfg.solver}.{k}": v for k, v in cfg.solver_options}
        if cfg.solver == "fatrop":
            options: dict[str, object] = {
                **_QUIET_FATROP,
                "structure_detection": "auto",
                "equality": ocp.equality,
                "expand": True,
                **own,
            }
        else:
            options = {**_QUIET_IPOPT, **own}
            if cfg.warm_start_duals:
                options.setdefault("ipopt.warm_start_init_point", "yes")
        if cfg.jit:
            plain = ca.nlpsol("nmpc", cfg.solver, nlp, options)
            library, self.compiled_now = compiled_nlp(plain, f"nmpc_{self._code_name()}")
            self._solver = ca.nlpsol("nmpc", cfg.solver, library, options)
        else:
            self._solver = ca.nlpsol("nmpc", cfg.solver, nlp, options)
        self._n_constraints = ocp.g.shape[0]
        self._single = cfg.transcription == "single_shooting"

    def _code_name(self) -> str:
        s = self.structure
        return f"{s.controller.transcription}_{s.controller.solver}_N{s.horizon}_obs{s.n_obstacles}"

    def solve(
        self,
        measured: np.ndarray,
        target: np.ndarray,
        obstacles: np.ndarray,
        vehicle: Vehicle,
        initial_guess: np.ndarray | None,
        duals: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> Plan:
        lower, upper = self.bounds(vehicle)
        guess = self._primal_guess(measured, initial_guess)
        params = np.concatenate([measured, target, np.asarray(obstacles, float).reshape(-1)])
        if self._single:  # exactly the arguments of the paper's setup (kept bit-identical)
            lbg: float | np.ndarray
            ubg: float | np.ndarray
            lbg, ubg = 0.0, np.inf if self._n_constraints else 0.0
        else:
            lbg, ubg = self.ocp.lbg, self.ocp.ubg
        extra = {}
        dual_guess = self._dual_guess(duals)
        if dual_guess is not None:
            extra = {"lam_x0": dual_guess[0], "lam_g0": dual_guess[1]}
        cpu_started, started = time.thread_time_ns(), time.perf_counter()
        solution = self._solver(x0=guess, p=params, lbx=lower, ubx=upper, lbg=lbg, ubg=ubg, **extra)
        elapsed = time.perf_counter() - started
        cpu = (time.thread_time_ns() - cpu_started) * 1e-9
        stats = self._solver.stats()
        status = str(stats["return_status"])
        success = (
            status in _ACCEPTED if self.structure.controller.solver == "ipopt" else bool(stats["success"])
        )
        w = np.asarray(solution["x"]).reshape(-1)
        controls = w[self.ocp.control_index]
        duals_out = (np.asarray(solution["lam_x"]).reshape(-1), np.asarray(solution["lam_g"]).reshape(-1))
        iterations = int(stats.get("iter_count", -1))
        return Plan(controls, float(solution["f"]), success, status, iterations, elapsed, duals_out, cpu)


class GaussNewtonSQP(NMPCController):
    """Gauss-Newton SQP: each iteration one convex QP in the step dw, solved by a conic plugin.

    QP: min 0.5 dw' H dw + q' dw  s.t.  lbg - g(w) <= J_g dw <= ubg - g(w),  lbw - w <= dw <= ubw - w,
    with H = 2 J_r' J_r (+ a tiny regularisation), q = 2 J_r' r at the current w. The whole
    iteration (QP data, QP solve, new iterate, model cost, step size and linearised feasibility)
    is one CasADi Function, so an iteration is one call from Python. With jit the QP data function
    is generated as C, compiled and cached (see codegen)."""

    def _setup(self) -> None:
        ocp, cfg = self.ocp, self.structure.controller
        w, p = ocp.w, ocp.p
        # Interpreted, the products J_r' J_r and J_r' r are cheapest as matrix operations of the
        # iteration function (written out as scalar SX operations they are ~10x more to evaluate).
        # Compiled (jit), the scalar form is cheapest: it multiplies only the structural non-zeros
        # of J_r, at the price of ~10x more C code to compile once.
        jac_r, jac_g = ca.jacobian(ocp.residual, w), ca.jacobian(ocp.g, w)
        if cfg.jit:
            hessian = 2 * ca.mtimes(jac_r.T, jac_r) + _GN_REGULARISATION * ca.SX.eye(w.shape[0])
            products = [hessian, 2 * ca.mtimes(jac_r.T, ocp.residual), ca.sumsqr(ocp.residual)]
            data = ca.Function(
                "qp_data", [w, p], [*products, ocp.g, jac_g], ["w", "p"], ["h", "q", "f", "g", "a"]
            )
            data, self.compiled_now = compiled_function(data)
        else:
            data = ca.Function("qp_data", [w, p], [ocp.residual, jac_r, ocp.g, jac_g])
        hessian_sparsity = ca.mtimes(jac_r.T, jac_r).sparsity() + ca.Sparsity.diag(w.shape[0])
        assert cfg.qp_solver is not None  # the schema requires one for sqp_gn
        options = {**_QP_DEFAULTS[cfg.qp_solver], **_nested(cfg.solver_options), "error_on_fail": False}
        if cfg.qp_solver == "hpipm":
            assert ocp.hpipm_structure is not None  # hpipm needs multiple shooting, which sets it
            options.update(ocp.hpipm_structure)
        qp = ca.conic("qp", cfg.qp_solver, {"h": hessian_sparsity, "a": jac_g.sparsity()}, options)

        n_w, n_g = w.shape[0], ocp.g.shape[0]
        W, Pm = ca.MX.sym("w", n_w), ca.MX.sym("p", p.shape[0])
        LBW, UBW = ca.MX.sym("lbw", n_w), ca.MX.sym("ubw", n_w)
        LAM_W, LAM_G = ca.MX.sym("lam_w", n_w), ca.MX.sym("lam_g", n_g)
        if cfg.jit:
            lin_out = data(W, Pm)
        else:
            r, jr, g, a = data(W, Pm)
            h = 2 * ca.mtimes(jr.T, jr) + _GN_REGULARISATION * ca.MX.eye(n_w)
            lin_out = [h, 2 * ca.mtimes(jr.T, r), ca.sumsqr(r), g, a]
        # An iteration is two calls, so its phases can be timed apart (as acados' time_lin and
        # time_qp): linearisation (QP data at w) and the QP with the new iterate. The QP data
        # pass between them through numpy buffers unchanged, so the arithmetic is the same.
        linearise = ca.Function("sqp_gn_linearise", [W, Pm], lin_out)
        H, Q, F, G, A = (ca.MX.sym(name, linearise.sparsity_out(i)) for i, name in enumerate("hqfga"))
        lba, uba = ca.DM(ocp.lbg) - G, ca.DM(ocp.ubg) - G
        sol = qp(h=H, g=Q, a=A, lba=lba, uba=uba, lbx=LBW - W, ubx=UBW - W, lam_x0=LAM_W, lam_a0=LAM_G)
        step = sol["x"]
        ax = ca.mtimes(A, step)
        violation = ca.mmax(
            ca.vertcat(0, lba - ax, ax - uba, (LBW - W) - step, step - (UBW - W))
            if n_g
            else ca.vertcat(0, (LBW - W) - step, step - (UBW - W))
        )
        qp_step = ca.Function(
            "sqp_gn_qp_step",
            [W, LBW, UBW, LAM_W, LAM_G, H, Q, F, G, A],
            [W + step, sol["lam_x"], sol["lam_a"], F + sol["cost"], ca.norm_inf(step), violation],
        )
        # Called through buffers: numpy arrays bound once to their inputs and outputs, so a call
        # converts nothing (a plain call spends ~40 us per call on argument conversion).
        self._inputs = [np.zeros(n) for n in (n_w, p.shape[0], n_w, n_w, n_w, n_g)]
        self._outputs = [np.zeros(n) for n in (n_w, n_w, n_g, 1, 1, 1)]
        self._qp_data = [np.zeros(linearise.nnz_out(i)) for i in range(5)]
        w_in, p_in, lbw_in, ubw_in, lam_w_in, lam_g_in = self._inputs
        self._lin_buffer, self._linearise = self._bind(linearise, [w_in, p_in], self._qp_data)
        qp_args = [w_in, lbw_in, ubw_in, lam_w_in, lam_g_in, *self._qp_data]
        self._qp_buffer, self._qp_step = self._bind(qp_step, qp_args, self._outputs)
        self._n_g = n_g
        # First calls allocate the QP solver's memory: charged to the build.
        self._linearise()
        self._qp_step()

    @staticmethod
    def _bind(
        function: ca.Function, inputs: list[np.ndarray], outputs: list[np.ndarray]
    ) -> tuple[ca.FunctionBuffer, Callable[[], None]]:
        buffer, trigger = function.buffer()
        # (ignore: numpy's stubs declare the buffer protocol, __buffer__, from Python 3.12 only)
        for index, array in enumerate(inputs):
            buffer.set_arg(index, memoryview(array))  # type: ignore[arg-type]
        for index, array in enumerate(outputs):
            buffer.set_res(index, memoryview(array))  # type: ignore[arg-type]
        return buffer, trigger

    def solve(
        self,
        measured: np.ndarray,
        target: np.ndarray,
        obstacles: np.ndarray,
        vehicle: Vehicle,
        initial_guess: np.ndarray | None,
        duals: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> Plan:
        entered = time.perf_counter_ns()
        cfg = self.structure.controller
        w_in, lam_w_in, lam_g_in = self._inputs[0], self._inputs[4], self._inputs[5]
        w_out, lam_w_out, lam_g_out, cost, step, violation = self._outputs
        self._load_inputs(self._inputs, measured, target, obstacles, vehicle, initial_guess, duals)
        iterations, success, lin_ns, qp_ns = 0, True, 0, 0
        linearise, qp_step, clock = self._linearise, self._qp_step, time.perf_counter_ns
        cpu_started, started = time.thread_time_ns(), clock()
        for iterations in range(1, cfg.sqp_max_iter + 1):
            t0 = clock()
            linearise()
            t1 = clock()
            qp_step()
            lin_ns, qp_ns = lin_ns + (t1 - t0), qp_ns + (clock() - t1)
            if not violation[0] <= _QP_FEASIBILITY_TOL:  # also catches NaN
                success = False
                break
            if step[0] < cfg.sqp_tol or iterations == cfg.sqp_max_iter:
                break
            w_in[:], lam_w_in[:], lam_g_in[:] = w_out, lam_w_out, lam_g_out
        finished = clock()
        cpu = (time.thread_time_ns() - cpu_started) * 1e-9
        success = success and math.isfinite(w_out.sum())
        status = "QP_Succeeded" if success else "QP_Failed"
        controls = w_out[self.ocp.control_index]
        duals_out = (lam_w_out.copy(), lam_g_out.copy())
        python_ns = time.perf_counter_ns() - entered - lin_ns - qp_ns
        phases = (lin_ns * 1e-9, qp_ns * 1e-9, python_ns * 1e-9)
        elapsed = (finished - started) * 1e-9
        return Plan(controls, float(cost[0]), success, status, iterations, elapsed, duals_out, cpu, phases)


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
