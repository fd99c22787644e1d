"""What the baselines share: the segment they follow (from the last target to the current one),
the car-like vehicle's curvature limit, and angle wrapping."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...scenario.schema import Vehicle


@dataclass(frozen=True)
class Segment:
    """The straight path from `origin` (the start, then each reached waypoint) to `target`."""

    origin: np.ndarray  # (2,)
    target: np.ndarray  # (3,)

    def follow(self, target: np.ndarray) -> Segment:
        """This segment, or the next one once the target has moved on (a waypoint was reached)."""
        t, own = target, self.target
        if t[0] == own[0] and t[1] == own[1] and t[2] == own[2]:  # array_equal costs microseconds
            return self
        return Segment(self.target[:2].copy(), np.array(target, dtype=float))


def start_segment(start: tuple[float, float, float], target: np.ndarray) -> Segment:
    return Segment(np.array(start[:2], dtype=float), np.array(target, dtype=float))


def curvature_limit(vehicle: Vehicle) -> float | None:
    """The largest path curvature |omega| / |v| of a car-like vehicle (`vehicle.model:
    bicycle`): tan(max_steering) / wheelbase; None for the unicycle, which turns on the spot."""
    if vehicle.model != "bicycle":
        return None
    return 1.0 / vehicle.min_turning_radius_m


def wrap(angle: np.ndarray | float) -> np.ndarray:
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi
