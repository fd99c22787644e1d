"""The checks of a validated scenario that pydantic's types cannot make (loading.py runs them in
order, each per pair of the named axes): a study too large, obstacles over the start or goal, a
world that does not fit its plant, a plant that cannot run the scenario."""

from __future__ import annotations

import math
from collections.abc import Sequence

from ..errors import SeaterBenchError
from .compose import format_path
from .cost_bound import budget_problems
from .generators import file_key
from .moving_sweep import speed_axis_problems
from .named_axes import ProblemFinder, axis_problems, per_variant
from .schema import MAX_RUNS, MAX_STEPS, Obstacle, Pose, Scenario
from .sensing_schema import sensing_problems, sensing_refusal
from .spec import count_runs
from .world_config import LOAD_CHECKED_WORLDS
from .worlds import WorldError, scenario_world


def size_problems(scenario: Scenario) -> list[tuple[tuple, str]]:
    """A study too large to run, or a run too long to finish (see schema.MAX_RUNS, MAX_STEPS)."""
    runs = count_runs(scenario)
    if runs > MAX_RUNS:
        return [(("grid",), f"expands to {runs} runs; expected at most {MAX_RUNS} per scenario (split it)")]
    shortest = min([*scenario.grid.dt_s, *(case.dt_s for case in scenario.grid.cases)])
    steps = scenario.stop.max_time_s / shortest
    if steps > MAX_STEPS:
        message = (
            f"max_time_s {scenario.stop.max_time_s:g} s at dt {shortest:g} s is {steps:.3g} control "
            f"steps; expected at most {MAX_STEPS} (a longer dt or a shorter max_time_s)"
        )
        return [(("stop", "max_time_s"), message)]
    return search_problems(scenario)


def search_problems(scenario: Scenario) -> list[tuple[tuple, str]]:
    """A `search:` whose min_seeds no setting can get: without max_seeds a setting gets at most
    the scenario's seeds (analysis.search_space.seed_list would cap it without a word)."""
    search = scenario.search
    if search is None or search.max_seeds is not None:
        return []
    seeds = scenario.noise.seed_count()
    if search.min_seeds <= seeds:
        return []
    message = (
        f"{search.min_seeds} seeds per new setting, but a setting gets at most the scenario's "
        f"{seeds} (noise.seeds); expected at most {seeds}, or max_seeds >= {search.min_seeds}"
    )
    return [(("search", "min_seeds"), message)]


def geometry_problems(scenario: Scenario) -> list[tuple[tuple, str]]:
    """Poses the vehicle body cannot occupy: a start or target overlapping an obstacle."""
    problems = []
    radius = scenario.vehicle.radius_m
    key = "targets" if scenario.targets is not None else "waypoints"
    poses = [(("start",), scenario.start)] + [
        ((key, i), t) for i, t in enumerate(getattr(scenario, key) or [])
    ]
    obstacle_lists = [(("obstacles",), scenario.obstacles)] + [
        (("grid", "cases", i, "obstacles"), case.obstacles or [])
        for i, case in enumerate(scenario.grid.cases)
    ]
    for where, obstacles in obstacle_lists:
        problems += _overlaps(where, obstacles, poses, radius)
    return problems


def _overlaps(
    where: tuple, obstacles: list[Obstacle], poses: list[tuple[tuple, Pose]], radius: float
) -> list[tuple[tuple, str]]:
    problems = []
    for j, obstacle in enumerate(obstacles):
        reach = radius + obstacle.diameter_m / 2
        for path, pose in poses:
            distance = math.hypot(pose[0] - obstacle.x, pose[1] - obstacle.y)
            if distance < reach:
                problems.append(
                    (
                        where + (j,),
                        f"obstacle at ({obstacle.x}, {obstacle.y}) overlaps the vehicle at "
                        f"{format_path(path)} ({distance:.3f} m apart, expected at least {reach:.3f} m)",
                    )
                )
    return problems


def world_problems(scenario: Scenario) -> list[tuple[tuple, str]]:
    """The first LOAD_CHECKED_WORLDS worlds of the world axis built (and cached for the
    expansion): the first that cannot be, with the key that decides it (a map file that cannot be
    read, a pose inside an obstacle, a world too crowded to solve)."""
    if scenario.world is None:
        return []
    for index in scenario.grid.world_list()[:LOAD_CHECKED_WORLDS]:
        try:
            scenario_world(scenario, index)
        except WorldError as exc:
            return [(exc.key, str(exc))]
        except SeaterBenchError as exc:  # the world's file, named by its own path
            return [(file_key(scenario.world), str(exc))]
    return []


def sensing_config_problems(scenario: Scenario) -> list[tuple[tuple, str]]:
    """A world.sensing no run can use: a block given twice, a range inside the robot's body, or
    range/lidar where they cannot apply (a map world, moving discs, a ROS transport)."""
    world = scenario.world
    if world is None:
        return []
    problem = sensing_problems(world.sensing, scenario.vehicle.radius_m) or sensing_refusal(
        world.sensing, world.generator, world.moving_discs is not None, scenario.transport
    )
    return [] if problem is None else [(("world", "sensing"), problem)]


def plant_problems(scenario: Scenario) -> list[tuple[tuple, str]]:
    """A MuJoCo vehicle that does not fit its footprint, or a dt its physics step cannot divide."""
    if scenario.plant.type != "mujoco":
        return []
    params, problems = scenario.plant.mujoco, []
    where = ("plant", "mujoco")
    if params.track_m + params.wheel_width_m > scenario.vehicle.diameter_m:
        problems.append(
            (
                where + ("track_m",),
                f"the wheels ({params.track_m} m track + {params.wheel_width_m} m wheel width) stick out of "
                f"the vehicle's {scenario.vehicle.diameter_m} m footprint",
            )
        )
    if params.caster_radius_m >= params.wheel_radius_m:
        problems.append((where + ("caster_radius_m",), "expected a caster smaller than the wheels"))
    for index, case in enumerate(scenario.grid.all_cases()):
        steps = case.dt_s / params.timestep_s
        if abs(steps - round(steps)) > 1e-6 * steps:
            problems.append(
                (
                    where + ("timestep_s",),
                    f"the physics step {params.timestep_s} s does not divide dt {case.dt_s} s "
                    f"(grid case {index})",
                )
            )
            break
    return problems


def scenario_problems(checks: Sequence[ProblemFinder] = ()) -> list[ProblemFinder]:
    """The checks a scenario that passed its schema gets, in this order, each only once those
    before it pass: the size check bounds the others, and those after it look at one vehicle and
    controller (each pair of the named axes in turn). `checks`, a higher layer's (the solver
    checks), run last, per pair too."""
    per_pair = (
        budget_problems,
        geometry_problems,
        speed_axis_problems,
        plant_problems,
        sensing_config_problems,
        world_problems,
        *checks,
    )
    return [axis_problems, size_problems, *map(per_variant, per_pair)]
