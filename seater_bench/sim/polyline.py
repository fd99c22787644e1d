"""Distances from points to a polyline, segments included: what the obstacle metrics
(metrics.py) and the cross-track error (tracking_metrics.py) both measure."""

from __future__ import annotations

import numpy as np

from ..control.obstacle_slots import segment_distances


def polyline_distance(points: np.ndarray, centre: tuple[float, float] | np.ndarray) -> float:
    """Minimum distance from `centre` to the polyline through `points` (K, 2), segments included.

    For segment a->b the closest point is a + s (b - a) with s = clip(((c - a).(b - a)) / |b - a|^2, 0, 1).
    Measured along segments because the keep-out constraint holds only at samples: a path can cut a
    corner of an obstacle between two samples.
    """
    return float(polyline_distances(points, np.asarray(centre, dtype=float)[None, :2])[0])


# Centre x segment pairs per numpy pass of polyline_distances: bounds its temporaries (~50 MB).
_PAIRS_PER_PASS = 1 << 20


def polyline_distances(points: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """polyline_distance of each of `centres` (M, 2+), all at once: the controller's own
    centre-to-segment distances (obstacle_slots.segment_distances), in passes of bounded memory."""
    points = np.asarray(points, dtype=float)[:, :2]
    centres = np.asarray(centres, dtype=float)
    per_pass = max(1, _PAIRS_PER_PASS // max(1, len(points) - 1))
    out = np.empty(len(centres))
    for first in range(0, len(centres), per_pass):
        chunk = slice(first, first + per_pass)
        out[chunk] = segment_distances(centres[chunk], points).min(axis=1)
    return out
