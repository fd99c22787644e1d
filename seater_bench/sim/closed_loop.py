"""The one closed loop: measure -> solve -> delay and hold -> step -> record, a pure function of
a RunSpec.

Each step k:
1. measure: the true pose (or, with `plant.localisation: odometry`, the plant's wheel odometry)
   plus N(0, sigma^2) on x and y (localisation noise);
2. waypoint runs: move on past every waypoint the measured pose has reached (next_waypoint);
3. stop if the measured pose is within both goal tolerances of the target (of a waypoint run:
   the last waypoint, once it is the current one), or if max_time_s is used up;
4. solve the OCP from the measured pose towards the target (current waypoint), warm-started from
   the shifted previous plan; if the solver fails, apply the shifted previous plan instead (zero
   control if there is none);
5. apply u_0 * (1 + control_rel * N(0, 1)) per component (control noise) to the plant for dt;
   with `loop:` delays the command reaches the robot later and the previous one holds meanwhile,
   and a solve longer than dt leaves the next samples busy (hold.py, docs/delay.md); with
   `plant.actuator` the held command goes through the robot's actuator (actuator.py) into the
   plant.

All randomness comes from numpy Generators spawned from SeedSequence(spec.seed) (localisation,
control, and the actuator's noise, a stream of its own), so the same
spec gives the same trajectory on any worker, in any order. Only the timing fields vary. The
plant is built fresh for every run (plant.make_plant), so no state passes between runs.

The compiled RTI can run a whole loop in C (2.0-2.9x faster on the fast sweeps): an accelerator
of this loop, used only for a spec whose every field its allow-list (control/rti/coverage.py)
says it implements; anything else, a new field included, runs here.
"""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import replace

import numpy as np

from ..control.guesses import keep_outs
from ..control.interface import Observation, SeaterController, replayable
from ..control.kinds import controller_for, implementation
from ..control.nmpc_policy import NMPC
from ..control.obstacle_slots import slot_keep_outs
from ..control.protocol import ClosedLoopRunner
from ..errors import SeaterBenchError
from ..scenario.spec import RunSpec
from ..solver_stack import casadi_version
from .actuator import actuated, model_actuator
from .hold import SAME_INSTANT_S, Arrival, advance, arrival, compute_delay, hold_pieces, odometry_cuts
from .metrics import compute_metrics, real_time_deadline_s
from .plant import make_plant
from .probe import Probe, cpu_replays, normalised_metrics, quiet_cpu_s

# The controller's side of the loop lives in steering.py (the ROS controller node shares it);
# its names stay importable from here.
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
from .tracking_metrics import PREDICTION_STEPS, predicted_position, prediction_error
from .trajectory import RunResult, Trajectory, steps_trajectory


def _simulate_compiled(
    nmpc: NMPC, runner: ClosedLoopRunner, spec: RunSpec, timeout_s: float | None, build_time: float
) -> tuple[dict, Trajectory]:
    """simulate() for a solver that runs the whole loop itself (ClosedLoopRunner.can_run): the
    same trajectory; its slowest steps replayed through the NMPC from their own warm starts."""
    loop = runner.run_closed_loop(spec, timeout_s)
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
        observation = Observation.of_rows(
            loop.measured_states[k], target, seen, spec.vehicle, spec.dt_s, int(k), k * spec.dt_s
        )
        state = nmpc.state_at(spec, plan, duals)
        replays = (
            nmpc.compute(observation, state).solve_time_s for _ in range(spec.thresholds.replay_repeats)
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
    metrics = compute_metrics(spec, trajectory, loop.wall_time_s, build_time)
    return {**metrics, "overruns": 0, "compute_delay_max_s": 0.0}, trajectory


def simulate(
    spec: RunSpec,
    timeout_s: float | None = None,
    controller: SeaterController | None = None,
    accelerate: bool = True,
) -> RunResult:
    """Run one closed loop of `spec` to the goal or the time limit and compute its metrics.

    controller: any controller of the one contract (control/interface.py; an NMPC solver or a
    peer such as do-mpc behind control.nmpc_policy.NMPC(solver)), charged its `build_time_s`;
    default the spec's own (the cached NMPC of its structure, or its baseline or plugin). A
    controller that does not declare `replayable = True` is not re-solved after the run.

    accelerate: let an NMPC solver that runs whole loops itself (the compiled RTI's C loop) run
    the spec where its allow-list covers every field; False runs this Python loop always (the
    differential test holds the two bit-identical).

    timeout_s bounds the wall-clock time of the loop (checked every step); the only way
    wall-clock time can change the trajectory is by raising RunTimeout. Timing metrics, and with
    them the real-time verdict, are measured (see docs/timing.md).

    The record names what computed it: `controller_impl` (kinds.implementation; "+c_loop" where
    the C loop ran) and `casadi_version`."""
    if controller is None:
        controller, build_time = controller_for(spec)
    elif not isinstance(controller, SeaterController):
        name = type(controller).__name__
        hint = (
            "; an NMPC solver goes behind control.nmpc_policy.NMPC(solver)"
            if hasattr(controller, "solve")
            else ""
        )
        raise SeaterBenchError(
            f"simulate(controller={name}): expected a controller with start(spec) and "
            f"compute(observation, state) (control/interface.py){hint}"
        )
    else:
        build_time = float(getattr(controller, "build_time_s", 0.0))
    impl = implementation(controller, spec)
    runner = controller.closed_loop_runner(spec) if accelerate and isinstance(controller, NMPC) else None
    if runner is not None:
        assert isinstance(controller, NMPC)
        metrics, trajectory = _simulate_compiled(controller, runner, spec, timeout_s, build_time)
        impl += "+c_loop"
    else:
        metrics, trajectory = _python_loop(spec, timeout_s, controller, build_time)
    metrics["controller_impl"] = impl
    metrics["casadi_version"] = casadi_version()
    return RunResult(spec, metrics, trajectory)


def _python_loop(
    spec: RunSpec, timeout_s: float | None, controller: SeaterController, build_time: float
) -> tuple[dict, Trajectory]:
    """The loop of the module docstring, step by step in Python."""
    loop = spec.loop
    dt = spec.dt_s
    localisation_rng, control_rng = noise_generators(spec)
    plant = actuated(make_plant(spec), spec)  # behind the robot's actuator, if it has one
    steering = Steering(spec, controller)
    model = model_actuator(spec)  # the controller's actuator model, if it has one
    use_odometry = spec.plant.localisation == "odometry"
    slow = loop.slowdown if loop.compute_delay == "scaled" else 1.0

    sample = plant.reset(spec.start)
    if model is not None:
        model.reset(spec.start)
    seen = sample  # the latest odometry sample the controller can read
    true_states, measured_states, odometry_states = [sample.true.copy()], [], [sample.odometry.copy()]
    commanded, applied, solve_times, iterations, success, steered_to = [], [], [], [], [], []
    cpu_times: list[float] = []
    phase_times: list[tuple[float, ...] | None] = []  # per step; None where the solve gave none
    slowest: list[_SlowStep] = []
    replay_size = spec.thresholds.replay_steps if replayable(controller) else 0
    reached = False
    probe = Probe() if spec.thresholds.real_time_clock == "normalised" else None
    cpu_slowest: list[_SlowStep] = []  # the normalised rule replays the slowest by CPU time
    if probe is not None:
        probe.take(0)
    pending: deque[Arrival] = deque()  # commands on their way to the robot
    held = np.zeros(2)  # before the first command arrives the robot stands still
    next_solve, overruns, delays = 0, 0, []
    measured = np.zeros(3)
    last_command = last_applied = np.zeros(2)
    # Nav2's prediction error, in runs with something between command and motion to predict
    ahead = min(PREDICTION_STEPS, spec.horizon)
    predicting = spec.plant.actuator is not None or spec.controller.model_actuator is not None or loop.delayed
    predictions: dict[int, tuple[float, float]] = {}

    started = time.perf_counter()
    for k in range(spec.max_steps + 1):
        busy = k < next_solve  # the previous solve overran: no measurement, no solve
        if not busy:
            source = seen if loop.odometry_rate_hz is not None else sample
            measured = (source.odometry if use_odometry else source.true).copy()
            measured[:2] += localisation_rng.normal(0.0, 1.0, 2) * spec.localisation_sigma_m
            steering.sense(source.true, measured, k * dt)  # world.sensing's scan, if it has one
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
            phases: tuple[float, ...] | None = (0.0, 0.0, 0.0)
        else:
            solve_from = measured if model is None else model.predict(measured, held)
            plan, controls = steering.solve(solve_from, step=k)
            # The observation and state this step was computed from, kept for the replay.
            observation = steering.last_observation
            assert observation is not None  # set by the solve above
            step = _SlowStep(plan.solve_time_s, k, observation, steering.last_state)
            keep_slowest(slowest, replay_size, step)
            if probe is not None:  # between steps, outside both clocks: the trajectory is untouched
                keep_slowest(cpu_slowest, replay_size, replace(step, solve_time_s=plan.cpu_time_s))
                probe.tick(k, plan.cpu_time_s)
            last_command = controls[0]
            if predicting:
                predictions[k] = predicted_position(solve_from, controls, dt, ahead)
            last_applied = controls[0] * (1.0 + spec.control_noise_rel * control_rng.normal(0.0, 1.0, 2))
            tau = compute_delay(spec, plan.solve_time_s, plan.cpu_time_s)
            delays.append(tau)
            overruns += tau > dt + SAME_INSTANT_S
            where = arrival(k, tau + loop.actuation_delay_s, dt)
            pending.append(Arrival(where.step, where.offset_s, last_applied))
            next_solve = k + max(1, math.ceil(tau / dt - SAME_INSTANT_S))
            wall, cpu = slow * plan.solve_time_s, slow * plan.cpu_time_s
            plan_iterations, plan_success = plan.iterations, plan.success
            phases = None if plan.phases is None else tuple(slow * p for p in plan.phases)
        # Without delays the command arrives at offset 0 of its own step: one piece of dt.
        pieces, held = hold_pieces(k, dt, held, pending, odometry_cuts(k, dt, loop.odometry_rate_hz))
        sample, cut = advance(plant, pieces, sample)
        if model is not None:  # its twin of the actuator sees what the robot's does
            for duration, control, _ in pieces:
                model.step(control, duration)
        seen = cut or seen

        true_states.append(sample.true.copy())
        odometry_states.append(sample.odometry.copy())
        steered_to.append(steering.index)
        commanded.append(last_command)
        applied.append(last_applied)
        solve_times.append(wall)
        cpu_times.append(cpu)
        phase_times.append(phases)
        iterations.append(plan_iterations)
        success.append(plan_success)
    wall_time = time.perf_counter() - started
    replay_steps, replay_times = replay_slowest(controller, slowest, spec.thresholds.replay_repeats)
    normalised = None
    if probe is not None:
        probe.take(len(cpu_times))
        replays = cpu_replays(controller, cpu_slowest, spec)
        normalised = normalised_metrics(cpu_times, real_time_deadline_s(spec), probe, quiet_cpu_s(), replays)

    trajectory = steps_trajectory(
        dt,
        reached,
        (true_states, measured_states, odometry_states),
        (commanded, applied),
        (solve_times, cpu_times, [] if None in phase_times else phase_times, iterations, success),
        steered_to,
        (replay_steps, slow * replay_times),
    )
    metrics = compute_metrics(spec, trajectory, wall_time, build_time, normalised)
    metrics["overruns"] = int(overruns)
    metrics["compute_delay_max_s"] = float(max(delays, default=0.0))
    if predicting:
        metrics["prediction_error_m"] = prediction_error(trajectory.true_states, predictions, ahead)
    return metrics, trajectory
