"""One closed-loop run: measure -> solve -> apply -> step -> record, a pure function of a RunSpec.

Each step k:
1. measure: the true pose (or, with `plant.localisation: odometry`, the plant's wheel odometry)
   plus N(0, sigma^2) on x and y (localisation noise);
2. waypoint runs: move on past every waypoint the measured pose has reached (next_waypoint);
3. stop if the measured pose is within both goal tolerances of the target (of a waypoint run:
   the last waypoint, once it is the current one), or if max_time_s is used up;
4. solve the OCP from the measured pose towards the target (current waypoint), warm-started from
   the shifted previous plan; if the solver fails, apply the shifted previous plan instead (zero
   control if there is none);
5. apply u_0 * (1 + control_rel * N(0, 1)) per component (control noise) to the plant for dt.

All randomness comes from two numpy Generators spawned from SeedSequence(spec.seed), so the same
spec gives the same trajectory on any worker, in any order. Only the timing fields vary. The
plant is built fresh for every run (plant.make_plant), so no state passes between runs.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from ..control.bicycle import for_vehicle
from ..control.factory import get_controller
from ..control.guesses import keep_outs
from ..control.kinds import protocol_controller
from ..control.obstacle_slots import slot_keep_outs
from ..control.ocp import Structure
from ..control.protocol import ClosedLoopRunner, OCPController
from ..scenario.spec import RunSpec
from .metrics import compute_metrics, real_time_deadline_s
from .plant import make_plant
from .probe import Probe, cpu_replays, normalised_metrics, quiet_cpu_s

# The controller's side of the loop lives in steering.py (the delayed loop shares it); its
# names stay importable from here.
from .steering import (  # noqa: F401 - re-exported
    RunCrashed,
    RunTimeout,
    Steering,
    _SlowStep,
    best_plan,
    goal_reached,
    keep_slowest,
    next_waypoint,
    noise_generators,
    replay_slowest,
    within,
)
from .trajectory import RunResult, Trajectory, steps_trajectory


def _simulate_compiled(
    controller: ClosedLoopRunner, spec: RunSpec, timeout_s: float | None, build_time: float
) -> RunResult:
    """simulate() for a controller that runs the whole loop itself (ClosedLoopRunner.can_run):
    the same trajectory; its slowest steps replayed through solve() from their own warm starts."""
    loop = controller.run_closed_loop(spec, timeout_s)
    if loop.timed_out:
        raise RunTimeout(f"still running after {timeout_s:g} s of wall-clock time (step {loop.steps})")
    target = np.asarray(spec.target, dtype=float)
    obstacles = keep_outs(spec)
    slowest = np.sort(np.argsort(loop.solve_times, kind="stable")[::-1][: spec.thresholds.replay_steps])
    minima = []
    for k in slowest:
        plan, duals = loop.warm_start(int(k))
        rows = obstacles if loop.obstacle_rows is None else loop.obstacle_rows[k]  # moving: the step's
        seen = rows if loop.obstacle_slots is None else slot_keep_outs(rows, loop.obstacle_slots[k])
        replays = (
            best_plan(controller, loop.measured_states[k], target, seen, spec, plan, duals).solve_time_s
            for _ in range(spec.thresholds.replay_repeats)
        )
        minima.append(min(replays))
    trajectory = Trajectory(
        dt_s=spec.dt_s,
        true_states=loop.true_states.copy(),
        measured_states=loop.measured_states.copy(),
        commanded=loop.commanded.copy(),
        applied=loop.applied.copy(),
        solve_times=loop.solve_times.copy(),
        iterations=loop.iterations,
        solver_success=loop.success,
        reached=loop.reached,
        odometry_states=loop.true_states.copy(),  # the kinematic plant: odometry is the truth
        waypoint_index=np.zeros(loop.steps, dtype=int),
        cpu_solve_times=loop.cpu_times.copy(),
        # (linearisation, QP, the rest of the timed call): the C loop has no Python around
        phase_times=np.column_stack([loop.phases, loop.solve_times - loop.phases.sum(axis=1)]),
        replay_steps=np.array(slowest, dtype=int),
        replay_times=np.array(minima, dtype=float),
    )
    return RunResult(spec, compute_metrics(spec, trajectory, loop.wall_time_s, build_time), trajectory)


def simulate(
    spec: RunSpec, timeout_s: float | None = None, controller: OCPController | None = None
) -> RunResult:
    """Run one closed loop of `spec` to the goal or the time limit and compute its metrics.

    controller: any object with the NMPC controllers' `solve(measured, target, obstacles,
    vehicle, initial_guess, duals) -> Plan` and a `build_time_s` (a peer such as do-mpc; it is
    charged its build time); default the cached NMPC of the spec's structure. A controller with
    `replayable = False` (it keeps its own warm start) is not re-solved after the run.

    timeout_s bounds the wall-clock time of the loop (checked every step); the only way
    wall-clock time can change the trajectory is by raising RunTimeout. Timing metrics, and with
    them the real-time verdict, are measured (see docs/timing.md)."""
    if controller is None and spec.controller.kind != "nmpc":  # a baseline or plugin, in Python
        controller = protocol_controller(spec)
    if controller is None:
        controller, built_now = get_controller(Structure.of(spec))
        build_time = controller.build_time_s if built_now else 0.0
        controller = for_vehicle(controller, spec.vehicle, spec.dt_s)  # the bicycle's adapter
    else:
        build_time = controller.build_time_s
    if spec.loop.delayed:  # delays in the loop: always this Python loop's twin (docs/delay.md)
        from .delayed_loop import simulate_delayed

        return simulate_delayed(spec, timeout_s, controller, build_time)
    if isinstance(controller, ClosedLoopRunner) and controller.can_run(spec) and not spec.loop.mismatched:
        return _simulate_compiled(controller, spec, timeout_s, build_time)

    localisation_rng, control_rng = noise_generators(spec)
    plant = make_plant(spec)
    steering = Steering(spec, controller)
    use_odometry = spec.plant.localisation == "odometry"

    sample = plant.reset(spec.start)
    state = sample.true
    true_states, measured_states, odometry_states = [state.copy()], [], [sample.odometry.copy()]
    commanded, applied, solve_times, iterations, success, steered_to = [], [], [], [], [], []
    cpu_times: list[float] = []
    phase_times: list[tuple[float, float, float]] = []
    slowest: list[_SlowStep] = []
    replay_size = spec.thresholds.replay_steps if getattr(controller, "replayable", True) else 0
    reached = False
    probe = Probe() if spec.thresholds.real_time_clock == "normalised" else None
    cpu_slowest: list[_SlowStep] = []  # the normalised rule replays the slowest by CPU time
    if probe is not None:
        probe.take(0)

    started = time.perf_counter()
    for k in range(spec.max_steps + 1):
        measured = (sample.odometry if use_odometry else state).copy()
        measured[:2] += localisation_rng.normal(0.0, 1.0, 2) * spec.localisation_sigma_m
        measured_states.append(measured)
        if steering.observe(measured):
            reached = True
            break
        if k == spec.max_steps:
            break
        if timeout_s is not None and time.perf_counter() - started > timeout_s:
            raise RunTimeout(f"still running after {timeout_s:g} s of wall-clock time (step {k})")
        # The warm start this step solves from, kept with its inputs for the replay.
        prior = (steering.target, steering.previous_plan, steering.previous_duals)
        plan, controls = steering.solve(measured)
        step = _SlowStep(plan.solve_time_s, k, measured, *prior, steering.step_obstacles)
        keep_slowest(slowest, replay_size, step)
        if probe is not None:  # between steps, outside both clocks: the trajectory is untouched
            keep_slowest(cpu_slowest, replay_size, replace(step, solve_time_s=plan.cpu_time_s))
            probe.tick(k, plan.cpu_time_s)
        u = controls[0] * (1.0 + spec.control_noise_rel * control_rng.normal(0.0, 1.0, 2))
        sample = plant.step(u, spec.dt_s)
        state = sample.true

        true_states.append(state.copy())
        odometry_states.append(sample.odometry.copy())
        steered_to.append(steering.index)
        commanded.append(controls[0])
        applied.append(u)
        solve_times.append(plan.solve_time_s)
        cpu_times.append(plan.cpu_time_s)
        if plan.phases is not None:
            phase_times.append(plan.phases)
        iterations.append(plan.iterations)
        success.append(plan.success)
    wall_time = time.perf_counter() - started
    replay_steps, replay_times = replay_slowest(
        controller, slowest, steering.obstacles, spec, spec.thresholds.replay_repeats
    )
    normalised = None
    if probe is not None:
        probe.take(len(cpu_times))
        replays = cpu_replays(controller, cpu_slowest, steering.obstacles, spec)
        normalised = normalised_metrics(cpu_times, real_time_deadline_s(spec), probe, quiet_cpu_s(), replays)

    trajectory = steps_trajectory(
        spec.dt_s,
        reached,
        (true_states, measured_states, odometry_states),
        (commanded, applied),
        (solve_times, cpu_times, phase_times, iterations, success),
        steered_to,
        (replay_steps, replay_times),
    )
    return RunResult(spec, compute_metrics(spec, trajectory, wall_time, build_time, normalised), trajectory)
