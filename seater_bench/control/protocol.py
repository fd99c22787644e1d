"""What every controller gives back for one solve (Plan), and what the closed loop drives."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ..scenario.schema import Vehicle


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


class OCPController(Protocol):
    """What simulate drives: the NMPC controllers of this package, or a peer behind their interface
    (benchmarks/peer_dompc.py). A peer that keeps its own warm start sets replayable = False."""

    build_time_s: float

    def solve(
        self,
        measured: np.ndarray,
        target: np.ndarray,
        obstacles: np.ndarray,
        vehicle: Vehicle,
        initial_guess: np.ndarray | None,
        duals: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> Plan: ...
