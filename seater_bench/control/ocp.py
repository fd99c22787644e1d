"""The paper's NMPC (eq. 4-8) as an OCP, transcribed into an NLP with CasADi symbols.

Single shooting (the paper): the decision vector is w = [u_0, ..., u_{N-1}] only; the predicted
states are rolled out symbolically from the measured state with the Euler model (eq. 3). Stage
cost l = ||x_k - x^r||_Q^2 + ||u_k||_R^2 summed over k = 0..N-1 (heading error wrapped), plus an
optional terminal cost on x_N. Obstacles are circular keep-outs on the predicted positions.

Multiple shooting: w = [x_0, u_0, x_1, u_1, ..., x_N] in stage-wise order, with the dynamics
x_{k+1} - f(x_k, u_k) = 0 and x_0 - x_measured = 0 as equality constraints, ordered stage by stage
(dynamics of stage k, then the path constraints of stage k: x_0 = measured at k = 0, the keep-outs
of x_k at k >= 1, the keep-outs of x_N last) - the layout FATROP's and HPIPM's structure detection
expects. The same cost and keep-outs as single shooting, so both give the same optimum.

Bicycle (vehicle.model bicycle, docs/vehicles.md): the controls are (v, delta), the dynamics
theta' = v tan(delta) / L, and the steering rate is limited, |delta_k - delta_{k-1}| <= rate * dt,
from delta_{-1} = the plant's steering angle, the last parameter (after the obstacles'). The
rate rows come after all others in single shooting and after each stage's path constraints in
multiple shooting.

Two deliberate departures from a literal reading of the paper:
- the obstacle constraint is imposed on x_1..x_N, not x_0: x_0 is the measured state, a
  constant, and localisation noise could put it inside a keep-out, making every NLP infeasible;
- it is written squared, (x - x_ob)^2 + (y - y_ob)^2 - r^2 >= 0, which is equivalent for r > 0
  and, unlike sqrt(.), differentiable where the distance is zero.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..scenario.motion import any_moving
from ..scenario.schema import Controller
from ..scenario.spec import RunSpec
from .bicycle import BicycleGeometry, rate_casadi_bicycle
from .model import CONTROL_DIM, STATE_DIM, Rate, euler_step, rate_casadi, wrap_angle_casadi


@dataclass(frozen=True)
class Structure:
    """What fixes the shape of the NLP; one built solver per distinct Structure."""

    dt_s: float
    horizon: int
    n_obstacles: int
    controller: Controller
    # Moving obstacles: each obstacle's parameters are (x, y, r, x_1, y_1, ..., x_N, y_N), its
    # predicted centre at every stage k = 1..N (prediction.py); False: (x, y, r), as ever.
    moving: bool = False
    # vehicle.model bicycle: controls (v, delta), one more parameter delta_{-1}; None: the unicycle
    bicycle: BicycleGeometry | None = None

    @classmethod
    def of(cls, spec: RunSpec) -> Structure:
        """With controller.max_obstacles K: K obstacle slots, however many obstacles the run has
        (obstacle_slots.py fills them each step), so one build serves worlds of any size."""
        slots = spec.controller.max_obstacles
        n_obs = len(spec.obstacles) if slots is None else slots
        bicycle = BicycleGeometry.of(spec.vehicle)
        return cls(spec.dt_s, spec.horizon, n_obs, spec.controller, any_moving(spec.obstacles), bicycle)

    @property
    def obstacle_width(self) -> int:
        """Parameters per obstacle: (x, y, r), and with moving obstacles 2 per stage."""
        return 3 + 2 * self.horizon if self.moving else 3

    @property
    def n_params(self) -> int:
        """x0, target, the obstacles' parameters and (bicycle) delta_{-1}."""
        return 2 * STATE_DIM + self.obstacle_width * self.n_obstacles + (self.bicycle is not None)

    @property
    def rate(self) -> Rate:
        """The prediction model: the unicycle (eq. 1) or the kinematic bicycle."""
        return rate_casadi if self.bicycle is None else rate_casadi_bicycle(self.bicycle.wheelbase_m)

    def obstacle_parameters(self, P: ca.SX) -> ca.SX:
        width, n_obs = self.obstacle_width, self.n_obstacles
        return ca.reshape(P[2 * STATE_DIM : 2 * STATE_DIM + width * n_obs], width, n_obs)


def stage_error(state: ca.SX, target: ca.SX) -> ca.SX:
    error = state - target
    return ca.vertcat(error[0], error[1], wrap_angle_casadi(error[2]))


@dataclass
class OCP:
    """One transcription: symbols and expressions, and the index maps the solvers need."""

    w: ca.SX  # decision vector
    p: ca.SX  # parameters: x0, target, (x, y, keep-out radius[, x_k, y_k per stage]) per obstacle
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


def sqrt_weights(cfg: Controller) -> tuple[ca.DM, ca.DM]:
    return ca.DM(np.sqrt(cfg.Q)), ca.DM(np.sqrt(cfg.R))


def keep_out_constraints(state: ca.SX, obstacles: ca.SX, n_obs: int) -> list[ca.SX]:
    return [
        (state[0] - obstacles[0, j]) ** 2 + (state[1] - obstacles[1, j]) ** 2 - obstacles[2, j] ** 2
        for j in range(n_obs)
    ]


def stage_obstacles(obstacles: ca.SX, stage: int, structure: Structure) -> ca.SX:
    """The (3, n_obs) keep-outs of stage k (1..N): with moving obstacles, each at its predicted
    centre (x_k, y_k) of that stage, its radius r; else the obstacles as they are."""
    if not structure.moving:
        return obstacles
    row = 3 + 2 * (stage - 1)
    return ca.vertcat(obstacles[row, :], obstacles[row + 1, :], obstacles[2, :])


def steering_rate_rows(delta: ca.SX, previous: ca.SX, geometry: BicycleGeometry, dt: float) -> list[ca.SX]:
    """|delta - previous| <= rate * dt as two rows >= 0 (single shooting's lbg 0, ubg inf)."""
    step = geometry.max_steering_rate_radps * dt
    return [step - (delta - previous), step + (delta - previous)]


def single_shooting_layout(
    n: int, n_obs: int, rate_rows: bool = False
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """control_index, shift_w and shift_g of single shooting (no symbols needed)."""
    w_labels = [("u", k, i) for k in range(n) for i in range(CONTROL_DIM)]
    g_labels = [("obs", k, j) for k in range(1, n + 1) for j in range(n_obs)]
    g_labels += [("rate", k, i) for k in range(n) for i in range(2)] if rate_rows else []
    control_index = np.arange(CONTROL_DIM * n).reshape(n, CONTROL_DIM)
    return control_index, _labels_to_shift(w_labels), _labels_to_shift(g_labels)


def single_shooting_ocp(structure: Structure) -> OCP:
    """The paper's NLP: controls are the decision vector; the states are rolled out once from the
    measured state (eq. 3), giving the cost (eq. 5), its least-squares residual and the keep-outs."""
    n, n_obs, cfg = structure.horizon, structure.n_obstacles, structure.controller
    U = ca.SX.sym("U", CONTROL_DIM, n)
    # x0, target, (x, y, keep-out radius[, predicted x_k, y_k per stage]) per obstacle
    P = ca.SX.sym("P", structure.n_params)
    x0, target = P[0:3], P[3:6]
    obstacles = structure.obstacle_parameters(P)
    Q, R = ca.diag(ca.DM(cfg.Q)), ca.diag(ca.DM(cfg.R))
    sqrt_q, sqrt_r = sqrt_weights(cfg)
    rate = structure.rate

    state, cost, constraints, residual = x0, 0, [], []
    for k in range(n):
        error = stage_error(state, target)
        cost += ca.mtimes([error.T, Q, error]) + ca.mtimes([U[:, k].T, R, U[:, k]])
        residual += [sqrt_q * error, sqrt_r * U[:, k]]
        state = euler_step(state, U[:, k], structure.dt_s, rate=rate)
        constraints += keep_out_constraints(state, stage_obstacles(obstacles, k + 1, structure), n_obs)
    if structure.bicycle is not None:
        for k in range(n):
            previous = P[-1] if k == 0 else U[1, k - 1]
            constraints += steering_rate_rows(U[1, k], previous, structure.bicycle, structure.dt_s)
    if cfg.terminal_Q is not None:
        error = stage_error(state, target)
        cost += ca.mtimes([error.T, ca.diag(ca.DM(cfg.terminal_Q)), error])
        residual.append(ca.DM(np.sqrt(cfg.terminal_Q)) * error)
    w, g = ca.reshape(U, -1, 1), ca.vertcat(*constraints)
    control_index, shift_w, shift_g = single_shooting_layout(n, n_obs, structure.bicycle is not None)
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
    P = ca.SX.sym("P", structure.n_params)
    x0, target = P[0:3], P[3:6]
    obstacles = structure.obstacle_parameters(P)
    Q, R = ca.diag(ca.DM(cfg.Q)), ca.diag(ca.DM(cfg.R))
    sqrt_q, sqrt_r = sqrt_weights(cfg)
    rate, bicycle = structure.rate, structure.bicycle
    # The bicycle's state carries delta_{k-1} as a 4th entry, so that the rate limit of stage k
    # is a path constraint of (x_k, u_k) alone: FATROP and HPIPM need that stage-wise structure.
    nx = STATE_DIM if bicycle is None else STATE_DIM + 1

    def pose(x: ca.SX) -> ca.SX:
        return x if bicycle is None else x[:STATE_DIM]

    def step(x: ca.SX, u: ca.SX) -> ca.SX:
        moved = euler_step(pose(x), u, dt, rate=rate)
        return moved if bicycle is None else ca.vertcat(moved, u[1])

    X = [ca.SX.sym(f"x{k}", nx) for k in range(n + 1)]
    U = [ca.SX.sym(f"u{k}", CONTROL_DIM) for k in range(n)]

    w, w_labels, g, g_labels, equality, ng = [], [], [], [], [], []
    cost, residual = 0, []
    for k in range(n):
        w += [X[k], U[k]]
        w_labels += [("x", k, i) for i in range(nx)] + [("u", k, i) for i in range(CONTROL_DIM)]
        error = stage_error(pose(X[k]), target)
        cost += ca.mtimes([error.T, Q, error]) + ca.mtimes([U[k].T, R, U[k]])
        residual += [sqrt_q * error, sqrt_r * U[k]]
        g.append(X[k + 1] - step(X[k], U[k]))
        g_labels += [("dyn", k, i) for i in range(nx)]
        equality += [True] * nx
        path = (
            [X[0] - (x0 if bicycle is None else ca.vertcat(x0, P[-1]))]
            if k == 0
            else keep_out_constraints(X[k], stage_obstacles(obstacles, k, structure), n_obs)
        )
        kind = "x0" if k == 0 else "obs"
        size = nx if k == 0 else n_obs
        g += path
        g_labels += [(kind, k, i) for i in range(size)]
        equality += [k == 0] * size
        if bicycle is not None:
            g += steering_rate_rows(U[k][1], X[k][STATE_DIM], bicycle, dt)
            g_labels += [("rate", k, i) for i in range(2)]
            equality += [False, False]
            size += 2
        ng.append(size)
    w.append(X[n])
    w_labels += [("x", n, i) for i in range(nx)]
    g += keep_out_constraints(X[n], stage_obstacles(obstacles, n, structure), n_obs)
    g_labels += [("obs", n, j) for j in range(n_obs)]
    equality += [False] * n_obs
    ng.append(n_obs)
    if cfg.terminal_Q is not None:
        error = stage_error(pose(X[n]), target)
        cost += ca.mtimes([error.T, ca.diag(ca.DM(cfg.terminal_Q)), error])
        residual.append(ca.DM(np.sqrt(cfg.terminal_Q)) * error)
    g = ca.vertcat(*g)
    lbg = np.zeros(g.shape[0])
    ubg = np.where(equality, 0.0, np.inf)

    stride = nx + CONTROL_DIM
    control_index = np.array([[k * stride + nx + i for i in range(CONTROL_DIM)] for k in range(n)])
    controls, measured = ca.SX.sym("u", CONTROL_DIM * n), ca.SX.sym("x0", STATE_DIM)
    # the guess's delta_{-1}: the first guessed angle (the exact one is a parameter, not an input)
    state, rolled = (measured if bicycle is None else ca.vertcat(measured, controls[1])), []
    for k in range(n):
        u = controls[CONTROL_DIM * k : CONTROL_DIM * (k + 1)]
        rolled += [state, u]
        state = step(state, u)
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
            "nx": [nx] * (n + 1),
            "nu": [CONTROL_DIM] * n + [0],
            "ng": ng,
        },
    )


def transcribe(structure: Structure) -> OCP:
    if structure.controller.transcription == "multiple_shooting":
        return multiple_shooting_ocp(structure)
    return single_shooting_ocp(structure)
