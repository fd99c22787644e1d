"""A slower computer, emulated honestly (docs/delay.md#checking-the-margin):
every solve is computed floor(s) times from the same inputs and the last result applied, then
the fraction s - floor(s) of one more solve is spent busy on the CPU; the plan's times are the
sum, so a loop with compute_delay scaled, slowdown 1 really waits s x longer for each command.
The margin's prediction (compute_delay scaled, slowdown s) multiplies one solve's time instead;
benchmarks/margin_validation.py compares the two.

The plan's times are the sum of the solves' own times (each taken by the controller's clocks,
as the prediction's one solve is) plus the busy part, not the time of the whole call: the
Python between the repeated calls is no part of a solve, and for a solve of microseconds it
would otherwise make the emulated computer slower than s x.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from .protocol import OCPSolver, Plan, StepProblem

# Between two repeats the caches are overwritten (untimed), as the loop's own work between two
# steps (plant, noise, bookkeeping) does: repeats from the same inputs otherwise run with hot
# caches. Measured here under load 7-9 (IPOPT, dt 0.1 N 15, s 10), the hot repeats took
# 0.81-1.10x a loop step's solve: a bias toward a less slow computer too noisy to size here,
# removed by construction.
EVICT_BYTES = 1 << 20  # L2 of the 2-core AMD EPYC VM (1 MiB per core)
_evict_buffer: np.ndarray | None = None


def evict_caches() -> None:
    """Write EVICT_BYTES of memory: what the closed loop's work between two solves does."""
    global _evict_buffer
    if _evict_buffer is None:
        _evict_buffer = np.zeros(EVICT_BYTES // 8)
    _evict_buffer += 1.0


def _busy(seconds: float) -> tuple[float, float]:
    """Spend `seconds` of this thread's CPU time (both clocks see it, as they see a solve);
    the (wall, cpu) seconds it took."""
    wall0, cpu0 = time.perf_counter(), time.thread_time()
    end = cpu0 + seconds
    while time.thread_time() < end:
        pass
    return time.perf_counter() - wall0, time.thread_time() - cpu0


class SlowedController:
    """`controller` on a computer `slowdown` x slower (slowdown >= 1)."""

    def __init__(self, controller: OCPSolver, slowdown: float):
        if slowdown < 1.0:
            raise ValueError("slowdown must be at least 1")
        self.controller, self.slowdown = controller, slowdown
        self.build_time_s = controller.build_time_s
        self.replayable = getattr(controller, "replayable", True)

    def solve(self, problem: StepProblem) -> Plan:
        repeats = math.floor(self.slowdown)
        plans = []
        for number in range(repeats):
            if number:
                evict_caches()  # not timed: the plans' own times are summed below
            plans.append(self.controller.solve(problem))
        wall = sum(p.solve_time_s for p in plans)
        cpu = sum(p.cpu_time_s for p in plans)
        fraction = self.slowdown - repeats
        if fraction > 0:
            busy_wall, busy_cpu = _busy(fraction * cpu / repeats)
            wall, cpu = wall + busy_wall, cpu + busy_cpu
        last = plans[-1]
        phases = None
        if last.phases is not None:
            phases = tuple(sum(p.phases[i] for p in plans if p.phases) for i in range(3))
        # The loop waits for all of it: the solves and the busy part, on the solver's clocks.
        return replace(
            last,
            solve_time_s=wall,
            cpu_time_s=cpu,
            iterations=sum(p.iterations for p in plans),
            phases=phases,  # type: ignore[arg-type]
        )
