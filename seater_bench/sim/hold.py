"""The closed loop with delays (loop.compute_delay fixed / scaled, loop.actuation_delay_s,
loop.odometry_rate_hz): simulate() hands every such run here (docs/delay.md).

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

With every delay zero this is simulate()'s loop step for step (tested bit for bit).
"""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass

import numpy as np

from ..control.protocol import OCPController
from ..scenario.spec import RunSpec
from .metrics import compute_metrics
from .plant import MujocoPlant, PlantModel, PlantSample, make_plant
from .steering import RunTimeout, Steering, _SlowStep, keep_slowest, noise_generators, replay_slowest
from .trajectory import RunResult, Trajectory, steps_trajectory

_EPS = 1e-9  # seconds: two instants closer than this are the same instant


@dataclass(frozen=True)
class Arrival:
    """A command on its way: it reaches the robot `offset_s` into step `step` (0 <= offset < dt)."""

    step: int
    offset_s: float
    control: np.ndarray


def arrival(k: int, delay_s: float, dt: float) -> Arrival:
    """Where t_k + delay falls: in step k + floor(delay / dt), at the remainder."""
    whole = math.floor(delay_s / dt + _EPS)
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
    bounds += [(cut, None) for cut in cuts if _EPS < cut < dt - _EPS]
    bounds.sort(key=lambda b: b[0])
    pieces, at = [], 0.0
    for offset, control in bounds:
        if offset - at > _EPS:
            pieces.append((offset - at, held, control is None))
            at = offset
        if control is not None:
            held = control
    pieces.append((dt - at if pieces else dt, held, any(cut >= dt - _EPS for cut in cuts)))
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
    return np.flatnonzero(solved & (delays > spec.dt_s + _EPS))


def _odometry_cuts(k: int, dt: float, rate_hz: float | None) -> tuple[float, ...]:
    """Offsets in (0, dt] of the odometry samples j / rate inside step k."""
    if rate_hz is None:
        return ()
    first, last = math.floor(k * dt * rate_hz + _EPS) + 1, math.floor((k + 1) * dt * rate_hz + _EPS)
    return tuple(j / rate_hz - k * dt for j in range(first, last + 1))


def _advance(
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


def simulate_delayed(
    spec: RunSpec, timeout_s: float | None, controller: OCPController, build_time: float
) -> RunResult:
    """simulate() for a spec whose loop has delays (LoopOptions.delayed): see the module docstring."""
    loop = spec.loop
    dt = spec.dt_s
    localisation_rng, control_rng = noise_generators(spec)
    plant = make_plant(spec)
    steering = Steering(spec, controller)
    use_odometry = spec.plant.localisation == "odometry"
    slow = loop.slowdown if loop.compute_delay == "scaled" else 1.0

    sample = plant.reset(spec.start)
    seen = sample  # the latest odometry sample the controller can read
    true_states, measured_states, odometry_states = [sample.true.copy()], [], [sample.odometry.copy()]
    commanded, applied, solve_times, iterations, success, steered_to = [], [], [], [], [], []
    cpu_times: list[float] = []
    phase_times: list[tuple[float, ...]] = []
    slowest: list[_SlowStep] = []
    replay_size = spec.thresholds.replay_steps if getattr(controller, "replayable", True) else 0
    reached = False
    pending: deque[Arrival] = deque()
    held = np.zeros(2)  # before the first command arrives the robot stands still
    next_solve, overruns, delays = 0, 0, []
    measured = np.zeros(3)
    last_command = np.zeros(2)
    last_applied = np.zeros(2)

    started = time.perf_counter()
    for k in range(spec.max_steps + 1):
        busy = k < next_solve
        if not busy:
            source = seen if loop.odometry_rate_hz is not None else sample
            measured = (source.odometry if use_odometry else source.true).copy()
            measured[:2] += localisation_rng.normal(0.0, 1.0, 2) * spec.localisation_sigma_m
        measured_states.append(measured)
        if not busy and steering.observe(measured):
            reached = True
            break
        if k == spec.max_steps:
            break
        if timeout_s is not None and time.perf_counter() - started > timeout_s:
            raise RunTimeout(f"still running after {timeout_s:g} s of wall-clock time (step {k})")
        if busy:
            wall = cpu = 0.0
            plan_iterations, plan_success = 0, True
        else:
            prior = (steering.target, steering.previous_plan, steering.previous_duals)
            plan, controls = steering.solve(measured, step=k)
            keep_slowest(
                slowest,
                replay_size,
                _SlowStep(plan.solve_time_s, k, measured, *prior, steering.step_obstacles),
            )
            last_command = controls[0]
            last_applied = controls[0] * (1.0 + spec.control_noise_rel * control_rng.normal(0.0, 1.0, 2))
            tau = compute_delay(spec, plan.solve_time_s, plan.cpu_time_s)
            delays.append(tau)
            overruns += tau > dt + _EPS
            where = arrival(k, tau + loop.actuation_delay_s, dt)
            pending.append(Arrival(where.step, where.offset_s, last_applied))
            next_solve = k + max(1, math.ceil(tau / dt - _EPS))
            wall, cpu = slow * plan.solve_time_s, slow * plan.cpu_time_s
            plan_iterations, plan_success = plan.iterations, plan.success
            if plan.phases is not None:
                phase_times.append(tuple(slow * p for p in plan.phases))
        pieces, held = hold_pieces(k, dt, held, pending, _odometry_cuts(k, dt, loop.odometry_rate_hz))
        sample, cut = _advance(plant, pieces, sample)
        seen = cut or seen

        true_states.append(sample.true.copy())
        odometry_states.append(sample.odometry.copy())
        steered_to.append(steering.index)
        commanded.append(last_command)
        applied.append(last_applied)
        solve_times.append(wall)
        cpu_times.append(cpu)
        iterations.append(plan_iterations)
        success.append(plan_success)
    wall_time = time.perf_counter() - started
    replay_steps, replay_times = replay_slowest(
        controller, slowest, steering.obstacles, spec, spec.thresholds.replay_repeats
    )

    solved_phases = np.zeros((len(solve_times), 3))
    if phase_times and len(phase_times) == len(delays):
        solved_phases[np.asarray(solve_times) > 0] = np.array(phase_times, dtype=float).reshape(-1, 3)
    trajectory = steps_trajectory(
        dt,
        reached,
        (true_states, measured_states, odometry_states),
        (commanded, applied),
        (solve_times, cpu_times, solved_phases if phase_times else [], iterations, success),
        steered_to,
        (replay_steps, slow * replay_times),
    )
    metrics = compute_metrics(spec, trajectory, wall_time, build_time)
    metrics["overruns"] = int(overruns)
    metrics["compute_delay_max_s"] = float(max(delays, default=0.0))
    return RunResult(spec, metrics, trajectory)
