"""Which runs the C loop (rti_driver.c's rti_closed_loop) may run: an allow-list over every field
of RunSpec, failing closed.

The C loop is an accelerator of sim/closed_loop.py's Python loop, bit for bit, for the specs it
covers. Each field of RunSpec (by dotted path; a path covers the fields below it) is classified:

- `implemented`: the C loop, or the Python around it (the noise draws, the obstacle predictions
  drawn ahead, the replay of the slowest steps, the metrics), does what the Python loop does
  with it, for the values its rule accepts;
- `unused`: the loop never reads it (labels, the verdict's thresholds read after the run, the
  options of a plant or transport that the rules refuse).

A field that is in neither list, a new RunSpec field included, refuses the C loop: the run goes
to the Python loop, which implements everything. tests/test_rti_coverage.py fails while any
field is unclassified, and holds the two loops bit-identical on random covered specs.
"""

from __future__ import annotations

import functools
import typing
from collections.abc import Callable, Iterator

from pydantic import BaseModel

from ...scenario.spec import RunSpec


def _always(spec: RunSpec) -> bool:
    return True


Rule = Callable[[RunSpec], bool]

# Implemented, for the specs its rule accepts (with the value the rule tests, for refusal()).
IMPLEMENTED: dict[str, Rule] = {
    "dt_s": _always,
    "horizon": _always,
    "vehicle.model": lambda s: s.vehicle.model == "unicycle",
    "vehicle.diameter_m": _always,  # the keep-out radii
    "vehicle.v_min_mps": _always,  # the control bounds
    "vehicle.v_max_mps": _always,
    "vehicle.omega_max_radps": _always,
    # The generated code and the compiled QP: the same controller solves in both loops.
    "controller.transcription": lambda s: s.controller.transcription == "single_shooting",
    "controller.Q": _always,
    "controller.R": _always,
    "controller.terminal_Q": _always,
    "controller.solver": lambda s: s.controller.solver == "sqp_gn",
    "controller.qp_solver": lambda s: s.controller.qp_solver == "daqp",
    "controller.jit": lambda s: s.controller.jit,
    "controller.sqp_max_iter": _always,
    "controller.sqp_tol": _always,
    "controller.solver_options": _always,  # read by CasADi's plugins only; passed to the same build
    "controller.warm_start": _always,
    "controller.warm_start_duals": _always,
    "controller.initial_guesses": lambda s: s.controller.initial_guesses == ("shifted",),
    "controller.max_obstacles": _always,  # the slots chosen per step, as obstacle_slots.py does
    "controller.obstacle_prediction": _always,  # predictions drawn ahead by the same predictor
    "controller.kind": lambda s: s.controller.kind == "nmpc",
    "controller.params": lambda s: s.controller.params is None,
    "start": _always,
    "target": _always,
    "obstacles": _always,  # static, and moving ones through their predictions
    "safety_margin_m": _always,
    "control_noise_rel": _always,
    "localisation_sigma_m": _always,
    "seed": _always,
    "plant.type": lambda s: s.plant.type == "kinematic",
    "plant.integrator": _always,
    "plant.localisation": lambda s: s.plant.localisation == "ground_truth",
    "plant.actuator": lambda s: s.plant.actuator is None,  # the C loop drives the ideal actuator
    "controller.model_actuator": lambda s: s.controller.model_actuator is None,  # no prediction in C
    "stop": _always,  # the time limit and both goal tolerances
    "thresholds.real_time_clock": lambda s: s.thresholds.real_time_clock != "normalised",  # no probe in C
    "thresholds.replay_steps": _always,  # replayed in Python after the loop
    "thresholds.replay_repeats": _always,
    "waypoints": lambda s: not s.waypoints,
    "transport": lambda s: s.transport == "inprocess",
    "world.guidance": lambda s: s.world is None or s.world.guidance != "path",  # a carrot: Python
    # perfect: every disc, as the C loop has them; a range sensor or a lidar's map: Python
    "world.sensing": lambda s: s.world is None or s.world.sensing.kind == "perfect",
    "loop.compute_delay": lambda s: s.loop.compute_delay == "none",
    "loop.delay_s": lambda s: s.loop.delay_s == 0.0,
    "loop.slowdown": lambda s: s.loop.slowdown == 1.0,
    "loop.actuation_delay_s": lambda s: s.loop.actuation_delay_s == 0.0,
    "loop.odometry_rate_hz": lambda s: s.loop.odometry_rate_hz is None,
    "loop.wheel_radius_scale": lambda s: s.loop.wheel_radius_scale == 1.0,
    "loop.track_width_scale": lambda s: s.loop.track_width_scale == 1.0,
    "loop.velocity_limit_scale": lambda s: s.loop.velocity_limit_scale == 1.0,
    "loop.friction_scale": lambda s: s.loop.friction_scale == 1.0,
}

# Never read by the loop, with why.
UNUSED: dict[str, str] = {
    "scenario": "a label",
    "target_index": "a label (the target itself is `target`)",
    "model_version": "a label of the model, in the run id",
    "vehicle.wheelbase_m": "the bicycle's; vehicle.model unicycle is required",
    "vehicle.max_steering_rad": "the bicycle's",
    "vehicle.max_steering_rate_radps": "the bicycle's",
    "plant.mujoco": "the MuJoCo plant's; plant.type kinematic is required",
    "thresholds.position_error_m": "the verdict, after the run",
    "thresholds.rotation_error_rad": "the verdict",
    "thresholds.max_solve_fraction_of_dt": "the verdict",
    "thresholds.require_goal_reached": "the verdict",
    "thresholds.require_no_collision": "the verdict",
    "waypoint_switch": "read only with waypoints, which are refused",
    "ros": "transport ros's; transport inprocess is required",
    "world.generator": "a label of the world (its discs are `obstacles`)",
    "world.index": "a label",
    "world.redraws": "a label",
    "world.obstacles": "a label",
    "world.shortest_path_m": "a world metric, after the run",
    "world.closest_obstacle_m": "a world metric",
    "world.average_visibility_m": "a world metric",
    "world.dispersion": "a world metric",
    "world.characteristic_dimension_m": "a world metric",
    "world.tortuosity": "a world metric",
    "world.path": "read by path guidance only, which is refused",
    "world.lookahead_m": "read by path guidance only",
    "world.cells": "a map's occupied cells: the geometry that judges collisions, after the run",
    "world.reference_path_m": "BARN's reference path length: barn_score's, after the run",
    "loop.judge_deadline": "the verdict",
}


def _models(annotation: object) -> Iterator[type[BaseModel]]:
    """The pydantic models inside a field's annotation (X, X | None, tuple[X, ...], ...)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        yield annotation
    for argument in typing.get_args(annotation):
        yield from _models(argument)


def field_paths(model: type[BaseModel] = RunSpec, prefix: str = "") -> Iterator[str]:
    """Every leaf field of `model` by dotted path: a model-valued field gives the fields inside
    it (a.b.c), any other field itself."""
    for name, info in model.model_fields.items():
        inner = list(dict.fromkeys(_models(info.annotation)))
        if not inner:
            yield prefix + name
        for nested in inner:
            yield from field_paths(nested, f"{prefix}{name}.")


def _covered(path: str) -> bool:
    parts = path.split(".")
    return any(
        ".".join(parts[:n]) in IMPLEMENTED or ".".join(parts[:n]) in UNUSED for n in range(1, len(parts) + 1)
    )


@functools.cache
def unclassified_fields() -> tuple[str, ...]:
    """RunSpec's fields that neither list covers: while there is one, the C loop runs nothing."""
    return tuple(path for path in field_paths() if not _covered(path))


def refusal(spec: RunSpec) -> str | None:
    """None if the C loop may run `spec`; else the first reason it may not, one line."""
    unclassified = unclassified_fields()
    if unclassified:
        return f"RunSpec field {unclassified[0]} is not classified for the C loop"
    for path, rule in IMPLEMENTED.items():
        if not rule(spec):
            return f"{path} is not implemented by the C loop for this run"
    return None
