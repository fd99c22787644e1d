"""MPPI's per-step arithmetic in float32 over preallocated buffers (control/baselines/mppi.py).

Layout: every (steps x samples) array is time-major, so each operation runs over contiguous
rows of `samples` and the cumulative sums of the rollout are one add per row (NumPy's cumsum
along an axis is several times slower here). All positions are relative to the robot, which
keeps float32's 7 digits on the few metres that matter. Every reduction is NumPy's own
(einsum, sum), never BLAS, whose summation order can depend on its thread count: a seeded run
is bit-reproducible in any process on the same machine.
"""

from __future__ import annotations

import math

import numpy as np

_F = np.float32
_UNIT = 2.0**-24  # 24-bit uniforms: float32's mantissa


class Workspace:
    """The float32 buffers of one run: sampled controls and noise (2, steps, samples), the
    rollout's headings (steps + 1, samples) and positions, scratch, and the cost per point."""

    def __init__(self, samples: int, steps: int):
        shape = (steps, samples)
        self.u = np.empty((2, *shape), _F)
        self.eps = np.empty((2, *shape), _F)
        self.heading = np.empty((steps + 1, samples), _F)
        self.x, self.y = np.empty(shape, _F), np.empty(shape, _F)
        self.a, self.b, self.c, self.d = (np.empty(shape, _F) for _ in range(4))
        self.acc = np.empty(shape, _F)
        self.inside, self.mask = np.empty(shape, bool), np.empty(shape, bool)


def gaussian(rng: np.random.Generator, out: np.ndarray) -> None:
    """Fill out (2, ...) with standard normals: Box-Muller on 24-bit uniforms from the
    generator's raw 64-bit words, one word per pair (r sin in out[0], r cos in out[1]). About
    twice as fast as NumPy's float32 ziggurat here; its tails end at 5.8 sigma."""
    words = rng.bit_generator.random_raw(out[0].size).reshape(out.shape[1:])
    radius, angle = out[0], out[1]
    np.multiply(((words >> np.uint64(40)) + np.uint64(1)).astype(_F), _UNIT, out=radius)  # (0, 1]
    np.multiply((words & np.uint64(0xFFFFFF)).astype(_F), _UNIT * 2 * math.pi, out=angle)
    np.log(radius, out=radius)
    radius *= -2.0
    np.sqrt(radius, out=radius)
    sine = np.sin(angle)
    np.cos(angle, out=angle)
    angle *= radius
    np.multiply(sine, radius, out=radius)


def _accumulate(rows: np.ndarray, out: np.ndarray, start: float) -> None:
    """out[t] = start + rows[0] + ... + rows[t] (rows (T, K) -> out (T, K))."""
    np.add(rows[0], start, out=out[0])
    for t in range(1, len(rows)):
        np.add(out[t - 1], rows[t], out=out[t])


def rollout(ws: Workspace, theta0: float, dt: float) -> None:
    """Euler unicycle from (0, 0, theta0) under ws.u: headings after each step in
    ws.heading[1:], positions relative to the start in ws.x, ws.y (the plant's own Euler step)."""
    heading, step = ws.heading, ws.a
    heading[0] = theta0
    np.multiply(ws.u[1], dt, out=step)
    _accumulate(step, heading[1:], theta0)
    for trig, out in ((np.cos, ws.x), (np.sin, ws.y)):
        trig(heading[:-1], out=step)
        step *= ws.u[0]
        step *= dt
        _accumulate(step, out, 0.0)


def wrap_squared(angle: np.ndarray, scratch: np.ndarray) -> None:
    """angle <- (angle wrapped to [-pi, pi])^2, in place (rint: NumPy's remainder is slow)."""
    np.multiply(angle, 1.0 / (2 * math.pi), out=scratch)
    np.rint(scratch, out=scratch)
    scratch *= 2 * math.pi
    angle -= scratch
    angle *= angle


def add_segment_cost(
    ws: Workspace, dx: np.ndarray, dy: np.ndarray, back: tuple[float, float], weight: float
) -> None:
    """ws.acc += weight * squared distance to the segment from the target back to the origin;
    dx, dy: the points relative to the target, back: the origin relative to the target."""
    bx, by = back
    length_sq = bx * bx + by * by
    s, ex = ws.c, ws.d
    if length_sq > 0:
        np.multiply(dx, bx / length_sq, out=s)
        np.multiply(dy, by / length_sq, out=ex)
        s += ex
        np.clip(s, 0.0, 1.0, out=s)  # the nearest point's place along the segment
    else:
        s.fill(0.0)
    np.multiply(s, bx, out=ex)
    np.subtract(dx, ex, out=ex)
    ex *= ex
    np.multiply(s, by, out=s)
    np.subtract(dy, s, out=s)
    s *= s
    s += ex
    s *= weight
    ws.acc += s


def add_obstacle_cost(
    ws: Workspace, obstacles: list[list[float]], margin: float, weight: float, collision: float
) -> None:
    """ws.acc += weight * depth^2 inside `margin` of each keep-out circle (x, y, r relative to
    the robot) and `collision` at each point inside one. A circle whose margin does not reach
    the rollouts' bounding box costs nothing and is skipped before any per-point work; one that
    no point comes within the margin of, after the squared distances."""
    x, y, d2, scratch = ws.x, ws.y, ws.c, ws.d
    x_lo, x_hi, y_lo, y_hi = float(x.min()), float(x.max()), float(y.min()), float(y.max())
    any_inside = False
    for ox, oy, radius in obstacles:
        reach = radius + margin
        if ox + reach < x_lo or ox - reach > x_hi or oy + reach < y_lo or oy - reach > y_hi:
            continue
        np.subtract(x, ox, out=d2)
        d2 *= d2
        np.subtract(y, oy, out=scratch)
        scratch *= scratch
        d2 += scratch
        if float(d2.min()) >= reach * reach:  # in the box, but no point within the margin
            continue
        if collision:
            np.less(d2, radius * radius, out=ws.mask)
            if any_inside:
                ws.inside |= ws.mask
            else:
                ws.inside[...] = ws.mask
            any_inside = True
        np.sqrt(d2, out=d2)
        np.subtract(reach, d2, out=d2)  # depth inside the margin: reach - distance to the centre
        np.maximum(d2, 0.0, out=d2)
        d2 *= d2
        d2 *= weight
        ws.acc += d2
    if any_inside:
        np.add(ws.acc, collision, out=ws.acc, where=ws.inside)


def add_smoothness_cost(ws: Workspace, last: tuple[float, float], weight: float) -> None:
    """ws.acc += weight * squared change of each control from the step before (the first
    step's from the last command)."""
    change = ws.c
    for channel in (0, 1):
        u = ws.u[channel]
        np.subtract(u[1:], u[:-1], out=change[1:])
        np.subtract(u[0], last[channel], out=change[0])
        change *= change
        change *= weight
        ws.acc += change
