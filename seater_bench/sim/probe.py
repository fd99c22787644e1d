"""The `normalised` real-time rule (thresholds.real_time_clock: normalised; docs/timing.md#the-
normalised-rule): a real-time verdict that carries its own uncertainty.

While the loop runs, a frozen probe (the reference OCP of control/reference_ocp.py, built once per
process) is timed on the thread's CPU clock between steps: before the first step, whenever
PROBE_INTERVAL_CPU_S of solve CPU time has passed since the last probe, and after the last
step. One probe is the minimum of PROBE_REPEATS solves (one interrupt or steal burst in a
probe does not count as inflation). The inflation at a probe is its time over the probe's
quiet value: $SEATER_BENCH_PROBE_QUIET_S (a machine's calibrated value, e.g. from
`calibrate`) if set, else the lowest probe this process has timed (the best this machine has
been seen to do; under a load that lasts the whole sweep it is itself inflated, so set the
calibrated value there).

Each solve's CPU time is divided by the inflation of the probe nearest to it (by step); the K
slowest steps by CPU time are re-solved R times after the run (replay_steps, replay_repeats) and
count at the minimum of their own and their re-solves' CPU times, normalised by the last probe:
a single solve that a neighbour slowed 4x is not the controller's. The normalised max is tested
against the deadline with a band: the noise w = the median over the run's probes of a probe's
spread (the max / min of its repeats - 1: how far one computation of the same work moves at
that moment), at least MIN_NOISE; margin = deadline / normalised max; pass if margin >= 1 + w,
fail if margin < 1 / (1 + w), else marginal. (The spread of the inflation over the run is not
the noise: a load that changes halfway is what the normalisation corrects.)

The probe uses its own solver and no random number: the trajectory is untouched (tested); it
costs about PROBE_REPEATS reference solves per PROBE_INTERVAL_CPU_S of solving (~3 %).
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ..control.reference_ocp import REFERENCE_STAGES, reference_nlp
from .steering import replan

if TYPE_CHECKING:
    from ..scenario.spec import RunSpec

PROBE_INTERVAL_CPU_S = 0.5
PROBE_REPEATS = 3
MIN_NOISE = 0.05  # the band's least half-width: the probe's own repeatability on a quiet machine
QUIET_ENV = "SEATER_BENCH_PROBE_QUIET_S"
VERDICTS = ("pass", "marginal", "fail")

_reference: tuple[Any, dict[str, Any]] | None = None  # (solver, its arguments), built once per process
_process_min = math.inf


def _solver() -> tuple[Any, dict[str, Any]]:
    global _reference
    if _reference is None:
        solver, bounds = reference_nlp()
        start = [0.0] * (2 * REFERENCE_STAGES)
        solver(x0=start, **bounds)  # the first call allocates: not timed
        _reference = (solver, {"x0": start, **bounds})
    return _reference


def probe_cpu_s(repeats: int = PROBE_REPEATS) -> tuple[float, float]:
    """The probe's thread-CPU time now: (minimum, maximum) of `repeats` reference solves."""
    global _process_min
    solver, arguments = _solver()
    times = []
    for _ in range(repeats):
        started = time.thread_time_ns()
        solver(**arguments)
        times.append((time.thread_time_ns() - started) * 1e-9)
    _process_min = min(_process_min, min(times))
    return min(times), max(times)


def quiet_cpu_s() -> tuple[float, str]:
    """The probe's quiet value and where it came from (see the module docstring)."""
    text = os.environ.get(QUIET_ENV, "")
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if math.isfinite(value) and value > 0:
        return value, "calibrated"
    return _process_min, "process_min"


class Probe:
    """The probes of one run in the order taken: the step before which each was taken, its
    time (the minimum of its repeats) and spread (max / min of its repeats - 1); timer: the
    probe's clock, () -> (min, max) seconds (a fake in tests)."""

    def __init__(
        self,
        timer: Callable[[], tuple[float, float]] = probe_cpu_s,
        interval_cpu_s: float = PROBE_INTERVAL_CPU_S,
    ):
        self.timer, self.interval = timer, interval_cpu_s
        self.steps: list[int] = []
        self.times: list[float] = []
        self.spreads: list[float] = []
        self.since = 0.0

    def take(self, step: int) -> None:
        low, high = self.timer()
        self.steps.append(step)
        self.times.append(low)
        self.spreads.append(high / low - 1.0 if low > 0 else math.inf)
        self.since = 0.0

    def tick(self, step: int, solve_cpu_s: float) -> None:
        """After step `step`'s solve: probe once another interval of solve CPU time has passed."""
        self.since += solve_cpu_s if math.isfinite(solve_cpu_s) else 0.0
        if self.since >= self.interval:
            self.take(step + 1)


def nearest_inflation(steps: int, probe_steps: Sequence[int], inflations: Sequence[float]) -> np.ndarray:
    """Per step 0..steps-1 the inflation of the probe nearest to it by step (ties: the earlier)."""
    where = np.asarray(probe_steps, dtype=float)
    ks = np.arange(steps, dtype=float)[:, None]
    return np.asarray(inflations, dtype=float)[np.argmin(np.abs(ks - where[None, :]), axis=1)]


def band_verdict(margin: float, noise: float) -> str:
    """pass if margin >= 1 + noise, fail if margin < 1 / (1 + noise), else marginal."""
    if not margin < 1.0 + noise:
        return "pass"
    return "fail" if margin < 1.0 / (1.0 + noise) else "marginal"


def normalised_metrics(
    cpu_times: Sequence[float] | np.ndarray,
    deadline_s: float,
    probe: Probe | None,
    quiet: tuple[float, str],
    replays: dict[int, float] | None = None,
) -> dict[str, float | str | int]:
    """The normalised rule's metrics of a run (module docstring); probe None or without probes:
    inflation 1 (the loop was not probed: the C loop)."""
    cpu = np.asarray(cpu_times, dtype=float).copy()
    for k, replay in (replays or {}).items():
        cpu[k] = min(cpu[k], replay)
    value, source = quiet
    if probe is None or not probe.times or not (math.isfinite(value) and value > 0):
        steps, inflations, spreads, source = [0], [1.0], [0.0], "none"
    else:
        steps, inflations, spreads = probe.steps, [t / value for t in probe.times], probe.spreads
    per_step = nearest_inflation(len(cpu), steps, inflations) if len(cpu) else np.ones(0)
    normalised = cpu / per_step
    top = float(np.max(normalised)) if len(normalised) else 0.0
    noise = max(MIN_NOISE, float(np.median(spreads)))
    margin = deadline_s / top if top > 0 else math.inf
    return {
        "solve_cpu_time_normalised_max_s": top,
        "probe_count": len(probe.times) if probe is not None else 0,
        "probe_inflation_median": float(np.median(inflations)),
        "probe_noise_rel": float(noise),
        "probe_quiet_cpu_s": float(value) if source != "none" else math.nan,
        "probe_quiet_source": source,
        "real_time_margin": float(margin),
        "real_time_verdict": band_verdict(margin, noise),
    }


def cpu_replays(controller: Any, heap: list[Any], spec: RunSpec) -> dict[int, float]:
    """The kept CPU-slowest steps (steering._SlowStep) re-solved replay_repeats times from their
    own observation and state, as the replay rule's are (steering.replay_slowest): per step the
    minimum thread-CPU time of its re-solves. (A controller that is not replayable keeps no
    steps: the loop's replay_size is 0 for it.)"""
    repeats = spec.thresholds.replay_repeats
    return {s.k: min(replan(controller, s).cpu_time_s for _ in range(repeats)) for s in heap}
