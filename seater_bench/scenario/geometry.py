"""Plane geometry the shortest path and the map clearance share: distances between segments, and
a bucket grid that finds the capsules (segments grown by a radius; a disc is one with both ends
at its centre) near a set of segments without testing every pair."""

from __future__ import annotations

import numpy as np

TOLERANCE_M = 1e-9  # a segment or point this close inside an obstacle still counts as free


def point_segment_distances(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from each point (k, 2) to the segment a -> b of the same row ((k, 2) each)."""
    return _point_segment(points[:, 0], points[:, 1], a[:, 0], a[:, 1], b[:, 0], b[:, 1])


def _point_segment(
    px: np.ndarray, py: np.ndarray, ax: np.ndarray, ay: np.ndarray, bx: np.ndarray, by: np.ndarray
) -> np.ndarray:
    """point_segment_distances on coordinate columns (the closest point a + t (b - a), t clipped
    to [0, 1]; a segment of length 0: its point)."""
    return _point_segment_at(px, py, ax, ay, bx, by)[0]


def _point_segment_at(
    px: np.ndarray, py: np.ndarray, ax: np.ndarray, ay: np.ndarray, bx: np.ndarray, by: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """_point_segment, and the closest point's t before clipping."""
    abx, aby = bx - ax, by - ay
    length2 = abx * abx + aby * aby
    t = ((px - ax) * abx + (py - ay) * aby) / np.where(length2 > 0, length2, 1.0)
    clipped = np.clip(t, 0.0, 1.0)
    return np.hypot(ax + clipped * abx - px, ay + clipped * aby - py), t


def _side(o: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Twice the signed area of the triangle (o, u, v), row by row."""
    return (u[:, 0] - o[:, 0]) * (v[:, 1] - o[:, 1]) - (u[:, 1] - o[:, 1]) * (v[:, 0] - o[:, 0])


def segment_distances(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """Least distance between segments, row by row: rows (ax, ay, bx, by) of `first` and `second`
    ((k, 4) each, or one row against many): 0 where they cross, else the least of the four
    endpoint-to-segment distances."""
    first, second = np.broadcast_arrays(np.atleast_2d(first), np.atleast_2d(second))
    p, q, a, b = first[:, :2], first[:, 2:], second[:, :2], second[:, 2:]
    gap = np.minimum(
        np.minimum(point_segment_distances(p, a, b), point_segment_distances(q, a, b)),
        np.minimum(point_segment_distances(a, p, q), point_segment_distances(b, p, q)),
    )
    crossing = (_side(p, q, a) * _side(p, q, b) < 0) & (_side(a, b, p) * _side(a, b, q) < 0)
    return np.where(crossing, 0.0, gap)


def distinct(values: np.ndarray) -> np.ndarray:
    """The distinct values, sorted: np.unique by sorting (numpy 2's hashing np.unique is two
    orders of magnitude slower on these arrays of pair keys)."""
    ordered = np.sort(values)
    keep = np.ones(len(ordered), dtype=bool)
    keep[1:] = ordered[1:] != ordered[:-1]
    return ordered[keep]


def _spread(counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For items with `counts` entries each: the item of every entry, and its rank within the item."""
    owner = np.repeat(np.arange(len(counts)), counts)
    rank = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
    return owner, rank


class CapsuleIndex:
    """Capsules (axes (m, 4) as ax, ay, bx, by; radii (m,)) in a uniform grid of square buckets of
    `side`: each is listed in every bucket that its axis's box, grown by its radius + side / 2,
    meets. A segment sampled every `side` along it then finds, in its samples' buckets, every
    capsule that comes within its radius of the segment: a broad phase, the exact distance decides."""

    def __init__(self, axes: np.ndarray, radii: np.ndarray, side: float | None = None):
        self.axes, self.radii = axes, radii
        self.discs = bool(np.all(axes[:, :2] == axes[:, 2:]))  # every capsule a point
        if side is None:
            spans = np.hypot(*(axes[:, 2:] - axes[:, :2]).T)
            side = float(max(2.0 * np.median(radii), np.median(spans), 1e-3)) if len(axes) else 1.0
        self.side = side
        grow = (radii + side / 2 + TOLERANCE_M)[:, None]
        low = np.minimum(axes[:, :2], axes[:, 2:]) - grow
        high = np.maximum(axes[:, :2], axes[:, 2:]) + grow
        self.origin = low.min(axis=0) if len(axes) else np.zeros(2)
        first = np.floor((low - self.origin) / side).astype(np.int64)
        last = np.floor((high - self.origin) / side).astype(np.int64)
        self.shape = (last.max(axis=0) + 1) if len(axes) else np.ones(2, dtype=np.int64)
        span = last - first + 1
        owner, rank = _spread(span[:, 0] * span[:, 1])
        key = (
            (first[owner, 0] + rank % span[owner, 0]) * self.shape[1]
            + first[owner, 1]
            + rank // span[owner, 0]
        )
        order = np.argsort(key, kind="stable")
        self.members = owner[order]
        self.starts = np.searchsorted(key[order], np.arange(int(self.shape[0] * self.shape[1]) + 1))

    def near(self, segments: np.ndarray, unique: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """(segment, capsule) index pairs, among them every capsule that comes within its radius of
        its segment (rows (ax, ay, bx, by); a point is a segment of length 0); each pair once, or
        with `unique` False as often as the segment's samples find it (cheaper when a test on
        the pairs does not mind)."""
        lengths = np.hypot(segments[:, 2] - segments[:, 0], segments[:, 3] - segments[:, 1])
        pieces = np.ceil(lengths / self.side)
        owner, step = _spread(pieces.astype(np.int64) + 1)
        t = step / np.maximum(pieces[owner], 1.0)
        x = segments[owner, 0] + t * (segments[owner, 2] - segments[owner, 0])
        y = segments[owner, 1] + t * (segments[owner, 3] - segments[owner, 1])
        bx = np.floor((x - self.origin[0]) / self.side).astype(np.int64)
        by = np.floor((y - self.origin[1]) / self.side).astype(np.int64)
        inside = (bx >= 0) & (by >= 0) & (bx < self.shape[0]) & (by < self.shape[1])
        key = bx[inside] * self.shape[1] + by[inside]
        begin = self.starts[key]
        sample, rank = _spread(self.starts[key + 1] - begin)
        capsule = self.members[begin[sample] + rank]
        segment = owner[inside][sample]
        if not unique:
            return segment, capsule
        width = len(self.axes) + 1
        pairs = distinct(segment * width + capsule)
        return pairs // width, pairs % width

    def free(self, segments: np.ndarray, touching: bool = False, chunk: int = 1 << 19) -> np.ndarray:
        """Which segments keep at least radius - TOLERANCE_M from every capsule's axis; with
        `touching` (discs only), a disc the segment touches (within TOLERANCE_M) between its
        ends blocks it too. Checked first against the capsules in their ends' buckets (where
        most blocked ones are blocked: a tangent's end touches its own circle, beside its
        neighbours), then the rest whole."""
        free = np.ones(len(segments), dtype=bool)
        if len(segments) == 0 or len(self.axes) == 0:
            return free
        # A pair costs a point distance for discs (then repeats are cheaper than removing them),
        # four and a crossing test for longer capsules.
        unique = not self.discs
        for ends in (segments[:, :2], segments[:, 2:]):
            rows, capsules = self.near(np.hstack((ends, ends)), unique)
            self._check(segments, rows, capsules, free, touching, chunk)
        open_ = np.flatnonzero(free)
        rows, capsules = self.near(segments[open_], unique)
        self._check(segments, open_[rows], capsules, free, touching, chunk)
        return free

    def _check(
        self,
        segments: np.ndarray,
        rows: np.ndarray,
        capsules: np.ndarray,
        free: np.ndarray,
        touching: bool,
        chunk: int,
    ) -> None:
        """Marks blocked (free = False) each segment nearer than radius - TOLERANCE_M to a capsule
        of its pairs (with `touching`, or within TOLERANCE_M of a disc at a point between its ends)."""
        keep = free[rows]
        rows, capsules = rows[keep], capsules[keep]
        for first in range(0, len(rows), chunk):
            row, capsule = rows[first : first + chunk], capsules[first : first + chunk]
            ends = segments[row]
            radius = self.radii[capsule]
            if self.discs:  # every capsule a point: its distance to the segment
                gaps, t = _point_segment_at(
                    self.axes[capsule, 0],
                    self.axes[capsule, 1],
                    ends[:, 0],
                    ends[:, 1],
                    ends[:, 2],
                    ends[:, 3],
                )
                blocked = gaps < radius - TOLERANCE_M
                if touching:
                    blocked |= (gaps < radius + TOLERANCE_M) & (t > 1e-9) & (t < 1 - 1e-9)
            else:
                blocked = segment_distances(ends, self.axes[capsule]) < radius - TOLERANCE_M
            free[row[blocked]] = False
