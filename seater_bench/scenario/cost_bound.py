"""The cost bound of a scenario: an estimate of what one run of it needs, from the config alone,
before anything is built (docs/validation.md has the budget table and each formula).

Every estimate is a closed formula over the validated fields, O(size of the file): no world is
drawn, no solver built, no axis expanded (the run count is spec.count_runs, a product of axis
lengths). Each is an upper estimate of the largest arrays the code holds at once, with the
constant of bytes per element read from that code (cited per estimate); `budget_problems`
names the key that sizes it and the bound it passes. loading.py runs it after the run count
and the step count, before the checks that build the first worlds.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

from .controller_kinds import DwaParams, MppiParams
from .schema import MAX_STEPS, Scenario
from .world_config import (
    MAX_DISCS,
    MAX_WORLD_CELLS,
    Cellular,
    Corridor,
    DiscList,
    NarrowPassage,
    RandomDiscs,
)

# The budget of one run. Memory: what one worker may hold for one run's largest structure (a
# 2-core machine with 4 GB runs two workers, and the sweep's parent needs room beside them).
RUN_MEMORY_BYTES = 1 << 30
# Plant samples per run (MuJoCo physics steps, odometry samples): each is a few microseconds to a
# millisecond of work, so 10^7 bounds one run's plant to minutes.
MAX_PLANT_STEPS = 10_000_000

# Bytes per element of the largest arrays, from the code that holds them.
# MPPI (control/baselines/mppi_kernel.Workspace): 12 float32 buffers of (steps, samples) (u and
# eps two each, heading, x, y, a-d, acc) and 2 bool masks: 50 bytes per rollout step.
MPPI_BYTES_PER_POINT = 12 * 4 + 2
# DWA (control/baselines/dwa.arcs, nearest_clearance): x, y, the ratio and the mid-heading
# (complex, 16 bytes) and one squared-distance scratch, float64, of (sim_steps, v x omega).
DWA_BYTES_PER_POINT = 8 + 8 + 8 + 16 + 8
# The collision metrics (sim/collision.py, sim/metrics.py): obstacle-relative tracks (2 float64)
# and about two temporaries of them, per (sample, disc).
TRACK_BYTES_PER_POINT = 3 * 2 * 8
# Per NLP nonzero, measured (docs/validation.md): the growth of a run's peak RSS was 67 MB at
# N 25 with 40 keep-outs (28,500 nonzeros) and 287 MB at N 50 with 100 (265,000), about 930
# bytes a nonzero over 40 MB: CasADi's expression graph and IPOPT's matrices, not 16 bytes.
NLP_BYTES_PER_NONZERO = 1024
# A world's occupancy grid and its searches (scenario/occupancy.py): a bool cell, a float64
# distance and an int32 label, rounded up.
GRID_BYTES_PER_CELL = 16


@dataclass(frozen=True)
class Cost:
    """One estimate: the key that sizes it, what it counts, its value and its bound."""

    key: tuple
    what: str
    value: float
    bound: float
    unit: str

    @property
    def exceeded(self) -> bool:
        return not self.value <= self.bound

    def message(self) -> str:
        value, bound = _amount(self.value, self.unit), _amount(self.bound, self.unit)
        return f"{self.what} is about {value}; expected at most {bound} (docs/validation.md)"


def _amount(value: float, unit: str) -> str:
    if unit == "bytes":
        return f"{value / (1 << 20):.4g} MiB"
    return f"{value:.4g} {unit}"


def _steps(scenario: Scenario) -> float:
    """Control steps of the longest run: max_time_s over the shortest dt of the grid."""
    shortest = min([*scenario.grid.dt_s, *(case.dt_s for case in scenario.grid.cases)])
    return math.ceil(scenario.stop.max_time_s / shortest - 1e-9)


def _largest_horizon(scenario: Scenario) -> int:
    return max([*scenario.grid.horizon, *(case.horizon for case in scenario.grid.cases)])


def world_cells(scenario: Scenario) -> tuple[float, float]:
    """(cells of the occupancy grid, discs) of the world section's largest world, upper bounds from
    its fields; (0, 0) without a world. A map's size is its image's (bounded when it is read)."""
    world = scenario.world
    if world is None:
        return 0.0, 0.0
    cell = getattr(world, "cell_m", 0.05)
    # A disc list without size_m takes its discs' bounding box, and a disc file or BARN's files
    # are bounded when they are read (at most MAX_DISCS discs): counted here as no grid.
    width, height = getattr(world, "size_m", None) or (0.0, 0.0)
    discs = 0.0
    if isinstance(world, Corridor):  # a centre line of length L fits a box whose sides sum to L, plus margins
        side = world.length_m / 2 + 2.0 + world.width_m + 2 * world.wall_disc_diameter_m
        width = height = side
        discs = 2 * (world.length_m + (world.bends + 1) * (world.width_m + 2 * world.wall_disc_diameter_m))
        discs = discs / world.wall_disc_diameter_m + 4
    elif isinstance(world, RandomDiscs):
        densities = world.density_per_m2
        most = max(densities) if isinstance(densities, tuple) else densities
        discs = float(
            world.count if world.count is not None else min(MAX_DISCS, (most or 0.0) * width * height)
        )
    elif isinstance(world, NarrowPassage):
        discs = height / world.wall_disc_diameter_m + 2
    elif isinstance(world, DiscList):
        discs = float(len(world.discs) if world.discs is not None else MAX_DISCS)
    elif isinstance(world, Cellular):  # one disc per automaton cell at most
        discs = math.ceil(width / world.automaton_cell_m) * math.ceil(height / world.automaton_cell_m)
    cells = (math.ceil(width / cell) + 1) * (math.ceil(height / cell) + 1) if width and height else 0.0
    return float(cells), discs


def _discs(scenario: Scenario) -> float:
    """The most discs one run has: the scenario's or a case's obstacles (static or moving), or
    its world's, plus its crossing discs (moving)."""
    listed = max([len(scenario.obstacles), *(len(case.obstacles or []) for case in scenario.grid.cases)])
    _, world_discs = world_cells(scenario)
    crossing = getattr(scenario.world, "moving_discs", None) if scenario.world is not None else None
    return max(float(listed), world_discs) + (crossing.count if crossing is not None else 0)


def _plant_steps(scenario: Scenario) -> tuple[tuple, float]:
    """(key, plant samples of the longest run): physics steps, odometry samples or ROS odometry."""
    time = scenario.stop.max_time_s
    if scenario.plant.type == "mujoco":
        return ("plant", "mujoco", "timestep_s"), time / scenario.plant.mujoco.timestep_s
    rates = scenario.loop.odometry_rate_hz
    fastest = max(rates) if isinstance(rates, list) else rates
    if fastest is not None:
        return ("loop", "odometry_rate_hz"), time * fastest
    if scenario.transport != "inprocess" and scenario.ros.mode == "realtime":
        return ("ros", "odom_rate_hz"), time * scenario.ros.odom_rate_hz
    return ("stop", "max_time_s"), _steps(scenario)


def _controller_memory(scenario: Scenario, discs: float) -> Cost | None:
    controller, horizon = scenario.controller, _largest_horizon(scenario)
    params = controller.params
    if isinstance(params, MppiParams):
        steps = params.horizon_steps or horizon
        value = MPPI_BYTES_PER_POINT * params.samples * steps
        return Cost(
            ("controller", "params", "samples"),
            "MPPI's rollouts (samples x horizon)",
            value,
            RUN_MEMORY_BYTES,
            "bytes",
        )
    if isinstance(params, DwaParams):
        value = DWA_BYTES_PER_POINT * params.v_samples * params.omega_samples * params.sim_steps
        return Cost(
            ("controller", "params", "v_samples"),
            "DWA's rollouts (v x omega x sim_steps)",
            value,
            RUN_MEMORY_BYTES,
            "bytes",
        )
    if controller.kind != "nmpc":
        return None
    seen = float(controller.max_obstacles) if controller.max_obstacles is not None else discs
    if controller.transcription == "single_shooting":
        # Keep-out k depends on the controls before it (2k of them); the Hessian is dense in 2N.
        nonzeros = seen * horizon * (horizon + 1) + (2 * horizon) ** 2
    else:  # stage-wise: each stage's keep-outs and dynamics touch one stage's 5 variables
        nonzeros = horizon * (5 * seen + 3 * 8 + 25)
    key = (
        ("controller", "max_obstacles") if seen and controller.max_obstacles is None else ("grid", "horizon")
    )
    what = f"the NLP ({controller.transcription}, N {horizon}, {seen:.0f} keep-outs)"
    return Cost(key, what, NLP_BYTES_PER_NONZERO * nonzeros, RUN_MEMORY_BYTES, "bytes")


def costs(scenario: Scenario) -> Iterator[Cost]:
    """Every estimate of a scenario, in the order they are checked."""
    steps = _steps(scenario)
    yield Cost(("stop", "max_time_s"), "control steps per run", steps, MAX_STEPS, "steps")
    key, plant = _plant_steps(scenario)
    yield Cost(key, "plant samples per run (max_time_s x rate)", plant, MAX_PLANT_STEPS, "samples")
    cells, _ = world_cells(scenario)
    if cells:
        yield Cost(("world", "cell_m"), "the world's occupancy grid", cells, MAX_WORLD_CELLS, "cells")
    discs = _discs(scenario)
    tracks = TRACK_BYTES_PER_POINT * (steps + 1) * discs
    yield Cost(
        ("stop", "max_time_s"),
        f"the collision tracks (steps x {discs:.0f} discs)",
        tracks,
        RUN_MEMORY_BYTES,
        "bytes",
    )
    controller = _controller_memory(scenario, discs)
    if controller is not None:
        yield controller


def budget_problems(scenario: Scenario) -> list[tuple[tuple, str]]:
    """The first estimate beyond its bound, as loading's (key, message); [] within budget."""
    for cost in costs(scenario):
        if cost.exceeded:
            return [(cost.key, cost.message())]
    return []
