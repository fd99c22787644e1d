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

import math
from dataclasses import dataclass, field

import numpy as np

from .geometry import TOLERANCE_M, distinct
from .path_obstacles import FULL, GROUP, Obstacles, disc_obstacles, map_obstacles

__all__ = ["ARC_STEP_RAD", "Obstacles", "ShortestPath", "disc_obstacles", "map_obstacles", "shortest_path"]

ARC_STEP_RAD = math.radians(5.0)  # the recorded polyline samples arcs at least this finely


@dataclass(frozen=True)
class ShortestPath:
    """The shortest path's length (NaN when there is none), the path as a polyline start -> goal
    (arcs sampled every ARC_STEP_RAD at least; empty when none), and why there is none ("")."""

    length_m: float
    points: np.ndarray
    reason: str = ""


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
    if _free(obstacles, np.concatenate((s, g))[None])[0]:
        return ShortestPath(straight, np.vstack((s, g)))
    if len(obstacles.centres) == 0:
        return ShortestPath(math.nan, np.zeros((0, 2)), "no path from the start to the goal")
    # The bound's excess over the straight line doubles until a path is within it (small first:
    # a narrow ellipse holds few obstacles). A free path found beyond the bound is longer than
    # the shortest, but no shorter than it: the bound never needs to pass it.
    excess = 0.01 * straight + 0.1 * float(np.median(obstacles.radii))
    best: _Route | None = None
    checked = _Checked()  # a wider ellipse holds the narrower one's segments: each checked once
    while True:
        bound = straight + excess if best is None else min(straight + excess, best.length_m)
        found, complete = _search(obstacles, s, g, bound, checked)
        if found is not None and found.length_m <= bound * (1 + 1e-12) + TOLERANCE_M:
            return found.drawn(obstacles)
        if found is not None and (best is None or found.length_m < best.length_m):
            best = found
        if complete or (best is not None and bound >= best.length_m):
            # Nothing left out (or the bound was a free path's length): what was found is all.
            if best is None:
                return ShortestPath(math.nan, np.zeros((0, 2)), "no path from the start to the goal")
            return best.drawn(obstacles)
        excess *= 4.0


def _free(obstacles: Obstacles, segments: np.ndarray) -> np.ndarray:
    """Which segments are free. Among discs, one that touches a disc between its ends counts as
    blocked: the path along it is the same as the two tangents through the touched disc (a
    straight wall of equal discs would otherwise join every pair of its discs)."""
    return obstacles.index.free(segments, touching=obstacles.index.discs)


@dataclass
class _Checked:
    """Segments already checked, by key (sorted), and whether each was free."""

    keys: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    free: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))

    def free_of(self, obstacles: Obstacles, keys: np.ndarray, segments: np.ndarray) -> np.ndarray:
        """Whether each segment is free: known ones looked up, the others checked and kept."""
        at = np.minimum(np.searchsorted(self.keys, keys), max(len(self.keys) - 1, 0))
        known = (self.keys[at] == keys) if len(self.keys) else np.zeros(len(keys), dtype=bool)
        free = np.empty(len(keys), dtype=bool)
        free[known] = self.free[at[known]]
        free[~known] = _free(obstacles, segments[~known])
        merged = np.concatenate((self.keys, keys[~known]))
        order = np.argsort(merged, kind="stable")
        self.keys, self.free = merged[order], np.concatenate((self.free, free[~known]))[order]
        return free


def _search(
    obstacles: Obstacles, s: np.ndarray, g: np.ndarray, bound: float, checked: _Checked | None = None
) -> tuple[_Route | None, bool]:
    """Dijkstra on the tangent graph within the ellipse |p - s| + |p - g| <= bound; whether the
    ellipse left nothing out (then no path found means none exists)."""
    centres, radii = obstacles.centres, obstacles.radii
    to_s = np.hypot(*(centres - s).T)
    to_g = np.hypot(*(centres - g).T)
    inside = to_s + to_g - 2 * radii <= bound
    circles = np.flatnonzero(inside)
    # Segments: (circle, or -1 for the start and -2 for the goal) at both ends, and their points.
    ends = [_point_tangents(obstacles, s, -1, circles), _point_tangents(obstacles, g, -2, circles)]
    pair_first, pair_second, pair_segments, pair_kind, every_pair = _bitangents(
        obstacles, circles, to_s, to_g, bound
    )
    ends.append((pair_first, pair_second, pair_segments, pair_kind))
    ends.append((np.array([-1]), np.array([-2]), np.concatenate((s, g))[None], np.zeros(1, dtype=np.int64)))
    first = np.concatenate([e[0] for e in ends])
    second = np.concatenate([e[1] for e in ends])
    segments = np.vstack([e[2] for e in ends])
    # A segment's key: its two ends (circles, or the start and goal) and which tangent of them.
    key = ((first + 2) * (len(centres) + 2) + second + 2) * 4 + np.concatenate([e[3] for e in ends])
    # A path of length <= bound through p -> q has |s - p| + |pq| + |q - g| <= bound (either way).
    p, q = segments[:, :2], segments[:, 2:]
    through = np.minimum(
        np.hypot(*(p - s).T) + np.hypot(*(q - g).T), np.hypot(*(q - s).T) + np.hypot(*(p - g).T)
    ) + np.hypot(*(q - p).T)
    useful = through <= bound * (1 + 1e-12) + TOLERANCE_M
    complete = bool(inside.all()) and every_pair and bool(useful.all())
    if obstacles.box is not None:
        useful &= _in_box(obstacles.box, p) & _in_box(obstacles.box, q)
    first, second, segments, key = first[useful], second[useful], segments[useful], key[useful]
    free = _free(obstacles, segments) if checked is None else checked.free_of(obstacles, key, segments)
    first, second, segments = first[free], second[free], segments[free]
    return _dijkstra(obstacles, first, second, segments, s, g), complete


def _touchable(obstacles: Obstacles, circle: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Whether the point at `angle` on each circle is on its touchable part (its quarter) and not
    inside a covered stretch (another obstacle, or outside the world): a tangent ending there is
    blocked, so it is not built at all (most tangents between a wall's discs end so)."""
    quadrant = obstacles.quadrant[circle]
    into = np.mod(angle - quadrant * (math.pi / 2) + 1e-12, 2 * math.pi)
    touchable = (quadrant == FULL) | (into <= math.pi / 2 + 2e-12)
    starts, ends = obstacles.covered_union
    if len(starts) == 0:
        return touchable
    key = circle * GROUP + np.mod(angle, 2 * math.pi)
    at = np.searchsorted(starts, key, side="right") - 1
    inside = (at >= 0) & (key > starts[np.maximum(at, 0)] + _INSIDE_RAD)
    inside &= key < ends[np.maximum(at, 0)] - _INSIDE_RAD
    return touchable & ~inside


_INSIDE_RAD = 1e-9  # a point this far (in angle) inside a covered stretch's end is still on its edge


def _spread(counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For items with `counts` entries each: the item of every entry, and its rank within the item."""
    owner = np.repeat(np.arange(len(counts)), counts)
    return owner, np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)


def _point_tangents(
    obstacles: Obstacles, point: np.ndarray, name: int, circles: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The two tangents from `point` to each circle (a point on a circle: itself, twice), those
    that touch the circle's touchable part: their ends, segments and which of the two (0, 1)."""
    centres, radii = obstacles.centres, obstacles.radii
    offset = point - centres[circles]
    gap = np.hypot(*offset.T)
    ok = gap >= radii[circles] - TOLERANCE_M
    circles, offset, gap = circles[ok], offset[ok], gap[ok]
    toward = np.arctan2(offset[:, 1], offset[:, 0])
    spread = np.arccos(np.clip(radii[circles] / np.maximum(gap, 1e-300), -1.0, 1.0))
    angles = np.concatenate((toward + spread, toward - spread))
    both = np.concatenate((circles, circles))
    kind = np.repeat(np.arange(2), len(circles))
    keep = _touchable(obstacles, both, angles)
    both, angles, kind = both[keep], angles[keep], kind[keep]
    touch = centres[both] + radii[both, None] * np.column_stack((np.cos(angles), np.sin(angles)))
    ends = np.tile(point, (len(both), 1))
    return np.full(len(both), name), both, np.hstack((ends, touch)), kind


def _bitangents(
    obstacles: Obstacles, circles: np.ndarray, to_s: np.ndarray, to_g: np.ndarray, bound: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool]:
    """The (up to) four common tangents of each pair of circles that a path within the bound
    could use, touching both circles' touchable parts: two outer, and two inner where the
    circles are apart (their ends, segments and which of the four, 0-3); and whether the bound
    left no pair out."""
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
    firsts, seconds, rows, kinds = [], [], [], []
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
            kinds.append(np.full(int(touch.sum()), 2 * inner + (sign < 0), dtype=np.int64))
    return np.concatenate(firsts), np.concatenate(seconds), np.vstack(rows), np.concatenate(kinds), whole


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
) -> _Route | None:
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
    # The point and circle of each node on the way, to draw the path (only the last search's).
    point_of = np.zeros((nodes, 2))
    point_of[0], point_of[1] = s, g
    circle_of = np.full(nodes, -1)
    point_of[node[on_circle]] = where[on_circle]
    circle_of[node[on_circle]] = circle
    return _Route(float(distance[1]), point_of[chain], circle_of[chain])


@dataclass(frozen=True)
class _Route:
    """A search's path: its length, and its nodes' points and circles (-1: start or goal)."""

    length_m: float
    corners: np.ndarray
    circles: np.ndarray

    def drawn(self, obstacles: Obstacles) -> ShortestPath:
        """The path as a polyline: straight between circles, its arcs sampled."""
        points = [self.corners[:1]]
        for k in range(1, len(self.corners)):
            circle = int(self.circles[k])
            if circle >= 0 and circle == self.circles[k - 1]:
                points.append(_arc_points(obstacles, circle, self.corners[k - 1], self.corners[k])[1:])
            else:
                points.append(self.corners[k : k + 1])
        return ShortestPath(self.length_m, np.vstack(points))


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
        full = quadrant[which] == FULL
        base = np.where(full, -math.pi, quadrant[which] * (math.pi / 2) - math.pi / 4)
        return np.mod(theta - base, 2 * math.pi) - np.where(full, 0.0, math.pi / 4)

    all_circle = np.concatenate((circle, m_circle))
    all_angle = np.concatenate((local(circle, angle), local(m_circle, m_angle)))
    all_node = np.concatenate((node, np.full(len(m_circle), -1)))
    if obstacles.quadrant.size and (obstacles.quadrant != FULL).any():
        # The untouchable three quarters: a marker in their middle, so no arc wraps through them.
        limited = distinct(circle[quadrant[circle] != FULL])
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
    if obstacles.quadrant[circle] != FULL:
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
