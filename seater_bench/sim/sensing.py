"""The robot's sensor (world.sensing, docs/sensing.md): which of its world's discs the controller
may see at a step. The truth (collisions, clearance, the verdict) never passes through here.

- `range`: disc j is in sight when its nearest surface point is within range_m of the robot's
  centre and one of three sight lines (to its centre and to its two tangent points) meets no
  other disc first (visible_discs); seen discs are remembered for memory_s.
- `lidar`: rays from the robot's true pose meet the discs (scan_ranges: each ray's first hit,
  vectorised over the rays a disc's angular extent covers), each return gets N(0, sigma^2)
  range noise from the run's sensing stream, and the hits, placed in the world by the
  *measured* pose, mark cells of a rolling occupancy grid (LocalMap); the controller sees one
  disc per occupied cell (its circumscribed circle).

Sensor.rows gives the controller's obstacle rows (x, y, keep-out radius) for one step.
"""

from __future__ import annotations

import math

import numpy as np

from ..control.obstacle_slots import PARKED_KEEP_OUT
from ..scenario.sensing_schema import Lidar, Perfect, RangeSensing
from ..scenario.spec import RunSpec

# The sensing noise's own stream: SeedSequence(spec.seed)'s fourth child (localisation and
# control are the first two, the actuator's noise the third), so adding a sensor changes no
# other draw.
SENSING_STREAM = 3
# Slack of the time comparisons of the memory rule (times are multiples of dt).
_SAME_TIME_S = 1e-9


def sensing_rng(spec: RunSpec) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(spec.seed, spawn_key=(SENSING_STREAM,)))


def ray_angles(lidar: Lidar) -> np.ndarray:
    """The rays' angles relative to the heading [rad]: rays values from -fov/2 to +fov/2, both
    ends included (as Gazebo's ray sensor spaces its samples); a single ray points ahead."""
    half = math.radians(lidar.fov_deg) / 2.0
    return np.zeros(1) if lidar.rays == 1 else np.linspace(-half, half, lidar.rays)


def scan_ranges(pose: np.ndarray, angles: np.ndarray, discs: np.ndarray) -> np.ndarray:
    """Per ray (angles relative to pose's heading, evenly spaced): the distance from pose's
    (x, y) to the first disc (x, y, r) the ray meets, inf where it meets none.

    For a ray p + t u (|u| = 1) and a disc (c, r): t = -b - sqrt(b^2 - q) with b = (p - c).u and
    q = |p - c|^2 - r^2, a hit where b^2 >= q and t >= 0 (0 from inside the disc). Only the
    rays inside a disc's angular extent, bearing +- asin(r / d), are tried against it."""
    count = len(angles)
    ranges = np.full(count, np.inf)
    if not len(discs) or not count:
        return ranges
    x, y, heading = float(pose[0]), float(pose[1]), float(pose[2])
    dx, dy, r = discs[:, 0] - x, discs[:, 1] - y, discs[:, 2]
    d2 = dx * dx + dy * dy
    d = np.sqrt(d2)
    inside = d <= r
    half = np.arcsin(np.minimum(r / np.maximum(d, 1e-300), 1.0))
    first = float(angles[0])
    step = float(angles[1] - angles[0]) if count > 1 else 1.0
    centre = float(angles[-1] - first) / 2.0
    # Bearings from the first ray in [centre - pi, centre + pi): the fan [0, span] lies inside.
    back_low, back_high = centre - math.pi, centre + math.pi
    bearing = (np.arctan2(dy, dx) - heading - first - back_low) % (2.0 * math.pi) + back_low
    lows, highs = bearing - half, bearing + half
    which = np.arange(len(discs))
    # An extent across the back (centre +- pi) also enters the fan from its other side.
    back = np.flatnonzero((lows < back_low) | (highs >= back_high))
    if len(back):
        shift = np.where(lows[back] < back_low, 2.0 * math.pi, -2.0 * math.pi)
        lows = np.concatenate([lows, lows[back] + shift])
        highs = np.concatenate([highs, highs[back] + shift])
        which = np.concatenate([which, back])
    start = np.maximum(np.ceil(lows / step), 0).astype(np.int64)
    stop = np.minimum(np.floor(highs / step), count - 1).astype(np.int64) + 1
    if inside.any():  # from inside a disc every ray meets it (at 0)
        whole = inside[which]
        start[whole], stop[whole] = 0, count
    keep = stop > start
    start, stop, which = start[keep], stop[keep], which[keep]
    if not len(which):
        return ranges
    # Each disc's rays start..stop-1, one pair each, laid end to end.
    lengths = stop - start
    ends = np.cumsum(lengths)
    owner = np.repeat(which, lengths)
    ray = np.arange(int(ends[-1])) + np.repeat(start - ends + lengths, lengths)
    theta = heading + angles
    b = -(dx[owner] * np.cos(theta)[ray] + dy[owner] * np.sin(theta)[ray])  # (p - c).u
    q = d2[owner] - r[owner] * r[owner]
    disc = b * b - q
    t = np.where(q <= 0.0, 0.0, -b - np.sqrt(np.maximum(disc, 0.0)))
    hit = (disc >= 0.0) & (t >= 0.0)
    np.minimum.at(ranges, ray[hit], t[hit])
    return ranges


def _segments_blocked(
    origin: np.ndarray, ends: np.ndarray, owners: np.ndarray, discs: np.ndarray
) -> np.ndarray:
    """Per segment origin -> ends[s]: whether a disc other than owners[s] meets it."""
    cx, cy, r = discs[:, 0], discs[:, 1], discs[:, 2]
    ax, ay = float(origin[0]), float(origin[1])
    ux, uy = ends[:, 0:1] - ax, ends[:, 1:2] - ay  # (S, 1)
    length2 = ux * ux + uy * uy
    s = ((cx - ax) * ux + (cy - ay) * uy) / np.where(length2 > 0, length2, 1.0)
    s = np.clip(s, 0.0, 1.0)
    px, py = ax + s * ux - cx, ay + s * uy - cy
    meets = px * px + py * py < r * r
    meets[np.arange(len(owners)), owners] = False
    return meets.any(axis=1)


def visible_discs(position: np.ndarray, discs: np.ndarray, range_m: float) -> np.ndarray:
    """Which discs (x, y, r) are in sight from `position`: the nearest surface point within
    range_m, and a sight line to the centre or to either tangent point that no other disc meets.
    A disc the robot stands in is in sight."""
    if not len(discs):
        return np.zeros(0, dtype=bool)
    x, y = float(position[0]), float(position[1])
    dx, dy, r = discs[:, 0] - x, discs[:, 1] - y, discs[:, 2]
    d = np.hypot(dx, dy)
    near = d - r <= range_m
    inside = d <= r
    candidates = np.flatnonzero(near & ~inside)
    seen = inside.copy()
    if not len(candidates):
        return seen
    dc, rc = d[candidates], r[candidates]
    bearing = np.arctan2(dy[candidates], dx[candidates])
    half = np.arcsin(rc / dc)
    tangent = np.sqrt(np.maximum(dc * dc - rc * rc, 0.0))
    ends = [discs[candidates, :2]]
    for sign in (-1.0, 1.0):
        angle = bearing + sign * half
        ends.append(np.column_stack([x + tangent * np.cos(angle), y + tangent * np.sin(angle)]))
    # A disc blocks a sight line only if it starts nearer than the line's end: within range_m
    # plus the largest candidate's radius. Only those are tried (indices kept for the owners).
    blockers = np.flatnonzero(d - r <= range_m + rc.max())
    owners = np.searchsorted(blockers, np.tile(candidates, 3))
    blocked = _segments_blocked(position, np.vstack(ends), owners, discs[blockers])
    seen[candidates] = ~blocked.reshape(3, -1).all(axis=0)
    return seen


class LocalMap:
    """The rolling occupancy grid: world-aligned cells of side map_cell_m; a cell is occupied
    from a hit in it until it leaves the map_size_m window around the robot, or, with memory_s,
    until memory_s passes without a new hit. No ray clears a cell (the world is static: a hit is
    off by the range noise at most). Cells are kept as sorted int64 keys (row << 32 | column)."""

    def __init__(self, lidar: Lidar):
        self.lidar = lidar
        self.keys = np.zeros(0, dtype=np.int64)
        self.last_hit = np.zeros(0)

    def update(self, points: np.ndarray, centre: np.ndarray, time_s: float) -> None:
        """Mark the cells of this scan's hit points (world frame), then forget what the window
        around `centre` and the memory rule drop."""
        cell = self.lidar.map_cell_m
        indices = np.floor(points / cell).astype(np.int64)
        new = (indices[:, 0] << 32) + (indices[:, 1] + _COLUMN_OFFSET)
        # New keys first: np.unique keeps each key's first place, so a new hit's time wins.
        keys, first = np.unique(np.concatenate([new, self.keys]), return_index=True)
        times = np.concatenate([np.full(len(new), time_s), self.last_hit])[first]
        rows, cols = _cell_indices(keys)
        half = self.lidar.map_size_m / 2.0
        keep = (np.abs((rows + 0.5) * cell - centre[0]) <= half) & (
            np.abs((cols + 0.5) * cell - centre[1]) <= half
        )
        if self.lidar.memory_s is not None:
            keep &= time_s - times <= self.lidar.memory_s + _SAME_TIME_S
        self.keys, self.last_hit = keys[keep], times[keep]

    def discs(self) -> np.ndarray:
        """(n, 3): each occupied cell as its circumscribed disc (centre x, y, radius), in the
        cells' order (by row index, then column)."""
        rows, cols = _cell_indices(self.keys)
        cell = self.lidar.map_cell_m
        return np.column_stack(
            [(rows + 0.5) * cell, (cols + 0.5) * cell, np.full(len(rows), self.lidar.disc_radius_m)]
        )


_COLUMN_OFFSET = 1 << 31  # a column index in [-2^31, 2^31) as the key's low 32 bits


def _cell_indices(keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(row, column) cell indices of keys (row << 32) + column + 2^31."""
    return keys >> 32, (keys & 0xFFFFFFFF) - _COLUMN_OFFSET


class Sensor:
    """One run's sensor: each step, the obstacle rows (x, y, keep-out radius) the controller may
    use. `stable`: whether row i is always the same obstacle (range: the world's discs, unseen
    ones parked) or rows are rebuilt each scan (lidar: the map's cells)."""

    def __init__(self, spec: RunSpec, keep_outs: np.ndarray):
        assert spec.world is not None and not isinstance(spec.world.sensing, Perfect)  # sensor_for
        self.sensing = spec.world.sensing
        self.keep_outs = keep_outs
        self.discs = np.array([(o.x, o.y, o.diameter_m / 2) for o in spec.obstacles], dtype=float).reshape(
            -1, 3
        )
        self.inflation_m = spec.vehicle.radius_m + spec.safety_margin_m
        self.stable = isinstance(self.sensing, RangeSensing)
        self.last_seen = np.full(len(self.discs), -np.inf)
        if isinstance(self.sensing, Lidar):
            self.angles = ray_angles(self.sensing)
            self.map = LocalMap(self.sensing)
            self.rng = sensing_rng(spec)

    def rows(self, truth: np.ndarray, measured: np.ndarray, time_s: float) -> np.ndarray:
        """This step's rows: range, the world's keep-outs with the unknown ones parked far away
        (so every row stays its disc); lidar, the local map's discs, inflated by the robot's
        radius and the safety margin. truth: the pose the sensor is at; measured: where the robot
        thinks it is (lidar hits are placed from it)."""
        sensing = self.sensing
        if isinstance(sensing, RangeSensing):
            seen = visible_discs(truth, self.discs, sensing.range_m)
            self.last_seen[seen] = time_s
            memory = math.inf if sensing.memory_s is None else sensing.memory_s + _SAME_TIME_S
            known = np.isfinite(self.last_seen) & (time_s - self.last_seen <= memory)
            return park(self.keep_outs, known)
        ranges = scan_ranges(truth, self.angles, self.discs)
        ranges = ranges + sensing.noise_sigma_m * self.rng.standard_normal(len(ranges))
        hit = (ranges >= sensing.range_min_m) & (ranges <= sensing.range_m)
        bearing = float(measured[2]) + self.angles[hit]
        points = np.column_stack(
            [measured[0] + ranges[hit] * np.cos(bearing), measured[1] + ranges[hit] * np.sin(bearing)]
        )
        self.map.update(points, measured, time_s)
        discs = self.map.discs()
        discs[:, 2] += self.inflation_m
        return discs


def park(keep_outs: np.ndarray, known: np.ndarray) -> np.ndarray:
    """The keep-outs with each row not `known` replaced by the parked row (obstacle_slots)."""
    rows = keep_outs.copy()
    rows[~known] = PARKED_KEEP_OUT
    return rows


def sensor_for(spec: RunSpec, keep_outs: np.ndarray) -> Sensor | None:
    """The run's sensor, or None for perfect knowledge (the loop is then exactly as before)."""
    if spec.world is None or isinstance(spec.world.sensing, Perfect):
        return None
    return Sensor(spec, keep_outs)
