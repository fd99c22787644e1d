"""`ControllerContract`, the checks every controller of seater-bench passes, as a pytest class a
plugin author subclasses in their own suite (docs/extending.md#checking-a-controller). For example:

    from seater_bench.testing import ControllerContract
    from my_package import Factory

    class TestMyController(ControllerContract):
        def make_controller(self):
            return Factory({"gain": 0.8})

Each test_ method is one check of the contract (control/interface.py): finite commands within
the vehicle's limits; the same result for the same seed; timing reported; no state shared
between runs; no compute() blocking past `deadline_s`. They drive the controller through
`simulate`, the one closed loop every run uses, on `scenario_yaml` (override it, or `specs`, for
your robot and task). A failed check raises AssertionError with what was expected.
"""

from __future__ import annotations

import math
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .control.interface import Decision, Observation, SeaterController, replayable
from .control.kinds import controller_for
from .scenario.loading import parse_scenario
from .scenario.spec import RunSpec, expand
from .sim.closed_loop import simulate

# Two targets around one obstacle, two seeds, with noise: short runs (at most 20 steps).
CONTRACT_SCENARIO = """
name: controller-contract
grid: {dt_s: [0.2], horizon: [10]}
start: [0.0, 0.0, 0.0]
targets: [[1.2, 0.4, 0.0], [1.0, -0.5, 0.5]]
obstacles: [{x: 0.6, y: 0.0, diameter_m: 0.2}]
safety_margin_m: 0.05
noise: {seeds: 2, control_rel: 0.1, localisation_sigma_m: 0.02}
stop: {max_time_s: 4.0}
"""


@dataclass
class _Call:
    observation: Observation
    state: object
    wall_s: float
    decision: Decision


@dataclass
class _Recorder:
    """The controller under test, with every compute() call recorded and the one running
    stamped (for the deadline watch). Not replayable: the loop's replay would add calls."""

    controller: SeaterController
    calls: list[_Call] = field(default_factory=list)
    running_since: float | None = None
    build_time_s: float = 0.0

    def start(self, spec: RunSpec) -> object:
        return self.controller.start(spec)

    def compute(self, observation: Observation, state: object) -> Decision:
        self.running_since = started = time.perf_counter()
        decision = self.controller.compute(observation, state)
        wall = time.perf_counter() - started
        self.running_since = None
        self.calls.append(_Call(observation, state, wall, decision))
        return decision


class _Worker:
    """One daemon thread that runs jobs one at a time: its solver cache lives across runs, and a
    job that never returns leaves only this thread behind (the next check starts another)."""

    def __init__(self) -> None:
        self.jobs: queue.Queue[tuple[Callable[[], Any], queue.Queue[tuple[bool, Any]]]] = queue.Queue()
        threading.Thread(target=self._serve, daemon=True, name="controller-contract").start()

    def _serve(self) -> None:
        while True:
            job, answer = self.jobs.get()
            try:
                answer.put((True, job()))
            except BaseException as exc:  # handed to the test's thread, raised there
                answer.put((False, exc))


_worker: _Worker | None = None


class ControllerContract:
    """The contract's checks (module docstring). Override make_controller; optionally
    scenario_yaml or specs, deadline_s and limit_tolerance."""

    deadline_s = 1.0  # the longest one compute() may take, wall seconds
    limit_tolerance = 1e-6  # how far past a vehicle limit a command may be (an optimiser's slack)

    # --- what a subclass gives -------------------------------------------------------------

    def make_controller(self) -> SeaterController:
        """A new controller under test. Default: the one each spec's controller block names
        (what a sweep would build), so a scenario alone tests a built-in controller."""
        return controller_for(self.specs()[0])[0]

    def scenario_yaml(self) -> str:
        return CONTRACT_SCENARIO

    def specs(self) -> list[RunSpec]:
        """At least two runs that differ (target or seed)."""
        return expand(parse_scenario(self.scenario_yaml(), "ControllerContract.scenario_yaml"))

    # --- the checks --------------------------------------------------------------------------

    def test_commands_finite_within_limits(self) -> None:
        controller = self.make_controller()
        for spec in self.specs():
            vehicle, tol = spec.vehicle, self.limit_tolerance
            for call in self._run(controller, spec).calls:
                v, omega = np.asarray(call.decision.command, dtype=float).reshape(2)
                where = f"{_name(controller)} at step {call.observation.step} of {_case(spec)}"
                assert math.isfinite(v) and math.isfinite(omega), (
                    f"{where}: command ({v}, {omega}) is not finite"
                )
                assert vehicle.v_min_mps - tol <= v <= vehicle.v_max_mps + tol, (
                    f"{where}: v {v} outside [{vehicle.v_min_mps}, {vehicle.v_max_mps}] m/s"
                )
                assert abs(omega) <= vehicle.omega_max_radps + tol, (
                    f"{where}: |omega| {abs(omega)} above {vehicle.omega_max_radps} rad/s"
                )

    def test_same_seed_same_result(self) -> None:
        spec = self.specs()[0]
        first = self._run(self.make_controller(), spec)
        again = self._run(self.make_controller(), spec)
        assert _same(first, again), (
            f"{_name(first.controller)}: two runs of {_case(spec)} gave different commands"
        )
        controller = first.controller
        if replayable(controller):  # declared: a step computed again gives the same command
            for call in first.calls[:: max(1, len(first.calls) // 5)]:
                replay = controller.compute(call.observation, call.state)
                assert np.array_equal(np.asarray(replay.command), np.asarray(call.decision.command)), (
                    f"{_name(controller)} declares replayable = True, but step {call.observation.step} "
                    "computed again from its own observation and state gave another command "
                    "(does compute() change the state it is given?)"
                )

    def test_timing_reported(self) -> None:
        controller = self.make_controller()
        recorder = self._run(controller, self.specs()[0])
        for call in recorder.calls:
            d, where = call.decision, f"{_name(controller)} at step {call.observation.step}"
            for name, value in (("solve_time_s", d.solve_time_s), ("cpu_time_s", d.cpu_time_s)):
                assert math.isfinite(value) and value >= 0, f"{where}: {name} {value}, expected seconds >= 0"
            # its own work is part of the call: what it reports cannot be longer (timer slack)
            assert d.solve_time_s <= call.wall_s + 1e-4, (
                f"{where}: solve_time_s {d.solve_time_s:.6f} s, longer than the call ({call.wall_s:.6f} s)"
            )
        assert any(c.decision.solve_time_s > 0 for c in recorder.calls), (
            f"{_name(controller)}: solve_time_s is 0 at every step; time the work (interface.timed)"
        )

    def test_no_state_shared_between_runs(self) -> None:
        first, other = self.specs()[0], self.specs()[1]
        alone = self._run(self.make_controller(), first)
        controller = self.make_controller()
        self._run(controller, other)
        after = self._run(controller, first)
        assert _same(alone, after), (
            f"{_name(controller)}: {_case(first)} gave other commands after a run of {_case(other)} "
            "on the same controller; keep a run's state in start()'s state, not on the controller"
        )

    def test_no_blocking_past_deadline(self) -> None:
        controller = self.make_controller()
        for call in self._run(controller, self.specs()[0]).calls:
            assert call.wall_s <= self.deadline_s, (
                f"{_name(controller)}: compute took {call.wall_s:.3f} s at step "
                f"{call.observation.step}, past the deadline of {self.deadline_s:g} s"
            )

    # --- driving ---------------------------------------------------------------------------

    def _run(self, controller: SeaterController, spec: RunSpec) -> _Recorder:
        """One closed loop of `spec` on a worker thread, watched: a compute() still running
        `deadline_s` after it began fails the check at once, whatever check runs."""
        global _worker
        recorder = _Recorder(controller, build_time_s=float(getattr(controller, "build_time_s", 0.0)))
        answer: queue.Queue[tuple[bool, Any]] = queue.Queue()
        if _worker is None:
            _worker = _Worker()
        _worker.jobs.put((lambda: simulate(spec, controller=recorder), answer))
        while True:
            try:
                ok, value = answer.get(timeout=0.01)
                break
            except queue.Empty:
                since = recorder.running_since
                if since is not None and time.perf_counter() - since > self.deadline_s:
                    _worker = None  # that thread is stuck: the next run gets a new one
                    raise AssertionError(
                        f"{_name(controller)}: compute did not return within {self.deadline_s:g} s "
                        f"at step {len(recorder.calls)} of {_case(spec)}"
                    ) from None
        if not ok:
            raise value
        return recorder


def _same(a: _Recorder, b: _Recorder) -> bool:
    one = np.array([np.asarray(c.decision.command, dtype=float) for c in a.calls])
    two = np.array([np.asarray(c.decision.command, dtype=float) for c in b.calls])
    return one.shape == two.shape and np.array_equal(one, two, equal_nan=True)


def _name(controller: object) -> str:
    return type(controller).__name__


def _case(spec: RunSpec) -> str:
    return f"target {spec.target_index}, seed {spec.seed}"
