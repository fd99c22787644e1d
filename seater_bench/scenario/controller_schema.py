"""The two blocks a scenario can sweep by name (`vehicles:` and `controllers:`, named_axes.py):
the vehicle's footprint and input limits, and the controller (the NMPC's transcription, weights,
solver and options, or another kind with its params)."""

from __future__ import annotations

import math
from typing import Annotated, Literal, Self

from pydantic import Field, Strict, field_validator, model_validator

from .actuator_schema import Actuator
from .controller_kinds import ControllerKind, ControllerParams, tag_params
from .motion import Prediction
from .schema_base import (
    MAX_SPEED_MPS,
    FiniteFloat,
    Frozen,
    Length,
    NonNegativeFloat,
    PositiveFloat,
    Speed,
    TurnRate,
    sorted_pairs,
)
from .vehicle_schema import BicycleFields


class Vehicle(BicycleFields):
    """Vehicle footprint and input limits.

    The limits are not in the paper; they are those of the CasADi MPC tutorial that the paper's
    weights Q = diag(1, 5, 0.1), R = diag(0.5, 0.05) come from.
    """

    diameter_m: Length = 0.3
    """Footprint diameter [m]; the body is a disc of this size."""
    v_min_mps: Annotated[FiniteFloat, Field(ge=-MAX_SPEED_MPS)] = -0.6
    """Lowest linear speed command [m/s] (negative: reversing is allowed)."""
    v_max_mps: Speed = 0.6
    """Highest linear speed command [m/s]."""
    omega_max_radps: TurnRate = math.pi / 4
    """Bound on the turn rate [rad/s], symmetric: |omega| <= omega_max."""

    @model_validator(mode="after")
    def _v_range(self) -> Self:
        if self.v_min_mps >= self.v_max_mps:
            raise ValueError("v_min_mps must be below v_max_mps")
        return self

    @property
    def radius_m(self) -> float:
        return self.diameter_m / 2


# QP solvers CasADi ships that the Gauss-Newton SQP can use (see docs/solvers-and-bench.md). hpipm needs
# the stage-wise structure of multiple shooting.
QP_SOLVERS = ("qpoases", "qrqp", "osqp", "hpipm", "daqp", "piqp", "proxqp")


class Controller(Frozen):
    """The NMPC: transcription, weights, solver and its options, warm start, code generation.

    The paper's controller is the default: single shooting solved by IPOPT. Other variants:
    - transcription `multiple_shooting`: states are decision variables too, stage-wise ordered
      (x_0, u_0, x_1, ..., x_N) with the dynamics as equality constraints;
    - solver `fatrop` (multiple shooting only), or `sqp_gn`: a Gauss-Newton SQP on the least-squares
      cost, with the QP solver `qp_solver`; `sqp_max_iter: 1` (the default) is the real-time
      iteration (one QP per control step), more iterations stop when the step is below `sqp_tol`.
    """

    transcription: Literal["single_shooting", "multiple_shooting"] = "single_shooting"
    """single_shooting (the paper: controls are the only decision variables) or multiple_shooting
    (states too, stage-wise ordered, dynamics as equality constraints)."""
    Q: tuple[NonNegativeFloat, NonNegativeFloat, NonNegativeFloat] = (1.0, 5.0, 0.1)
    """State weights diag(Q) on (x, y, theta) errors, the paper's eq. (5)."""
    R: tuple[NonNegativeFloat, NonNegativeFloat] = (0.5, 0.05)
    """Control weights diag(R) on (v, omega)."""
    terminal_Q: tuple[NonNegativeFloat, NonNegativeFloat, NonNegativeFloat] | None = None
    """Weights of a terminal cost on x_N; none (the paper) when omitted."""
    solver: Literal["ipopt", "fatrop", "sqp_gn"] = "ipopt"
    """ipopt (the paper), fatrop (multiple shooting only) or sqp_gn (Gauss-Newton SQP on qp_solver)."""
    qp_solver: Literal[QP_SOLVERS] | None = None  # type: ignore[valid-type]
    """Only for solver sqp_gn: which CasADi QP plugin solves the QPs."""
    sqp_max_iter: Annotated[int, Strict(), Field(ge=1, le=1000)] = 1
    """SQP iterations per control step; 1 is the real-time iteration."""
    sqp_tol: PositiveFloat = 1e-6
    """With sqp_max_iter > 1: stop when the step's infinity norm is below this."""
    solver_options: tuple[tuple[str, str | int | float | bool], ...] = ()
    """Options for the solver's own namespace (ipopt.<key>, fatrop.<key>, or the QP solver's for
    sqp_gn; a dotted key such as osqp.eps_abs goes to a nested dict). Written as a mapping; kept
    as sorted pairs, so the same options in another order give the same run id."""
    warm_start: bool = True
    """Primal warm start: the previous plan shifted by one step (initial guess "shifted")."""
    warm_start_duals: bool = False
    """Dual warm start: the previous solution's multipliers shifted by one step, per run."""
    jit: bool = False
    """Generate C code for the solver's functions, compile it once and cache the library outside
    the working directory; later builds in any process reuse it."""
    initial_guesses: Annotated[
        tuple[Literal["shifted", "zero", "reverse_left", "reverse_right"], ...], Field(min_length=1)
    ] = ("shifted",)
    """Initial guesses tried at every step; the successful solve of least cost is applied.
    shifted: the previous plan moved one step (zero at the first step, or without warm_start);
    zero: all-zero controls; reverse_left / reverse_right: back up 1 s, turn 45 degrees at full
    rate, then drive at full speed (a detour around what is ahead)."""
    max_obstacles: Annotated[int, Strict(), Field(ge=1)] | None = None
    """How many obstacles the controller sees: each step, the K nearest to its predicted path,
    in K fixed slots (unused slots parked far away, inactive); omitted: every obstacle, the
    paper's controller. Collisions are still measured against every obstacle
    (docs/obstacle-selection.md). Recommended for many-obstacle worlds: 8. Measured on 40
    cluttered fields with the compiled RTI (benchmarks/obstacles_k.py, results/obstacles-k.md):
    K = 8 passes as many runs as every obstacle at (dt 0.5, N 20) and (0.2, 25), in 1/3 to 1/5
    of the solve time; K = 4 passes fewer and collides more; K = 16 passes no more, at twice
    K = 8's time. Among ~200 discs K = 8 solves in 1.4x the paper's three-obstacle cell's time."""
    obstacle_prediction: Prediction = "constant_velocity"
    """Moving obstacles: where stage k's keep-out is (docs/moving-obstacles.md): constant_velocity
    (from the last two observed positions), oracle (the true track) or static (where it is now)."""

    kind: ControllerKind = "nmpc"
    """Which controller: nmpc (the paper's, the keys above), mppi, dwa, pure_pursuit or plugin
    (docs/baselines.md, docs/extending.md)."""
    params: ControllerParams | None = None
    """The parameters of a kind other than nmpc (scenario/controller_kinds.py)."""

    model_actuator: Actuator | None = None
    """The actuator the controller's model assumes (docs/actuator.md): it predicts the pose its
    command will act from through this actuator's delays and lag; omitted: the ideal actuator
    (no compensation). Single values (no sweep axes)."""

    _tagged = model_validator(mode="before")(tag_params)

    @field_validator("solver_options", mode="before")
    @classmethod
    def _sorted_pairs(cls, options: object) -> object:
        return sorted_pairs(options, "solver option names")

    @model_validator(mode="after")
    def _combination(self) -> Self:
        if self.solver == "fatrop" and self.transcription != "multiple_shooting":
            raise ValueError(
                "solver fatrop needs transcription: multiple_shooting (it exploits the stage-wise "
                "structure that single shooting does not have)"
            )
        if self.solver == "sqp_gn":
            if self.qp_solver is None:
                raise ValueError(f"solver sqp_gn needs a qp_solver (one of {', '.join(QP_SOLVERS)})")
            if self.qp_solver == "hpipm" and self.transcription != "multiple_shooting":
                raise ValueError("qp_solver hpipm needs transcription: multiple_shooting")
        elif self.qp_solver is not None:
            raise ValueError(f"qp_solver is only used by solver sqp_gn, not by {self.solver}")
        if self.model_actuator is not None and self.model_actuator.count() > 1:
            raise ValueError("model_actuator takes single values, not lists")
        if self.solver == "fatrop" and self.jit:
            raise ValueError(
                "jit is not supported with solver fatrop (its NLP cannot be loaded from a library)"
            )
        return self
