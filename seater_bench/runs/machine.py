"""The machine a sweep ran on, and how fast it was at the time (see docs/timing.md).

- `machine_state()`: load average, CPU model, core count and frequency governor (where Linux
  exposes them), recorded in the manifest at the start and the end of a sweep;
- `reference_solve()`: a fixed tiny NLP, independent of this project's controllers, solved a few
  times at the start of a sweep; its minimum time is what the regression gate divides solve
  times by, so a slower machine moves both and a slower controller moves only one;
- `overload_note(manifest)`: one line when the load exceeded the core count (`table` prints it).
"""

from __future__ import annotations

import os
import time
from pathlib import Path

REFERENCE_REPEATS = 5
REFERENCE_SIZE = 20  # variables of the chained Rosenbrock problem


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
    """Solve a fixed NLP (chained Rosenbrock, REFERENCE_SIZE variables, IPOPT from a fixed start)
    `repeats` times; the minimum wall and thread-CPU time of one solve. Built here from CasADi
    alone, so a change to the project's controllers cannot change it."""
    import casadi as ca

    x = ca.SX.sym("x", REFERENCE_SIZE)
    objective = sum(100 * (x[i + 1] - x[i] ** 2) ** 2 + (1 - x[i]) ** 2 for i in range(REFERENCE_SIZE - 1))
    solver = ca.nlpsol(
        "reference",
        "ipopt",
        {"x": x, "f": objective},
        {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False},
    )
    start = [-1.2 if i % 2 == 0 else 1.0 for i in range(REFERENCE_SIZE)]
    solver(x0=start)  # first call allocates: not timed
    walls, cpus = [], []
    for _ in range(repeats):
        cpu_started, started = time.thread_time_ns(), time.perf_counter()
        solver(x0=start)
        walls.append(time.perf_counter() - started)
        cpus.append((time.thread_time_ns() - cpu_started) * 1e-9)
    return {
        "problem": f"chained Rosenbrock, {REFERENCE_SIZE} variables, IPOPT",
        "repeats": repeats,
        "iterations": int(solver.stats().get("iter_count", -1)),
        "wall_min_s": min(walls),
        "cpu_min_s": min(cpus),
    }


def reference_time(reference: dict | None, clock: str) -> float | None:
    """The reference time comparable with a run's real-time max on `clock` (cpu: CPU time;
    wall and replay: wall time), None without a usable reference."""
    if not reference:
        return None
    value = reference.get("cpu_min_s" if clock == "cpu" else "wall_min_s")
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
