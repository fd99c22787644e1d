"""Scenario files: schema, loading with precise errors, and expansion into run specs.

A scenario YAML describes a study (a grid of dt x N, targets, seeds); `expand` turns it into
frozen `RunSpec`s, one closed loop each. A `RunSpec` holds every field that changes the outcome
of a run, and its `run_id` is a content hash of them, so a changed spec is a new run.
"""

from __future__ import annotations

import hashlib
import math
from pathlib import Path
from typing import Annotated, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator
from pydantic_core import PydanticCustomError

from .errors import SeaterBenchError
from .ros.options import RosOptions

# Bump when a change to the simulation changes results for the same spec: it is part of run_id,
# so cached results from an older model are never reused as if they were current.
MODEL_VERSION = "1"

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
            if not _has_plugin("conic", self.qp_solver):
                raise ValueError(f"qp_solver {self.qp_solver}: this CasADi build has no such QP plugin")
        elif self.qp_solver is not None:
            raise ValueError(f"qp_solver is only used by solver sqp_gn, not by {self.solver}")
        if self.solver == "fatrop" and self.jit:
            raise ValueError(
                "jit is not supported with solver fatrop (its NLP cannot be loaded from a library)"
            )
        if self.solver in ("ipopt", "fatrop") and not _has_plugin("nlpsol", self.solver):
            raise ValueError(f"solver {self.solver}: this CasADi build has no such NLP plugin")
        return self


def _has_plugin(kind: str, name: str) -> bool:
    import casadi

    return bool(getattr(casadi, f"has_{kind}")(name))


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

    def expand(self) -> list[RunSpec]:
        """Every closed loop of the study: cases x targets x seeds, in that order."""
        return [
            self.run_spec(case.dt_s, case.horizon, index, seed, case.obstacles)
            for case in self.grid.all_cases()
            for index in range(len(self.goals))
            for seed in self.noise.seed_list()
        ]

    def run_spec(
        self, dt_s: float, horizon: int, target_index: int, seed: int, obstacles: list[Obstacle] | None = None
    ) -> RunSpec:
        """One run of this scenario; dt and N need not be on the grid. `obstacles` replaces the
        scenario's (see Case.obstacles)."""
        goals = self.goals
        if not 0 <= target_index < len(goals):
            raise SeaterBenchError(
                f"target index {target_index} is out of range: the scenario has "
                f"{len(goals)} target(s), numbered from 0"
            )
        exclude = {
            "name",
            "description",
            "paper_table",
            "grid",
            "targets",
            "noise",
            "waypoints",
            "regression",
        }
        common = self.model_dump(exclude=exclude)
        return RunSpec(
            scenario=self.name,
            dt_s=dt_s,
            horizon=horizon,
            target_index=target_index,
            target=goals[target_index],
            waypoints=tuple(self.waypoints or ()),
            control_noise_rel=self.noise.control_rel,
            localisation_sigma_m=self.noise.localisation_sigma_m,
            seed=seed,
            **{**common, **({} if obstacles is None else {"obstacles": obstacles})},
        )


class RunSpec(Frozen):
    """One closed-loop run: frozen, hashable, picklable. run_id hashes all but the label."""

    scenario: str  # label only, not part of run_id
    dt_s: PositiveFloat
    horizon: Annotated[int, Field(ge=1)]
    vehicle: Vehicle
    controller: Controller
    start: Pose
    target_index: int
    target: Pose
    obstacles: tuple[Obstacle, ...]
    safety_margin_m: float
    control_noise_rel: float
    localisation_sigma_m: float
    seed: int
    plant: Plant
    stop: Stop
    thresholds: Thresholds
    model_version: str = MODEL_VERSION
    # Waypoint runs: the path start -> waypoints[0] -> ...; `target` is the last waypoint.
    waypoints: tuple[Pose, ...] = ()
    waypoint_switch: WaypointSwitch = Field(default_factory=WaypointSwitch)
    transport: Literal["inprocess", "ros"] = "inprocess"
    ros: RosOptions = Field(default_factory=RosOptions)

    @property
    def run_id(self) -> str:
        content = self.model_dump_json(exclude=self._unhashed())
        return hashlib.sha256(content.encode()).hexdigest()[:16]

    def _unhashed(self) -> dict:
        # Fields added after the first published results are left out of the hash while they
        # cannot change the outcome (defaults, or settings of a plant that is not used), so
        # specs that existed before them keep their run ids and cached results.
        exclude: dict = {"scenario": True}
        if not self.waypoints:
            exclude.update(waypoints=True, waypoint_switch=True)
        if self.plant.type == "kinematic":
            unused = {"type", "mujoco"}
            if self.plant.localisation == "ground_truth":
                unused.add("localisation")
            exclude["plant"] = unused
        if self.transport == "inprocess":
            exclude.update(transport=True, ros=True)
        return exclude

    @property
    def is_waypoint_run(self) -> bool:
        return bool(self.waypoints)

    @property
    def case_id(self) -> str:
        """Hash of the task alone (everything but the controller): the regression gate matches a
        run with its baseline by this, so a changed controller is compared, a changed task is not."""
        content = self.model_dump_json(exclude={**self._unhashed(), "controller": True})
        return hashlib.sha256(content.encode()).hexdigest()[:16]

    @property
    def max_steps(self) -> int:
        # round() first so that 10 / 0.1 = 99.999... still gives 100 steps.
        return math.ceil(round(self.stop.max_time_s / self.dt_s, 9))

    @property
    def keep_out_radii_m(self) -> tuple[float, ...]:
        """Centre-to-centre distance the controller must keep from each obstacle."""
        return tuple(self.vehicle.radius_m + o.diameter_m / 2 + self.safety_margin_m for o in self.obstacles)


# --- loading ----------------------------------------------------------------------------------


def _key_lines(node: yaml.Node, path: tuple = (), lines: dict | None = None) -> dict[tuple, int]:
    """Map every key path in a composed YAML tree to its 1-based line; reject duplicate keys."""
    lines = {} if lines is None else lines
    lines.setdefault(path, node.start_mark.line + 1)
    if isinstance(node, yaml.MappingNode):
        seen = set()
        for key_node, value_node in node.value:
            key = key_node.value
            if key in seen:
                raise _DuplicateKey(path + (key,), key_node.start_mark.line + 1)
            seen.add(key)
            lines[path + (key,)] = key_node.start_mark.line + 1
            _key_lines(value_node, path + (key,), lines)
    elif isinstance(node, yaml.SequenceNode):
        for index, item in enumerate(node.value):
            _key_lines(item, path + (index,), lines)
    return lines


class _DuplicateKey(Exception):
    def __init__(self, path, line):
        self.path, self.line = path, line


def format_path(path: tuple) -> str:
    text = ""
    for part in path:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else str(part))
    return text or "(top level)"


def _line_of(path: tuple, lines: dict[tuple, int]) -> int | None:
    # The longest known prefix: a missing key is reported at its parent mapping.
    for end in range(len(path), -1, -1):
        if path[:end] in lines:
            return lines[path[:end]]
    return None


def _where(source: str, path: tuple, lines: dict[tuple, int]) -> str:
    line = _line_of(path, lines)
    return f"{source}:{line}" if line else source


def parse_scenario(text: str, source: str = "<string>") -> Scenario:
    """Validate scenario YAML text; raise SeaterBenchError naming source, line, key and problem."""
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
        lines = _key_lines(node) if node is not None else {}
        data = yaml.safe_load(text)
    except _DuplicateKey as dup:
        raise SeaterBenchError(f"{source}:{dup.line}: {format_path(dup.path)}: key given twice") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"{source}:{mark.line + 1}" if mark else source
        raise SeaterBenchError(f"{where}: not valid YAML: {getattr(exc, 'problem', exc)}") from None
    if not isinstance(data, dict):
        raise SeaterBenchError(f"{source}: expected a mapping of scenario fields at the top level")
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as exc:
        raise SeaterBenchError(_describe_validation_error(exc, source, lines)) from None
    problems = _geometry_problems(scenario) + _plant_problems(scenario)
    if problems:
        path, message = problems[0]
        raise SeaterBenchError(f"{_where(source, path, lines)}: {format_path(path)}: {message}")
    return scenario


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file (see parse_scenario)."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise SeaterBenchError(f"{path}: cannot read scenario file: {exc.strerror}") from None
    return parse_scenario(text, str(path))


def _describe_validation_error(exc: ValidationError, source: str, lines: dict) -> str:
    # Of a union's alternatives, the one that got deepest into the input says most.
    errors = exc.errors()
    error = max(errors, key=lambda e: len(_yaml_path(e["loc"])))
    loc = error["loc"]
    if error["type"] == "extra_forbidden":
        path = _yaml_path(loc[:-1]) + (loc[-1],)
        message = f"unknown key (allowed here: {', '.join(_allowed_keys(path[:-1]))})"
    elif error["type"] == "missing":
        path, message = _yaml_path(loc), "required key is missing"
    else:
        path, message = _yaml_path(loc), error["msg"].removeprefix("Value error, ")
        if "input" in error and not isinstance(error["input"], dict):
            message += f", got {error['input']!r}"
    chosen = _yaml_path(error["loc"])
    others = {p for e in errors if (p := _yaml_path(e["loc"])) != chosen[: len(p)]}
    more = f" (and problems at {len(others)} other key(s))" if others else ""
    return f"{_where(source, path, lines)}: {format_path(path)}: {message}{more}"


def _yaml_path(loc: tuple) -> tuple:
    # pydantic puts union branch names ("list[...]", "int") into loc; keep only the YAML key path.
    return tuple(p for p in loc if isinstance(p, int) or p in _FIELD_NAMES)


def _models() -> list[type[BaseModel]]:
    return [
        Scenario,
        Vehicle,
        Controller,
        Grid,
        Case,
        Obstacle,
        Noise,
        Plant,
        MujocoParams,
        WaypointSwitch,
        Stop,
        Thresholds,
        RegressionTolerances,
        Tolerance,
        RosOptions,
    ]


_FIELD_NAMES = {name for model in _models() for name in model.model_fields}


def _allowed_keys(parent: tuple) -> list[str]:
    model: type[BaseModel] = Scenario
    for part in parent:
        if isinstance(part, int):
            continue
        annotation = model.model_fields[part].annotation
        candidates = [m for m in _models() if m.__name__ in repr(annotation)]
        if not candidates:
            return []
        model = candidates[0]
    return sorted(model.model_fields)


def _geometry_problems(scenario: Scenario) -> list[tuple[tuple, str]]:
    """Poses the vehicle body cannot occupy: a start or target overlapping an obstacle."""
    problems = []
    radius = scenario.vehicle.radius_m
    key = "targets" if scenario.targets is not None else "waypoints"
    poses = [(("start",), scenario.start)] + [((key, i), t) for i, t in enumerate(getattr(scenario, key))]
    obstacle_lists = [(("obstacles",), scenario.obstacles)] + [
        (("grid", "cases", i, "obstacles"), case.obstacles or [])
        for i, case in enumerate(scenario.grid.cases)
    ]
    for where, obstacles in obstacle_lists:
        problems += _overlaps(where, obstacles, poses, radius)
    return problems


def _overlaps(where: tuple, obstacles: list[Obstacle], poses, radius: float) -> list[tuple[tuple, str]]:
    problems = []
    for j, obstacle in enumerate(obstacles):
        reach = radius + obstacle.diameter_m / 2
        for path, pose in poses:
            distance = math.hypot(pose[0] - obstacle.x, pose[1] - obstacle.y)
            if distance < reach:
                problems.append(
                    (
                        where + (j,),
                        f"obstacle at ({obstacle.x}, {obstacle.y}) overlaps the vehicle at "
                        f"{format_path(path)} ({distance:.3f} m apart, expected at least {reach:.3f} m)",
                    )
                )
    return problems


def _plant_problems(scenario: Scenario) -> list[tuple[tuple, str]]:
    """A MuJoCo vehicle that does not fit its footprint, or a dt its physics step cannot divide."""
    if scenario.plant.type != "mujoco":
        return []
    params, problems = scenario.plant.mujoco, []
    where = ("plant", "mujoco")
    if params.track_m + params.wheel_width_m > scenario.vehicle.diameter_m:
        problems.append(
            (
                where + ("track_m",),
                f"the wheels ({params.track_m} m track + {params.wheel_width_m} m wheel width) stick out of "
                f"the vehicle's {scenario.vehicle.diameter_m} m footprint",
            )
        )
    if params.caster_radius_m >= params.wheel_radius_m:
        problems.append((where + ("caster_radius_m",), "expected a caster smaller than the wheels"))
    for index, case in enumerate(scenario.grid.all_cases()):
        steps = case.dt_s / params.timestep_s
        if abs(steps - round(steps)) > 1e-6 * steps:
            problems.append(
                (
                    where + ("timestep_s",),
                    f"the physics step {params.timestep_s} s does not divide dt {case.dt_s} s "
                    f"(grid case {index})",
                )
            )
            break
    return problems
