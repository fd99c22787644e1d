"""A map world's occupied cells as geometry: the boundary between occupied and free cells as
straight runs, and the exact distance from a segment or point to the cells. The cells are those
of a run's record (world_config.MapCells), so a worker needs nothing but the run's spec."""

from __future__ import annotations

import functools

import numpy as np

from .geometry import TOLERANCE_M, CapsuleIndex, segment_distances
from .occupancy import from_run_lengths
from .world_config import MapCells


@functools.lru_cache(maxsize=8)
def occupied_cells(cells: MapCells) -> np.ndarray:
    """The occupied cells of a record, [row, column] with row 0 at the lower edge (read-only)."""
    grid = from_run_lengths(cells.run_lengths, cells.rows, cells.cols)
    grid.flags.writeable = False
    return grid


def boundary_runs(occupied: np.ndarray) -> np.ndarray:
    """The edges between an occupied and a free cell (outside the grid free), merged into
    maximal straight runs, in cell units: rows (ax, ay, bx, by). As sets of points the runs are
    the boundary: which side is occupied does not matter."""
    padded = np.pad(np.asarray(occupied, dtype=bool), 1, constant_values=False)
    # Line y = i between cells (i - 1, j) and (i, j); line x = j between (i, j - 1) and (i, j).
    line, begin, end = _runs(padded[1:, 1:-1] != padded[:-1, 1:-1])
    horizontal = np.column_stack((begin, line, end, line))
    line, begin, end = _runs((padded[1:-1, 1:] != padded[1:-1, :-1]).T)
    vertical = np.column_stack((line, begin, line, end))
    return np.vstack((horizontal, vertical)).astype(float)


def _runs(flags: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The maximal runs of True along each row of `flags`: row, first column, one past the last."""
    step = np.diff(np.pad(flags, ((0, 0), (1, 1))).astype(np.int8), axis=1)
    row, begin = np.nonzero(step == 1)
    _, end = np.nonzero(step == -1)  # row-major order: the n-th end closes the n-th run
    return row, begin, end


@functools.lru_cache(maxsize=8)
def _world_runs(cells: MapCells) -> np.ndarray:
    x0, y0 = cells.origin_m
    runs = boundary_runs(occupied_cells(cells)) * cells.resolution_m + np.array([x0, y0, x0, y0])
    runs.flags.writeable = False
    return runs


def inside_cells(cells: MapCells, points: np.ndarray) -> np.ndarray:
    """Whether each point (k, 2) is in an occupied cell (a cell's closed square)."""
    occupied = occupied_cells(cells)
    x0, y0 = cells.origin_m
    h = cells.resolution_m
    inside = np.zeros(len(points), dtype=bool)
    # A point on a cell's edge belongs to both cells beside it: look either side of it.
    for dx in (-TOLERANCE_M, TOLERANCE_M):
        for dy in (-TOLERANCE_M, TOLERANCE_M):
            col = np.floor((points[:, 0] + dx - x0) / h).astype(np.int64)
            row = np.floor((points[:, 1] + dy - y0) / h).astype(np.int64)
            ok = (row >= 0) & (row < cells.rows) & (col >= 0) & (col < cells.cols)
            inside[ok] |= occupied[row[ok], col[ok]]
    return inside


def path_cell_distances(cells: MapCells, path: np.ndarray) -> np.ndarray:
    """Exact distance from each segment p_k -> p_{k+1} of a path (K+1, 2+) to the occupied cells
    (K values; a single point: one), segments_cell_distances of its segments."""
    points = np.asarray(path, dtype=float)[:, :2]
    ends = points if len(points) > 1 else np.vstack((points, points))
    return segment_cell_distances(cells, np.hstack((ends[:-1], ends[1:])))


def point_cell_distances(cells: MapCells, points: np.ndarray) -> np.ndarray:
    """Exact distance from each point (k, 2+) to the occupied cells."""
    points = np.asarray(points, dtype=float)[:, :2]
    return segment_cell_distances(cells, np.hstack((points, points)))


def segment_cell_distances(cells: MapCells, segments: np.ndarray) -> np.ndarray:
    """Exact distance from each segment (rows ax, ay, bx, by) to the occupied cells: 0 where it
    touches or enters a cell, else the least distance to the cells' boundary runs. Searched near
    the segments first (a bucket grid of growing reach), so a long path on a large map costs
    what its neighbourhood costs."""
    runs = _world_runs(cells)
    inside = inside_cells(cells, segments[:, :2]) | inside_cells(cells, segments[:, 2:])
    distance = np.where(inside, 0.0, np.inf)
    todo = np.flatnonzero(~inside)
    if len(runs) == 0:
        return distance
    reach = 4 * cells.resolution_m
    extent = float(
        np.ptp(np.vstack((runs[:, :2], runs[:, 2:], segments[:, :2], segments[:, 2:])), axis=0).max()
    )
    while len(todo):
        last = reach > 2 * extent  # every run within reach of every segment: all pairs
        if last:
            rows, which = np.divmod(np.arange(len(todo) * len(runs)), len(runs))
        else:
            rows, which = CapsuleIndex(runs, np.full(len(runs), reach)).near(segments[todo])
        gaps = segment_distances(segments[todo][rows], runs[which])
        nearest = np.full(len(todo), np.inf)
        np.minimum.at(nearest, rows, gaps)
        # Nearer than the reach: exact (every run within the reach was a candidate).
        done = nearest < reach if not last else np.ones(len(todo), dtype=bool)
        distance[todo[done]] = nearest[done]
        todo = todo[~done]
        reach *= 4
    return distance
