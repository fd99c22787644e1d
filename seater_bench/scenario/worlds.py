"""Worlds: the build of world i of a scenario's `world:` section: drawn by its generator
(generators.py), checked solvable by its exact shortest path among the obstacles grown by the
robot (shortest_path.py), redrawn from the next sub-seed if not, and scored (docs/worlds.md).

Every world ends as disc obstacles (schema.Obstacle), so the controller and the simulation see a
world as they see hand-placed obstacles. World i, redraw r is drawn from
numpy.random.default_rng(SeedSequence([world.seed, i, r])): the same on any worker and any day.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, TypeVar

import numpy as np

from ..errors import SeaterBenchError
from .crossing_discs import crossing_discs
from .difficulty import difficulty
from .generators import FIXED_WORLDS, GENERATORS, Layout, crowding_key, draw_endpoints
from .geometry import TOLERANCE_M
from .guidance import with_room
from .occupancy import Grid, OccupancyMap, rasterise, resample, run_lengths
from .schema_base import Pose
from .shortest_path import Obstacles, ShortestPath, disc_obstacles, map_obstacles, shortest_path
from .world_config import MAX_WORLD_CELLS, BarnDataset, DiscList, MapCells, MapWorld, World, WorldInfo

if TYPE_CHECKING:
    from .schema import Obstacle, Scenario

T = TypeVar("T")
PATH_SPACING_M = 0.25
# The recorded (guide) path keeps this much room beyond the controller's keep-out where the world
# has it: on the keep-out boundary itself a noisy robot stalls at a corner (docs/worlds.md#guidance).
GUIDE_ROOM_M = 0.1
_DIGITS = 6  # recorded coordinates are rounded to a micrometre: short records, same bits anywhere


class WorldError(SeaterBenchError):
    """A world that cannot be built; `key` is the scenario key that decides it (a YAML path)."""

    def __init__(self, key: tuple, message: str) -> None:
        super().__init__(message)
        self.key = key


@dataclass(frozen=True)
class BuiltWorld:
    """World i as the runs use it: its discs, start, goals, and one WorldInfo per goal."""

    obstacles: tuple[Obstacle, ...]
    start: Pose
    goals: tuple[Pose, ...]
    infos: tuple[WorldInfo, ...]
    rectangle: tuple[float, float, float, float]
    inflation_m: float


# --- building world i ----------------------------------------------------------------------------


def _grid_of(rectangle: tuple[float, float, float, float], cell_m: float) -> Grid:
    x0, y0, width, height = rectangle
    rows, cols = max(1, math.ceil(height / cell_m - 1e-9)), max(1, math.ceil(width / cell_m - 1e-9))
    if rows * cols > MAX_WORLD_CELLS:
        raise WorldError(
            ("world", "cell_m"),
            f"a {width:g} x {height:g} m world at {cell_m:g} m cells is {rows * cols} cells; expected at "
            f"most {MAX_WORLD_CELLS} (a larger cell_m)",
        )
    return Grid(x0, y0, cell_m, rows, cols)


def _surely_cut(grid: Grid, layout: Layout, inflation_m: float, start: Pose, goals: tuple) -> int | None:
    """The first goal of a disc world that no path reaches from `start`, told on the grid alone
    (None: maybe reachable, the exact search decides). Only the cells wholly inside one inflated
    disc count as blocked (the disc shrunk by the cell's half diagonal and the search's
    tolerance), so every free point lies in an unblocked cell and a path's cells are 8-connected:
    start and goal in different 8-connected parts of the unblocked cells have no path between
    them (shortest_path would search its whole tangent graph to say so: seconds in a crowded
    world)."""
    from scipy import ndimage

    if layout.cells is not None or len(layout.discs) == 0:
        return None
    shrunk = layout.discs[:, 2] + inflation_m - TOLERANCE_M - grid.cell_m * math.sqrt(0.5) - 1e-9
    inner = np.column_stack((layout.discs[:, :2], shrunk))[shrunk > 0]
    labels, _ = ndimage.label(~rasterise(grid, inner), structure=np.ones((3, 3), dtype=bool))

    def part(pose: Pose) -> int:
        row, col = grid.cell_of(pose[0], pose[1])
        return int(labels[min(max(row, 0), grid.rows - 1), min(max(col, 0), grid.cols - 1)])

    home = part(start)
    return next((i for i, goal in enumerate(goals) if part(goal) != home), None)


def _free_point(obstacles: Obstacles, point: np.ndarray) -> bool:
    return not obstacles.blocked_point(point)


def path_obstacles(layout: Layout, inflation_m: float) -> Obstacles:
    """What a world's shortest path avoids: its discs grown by `inflation_m` inside its rectangle;
    a map world: its occupied cells grown by it (shortest_path.py)."""
    if layout.cells is not None:
        cells = layout.cells
        return _map_obstacles(cells.occupied, cells.resolution_m, cells.origin, inflation_m)
    x0, y0, width, height = layout.rectangle
    return disc_obstacles(layout.discs, inflation_m, (x0, y0, x0 + width, y0 + height))


def _map_obstacles(occupied: np.ndarray, resolution_m: float, origin: tuple, inflation_m: float) -> Obstacles:
    return _per_map(
        occupied,
        ("obstacles", inflation_m),
        lambda: map_obstacles(occupied, resolution_m, origin, inflation_m),
    )


# What is found once per map (its corners and runs, its record), for every world and run on it:
# by the cells' identity (generators caches the map read), each entry keeping them alive.
_PER_MAP: dict[tuple, tuple[np.ndarray, object]] = {}


def _per_map(occupied: np.ndarray, what: tuple, make: Callable[[], T]) -> T:
    key = (id(occupied), *what)
    if key not in _PER_MAP:
        if len(_PER_MAP) >= 16:
            _PER_MAP.clear()
        _PER_MAP[key] = (occupied, make())
    return _PER_MAP[key][1]  # type: ignore[return-value]


def map_cells(cells: OccupancyMap) -> MapCells:
    """A map's cells as a run records them (world_config.MapCells)."""
    rows, cols = cells.occupied.shape
    return MapCells(
        resolution_m=cells.resolution_m,
        origin_m=cells.origin,
        rows=rows,
        cols=cols,
        run_lengths=run_lengths(cells.occupied),
    )


def _world_info(
    world: World,
    index: int,
    redraws: int,
    layout: Layout,
    grid: Grid,
    free: np.ndarray,
    found: ShortestPath,
    avoid: Obstacles,
) -> WorldInfo:
    cells = layout.cells
    path = with_room(resample(found.points, PATH_SPACING_M), avoid, GUIDE_ROOM_M)
    scores = difficulty(
        free, grid, layout.discs, path, world.visibility_range_m, found.length_m, world.dispersion_radius_m
    )
    return WorldInfo(
        generator=world.generator,
        index=index,
        redraws=redraws,
        obstacles=len(layout.discs),
        shortest_path_m=round(found.length_m, _DIGITS),
        closest_obstacle_m=round(scores.closest_obstacle_m, _DIGITS),
        average_visibility_m=round(scores.average_visibility_m, _DIGITS),
        dispersion=round(scores.dispersion, _DIGITS),
        characteristic_dimension_m=round(scores.characteristic_dimension_m, _DIGITS),
        tortuosity=round(scores.tortuosity, _DIGITS),
        path=tuple((round(float(x), _DIGITS), round(float(y), _DIGITS)) for x, y in path),
        cells=None
        if cells is None
        else _per_map(cells.occupied, ("record",), functools.partial(map_cells, cells)),
        reference_path_m=None if layout.reference_path_m is None else round(layout.reference_path_m, _DIGITS),
    )


# A built world of hundreds of discs is about a megabyte; iter_specs asks for each world once.
@functools.lru_cache(maxsize=64)
def build_world(
    world: World, index: int, inflation_m: float, start: Pose, goals: tuple[Pose, ...] | None
) -> BuiltWorld:
    """World `index` of this world section, solvable for a robot of radius + margin `inflation_m`
    from `start` to every goal (None: the world draws them). Cached per arguments: expanding
    many runs of one world builds it once. WorldError after max_redraws unsolvable draws."""
    from .schema import Obstacle

    generator = GENERATORS[world.generator]
    fixed = (start, goals) if world.endpoints.mode == "fixed" and goals is not None else None
    # A fixed world (a map, a disc list, BARN's) with fixed endpoints is the same at every draw.
    one_draw = world.generator in FIXED_WORLDS and (fixed is not None or world.generator == "barn")
    tries = 1 if one_draw else world.max_redraws + 1
    reason, blocked_key = "", None
    for redraw in range(tries):
        rng = np.random.default_rng(np.random.SeedSequence([world.seed, index, redraw]))
        layout = generator(world, rng, fixed, index)  # type: ignore[operator]
        grid = _grid_of(layout.rectangle, world.cell_m)
        free = ~rasterise(grid, layout.discs, inflation_m)  # the inflated map the difficulty uses
        avoid = path_obstacles(layout, inflation_m)
        endpoints = layout.endpoints
        if endpoints is None and fixed is None:  # drawn after the obstacles, in free space
            endpoints = draw_endpoints(world, rng, layout.rectangle, functools.partial(_free_point, avoid))
        if endpoints is None:
            reason = "no start and goal this far apart (world.endpoints.min_distance_m) in free space"
            continue
        here, targets = endpoints
        poses = [(("start",), "start", here)] + [
            (("targets", i), f"target {i}", goal) for i, goal in enumerate(targets)
        ]
        blocked = [(key, name) for key, name, pose in poses if not _free_point(avoid, np.array(pose[:2]))]
        if blocked:
            # A fixed pose that stays blocked through every redraw is the pose's fault.
            blocked_key = blocked[0][0] if fixed is not None else None
            reason = f"the {blocked[0][1]} is inside an obstacle or outside the world"
            if one_draw:
                raise _unsolvable(world, index, reason, inflation_m, blocked_key)
            continue
        blocked_key = None
        cut = _surely_cut(grid, layout, inflation_m, here, targets)
        if cut is not None:  # what the exact search would find, in milliseconds
            reason = f"no path from the start to target {cut}"
            if one_draw:
                raise _unsolvable(world, index, reason, inflation_m, None)
            continue
        found = [shortest_path(avoid, np.array(here[:2]), np.array(goal[:2])) for goal in targets]
        missing = [i for i, path in enumerate(found) if path.reason]
        if missing:
            reason = f"no path from the start to target {missing[0]}"
            if one_draw:
                raise _unsolvable(world, index, reason, inflation_m, None)
            continue
        infos = tuple(_world_info(world, index, redraw, layout, grid, free, path, avoid) for path in found)
        obstacles = tuple(
            Obstacle(
                x=round(float(x), _DIGITS),
                y=round(float(y), _DIGITS),
                diameter_m=round(float(2 * r), _DIGITS),
            )
            for x, y, r in layout.discs
        )
        return BuiltWorld(obstacles, here, tuple(targets), infos, layout.rectangle, inflation_m)
    raise WorldError(
        blocked_key or crowding_key(world, index),
        f"world {index} ({world.generator}, seed {world.seed}): no solvable draw in {tries} "
        f"tr{'y' if tries == 1 else 'ies'} ({reason}, for a robot inflated by {inflation_m:g} m); "
        "expected a sparser world",
    )


def fixed_world_name(world: World, index: int) -> str:
    """How an error names a world that is not drawn: its map, disc list or BARN world."""
    if isinstance(world, MapWorld):
        return f"map {world.map_file}"
    if isinstance(world, BarnDataset):
        return f"BARN world {index} ({world.dataset_dir})"
    if isinstance(world, DiscList) and world.discs_file is not None:
        return f"disc list {world.discs_file}"
    return "the disc list"


def _unsolvable(world: World, index: int, reason: str, inflation_m: float, key: tuple | None) -> WorldError:
    """A fixed world without a solution, in its own words: the world, why, and what would help."""
    return WorldError(
        key or crowding_key(world, index),
        f"{fixed_world_name(world, index)} is unsolvable for a robot inflated by {inflation_m:g} m: "
        f"{reason} (a fixed world is not redrawn); expected a smaller vehicle or safety_margin_m, "
        "or a start and targets in free space joined by a path",
    )


def scenario_world(scenario: Scenario, index: int) -> BuiltWorld:
    """World `index` of a scenario with a world section, for its vehicle and safety margin."""
    assert scenario.world is not None
    goals: tuple[Pose, ...] | None = tuple(scenario.targets) if scenario.targets is not None else None
    if scenario.waypoints is not None:
        goals = (scenario.waypoints[-1],)
    inflation = scenario.vehicle.radius_m + scenario.safety_margin_m
    return build_world(scenario.world, index, inflation, scenario.start, goals)


def _named_world(scenario: Scenario, index: int) -> BuiltWorld:
    """scenario_world, with a WorldError as one line naming the scenario and the key (for worlds
    built after loading, which has no file line to give)."""
    try:
        return scenario_world(scenario, index)
    except WorldError as exc:
        key = "".join(f"[{part}]" if isinstance(part, int) else f".{part}" for part in exc.key).lstrip(".")
        raise SeaterBenchError(f"scenario {scenario.name}: {key}: {exc}") from None


def world_for_run(
    scenario: Scenario, index: int, target_index: int
) -> tuple[tuple[Obstacle, ...], WorldInfo, Pose, Pose]:
    """What a run on world `index` gets: (obstacles, its WorldInfo, start, goal). A world past the
    ones loading checked that cannot be built is one line naming the scenario and the key."""
    built = _named_world(scenario, index)
    start, goal = built.start, built.goals[target_index]
    obstacles = _with_crossing(scenario, index, built.obstacles, start, goal)
    return obstacles, built.infos[target_index], start, goal


def _with_crossing(
    scenario: Scenario, index: int, obstacles: tuple[Obstacle, ...], start: Pose, goal: Pose
) -> tuple[Obstacle, ...]:
    """world.moving_discs: the world's discs and its crossing discs (crossing_discs.py)."""
    from .schema import Obstacle

    world = scenario.world
    if world is None or world.moving_discs is None:
        return obstacles
    clear = scenario.vehicle.radius_m + scenario.safety_margin_m
    discs = crossing_discs(world.moving_discs, world.seed, index, start, goal, clear)
    return obstacles + tuple(Obstacle(**disc) for disc in discs)


def resolve_map_path(world: World, base: Path) -> World:
    """A world's file or folder (map_file, discs_file, dataset_dir) taken relative to `base` (the
    scenario file's folder)."""
    for key in ("map_file", "discs_file", "dataset_dir"):
        value = getattr(world, key, None)
        if isinstance(value, str) and not Path(value).is_absolute():
            return world.model_copy(update={key: str(base / value)})
    return world


def inflated_map(built: BuiltWorld, cell_m: float) -> tuple[Grid, np.ndarray]:
    """The grid of a built world and its cells occupied once inflated by the robot (as searched)."""
    grid = _grid_of(built.rectangle, cell_m)
    discs = np.array([(o.x, o.y, o.diameter_m / 2) for o in built.obstacles]).reshape(-1, 3)
    return grid, rasterise(grid, discs, built.inflation_m)


def scenario_worlds(scenario: Scenario) -> list[BuiltWorld]:
    """Every world of the scenario's world axis, in order (built once each, cached)."""
    return list(iter_scenario_worlds(scenario))


def iter_scenario_worlds(scenario: Scenario) -> Iterator[BuiltWorld]:
    """scenario_worlds one world at a time, each as it is built (`worlds` prints its line then)."""
    if scenario.world is None:
        raise SeaterBenchError(
            f"scenario {scenario.name} has no world section; expected one (docs/worlds.md)"
        )
    return (_named_world(scenario, index) for index in scenario.grid.world_list())


def summary_line(built: BuiltWorld) -> str:
    """One world in one line: index, size, discs, redraws, and the difficulty of its first goal."""
    info = built.infos[0]
    _, _, width, height = built.rectangle
    return (
        f"world {info.index}: {info.generator} {width:.1f} x {height:.1f} m, {info.obstacles} discs, "
        f"{info.redraws} redraws; path {info.shortest_path_m:.2f} m, closest obstacle "
        f"{info.closest_obstacle_m:.2f} m, visibility {info.average_visibility_m:.2f} m, dispersion "
        f"{info.dispersion:.2f}, characteristic dimension {info.characteristic_dimension_m:.2f} m, "
        f"tortuosity {info.tortuosity:.3f}"
    )
