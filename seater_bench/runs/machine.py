"""The machine a sweep ran on, and how fast it was at the time (see docs/timing.md).

- `machine_state()`: load average, CPU model, core count and frequency governor (where Linux
  exposes them), recorded in the manifest at the start and the end of a sweep;
- `reference_solve()`: a fixed small NLP, independent of this project's controllers, solved a few
  times; its minimum time is what the regression gate divides solve times by, so a slower
  machine moves both and a slower controller moves only one;
- `worker_reference()`: the same, timed in the worker process that runs the solves (cached for
  REFERENCE_REFRESH_S), so that both are timed under the sweep's own concurrency;
- `overload_note(manifest)`: one line when the load exceeded the core count (`table` prints it).
"""

from __future__ import annotations

import os
import statistics
import time
from pathlib import Path

REFERENCE_REPEATS = 7
REFERENCE_REFRESH_S = 10.0  # a worker times the reference again after this long (<1 % of its time)
_worker_reference: tuple[float, dict] | None = None  # (monotonic time taken, reference)


def load_average() -> list[float] | None:
    try:
        return [round(value, 2) for value in os.getloadavg()]
    except OSError:
        return None


def _read(path: str) -> str | None:
    try:
        return Path(path).read_text().strip()
    except OSError:
        return None


def cpu_model() -> str | None:
    text = _read("/proc/cpuinfo") or ""
    for line in text.splitlines():
        if line.lower().startswith(("model name", "hardware", "processor\t: ")) and ":" in line:
            value = line.split(":", 1)[1].strip()
            if value and not value.isdigit():
                return value
    return None


def machine_state() -> dict:
    """What may explain a sweep's timings: load (1, 5, 15 min), CPU, cores usable by this
    process, and cpu0's frequency governor (None where unreadable, e.g. in most containers)."""
    usable: int | None
    try:
        usable = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        usable = os.cpu_count()
    return {
        "load_average": load_average(),
        "cpu_model": cpu_model(),
        "cpu_count": os.cpu_count(),
        "usable_cores": usable,
        "frequency_governor": _read("/sys/devices/system/cpu/cpu0/cpufreq/scaling_governor"),
        "unix_time": time.time(),
    }


def reference_solve(repeats: int = REFERENCE_REPEATS) -> dict:
    """Solve the reference NLP (reference_nlp) `repeats` times from a fixed start; the minimum
    and the median wall and thread-CPU time of one solve."""
    from ..control.interrupts import interrupts, raise_if_interrupted
    from ..control.reference_ocp import REFERENCE_STAGES, reference_nlp  # casadi: only when timed

    interrupted = interrupts()
    solver, bounds = reference_nlp()
    start = [0.0] * (2 * REFERENCE_STAGES)
    solver(x0=start, **bounds)  # first call allocates: not timed
    walls, cpus = [], []
    for _ in range(repeats):
        cpu_started, started = time.thread_time_ns(), time.perf_counter()
        solver(x0=start, **bounds)
        walls.append(time.perf_counter() - started)
        cpus.append((time.thread_time_ns() - cpu_started) * 1e-9)
    raise_if_interrupted(interrupted)  # a Ctrl-C IPOPT caught (control/interrupts.py)
    return {
        "problem": f"unicycle single-shooting OCP, {REFERENCE_STAGES} stages, RK4, IPOPT",
        "repeats": repeats,
        "iterations": int(solver.stats().get("iter_count", -1)),
        "wall_min_s": min(walls),
        "cpu_min_s": min(cpus),
        "cpu_median_s": statistics.median(cpus),
    }


def worker_reference() -> dict:
    """reference_solve() timed in this process, at most REFERENCE_REFRESH_S old. A worker times
    it while the other workers solve, under the same contention as its own runs (two vCPUs that
    are hyperthreads of one core slow every solve alike), which a reference timed alone in the
    parent before the workers start does not see."""
    global _worker_reference
    now = time.monotonic()
    if _worker_reference is None or now - _worker_reference[0] > REFERENCE_REFRESH_S:
        _worker_reference = (now, reference_solve())
    return _worker_reference[1]


def reference_cpu_time(reference: dict | None) -> float | None:
    """The reference's median thread-CPU time (its minimum in an older manifest), None without a
    usable reference."""
    if not reference:
        return None
    value = reference.get("cpu_median_s", reference.get("cpu_min_s"))
    return value if isinstance(value, (int, float)) and value > 0 else None


def overload_note(manifest: dict) -> str | None:
    """One line if the load average (1 min) at the start or end of the sweep exceeded its
    core count: its timings, and any verdict taken on the wall clock, are then suspect."""
    machine = manifest.get("machine") or {}
    cores = machine.get("usable_cores") or machine.get("cpu_count")
    loads = {
        when: (state or {}).get("load_average")
        for when, state in (("start", machine.get("start")), ("end", machine.get("end")))
    }
    high = {when: load[0] for when, load in loads.items() if load and cores and load[0] > cores}
    if not high:
        return None
    shown = ", ".join(f"{load:g} at the {when}" for when, load in high.items())
    return (
        f"Note: this sweep ran on a loaded machine (load average {shown}, {cores} cores): "
        "wall-clock timings are inflated by other programs (see docs/timing.md)."
    )
