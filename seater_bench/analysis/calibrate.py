"""`calibrate`: how fast a computer runs this project's solves (docs/delay.md#calibrate), and
what a margin table (analysis/margin.py) predicts for another computer from two such profiles.

The reference workload is frozen here, not read from configs/: two cells of Table 1 (the paper's
IPOPT single shooting at dt 0.5, N 20; the compiled RTI at dt 0.1, N 20), each solved from
FIXED_STATES towards the three targets. Each case is first solved cold (not timed); its plan and
duals are then the fixed warm start of `repeats` timed solves, as a closed-loop step solves from
the previous one (sim/steering.best_plan). A workload's time is the mean over its cases of the
per-case median (and minimum) thread-CPU time of one solve: every case weighs the same. The fast
workload repeats FAST_FACTOR x more, its solves being about 250 x shorter.

A profile is a small JSON object (PROFILE_SCHEMA, PROFILE_VERSION); parse_profile checks one.
No I/O here: the caller reads and writes the files.
"""

from __future__ import annotations

import json
import math
import platform
import statistics
import time
from collections.abc import Callable
from typing import Any, Literal

PROFILE_SCHEMA = "seater-bench-profile"
PROFILE_VERSION = 1
DEFAULT_REPEATS = 30
FAST_FACTOR = 20  # the fast workload's solves are ~250x shorter: more of them, for a stable median
WORKLOADS = ("paper", "fast")


def workload_for(controller: Any) -> str:
    """paper or fast: the workload whose time a controller's solves scale with (the IPOPT NMPC:
    paper; anything else: fast). margin.csv records it per row."""
    return "paper" if controller.kind == "nmpc" and controller.solver == "ipopt" else "fast"


KINDS = ("measured", "emulated", "hypothetical")
Verdict = Literal["works", "fails", "marginal"]

_COMMON = """
vehicle: {diameter_m: 0.3, v_min_mps: -0.6, v_max_mps: 0.6, omega_max_radps: 0.7853981633974483}
start: [0.0, 0.0, 0.0]
targets: [[1.5, 1.5, 0.0], [1.5, 0.0, 0.0], [1.5, -1.5, 0.0]]
noise: {control_rel: 0.0, localisation_sigma_m: 0.0, seeds: 1}
stop: {max_time_s: 10.0, goal_position_tol_m: 0.05, goal_rotation_tol_rad: 0.05}
"""
# The two cells, with Table 1's vehicle, weights and solver options (configs/table1*.yaml of
# December 2026), frozen so that a later change of those configs cannot move a profile.
CELLS = {
    "paper": "name: calibrate-paper\ngrid: {dt_s: [0.5], horizon: [20]}\n"
    "controller: {transcription: single_shooting, Q: [1.0, 5.0, 0.1], R: [0.5, 0.05], "
    "solver: ipopt, warm_start: true}" + _COMMON,
    "fast": "name: calibrate-fast\ngrid: {dt_s: [0.1], horizon: [20]}\n"
    "controller: {transcription: single_shooting, Q: [1.0, 5.0, 0.1], R: [0.5, 0.05], "
    "solver: sqp_gn, qp_solver: daqp, sqp_max_iter: 1, warm_start: true, jit: true, "
    "warm_start_duals: true}" + _COMMON,
}
CELL_NAMES = {
    "paper": "Table 1 dt 0.5 N 20, IPOPT single shooting",
    "fast": "Table 1 dt 0.1 N 20, compiled RTI (sqp_gn, DAQP, jit)",
}
# Poses on the way from the start to the targets: each with each target is one case.
FIXED_STATES = ((0.0, 0.0, 0.0), (0.6, 0.3, 0.4), (1.1, -0.4, -0.3))


def _cases(workload: str) -> list[tuple[Any, Any]]:
    """(spec, measured state) of every case of the workload."""
    import numpy as np

    from ..scenario.loading import parse_scenario
    from ..scenario.spec import iter_specs

    specs = list(iter_specs(parse_scenario(CELLS[workload], f"calibrate:{workload}")))
    return [(spec, np.array(state)) for spec in specs for state in FIXED_STATES]


def time_workload(
    workload: str, repeats: int = DEFAULT_REPEATS, wrap: Callable[[Any], Any] | None = None
) -> dict[str, Any]:
    """Time one workload; `wrap` wraps the built controller (e.g. control/slowed.py's
    SlowedController, to emulate a slower computer)."""
    import numpy as np

    from ..control.factory import build_controller
    from ..control.ocp import Structure
    from ..sim.steering import best_plan, keep_outs

    cases = _cases(workload)
    repeats = repeats * FAST_FACTOR if workload == "fast" else repeats
    controller = build_controller(Structure.of(cases[0][0]))  # one structure for all cases
    kind = type(controller).__name__
    if wrap is not None:
        controller = wrap(controller)
    medians, minima, walls = [], [], []
    for spec, state in cases:
        target, obstacles = np.asarray(spec.target, dtype=float), keep_outs(spec)
        cold = best_plan(controller, state, target, obstacles, spec, None, None)  # not timed
        cpus, wall = [], []
        for _ in range(repeats):
            plan = best_plan(controller, state, target, obstacles, spec, cold.controls, cold.duals)
            cpus.append(plan.cpu_time_s)
            wall.append(plan.solve_time_s)
        medians.append(statistics.median(cpus))
        minima.append(min(cpus))
        walls.append(statistics.median(wall))
    return {
        "cell": CELL_NAMES[workload],
        "cases": len(cases),
        "repeats": repeats,
        "controller": kind if wrap is None else f"{type(controller).__name__}({kind})",
        "cpu_median_s": statistics.fmean(medians),
        "cpu_min_s": statistics.fmean(minima),
        "wall_median_s": statistics.fmean(walls),
    }


def calibrate(
    repeats: int = DEFAULT_REPEATS, slowdown: float | None = None, label: str | None = None
) -> dict[str, Any]:
    """This computer's profile. slowdown s: every solve on a computer s x slower, emulated by
    SlowedController (each solve repeated); the profile then says kind "emulated"."""
    import casadi

    from ..runs.machine import machine_state

    wrap = None
    if slowdown is not None:
        from ..control.slowed import SlowedController

        wrap = lambda controller: SlowedController(controller, slowdown)  # noqa: E731
    started = time.perf_counter()
    state_before = machine_state()
    workloads = {name: time_workload(name, repeats, wrap) for name in WORKLOADS}
    return {
        "schema": PROFILE_SCHEMA,
        "version": PROFILE_VERSION,
        "kind": "measured" if slowdown is None else "emulated",
        "label": label or (state_before.get("cpu_model") or platform.node()),
        "emulated_slowdown": slowdown,
        "machine": {"start": state_before, "end": machine_state()},
        "cpu_model": state_before.get("cpu_model"),
        "python": platform.python_version(),
        "casadi": casadi.__version__,
        "elapsed_s": round(time.perf_counter() - started, 3),
        "workloads": workloads,
    }


def hypothetical_profile(reference: dict[str, Any], factor: float, label: str) -> dict[str, Any]:
    """A computer `factor` x slower than `reference` at every workload, by assumption: nothing
    is measured (kind "hypothetical"), for showing what a prediction does."""
    workloads = {
        name: {
            **workload,
            **{
                key: workload[key] * factor
                for key in ("cpu_median_s", "cpu_min_s", "wall_median_s")
                if key in workload
            },
        }
        for name, workload in reference["workloads"].items()
    }
    return {
        **reference,
        "kind": "hypothetical",
        "label": label,
        "hypothetical_factor": factor,
        "machine": None,
        "workloads": workloads,
    }


def profile_json(profile: dict[str, Any]) -> str:
    return json.dumps(profile, indent=2, sort_keys=True) + "\n"


def _positive_seconds(value: object) -> bool:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    try:
        return math.isfinite(value) and value > 0
    except OverflowError:  # an integer beyond any float (JSON allows 1e400 digits long)
        return False


def parse_profile(text: str, source: str) -> dict[str, Any]:
    """The profile in `text`, checked; SeaterBenchError naming `source` and the field otherwise."""
    from ..errors import SeaterBenchError

    def bad(field: str, expected: str) -> SeaterBenchError:
        return SeaterBenchError(f"{source}: {field}: expected {expected}")

    try:
        profile = json.loads(text)
    except (ValueError, RecursionError):
        raise bad("(file)", "a JSON object (a seater-bench calibrate profile)") from None
    if not isinstance(profile, dict):
        raise bad("(file)", "a JSON object (a seater-bench calibrate profile)")
    if profile.get("schema") != PROFILE_SCHEMA:
        raise bad("schema", f'"{PROFILE_SCHEMA}"')
    if profile.get("version") != PROFILE_VERSION or isinstance(profile.get("version"), bool):
        raise bad("version", f"{PROFILE_VERSION} (written by this seater-bench)")
    if profile.get("kind", "measured") not in KINDS:
        raise bad("kind", " or ".join(KINDS))
    workloads = profile.get("workloads")
    if not isinstance(workloads, dict):
        raise bad("workloads", "an object with " + " and ".join(WORKLOADS))
    for name in WORKLOADS:
        workload = workloads.get(name)
        if not isinstance(workload, dict):
            raise bad(f"workloads.{name}", "an object")
        for key in ("cpu_median_s", "cpu_min_s"):
            if not _positive_seconds(workload.get(key)):
                raise bad(f"workloads.{name}.{key}", "a positive number of seconds")
    return profile


def slowdown_of(target: dict[str, Any], reference: dict[str, Any], workload: str) -> float:
    """How many times slower the target runs the workload than the reference did."""
    mine = reference["workloads"][workload]["cpu_median_s"]
    return target["workloads"][workload]["cpu_median_s"] / mine


def predict(margin: float, failed_at: float, slowdown: float, tolerance: float) -> Verdict:
    """A cell's verdict on a computer `slowdown` x slower than the one its margin was measured
    on: the cell passed at s = margin and failed at s = failed_at (inf: never, up to 64; margin
    0: failed at s = 1 already). Within the bisection's bracket, widened by the tolerance below
    the margin for the profiles' own noise, it is "marginal"; slower only moves it toward
    "fails" (monotone in slowdown)."""
    if margin <= 0.0:
        return "fails"  # fails on the measuring computer already (usually not for time)
    if slowdown * (1.0 + tolerance) <= margin:
        return "works"
    if slowdown >= failed_at:
        return "fails"
    return "marginal"  # includes s beyond 64 for a cell never seen failing: not probed


def row_tolerance(row: dict[str, Any]) -> float:
    """The bisection tolerance a margin.csv row was found with (its column, else the old default)."""
    from .margin import LEGACY_TOLERANCE

    return float(row.get("tolerance") or LEGACY_TOLERANCE)


def predicted_rows(
    rows: list[dict[str, Any]], slowdown: float, tolerance: float | None = None
) -> list[dict[str, Any]]:
    """margin.csv's rows (analysis/margin.margin_rows) with each cell's predicted verdict, at
    `tolerance` or (None) the tolerance each row was bisected with."""
    return [
        {
            **row,
            "predicted": predict(
                float(row["margin"]),
                float(row["failed_at"]),
                slowdown,
                row_tolerance(row) if tolerance is None else tolerance,
            ),
        }
        for row in rows
    ]


def prediction_markdown(rows: list[dict[str, Any]], target: str, slowdown: float, workload: str) -> str:
    """The margin table with the column "predicted on <target>" (rows of predicted_rows)."""
    from .cells import CellRule

    rules = {r.get("cell_rule") or CellRule().label for r in rows}  # older margin.csv: the cell rule
    lines = [
        f"Target {target}: {slowdown:.3g}x this machine's {workload} workload time (profiles' cpu_median_s).",
        f"Margins found with: {'; '.join(sorted(rules))}.",
        "",
        f"| dt [s] | N | margin | predicted on {target} |",
        "|---|---|---|---|",
    ]
    lines += [
        f"| {float(r['dt_s']):g} | {int(float(r['horizon']))} | {r['label']} | {r['predicted']} |"
        for r in rows
    ]
    return "\n".join(lines) + "\n"
