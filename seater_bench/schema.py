"""The scenario file's schema: pydantic models of every key, with its meaning and default.

A scenario YAML describes a study (a grid of dt x N, targets or waypoints, seeds, noise, plant,
thresholds). These models validate it; `spec.expand` turns a Scenario into frozen RunSpecs and
`loading.load_scenario` reads a file with line-precise errors. Nothing here touches CasADi: which
solver plugins this CasADi build has is checked at load time (loading.py).
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator
from pydantic_core import PydanticCustomError

from .ros.options import RosOptions

PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegativeFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
Pose = tuple[FiniteFloat, FiniteFloat, FiniteFloat]


class Frozen(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Vehicle(Frozen):
    """Vehicle footprint and input limits.

    The limits are not in the paper; they are those of the CasADi MPC tutorial that the paper's
    weights Q = diag(1, 5, 0.1), R = diag(0.5, 0.05) come from.
    """

    diameter_m: PositiveFloat = 0.3
    v_min_mps: FiniteFloat = -0.6
    v_max_mps: PositiveFloat = 0.6
    omega_max_radps: PositiveFloat = math.pi / 4  # symmetric bound: |omega| <= omega_max

    @model_validator(mode="after")
    def _v_range(self):
        if self.v_min_mps >= self.v_max_mps:
            raise ValueError("v_min_mps must be below v_max_mps")
        return self

    @property
    def radius_m(self) -> float:
        return self.diameter_m / 2


# QP solvers CasADi ships that the Gauss-Newton SQP can use (see README, "Solvers"). hpipm needs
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
    Q: tuple[NonNegativeFloat, NonNegativeFloat, NonNegativeFloat] = (1.0, 5.0, 0.1)
    R: tuple[NonNegativeFloat, NonNegativeFloat] = (0.5, 0.05)
    terminal_Q: tuple[NonNegativeFloat, NonNegativeFloat, NonNegativeFloat] | None = None
    solver: Literal["ipopt", "fatrop", "sqp_gn"] = "ipopt"
    # Only for solver sqp_gn: which CasADi conic plugin solves the QPs.
    qp_solver: Literal[QP_SOLVERS] | None = None  # type: ignore[valid-type]
    sqp_max_iter: Annotated[int, Field(ge=1)] = 1
    sqp_tol: PositiveFloat = 1e-6
    # Written as a mapping in YAML; kept as sorted (key, value) pairs so that the model stays
    # hashable and the same options in another order give the same run_id. They go to the
    # solver's own namespace: ipopt.<key>, fatrop.<key>, or the QP solver's options for sqp_gn
    # (a dotted key such as osqp.eps_abs goes to a nested dict).
    solver_options: tuple[tuple[str, str | int | float | bool], ...] = ()
    # Primal warm start: the previous plan shifted by one step (see initial_guesses "shifted").
    warm_start: bool = True
    # Dual warm start: the previous solution's multipliers shifted by one step, per run.
    warm_start_duals: bool = False
    # Generate C code for the solver's functions, compile it once and cache the library
    # (see nmpc.cache_dir); later builds in any process reuse it.
    jit: bool = False
    # Initial guesses tried at every step; the successful solve of least cost is applied.
    # "shifted": the previous plan moved one step (zero at the first step, or if warm_start is
    # off); "zero": all-zero controls; "reverse_left"/"reverse_right": back up for 1 s, turn
    # 45 degrees at full rate, then drive at full speed (a detour around what is ahead).
    initial_guesses: Annotated[
        tuple[Literal["shifted", "zero", "reverse_left", "reverse_right"], ...], Field(min_length=1)
    ] = ("shifted",)

    @field_validator("solver_options", mode="before")
    @classmethod
    def _sorted_pairs(cls, options):
        if isinstance(options, dict):
            return tuple(sorted(options.items()))
        if isinstance(options, (list, tuple)):
            return options
        raise ValueError("expected a mapping of solver option names to values")

    @model_validator(mode="after")
    def _combination(self):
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
        if self.solver == "fatrop" and self.jit:
            raise ValueError(
                "jit is not supported with solver fatrop (its NLP cannot be loaded from a library)"
            )
        return self


class Obstacle(Frozen):
    x: FiniteFloat
    y: FiniteFloat
    diameter_m: PositiveFloat


class Case(Frozen):
    dt_s: PositiveFloat
    horizon: Annotated[int, Field(ge=1)]
    # Replaces the scenario's obstacles for this case ([] for none): lets one small file mix
    # obstacle-free and obstacle cells, as configs/ci.yaml does.
    obstacles: list[Obstacle] | None = None


class Grid(Frozen):
    """Either the full product dt_s x horizon, or an explicit list of cases (or both: union)."""

    dt_s: list[PositiveFloat] = Field(default_factory=list)
    horizon: list[Annotated[int, Field(ge=1)]] = Field(default_factory=list)
    cases: list[Case] = Field(default_factory=list)

    @model_validator(mode="after")
    def _not_empty(self):
        if bool(self.dt_s) != bool(self.horizon):
            raise ValueError("give both dt_s and horizon lists (their product is the grid), or neither")
        if not self.dt_s and not self.cases:
            raise ValueError("the grid is empty: give dt_s and horizon lists, or cases")
        return self

    def all_cases(self) -> list[Case]:
        product = [Case(dt_s=dt, horizon=n) for dt in self.dt_s for n in self.horizon]
        unique: dict[str, Case] = {}
        for case in product + list(self.cases):
            unique.setdefault(case.model_dump_json(), case)
        return list(unique.values())


class Noise(Frozen):
    """Control noise u * (1 + control_rel * N(0, 1)); localisation noise N(0, sigma^2) on x, y."""

    control_rel: NonNegativeFloat = 0.0
    localisation_sigma_m: NonNegativeFloat = 0.0
    seeds: Annotated[int, Field(ge=1)] | list[Annotated[int, Field(ge=0)]] = 1

    def seed_list(self) -> list[int]:
        return list(range(self.seeds)) if isinstance(self.seeds, int) else list(self.seeds)


class MujocoParams(Frozen):
    """The MuJoCo vehicle: a two-wheeled differential drive of the SEATER's (Python-run) size.

    Not in the paper (its Gazebo model is not published); chosen for a 0.3 m robot of about 7 kg
    and documented in the README ("The MuJoCo plant"). Inertias follow from masses and shapes
    (solid cylinders and spheres), as MuJoCo computes them.
    """

    chassis_mass_kg: PositiveFloat = 6.0  # casters included
    chassis_height_m: PositiveFloat = 0.10  # a cylinder of the vehicle's diameter
    com_offset_m: FiniteFloat = -0.03  # chassis centre of mass ahead of the axle (< 0: behind)
    wheel_radius_m: PositiveFloat = 0.05
    wheel_width_m: PositiveFloat = 0.03
    wheel_mass_kg: PositiveFloat = 0.3
    track_m: PositiveFloat = 0.25  # wheel separation, centre to centre
    caster_radius_m: PositiveFloat = 0.02  # frictionless ball casters, rear and (anti-tip) front
    wheel_friction: PositiveFloat = 0.8  # Coulomb coefficient, rubber wheel on the floor
    # Wheel velocity servos, as Gazebo's diff-drive plugin: torque = kv (target - speed), clamped.
    wheel_kv_nms: PositiveFloat = 5.0  # N m s / rad
    wheel_torque_max_nm: PositiveFloat = 0.5
    timestep_s: PositiveFloat = 0.002  # physics step; must divide the control period dt
    odometry_rate_hz: PositiveFloat = 50.0  # how often the wheel encoders are read


class Plant(Frozen):
    """What the controller drives.

    type `kinematic`: the unicycle, eq. (1), integrated with `integrator` (`euler` is eq. (3),
    exactly what the controller predicts). type `mujoco`: a physics model of a differential-drive
    vehicle (`mujoco` parameters; `integrator` is not used). `localisation`: what the controller
    measures before noise is added: `ground_truth` (the true pose) or `odometry` (wheel encoders
    integrated from the start pose; drifts with slip; equal to the true pose on the kinematic plant).
    """

    integrator: Literal["euler", "rk4"] = "euler"
    type: Literal["kinematic", "mujoco"] = "kinematic"
    localisation: Literal["ground_truth", "odometry"] = "ground_truth"
    mujoco: MujocoParams = Field(default_factory=MujocoParams)


class WaypointSwitch(Frozen):
    """When a waypoint run moves on to the next waypoint (see closed_loop.next_waypoint).

    The current waypoint i (not the last) is passed when the measured pose is within
    `acceptance_radius_m` of it and its heading within `heading_tol_rad`; the last waypoint is the
    goal and uses the `stop` tolerances."""

    acceptance_radius_m: PositiveFloat = 0.2
    heading_tol_rad: PositiveFloat = 0.3


class Stop(Frozen):
    """The loop stops when the measured pose is within both tolerances, or at max_time_s."""

    max_time_s: PositiveFloat = 10.0
    goal_position_tol_m: PositiveFloat = 0.05
    goal_rotation_tol_rad: PositiveFloat = 0.05


class Thresholds(Frozen):
    """Pass/fail rule of one run (see metrics.verdict)."""

    position_error_m: PositiveFloat = 0.4
    rotation_error_rad: PositiveFloat = 0.4
    max_solve_fraction_of_dt: PositiveFloat = 1.0  # real time: max solve time < fraction * dt
    require_goal_reached: bool = True
    require_no_collision: bool = True


class Tolerance(Frozen):
    """A change of |current - baseline| <= abs + rel * |baseline| counts as unchanged."""

    abs: NonNegativeFloat = 0.0
    rel: NonNegativeFloat = 0.0


class RegressionTolerances(Frozen):
    """Per-metric tolerances of the regression gate (`seater-bench check`). `reached` and the
    pass/fail verdict are compared exactly. Defaults: tight enough that a changed weight or
    obstacle shows, loose enough for another BLAS or CPU (IPOPT's own tolerance is 1e-8)."""

    position_error_m: Tolerance = Tolerance(abs=1e-3, rel=1e-3)
    rotation_error_rad: Tolerance = Tolerance(abs=1e-3, rel=1e-3)
    min_clearance_m: Tolerance = Tolerance(abs=1e-3)
    min_obstacle_distance_m: Tolerance = Tolerance(abs=1e-3)
    steps: Tolerance = Tolerance(abs=2)
    solver_failures: Tolerance = Tolerance(abs=1)


class Scenario(Frozen):
    name: Annotated[str, Field(min_length=1, pattern=r"^[A-Za-z0-9_.-]+$")]
    description: str = ""
    # Which of the paper's tables this study reproduces: `table` puts the paper's numbers beside ours.
    paper_table: Literal[1, 2, 3, 4] | None = None
    vehicle: Vehicle = Field(default_factory=Vehicle)
    controller: Controller = Field(default_factory=Controller)
    grid: Grid
    start: Pose = (0.0, 0.0, 0.0)
    # A scenario has either targets (one run each) or waypoints (one path, the last is the goal).
    waypoints: Annotated[list[Pose], Field(min_length=1)] | None = None
    waypoint_switch: WaypointSwitch = Field(default_factory=WaypointSwitch)
    targets: Annotated[list[Pose], Field(min_length=1)] | None = Field(default=None, validate_default=True)
    obstacles: list[Obstacle] = Field(default_factory=list)
    safety_margin_m: NonNegativeFloat = 0.0
    noise: Noise = Field(default_factory=Noise)
    plant: Plant = Field(default_factory=Plant)
    stop: Stop = Field(default_factory=Stop)
    thresholds: Thresholds = Field(default_factory=Thresholds)
    regression: RegressionTolerances = Field(default_factory=RegressionTolerances)
    # `ros`: each run on its own rosmaster, simulator and controller as ROS nodes (seater_bench.ros).
    transport: Literal["inprocess", "ros"] = "inprocess"
    ros: RosOptions = Field(default_factory=RosOptions)

    @field_validator("targets")
    @classmethod
    def _targets_or_waypoints(cls, targets, info):
        waypoints = info.data.get("waypoints")
        if targets is None and waypoints is None and "waypoints" in info.data:
            raise PydanticCustomError("missing", "Field required")
        if targets is not None and waypoints is not None:
            raise ValueError("give either targets or waypoints, not both")
        return targets

    @property
    def goals(self) -> list:
        """The targets, or for a waypoint scenario its one goal: the last waypoint."""
        return list(self.targets) if self.targets is not None else [self.waypoints[-1]]
