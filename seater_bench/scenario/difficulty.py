"""How hard a world is: BARN's five difficulty metrics (Perille, Truong, Xiao, Stone, "Benchmarking
Metric Ground Navigation", SSRR 2020), computed along a world's shortest path.

The definitions, and every choice the paper leaves open, are in docs/metrics.md ("World
difficulty"). Rays are cast on the inflated map (the configuration space: what the robot's
centre can reach), from the path's points about 0.25 m apart, in RAYS directions, sampled once per
cell, up to the world's visibility range; outside the world counts as occupied.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .occupancy import Grid, path_length
from .world_config import DISPERSION_RADIUS_M

RAYS = 16  # directions, 22.5 degrees apart; 8 axes for the characteristic dimension


@dataclass(frozen=True)
class Difficulty:
    closest_obstacle_m: float
    average_visibility_m: float
    dispersion: float
    characteristic_dimension_m: float
    tortuosity: float


def _ray_hits(free: np.ndarray, grid: Grid, points: np.ndarray, range_m: float) -> np.ndarray:
    """Whether each sample of each ray is occupied: shape (points, RAYS, samples)."""
    angles = np.arange(RAYS) * (2 * np.pi / RAYS)
    along = np.arange(1, int(np.ceil(range_m / grid.cell_m)) + 1) * grid.cell_m
    # A ring of occupied cells around the grid: a sample outside is clipped onto it.
    padded = np.zeros((grid.rows + 2, grid.cols + 2), dtype=bool)
    padded[1:-1, 1:-1] = free
    x = (
        points[:, 0, None, None] - grid.x0 + along[None, None, :] * np.cos(angles)[None, :, None]
    ) / grid.cell_m
    y = (
        points[:, 1, None, None] - grid.y0 + along[None, None, :] * np.sin(angles)[None, :, None]
    ) / grid.cell_m
    cols = np.clip(np.floor(x).astype(np.int64) + 1, 0, grid.cols + 1)
    rows = np.clip(np.floor(y).astype(np.int64) + 1, 0, grid.rows + 1)
    return ~padded[rows, cols]


def closest_obstacle(points: np.ndarray, discs: np.ndarray, range_m: float) -> np.ndarray:
    """Distance from each point to the nearest disc surface [m] (exact, from the discs), at most
    range_m (a world without obstacles scores range_m)."""
    if len(discs) == 0:
        return np.full(len(points), range_m)
    gaps = np.hypot(points[:, None, 0] - discs[None, :, 0], points[:, None, 1] - discs[None, :, 1])
    return np.clip((gaps - discs[None, :, 2]).min(axis=1), 0.0, range_m)


def difficulty(
    free: np.ndarray,
    grid: Grid,
    discs: np.ndarray,
    path: np.ndarray,
    range_m: float,
    length_m: float | None = None,
    dispersion_radius_m: float = DISPERSION_RADIUS_M,
) -> Difficulty:
    """BARN's five metrics of a world along `path` (its shortest path, resampled, start to goal);
    the tortuosity from the path's exact length `length_m` where given (else the points')."""
    occupied = _ray_hits(free, grid, path, max(range_m, dispersion_radius_m))
    first = np.where(occupied.any(axis=2), occupied.argmax(axis=2), occupied.shape[2])
    lengths = np.minimum(first * grid.cell_m, range_m)
    # BARN's dispersion: a ray is a wall ray when it meets the inflated map within the radius;
    # the changes between wall and open rays round the circle of RAYS.
    within = max(1, int(np.floor(dispersion_radius_m / grid.cell_m + 1e-9)))
    walls = occupied[:, :, :within].any(axis=2)
    changes = np.count_nonzero(walls != np.roll(walls, 1, axis=1), axis=1)
    axes = lengths[:, : RAYS // 2] + lengths[:, RAYS // 2 :]
    chord = float(np.hypot(*(path[-1] - path[0])))
    return Difficulty(
        closest_obstacle_m=float(closest_obstacle(path, discs, range_m).mean()),
        average_visibility_m=float(lengths.mean()),
        dispersion=float(changes.mean()),
        characteristic_dimension_m=float(axes.min(axis=1).mean()),
        tortuosity=(path_length(path) if length_m is None else length_m) / chord if chord > 0 else 1.0,
    )
