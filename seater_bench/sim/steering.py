"""The controller's side of a closed loop, shared by every loop that drives one (closed_loop's
and the ROS controller node's): the waypoint switch and goal test, the solve
from every initial guess with its warm start (Steering), the run's random streams, and the
slowest steps kept for the replay. closed_loop re-exports these names.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, field, replace

import numpy as np

from ..control.bicycle import BicycleRun
from ..control.guesses import initial_guess, keep_outs, shifted
from ..control.model import wrap_angle
from ..control.obstacle_slots import ObstacleSlots
from ..control.prediction import ObstaclePredictor, slot_rows
from ..control.protocol import OCPController, Plan
from ..scenario.guidance import PathCarrot
from ..scenario.motion import any_moving
from ..scenario.schema import Pose
from ..scenario.spec import RunSpec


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


def best_plan(
    controller: OCPController,
    measured: np.ndarray,
    target: np.ndarray,
    obstacles: np.ndarray,
    spec: RunSpec,
    previous_plan: np.ndarray | None,
    previous_duals: tuple[np.ndarray, np.ndarray] | None = None,
) -> Plan:
    """Solve from every initial guess of the controller; keep the successful one of least cost.

    previous_duals (the last solution's multipliers, this run's own) warm-start the "shifted"
    guess only. Its solve time is the sum over guesses: a real controller would run them one
    after another."""
    plans = [
        controller.solve(
            measured,
            target,
            obstacles,
            spec.vehicle,
            initial_guess(name, previous_plan, spec),
            previous_duals if name == "shifted" else None,
        )
        for name in spec.controller.initial_guesses
    ]
    if len(plans) == 1:
        return plans[0]
    successful = [p for p in plans if p.success]
    best = min(successful or plans, key=lambda p: p.cost)
    total_time = sum(p.solve_time_s for p in plans)
    return replace(
        best,
        solve_time_s=total_time,
        cpu_time_s=sum(p.cpu_time_s for p in plans),
        iterations=sum(p.iterations for p in plans),
        phases=None if best.phases is None else _summed([p.phases for p in plans if p.phases]),
    )


class Steering:
    """The controller's side of the closed loop, one measurement at a time: the waypoint switch,
    the goal test and the solve with its warm start (the shifted previous plan and this run's
    own duals). simulate() and the ROS controller node (seater_bench.ros) both drive one, so a
    ROS run steers exactly as an in-process run of the same spec."""

    def __init__(self, spec: RunSpec, controller: OCPController):
        self.spec, self.controller = spec, controller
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
        self.step_obstacles = self.obstacles  # what the last solve saw
        self.previous_plan: np.ndarray | None = None
        self.previous_duals: tuple[np.ndarray, np.ndarray] | None = None
        self.index = 0

    def observe(self, measured: np.ndarray) -> bool:
        """Move on past reached waypoints; True if the goal is reached (the loop stops)."""
        waypoints = self.waypoints
        if len(waypoints):
            self.index = next_waypoint(self.index, measured, self.spec)
            self.target = waypoints[self.index]
        elif self.carrot is not None:
            self.target = self.carrot.target(measured)
        return (self.index == len(waypoints) - 1 or not len(waypoints)) and goal_reached(measured, self.spec)

    def solve(self, measured: np.ndarray, step: int | None = None) -> tuple[Plan, np.ndarray]:
        """The plan of this step and the controls applied (its own, or on failure the shifted
        previous plan, or zero); controls[0] is the command. step: the sample measured at, where
        solves skip samples (a delayed loop), for the obstacles' predicted tracks."""
        choose = (measured, self.previous_plan, self.target, self.spec.dt_s)
        if self.predictor is not None:
            rows = self.predictor.parameters(self.obstacle_centres, step)
            self.step_obstacles = rows if self.slots is None else slot_rows(rows, self.slots, choose)
        elif self.slots is not None:
            self.step_obstacles = self.slots.choose(*choose)
        plan = best_plan(
            self.controller,
            measured,
            self.target,
            self.step_obstacles,
            self.spec,
            self.previous_plan,
            self.previous_duals,
        )
        if plan.success:
            self.previous_duals = plan.duals
            controls = plan.controls
        elif self.previous_plan is not None:
            controls = shifted(self.previous_plan)
        else:
            controls = np.zeros_like(plan.controls)
        self.previous_plan = controls
        if isinstance(self.controller, BicycleRun):  # it steers from the command, as the plant
            self.controller.commanded(controls[0])
        return plan, controls


def noise_generators(spec: RunSpec) -> tuple[np.random.Generator, np.random.Generator]:
    """(localisation, control): the run's two random streams, spawned in this order from
    SeedSequence(spec.seed). One localisation draw of 2 per measurement, one control draw of 2
    per applied command, so any driver that keeps this order reproduces simulate()."""
    localisation, control = (np.random.default_rng(s) for s in np.random.SeedSequence(spec.seed).spawn(2))
    return localisation, control


def _summed(phases: list[tuple[float, float, float]]) -> tuple[float, float, float]:
    lin, qp, python = (sum(values) for values in zip(*phases))
    return lin, qp, python


@dataclass(order=True)
class _SlowStep:
    """What re-solving step k needs: its inputs and warm start (references, no copies)."""

    solve_time_s: float
    k: int
    measured: np.ndarray = field(compare=False)
    target: np.ndarray = field(compare=False)
    previous_plan: np.ndarray | None = field(compare=False)
    previous_duals: tuple[np.ndarray, np.ndarray] | None = field(compare=False)
    obstacles: np.ndarray | None = field(default=None, compare=False)  # the step's own (max_obstacles)


def keep_slowest(heap: list[_SlowStep], size: int, step: _SlowStep) -> None:
    """Keep the `size` slowest steps seen so far in a min-heap (O(log size) per step)."""
    if size <= 0:
        return
    if len(heap) < size:
        heapq.heappush(heap, step)
    elif step.solve_time_s > heap[0].solve_time_s:
        heapq.heapreplace(heap, step)


def replan(controller: OCPController, step: _SlowStep, obstacles: np.ndarray, spec: RunSpec) -> Plan:
    """Step `step` solved again from exactly its own inputs and warm start."""
    seen = obstacles if step.obstacles is None else step.obstacles
    return best_plan(
        controller, step.measured, step.target, seen, spec, step.previous_plan, step.previous_duals
    )


def replay_slowest(
    controller: OCPController, heap: list[_SlowStep], obstacles: np.ndarray, spec: RunSpec, repeats: int
) -> tuple[np.ndarray, np.ndarray]:
    """Re-solve each kept step `repeats` times from the same inputs and warm start; per step the
    minimum wall time: what the step costs on this machine when no other program preempts it."""
    slow = sorted(heap, key=lambda s: s.k)
    minima = [min(replan(controller, s, obstacles, spec).solve_time_s for _ in range(repeats)) for s in slow]
    return np.array([s.k for s in slow], dtype=int), np.array(minima, dtype=float)
