"""The generators of a scenario's `world:` section: each draws one world's discs (and, where it
has its own, start and goal) from a numpy Generator, deterministically (docs/worlds.md). worlds.py
builds, checks and scores what they draw."""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .barn_dataset import BARN_GOAL, BARN_RECTANGLE, BARN_START, read_barn_world
from .disc_file import read_disc_file
from .occupancy import OccupancyMap, discs_from_cells, read_map
from .schema_base import Pose
from .world_config import (
    BarnDataset,
    Cellular,
    Corridor,
    DiscList,
    MapWorld,
    NarrowPassage,
    RandomDiscs,
    World,
)

CORRIDOR_END_M = 0.5  # start and goal sit this far inside the corridor's closed ends


@dataclass(frozen=True)
class Layout:
    """What a generator draws: discs (x, y, r) rows, the world's rectangle, start and goals where
    the generator chose them (None: from the scenario, or drawn afterwards), and a map's cells."""

    discs: np.ndarray
    rectangle: tuple[float, float, float, float]  # x0, y0, width, height
    endpoints: tuple[Pose, tuple[Pose, ...]] | None = None
    cells: OccupancyMap | None = None  # a map's own cells: what the discs stand for
    reference_path_m: float | None = None  # BARN's reference path length, on a BARN world


# --- drawing start and goal ----------------------------------------------------------------------


def _facing(start_xy: np.ndarray, goal_xy: np.ndarray) -> tuple[Pose, tuple[Pose, ...]]:
    heading = math.atan2(goal_xy[1] - start_xy[1], goal_xy[0] - start_xy[0])
    start = (float(start_xy[0]), float(start_xy[1]), heading)
    return start, ((float(goal_xy[0]), float(goal_xy[1]), heading),)


def draw_endpoints(
    world: World,
    rng: np.random.Generator,
    rectangle: tuple[float, float, float, float],
    free_at: Callable[[np.ndarray], bool] | None = None,
) -> tuple[Pose, tuple[Pose, ...]] | None:
    """Start and goal at least min_distance_m apart, edge_margin_m inside the rectangle (and in
    free cells, given `free_at`, a point -> bool); None when 200 tries find no such pair."""
    x0, y0, width, height = rectangle
    margin = world.endpoints.edge_margin_m
    low, high = np.array([x0 + margin, y0 + margin]), np.array([x0 + width - margin, y0 + height - margin])
    if np.any(high < low):
        return None
    for _ in range(200):
        start, goal = rng.uniform(low, high), rng.uniform(low, high)
        far_enough = math.hypot(*(goal - start)) >= world.endpoints.min_distance_m
        if far_enough and (free_at is None or (free_at(start) and free_at(goal))):
            return _facing(start, goal)
    return None


# --- the generators ------------------------------------------------------------------------------


def _random_discs(world: RandomDiscs, rng: np.random.Generator, fixed: tuple | None, index: int) -> Layout:
    x0, y0 = world.origin_m
    width, height = world.size_m
    rectangle = (x0, y0, width, height)
    endpoints = fixed if fixed is not None else draw_endpoints(world, rng, rectangle)
    if endpoints is None:
        return Layout(np.zeros((0, 3)), rectangle)
    keep_clear = np.array([endpoints[0][:2], *(goal[:2] for goal in endpoints[1])])
    count = world.count if world.count is not None else int(round(density_of(world, index) * width * height))
    # Rejection sampling of 20 x count candidates, drawn at once: a crowded world keeps fewer discs.
    tries = 20 * count
    centres = rng.uniform((x0, y0), (x0 + width, y0 + height), size=(tries, 2))
    radii = rng.uniform(world.radius_m[0], world.radius_m[1], size=tries)
    to_keep_clear = np.hypot(
        centres[:, None, 0] - keep_clear[None, :, 0], centres[:, None, 1] - keep_clear[None, :, 1]
    )
    candidates = np.flatnonzero((to_keep_clear >= (radii + world.clear_radius_m)[:, None]).all(axis=1))
    # Kept discs in square buckets of the largest reach: a candidate is checked against 3 x 3 buckets.
    bucket = 2 * world.radius_m[1] + world.min_gap_m
    buckets: dict[tuple[int, int], list[tuple[float, float, float]]] = {}
    placed: list[tuple[float, float, float]] = []
    gap = world.min_gap_m
    xs, ys, rs = centres[:, 0].tolist(), centres[:, 1].tolist(), radii.tolist()
    kept = np.zeros((0, 3))
    for start in range(0, len(candidates), _CHUNK):
        if len(placed) == count:
            break
        chunk = candidates[start : start + _CHUNK]
        # A candidate that clearly clashes with a disc kept before its chunk is refused at once
        # (the kept discs only grow: the one-by-one check below would refuse it too); the rest
        # go through that check in order, so the discs kept are exactly the one-by-one ones.
        if len(kept) and len(chunk):
            d2 = (kept[None, :, 0] - centres[chunk, 0, None]) ** 2 + (
                kept[None, :, 1] - centres[chunk, 1, None]
            ) ** 2
            reach = (kept[None, :, 2] + radii[chunk, None] + gap) ** 2
            chunk = chunk[~(d2 < reach * (1.0 - 1e-9)).any(axis=1)]
        for k in chunk.tolist():
            if len(placed) == count:
                break
            x, y, radius = xs[k], ys[k], rs[k]
            bx, by = int((x - x0) // bucket), int((y - y0) // bucket)
            if not _clashes(buckets, bx, by, x, y, radius, gap):
                placed.append((x, y, radius))
                buckets.setdefault((bx, by), []).append((x, y, radius))
        kept = np.array(placed).reshape(-1, 3)
    return Layout(np.array(placed).reshape(-1, 3), rectangle, endpoints)


_CHUNK = 256  # candidates checked against the kept discs at once (256 x 1,000 discs: 2 MB)


def _clashes(
    buckets: dict[tuple[int, int], list[tuple[float, float, float]]],
    bx: int,
    by: int,
    x: float,
    y: float,
    radius: float,
    gap: float,
) -> bool:
    """Whether a disc at (x, y) of `radius` comes closer than `gap` to a kept disc of the 3 x 3
    buckets around (bx, by): plain loops that stop at the first clash (a crowded world tries
    tens of thousands of candidates)."""
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            for px, py, pr in buckets.get((bx + dx, by + dy), ()):
                if (px - x) ** 2 + (py - y) ** 2 < (pr + radius + gap) ** 2:
                    return True
    return False


def density_of(world: RandomDiscs, index: int) -> float:
    """The disc density of world `index` (a list of densities is cycled through)."""
    density = world.density_per_m2
    return density[index % len(density)] if isinstance(density, tuple) else float(density or 0.0)


def _wall(points: np.ndarray, diameter: float) -> np.ndarray:
    """Discs of `diameter`, touching, along a polyline: rows (x, y, r)."""
    centres = [points[:1]]
    for a, b in zip(points[:-1], points[1:]):
        pieces = max(1, math.ceil(math.hypot(*(b - a)) / diameter))
        t = np.arange(1, pieces + 1)[:, None] / pieces
        centres.append(a + t * (b - a))
    stacked = np.concatenate(centres)
    return np.column_stack((stacked, np.full(len(stacked), diameter / 2)))


def _corridor(world: Corridor, rng: np.random.Generator, fixed: tuple | None, index: int) -> Layout:
    shares = rng.uniform(0.6, 1.4, world.bends + 1)
    legs = world.length_m * shares / shares.sum()
    turns = rng.random(world.bends) < 0.5  # left or right
    heading = np.array([1.0, 0.0])
    line = [np.zeros(2), heading * legs[0]]
    for leg, left in zip(legs[1:], turns):
        heading = np.array([-heading[1], heading[0]]) * (1.0 if left else -1.0)
        line.append(line[-1] + heading * leg)
    centre = np.array(line)
    # Walls offset to either side; at a right-angle corner the offset point is the corner's
    # miter, n1 + n2 (both normals have length 1 and are orthogonal).
    directions = np.diff(centre, axis=0) / legs[:, None]
    normals = np.column_stack((-directions[:, 1], directions[:, 0]))
    miters = np.vstack((normals[:1], normals[:-1] + normals[1:], normals[-1:]))
    offset = (world.width_m + world.wall_disc_diameter_m) / 2
    left, right = centre + offset * miters, centre - offset * miters
    discs = np.vstack(
        [
            _wall(left, world.wall_disc_diameter_m),
            _wall(right, world.wall_disc_diameter_m),
            _wall(np.array([left[0], right[0]]), world.wall_disc_diameter_m),  # closed ends
            _wall(np.array([left[-1], right[-1]]), world.wall_disc_diameter_m),
        ]
    )
    margin = 1.0 + world.wall_disc_diameter_m
    low, high = discs[:, :2].min(axis=0) - margin, discs[:, :2].max(axis=0) + margin
    start_xy = centre[0] + CORRIDOR_END_M * directions[0]
    goal_xy = centre[-1] - CORRIDOR_END_M * directions[-1]
    start = (float(start_xy[0]), float(start_xy[1]), math.atan2(directions[0][1], directions[0][0]))
    goal = (float(goal_xy[0]), float(goal_xy[1]), math.atan2(directions[-1][1], directions[-1][0]))
    rectangle = (float(low[0]), float(low[1]), float(high[0] - low[0]), float(high[1] - low[1]))
    return Layout(discs, rectangle, (start, (goal,)))


def _narrow_passage(
    world: NarrowPassage, rng: np.random.Generator, fixed: tuple | None, index: int
) -> Layout:
    x0, y0 = world.origin_m
    width, height = world.size_m
    d = world.wall_disc_diameter_m
    wall_x = x0 + width / 2
    # The gap's centre is drawn so that the whole gap lies inside the world.
    half = world.gap_m / 2 + d / 2
    gap_y = float(rng.uniform(y0 + half, y0 + height - half)) if height > 2 * half else y0 + height / 2
    below = (
        _wall(np.array([[wall_x, y0], [wall_x, gap_y - half]]), d) if gap_y - half > y0 else np.zeros((0, 3))
    )
    above = (
        _wall(np.array([[wall_x, gap_y + half], [wall_x, y0 + height]]), d)
        if gap_y + half < y0 + height
        else np.zeros((0, 3))
    )
    middle = y0 + height / 2
    own = ((x0 + width / 6, middle, 0.0), ((x0 + 5 * width / 6, middle, 0.0),))
    return Layout(
        np.vstack((below, above)),
        (x0, y0, width, height),
        own if world.endpoints.mode == "generator" else fixed,
    )


def _cellular(world: Cellular, rng: np.random.Generator, fixed: tuple | None, index: int) -> Layout:
    x0, y0 = world.origin_m
    width, height = world.size_m
    side = world.automaton_cell_m
    rows, cols = max(1, int(round(height / side))), max(1, int(round(width / side)))
    filled = rng.random((rows, cols)) < world.fill_ratio
    for _ in range(world.smoothing_passes):
        around = np.pad(filled, 1).astype(np.int8)
        neighbours = np.zeros((rows, cols), dtype=np.int8)
        for dr, dc in ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)):
            neighbours += around[1 + dr : rows + 1 + dr, 1 + dc : cols + 1 + dc]
        filled = (filled | (neighbours >= world.fill_neighbours)) & ~(neighbours <= world.clear_neighbours)
    discs = discs_from_cells(filled, x0, y0, side, side)
    return Layout(discs, (x0, y0, cols * side, rows * side), fixed)


@functools.lru_cache(maxsize=16)
def _map_layout(path: str, block_m: float) -> Layout:
    occupancy = read_map(path)
    rows, cols = occupancy.occupied.shape
    x0, y0 = occupancy.origin
    discs = discs_from_cells(occupancy.occupied, x0, y0, occupancy.resolution_m, block_m)
    rectangle = (x0, y0, cols * occupancy.resolution_m, rows * occupancy.resolution_m)
    return Layout(discs, rectangle, cells=occupancy)


def _map(world: MapWorld, rng: np.random.Generator, fixed: tuple | None, index: int) -> Layout:
    layout = _map_layout(world.map_file, world.disc_cell_m)
    return Layout(layout.discs, layout.rectangle, fixed, layout.cells)


BOUNDING_MARGIN_M = 1.0  # a disc list's default world: its bounding box, this much wider


def _disc_list(world: DiscList, rng: np.random.Generator, fixed: tuple | None, index: int) -> Layout:
    if world.discs is not None:
        discs = np.array([(d.x, d.y, d.diameter_m / 2) for d in world.discs], dtype=float).reshape(-1, 3)
    else:
        assert world.discs_file is not None
        discs = read_disc_file(world.discs_file)
    if world.origin_m is not None and world.size_m is not None:
        rectangle = (*world.origin_m, *world.size_m)
    else:
        corners = [discs[:, :2] - discs[:, 2:], discs[:, :2] + discs[:, 2:]]
        if fixed is not None:
            corners.append(np.array([fixed[0][:2], *(goal[:2] for goal in fixed[1])], dtype=float))
        points = np.vstack(corners)
        if len(points) == 0:
            points = np.zeros((1, 2))
        low = points.min(axis=0) - BOUNDING_MARGIN_M
        high = points.max(axis=0) + BOUNDING_MARGIN_M
        rectangle = (float(low[0]), float(low[1]), float(high[0] - low[0]), float(high[1] - low[1]))
    return Layout(discs, rectangle, fixed)


def _barn(world: BarnDataset, rng: np.random.Generator, fixed: tuple | None, index: int) -> Layout:
    barn = read_barn_world(world.dataset_dir, index)
    return Layout(
        barn.discs, BARN_RECTANGLE, (BARN_START, (BARN_GOAL,)), reference_path_m=barn.reference_length_m
    )


GENERATORS = {
    "random_discs": _random_discs,
    "corridor": _corridor,
    "narrow_passage": _narrow_passage,
    "cellular": _cellular,
    "map": _map,
    "disc_list": _disc_list,
    "barn": _barn,
}
# Generators whose world is the same at every draw: an unsolvable one is not redrawn.
FIXED_WORLDS = ("map", "disc_list", "barn")


def file_key(world: World) -> tuple:
    """The key naming the file (or folder) a world is read from, for an error reading it."""
    for key in ("discs_file", "dataset_dir"):
        if getattr(world, key, None) is not None:
            return ("world", key)
    return ("world", "map_file")


def crowding_key(world: World, index: int) -> tuple:
    """The key that makes a world of this generator crowded: named when no draw is solvable."""
    if isinstance(world, RandomDiscs) and world.count is not None:
        return ("world", "count")
    if isinstance(world, DiscList) and world.discs_file is not None:
        return ("world", "discs_file")
    if isinstance(world, RandomDiscs) and isinstance(world.density_per_m2, tuple):
        return ("world", "density_per_m2", index % len(world.density_per_m2))
    return ("world", _CROWDING_KEY[world.generator])


_CROWDING_KEY = {
    "random_discs": "density_per_m2",
    "corridor": "width_m",
    "narrow_passage": "gap_m",
    "cellular": "fill_ratio",
    "map": "map_file",
    "disc_list": "discs",
    "barn": "dataset_dir",
}
