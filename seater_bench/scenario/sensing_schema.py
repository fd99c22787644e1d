"""`world.sensing:` what obstacles of its world the controller may see (sim/sensing.py,
docs/sensing.md).

- `perfect` (the default): every disc of the world, as before;
- `range`: the discs within `range_m` of the robot and in its line of sight;
- `lidar`: `rays` rays over `fov_deg` with range noise, whose hits fill a rolling occupancy grid
  around the robot; the controller sees a disc per occupied cell.

A block may be given as its kind alone (`sensing: lidar`: every default, a Jackal's on BARN), and
`sensing` may be a list of blocks: a sweep axis, each run's spec holding one block (in
`world.sensing` of the run's WorldInfo). The truth (collisions, clearance, the verdict) is always
the whole world. A scenario with an `obstacles:` list and no `world:` has perfect knowledge.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal, Self

from pydantic import BeforeValidator, Field, Strict, model_validator

from .schema_base import (
    Frozen,
    Length,
    NonNegativeDuration,
    NonNegativeFloat,
    NonNegativeLength,
    PositiveFloat,
    Resolution,
)

MAX_RAYS = 10_000
MAX_MAP_CELLS_PER_SIDE = 1_000  # the rolling window: at most 10^6 cells
MAX_SENSING_VARIANTS = 20
MAX_NOISE_M = 10.0


class Perfect(Frozen):
    """Every disc of the world (the obstacle list the controller had before sensing existed)."""

    kind: Literal["perfect"] = "perfect"
    """`perfect`: the controller sees every disc."""

    def label(self) -> str:
        return "perfect"


class RangeSensing(Frozen):
    """The discs the robot can see: within range_m, not hidden behind another disc."""

    kind: Literal["range"]
    """`range`: discs within range_m and in line of sight."""
    range_m: Length = 5.0
    """A disc is seen when its nearest surface point is at most this far from the robot's centre [m]."""
    memory_s: NonNegativeDuration | None = None
    """How long a disc out of sight stays known [s]: None (default) remembers every disc once
    seen; 0 keeps only what is in sight at this step."""

    def label(self) -> str:
        return f"range {_number(self.range_m)} m" + _memory_label(self.memory_s)


class Lidar(Frozen):
    """A planar lidar and the rolling occupancy grid its hits fill. Defaults: the Jackal's
    Hokuyo UST-10 as BARN simulates it (docs/sensing.md#the-jackals-lidar)."""

    kind: Literal["lidar"]
    """`lidar`: rays, a local occupancy grid, a disc per occupied cell."""
    rays: Annotated[int, Strict(), Field(ge=1, le=MAX_RAYS)] = 720
    """Rays per scan, evenly from -fov_deg/2 to +fov_deg/2 about the heading (both ends included)."""
    fov_deg: Annotated[PositiveFloat, Field(le=360.0)] = 270.0
    """Field of view [deg], centred on the robot's heading."""
    range_m: Length = 30.0
    """Longest range [m]: a ray that meets nothing nearer returns nothing."""
    range_min_m: NonNegativeLength = 0.1
    """Shortest range [m]: a nearer return is dropped (the sensor's blind zone)."""
    noise_sigma_m: Annotated[NonNegativeFloat, Field(le=MAX_NOISE_M)] = 0.001
    """Standard deviation of the N(0, sigma^2) noise on each return's range [m], seeded by the run."""
    map_cell_m: Resolution = 0.05
    """Cell side of the local occupancy grid [m] (ROS 1 costmap_2d's default resolution); each
    occupied cell is a disc of radius map_cell_m / sqrt(2) (the cell's circumscribed circle)."""
    map_size_m: Length = 10.0
    """Side of the square window of the grid, centred on the robot [m] (costmap_2d's default
    width and height): cells leaving it are forgotten."""
    memory_s: NonNegativeDuration | None = None
    """How long an occupied cell without a new hit stays occupied [s]: None (default) keeps it
    while it is inside the window; 0 keeps only this scan's hits."""

    @model_validator(mode="after")
    def _consistent(self) -> Self:
        if self.range_min_m >= self.range_m:
            raise ValueError(
                f"range_min_m {self.range_min_m:g} must be below range_m {self.range_m:g}; expected a "
                "blind zone shorter than the range"
            )
        side = self.map_size_m / self.map_cell_m
        if side > MAX_MAP_CELLS_PER_SIDE:
            raise ValueError(
                f"map_size_m / map_cell_m is {side:.0f} cells a side; expected at most "
                f"{MAX_MAP_CELLS_PER_SIDE} (a coarser map_cell_m or a smaller map_size_m)"
            )
        return self

    def label(self) -> str:
        """`lidar RAYSxFOV deg RANGE m sigma S m`, then every other setting that is not its
        default (`map_cell_m 0.02`), then the memory: two blocks have two labels."""
        others = "".join(
            f" {name} {_number(getattr(self, name))}"
            for name in ("range_min_m", "map_cell_m", "map_size_m")
            if getattr(self, name) != type(self).model_fields[name].default
        )
        return (
            f"lidar {self.rays}x{_number(self.fov_deg)} deg {_number(self.range_m)} m "
            f"sigma {_number(self.noise_sigma_m)} m" + others + _memory_label(self.memory_s)
        )

    @property
    def disc_radius_m(self) -> float:
        """The radius of an occupied cell's disc: its circumscribed circle."""
        return self.map_cell_m / math.sqrt(2.0)


def _number(value: float) -> str:
    """A setting as a label shows it: short (5, 0.001), exact where short would round."""
    short = f"{value:g}"
    return short if float(short) == value else repr(float(value))


def _memory_label(memory_s: float | None) -> str:
    return "" if memory_s is None else f" memory {_number(memory_s)} s"


def _kind_word(value: object) -> object:
    # `sensing: lidar` is the lidar block with every default.
    return {"kind": value} if isinstance(value, str) else value


Sensing = Annotated[
    Perfect | RangeSensing | Lidar,
    Field(discriminator="kind"),
    BeforeValidator(_kind_word),
]
SensingSection = (
    Sensing | Annotated[tuple[Sensing, ...], Field(min_length=1, max_length=MAX_SENSING_VARIANTS)]
)
PERFECT = Perfect()


def sensing_variants(section: SensingSection) -> list[Perfect | RangeSensing | Lidar]:
    """The blocks of a world's sensing axis, in order (one block: itself)."""
    return list(section) if isinstance(section, tuple) else [section]


def sensing_problems(section: SensingSection, vehicle_radius_m: float) -> str | None:
    """What no run could do with this section: the same block twice, or a range that the
    robot's own body covers (it would see nothing beyond itself)."""
    blocks = sensing_variants(section)
    for index, block in enumerate(blocks):
        if block in blocks[:index]:
            return f"block {index} is block {blocks.index(block)} again; expected distinct blocks"
        reach = getattr(block, "range_m", None)
        if reach is not None and reach < vehicle_radius_m:
            where = f"block {index}: " if len(blocks) > 1 else ""
            return (
                f"{where}range_m {reach:g} is below the robot's radius {vehicle_radius_m:g} m; "
                "expected a range that reaches past the robot"
            )
    return None


def sensing_refusal(section: SensingSection, generator: str, moving: bool, transport: str) -> str | None:
    """Where a sensing other than `perfect` cannot apply, in one line (None: it can)."""
    if all(block.kind == "perfect" for block in sensing_variants(section)):
        return None
    if generator == "map":
        return (
            "sensing range/lidar needs a world of discs: a map world's truth is its cells, which the "
            "sensor does not see; expected sensing: perfect"
        )
    if moving:
        return "sensing range/lidar sees static discs only; expected no moving_discs, or sensing: perfect"
    if transport != "inprocess":
        return "sensing range/lidar needs transport inprocess (the ROS simulator publishes every obstacle)"
    return None
