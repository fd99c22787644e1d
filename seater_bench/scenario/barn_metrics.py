"""BARN's five difficulty metrics the way BARN's own generator computes them, to set beside ours
(docs/worlds.md#barns-difficulty-metrics-against-ours): jackal-map-creation (the code that made
BARN's dataset, commit 295ca5c), difficulty_quant.py's DifficultyMetrics.avg_all_metrics on the
C-space of gen_world_ca.py's JackalMap, along the world's path cells. Written anew from that code,
its quirks kept; units are BARN's: cells (0.15 m), counts, a ratio.

A BARN world file does not hold its 30 x 30 obstacle grid, but its cylinders are that grid's filled
cells (world_writer.py places cell (r, c) at (-4.425 + 0.15 r, 5.175 + 0.15 c), leaving out a cell
whose 8 neighbours are all filled); barn_grid puts the grid back. A left-out cell is filled or
not without changing the C-space: all its neighbours are filled, so every cell within 2 of it is
within 2 of one of them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import SeaterBenchError

GRID_CELLS = 30  # BARN's worlds: 30 x 30 cells
CELL_M = 0.15  # a cell is one cylinder's diameter
FIELD_X0_M, FIELD_Y0_M = -4.425, 5.175  # cell (0, 0)'s cylinder (world_writer.py)
JACKAL_RADIUS_CELLS = 2  # gen_world_ca.py: the Jackal takes 2 cells each side of its centre
DISPERSION_RADIUS = 3  # difficulty_quant.py main(): disp_radius
# difficulty_quant.py's 16 dispersion rays, in its order (row, column steps) round the circle.
DISPERSION_MOVES = (
    (0, 1), (1, 2), (1, 1), (2, 1), (1, 0), (2, -1), (1, -1), (1, -2),
    (0, -1), (-2, -1), (-1, -1), (-1, -2), (-1, 0), (-2, 1), (-1, 1), (-1, 2),
)  # fmt: skip
AXES = ((0, 1), (1, 1), (1, 0), (1, -1))  # characteristic dimension: 4 axes


@dataclass(frozen=True)
class BarnMetrics:
    """The five, in BARN's units and order (metrics_<i>.npy)."""

    closest_wall_cells: float
    average_visibility_cells: float
    dispersion: float
    characteristic_dimension_cells: float
    tortuosity: float


def barn_grid(discs: np.ndarray) -> np.ndarray:
    """The 30 x 30 obstacle grid of a BARN world from its cylinders (x, y, r): the field's
    cylinders on BARN's lattice (the containment walls behind it are not in the grid), and the
    cells the writer left out filled back (an enclosed hole is filled too: the C-space is the same
    around it, and no path reaches it)."""
    rows = (discs[:, 0] - FIELD_X0_M) / CELL_M
    cols = (discs[:, 1] - FIELD_Y0_M) / CELL_M
    in_field = (cols > -0.5) & (rows > -0.5) & (rows < GRID_CELLS - 0.5) & (cols < GRID_CELLS - 0.5)
    r, c = np.round(rows[in_field]).astype(int), np.round(cols[in_field]).astype(int)
    if np.abs(rows[in_field] - r).max(initial=0) > 1e-3 or np.abs(cols[in_field] - c).max(initial=0) > 1e-3:
        raise SeaterBenchError(
            "a cylinder off BARN's 0.15 m lattice; expected a world written by BARN's generator"
        )
    grid = np.zeros((GRID_CELLS, GRID_CELLS), dtype=bool)
    grid[r, c] = True
    # Left out: the absent cells whose every neighbour is written or left out too (a fixed point).
    left_out = ~grid
    while True:
        padded = np.pad(grid | left_out, 1)  # outside the map is neither
        around = sum(
            padded[1 + dr : GRID_CELLS + 1 + dr, 1 + dc : GRID_CELLS + 1 + dc]
            for dr in (-1, 0, 1)
            for dc in (-1, 0, 1)
            if dr or dc
        )
        kept = left_out & (around == 8)
        if (kept == left_out).all():
            break
        left_out = kept
    grid = grid | left_out
    return grid


def c_space(grid: np.ndarray, radius_cells: int = JACKAL_RADIUS_CELLS) -> np.ndarray:
    """JackalMap's C-space: a cell is occupied when a filled cell is within `radius_cells` rows
    and columns of it (a square, clipped at the map's edge)."""
    rows, cols = grid.shape
    padded = np.pad(grid, radius_cells)
    k = 2 * radius_cells + 1
    occupied = np.zeros_like(grid)
    for dr in range(k):
        for dc in range(k):
            occupied |= padded[dr : dr + rows, dc : dc + cols]
    return occupied


def _inside(space: np.ndarray, r: int, c: int) -> bool:
    return 0 <= r < space.shape[0] and 0 <= c < space.shape[1]


def closest_wall(space: np.ndarray, r: int, c: int) -> float:
    """_dist_closest_wall: the Euclidean distance [cells] to the nearest occupied cell (its search
    pops cells by that distance); (rows - 1) // 2 where there is none (Python 2's division)."""
    occupied = np.argwhere(space)
    if len(occupied) == 0:
        return float((space.shape[0] - 1) // 2)
    return float(np.hypot(occupied[:, 0] - r, occupied[:, 1] - c).min())


def average_visibility(space: np.ndarray, r: int, c: int) -> float:
    """_avg_vis_cell: along each of the 8 neighbour directions, from the cell itself, the step
    length of every free cell until an occupied cell or the map's edge; the mean of the 8."""
    total = 0.0
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if dr == dc == 0:
                continue
            row, col = r, c
            while _inside(space, row, col) and not space[row, col]:
                total += math.hypot(dr, dc)
                row, col = row + dr, col + dc
    return total / 8


def dispersion(space: np.ndarray, r: int, c: int, radius: int = DISPERSION_RADIUS) -> int:
    """_cell_dispersion: each of the 16 rays is a wall ray when it meets an occupied cell within
    `radius` steps (the map's edge ends it as no wall); the number of changes between wall and no
    wall rays round the circle. A step counts 2 where a move's row or column step is +2 (not -2:
    BARN's test is `== 2`), else 1. -1 on an occupied cell."""
    if space[r, c]:
        return -1
    walls = []
    for dr, dc in DISPERSION_MOVES:
        count, wall, row, col = 0, False, r, c
        while count < radius and not wall:
            row, col = row + dr, col + dc
            if not _inside(space, row, col):
                break
            wall = bool(space[row, col])
            count += 2 if dr == 2 or dc == 2 else 1
        walls.append(wall)
    return sum(walls[i] != walls[i - 1] for i in range(len(walls)))


def characteristic_dimension(space: np.ndarray, r: int, c: int) -> float:
    """characteristic_dimension: the least, over 4 axes, of the step lengths of the free cells
    along the axis in both directions, not counting the cell itself (the map's edge ends a side)."""
    if space[r, c]:
        return -1.0
    least = float(space.shape[0] + space.shape[1])
    for dr, dc in AXES:
        length = 0.0
        for sr, sc in ((dr, dc), (-dr, -dc)):
            row, col = r + sr, c + sc
            while _inside(space, row, col) and not space[row, col]:
                length += math.hypot(sr, sc)
                row, col = row + sr, col + sc
        least = min(least, length)
    return least


def barn_metrics(space: np.ndarray, path_cells: np.ndarray) -> BarnMetrics:
    """avg_all_metrics: each metric's mean over the path's cells (repeated cells counted again),
    and the path's tortuosity, its length over its chord (in cells)."""
    cells = [(int(r), int(c)) for r, c in np.asarray(path_cells).reshape(-1, 2)]
    if not all(_inside(space, r, c) and not space[r, c] for r, c in cells):
        raise SeaterBenchError("a path cell outside the map or in its C-space's obstacles")
    steps = np.diff(np.asarray(cells, dtype=float), axis=0)
    chord = math.hypot(cells[-1][0] - cells[0][0], cells[-1][1] - cells[0][1])
    return BarnMetrics(
        closest_wall_cells=float(np.mean([closest_wall(space, r, c) for r, c in cells])),
        average_visibility_cells=float(np.mean([average_visibility(space, r, c) for r, c in cells])),
        dispersion=float(np.mean([dispersion(space, r, c) for r, c in cells])),
        characteristic_dimension_cells=float(
            np.mean([characteristic_dimension(space, r, c) for r, c in cells])
        ),
        tortuosity=float(np.hypot(steps[:, 0], steps[:, 1]).sum() / chord) if chord > 0 else math.nan,
    )
