"""A slower computer, emulated honestly (issue 26 item 6; docs/delay.md#checking-the-margin):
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
from typing import Any

from .protocol import OCPController, Plan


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

    def __init__(self, controller: OCPController, slowdown: float):
        if slowdown < 1.0:
            raise ValueError("slowdown must be at least 1")
        self.controller, self.slowdown = controller, slowdown
        self.build_time_s = controller.build_time_s
        self.replayable = getattr(controller, "replayable", True)

    def solve(self, *args: Any, **kwargs: Any) -> Plan:
        repeats = math.floor(self.slowdown)
        plans = [self.controller.solve(*args, **kwargs) for _ in range(repeats)]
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
