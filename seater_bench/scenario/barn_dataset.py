"""BARN's worlds as BARN ships them (docs/worlds.md#barn): the-barn-challenge's Gazebo world files
(`world_<i>.world`, one static cylinder model per obstacle) and path files
(`path_files/path_<i>.npy`, the reference path as (row, column) cells), read from a folder the
user cloned. Nothing of BARN's data ships with this package.

The constants are BARN's own (the-barn-challenge, commit bf5a226, run.py): the start and goal of
worlds 0-299, the 1 m goal region, and path_coord_to_gazebo_coord, which turns a path cell into
Gazebo coordinates; the reference path runs start -> path cells -> goal, as run.py measures it.
"""

from __future__ import annotations

import io
import math
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import SeaterBenchError
from ..files import read_bytes, read_text

# run.py, worlds 0-299: INIT_POSITION and GOAL_POSITION (relative to the start), in metres.
BARN_START = (-2.25, 3.0, 1.57)
BARN_GOAL = (BARN_START[0] + 0.0, BARN_START[1] + 10.0, BARN_START[2])
BARN_GOAL_RADIUS_M = 1.0  # run.py ends a trial as a success within 1 m of the goal
BARN_WORLDS = 300  # static worlds 0-299 (300-359 are DynaBARN's, with no path file)
# run.py's path_coord_to_gazebo_coord: a cell (row, column) of the path is at
# (row * 2 R + R_SHIFT, column * 2 R + C_SHIFT), R the cylinders' radius.
BARN_CELL_RADIUS_M = 0.075
R_SHIFT_M = -BARN_CELL_RADIUS_M - 30 * BARN_CELL_RADIUS_M * 2
C_SHIFT_M = BARN_CELL_RADIUS_M + 5
# The rectangle the robot's centre stays in: the containment walls' and the obstacle field's outer
# edges across (x), from behind the start to past the goal region (y).
BARN_RECTANGLE = (-4.5, 0.0, 4.5, BARN_GOAL[1] + BARN_GOAL_RADIUS_M)
MAX_CYLINDERS = 5_000
MAX_PATH_CELLS = 100_000


@dataclass(frozen=True)
class BarnWorld:
    """One BARN world: its cylinders as discs (x, y, r), its reference path (start, the path
    file's cells in Gazebo coordinates, goal) and that path's length [m]."""

    discs: np.ndarray
    reference_path: np.ndarray
    reference_length_m: float


def world_file(folder: str | Path, index: int) -> Path:
    return Path(folder) / f"world_{index}.world"


def path_file(folder: str | Path, index: int) -> Path:
    return Path(folder) / "path_files" / f"path_{index}.npy"


def check_folder(folder: str | Path) -> None:
    """SeaterBenchError unless `folder` is a folder (BARN's, cloned by the user)."""
    if not Path(folder).is_dir():
        raise SeaterBenchError(
            f"{folder}: no such folder; expected BARN's worlds folder (world_<i>.world and "
            "path_files/path_<i>.npy: the-barn-challenge's jackal_helper/worlds/BARN, cloned by you)"
        )


def read_barn_world(folder: str | Path, index: int) -> BarnWorld:
    """BARN world `index` from `folder`; one-line SeaterBenchError for a missing folder or file,
    an index BARN does not have, or a file not in BARN's format."""
    check_folder(folder)
    if not 0 <= index < BARN_WORLDS:
        raise SeaterBenchError(
            f"{folder}: world {index}: expected a BARN world index 0-{BARN_WORLDS - 1} (static worlds)"
        )
    for needed in (world_file(folder, index), path_file(folder, index)):
        if not needed.is_file():
            raise SeaterBenchError(f"{needed}: no such file; expected BARN world {index}'s file here")
    discs = read_cylinders(world_file(folder, index))
    cells = read_path_cells(path_file(folder, index))
    reference = np.vstack((BARN_START[:2], path_points(cells), BARN_GOAL[:2]))
    length = float(np.hypot(*np.diff(reference, axis=0).T).sum())
    return BarnWorld(discs, reference, length)


def path_points(cells: np.ndarray) -> np.ndarray:
    """Path cells (row, column) in Gazebo coordinates (x, y) [m], as run.py converts them."""
    cells = np.asarray(cells, dtype=float).reshape(-1, 2)
    step = 2 * BARN_CELL_RADIUS_M
    return np.column_stack((cells[:, 0] * step + R_SHIFT_M, cells[:, 1] * step + C_SHIFT_M))


def read_path_cells(path: Path) -> np.ndarray:
    """A BARN path file: a NumPy .npy array of n >= 1 (row, column) integer pairs."""
    data = read_bytes(path, "map")
    try:
        cells = np.load(io.BytesIO(data), allow_pickle=False)
    except (ValueError, OSError, EOFError) as exc:
        reason = " ".join(str(exc).split())[:120]
        raise SeaterBenchError(
            f"{path}: not a NumPy .npy array ({reason}); expected BARN's path file"
        ) from None
    if not isinstance(cells, np.ndarray) or cells.ndim != 2 or cells.shape[1] != 2 or len(cells) == 0:
        shape = getattr(cells, "shape", None)
        raise SeaterBenchError(f"{path}: an array of shape {shape}; expected (n, 2) path cells (row, column)")
    if len(cells) > MAX_PATH_CELLS:
        raise SeaterBenchError(f"{path}: {len(cells)} path cells; expected at most {MAX_PATH_CELLS}")
    if cells.dtype.kind not in "iu":
        raise SeaterBenchError(f"{path}: {cells.dtype} values; expected integer (row, column) cells")
    if np.abs(cells).max() > 10_000:
        raise SeaterBenchError(f"{path}: a cell index beyond 10000; expected BARN's grid cells")
    return cells.astype(np.int64)


def read_cylinders(path: Path) -> np.ndarray:
    """The static cylinders of a BARN (Gazebo SDF) world file as discs (x, y, r): every model
    directly in the world whose collision geometry is a cylinder, at its pose; the ground plane
    is left out. Any other collision geometry is refused: BARN's worlds have none."""
    text = read_text(path, "map")
    if "<!DOCTYPE" in text or "<!ENTITY" in text:
        raise SeaterBenchError(f"{path}: has a DOCTYPE or ENTITY; expected BARN's plain SDF world")
    try:
        root = ElementTree.fromstring(text)
    except ElementTree.ParseError as exc:
        line = exc.position[0]
        raise SeaterBenchError(
            f"{path}:{line}: not well-formed XML; expected BARN's SDF world file"
        ) from None
    world = root.find("world")
    if root.tag != "sdf" or world is None:
        raise SeaterBenchError(f"{path}: no <sdf><world>; expected BARN's SDF world file")
    discs = [disc for model in world.findall("model") if (disc := _cylinder(path, model)) is not None]
    if len(discs) > MAX_CYLINDERS:
        raise SeaterBenchError(f"{path}: {len(discs)} cylinders; expected at most {MAX_CYLINDERS}")
    return np.array(discs, dtype=float).reshape(-1, 3)


def _cylinder(path: Path, model: ElementTree.Element) -> tuple[float, float, float] | None:
    name = model.get("name", "?")
    geometry = model.find("link/collision/geometry")
    if geometry is None or geometry.find("plane") is not None:
        return None
    if geometry.find("cylinder") is None:
        raise SeaterBenchError(f"{path}: model {name}: expected a cylinder (BARN's obstacles are cylinders)")
    radius = _number(path, name, "radius", geometry.findtext("cylinder/radius"))
    if not radius > 0:
        raise SeaterBenchError(f"{path}: model {name}: radius: expected > 0 [m], got {radius!r}")
    pose = (model.findtext("pose") or "").split()
    if len(pose) != 6:
        raise SeaterBenchError(f"{path}: model {name}: pose: expected 6 numbers (x y z roll pitch yaw)")
    x, y = (_number(path, name, "pose", value) for value in pose[:2])
    return x, y, radius


def _number(path: Path, name: str, field: str, text: str | None) -> float:
    try:
        value = float(text or "nan")
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or abs(value) > 1e6:
        raise SeaterBenchError(f"{path}: model {name}: {field}: expected a finite number, got {text!r}")
    return value
