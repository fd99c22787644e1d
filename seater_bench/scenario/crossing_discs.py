"""Crossing discs in the style of DynaBARN: `world.moving_discs` adds `count` moving
discs to every world, each crossing the run's straight start -> goal line.

Disc i of world w is drawn from SeedSequence([world.seed, w, CROSSING_STREAM, i]): a point of
the line at a fraction u ~ U(0.2, 0.8) of its length, a time T ~ U(time_s) at which the disc's
centre is there, a speed ~ U(speed_mps) and a direction at an angle ~ U(45, 135) degrees to the
line, either side. It moves at constant velocity, so it starts at crossing point - T v. A draw
that would start on the robot (within its radius + the disc's + safety margin + 0.1 m) is drawn
again from the next sub-seed. The world's discs, path and difficulty scores are those of its
static discs: the moving ones do not enter the feasibility search.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .world_config import MovingDiscs

CROSSING_STREAM = 24  # keeps these draws apart from the world's own SeedSequence([seed, w, r])
_MAX_TRIES = 100


def crossing_discs(
    config: MovingDiscs, seed: int, world: int, start: tuple, goal: tuple, clear_m: float
) -> list[dict]:
    """The discs' obstacle fields (x, y, diameter_m, velocity) of world `world`; clear_m: the
    robot's radius + safety margin."""
    p0, p1 = np.array(start[:2], dtype=float), np.array(goal[:2], dtype=float)
    line = p1 - p0
    heading = math.atan2(line[1], line[0])
    discs = []
    for i in range(config.count):
        for attempt in range(_MAX_TRIES):
            rng = np.random.default_rng(np.random.SeedSequence([seed, world, CROSSING_STREAM, i, attempt]))
            u, crossing_time = rng.uniform(0.2, 0.8), rng.uniform(*config.time_s)
            speed = rng.uniform(*config.speed_mps)
            angle = heading + math.radians(rng.uniform(45.0, 135.0)) * (1 if rng.random() < 0.5 else -1)
            velocity = speed * np.array([math.cos(angle), math.sin(angle)])
            centre = p0 + u * line - crossing_time * velocity
            if np.hypot(*(centre - p0)) >= clear_m + config.diameter_m / 2 + 0.1:
                break
        discs.append(
            {
                "x": float(centre[0]),
                "y": float(centre[1]),
                "diameter_m": config.diameter_m,
                "velocity": (float(velocity[0]), float(velocity[1])),
            }
        )
    return discs
