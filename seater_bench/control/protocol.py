"""What an NMPC solver gives back for one solve (Plan), and the solvers' own interface.

The closed loop does not call solvers: it drives controllers (interface.SeaterController), and
the NMPC controller (nmpc_policy.NMPC) calls its solver through OCPSolver."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from ..scenario.schema import Vehicle
from ..scenario.spec import RunSpec


@dataclass(frozen=True)
class Plan:
    controls: np.ndarray  # (N, 2): u_0..u_{N-1}
    cost: float  # value of the NLP objective at the returned plan (sqp_gn: its Gauss-Newton model)
    success: bool
    status: str
    iterations: int
    solve_time_s: float  # wall clock of the solver call only
    # Multipliers (of the bounds on w, of the constraints g) of this solution, in the NLP's own
    # layout: what the next step's dual warm start starts from. None if the solver gives none.
    duals: tuple[np.ndarray, np.ndarray] | None = None
    # This thread's CPU time over the same solver call (time.thread_time_ns): what preemption by
    # other programs does not inflate. NaN from a controller that does not measure it.
    cpu_time_s: float = math.nan
    # sqp_gn only: wall seconds in linearisation (QP data), in the QP solves, and in Python
    # around them within solve() (guess, copies, convergence tests). None for other solvers.
    phases: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class StepProblem:
    """One step's optimal control problem, as a solver takes it: from the `measured` state to the
    `target` pose, past the `obstacles` ((n, 3) rows x, y, keep-out radius; with predictions the
    rows of nmpc_policy.solver_rows), within the `vehicle`'s bounds, from an `initial_guess` of
    the controls ((N, 2); None: zeros) and the previous solve's `duals` (used only with
    warm_start_duals, shifted by the solver)."""

    measured: np.ndarray
    target: np.ndarray
    obstacles: np.ndarray
    vehicle: Vehicle
    initial_guess: np.ndarray | None = None
    duals: tuple[np.ndarray, np.ndarray] | None = None


class OCPSolver(Protocol):
    """One OCP solve: the solvers of this package, or a peer behind their interface
    (benchmarks/peer_dompc.py), inside nmpc_policy.NMPC. A peer that keeps its own warm start
    sets replayable = False."""

    build_time_s: float

    def solve(self, problem: StepProblem) -> Plan: ...


class RTIDuals(tuple):
    """A compiled solve's Plan.duals: (lam_w, lam_g), as every controller's, and `earlier`, the
    dual guess that solve started from (None without one). The next solve shifts it once more
    for its second guess: where the plan alternates between two sides of an obstacle from step to
    step (a robot stalled in front of one), the working set of two steps back is the right one
    when the previous is not."""

    earlier: tuple[np.ndarray, np.ndarray] | None

    def __new__(
        cls, lam_w: np.ndarray, lam_g: np.ndarray, earlier: tuple[np.ndarray, np.ndarray] | None
    ) -> RTIDuals:
        duals = super().__new__(cls, (lam_w, lam_g))
        duals.earlier = earlier
        return duals


@dataclass(frozen=True)
class CompiledLoop:
    """What one closed loop in C leaves: the trajectory's arrays (steps k = 0..steps-1), and per
    step the warm start it was solved from (previous_flags bit 1: a plan, bit 2: duals, bit 3:
    the guess those duals' solve started from) so the slowest steps can be replayed."""

    steps: int
    reached: bool
    timed_out: bool
    wall_time_s: float
    true_states: np.ndarray
    measured_states: np.ndarray
    commanded: np.ndarray
    applied: np.ndarray
    solve_times: np.ndarray
    cpu_times: np.ndarray
    phases: np.ndarray  # (steps, 2): linearisation, QP
    iterations: np.ndarray
    success: np.ndarray
    previous_plans: np.ndarray
    previous_duals: np.ndarray
    previous_earlier: np.ndarray
    previous_flags: np.ndarray
    n_w: int
    # controller.max_obstacles: per step, the obstacle index in each slot (EMPTY_SLOT: parked)
    obstacle_slots: np.ndarray | None = None
    # moving obstacles: per step, every obstacle's predicted row (x, y, r, x_1, y_1, ..., x_N, y_N)
    obstacle_rows: np.ndarray | None = None

    def warm_start(self, k: int) -> tuple[np.ndarray | None, RTIDuals | None]:
        """The previous plan (N, 2) and duals step k started from (None where it had none)."""
        flags = self.previous_flags[k]
        plan = self.previous_plans[k].reshape(-1, 2).copy() if flags & 1 else None
        row, earlier = self.previous_duals[k], self.previous_earlier[k]
        guess = (earlier[: self.n_w].copy(), earlier[self.n_w :].copy()) if flags & 4 else None
        duals = RTIDuals(row[: self.n_w].copy(), row[self.n_w :].copy(), guess) if flags & 2 else None
        return plan, duals


@runtime_checkable
class ClosedLoopRunner(OCPSolver, Protocol):
    """A controller that also runs whole closed loops itself (the compiled RTI, control/rti):
    closed_loop.simulate hands it each run it can_run, and replays the slowest steps through
    the NMPC controller from their warm starts (CompiledLoop.warm_start)."""

    def can_run(self, spec: RunSpec) -> bool: ...

    def run_closed_loop(self, spec: RunSpec, timeout_s: float | None) -> CompiledLoop: ...
