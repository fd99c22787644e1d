"""The controller's side of a closed loop, shared by every loop that drives one (closed_loop's
and the ROS controller node's): the waypoint switch and goal test, each step's observation and
the controller's decision with the fallback (Steering), the run's random streams, and the
slowest steps kept for the replay. closed_loop re-exports these names.

Controllers are driven only through the one contract (control/interface.py): start, compute,
and for one that declares it replayable, compute again from a kept step's observation and state.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass, field

import numpy as np

from ..control.guesses import keep_outs, shifted
from ..control.interface import Decision, Observation, SeaterController, decide
from ..control.model import wrap_angle
from ..control.nmpc_policy import best_plan  # noqa: F401 - re-exported for benchmarks/
from ..control.obstacle_slots import EMPTY_SLOT, ObstacleSlots, nearest, predicted_path, slot_keep_outs
from ..control.prediction import ObstaclePredictor, slot_rows
from ..control.protocol import Plan
from ..scenario.guidance import PathCarrot
from ..scenario.motion import any_moving
from ..scenario.schema import Pose
from ..scenario.spec import RunSpec
from .sensing import sensor_for


def within(measured: np.ndarray, pose: Pose, radius: float, heading_tol: float) -> bool:
    return (
        np.hypot(measured[0] - pose[0], measured[1] - pose[1]) <= radius
        and abs(wrap_angle(measured[2] - pose[2])) <= heading_tol
    )


def goal_reached(measured: np.ndarray, spec: RunSpec) -> bool:
    return within(measured, spec.target, spec.stop.goal_position_tol_m, spec.stop.goal_rotation_tol_rad)


def next_waypoint(index: int, measured: np.ndarray, spec: RunSpec) -> int:
    """The switching rule: while the current waypoint is not the last and the measured pose is
    within acceptance_radius_m of it with its heading within heading_tol_rad, advance to the next
    (several in one step if they are all reached). The last waypoint is the goal: it is never
    passed, the loop stops there under the `stop` tolerances."""
    switch, last = spec.waypoint_switch, len(spec.waypoints) - 1
    while index < last and within(
        measured, spec.waypoints[index], switch.acceptance_radius_m, switch.heading_tol_rad
    ):
        index += 1
    return index


class RunTimeout(Exception):
    """A run took longer in wall-clock time than the limit it was given."""


class RunCrashed(Exception):
    """A process the run depends on (a ROS node, its recorder) died before the run was done."""


class Steering:
    """The controller's side of the closed loop, one measurement at a time: the waypoint switch,
    the goal test and the controller's decision from the run's state. simulate() and the ROS
    controller node (seater_bench.ros) both drive one, so a ROS run steers exactly as an
    in-process run of the same spec."""

    def __init__(self, spec: RunSpec, controller: SeaterController):
        self.spec, self.controller = spec, controller
        self.plugin = spec.controller.kind == "plugin"  # its faults are reported as one line
        self.state = controller.start(spec)
        self.calls = 0
        # What the last compute() was given: a slow step's replay starts from exactly these.
        self.last_observation: Observation | None = None
        self.last_state: object = None
        self.target = np.asarray(spec.target, dtype=float)
        self.waypoints = np.asarray(spec.waypoints, dtype=float).reshape(-1, 3)
        # world.guidance path: the target is a carrot on the world's shortest path
        world = spec.world
        self.carrot = (
            PathCarrot(np.array(world.path), spec.target, world.lookahead_m)
            if world is not None and world.guidance == "path"
            else None
        )
        self.obstacles = keep_outs(spec)
        # controller.max_obstacles: the K the controller sees, chosen each step (obstacle_slots)
        k = spec.controller.max_obstacles
        self.slots = None if k is None else ObstacleSlots(self.obstacles, k)
        # moving obstacles: each step's predicted centres per stage (control/prediction.py)
        self.predictor = ObstaclePredictor(spec) if any_moving(spec.obstacles) else None
        self.obstacle_centres: np.ndarray | None = None  # as received over ROS (ros/obstacles.py)
        # world.sensing range or lidar: what the sensor shows this step (sense), not the world
        self.sensor = sensor_for(spec, self.obstacles)
        self.sensed: np.ndarray | None = None
        self.step_obstacles = self.obstacles  # what the last solve saw
        self.previous_plan: np.ndarray | None = None  # the controls applied last step
        self.index = 0

    def carry_over(self, old: Steering) -> None:
        """Go on from another Steering's warm start (the ROS node's new goal)."""
        self.state, self.previous_plan, self.calls = old.state, old.previous_plan, old.calls

    def observe(self, measured: np.ndarray) -> bool:
        """Move on past reached waypoints; True if the goal is reached (the loop stops)."""
        waypoints = self.waypoints
        if len(waypoints):
            self.index = next_waypoint(self.index, measured, self.spec)
            self.target = waypoints[self.index]
        elif self.carrot is not None:
            self.target = self.carrot.target(measured)
        return (self.index == len(waypoints) - 1 or not len(waypoints)) and goal_reached(measured, self.spec)

    def sense(self, truth: np.ndarray, measured: np.ndarray, time_s: float) -> None:
        """Take this step's scan (a run with world.sensing range or lidar): from the true pose,
        placed by the measured one; the next solve sees its rows."""
        if self.sensor is not None:
            self.sensed = self.sensor.rows(truth, measured, time_s)

    def _sensed_rows(self, choose: tuple) -> np.ndarray:
        """The sensed rows as the controller takes them: through its K slots; without slots,
        a stable sensor's rows as they are, a map's nearest len(obstacles) to the path."""
        assert self.sensor is not None and self.sensed is not None, "sense() before solve()"
        rows = self.sensed
        if self.slots is not None:
            self.slots.keep_outs = rows
            return self.slots.choose(*choose)
        if self.sensor.stable:
            return rows
        width = len(self.obstacles)
        chosen = nearest(rows, predicted_path(*choose), width)
        slots = np.concatenate([chosen, np.full(width - len(chosen), EMPTY_SLOT, dtype=int)])
        return slot_keep_outs(rows.reshape(-1, 3), slots)

    def solve(self, measured: np.ndarray, step: int | None = None) -> tuple[Plan, np.ndarray]:
        """The plan of this step and the controls applied (its own, or on failure the shifted
        previous plan, or zero); controls[0] is the command. step: the sample measured at, where
        solves skip samples (a delayed loop), for the obstacles' predicted tracks."""
        choose = (measured, self.previous_plan, self.target, self.spec.dt_s)
        if self.sensor is not None:
            self.step_obstacles = self._sensed_rows(choose)
        elif self.predictor is not None:
            rows = self.predictor.parameters(self.obstacle_centres, step)
            self.step_obstacles = rows if self.slots is None else slot_rows(rows, self.slots, choose)
        elif self.slots is not None:
            self.step_obstacles = self.slots.choose(*choose)
        time_s = (self.calls if step is None else step) * self.spec.dt_s
        observation = Observation.of_rows(
            measured, self.target, self.step_obstacles, self.spec.vehicle, self.spec.dt_s, self.calls, time_s
        )
        self.last_observation, self.last_state = observation, self.state
        decision = decide(self.controller, observation, self.state, self.plugin)
        self.state, self.calls = decision.state, self.calls + 1
        plan = as_plan(decision)
        if plan.success:
            controls = plan.controls
        elif self.previous_plan is not None:
            controls = shifted(self.previous_plan)
        else:
            controls = np.zeros_like(plan.controls)
        self.previous_plan = controls
        return plan, controls


def as_plan(decision: Decision) -> Plan:
    """What the loop records of a decision; controls: the plan (M, 2) with the command as row 0."""
    # Plain floats for the finite test: np.isfinite on a 2-vector costs ~5 us a step.
    command = np.asarray(decision.command, dtype=float).reshape(2)
    v, omega = command.tolist()
    controls = command[None, :]
    if decision.plan is not None and len(decision.plan):
        controls = np.array(decision.plan, dtype=float).reshape(-1, 2)  # a copy: ours to edit
        controls[0] = command  # the loop applies row 0: the command
    finite = math.isfinite(v) and math.isfinite(omega)
    success = finite if decision.success is None else bool(decision.success) and finite
    return Plan(
        controls,
        decision.cost,
        success,
        "ok",
        decision.iterations,
        decision.solve_time_s,
        cpu_time_s=decision.cpu_time_s,
        phases=decision.phases,
    )


def noise_generators(spec: RunSpec) -> tuple[np.random.Generator, np.random.Generator]:
    """(localisation, control): the run's two random streams, spawned in this order from
    SeedSequence(spec.seed). One localisation draw of 2 per measurement, one control draw of 2
    per applied command, so any driver that keeps this order reproduces simulate()."""
    localisation, control = (np.random.default_rng(s) for s in np.random.SeedSequence(spec.seed).spawn(2))
    return localisation, control


@dataclass(order=True)
class _SlowStep:
    """What re-solving step k needs: the observation and state it was computed from."""

    solve_time_s: float
    k: int
    observation: Observation = field(compare=False)
    state: object = field(compare=False)


def keep_slowest(heap: list[_SlowStep], size: int, step: _SlowStep) -> None:
    """Keep the `size` slowest steps seen so far in a min-heap (O(log size) per step)."""
    if size <= 0:
        return
    if len(heap) < size:
        heapq.heappush(heap, step)
    elif step.solve_time_s > heap[0].solve_time_s:
        heapq.heapreplace(heap, step)


def replan(controller: SeaterController, step: _SlowStep) -> Decision:
    """Step `step` computed again from exactly its own observation and state."""
    return controller.compute(step.observation, step.state)


def replay_slowest(
    controller: SeaterController, heap: list[_SlowStep], repeats: int
) -> tuple[np.ndarray, np.ndarray]:
    """Re-solve each kept step `repeats` times from the same observation and state; per step the
    minimum wall time: what the step costs on this machine when no other program preempts it."""
    slow = sorted(heap, key=lambda s: s.k)
    minima = [min(replan(controller, s).solve_time_s for _ in range(repeats)) for s in slow]
    return np.array([s.k for s in slow], dtype=int), np.array(minima, dtype=float)
