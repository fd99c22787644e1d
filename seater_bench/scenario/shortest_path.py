"""The exact shortest path of a robot's centre among inflated obstacles (docs/metrics.md#the-shortest-path).

Both kinds of world reduce to one search. The configuration space's obstacles are *capsules*:
segments a -> b grown by a radius R (a disc is a capsule with a = b). A shortest path among them
is taut: straight segments tangent to the convex parts of the obstacles' boundary, joined by
arcs along that boundary. Those convex parts are circles:

- disc worlds: each disc, of its radius + the inflation;
- map worlds: a circle of the inflation's radius at every convex corner of the occupied cells (a
  grid vertex with exactly one occupied cell of its four), of which only the quarter facing away
  from that cell can touch the free space.

The tangent graph has a node at each end of each free tangent segment (between two circles, or
from the start or goal to a circle, and start -> goal itself) and an edge along each circle
between neighbouring nodes where no obstacle covers the arc between them; Dijkstra on it gives
the shortest path. A segment is free when it keeps at least R - TOLERANCE_M from every capsule's
axis; an arc is free when no blocked stretch of its circle (found exactly: circle-circle, and for
maps circle-strip intervals) lies between its two nodes. Where the world has a rectangle, the
path's centre stays inside it.

The search is exact; it is made fast by an ellipse: a path of length <= U lies where
|p - s| + |p - g| <= U, so with a bound U only the obstacles and segments in that ellipse are
built and checked. U starts near the straight line and grows until the path found is within it.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from .cells import boundary_runs
from .geometry import TOLERANCE_M, CapsuleIndex, distinct, segment_distances

ARC_STEP_RAD = math.radians(5.0)  # the recorded polyline samples arcs at least this finely
_FULL = -1  # a circle whose whole boundary may be touched (discs); 0-3: only that quadrant


@dataclass(frozen=True)
class Obstacles:
    """What a path must avoid: capsules (axes (m, 4) as ax, ay, bx, by; radii (m,)), the circles
    a taut path can wrap (centres (n, 2), radii (n,), quadrant (n,): _FULL or the quarter
    k pi/2 .. (k + 1) pi/2 that alone can be touched), markers (circle index, angle): one angle
    inside each stretch of a circle that an obstacle covers, and the rectangle (x0, y0, x1, y1)
    the centre must stay in, or None. `occupied`: a map's cells (row 0 at y0) with its resolution,
    to tell a point inside an occupied cell."""

    capsules: np.ndarray
    capsule_radii: np.ndarray
    centres: np.ndarray
    radii: np.ndarray
    quadrant: np.ndarray
    marker_circle: np.ndarray
    marker_angle: np.ndarray
    box: tuple[float, float, float, float] | None = None
    occupied: np.ndarray | None = None
    resolution_m: float = 0.0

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


@dataclass(frozen=True)
class ShortestPath:
    """The shortest path's length (NaN when there is none), the path as a polyline start -> goal
    (arcs sampled every ARC_STEP_RAD at least; empty when none), and why there is none ("")."""

    length_m: float
    points: np.ndarray
    reason: str = ""


# --- the obstacles of a disc world and of a map ----------------------------------------------------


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
    # On circle i, the circle j covers the stretch centred on the direction to j.
    toward = np.arctan2(*(centres[second] - centres[first])[:, ::-1].T)
    marker_circle = np.concatenate((first[overlap], second[overlap]))
    marker_angle = np.concatenate((toward[overlap], toward[overlap] + math.pi))
    index = np.full(len(discs), -1)
    index[keep] = np.arange(int(keep.sum()))
    kept_markers = keep[marker_circle]
    marker_circle, marker_angle = index[marker_circle[kept_markers]], marker_angle[kept_markers]
    circle_centres, circle_radii = centres[keep], radii[keep]
    if box is not None:
        extra_circle, extra_angle = _box_markers(circle_centres, circle_radii, box)
        marker_circle = np.concatenate((marker_circle, extra_circle))
        marker_angle = np.concatenate((marker_angle, extra_angle))
    return Obstacles(
        capsules,
        radii,
        circle_centres,
        circle_radii,
        np.full(len(circle_radii), _FULL),
        marker_circle.astype(np.int64),
        marker_angle,
        box,
    )


def _close_pairs(centres: np.ndarray, radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (i < j) of circles that might meet: centres within r_i + r_j (a k-d tree)."""
    if len(centres) < 2:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    from scipy.spatial import cKDTree

    pairs = cKDTree(centres).query_pairs(2 * float(radii.max()), output_type="ndarray")
    return pairs[:, 0].astype(np.int64), pairs[:, 1].astype(np.int64)


def _box_markers(
    centres: np.ndarray, radii: np.ndarray, box: tuple[float, float, float, float]
) -> tuple[np.ndarray, np.ndarray]:
    """A marker on each circle that crosses an edge of the box, pointing out through it."""
    x0, y0, x1, y1 = box
    circles, angles = [], []
    for reach, angle in (
        (centres[:, 0] - x0, math.pi),
        (x1 - centres[:, 0], 0.0),
        (centres[:, 1] - y0, -math.pi / 2),
        (y1 - centres[:, 1], math.pi / 2),
    ):
        crossing = np.flatnonzero(reach < radii)
        circles.append(crossing)
        angles.append(np.full(len(crossing), angle))
    return np.concatenate(circles), np.concatenate(angles)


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
        box,
        occupied,
        h,
    )
    circle, angle = _map_markers(obstacles)
    return Obstacles(**{**obstacles.__dict__, "marker_circle": circle, "marker_angle": angle})


def _map_markers(obstacles: Obstacles) -> tuple[np.ndarray, np.ndarray]:
    """Markers on each corner circle's quarter: where another corner's circle covers it, where
    a boundary run's strip (the run grown perpendicular by the radius) covers it, and where it
    leaves the map."""
    centres, r = obstacles.centres, obstacles.radii
    circles: list[np.ndarray] = []
    angles: list[np.ndarray] = []
    if len(centres) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0)
    first, second = _close_pairs(centres, r)
    gap = np.hypot(*(centres[second] - centres[first]).T)
    near = (gap < r[first] + r[second]) & (gap > 0)
    first, second, gap = first[near], second[near], gap[near]
    toward = np.arctan2(*(centres[second] - centres[first])[:, ::-1].T)
    half = np.arccos(np.clip(gap / (r[first] + r[second]), -1.0, 1.0))
    for circle, centre in ((first, toward), (second, toward + math.pi)):
        keep, marker = _in_quadrant(obstacles.quadrant[circle], centre - half, centre + half)
        circles.append(circle[keep])
        angles.append(marker)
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
        lo, hi = _quarter_in_box(
            centres[circle], radius, obstacles.quadrant[circle], strip_low[edge], strip_high[edge]
        )
        keep = hi - lo > 1e-12
        circles.append(circle[keep])
        angles.append(obstacles.quadrant[circle[keep]] * (math.pi / 2) + (lo[keep] + hi[keep]) / 2)
    assert obstacles.box is not None
    box_circle, box_angle = _box_markers(centres, r, obstacles.box)
    x0, y0, x1, y1 = obstacles.box
    outside = {
        math.pi: (centres[box_circle, 0] - x0) / radius,
        0.0: (x1 - centres[box_circle, 0]) / radius,
        -math.pi / 2: (centres[box_circle, 1] - y0) / radius,
        math.pi / 2: (y1 - centres[box_circle, 1]) / radius,
    }
    for direction, reach in outside.items():
        pick = box_angle == direction
        half = np.arccos(np.clip(reach[pick], -1.0, 1.0))
        keep, marker = _in_quadrant(obstacles.quadrant[box_circle[pick]], direction - half, direction + half)
        circles.append(box_circle[pick][keep])
        angles.append(marker)
    return np.concatenate(circles).astype(np.int64), np.concatenate(angles)


def _in_quadrant(quadrant: np.ndarray, low: np.ndarray, high: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Of open stretches (low, high) of a circle (at most pi long), those that reach into the
    circle's quadrant, and an angle inside each such overlap."""
    start = quadrant * (math.pi / 2)
    middle = (low + high) / 2
    # Put the stretch's middle within pi of the quadrant's middle.
    shift = middle - (start + math.pi / 4)
    shift = np.round(shift / (2 * math.pi)) * (2 * math.pi)
    lo = np.maximum(low - shift, start)
    hi = np.minimum(high - shift, start + math.pi / 2)
    keep = hi - lo > 1e-12
    return keep, (lo[keep] + hi[keep]) / 2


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


# --- the search ------------------------------------------------------------------------------------


def shortest_path(obstacles: Obstacles, start: np.ndarray, goal: np.ndarray) -> ShortestPath:
    """The shortest path of the centre start -> goal avoiding `obstacles` (see the module's doc)."""
    s = np.asarray(start, dtype=float)[:2]
    g = np.asarray(goal, dtype=float)[:2]
    for name, point in (("start", s), ("goal", g)):
        why = obstacles.blocked_point(point)
        if why:
            return ShortestPath(math.nan, np.zeros((0, 2)), f"the {name} is {why}")
    straight = float(np.hypot(*(g - s)))
    if obstacles.index.free(np.concatenate((s, g))[None])[0]:
        return ShortestPath(straight, np.vstack((s, g)))
    if len(obstacles.centres) == 0:
        return ShortestPath(math.nan, np.zeros((0, 2)), "no path from the start to the goal")
    # The bound's excess over the straight line doubles until a path is within it (small first:
    # a narrow ellipse holds few obstacles); a free path found beyond it is the next bound.
    excess = 0.01 * straight + 0.1 * float(np.median(obstacles.radii))
    bound = straight + excess
    while True:
        found, complete = _search(obstacles, s, g, bound)
        if found is not None and found.length_m <= bound * (1 + 1e-12) + TOLERANCE_M:
            return found
        if found is not None:
            bound = found.length_m  # a free path: the next search, within it, is the last
        elif complete:
            return ShortestPath(math.nan, np.zeros((0, 2)), "no path from the start to the goal")
        else:
            excess *= 2.0
            bound = straight + excess


def _search(
    obstacles: Obstacles, s: np.ndarray, g: np.ndarray, bound: float
) -> tuple[ShortestPath | None, bool]:
    """Dijkstra on the tangent graph within the ellipse |p - s| + |p - g| <= bound; whether the
    ellipse left nothing out (then no path found means none exists)."""
    centres, radii = obstacles.centres, obstacles.radii
    to_s = np.hypot(*(centres - s).T)
    to_g = np.hypot(*(centres - g).T)
    inside = to_s + to_g - 2 * radii <= bound
    circles = np.flatnonzero(inside)
    # Segments: (circle, or -1 for the start and -2 for the goal) at both ends, and their points.
    ends = [_point_tangents(obstacles, s, -1, circles), _point_tangents(obstacles, g, -2, circles)]
    pair_first, pair_second, pair_segments, every_pair = _bitangents(obstacles, circles, to_s, to_g, bound)
    ends.append((pair_first, pair_second, pair_segments))
    ends.append((np.array([-1]), np.array([-2]), np.concatenate((s, g))[None]))
    first = np.concatenate([e[0] for e in ends])
    second = np.concatenate([e[1] for e in ends])
    segments = np.vstack([e[2] for e in ends])
    # A path of length <= bound through p -> q has |s - p| + |pq| + |q - g| <= bound (either way).
    p, q = segments[:, :2], segments[:, 2:]
    through = np.minimum(
        np.hypot(*(p - s).T) + np.hypot(*(q - g).T), np.hypot(*(q - s).T) + np.hypot(*(p - g).T)
    ) + np.hypot(*(q - p).T)
    useful = through <= bound * (1 + 1e-12) + TOLERANCE_M
    complete = bool(inside.all()) and every_pair and bool(useful.all())
    if obstacles.box is not None:
        useful &= _in_box(obstacles.box, p) & _in_box(obstacles.box, q)
    first, second, segments = first[useful], second[useful], segments[useful]
    free = obstacles.index.free(segments)
    first, second, segments = first[free], second[free], segments[free]
    return _dijkstra(obstacles, first, second, segments, s, g), complete


def _touchable(obstacles: Obstacles, circle: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Whether the point at `angle` on each circle is on its touchable part (its quarter)."""
    quadrant = obstacles.quadrant[circle]
    into = np.mod(angle - quadrant * (math.pi / 2) + 1e-12, 2 * math.pi)
    return (quadrant == _FULL) | (into <= math.pi / 2 + 2e-12)


def _point_tangents(
    obstacles: Obstacles, point: np.ndarray, name: int, circles: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The two tangents from `point` to each circle (a point on a circle: itself, twice), those
    that touch the circle's touchable part."""
    centres, radii = obstacles.centres, obstacles.radii
    offset = point - centres[circles]
    gap = np.hypot(*offset.T)
    ok = gap >= radii[circles] - TOLERANCE_M
    circles, offset, gap = circles[ok], offset[ok], gap[ok]
    toward = np.arctan2(offset[:, 1], offset[:, 0])
    spread = np.arccos(np.clip(radii[circles] / np.maximum(gap, 1e-300), -1.0, 1.0))
    angles = np.concatenate((toward + spread, toward - spread))
    both = np.concatenate((circles, circles))
    keep = _touchable(obstacles, both, angles)
    both, angles = both[keep], angles[keep]
    touch = centres[both] + radii[both, None] * np.column_stack((np.cos(angles), np.sin(angles)))
    ends = np.tile(point, (len(both), 1))
    return np.full(len(both), name), both, np.hstack((ends, touch))


def _bitangents(
    obstacles: Obstacles, circles: np.ndarray, to_s: np.ndarray, to_g: np.ndarray, bound: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    """The (up to) four common tangents of each pair of circles that a path within the bound
    could use, touching both circles' touchable parts: two outer, and two inner where the
    circles are apart; and whether the bound left no pair out."""
    centres, radii = obstacles.centres, obstacles.radii
    i, j = np.triu_indices(len(circles), 1)
    i, j = circles[i], circles[j]
    gap = np.hypot(*(centres[j] - centres[i]).T)
    # A lower bound on any path through both: to one, between them, from the other.
    least = np.minimum(to_s[i] + to_g[j], to_s[j] + to_g[i]) - 2 * (radii[i] + radii[j]) + gap
    keep = least <= bound * (1 + 1e-12) + TOLERANCE_M
    whole = bool(keep.all())
    i, j, gap = i[keep], j[keep], gap[keep]
    toward = np.arctan2(*(centres[j] - centres[i])[:, ::-1].T)
    firsts, seconds, rows = [], [], []
    for inner in (False, True):
        cosine = (radii[i] + radii[j] if inner else radii[i] - radii[j]) / np.maximum(gap, 1e-300)
        ok = (np.abs(cosine) < 1.0) if not inner else (cosine < 1.0)
        spread = np.arccos(cosine[ok])
        a, b, towards = i[ok], j[ok], toward[ok]
        for sign in (1.0, -1.0):
            normal = towards + sign * spread
            # The tangent touches a at the normal's angle, b at it (outer) or opposite (inner).
            touch = _touchable(obstacles, a, normal) & _touchable(
                obstacles, b, normal + (math.pi if inner else 0)
            )
            n = np.column_stack((np.cos(normal[touch]), np.sin(normal[touch])))
            on_a = centres[a[touch]] + radii[a[touch], None] * n
            on_b = centres[b[touch]] + (-1.0 if inner else 1.0) * radii[b[touch], None] * n
            firsts.append(a[touch])
            seconds.append(b[touch])
            rows.append(np.hstack((on_a, on_b)))
    return np.concatenate(firsts), np.concatenate(seconds), np.vstack(rows), whole


def _in_box(box: tuple[float, float, float, float], points: np.ndarray) -> np.ndarray:
    x0, y0, x1, y1 = box
    return (
        (points[:, 0] >= x0 - TOLERANCE_M)
        & (points[:, 0] <= x1 + TOLERANCE_M)
        & (points[:, 1] >= y0 - TOLERANCE_M)
        & (points[:, 1] <= y1 + TOLERANCE_M)
    )


def _dijkstra(
    obstacles: Obstacles,
    first: np.ndarray,
    second: np.ndarray,
    segments: np.ndarray,
    s: np.ndarray,
    g: np.ndarray,
) -> ShortestPath | None:
    """The shortest path over the free segments and the free arcs between their ends, or None."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    count = len(segments)
    # Nodes: 0 start, 1 goal, then both ends of each segment (2 + 2k, 3 + 2k).
    owner = np.concatenate((first, second))
    where = np.vstack((segments[:, :2], segments[:, 2:]))
    node = 2 + np.concatenate((2 * np.arange(count), 2 * np.arange(count) + 1))
    named = owner < 0
    node[named] = np.where(owner[named] == -1, 0, 1)  # an end at the start or goal is that node
    seg_u, seg_v = node[:count], node[count:]
    seg_w = np.hypot(*(segments[:, 2:] - segments[:, :2]).T)
    # Arcs: on each circle, its ends in order of angle, with the markers among them.
    on_circle = ~named
    circle = owner[on_circle]
    angle = np.arctan2(*(where[on_circle] - obstacles.centres[circle])[:, ::-1].T)
    arc_u, arc_v, arc_w = _arcs(obstacles, circle, angle, node[on_circle])
    u = np.concatenate((seg_u, arc_u))
    v = np.concatenate((seg_v, arc_v))
    w = np.concatenate((seg_w, arc_w))
    # Duplicate pairs (two arcs between the same two ends): the shorter.
    low, high = np.minimum(u, v), np.maximum(u, v)
    order = np.lexsort((w, high, low))
    low, high, w = low[order], high[order], w[order]
    first_of = np.ones(len(low), dtype=bool)
    first_of[1:] = (low[1:] != low[:-1]) | (high[1:] != high[:-1])
    low, high, w = low[first_of], high[first_of], w[first_of]
    nodes = 2 + 2 * count
    # Explicit zero weights (an arc between coincident ends) are edges too: a tiny weight keeps them.
    graph = coo_matrix((np.maximum(w, 1e-300), (low, high)), shape=(nodes, nodes)).tocsr()
    distance, predecessor = dijkstra(graph, directed=False, indices=0, return_predecessors=True)
    if not np.isfinite(distance[1]):
        return None
    chain = [1]
    while chain[-1] != 0:
        chain.append(int(predecessor[chain[-1]]))
    chain.reverse()
    # The point and circle of each node, to draw the path.
    point_of = np.zeros((nodes, 2))
    point_of[0], point_of[1] = s, g
    circle_of = np.full(nodes, -1)
    point_of[node[on_circle]] = where[on_circle]
    circle_of[node[on_circle]] = circle
    points = [point_of[chain[0]][None]]
    for a, b in zip(chain[:-1], chain[1:]):
        if circle_of[a] >= 0 and circle_of[a] == circle_of[b]:
            points.append(_arc_points(obstacles, circle_of[a], point_of[a], point_of[b])[1:])
        else:
            points.append(point_of[b][None])
    length = float(distance[1])
    return ShortestPath(length, np.vstack(points))


def _arcs(
    obstacles: Obstacles, circle: np.ndarray, angle: np.ndarray, node: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Edges along each circle between neighbouring ends (by angle) with no marker between them;
    on a full circle also from the last end round to the first."""
    used = np.zeros(len(obstacles.centres), dtype=bool)
    used[circle] = True
    markers = used[obstacles.marker_circle]
    m_circle, m_angle = obstacles.marker_circle[markers], obstacles.marker_angle[markers]
    quadrant = obstacles.quadrant

    # Angles from the start of the touchable quarter, in [-pi/4, 7 pi/4) (a quarter's ends
    # stay at about 0 and pi/2); full circles: from -pi, in [0, 2 pi).
    def local(which: np.ndarray, theta: np.ndarray) -> np.ndarray:
        full = quadrant[which] == _FULL
        base = np.where(full, -math.pi, quadrant[which] * (math.pi / 2) - math.pi / 4)
        return np.mod(theta - base, 2 * math.pi) - np.where(full, 0.0, math.pi / 4)

    all_circle = np.concatenate((circle, m_circle))
    all_angle = np.concatenate((local(circle, angle), local(m_circle, m_angle)))
    all_node = np.concatenate((node, np.full(len(m_circle), -1)))
    if obstacles.quadrant.size and (obstacles.quadrant != _FULL).any():
        # The untouchable three quarters: a marker in their middle, so no arc wraps through them.
        limited = distinct(circle[quadrant[circle] != _FULL])
        all_circle = np.concatenate((all_circle, limited))
        all_angle = np.concatenate((all_angle, np.full(len(limited), 1.25 * math.pi)))
        all_node = np.concatenate((all_node, np.full(len(limited), -1)))
    if len(all_circle) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0)
    order = np.lexsort((all_angle, all_circle))
    c, t, n = all_circle[order], all_angle[order], all_node[order]
    same = c[1:] == c[:-1]
    pair = same & (n[1:] >= 0) & (n[:-1] >= 0)
    u, v = n[:-1][pair], n[1:][pair]
    w = obstacles.radii[c[:-1][pair]] * (t[1:][pair] - t[:-1][pair])
    # Round the circle: last -> first of each circle, through angle 2 pi.
    starts = np.flatnonzero(np.concatenate(([True], ~same)))
    ends = np.concatenate((starts[1:] - 1, [len(c) - 1]))
    wrap = (ends > starts) & (n[starts] >= 0) & (n[ends] >= 0)
    wu, wv = n[ends][wrap], n[starts][wrap]
    ww = obstacles.radii[c[starts][wrap]] * (2 * math.pi - t[ends][wrap] + t[starts][wrap])
    return np.concatenate((u, wu)), np.concatenate((v, wv)), np.concatenate((w, ww))


def _arc_points(obstacles: Obstacles, circle: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Points along the arc of `circle` from a to b that the graph took: of the two ways round,
    the one no marker lies on (both free: the shorter), ends included."""
    centre, radius = obstacles.centres[circle], float(obstacles.radii[circle])
    start = math.atan2(a[1] - centre[1], a[0] - centre[0])
    end = math.atan2(b[1] - centre[1], b[0] - centre[0])
    markers = obstacles.marker_angle[obstacles.marker_circle == circle]
    if obstacles.quadrant[circle] != _FULL:
        markers = np.append(markers, obstacles.quadrant[circle] * (math.pi / 2) + 1.25 * math.pi)
    ccw = (end - start) % (2 * math.pi)
    ccw_free = not np.any(((markers - start) % (2 * math.pi)) < ccw)
    cw_free = not np.any(((markers - end) % (2 * math.pi)) < 2 * math.pi - ccw)
    sweep = ccw if ccw_free and (not cw_free or ccw <= math.pi) else ccw - 2 * math.pi
    steps = max(1, math.ceil(abs(sweep) / ARC_STEP_RAD))
    theta = start + np.linspace(0.0, sweep, steps + 1)
    points = centre + radius * np.column_stack((np.cos(theta), np.sin(theta)))
    points[0], points[-1] = a, b
    return points
