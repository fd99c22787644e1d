"""Run specs: one frozen, hashable RunSpec per closed loop, its content-hash ids, and the
expansion of a Scenario into them.

A `RunSpec` holds every field that changes the outcome of a run; `run_id` is a content hash of
them (a changed spec is a new run), `case_id` a hash of the task without the controller (the
regression gate and `compare` set two controllers side by side by it).
"""

from __future__ import annotations

import functools
import hashlib
import math
from collections.abc import Callable, Iterator, Mapping
from typing import Annotated, Any, Literal, NamedTuple

import numpy as np
from pydantic import Field, PrivateAttr, ValidationError

from .. import solver_stack
from ..architecture import PACKAGE_DIR, c_sources
from ..errors import SeaterBenchError
from .actuator_schema import Actuator, actuator_count, actuator_variants, first_actuator
from .guidance import guide_waypoints
from .loop_schema import LoopOptions
from .moving_sweep import variant_count, variants
from .named_axes import AxisLabels, axis_labels, first_variant
from .named_axes import variant_count as named_variant_count
from .named_axes import variants as named_variants
from .reference_paths import model_delay
from .schema import (
    Case,
    Controller,
    Frozen,
    Obstacle,
    Plant,
    Pose,
    PositiveFloat,
    RosOptions,
    Scenario,
    Stop,
    Thresholds,
    Vehicle,
    WaypointSwitch,
)
from .sensing_schema import Sensing, sensing_variants
from .world_config import WorldInfo
from .worlds import world_for_run

# Bump when a change to the simulation changes results for the same spec: it is part of run_id,
# so cached results from an older model are never reused as if they were current.
# 4: run ids hash every field of the spec as it is, defaults included, and what computes it
# (the CasADi version, the DAQP check); no field is left out to keep older ids.
# 5: plant.actuator, controller.model_actuator and ros.cmd_vel_type in the spec; the exact
# shortest path (L*, SPL, world difficulty), BARN's own barn_score, the non_finite verdict.
# (world.sensing, in a world run's WorldInfo, changes the ids of world runs alone: no bump.)
MODEL_VERSION = "5"

# Scenario fields that describe the study, not one run (the grid, targets and seeds are spread
# over the runs; the rest labels or configures the gate).
_STUDY_FIELDS = {
    "name",
    "description",
    "paper_table",
    "grid",
    "targets",
    "noise",
    "waypoints",
    "regression",
    "world",
    "search",
    "loop",  # its axes are spread over the runs, one LoopOptions each
    "store",  # what a sweep keeps of the runs, not what a run is
    "controllers",  # named axes: each variant's block is its `controller` (named_axes.py)
    "vehicles",
    "path",  # compiled into start and waypoints (and a delay model into controller.model_actuator)
}


@functools.cache
def compiled_sources_hash() -> str:
    """SHA-256 (16 hex digits) over the package's C sources and headers, as installed here."""
    digest = hashlib.sha256()
    for path in c_sources():
        digest.update(path.relative_to(PACKAGE_DIR).as_posix().encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()[:16]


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
    seed: Annotated[int, Field(ge=0)]
    plant: Plant
    stop: Stop
    thresholds: Thresholds
    model_version: str = MODEL_VERSION
    # Waypoint runs: the path start -> waypoints[0] -> ...; `target` is the last waypoint.
    waypoints: tuple[Pose, ...] = ()
    waypoint_switch: WaypointSwitch = Field(default_factory=WaypointSwitch)
    transport: Literal["inprocess", "ros", "ros2"] = "inprocess"
    ros: RosOptions = Field(default_factory=RosOptions)
    # A run on a generated world: which one and its difficulty (its discs are `obstacles`).
    world: WorldInfo | None = None
    # Delays, odometry rate and plant mismatch (scenario/loop_schema.py); default: today's loop.
    loop: LoopOptions = Field(default_factory=LoopOptions)
    # run_id and case_id once computed (_cached_id). A copy starts without them (model_copy).
    _run_id: str | None = PrivateAttr(None)
    _case_id: str | None = PrivateAttr(None)

    def __eq__(self, other: object) -> bool:
        # What a spec is: its fields; ids computed or not (the private cache) make no difference.
        if not isinstance(other, RunSpec):
            return NotImplemented
        return self.__dict__ == other.__dict__

    def __hash__(self) -> int:
        return hash(self.model_dump_json())

    def model_copy(self, *, update: Mapping[str, Any] | None = None, deep: bool = False) -> RunSpec:
        copy = super().model_copy(update=update, deep=deep)
        copy._run_id = copy._case_id = None
        return copy

    @property
    def run_id(self) -> str:
        """Hash of every field but the label (id_content) and of what computes the run
        (implementation_key): a changed spec, or another CasADi, is a new run."""
        return self._cached_id("_run_id", lambda: self.id_content() + "\0" + implementation_key(self))

    @property
    def case_id(self) -> str:
        """Hash of the task alone (every field but the label and the controller): the regression
        gate and `compare` pair a run with another controller's on the same task by it."""
        return self._cached_id("_case_id", self.case_id_content)

    def _cached_id(self, name: str, content: Callable[[], str]) -> str:
        # Cached: a sweep asks for a run's id several times, and each costs a JSON dump (16 us
        # for a spec of table1-fast). Through __pydantic_private__: a private attribute's own
        # lookup is 10x slower.
        private = self.__pydantic_private__
        found = private.get(name) if private else None
        if found is None:
            found = _sha16(content())
            setattr(self, name, found)
        return found

    def id_content(self) -> str:
        """The canonical JSON of the spec that run_id hashes: every field but the label, in the
        schema's order, as pydantic serialises it (the same floats give the same text)."""
        return self.model_dump_json(exclude={"scenario"})

    def case_id_content(self) -> str:
        return self.model_dump_json(exclude={"scenario", "controller"})

    @property
    def is_waypoint_run(self) -> bool:
        return bool(self.waypoints)

    @property
    def max_steps(self) -> int:
        # round() first so that 10 / 0.1 = 99.999... still gives 100 steps.
        return math.ceil(round(self.stop.max_time_s / self.dt_s, 9))

    @property
    def keep_out_radii_m(self) -> tuple[float, ...]:
        """Centre-to-centre distance the controller must keep from each obstacle."""
        return tuple(self.vehicle.radius_m + o.diameter_m / 2 + self.safety_margin_m for o in self.obstacles)


def _sha16(content: str) -> str:
    return hashlib.sha256(content.encode()).hexdigest()[:16]


def implementation_key(spec: RunSpec) -> str:
    """What computes a run beyond its fields, as run_id hashes it: for the NMPC, the CasADi
    version (its solvers and code generation); with jit, the package's C sources and whether
    CasADi's DAQP is the verified one (else the compiled RTI falls back to the daqp plugin: a
    result computed on the fallback is never reused by a verified install). Baselines are numpy;
    a plugin's source hash is in its params (plugin_loader)."""
    if spec.controller.kind != "nmpc":
        return ""
    casadi, daqp_verified = solver_stack.stack_identity()
    key = f"casadi {casadi}"
    if spec.controller.jit:
        key += f"; c {compiled_sources_hash()}; daqp {'verified' if daqp_verified else 'unverified'}"
    return key


def count_runs(scenario: Scenario) -> int:
    """How many runs expand() gives, without building them (the named axes too)."""
    worlds = len(scenario.grid.world_list()) * len(_sensings(scenario)) if scenario.world is not None else 1
    cases = scenario.grid.case_count() * scenario.loop.count() * actuator_count(scenario.plant.actuator)
    per_variant = variant_count(scenario) * cases * worlds * len(scenario.goals) * scenario.noise.seed_count()
    return named_variant_count(scenario) * per_variant


def run_labels(scenario: Scenario) -> AxisLabels | None:
    """The runs.csv labels of a study's runs by their place in the expansion (`controller_name`,
    `vehicle_name`), or None for a study without named axes."""
    return axis_labels(scenario, count_runs(scenario) // named_variant_count(scenario))


def iter_specs(scenario: Scenario) -> Iterator[RunSpec]:
    """Every closed loop of the study, lazily: worlds x cases x targets x seeds, in that order
    (a world outermost: each is built once, however many worlds the cache holds)."""
    return (planned.build() for planned in iter_planned(scenario))


class PlannedRun(NamedTuple):
    """A run of a study before its spec is built: its id, and how to build the spec. A sweep
    looks the id up in the results store and builds only the specs it will run."""

    run_id: str
    build: Callable[[], RunSpec]
    case_id: Callable[[], str]  # the built spec's, without building it


def iter_planned(scenario: Scenario) -> Iterator[PlannedRun]:
    """iter_planned_one over each variant of the named axes (named_axes.py: vehicle, then
    controller) and, inside each, of the moving-obstacle axes (moving_sweep.py)."""
    for _, named in named_variants(scenario):
        for variant in variants(named):
            yield from iter_planned_one(variant)


def iter_planned_one(scenario: Scenario) -> Iterator[PlannedRun]:
    """iter_specs' runs as PlannedRuns, in the same order.

    Without a world, one spec per case is built and validated, and each run is a copy of it with
    its target and seed: values the scenario's own schema has validated, so the copy needs no
    second validation (model_copy: 5.6 us a run against 99 us for model_validate, on table1-fast;
    at 10^5 runs that is 0.6 s against 10 s of a sweep's start-up). A world may draw its own
    start and goal, so each run on a world is built whole."""
    goals = scenario.goals
    seeds = scenario.noise.seeds
    seed_values = range(seeds) if isinstance(seeds, int) else seeds
    cases = scenario.grid.all_cases()
    worlds = scenario.grid.world_list() if scenario.world is not None else [None]
    sensings = _sensings(scenario)
    # world.sensing's axis inside the world's: each world is built once for all its sensings
    for world, sensing in ((world, sensing) for world in worlds for sensing in sensings):
        # The loop's axes outside the actuator's, outside the cases; each streamed, as the runs
        # are (itertools.product would hold every combination of the loop's axes at once).
        for loop, actuator, case in _streamed_product(scenario, cases):
            template = None
            for index, goal in enumerate(goals):
                for seed in seed_values:
                    if world is not None:
                        spec = run_spec(
                            scenario,
                            case.dt_s,
                            case.horizon,
                            index,
                            seed,
                            case.obstacles,
                            world,
                            loop,
                            actuator,
                            sensing,
                        )
                    else:
                        if template is None:
                            template = run_spec(
                                scenario,
                                case.dt_s,
                                case.horizon,
                                0,
                                seed,
                                case.obstacles,
                                loop=loop,
                                actuator=actuator,
                            )
                        spec = template.model_copy(
                            update={"target_index": index, "target": goal, "seed": seed}
                        )
                    yield PlannedRun(
                        spec.run_id, functools.partial(_same, spec), functools.partial(_case_id_of, spec)
                    )


def _streamed_product(scenario: Scenario, cases: list[Case]) -> Iterator[tuple]:
    for loop in scenario.loop.variants():
        for actuator in actuator_variants(scenario.plant.actuator):
            for case in cases:
                yield loop, actuator, case


def _sensings(scenario: Scenario) -> list[Sensing | None]:
    """The blocks of world.sensing's axis; [None] without a world (a run of listed obstacles)."""
    return [None] if scenario.world is None else list(sensing_variants(scenario.world.sensing))


def _same(spec: RunSpec) -> RunSpec:
    return spec


def _case_id_of(spec: RunSpec) -> str:
    return spec.case_id


def expand(scenario: Scenario) -> list[RunSpec]:
    """Every closed loop of the study as a list (see iter_specs)."""
    return list(iter_specs(scenario))


def run_spec(
    scenario: Scenario,
    dt_s: float,
    horizon: int,
    target_index: int,
    seed: int,
    obstacles: list[Obstacle] | tuple[Obstacle, ...] | None = None,
    world: int | None = None,
    loop: LoopOptions | None = None,
    actuator: Actuator | None = None,
    sensing: Sensing | None = None,
) -> RunSpec:
    """One run of this scenario; dt and N need not be on the grid. `obstacles` replaces the
    scenario's (see Case.obstacles); with a world section, the run is on world `world` (default
    0): its discs, start and goal, seen through `sensing` (one block of world.sensing's axis,
    default the first); `loop` is one combination of the loop's axes (default the
    first); `actuator` one combination of plant.actuator's axes (default the first). A scenario
    with named controllers or vehicles runs its first pair (named_axes.first_variant)."""
    scenario = first_variant(scenario)
    goals = scenario.goals
    if not 0 <= target_index < len(goals):
        raise SeaterBenchError(
            f"target index {target_index} is out of range: the scenario has "
            f"{len(goals)} target(s), numbered from 0"
        )
    common = scenario.model_dump(exclude=_STUDY_FIELDS)
    if actuator is None:
        actuator = first_actuator(scenario.plant.actuator)
    common["plant"]["actuator"] = None if actuator is None else actuator.model_dump()
    fraction = scenario.path.model_delay_fraction if scenario.path is not None else None
    if fraction is not None:
        delays = actuator.axes() if actuator is not None else None
        common["controller"]["model_actuator"] = (
            None if delays is None else model_delay(fraction, delays[0].delay_s, delays[1].delay_s)
        )
    target = goals[target_index]
    waypoints = tuple(scenario.waypoints or ())
    if scenario.world is not None:
        obstacles, world_info, start, target = world_for_run(scenario, world or 0, target_index)
        world_info, waypoints = _guided(scenario, world_info, target, waypoints)
        seen = sensing if sensing is not None else sensing_variants(scenario.world.sensing)[0]
        world_info = world_info.model_copy(update={"sensing": seen})
        common.update(start=start, world=world_info)
    try:
        return RunSpec(
            scenario=scenario.name,
            dt_s=dt_s,
            horizon=horizon,
            target_index=target_index,
            target=target,
            waypoints=waypoints,
            control_noise_rel=scenario.noise.control_rel,
            localisation_sigma_m=scenario.noise.localisation_sigma_m,
            seed=seed,
            loop=loop if loop is not None else scenario.loop.first(),
            **{**common, **({} if obstacles is None else {"obstacles": obstacles})},
        )
    except ValidationError as exc:  # a dt, N or seed given outside the scenario file
        error = exc.errors()[0]
        where = ".".join(str(p) for p in error["loc"])
        raise SeaterBenchError(f"{where}: {error['msg']}, got {error.get('input')!r}") from None


def _guided(
    scenario: Scenario, info: WorldInfo, goal: Pose, waypoints: tuple[Pose, ...]
) -> tuple[WorldInfo, tuple[Pose, ...]]:
    """A world run's record and waypoints under the scenario's `world.guidance`: `waypoints`
    makes the shortest path the run's waypoints (closed_loop follows them as any waypoint run),
    `path` records the lookahead the closed loop's carrot uses."""
    world = scenario.world
    assert world is not None
    guidance: dict[str, object] = {"guidance": world.guidance}
    if world.guidance == "path":
        guidance["lookahead_m"] = world.lookahead_m
    if world.guidance == "waypoints":
        waypoints = guide_waypoints(np.array(info.path), goal, world.waypoint_spacing_m)
    return info.model_copy(update=guidance), waypoints


def first_run_spec(
    scenario: Scenario,
    dt_s: float | None = None,
    horizon: int | None = None,
    target_index: int = 0,
    seed: int | None = None,
) -> RunSpec:
    """One run of the scenario, each of dt, N and seed defaulting to its first grid case / seed."""
    first = scenario.grid.all_cases()[0]
    return run_spec(
        scenario,
        dt_s if dt_s is not None else first.dt_s,
        horizon if horizon is not None else first.horizon,
        target_index,
        seed if seed is not None else scenario.noise.seed_list()[0],
    )
