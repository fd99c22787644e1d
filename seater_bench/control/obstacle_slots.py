"""Which obstacles the controller sees at a step when `controller.max_obstacles` is K: the K
nearest to its predicted path, each kept in the slot it had while it stays among them.

The predicted path is the previous plan shifted one step (what the warm start starts from),
rolled out from the measured pose with the controller's Euler model; at the first step, with no
plan yet, the straight line from the measured pose to the target. An obstacle's distance to it
is the distance from its centre to the polyline (segments included) minus its keep-out radius,
ties broken by the lower obstacle index. Slots left over (fewer than K obstacles) hold
PARKED_KEEP_OUT. rti_driver.c does the same in C (rti_choose_obstacles), operation for
operation, so the compiled closed loop picks the same obstacles (tests/test_rti.py).
"""

from __future__ import annotations

import math

import numpy as np

# An unused slot: 10 km from the origin with keep-out radius 0, so its constraint
# (x - x_ob)^2 + (y - y_ob)^2 - 0 >= 0 holds everywhere and its linearisation could only cut a
# step that moves the robot 5 km, which no horizon does.
PARKED_KEEP_OUT = (1.0e4, 1.0e4, 0.0)
EMPTY_SLOT = -1


def predicted_path(
    measured: np.ndarray, previous_plan: np.ndarray | None, target: np.ndarray, dt: float
) -> np.ndarray:
    """(n, 2) points of the path the controller expects to drive (see the module docstring)."""
    if previous_plan is None:
        return np.array([measured[:2], target[:2]], dtype=float)
    x, y, theta = (float(value) for value in measured[:3])
    points = [(x, y)]
    controls = np.asarray(previous_plan, dtype=float).tolist()  # Python floats: numpy scalars are slow
    # Scalar math, in the order of model.euler_step, so the C twin rounds identically; the
    # controls shifted one step, the last repeated (guesses.shifted).
    for v, omega in controls[1:] + controls[-1:]:
        x, y, theta = x + dt * (v * math.cos(theta)), y + dt * (v * math.sin(theta)), theta + dt * omega
        points.append((x, y))
    return np.array(points, dtype=float)


def segment_distances(centres: np.ndarray, path: np.ndarray) -> np.ndarray:
    """(M, S): distance from each centre (M, 2+) to each segment of the polyline `path` (S + 1, 2)
    (a single point: S = 1, the distance to it). For segment a -> b the closest point is
    a + s (b - a), s = clip(((c - a).(b - a)) / |b - a|^2, 0, 1).

    Only + - * / and sqrt, elementwise, so the result is bit-identical to rti_path_distance's."""
    cx, cy = centres[:, 0:1], centres[:, 1:2]
    if len(path) == 1:
        dx, dy = path[0, 0] - cx, path[0, 1] - cy
        return np.sqrt(dx * dx + dy * dy)
    ax, ay = path[:-1, 0], path[:-1, 1]
    abx, aby = path[1:, 0] - ax, path[1:, 1] - ay
    length2 = abx * abx + aby * aby
    s = ((cx - ax) * abx + (cy - ay) * aby) / np.where(length2 > 0, length2, 1.0)
    s = np.clip(s, 0.0, 1.0)
    dx, dy = (ax + s * abx) - cx, (ay + s * aby) - cy
    return np.sqrt(dx * dx + dy * dy)


def path_distances(keep_outs: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Per obstacle: centre-to-polyline distance minus keep-out radius (< 0: the path enters it)."""
    return np.min(segment_distances(keep_outs, path), axis=1) - keep_outs[:, 2]


def nearest(keep_outs: np.ndarray, path: np.ndarray, k: int) -> np.ndarray:
    """Indices of the k obstacles nearest to the path, nearest first (ties: lower index first)."""
    if not len(keep_outs):
        return np.zeros(0, dtype=int)
    # A stable sort keeps equal distances in index order.
    return np.argsort(path_distances(keep_outs, path), kind="stable")[:k]


def assign_slots(previous: np.ndarray, chosen: np.ndarray) -> np.ndarray:
    """Slots for the chosen obstacles: one still chosen keeps its slot (so the shifted duals of
    the warm start stay with their obstacle); the newly chosen fill the free slots in order."""
    # Plain lists and sets: K is a handful, and numpy's set routines cost more than the work.
    wanted = chosen.tolist()
    still_chosen = set(wanted)
    kept = [index if index in still_chosen else EMPTY_SLOT for index in previous.tolist()]
    newcomers = iter([index for index in wanted if index not in kept])
    return np.array(
        [next(newcomers, EMPTY_SLOT) if index == EMPTY_SLOT else index for index in kept], dtype=int
    )


def parked_row(width: int) -> np.ndarray:
    """An empty slot's parameters: PARKED_KEEP_OUT, and with moving obstacles' rows (x, y, r,
    x_1, y_1, ..., x_N, y_N) its x, y at every stage too (rti_choose_obstacles fills the same)."""
    x, y, _ = PARKED_KEEP_OUT
    return np.array([*PARKED_KEEP_OUT, *(x, y) * ((width - 3) // 2)], dtype=float)


def slot_keep_outs(keep_outs: np.ndarray, slots: np.ndarray) -> np.ndarray:
    """The (K, width) obstacle parameters of the slots: each the row of its obstacle (3 values,
    or with moving obstacles 3 + 2N), or the parked row."""
    parameters = keep_outs[slots] if len(keep_outs) else np.empty((len(slots), keep_outs.shape[1]))
    parameters[slots == EMPTY_SLOT] = parked_row(keep_outs.shape[1])
    return parameters


class ObstacleSlots:
    """One run's K slots: which obstacle each holds, updated once per step (choose)."""

    def __init__(self, keep_outs: np.ndarray, k: int):
        self.keep_outs = np.asarray(keep_outs, dtype=float).reshape(-1, 3)
        self.slots = np.full(k, EMPTY_SLOT, dtype=int)

    def choose(
        self, measured: np.ndarray, previous_plan: np.ndarray | None, target: np.ndarray, dt: float
    ) -> np.ndarray:
        """This step's (K, 3) obstacle parameters."""
        path = predicted_path(measured, previous_plan, target, dt)
        self.slots = assign_slots(self.slots, nearest(self.keep_outs, path, len(self.slots)))
        return slot_keep_outs(self.keep_outs, self.slots)
