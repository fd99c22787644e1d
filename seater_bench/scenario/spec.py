"""Run specs: one frozen, hashable RunSpec per closed loop, its content-hash ids, and the
expansion of a Scenario into them.

A `RunSpec` holds every field that changes the outcome of a run; `run_id` is a content hash of
them (a changed spec is a new run), `case_id` a hash of the task without the controller (the
regression gate and `compare` set two controllers side by side by it).
"""

from __future__ import annotations

import functools
import hashlib
import itertools
import math
from collections.abc import Callable, Iterator, Mapping
from typing import Annotated, Any, Literal, NamedTuple

import numpy as np
from pydantic import Field, PrivateAttr, TypeAdapter, ValidationError

from ..architecture import PACKAGE_DIR, c_sources
from ..errors import SeaterBenchError
from .guidance import guide_waypoints
from .loop_schema import LoopOptions
from .moving_sweep import variant_count, variants
from .schema import (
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
from .vehicle_schema import BICYCLE_DEFAULTS
from .world_config import WorldInfo
from .worlds import world_for_run

# Bump when a change to the simulation changes results for the same spec: it is part of run_id,
# so cached results from an older model are never reused as if they were current.
# 3: run ids hash every field of the spec (and the C sources under jit), with no exceptions
# kept for ids of older versions.
MODEL_VERSION = "3"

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
}

# Fields added to RunSpec (or its parts) since MODEL_VERSION 3, by path, with the default that
# means "not used". The ids leave such a field out while it holds that default, so a scenario
# that does not use it keeps the run ids, and the cached results, it had before the field came.
HASH_NEUTRAL_DEFAULTS: dict[tuple[str, ...], object] = {
    ("controller", "max_obstacles"): None,
    ("controller", "kind"): "nmpc",
    ("controller", "params"): None,
    ("world",): None,
    ("controller", "obstacle_prediction"): "constant_velocity",
    ("loop",): LoopOptions(),
    **{("vehicle", name): value for name, value in BICYCLE_DEFAULTS.items()},
}


def _hash_exclusions(spec: Frozen, always: set[str]) -> dict:
    """The pydantic `exclude` of an id: `always`, and every hash-neutral field at its default."""
    exclude: dict = {name: True for name in always}
    for path, default in HASH_NEUTRAL_DEFAULTS.items():
        value: object = spec
        for name in path:
            value = getattr(value, name, default)
        if value == default and path[0] not in always:
            *parents, leaf = path
            node = exclude
            for name in parents:
                node = node.setdefault(name, {})
            node[leaf] = True
    return exclude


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
    transport: Literal["inprocess", "ros"] = "inprocess"
    ros: RosOptions = Field(default_factory=RosOptions)
    # A run on a generated world: which one and its difficulty (its discs are `obstacles`).
    world: WorldInfo | None = None
    # Delays, odometry rate and plant mismatch (scenario/loop_schema.py); default: today's loop.
    loop: LoopOptions = Field(default_factory=LoopOptions)
    # (run_id, case_id) once computed: a sweep asks for them many times, and at 10^5 runs the
    # JSON dump behind each would cost seconds. A copy starts without them (model_copy).
    _ids: tuple[str, str] | None = PrivateAttr(None)

    def __eq__(self, other: object) -> bool:
        # What a spec is: its fields; ids computed or not (the private cache) make no difference.
        if not isinstance(other, RunSpec):
            return NotImplemented
        return self.__dict__ == other.__dict__

    def __hash__(self) -> int:
        return hash(self.model_dump_json())

    def model_copy(self, *, update: Mapping[str, Any] | None = None, deep: bool = False) -> RunSpec:
        copy = super().model_copy(update=update, deep=deep)
        copy._ids = None
        return copy

    @property
    def run_id(self) -> str:
        """Hash of every field but the label; with jit, of the compiled C sources too (a change to
        them recomputes the runs they decide instead of reusing them)."""
        return self._both_ids()[0]

    def _both_ids(self) -> tuple[str, str]:
        # Through __pydantic_private__: a private attribute's own lookup is 10x slower.
        private = self.__pydantic_private__ or {}
        ids = private.get("_ids")
        if ids is None:
            ids = self._ids = (_id_of(self, self.id_content()), self.case_id_uncached())
        return ids

    def id_content(self) -> str:
        """The JSON that run_id hashes (before the C sources' hash, under jit)."""
        return self.model_dump_json(exclude=_hash_exclusions(self, {"scenario"}))

    @property
    def is_waypoint_run(self) -> bool:
        return bool(self.waypoints)

    @property
    def case_id(self) -> str:
        """Hash of the task alone (everything but the controller): the regression gate matches a
        run with its baseline by this, so a changed controller is compared, a changed task is not."""
        return self._both_ids()[1]

    def case_id_uncached(self) -> str:
        return _sha16(self.case_id_content())

    def case_id_content(self) -> str:
        return self.model_dump_json(exclude=_hash_exclusions(self, {"scenario", "controller"}))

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


def _id_of(spec: RunSpec, content: str) -> str:
    return _sha16(content + compiled_sources_hash() if spec.controller.jit else content)


def count_runs(scenario: Scenario) -> int:
    """How many runs expand() gives, without building them."""
    worlds = len(scenario.grid.world_list()) if scenario.world is not None else 1
    cases = scenario.grid.case_count() * scenario.loop.count()
    return variant_count(scenario) * cases * worlds * len(scenario.goals) * scenario.noise.seed_count()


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
    """iter_planned_one over each variant of the moving-obstacle axes (moving_sweep.py)."""
    for variant in variants(scenario):
        yield from iter_planned_one(variant)


def iter_planned_one(scenario: Scenario) -> Iterator[PlannedRun]:
    """iter_specs' runs as PlannedRuns, in the same order.

    Without a world, one spec per case is built and validated; each run's id is hashed from that
    spec's JSON with its target and seed spliced in, and its spec, when built, is a copy of that
    one with them (valid by the scenario's own validation): a run costs a few microseconds
    until it is built (tests check that the specs and ids equal those of run_spec). A world may
    draw its own start and goal, so each run on a world is built whole, at once."""
    goals = scenario.goals
    seeds = scenario.noise.seeds
    seed_values = range(seeds) if isinstance(seeds, int) else seeds
    loops = scenario.loop.variants()  # the loop's axes, outside the cases
    if scenario.world is not None:
        for world in scenario.grid.world_list():
            for loop, case in itertools.product(loops, scenario.grid.all_cases()):
                for index in range(len(goals)):
                    for seed in seed_values:
                        spec = run_spec(
                            scenario, case.dt_s, case.horizon, index, seed, case.obstacles, world, loop
                        )
                        same = functools.partial(_same, spec)
                        yield PlannedRun(spec.run_id, same, functools.partial(_case_id_of, spec))
        return
    for loop, case in itertools.product(loops, scenario.grid.all_cases()):
        template = run_spec(scenario, case.dt_s, case.horizon, 0, _SEED_MARK, case.obstacles, loop=loop)
        splice = _IdSplicer(template.model_copy(update={"target_index": _INDEX_MARK, "target": _POSE_MARK}))
        for index, goal in enumerate(goals):
            for seed in seed_values:
                run_id = splice.run_id(index, goal, seed)
                build = functools.partial(_copy_of, template, splice, index, goal, seed, run_id)
                yield PlannedRun(run_id, build, functools.partial(splice.case_id, index, goal, seed))


def _same(spec: RunSpec) -> RunSpec:
    return spec


def _case_id_of(spec: RunSpec) -> str:
    return spec.case_id


def _copy_of(
    template: RunSpec, splice: _IdSplicer, index: int, goal: tuple, seed: int, run_id: str
) -> RunSpec:
    # What model_copy(update=...) does, minus its checks (this is a sweep's hot loop).
    spec = template.__copy__()
    spec.__dict__.update(target_index=index, target=goal, seed=seed)
    spec.__pydantic_private__ = {"_ids": (run_id, splice.case_id(index, goal, seed))}
    return spec


# Values no scenario uses, placed in a case's template spec to find where its JSON holds them.
_INDEX_MARK, _SEED_MARK = 987654321987, 987654321989
_POSE_MARK = (987654321991.0, 987654321993.0, 987654321995.0)


class _IdSplicer:
    """run_id and case_id of copies of one template spec that differ in target and seed only:
    the template's JSON, cut at the marked values, with each copy's values put in their place."""

    def __init__(self, template: RunSpec):
        self.run_parts = self._cut(template.id_content())
        self.case_parts = self._cut(template.case_id_content())
        self.pose_json: dict[tuple, str] = {}
        self.c_sources = compiled_sources_hash() if template.controller.jit else ""

    @staticmethod
    def _cut(content: str) -> list[str]:
        pieces = [content]
        for mark in (str(_INDEX_MARK), _pose_json(_POSE_MARK), str(_SEED_MARK)):
            *head, last = pieces
            found = last.split(mark)
            if len(found) != 2:
                raise AssertionError(f"run id template: {mark} found {len(found) - 1} times")
            pieces = [*head, *found]
        return pieces

    def _join(self, parts: list[str], index: int, goal: tuple, seed: int) -> str:
        pose = self.pose_json.get(goal) or self.pose_json.setdefault(goal, _pose_json(goal))
        values = (str(index), pose, str(seed))
        return parts[0] + "".join(v + p for v, p in zip(values, parts[1:], strict=True))

    def run_id(self, index: int, goal: tuple, seed: int) -> str:
        content = self._join(self.run_parts, index, goal, seed)
        return _sha16(content + self.c_sources if self.c_sources else content)

    def case_id(self, index: int, goal: tuple, seed: int) -> str:
        return _sha16(self._join(self.case_parts, index, goal, seed))


@functools.cache
def _pose_adapter() -> TypeAdapter:
    return TypeAdapter(Pose)


def _pose_json(pose: tuple) -> str:
    # The serializer model_dump_json uses for a Pose field: the same text for the same floats.
    return _pose_adapter().dump_json(pose).decode()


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
) -> RunSpec:
    """One run of this scenario; dt and N need not be on the grid. `obstacles` replaces the
    scenario's (see Case.obstacles); with a world section, the run is on world `world` (default
    0): its discs, start and goal; `loop` is one combination of the loop's axes (default the
    first)."""
    goals = scenario.goals
    if not 0 <= target_index < len(goals):
        raise SeaterBenchError(
            f"target index {target_index} is out of range: the scenario has "
            f"{len(goals)} target(s), numbered from 0"
        )
    common = scenario.model_dump(exclude=_STUDY_FIELDS)
    target = goals[target_index]
    waypoints = tuple(scenario.waypoints or ())
    if scenario.world is not None:
        obstacles, world_info, start, target = world_for_run(scenario, world or 0, target_index)
        world_info, waypoints = _guided(scenario, world_info, target, waypoints)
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
