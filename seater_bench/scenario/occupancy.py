"""Occupancy grids of a world: discs rasterised onto cells (the inflated map the difficulty
metrics cast rays on), ROS map_server maps read into a grid, a grid made into discs (the
decomposition of docs/worlds.md) and written as run lengths. The shortest path is
shortest_path.py's, on the exact geometry, not on these cells.

Grids are boolean arrays indexed [row, column] with row 0 at the world's lower edge (y = origin y),
so cell (r, c) covers x in [x0 + c h, x0 + (c + 1) h), y in [y0 + r h, y0 + (r + 1) h).
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from ..errors import SeaterBenchError
from ..files import read_bytes, read_text

SQRT2 = math.sqrt(2.0)


@dataclass(frozen=True)
class Grid:
    """A rectangle of square cells: lower-left corner, cell size, and shape (rows, columns)."""

    x0: float
    y0: float
    cell_m: float
    rows: int
    cols: int

    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        return int(math.floor((y - self.y0) / self.cell_m)), int(math.floor((x - self.x0) / self.cell_m))

    def inside(self, x: float, y: float) -> bool:
        row, col = self.cell_of(x, y)
        return 0 <= row < self.rows and 0 <= col < self.cols

    def centres(self, cells: np.ndarray) -> np.ndarray:
        """(row, col) pairs -> (x, y) points of the cell centres."""
        cells = np.asarray(cells, dtype=float)
        return np.column_stack(
            (self.x0 + (cells[:, 1] + 0.5) * self.cell_m, self.y0 + (cells[:, 0] + 0.5) * self.cell_m)
        )


def rasterise(grid: Grid, discs: np.ndarray, grow_m: float = 0.0) -> np.ndarray:
    """Cells whose centre is within (radius + grow_m) of a disc centre; discs as rows (x, y, r).

    Vectorised: each disc stamps the square of cells around its centre cell that could be inside
    it, in batches of at most _STAMP_BATCH cells (hundreds of discs cost a few milliseconds)."""
    occupied = np.zeros(grid.rows * grid.cols, dtype=bool)
    if len(discs) == 0:
        return occupied.reshape(grid.rows, grid.cols)
    h = grid.cell_m
    reach = discs[:, 2] + grow_m
    order = np.argsort(reach, kind="stable")  # similar sizes share a stamp
    start = 0
    while start < len(order):
        half = int(np.ceil(reach[order[start]] / h)) + 1
        side = 2 * half + 1
        count = max(1, _STAMP_BATCH // (side * side))
        # Every disc of this batch is stamped with the largest one's square.
        batch = order[start : start + count]
        half = int(np.ceil(reach[batch].max() / h)) + 1
        offsets = np.arange(-half, half + 1)
        centre_col = np.floor((discs[batch, 0] - grid.x0) / h).astype(np.int64)
        centre_row = np.floor((discs[batch, 1] - grid.y0) / h).astype(np.int64)
        cols = centre_col[:, None, None] + offsets[None, None, :]
        rows = centre_row[:, None, None] + offsets[None, :, None]
        dx = grid.x0 + (cols + 0.5) * h - discs[batch, 0][:, None, None]
        dy = grid.y0 + (rows + 0.5) * h - discs[batch, 1][:, None, None]
        inside = dx * dx + dy * dy <= (reach[batch] ** 2)[:, None, None]
        inside &= (rows >= 0) & (rows < grid.rows) & (cols >= 0) & (cols < grid.cols)
        rows, cols = np.broadcast_arrays(rows, cols)
        occupied[rows[inside] * grid.cols + cols[inside]] = True
        start += len(batch)
    return occupied.reshape(grid.rows, grid.cols)


_STAMP_BATCH = 2_000_000


def run_lengths(mask: np.ndarray) -> tuple[int, ...]:
    """A boolean grid, row-major, as the lengths of its alternating runs, False first (the first
    length is 0 when it starts with True): a short, exact, compressor-free record of a map."""
    flat = np.asarray(mask, dtype=bool).ravel()
    change = np.flatnonzero(flat[1:] != flat[:-1]) + 1
    bounds = np.concatenate(([0], change, [flat.size]))
    lengths = np.diff(bounds)
    if flat.size and flat[0]:
        lengths = np.concatenate(([0], lengths))
    return tuple(int(n) for n in lengths)


def from_run_lengths(lengths: tuple[int, ...], rows: int, cols: int) -> np.ndarray:
    """The grid of `run_lengths` (rows x cols)."""
    values = np.arange(len(lengths)) % 2 == 1
    flat = np.repeat(values, np.asarray(lengths, dtype=np.int64))
    if flat.size != rows * cols:
        raise ValueError(f"run lengths sum to {flat.size}; expected {rows} x {cols} = {rows * cols} cells")
    return flat.reshape(rows, cols)


def resample(points: np.ndarray, spacing_m: float) -> np.ndarray:
    """A polyline resampled at about `spacing_m` (evenly, both ends kept)."""
    lengths = np.hypot(*np.diff(points, axis=0).T)
    total = float(lengths.sum())
    if total == 0.0:
        return points[:1]
    along = np.concatenate(([0.0], np.cumsum(lengths)))
    wanted = np.linspace(0.0, total, max(2, int(round(total / spacing_m)) + 1))
    return np.column_stack((np.interp(wanted, along, points[:, 0]), np.interp(wanted, along, points[:, 1])))


def path_length(points: np.ndarray) -> float:
    return float(np.hypot(*np.diff(points, axis=0).T).sum()) if len(points) > 1 else 0.0


# --- ROS map_server maps -------------------------------------------------------------------------


@dataclass(frozen=True)
class OccupancyMap:
    """A map as map_server reads it: occupied cells, with row 0 at the lower edge, and its frame."""

    occupied: np.ndarray
    resolution_m: float
    origin: tuple[float, float]


def _map_field(meta: dict, key: str, source: Path, kind: type) -> object:
    if key not in meta:
        raise SeaterBenchError(f"{source}: {key}: required key is missing; expected a ROS map_server map")
    value = meta[key]
    if kind is float and (isinstance(value, bool) or not isinstance(value, (int, float))):
        raise SeaterBenchError(f"{source}: {key}: expected a number, got {value!r}")
    return value


def read_map(path: str | Path) -> OccupancyMap:
    """A ROS map_server map: its YAML (image, resolution, origin, occupied_thresh, free_thresh,
    negate, mode) and image (PGM or PNG, through Pillow). A pixel's occupancy is p = (255 - v) / 255
    (v / 255 with negate: 1); p > occupied_thresh is occupied, as map_server's trinary mode reads
    it (unknown cells, free_thresh <= p <= occupied_thresh, count as free: a robot may plan there).
    SeaterBenchError for a missing, unreadable, too large or inconsistent map."""
    from PIL import Image, UnidentifiedImageError

    source = Path(path)
    try:
        meta = yaml.safe_load(read_text(source, "map"))
    except yaml.YAMLError as exc:
        problem = " ".join(str(getattr(exc, "problem", None) or exc).split())
        raise SeaterBenchError(f"{source}: not valid YAML: {problem}") from None
    if not isinstance(meta, dict):
        raise SeaterBenchError(f"{source}: expected a mapping (a ROS map_server map YAML)")
    image = _map_field(meta, "image", source, str)
    if not isinstance(image, str) or not image:
        raise SeaterBenchError(f"{source}: image: expected the image file's name, got {image!r}")
    resolution = float(_map_field(meta, "resolution", source, float))  # type: ignore[arg-type]
    if not (math.isfinite(resolution) and resolution > 0):
        raise SeaterBenchError(f"{source}: resolution: expected a cell size > 0 [m], got {resolution!r}")
    origin = meta.get("origin", [0.0, 0.0, 0.0])
    if not (
        isinstance(origin, list)
        and len(origin) in (2, 3)
        and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in origin)
    ):
        raise SeaterBenchError(f"{source}: origin: expected [x, y, yaw] numbers, got {origin!r}")
    if len(origin) == 3 and origin[2] != 0:
        raise SeaterBenchError(
            f"{source}: origin: a rotated map (yaw {origin[2]}) is not supported; expected 0"
        )
    occupied_thresh = float(_map_field(meta, "occupied_thresh", source, float))  # type: ignore[arg-type]
    free_thresh = float(_map_field(meta, "free_thresh", source, float))  # type: ignore[arg-type]
    for key, value in (("occupied_thresh", occupied_thresh), ("free_thresh", free_thresh)):
        if not 0.0 <= value <= 1.0:
            raise SeaterBenchError(f"{source}: {key}: expected a probability in [0, 1], got {value!r}")
    if free_thresh >= occupied_thresh:
        raise SeaterBenchError(
            f"{source}: free_thresh: expected below occupied_thresh ({occupied_thresh}), got {free_thresh}"
        )
    negate = meta.get("negate", 0)
    if negate not in (0, 1) or isinstance(negate, float):
        raise SeaterBenchError(f"{source}: negate: expected 0 or 1, got {negate!r}")
    mode = meta.get("mode", "trinary")
    if mode not in MAP_MODES:
        raise SeaterBenchError(
            f"{source}: mode: expected trinary or scale (map_server's modes; raw is not read), got {mode!r}"
        )
    image_path = source.parent / image
    data = read_bytes(image_path, "map")
    try:
        with Image.open(io.BytesIO(data)) as picture:
            if picture.format not in ("PPM", "PNG"):
                raise SeaterBenchError(f"{image_path}: a {picture.format} image; expected a PGM or PNG map")
            if picture.width * picture.height > MAX_MAP_PIXELS:
                raise SeaterBenchError(
                    f"{image_path}: {picture.width} x {picture.height} pixels; expected at most "
                    f"{MAX_MAP_PIXELS} (a coarser map)"
                )
            if picture.mode in ("RGB", "RGBA", "P", "PA", "LA"):
                # map_server averages a colour pixel's channels (alpha left out).
                pixels = np.asarray(picture.convert("RGB"), dtype=float).mean(axis=2)
            else:
                pixels = np.asarray(picture.convert("L"), dtype=float)
            # scale mode: a pixel that is not opaque is unknown, whatever its shade.
            opaque = (
                np.asarray(picture.convert("RGBA"))[:, :, 3] == 255
                if mode == "scale" and _has_alpha(picture)
                else True
            )
    except (UnidentifiedImageError, Image.DecompressionBombError, OSError, ValueError, SyntaxError) as exc:
        reason = " ".join(str(exc).split())[:120] or type(exc).__name__
        raise SeaterBenchError(f"{image_path}: not a readable PGM or PNG image ({reason})") from None
    probability = pixels / 255.0 if negate else (255.0 - pixels) / 255.0
    # Image row 0 is the top of the map; grid row 0 is its lower edge.
    return OccupancyMap(
        np.flipud((probability > occupied_thresh) & opaque), resolution, (float(origin[0]), float(origin[1]))
    )


# map_server's modes read here (nav2_map_server map_io.cpp, loadMapFromFile): with either, a
# cell is lethal (100) when p > occupied_thresh, and `scale` makes a pixel that is not opaque
# unknown and grades the cells between the thresholds 0..99: not lethal, so free here, as the
# unknown cells of trinary are. `raw` (the pixel value as the cell's) is refused.
MAP_MODES = ("trinary", "scale")


def _has_alpha(picture: object) -> bool:
    mode = getattr(picture, "mode", "")
    return mode in ("RGBA", "LA", "PA") or (mode == "P" and "transparency" in getattr(picture, "info", {}))


# A map of at most this many pixels (a 4,000 x 4,000 image; 200 x 200 m at 0.05 m).
MAX_MAP_PIXELS = 16_000_000


def discs_from_cells(occupied: np.ndarray, x0: float, y0: float, cell_m: float, block_m: float) -> np.ndarray:
    """Occupied cells as discs (x, y, r): cells are grouped into square blocks of about block_m;
    every block holding an occupied cell that is not enclosed (one of its 4 neighbour blocks free,
    or it is on the map's edge) becomes the disc circumscribing the block. Enclosed blocks are left
    out: nothing reaches them without crossing a kept disc first."""
    factor = max(1, int(round(block_m / cell_m)))
    rows = -(-occupied.shape[0] // factor)
    cols = -(-occupied.shape[1] // factor)
    padded = np.zeros((rows * factor, cols * factor), dtype=bool)
    padded[: occupied.shape[0], : occupied.shape[1]] = occupied
    blocks = padded.reshape(rows, factor, cols, factor).any(axis=(1, 3))
    around = np.pad(blocks, 1, constant_values=False)
    enclosed = around[:-2, 1:-1] & around[2:, 1:-1] & around[1:-1, :-2] & around[1:-1, 2:]
    keep = np.argwhere(blocks & ~enclosed)
    side = factor * cell_m
    centres = np.column_stack((x0 + (keep[:, 1] + 0.5) * side, y0 + (keep[:, 0] + 0.5) * side))
    return np.column_stack((centres, np.full(len(keep), side * SQRT2 / 2)))
