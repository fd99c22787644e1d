"""The `world:` section of a scenario (docs/worlds.md): which generator builds the worlds, its
parameters, where start and goal are, and the small record of one built world that a RunSpec
carries (WorldInfo).

Models only; worlds.py builds the worlds, occupancy.py holds the grids, difficulty.py the scores.
"""

from __future__ import annotations

from typing import Annotated, Literal, Self

from pydantic import Field, Strict, field_validator, model_validator

from .schema_base import (
    Duration,
    FiniteFloat,
    Frozen,
    Length,
    NonNegativeFloat,
    NonNegativeLength,
    Resolution,
    Speed,
)
from .sensing_schema import PERFECT, Sensing, SensingSection

# Bounds that keep building one world fast and small: at most MAX_WORLD_CELLS grid cells (a
# 20 x 20 m world at 0.05 m is 160,000), at most MAX_REDRAWS redraws, at most MAX_WORLDS worlds.
MAX_WORLD_CELLS = 1_000_000
MAX_REDRAWS = 100
MAX_WORLDS = 10_000
MAX_DISCS = 2_000  # of random_discs: placing them is quadratic in their number
# Loading a scenario (`validate`, `sweep`) builds its first LOAD_CHECKED_WORLDS worlds, so a file
# whose worlds cannot be built fails there with its line; `seater-bench worlds` builds them all.
LOAD_CHECKED_WORLDS = 5
Size = tuple[Length, Length]
Guidance = Literal["none", "waypoints", "path"]
DEFAULT_GUIDANCE: Guidance = "waypoints"  # chosen from measurements: docs/worlds.md#guidance
Point = tuple[FiniteFloat, FiniteFloat]
# BARN's dispersion radius: 3 of its 0.15 m cells (jackal-map-creation difficulty_quant.py).
DISPERSION_RADIUS_M = 0.45
MAX_CROSSING_DISCS = 50


class MovingDiscs(Frozen):
    """`world.moving_discs`: DynaBARN-style discs crossing the start -> goal line."""

    count: Annotated[int, Strict(), Field(ge=0, le=MAX_CROSSING_DISCS)] = 3
    """How many moving discs each world gets."""
    speed_mps: tuple[Speed, Speed] = (0.2, 0.6)
    """Range of their speeds [m/s], drawn uniformly."""
    diameter_m: Length = 0.4
    """Their diameter [m]."""
    time_s: tuple[Duration, Duration] = (2.0, 10.0)
    """Range of the times [s] at which each crosses the line, drawn uniformly."""

    @model_validator(mode="after")
    def _ranges(self) -> Self:
        for name in ("speed_mps", "time_s"):
            low, high = getattr(self, name)
            if low > high:
                raise ValueError(f"{name}: expected [low, high] with low <= high, got [{low}, {high}]")
        return self


class Endpoints(Frozen):
    """Where each world's start and goal are."""

    mode: Literal["fixed", "random", "generator"] = "fixed"
    """`fixed`: the scenario's `start` and `targets`; `random`: drawn per world in free space, at
    least `min_distance_m` apart (start facing the goal, the goal with the same heading; leave
    out `targets`); `generator`: the generator's own (corridor, always: its two ends; narrow_passage: either
    side of the wall, the midpoints of the world's left and right thirds; leave out `targets`)."""
    min_distance_m: NonNegativeLength = 5.0
    """`random`: the least straight-line distance between start and goal [m]."""
    edge_margin_m: NonNegativeLength = 1.0
    """`random`: start and goal are at least this far inside the world's edges [m]."""


class _WorldBase(Frozen):
    seed: Annotated[int, Strict(), Field(ge=0)] = 0
    """The world family's seed: world i, redraw r is drawn from SeedSequence([seed, i, r])."""
    cell_m: Resolution = 0.05
    """Cell size [m] of the occupancy grid the feasibility search and the difficulty use."""
    max_redraws: Annotated[int, Strict(), Field(ge=0, le=MAX_REDRAWS)] = 20
    """How often an unsolvable draw is redrawn from the next sub-seed before the world is an error."""
    endpoints: Endpoints = Field(default_factory=Endpoints)
    """Where start and goal are (fixed, random, or the generator's own)."""
    visibility_range_m: Length = 5.0
    """Rays of the visibility and characteristic-dimension scores end here [m]."""
    dispersion_radius_m: Length = DISPERSION_RADIUS_M
    """The dispersion counts a ray as a wall ray when it meets the inflated map this near [m]
    (BARN: 3 cells of 0.15 m)."""
    guidance: Guidance = DEFAULT_GUIDANCE
    """What the controller is told of the world's shortest path (docs/worlds.md#guidance): `none`
    (the goal alone: what the horizon can do by itself), `waypoints` (the path resampled every
    `waypoint_spacing_m`, followed under `waypoint_switch`, the goal last) or `path` (each step's
    target is the point `lookahead_m` along the path past its point nearest the robot)."""
    waypoint_spacing_m: Resolution = 0.5
    """`waypoints`: the distance between two guide waypoints along the path [m]."""
    lookahead_m: Length = 0.6
    """`path`: how far along the path, past its point nearest the robot, the target is [m]."""
    moving_discs: MovingDiscs | None = None
    """DynaBARN-style discs crossing each run's start -> goal line (crossing_discs.py)."""
    sensing: SensingSection = PERFECT
    """What of the world the controller may see (docs/sensing.md): `perfect` (default: every
    disc), `range` (discs within range_m in line of sight) or `lidar` (rays into a rolling
    occupancy grid, a disc per occupied cell); a block or its kind alone, or a list of them (a
    sweep axis). Collisions and clearance are judged on the whole world."""

    @model_validator(mode="after")
    def _endpoint_modes(self) -> Self:
        generator = getattr(self, "generator", "")
        own = generator in ("corridor", "narrow_passage", "barn")
        if self.endpoints.mode == "generator" and not own:
            raise ValueError(f"endpoints.mode generator: {generator} has no start and goal of its own")
        if generator == "corridor" and self.endpoints.mode != "generator":
            raise ValueError("a corridor's start and goal are its ends: endpoints.mode must be generator")
        if generator == "barn" and self.endpoints.mode != "generator":
            raise ValueError("a BARN world's start and goal are BARN's: endpoints.mode must be generator")
        return self


class _Rectangle(_WorldBase):
    origin_m: Point = (0.0, 0.0)
    """Lower-left corner (x, y) of the world [m]."""
    size_m: Size = (20.0, 20.0)
    """Width and height of the world [m]; the feasibility search stays inside it."""


class RandomDiscs(_Rectangle):
    """Discs placed uniformly at random, apart from each other and from start and goal."""

    generator: Literal["random_discs"]
    """Discs of random radius, placed uniformly in the world."""
    count: Annotated[int, Strict(), Field(ge=0, le=MAX_DISCS)] | None = None
    """How many discs, at most 2000 (give count or density_per_m2)."""
    density_per_m2: (
        NonNegativeFloat | Annotated[tuple[NonNegativeFloat, ...], Field(min_length=1, max_length=100)] | None
    ) = None
    """Discs per square metre of the world (give count or density_per_m2); a list of densities:
    world i has the (i mod length)-th, so one world axis covers several densities."""
    radius_m: tuple[Length, Length] = (0.1, 0.4)
    """Smallest and largest disc radius [m], drawn uniformly."""
    min_gap_m: NonNegativeLength = 0.0
    """Least surface-to-surface gap between two discs [m]."""
    clear_radius_m: NonNegativeLength = 1.0
    """No disc surface comes closer than this to the start or the goal [m]."""

    @field_validator("radius_m")
    @classmethod
    def _smallest_first(cls, radii: tuple[float, float]) -> tuple[float, float]:
        if radii[0] > radii[1]:
            raise ValueError("expected [smallest, largest]")
        return radii

    @model_validator(mode="after")
    def _count_or_density(self) -> Self:
        if (self.count is None) == (self.density_per_m2 is None):
            raise ValueError("give either count or density_per_m2")
        densities = (
            self.density_per_m2 if isinstance(self.density_per_m2, tuple) else (self.density_per_m2 or 0.0,)
        )
        most = max(densities) * self.size_m[0] * self.size_m[1]
        if most > MAX_DISCS:
            raise ValueError(
                f"density_per_m2 gives {most:.0f} discs in this world; expected at most {MAX_DISCS}"
            )
        return self


class Corridor(_WorldBase):
    """A corridor of walls made of discs, from the start with `bends` right-angle bends."""

    generator: Literal["corridor"]
    """A walled corridor; its world is its bounding box with a 1 m margin."""
    width_m: Length = 1.0
    """Clear width between the wall discs' surfaces [m]."""
    length_m: Length = 12.0
    """Length of the centre line from its start to its end [m]; each leg's share is drawn
    (uniform weights in [0.6, 1.4], normalised), so worlds differ in more than their turns."""
    bends: Annotated[int, Strict(), Field(ge=0, le=20)] = 1
    """How many right-angle bends; each turns left or right at random."""
    wall_disc_diameter_m: Resolution = 0.2
    """Diameter of the discs the walls are made of, placed touching [m]."""
    endpoints: Endpoints = Field(default_factory=lambda: Endpoints(mode="generator"))
    """Where start and goal are (default: the corridor's two ends, 0.5 m inside)."""


class NarrowPassage(_Rectangle):
    """A wall of discs across the world with one gap, at a random height."""

    generator: Literal["narrow_passage"]
    """A wall across the middle of the world with one gap."""
    gap_m: Length = 0.6
    """Clear width of the gap between the wall discs' surfaces [m]."""
    wall_disc_diameter_m: Resolution = 0.2
    """Diameter of the discs the wall is made of, placed touching [m]."""
    size_m: Size = (10.0, 10.0)
    """Width and height of the world [m]; the wall is at half the width."""
    endpoints: Endpoints = Field(default_factory=lambda: Endpoints(mode="generator"))
    """Where start and goal are (default: either side of the wall)."""


class Cellular(_Rectangle):
    """BARN's cellular automaton (Perille et al. 2020): random fill, then smoothing passes."""

    generator: Literal["cellular"]
    """Cells filled at random, then smoothed by neighbour counts (BARN's worlds)."""
    fill_ratio: Annotated[float, Field(ge=0, le=1)] = 0.15
    """Probability that a cell starts filled."""
    smoothing_passes: Annotated[int, Strict(), Field(ge=0, le=20)] = 4
    """Passes of the rule: a cell with >= fill_neighbours filled neighbours (of 8) is filled, one
    with <= clear_neighbours is cleared."""
    fill_neighbours: Annotated[int, Strict(), Field(ge=0, le=8)] = 5
    """Filled neighbours that fill a cell."""
    clear_neighbours: Annotated[int, Strict(), Field(ge=0, le=8)] = 1
    """Filled neighbours at or below which a cell is cleared."""
    automaton_cell_m: Resolution = 0.3
    """Side of one automaton cell [m] (BARN: 0.15 m on a 30 x 30 grid); one disc per cell."""
    size_m: Size = (9.0, 9.0)
    """Width and height of the world [m]."""


class MapWorld(_WorldBase):
    """A ROS map_server map (its YAML and a PGM or PNG image), made into discs."""

    generator: Literal["map"]
    """An occupancy map read from a file."""
    map_file: Annotated[str, Field(min_length=1, max_length=4096)]
    """The map's YAML file (image, resolution, origin, occupied_thresh, free_thresh, negate), relative
    to the scenario file's folder."""
    disc_cell_m: Resolution = 0.2
    """Occupied cells are grouped into squares of this side, one disc each (docs/worlds.md)."""


class Disc(Frozen):
    """One disc of a disc-list world."""

    x: FiniteFloat
    """Centre x [m]."""
    y: FiniteFloat
    """Centre y [m]."""
    diameter_m: Length
    """Diameter [m]."""


class DiscList(_WorldBase):
    """A fixed world of discs: listed inline (`discs`) or in a CSV file (`discs_file`)."""

    generator: Literal["disc_list"]
    """Discs given, not drawn: the same world at every index."""
    discs: Annotated[tuple[Disc, ...], Field(max_length=MAX_DISCS)] | None = None
    """The discs, each {x, y, diameter_m} (give discs or discs_file)."""
    discs_file: Annotated[str, Field(min_length=1, max_length=4096)] | None = None
    """A CSV file of discs with the header x,y,diameter_m, relative to the scenario file's folder
    (give discs or discs_file)."""
    origin_m: Point | None = None
    """Lower-left corner of the world [m]; default: the bounding box of discs, start and targets, 1 m
    wider on every side."""
    size_m: Size | None = None
    """Width and height of the world [m] (with origin_m); default: that bounding box's."""

    @model_validator(mode="after")
    def _one_source(self) -> Self:
        if (self.discs is None) == (self.discs_file is None):
            raise ValueError("give either discs or discs_file")
        if (self.origin_m is None) != (self.size_m is None):
            raise ValueError("give origin_m and size_m together, or neither (the bounding box)")
        return self


class BarnDataset(_WorldBase):
    """BARN's own worlds (the-barn-challenge), read from the folder of its files that you cloned."""

    generator: Literal["barn"]
    """BARN world i for world index i, with BARN's start, goal and reference path."""
    dataset_dir: Annotated[str, Field(min_length=1, max_length=4096)]
    """BARN's worlds folder (the-barn-challenge's jackal_helper/worlds/BARN: world_<i>.world and
    path_files/path_<i>.npy), relative to the scenario file's folder. Not shipped: clone it."""
    endpoints: Endpoints = Field(default_factory=lambda: Endpoints(mode="generator"))
    """Where start and goal are: BARN's own (run.py's, the only mode)."""


World = Annotated[
    RandomDiscs | Corridor | NarrowPassage | Cellular | MapWorld | DiscList | BarnDataset,
    Field(discriminator="generator"),
]


class MapCells(Frozen):
    """A map world's occupied cells as its runs record them: the geometry that judges a map run's
    clearance and collisions (the discs are only the controller's), and that its shortest path
    avoids. Exact and self-contained: a worker, or a rerun from the record, needs no map file."""

    resolution_m: Resolution
    """Cell size [m]."""
    origin_m: Point
    """Lower-left corner (x, y) of cell (0, 0) [m]."""
    rows: Annotated[int, Strict(), Field(ge=1)]
    """Rows of cells; row 0 is the map's lower edge."""
    cols: Annotated[int, Strict(), Field(ge=1)]
    """Columns of cells."""
    run_lengths: tuple[int, ...]
    """The cells row by row (row 0 first, each from its lowest x) as the lengths of alternating
    runs of free and occupied cells, free first (occupancy.run_lengths)."""


class WorldInfo(Frozen):
    """One built world as a run records it: what it is, how hard it is, and its shortest path."""

    generator: str
    """The generator that built it."""
    index: int
    """Its index on the scenario's world axis (grid.world)."""
    redraws: int
    """Unsolvable draws redrawn before this one."""
    obstacles: int
    """How many discs it has."""
    shortest_path_m: float
    """Length of the shortest path from start to goal [m]: exact, among the discs (a map: the
    occupied cells) grown by the robot's radius + safety margin (shortest_path.py)."""
    closest_obstacle_m: float
    """Mean distance from the path to the nearest obstacle surface [m] (BARN)."""
    average_visibility_m: float
    """Mean ray length from the path before a ray meets the inflated map [m] (BARN)."""
    dispersion: float
    """Mean number of changes between wall rays and open rays round each path point (BARN)."""
    characteristic_dimension_m: float
    """Mean over the path of the narrowest axis (two opposite rays) through each point [m] (BARN)."""
    tortuosity: float
    """Shortest path length / straight-line start-goal distance (arc-chord ratio)."""
    path: tuple[tuple[float, float], ...] = ()
    """The shortest path as (x, y) points about 0.25 m apart, start to goal."""
    guidance: Guidance = "none"
    """What the controller was told of the path (the scenario's `world.guidance`)."""
    lookahead_m: float = 0.0
    """`path` guidance: the lookahead along the path [m] (0 otherwise)."""
    cells: MapCells | None = None
    """A map world's occupied cells (None for a world of discs)."""
    reference_path_m: float | None = None
    """A world imported from BARN: the length of BARN's reference path (its start, the world's path
    file, its goal) that barn_score measures t* on [m]; None elsewhere (barn_score uses L*)."""
    sensing: Sensing = PERFECT
    """What of the world the controller saw: one block of the scenario's `world.sensing`."""

    def as_metrics(self) -> dict[str, float | str]:
        """The world's numbers under their metric-registry names (the `world_*` metrics); the
        guidance is a word, so tables can group by it."""
        return {
            "world_guidance": self.guidance,
            "world_sensing": self.sensing.label(),
            "world_shortest_path_m": self.shortest_path_m,
            "world_redraws": float(self.redraws),
            "world_closest_obstacle_m": self.closest_obstacle_m,
            "world_average_visibility_m": self.average_visibility_m,
            "world_dispersion": self.dispersion,
            "world_characteristic_dimension_m": self.characteristic_dimension_m,
            "world_tortuosity": self.tortuosity,
        }
