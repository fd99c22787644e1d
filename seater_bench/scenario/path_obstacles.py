"""The obstacles of the exact shortest path's search (shortest_path.py), from a disc world or a
map: circles (each disc grown by the inflation; for a map, a circle at every convex corner of
the occupied cells, of which only the quarter facing the free space can be touched), the
capsules they stand for, and the stretches of each circle that other obstacles cover."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from .cells import boundary_runs
from .geometry import TOLERANCE_M, CapsuleIndex, segment_distances

FULL = -1  # a circle whose whole boundary may be touched (discs); 0-3: only that quadrant
GROUP = 8.0  # covered_union's keys: circle * GROUP + angle in [0, 2 pi)


@dataclass(frozen=True)
class Obstacles:
    """What a path must avoid: capsules (axes (m, 4) as ax, ay, bx, by; radii (m,)), the circles
    a taut path can wrap (centres (n, 2), radii (n,), quadrant (n,): FULL or the quarter
    k pi/2 .. (k + 1) pi/2 that alone can be touched), the covered stretches of those circles
    (circle index, from angle, to angle: counter-clockwise, open; on a quarter circle, its part
    in the quarter; sorted by circle), and the rectangle (x0, y0, x1, y1) the centre must stay
    in, or None. `occupied`: a map's cells (row 0 at y0) with its resolution, to tell a point
    inside an occupied cell."""

    capsules: np.ndarray
    capsule_radii: np.ndarray
    centres: np.ndarray
    radii: np.ndarray
    quadrant: np.ndarray
    covered_circle: np.ndarray
    covered_from: np.ndarray
    covered_to: np.ndarray
    box: tuple[float, float, float, float] | None = None
    occupied: np.ndarray | None = None
    resolution_m: float = 0.0

    @property
    def marker_circle(self) -> np.ndarray:
        """The circle of each marker: one angle inside each covered stretch."""
        return self.covered_circle

    @property
    def marker_angle(self) -> np.ndarray:
        return (self.covered_from + self.covered_to) / 2

    @functools.cached_property
    def covered_union(self) -> tuple[np.ndarray, np.ndarray]:
        """Every circle's covered stretches merged, as sorted disjoint keys (from, to), a key
        being circle * GROUP + angle in [0, 2 pi): one binary search tells a point covered."""
        start = np.mod(self.covered_from, 2 * math.pi)
        end = start + np.minimum(self.covered_to - self.covered_from, 2 * math.pi)
        # A stretch past 2 pi goes on from 0.
        wraps = end > 2 * math.pi
        circle = np.concatenate((self.covered_circle, self.covered_circle[wraps]))
        start = np.concatenate((start, np.zeros(int(wraps.sum()))))
        end = np.concatenate((np.minimum(end, 2 * math.pi), end[wraps] - 2 * math.pi))
        order = np.lexsort((start, circle))
        low, high = (circle * GROUP + start)[order], (circle * GROUP + end)[order]
        if len(low) == 0:
            return low, high
        reach = np.maximum.accumulate(high)
        begins = np.concatenate(([True], low[1:] > reach[:-1]))
        group = np.cumsum(begins) - 1
        merged_to = np.full(int(group[-1]) + 1, -np.inf)
        np.maximum.at(merged_to, group, high)
        return low[begins], merged_to

    @functools.cached_property
    def index(self) -> CapsuleIndex:
        """The capsules in a bucket grid (built on first use)."""
        return CapsuleIndex(self.capsules, self.capsule_radii)

    def blocked_point(self, point: np.ndarray) -> str:
        """Why a path cannot start or end at `point` ("" if it can)."""
        x, y = float(point[0]), float(point[1])
        if self.box is not None:
            x0, y0, x1, y1 = self.box
            if not (x0 - TOLERANCE_M <= x <= x1 + TOLERANCE_M and y0 - TOLERANCE_M <= y <= y1 + TOLERANCE_M):
                return "outside the world"
        if self.occupied is not None and self.box is not None:
            row = int(math.floor((y - self.box[1]) / self.resolution_m))
            col = int(math.floor((x - self.box[0]) / self.resolution_m))
            rows, cols = self.occupied.shape
            if 0 <= row < rows and 0 <= col < cols and self.occupied[row, col]:
                return "inside an occupied cell"
        if len(self.capsules):
            here = np.array([[x, y, x, y]])
            gaps = segment_distances(here, self.capsules) - self.capsule_radii
            if gaps.min() < -TOLERANCE_M:
                return "inside an inflated obstacle"
        return ""


def disc_obstacles(
    discs: np.ndarray, inflation_m: float, box: tuple[float, float, float, float] | None = None
) -> Obstacles:
    """Discs (x, y, r) rows grown by `inflation_m`, within the rectangle `box` (or the plane)."""
    discs = np.asarray(discs, dtype=float).reshape(-1, 3)
    centres, radii = discs[:, :2], discs[:, 2] + inflation_m
    capsules = np.hstack((centres, centres))
    # A circle inside another is never touched: left out of the circles (still an obstacle).
    keep = np.ones(len(discs), dtype=bool)
    first, second = _close_pairs(centres, radii)
    gap = np.hypot(*(centres[second] - centres[first]).T)
    inside_second = gap <= radii[second] - radii[first]
    inside_first = gap <= radii[first] - radii[second]
    same = inside_first & inside_second  # the same circle twice: keep the first
    keep[first[inside_second & ~same]] = False
    keep[second[inside_first]] = False
    overlap = (gap < radii[first] + radii[second]) & ~inside_first & ~inside_second
    # On circle i, circle j covers the stretch centred on the direction to j: half-width from the
    # triangle of the two centres and a crossing point (law of cosines).
    first, second, gap = first[overlap], second[overlap], gap[overlap]
    toward = np.arctan2(*(centres[second] - centres[first])[:, ::-1].T)
    circle = np.concatenate((first, second))
    middle = np.concatenate((toward, toward + math.pi))
    mine, theirs = (
        np.concatenate((radii[first], radii[second])),
        np.concatenate((radii[second], radii[first])),
    )
    both_gaps = np.concatenate((gap, gap))
    half = np.arccos(np.clip((mine**2 + both_gaps**2 - theirs**2) / (2 * mine * both_gaps), -1.0, 1.0))
    index = np.full(len(discs), -1)
    index[keep] = np.arange(int(keep.sum()))
    kept = keep[circle]
    circle, middle, half = index[circle[kept]], middle[kept], half[kept]
    circle_centres, circle_radii = centres[keep], radii[keep]
    if box is not None:
        out_circle, out_middle, out_half = _box_stretches(circle_centres, circle_radii, box)
        circle = np.concatenate((circle, out_circle))
        middle = np.concatenate((middle, out_middle))
        half = np.concatenate((half, out_half))
    return _with_stretches(
        Obstacles(
            capsules,
            radii,
            circle_centres,
            circle_radii,
            np.full(len(circle_radii), FULL),
            np.zeros(0, dtype=np.int64),
            np.zeros(0),
            np.zeros(0),
            box,
        ),
        circle,
        middle - half,
        middle + half,
    )


def _with_stretches(
    obstacles: Obstacles, circle: np.ndarray, start: np.ndarray, end: np.ndarray
) -> Obstacles:
    """The obstacles with these covered stretches, sorted by circle."""
    order = np.argsort(circle, kind="stable")
    return Obstacles(
        **{
            **{name: getattr(obstacles, name) for name in obstacles.__dataclass_fields__},
            "covered_circle": np.asarray(circle, dtype=np.int64)[order],
            "covered_from": np.asarray(start, dtype=float)[order],
            "covered_to": np.asarray(end, dtype=float)[order],
        }
    )


def _close_pairs(centres: np.ndarray, radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (i < j) of circles that might meet: centres within r_i + r_j (a k-d tree)."""
    if len(centres) < 2:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    from scipy.spatial import cKDTree

    pairs = cKDTree(centres).query_pairs(2 * float(radii.max()), output_type="ndarray")
    return pairs[:, 0].astype(np.int64), pairs[:, 1].astype(np.int64)


def _box_stretches(
    centres: np.ndarray, radii: np.ndarray, box: tuple[float, float, float, float]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The stretch of each circle outside each edge of the box it crosses: (circle, middle, half)."""
    x0, y0, x1, y1 = box
    circles, middles, halves = [], [], []
    for reach, angle in (
        (centres[:, 0] - x0, math.pi),
        (x1 - centres[:, 0], 0.0),
        (centres[:, 1] - y0, -math.pi / 2),
        (y1 - centres[:, 1], math.pi / 2),
    ):
        crossing = np.flatnonzero(reach < radii)
        circles.append(crossing)
        middles.append(np.full(len(crossing), angle))
        halves.append(np.arccos(np.clip(reach[crossing] / radii[crossing], -1.0, 1.0)))
    return np.concatenate(circles), np.concatenate(middles), np.concatenate(halves)


def map_obstacles(
    occupied: np.ndarray, resolution_m: float, origin: tuple[float, float], inflation_m: float
) -> Obstacles:
    """A map's occupied cells (row 0 at the lower edge) grown by `inflation_m`: the capsules of
    the boundary between occupied and free cells (merged into maximal straight runs; outside the
    map is free), the circles of its convex corners, and the map's rectangle, which the centre
    stays in."""
    occupied = np.asarray(occupied, dtype=bool)
    rows, cols = occupied.shape
    h = resolution_m
    x0, y0 = origin
    capsules = boundary_runs(occupied) * h + np.array([x0, y0, x0, y0])
    # Vertices (i, j), i = 0..rows, j = 0..cols, and their four cells (outside the map: free).
    padded = np.pad(occupied, 1, constant_values=False)
    below_left, below_right = padded[:-1, :-1], padded[:-1, 1:]
    above_left, above_right = padded[1:, :-1], padded[1:, 1:]
    count = below_left.astype(int) + below_right + above_left + above_right
    convex = count == 1
    vi, vj = np.nonzero(convex)
    # The quarter facing away from the one occupied cell: cell below-left -> quadrant 0, ...
    quadrant = np.select([below_left[vi, vj], below_right[vi, vj], above_right[vi, vj]], [0, 1, 2], default=3)
    centres = np.column_stack((x0 + vj * h, y0 + vi * h))
    radii = np.full(len(centres), float(inflation_m))
    box = (x0, y0, x0 + cols * h, y0 + rows * h)
    obstacles = Obstacles(
        capsules,
        np.full(len(capsules), float(inflation_m)),
        centres,
        radii,
        quadrant.astype(np.int64),
        np.zeros(0, dtype=np.int64),
        np.zeros(0),
        np.zeros(0),
        box,
        occupied,
        h,
    )
    return _with_stretches(obstacles, *_map_stretches(obstacles))


def _map_stretches(obstacles: Obstacles) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The covered stretches of each corner circle's quarter (circle, from, to): where another
    corner's circle covers it, where a boundary run's strip (the run grown perpendicular by the
    radius) covers it, and where it leaves the map."""
    centres, r = obstacles.centres, obstacles.radii
    quadrant = obstacles.quadrant
    circles: list[np.ndarray] = []
    starts: list[np.ndarray] = []
    ends: list[np.ndarray] = []

    def add(circle: np.ndarray, low: np.ndarray, high: np.ndarray) -> None:
        keep, lo, hi = _in_quadrant(quadrant[circle], low, high)
        circles.append(circle[keep])
        starts.append(lo)
        ends.append(hi)

    if len(centres) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0)
    first, second = _close_pairs(centres, r)
    gap = np.hypot(*(centres[second] - centres[first]).T)
    near = (gap < r[first] + r[second]) & (gap > 0)
    first, second, gap = first[near], second[near], gap[near]
    toward = np.arctan2(*(centres[second] - centres[first])[:, ::-1].T)
    half = np.arccos(np.clip(gap / (r[first] + r[second]), -1.0, 1.0))
    add(first, toward - half, toward + half)
    add(second, toward + math.pi - half, toward + math.pi + half)
    # Strips: the circle's quarter is monotone in x and in y, so a rectangle covers one stretch.
    edges = obstacles.capsules
    radius = float(r[0])
    low = np.minimum(edges[:, :2], edges[:, 2:])
    high = np.maximum(edges[:, :2], edges[:, 2:])
    flat = edges[:, 1] == edges[:, 3]
    grow = np.column_stack((np.where(flat, 0.0, radius), np.where(flat, radius, 0.0)))
    strip_low, strip_high = low - grow, high + grow
    if len(edges):
        # A corner's circle meets a strip only if its centre is within the radius of the strip's box.
        boxes = CapsuleIndex(np.hstack((strip_low, strip_high)), np.full(len(edges), radius), 2 * radius)
        circle, edge = boxes.near(np.hstack((centres, centres)))
        lo, hi = _quarter_in_box(centres[circle], radius, quadrant[circle], strip_low[edge], strip_high[edge])
        base = quadrant[circle] * (math.pi / 2)
        add(circle, base + lo, base + hi)
    assert obstacles.box is not None
    out_circle, out_middle, out_half = _box_stretches(centres, r, obstacles.box)
    add(out_circle, out_middle - out_half, out_middle + out_half)
    return np.concatenate(circles).astype(np.int64), np.concatenate(starts), np.concatenate(ends)


def _in_quadrant(
    quadrant: np.ndarray, low: np.ndarray, high: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Of open stretches (low, high) of a circle (at most pi long), those that reach into the
    circle's quadrant, and their overlaps with it (from, to)."""
    start = quadrant * (math.pi / 2)
    middle = (low + high) / 2
    # Put the stretch's middle within pi of the quadrant's middle.
    shift = middle - (start + math.pi / 4)
    shift = np.round(shift / (2 * math.pi)) * (2 * math.pi)
    lo = np.maximum(low - shift, start)
    hi = np.minimum(high - shift, start + math.pi / 2)
    keep = hi - lo > 1e-12
    return keep, lo[keep], hi[keep]


def _quarter_in_box(
    centres: np.ndarray, radius: float, quadrant: np.ndarray, low: np.ndarray, high: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The stretch (lo, hi) of each circle's quarter (t from the quarter's start, in [0, pi/2])
    inside the open box (low, high): along a quarter x and y are each monotone, so each pair of
    bounds cuts out one stretch, and the box their overlap."""
    x_lo, x_hi = _monotone_stretch(
        quadrant, (low[:, 0] - centres[:, 0]) / radius, (high[:, 0] - centres[:, 0]) / radius, 0
    )
    y_lo, y_hi = _monotone_stretch(
        quadrant, (low[:, 1] - centres[:, 1]) / radius, (high[:, 1] - centres[:, 1]) / radius, 1
    )
    return np.maximum(x_lo, y_lo), np.minimum(x_hi, y_hi)


# On quarter q, cos(q pi/2 + t) and sin(q pi/2 + t) are sign * f(t), f = cos or sin: (sign, f is cos).
_COS_ON_QUARTER = ((1.0, True), (-1.0, False), (-1.0, True), (1.0, False))
_SIN_ON_QUARTER = ((1.0, False), (1.0, True), (-1.0, False), (-1.0, True))


def _monotone_stretch(
    quadrant: np.ndarray, low: np.ndarray, high: np.ndarray, axis: int
) -> tuple[np.ndarray, np.ndarray]:
    """The t-stretch of quarter `quadrant` where cos (axis 0) or sin (axis 1) of q pi/2 + t lies in
    the open interval (low, high); an empty one as (pi, 0)."""
    table = np.array(_COS_ON_QUARTER if axis == 0 else _SIN_ON_QUARTER)[quadrant]
    sign, by_cos = table[:, 0], table[:, 1] > 0
    # sign * f(t) in (low, high)  <=>  f(t) in (f_lo, f_hi); f runs over [0, 1] on the quarter.
    f_lo = np.clip(np.where(sign > 0, low, -high), 0.0, 1.0)
    f_hi = np.clip(np.where(sign > 0, high, -low), 0.0, 1.0)
    empty = f_lo >= f_hi
    # cos falls from 1 to 0 along the quarter, sin rises from 0 to 1.
    t_lo = np.where(by_cos, np.arccos(f_hi), np.arcsin(f_lo))
    t_hi = np.where(by_cos, np.arccos(f_lo), np.arcsin(f_hi))
    return np.where(empty, math.pi, t_lo), np.where(empty, 0.0, t_hi)
