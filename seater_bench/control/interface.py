"""The one controller contract: what every controller (the NMPC with each of its solvers, the
baselines, a user's plugin) gets each step and gives back. The closed loop, the ROS nodes and
the replay of the slowest steps drive controllers through this and nothing else.

A controller is built once (a plugin by its factory, `Factory(options) -> SeaterController`) and
serves many runs: `start(spec)` returns the state of one run (its warm start, its random
generator...), and every step `compute(observation, state)` returns a `Decision` that carries the
command and the state for the next step. The controller times itself (wall and thread CPU around
its own work, docs/timing.md): `timed` does that for a function.

Replaying the slowest steps (thresholds.replay_steps) is a capability a controller declares with
`replayable = True`: its compute() leaves the `state` it is given as it was, so the loop may call
it again after the run from a step's own observation and state, and time that. Without the
declaration (the default) the steps are not re-solved and the loop's own times stand.
`seater_bench.testing.ControllerContract` checks a controller against all of this.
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


@dataclass(frozen=True)
class Observation:
    """One step's input: the state (`measured`), the target, the obstacles this controller may
    see and the time. obstacles: (n, 3) x, y and keep-out radius (vehicle radius + the
    obstacle's + safety margin), controller.max_obstacles applied; predictions: their predicted
    centres (n, steps, 2) where the scenario has moving obstacles, else None."""

    measured: np.ndarray  # (3,) x, y, theta as measured (with localisation noise)
    target: np.ndarray  # (3,) the target, or the active waypoint of a waypoint run
    obstacles: np.ndarray
    vehicle: Vehicle
    dt_s: float  # the control period
    step: int  # how many compute() calls of this run came before (a delayed loop skips samples)
    predictions: np.ndarray | None = None
    time_s: float = math.nan  # the run's time at the measurement: sample index x dt_s

    @classmethod
    def of_rows(
        cls,
        measured: np.ndarray,
        target: np.ndarray,
        rows: np.ndarray,
        vehicle: Vehicle,
        dt_s: float,
        step: int,
        time_s: float,
    ) -> Observation:
        """From the loop's obstacle rows: (x, y, r), or with moving obstacles
        (x, y, r, x_1, y_1, ..., x_N, y_N) (control/prediction.py)."""
        predictions = rows[:, 3:].reshape(len(rows), -1, 2) if rows.shape[1] > 3 else None
        return cls(measured, target, rows[:, :3], vehicle, dt_s, step, predictions, time_s)


@dataclass(frozen=True)
class Decision:
    """One step's output. plan: predicted controls (M, 2) from now (for plots and ROS `plan`),
    or None; its first row, if given, should be `command`. success: whether the controller
    found its command (False: the loop falls back to the shifted previous plan); None means
    "if the command is finite". iterations and phases (linearisation, QP, the rest, in wall
    seconds) are what an optimiser may report of its work."""

    command: np.ndarray  # (2,) v, omega
    state: object  # passed back to the next compute() of this run
    solve_time_s: float  # wall time of the controller's own work
    cpu_time_s: float = math.nan  # this thread's CPU time over the same work
    plan: np.ndarray | None = None
    cost: float = math.nan
    success: bool | None = None
    iterations: int = 1
    phases: tuple[float, float, float] | None = None


@runtime_checkable
class SeaterController(Protocol):
    """The contract. Optional: `replayable = True` (see the module docstring) and
    `build_time_s` (seconds spent building it, which simulate(spec, controller=...) charges to
    that run)."""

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


def decide(controller: SeaterController, observation: Observation, state: object, plugin: bool) -> Decision:
    """controller.compute, its failures as one line when `plugin` (a user's code, not ours)."""
    try:
        decision = controller.compute(observation, state)
    except BaseException as exc:  # a plugin's own fault: one line, as for a bad config
        # sys.exit or an exception class of a plugin's own too; a KeyboardInterrupt goes on
        # (here it may be Ctrl-C; in a sweep's worker, which ignores SIGINT, the run records it).
        if not plugin or isinstance(exc, KeyboardInterrupt):
            raise
        detail = str(exc).splitlines()[0] if str(exc) else ""
        raise SeaterBenchError(
            f"controller plugin {type(controller).__name__}: compute failed at step "
            f"{observation.step}: {type(exc).__name__}{': ' + detail if detail else ''}"
        ) from None
    if not isinstance(decision, Decision):
        raise SeaterBenchError(
            f"controller {type(controller).__name__}: compute returned "
            f"{type(decision).__name__}, expected a seater_bench.control.interface.Decision"
        )
    return decision


def replayable(controller: object) -> bool:
    """Whether the controller declared that its steps may be replayed (module docstring)."""
    return getattr(controller, "replayable", False) is True
