"""Between the controller and the robot: the computation and actuation delays of `loop:`, the
zero-order hold and the odometry's rate (docs/delay.md). The one closed loop (closed_loop.py)
takes each step's command through these.

Samples t_k = k dt. At a sample where the controller is free it measures (the latest odometry
sample, with loop.odometry_rate_hz), solves, and its command reaches the robot at
t_k + tau_k + a, where tau_k is the compute delay (fixed: delay_s; scaled: slowdown x the
step's solve time on the real-time rule's clock: thread CPU under `cpu`, else wall) and a the
actuation delay. Zero-order hold: the robot drives the previous command until then; the plant
is integrated piecewise over each step, split at every arrival (hold_pieces). Overrun: a
tau_k > dt; the next solve starts at the first sample at or after t_k + tau_k (the samples in
between are "busy": no measurement, no solve, recorded with zero solve time and the held
command). Under `scaled` the recorded solve times (both clocks, phases, replays) are the
slowed ones, s x measured: what the s x slower computer would have timed.

With every delay zero a command arrives at offset 0 of its own step and holds for exactly dt:
one plant step of dt, as a loop without `loop:` takes."""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from ..scenario.spec import RunSpec
from .plant import MujocoPlant, PlantModel, PlantSample
from .trajectory import Trajectory

SAME_INSTANT_S = 1e-9  # seconds: two instants closer than this are the same instant


@dataclass(frozen=True)
class Arrival:
    """A command on its way: it reaches the robot `offset_s` into step `step` (0 <= offset < dt)."""

    step: int
    offset_s: float
    control: np.ndarray


def arrival(k: int, delay_s: float, dt: float) -> Arrival:
    """Where t_k + delay falls: in step k + floor(delay / dt), at the remainder."""
    whole = math.floor(delay_s / dt + SAME_INSTANT_S)
    return Arrival(k + whole, max(0.0, delay_s - whole * dt), np.zeros(2))


def hold_pieces(
    step: int, dt: float, held: np.ndarray, pending: deque[Arrival], cuts: tuple[float, ...] = ()
) -> tuple[list[tuple[float, np.ndarray, bool]], np.ndarray]:
    """The zero-order hold over step `step`: (duration, control, ends_on_a_cut) pieces that cover
    [0, dt) and the command held at its end. A command arriving at offset a replaces the held
    one from a on (before a the old one acts); arrivals are consumed from `pending` (in order).
    `cuts` are further offsets to split at (odometry samples). Pieces of zero length are left
    out, so with no arrival inside the step it is one piece of exactly dt."""
    bounds: list[tuple[float, np.ndarray | None]] = []
    while pending and pending[0].step == step:
        command = pending.popleft()
        bounds.append((command.offset_s, command.control))
    bounds += [(cut, None) for cut in cuts if SAME_INSTANT_S < cut < dt - SAME_INSTANT_S]
    bounds.sort(key=lambda b: b[0])
    pieces, at = [], 0.0
    for offset, control in bounds:
        if offset - at > SAME_INSTANT_S:
            pieces.append((offset - at, held, control is None))
            at = offset
        if control is not None:
            held = control
    pieces.append((dt - at if pieces else dt, held, any(cut >= dt - SAME_INSTANT_S for cut in cuts)))
    return pieces, held


def compute_delay(spec: RunSpec, wall_s: float, cpu_s: float) -> float:
    """tau_k of one solve (measured times, before any slowdown)."""
    loop = spec.loop
    if loop.compute_delay == "fixed":
        return loop.delay_s
    if loop.compute_delay == "scaled":
        measured = cpu_s if spec.thresholds.real_time_clock == "cpu" and math.isfinite(cpu_s) else wall_s
        return loop.slowdown * measured
    return 0.0


def overrun_steps(spec: RunSpec, trajectory: Trajectory) -> np.ndarray:
    """The solved steps whose compute delay exceeded dt (for plots: recorded times are already
    slowed under `scaled`, so they are not scaled again)."""
    wall = np.asarray(trajectory.solve_times, dtype=float)
    solved = wall > 0
    if spec.loop.compute_delay == "fixed":
        delays = np.where(solved, spec.loop.delay_s, 0.0)
    elif spec.loop.compute_delay == "scaled":
        cpu = np.asarray(trajectory.cpu_solve_times, dtype=float)
        use_cpu = (
            spec.thresholds.real_time_clock == "cpu" and len(cpu) == len(wall) and np.all(np.isfinite(cpu))
        )
        delays = cpu if use_cpu else wall
    else:
        return np.zeros(0, dtype=int)
    return np.flatnonzero(solved & (delays > spec.dt_s + SAME_INSTANT_S))


def odometry_cuts(k: int, dt: float, rate_hz: float | None) -> tuple[float, ...]:
    """Offsets in (0, dt] of the odometry samples j / rate inside step k."""
    if rate_hz is None:
        return ()
    first, last = (
        math.floor(k * dt * rate_hz + SAME_INSTANT_S) + 1,
        math.floor((k + 1) * dt * rate_hz + SAME_INSTANT_S),
    )
    return tuple(j / rate_hz - k * dt for j in range(first, last + 1))


def advance(
    plant: PlantModel, pieces: list[tuple[float, np.ndarray, bool]], sample: PlantSample
) -> tuple[PlantSample, PlantSample | None]:
    """Drive the plant through the pieces; the sample at the end and at the last cut (odometry)."""
    quantum = plant.params.timestep_s if isinstance(plant, MujocoPlant) else 0.0
    cut = None
    for duration, control, ends_on_cut in pieces:
        # MuJoCo steps in whole physics steps: an arrival acts at the step it falls in.
        if quantum and round(duration / quantum) == 0:
            continue
        sample = plant.step(control, duration)
        if ends_on_cut:
            cut = sample
    return sample, cut
