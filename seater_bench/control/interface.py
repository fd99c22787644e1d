"""The public controller interface: what any controller (the baselines, a user's plugin) gets
each step and gives back, and the adapter that lets the closed loop drive it.

A controller is built once by its factory, `Factory(options) -> SeaterController`, and serves
many runs: `start(spec)` returns the state of one run (its warm start, its random generator...),
and every step `compute(observation, state)` returns a `Decision` that carries the command and
the state for the next step. The controller times itself (wall and thread CPU around its own
work, docs/timing.md): `timed` does that for a function.

The NMPC keeps its own protocol (protocol.OCPController); `ProtocolAdapter` puts any
SeaterController behind that one, so simulate(), the sweep, the tables, `compare` and `check`
treat both alike.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Protocol, TypeVar, runtime_checkable

import numpy as np

from ..errors import SeaterBenchError
from ..scenario.schema import Vehicle
from ..scenario.spec import RunSpec
from .protocol import Plan


@dataclass(frozen=True)
class Observation:
    """One step's input. obstacles: (n, 3) x, y and keep-out radius (vehicle radius + the
    obstacle's + safety margin) of the obstacles this controller may see (controller.max_obstacles
    applies); predictions: their predicted centres (n, steps, 2) where the scenario has moving
    obstacles, else None."""

    measured: np.ndarray  # (3,) x, y, theta as measured (with localisation noise)
    target: np.ndarray  # (3,) the target, or the active waypoint of a waypoint run
    obstacles: np.ndarray
    vehicle: Vehicle
    dt_s: float  # the control period
    step: int
    predictions: np.ndarray | None = None


@dataclass(frozen=True)
class Decision:
    """One step's output. plan: predicted controls (M, 2) from now (for plots and ROS `plan`),
    or None; its first row, if given, should be `command`."""

    command: np.ndarray  # (2,) v, omega
    state: object  # passed back to the next compute() of this run
    solve_time_s: float  # wall time of the controller's own work
    cpu_time_s: float = math.nan  # this thread's CPU time over the same work
    plan: np.ndarray | None = None
    cost: float = math.nan


@runtime_checkable
class SeaterController(Protocol):
    def start(self, spec: RunSpec) -> object: ...

    def compute(self, observation: Observation, state: object) -> Decision: ...


ControllerFactory = Callable[[Mapping[str, object]], SeaterController]


State = TypeVar("State")


def timed(
    work: Callable[[Observation, State], tuple[np.ndarray, State, np.ndarray | None, float]],
    observation: Observation,
    state: State,
) -> Decision:
    """Run work(observation, state) -> (command, state, plan, cost) and time it (wall, thread CPU)."""
    cpu_started, started = time.thread_time_ns(), time.perf_counter()
    command, new_state, plan, cost = work(observation, state)
    elapsed = time.perf_counter() - started
    cpu = (time.thread_time_ns() - cpu_started) * 1e-9
    return Decision(np.asarray(command, dtype=float), new_state, elapsed, cpu, plan, cost)


class ProtocolAdapter:
    """One run of a SeaterController behind OCPController.solve. It keeps the run's state, so
    it is built per run and its slowest steps are not re-solved (replayable = False)."""

    replayable = False

    def __init__(self, controller: SeaterController, spec: RunSpec, build_time_s: float = 0.0):
        self.controller, self.spec, self.build_time_s = controller, spec, build_time_s
        self.state = controller.start(spec)
        self.step = 0

    def solve(
        self,
        measured: np.ndarray,
        target: np.ndarray,
        obstacles: np.ndarray,
        vehicle: Vehicle,
        initial_guess: np.ndarray | None,
        duals: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> Plan:
        # With moving obstacles each row is (x, y, r, x_1, y_1, ..., x_N, y_N): control/prediction.py
        predictions = obstacles[:, 3:].reshape(len(obstacles), -1, 2) if obstacles.shape[1] > 3 else None
        observation = Observation(
            measured, target, obstacles[:, :3], vehicle, self.spec.dt_s, self.step, predictions
        )
        try:
            decision = self.controller.compute(observation, self.state)
        except BaseException as exc:  # a plugin's own fault: one line, as for a bad config
            # sys.exit or an exception class of a plugin's own too; a KeyboardInterrupt goes on
            # (here it may be Ctrl-C; in a sweep's worker, which ignores SIGINT, the run records it).
            kind = self.spec.controller.kind
            if kind != "plugin" or isinstance(exc, KeyboardInterrupt):
                raise
            detail = str(exc).splitlines()[0] if str(exc) else ""
            raise SeaterBenchError(
                f"controller plugin {type(self.controller).__name__}: compute failed at step "
                f"{self.step}: {type(exc).__name__}{': ' + detail if detail else ''}"
            ) from None
        if not isinstance(decision, Decision):
            raise SeaterBenchError(
                f"controller {type(self.controller).__name__}: compute returned "
                f"{type(decision).__name__}, expected a seater_bench.control.interface.Decision"
            )
        self.state, self.step = decision.state, self.step + 1
        # Plain floats for the finite test: np.isfinite on a 2-vector costs ~5 us a step.
        command = np.asarray(decision.command, dtype=float).reshape(2)
        v, omega = command.tolist()
        controls = command[None, :]
        if decision.plan is not None and len(decision.plan):
            controls = np.array(decision.plan, dtype=float).reshape(-1, 2)  # a copy: ours to edit
            controls[0] = command  # the loop applies row 0: the command
        return Plan(
            controls,
            decision.cost,
            math.isfinite(v) and math.isfinite(omega),
            "ok",
            1,
            decision.solve_time_s,
            cpu_time_s=decision.cpu_time_s,
        )
