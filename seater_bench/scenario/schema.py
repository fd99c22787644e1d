"""The scenario file's schema: pydantic models of every key, with its meaning and default.

A scenario YAML describes a study (a grid of dt x N, targets or waypoints, seeds, noise, plant,
thresholds). These models validate it; `spec.expand` turns a Scenario into frozen RunSpecs and
`loading.load_scenario` reads a file with line-precise errors. Nothing here touches CasADi: which
solver plugins this CasADi build has is checked at load time (loading.py).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Literal, Self

from pydantic import (
    Field,
    Strict,
    ValidationInfo,
    create_model,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

from .actuator_schema import actuator_fits
from .controller_schema import QP_SOLVERS, Controller, Vehicle  # noqa: F401 - re-exported
from .loop_schema import LoopSection, loop_fits_plant
from .metric_registry import GATED_METRICS
from .motion import ObstacleMotion, Prediction, any_moving
from .plant_schema import MujocoParams, Plant  # noqa: F401 - re-exported
from .reference_paths import ReferencePath, compile_path
from .schema_base import (  # noqa: F401 - re-exported
    MAX_SPEED_MPS,
    Duration,
    FiniteFloat,
    Frozen,
    Length,
    NonNegativeFloat,
    NonNegativeLength,
    Period,
    Pose,
    PositiveFloat,
    Rate,
    Speed,
    TurnRate,
    sorted_pairs,
)
from .search_schema import Search
from .store_schema import StoreSection
from .vehicle_schema import vehicle_fits
from .world_config import MAX_WORLDS, World

# Bounds that keep one run finite: a horizon of at most MAX_HORIZON steps (the NLP grows with N),
# at most MAX_STEPS control steps per run (stop.max_time_s / dt: this bounds dt from below), and
# at most MAX_RUNS runs per scenario (both checked in loading.py). MAX_RUNS comes from memory:
# a sweep's parent holds about 40 bytes per run at its end (the store's index and the order of
# runs.parquet, docs/results-store.md), so 10^7 runs need about 0.4 GB; the specs themselves are
# expanded lazily and never held.
MAX_HORIZON = 500
MAX_STEPS = 100_000
MAX_RUNS = 10_000_000
Horizon = Annotated[int, Strict(), Field(ge=1, le=MAX_HORIZON)]
# A name of a `controllers:` or `vehicles:` block (named_axes.py): a runs.csv label.
AxisName = Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_][A-Za-z0-9_.+-]*$")]


class Obstacle(ObstacleMotion):
    """A circular obstacle; static, or moving with `velocity` or `path` (motion.py)."""

    x: FiniteFloat
    """Centre x [m]."""
    y: FiniteFloat
    """Centre y [m]."""
    diameter_m: Length
    """Diameter [m]."""


class Case(Frozen):
    """One (dt, N) cell of the grid, optionally with its own obstacles."""

    dt_s: Period
    """Sampling time ΔT [s]."""
    horizon: Horizon
    """Prediction horizon N (steps), between 1 and 500."""
    obstacles: list[Obstacle] | None = None
    """Replaces the scenario's obstacles for this case ([] for none): one small file can mix
    obstacle-free and obstacle cells, as configs/ci.yaml does."""


class Grid(Frozen):
    """Either the full product dt_s x horizon, or an explicit list of cases (or both: union)."""

    dt_s: list[Period] = Field(default_factory=list)
    """Sampling times ΔT [s] of the product grid."""
    horizon: list[Horizon] = Field(default_factory=list)
    """Horizons N of the product grid, each between 1 and 500."""
    cases: list[Case] = Field(default_factory=list)
    """Extra (dt, N) cells beyond the product (duplicates are run once)."""
    world: (
        Annotated[int, Strict(), Field(ge=1, le=MAX_WORLDS)]
        | Annotated[list[Annotated[int, Strict(), Field(ge=0)]], Field(min_length=1, max_length=MAX_WORLDS)]
        | None
    ) = None
    """With a `world:` section: a count n (worlds 0 .. n-1) or a list of distinct world indices;
    every (dt, N) cell runs on every world. Default: world 0 alone."""
    obstacle_speed_mps: list[Speed] = Field(default_factory=list)
    """Sweep axis: every moving obstacle at each of these speeds [m/s] (moving_sweep.py)."""
    obstacle_prediction: list[Prediction] = Field(default_factory=list)
    """Sweep axis: each of these controller.obstacle_prediction modes."""
    controller: list[AxisName] = Field(default_factory=list)
    """Sweep axis: the named blocks of `controllers:` to run (default: all of them)."""
    vehicle: list[AxisName] = Field(default_factory=list)
    """Sweep axis: the named blocks of `vehicles:` to run (default: all of them)."""

    @field_validator("world")
    @classmethod
    def _distinct_worlds(cls, worlds: int | list[int] | None) -> int | list[int] | None:
        if isinstance(worlds, list) and len(set(worlds)) != len(worlds):
            repeated = sorted({w for w in worlds if worlds.count(w) > 1})
            raise ValueError(f"expected distinct world indices ({repeated} given more than once)")
        return worlds

    def world_list(self) -> list[int]:
        """The world indices of the world axis (0 alone without grid.world)."""
        if self.world is None:
            return [0]
        return list(range(self.world)) if isinstance(self.world, int) else list(self.world)

    @field_validator("dt_s", "horizon", "obstacle_speed_mps", "obstacle_prediction", "controller", "vehicle")
    @classmethod
    def _distinct_values(cls, values: list[float]) -> list[float]:
        repeated = sorted({v for v in values if values.count(v) > 1})
        if repeated:
            raise ValueError(f"expected distinct values ({repeated} given more than once)")
        return values

    @model_validator(mode="after")
    def _not_empty(self) -> Self:
        if bool(self.dt_s) != bool(self.horizon):
            raise ValueError("give both dt_s and horizon lists (their product is the grid), or neither")
        if not self.dt_s and not self.cases:
            raise ValueError("the grid is empty: give dt_s and horizon lists, or cases")
        return self

    def case_count(self) -> int:
        """len(all_cases()) without building the product (dt_s and horizon values are distinct)."""
        on_product = {(dt, n) for dt in self.dt_s for n in self.horizon} if len(self.cases) else set()
        extra = {
            case.model_dump_json()
            for case in self.cases
            if case.obstacles is not None or (case.dt_s, case.horizon) not in on_product
        }
        return len(self.dt_s) * len(self.horizon) + len(extra)

    def all_cases(self) -> list[Case]:
        product = [Case(dt_s=dt, horizon=n) for dt in self.dt_s for n in self.horizon]
        unique: dict[str, Case] = {}
        for case in product + list(self.cases):
            unique.setdefault(case.model_dump_json(), case)
        return list(unique.values())


class Noise(Frozen):
    """Control noise u * (1 + control_rel * N(0, 1)); localisation noise N(0, sigma^2) on x, y."""

    control_rel: NonNegativeFloat = 0.0
    """Relative control noise: each applied control is u * (1 + control_rel * N(0, 1))."""
    localisation_sigma_m: NonNegativeLength = 0.0
    """Standard deviation [m] of the noise added to the measured x and y."""
    seeds: Annotated[int, Strict(), Field(ge=1)] | list[Annotated[int, Strict(), Field(ge=0)]] = 1
    """A count n (seeds 0 .. n-1) or a list of distinct seeds; one run per seed."""

    @field_validator("seeds")
    @classmethod
    def _distinct(cls, seeds: int | list[int]) -> int | list[int]:
        if isinstance(seeds, list) and len(set(seeds)) != len(seeds):
            repeated = sorted({s for s in seeds if seeds.count(s) > 1})
            raise ValueError(f"expected distinct seeds ({repeated} given more than once)")
        return seeds

    def seed_count(self) -> int:
        return self.seeds if isinstance(self.seeds, int) else len(self.seeds)

    def seed_list(self) -> list[int]:
        return list(range(self.seeds)) if isinstance(self.seeds, int) else list(self.seeds)


class WaypointSwitch(Frozen):
    """When a waypoint run moves on to the next waypoint (see closed_loop.next_waypoint).

    The current waypoint i (not the last) is passed when the measured pose is within
    `acceptance_radius_m` of it and its heading within `heading_tol_rad`; the last waypoint is the
    goal and uses the `stop` tolerances."""

    acceptance_radius_m: Length = 0.2
    """A waypoint is passed within this distance [m] ..."""
    heading_tol_rad: PositiveFloat = 0.3
    """... and with its heading within this [rad]."""


class Stop(Frozen):
    """The loop stops when the measured pose is within both tolerances, or at max_time_s."""

    max_time_s: Duration = 10.0
    """Simulated time limit [s]; max_time_s / dt may be at most 100000 steps."""
    goal_position_tol_m: Length = 0.05
    """Goal reached within this distance [m] of the target ..."""
    goal_rotation_tol_rad: PositiveFloat = 0.05
    """... and this heading error [rad]."""


class Thresholds(Frozen):
    """Pass/fail rule of one run (see metrics.verdict)."""

    position_error_m: Length = 0.4
    """Pass needs a final position error at most this [m]."""
    rotation_error_rad: PositiveFloat | None = 0.4
    """Pass needs a final rotation error at most this [rad]; null: any heading (a goal region
    of radius position_error_m alone, as BARN's; docs/metrics.md#the-goal-rule)."""
    max_solve_fraction_of_dt: PositiveFloat = 1.0
    """Real time: pass needs the slowest solve below this fraction of dt."""
    require_goal_reached: bool = True
    """Pass needs the goal reached before max_time_s."""
    require_no_collision: bool = True
    """Pass needs a body clearance >= 0 along the whole continuous path."""
    real_time_clock: Literal["cpu", "wall", "replay", "normalised"] = "cpu"
    """Which clock's max solve time the real-time rule tests: `cpu` (default: this thread's CPU
    time over each solver call, so preemption by other programs does not count), `wall` (each
    solver call's wall clock as it ran: the paper's rule), `replay` (the replay_steps slowest
    steps re-solved replay_repeats times each after the run from the same inputs and warm start;
    each step's minimum wall time), `normalised` (CPU time divided by the inflation a probe
    measures during the run, with a marginal band: sim/probe.py). Default chosen with
    benchmarks/realtime_agreement.py; see docs/timing.md."""
    replay_steps: Annotated[int, Field(ge=0, le=100)] = 5
    """How many of a run's slowest steps (by wall clock) are re-solved after it (replay clock)."""
    replay_repeats: Annotated[int, Field(ge=1, le=100)] = 3
    """How often each of those steps is re-solved; its minimum time counts."""


class Tolerance(Frozen):
    """A change of |current - baseline| <= abs + rel * |baseline| counts as unchanged."""

    abs: NonNegativeFloat = 0.0
    """Absolute part of the tolerance, in the metric's unit."""
    rel: NonNegativeFloat = 0.0
    """Relative part, a fraction of |baseline|."""


# Per-metric tolerances of the regression gate (`seater-bench check`): one field per gated metric
# of the registry, with its default. `reached` and the pass/fail verdict are compared exactly.
# Defaults: tight enough that a changed weight or obstacle shows, loose enough for another BLAS or
# CPU (IPOPT's own tolerance is 1e-8).
if TYPE_CHECKING:  # what a type checker sees of the generated model

    class RegressionTolerances(Frozen):
        def __getattr__(self, metric: str) -> Tolerance: ...

else:
    RegressionTolerances = create_model(
        "RegressionTolerances",
        __base__=Frozen,
        **{
            metric.name: (Tolerance, Tolerance(abs=metric.tolerance[0], rel=metric.tolerance[1]))
            for metric in GATED_METRICS
        },
    )


class RosOptions(Frozen):
    """How a run over ROS is clocked (used when `transport: ros`; see docs/ros.md).

    mode `lockstep`: the simulator node publishes /clock and the odometry of period k, then waits
    for that period's cmd_vel before it advances the plant by dt, so a run reproduces the
    in-process run of the same spec. mode `realtime`: wall-clock time; the simulator integrates
    the last cmd_vel at `odom_rate_hz` and the controller's ROS timer fires every dt, whatever the
    odometry is doing (a real robot's graph).
    """

    mode: Literal["lockstep", "realtime"] = "lockstep"
    """`lockstep` (reproduces the in-process run) or `realtime` (wall clock, as on a robot)."""
    odom_rate_hz: Rate = 50.0
    """Realtime: rate of odom, ground truth, wheel odometry and the odom -> base_link TF [Hz]."""
    watchdog_s: Duration = 0.5
    """No cmd_vel for this long: the simulator stops the vehicle [s] (realtime: must exceed dt)."""
    lockstep_timeout_s: Duration = 30.0
    """Lockstep: wall-clock time the simulator waits for one period's cmd_vel before it gives up [s]."""
    cmd_vel_type: Literal["twist", "twist_stamped"] = "twist"
    """ROS 2: cmd_vel as geometry_msgs/Twist (default) or TwistStamped (ROS 1 runs use Twist)."""


class Scenario(Frozen):
    """A study: a grid of dt x N, targets (or one waypoint path), seeds, and what each run is."""

    name: Annotated[str, Field(min_length=1, max_length=100, pattern=r"^[A-Za-z0-9_-][A-Za-z0-9_.-]*$")]
    """Names the results folder results/<name>: letters, digits, '_', '-', '.'; not starting with '.'."""
    description: str = ""
    """Free text, kept in the manifest."""
    paper_table: Literal[1, 2, 3, 4] | None = None
    """The paper's table this study reproduces: `table` puts the paper's numbers beside ours."""
    vehicle: Vehicle = Field(default_factory=Vehicle)
    """Footprint and input limits."""
    controller: Controller = Field(default_factory=Controller)
    """The NMPC (default: the paper's single shooting on IPOPT)."""
    controllers: Annotated[dict[AxisName, Controller], Field(min_length=1)] | None = None
    """Named controller blocks, a sweep axis that grid.controller picks from (docs/scenarios.md):
    instead of `controller`; each run's name is runs.csv's `controller_name`."""
    vehicles: Annotated[dict[AxisName, Vehicle], Field(min_length=1)] | None = None
    """Named vehicle blocks, a sweep axis (grid.vehicle picks): instead of `vehicle`; each run's
    name is runs.csv's `vehicle_name`."""
    grid: Grid
    """The (dt, N) cells to sweep."""
    start: Pose = (0.0, 0.0, 0.0)
    """Start pose (x [m], y [m], theta [rad])."""
    world: World | None = None
    """Generated or imported worlds instead of hand-placed `obstacles` (docs/worlds.md); the
    grid's `world` axis says which."""
    path: ReferencePath | None = None
    """A reference path by kind (Nav2's latency benchmark's), compiled into `start` and
    `waypoints` (docs/nav2-latency.md)."""
    waypoints: Annotated[list[Pose], Field(min_length=1)] | None = None
    """A path of poses; one run per seed follows it and the last is the goal (instead of targets)."""
    waypoint_switch: WaypointSwitch = Field(default_factory=WaypointSwitch)
    """When a waypoint run moves on to the next waypoint."""
    targets: Annotated[list[Pose], Field(min_length=1)] | None = Field(default=None, validate_default=True)
    """Goal poses, one run each (instead of waypoints)."""
    obstacles: list[Obstacle] = Field(default_factory=list)
    """Circular obstacles the controller keeps out of."""
    safety_margin_m: NonNegativeLength = 0.0
    """Added to each keep-out radius (vehicle radius + obstacle radius) [m]."""
    noise: Noise = Field(default_factory=Noise)
    """Control and localisation noise, and the seeds."""
    plant: Plant = Field(default_factory=Plant)
    """What the controller drives."""
    stop: Stop = Field(default_factory=Stop)
    """When a run stops."""
    thresholds: Thresholds = Field(default_factory=Thresholds)
    """The pass/fail rule of a run."""
    regression: RegressionTolerances = Field(default_factory=RegressionTolerances)
    """Per-metric tolerances of the regression gate."""
    transport: Literal["inprocess", "ros", "ros2"] = "inprocess"
    """`ros`: each run on its own rosmaster, simulator and controller as ROS 1 nodes; `ros2`: on
    its own ROS 2 domain, the nodes in rclpy (`make ros2-deps`; docs/ros.md)."""
    ros: RosOptions = Field(default_factory=RosOptions)
    """How a run over ROS (1 or 2) is clocked (used when transport is ros or ros2)."""
    search: Search | None = None
    """What `seater-bench recommend` searches over and for (docs/recommend.md); sweeps ignore it."""
    loop: LoopSection = Field(default_factory=LoopSection)
    """Between controller and robot: compute and actuation delay, odometry rate, mismatch (docs/delay.md)."""
    store: StoreSection = Field(default_factory=StoreSection)
    """What a sweep keeps of each run: metrics always, trajectories by `trajectories` (a property of
    the study, not of a run: it changes no run id)."""

    _compiled_path = model_validator(mode="before")(
        lambda data: compile_path(data) if isinstance(data, dict) else data
    )

    @field_validator("targets")
    @classmethod
    def _targets_or_waypoints(cls, targets: list[Pose] | None, info: ValidationInfo) -> list[Pose] | None:
        waypoints = info.data.get("waypoints")
        world = info.data.get("world")
        own_endpoints = world is not None and world.endpoints.mode != "fixed"
        if world is not None and own_endpoints and (targets is not None or waypoints is not None):
            raise ValueError(
                f"world.endpoints.mode {world.endpoints.mode} draws the goal of each world: "
                "leave out targets and waypoints"
            )
        if targets is None and waypoints is None and "waypoints" in info.data and not own_endpoints:
            raise PydanticCustomError("missing", "Field required")
        if targets is not None and waypoints is not None:
            raise ValueError("give either targets or waypoints, not both")
        return targets

    @model_validator(mode="after")
    def _world_or_obstacles(self) -> Self:
        if self.world is not None and (self.obstacles or any(c.obstacles for c in self.grid.cases)):
            raise ValueError("give either obstacles or world, not both")
        if self.world is None and self.grid.world is not None:
            raise ValueError("grid.world needs a world section")
        if self.world is not None and self.waypoints is not None and self.world.guidance != "none":
            # Both would be the run's waypoints: the guide would silently replace the scenario's.
            raise ValueError(
                f"world.guidance {self.world.guidance} makes the world's path the run's guide: "
                "leave out waypoints or set world.guidance: none"
            )
        loop_fits_plant(self.loop, self.plant.type)
        self._actuator_fits()
        self._moving_fits_transport()
        for vehicle in [self.vehicle, *(self.vehicles or {}).values()]:
            vehicle_fits(vehicle, self.plant.type, self.transport)
        return self

    def _moving_fits_transport(self) -> None:
        cases = [o for c in self.grid.cases for o in (c.obstacles or ())]
        moving = any_moving([*self.obstacles, *cases]) or (
            self.world is not None and self.world.moving_discs is not None
        )
        if moving and self.transport != "inprocess" and self.ros.mode != "lockstep":
            # Their motion is a function of sim time; realtime stamps are wall-clock time.
            raise ValueError(f"moving obstacles over transport {self.transport} need ros.mode lockstep")

    def _actuator_fits(self) -> None:
        v_range = max(abs(self.vehicle.v_min_mps), self.vehicle.v_max_mps)
        actuator_fits(self.plant.actuator, v_range, self.vehicle.omega_max_radps, "plant.actuator")
        model = self.controller.model_actuator
        actuator_fits(model, v_range, self.vehicle.omega_max_radps, "controller.model_actuator")
        if self.plant.actuator is not None and self.plant.type != "kinematic":
            raise ValueError(
                "plant.actuator needs plant type kinematic (MuJoCo's wheel servos, kv and torque "
                "limit, are its actuator, and it steps in whole physics steps)"
            )
        if self.plant.actuator is not None and self.transport != "inprocess":
            raise ValueError("plant.actuator needs transport inprocess (the ROS simulator has none)")

    @property
    def goals(self) -> list[Pose]:
        """The targets, or for a waypoint scenario its one goal: the last waypoint. A world that
        draws its own endpoints has one goal per world, drawn with it (here: the start, a
        placeholder that spec.run_spec replaces)."""
        if self.targets is not None:
            return list(self.targets)
        # The validator guarantees waypoints when there are no targets, unless a world draws goals.
        return [self.waypoints[-1]] if self.waypoints is not None else [self.start]
