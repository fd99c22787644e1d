"""A scenario's `search:` section as a space of settings: what the optimiser may propose, the
scenario a setting gives, the runs of one of its seeds, and how far apart two settings are in
grid steps. A setting is a dict axis -> value (`controller`: the index of its variant)."""

from __future__ import annotations

import itertools
import json
import math
from typing import TYPE_CHECKING, Any

from pydantic import ValidationError

from ..errors import SeaterBenchError
from ..scenario.named_axes import has_axes
from ..scenario.schema import Controller, Scenario
from ..scenario.search_schema import AXES, FloatRange, IntRange, Search
from ..scenario.spec import RunSpec, run_spec

if TYPE_CHECKING:
    import optuna

Setting = dict[str, Any]
# A stepped range with more points than this is sampled as a range, not listed as a grid.
MAX_LISTED = 10_000
_LABELS = {"dt_s": "dt", "horizon": "N"}


def searched(search: Search) -> list[str]:
    """The axes the section varies, in AXES order."""
    return [axis for axis in AXES if getattr(search, axis) is not None]


def axis_values(search: Search, axis: str) -> list | None:
    """Every value of a finite axis in order (a list, or a stepped range); None if continuous."""
    spec = getattr(search, axis)
    if isinstance(spec, list):
        return list(range(len(spec))) if axis == "controller" else list(spec)
    if isinstance(spec, IntRange):
        return list(range(spec.low, spec.high + 1, spec.step))
    if isinstance(spec, FloatRange) and spec.step is not None:
        count = math.floor((spec.high - spec.low) / spec.step + 1e-9) + 1
        if count <= MAX_LISTED:
            return [round(spec.low + i * spec.step, 12) for i in range(count)]
    return None


def space_size(search: Search) -> int | None:
    """How many settings the space holds; None if an axis is continuous."""
    size = 1
    for axis in searched(search):
        values = axis_values(search, axis)
        if values is None:
            return None
        size *= len(values)
    return size


# Beyond this many settings a space is not compiled ahead (ahead_specs): trials see a few of them.
MAX_AHEAD = 256


def ahead_specs(scenario: Scenario) -> list[RunSpec]:
    """One run of each setting of a finite search space that compiles its controller to C (jit),
    so that a study can have them compiled ahead of the trials, in parallel; [] for a continuous
    space, one of more than MAX_AHEAD settings, or a controller that compiles nothing."""
    search = scenario.search
    if search is None or not (scenario.controller.jit or search.controller is not None):
        return []
    size = space_size(search)
    if size is None or size > MAX_AHEAD:
        return []
    axes = searched(search)
    values = [axis_values(search, axis) or [] for axis in axes]
    seed = seed_list(scenario, search)[0]
    specs = []
    for chosen in itertools.product(*values):
        setting: Setting = {
            axis: list(value) if axis in ("Q", "R") else value for axis, value in zip(axes, chosen)
        }
        try:
            cell = applied(scenario, setting)
        except SeaterBenchError:
            return []  # a bad variant: the study says so (check_variants), in its own words
        if cell.controller.jit:
            specs.append(round_specs(cell, seed)[0])
    return specs


def suggest(trial: optuna.Trial, search: Search) -> Setting:
    """The setting an Optuna trial proposes: a categorical per listed axis, a float or int per range."""
    setting: Setting = {}
    for axis in searched(search):
        spec = getattr(search, axis)
        if isinstance(spec, IntRange):
            setting[axis] = trial.suggest_int(axis, spec.low, spec.high, step=spec.step)
        elif isinstance(spec, FloatRange):
            values = axis_values(search, axis)
            # The last grid point, not `high`, so that Optuna need not round the range itself.
            high = values[-1] if values is not None else spec.high
            value = trial.suggest_float(axis, spec.low, high, step=spec.step, log=spec.log)
            # On a grid, the grid's own value (Optuna's low + k * step carries rounding dust).
            setting[axis] = round(value, 12) if spec.step is not None else value
        elif axis in ("Q", "R", "controller"):
            # Optuna's categoricals are scalars: a weight vector or a variant is chosen by its index.
            index = trial.suggest_categorical(axis, list(range(len(spec))))
            setting[axis] = index if axis == "controller" else list(spec[index])
        else:
            setting[axis] = trial.suggest_categorical(axis, list(spec))
    return setting


def setting_key(setting: Setting) -> str:
    """The setting as canonical JSON: equal settings, equal keys."""
    return json.dumps(setting, sort_keys=True)


def describe(setting: Setting, search: Search) -> str:
    """A short, human label: dt 0.5, N 20, Q [1, 5, 0.1], controller {...}."""
    parts = []
    for axis, value in setting.items():
        if axis == "controller" and search.controller is not None:
            value = json.dumps(search.controller[value], sort_keys=True)
        parts.append(f"{_LABELS.get(axis, axis)} {value}")
    return ", ".join(parts)


def applied(scenario: Scenario, setting: Setting) -> Scenario:
    """The scenario of one setting: its grid the one (dt, N) cell, its weights, margin and
    controller variant laid over the scenario's. Axes the search leaves out keep the scenario's
    values (dt and N: its first grid case)."""
    search = scenario.search
    assert search is not None
    if has_axes(scenario):  # the setting's controller would be laid over none of the named ones
        raise SeaterBenchError(
            f"{scenario.name}: recommend searches one controller's settings; expected no `controllers:` "
            "or `vehicles:` (search.controller gives the variants)"
        )
    first = scenario.grid.all_cases()[0]
    data = scenario.model_dump(mode="json", exclude={"search"})
    controller = dict(data["controller"])
    if "controller" in setting and search.controller is not None:
        controller.update(search.controller[setting["controller"]])
    for weights in ("Q", "R"):
        if weights in setting:
            controller[weights] = list(setting[weights])
    data["controller"] = controller
    if "safety_margin_m" in setting:
        data["safety_margin_m"] = setting["safety_margin_m"]
    cell = {"dt_s": [setting.get("dt_s", first.dt_s)], "horizon": [setting.get("horizon", first.horizon)]}
    data["grid"] = {
        **cell,
        **({"world": data["grid"]["world"]} if data["grid"].get("world") is not None else {}),
    }
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        error = exc.errors()[0]
        where = ".".join(str(p) for p in error["loc"])
        raise SeaterBenchError(
            f"search: the setting {setting_key(setting)} gives a bad scenario: {where}: {error['msg']}"
        ) from None


def check_variants(scenario: Scenario) -> None:
    """Each controller variant laid over the scenario's controller, checked before any run:
    SeaterBenchError naming search.controller[i] and the key for a bad one."""
    search = scenario.search
    assert search is not None
    for index, variant in enumerate(search.controller or []):
        try:
            Controller.model_validate({**scenario.controller.model_dump(), **variant})
        except ValidationError as exc:
            error = exc.errors()[0]
            key = ".".join(str(p) for p in error["loc"])
            message = "unknown controller key" if error["type"] == "extra_forbidden" else error["msg"]
            raise SeaterBenchError(
                f"search.controller[{index}].{key}: {message}, got {error.get('input')!r}"
            ) from None


def seed_list(scenario: Scenario, search: Search) -> list[int]:
    """The seeds a setting may get, in order: the scenario's, continued past its last if
    max_seeds asks for more."""
    seeds = scenario.noise.seed_list()
    cap = search.max_seeds or len(seeds)
    extra = range(max(seeds) + 1, max(seeds) + 1 + max(0, cap - len(seeds)))
    return (seeds + list(extra))[:cap]


def round_specs(cell: Scenario, seed: int) -> list[RunSpec]:
    """The runs of one seed of a setting's scenario (applied()): every world x target."""
    case = cell.grid.all_cases()[0]
    worlds: list[int | None] = list(cell.grid.world_list()) if cell.world is not None else [None]
    return [
        run_spec(cell, case.dt_s, case.horizon, index, seed, None, world)
        for world in worlds
        for index in range(len(cell.goals))
    ]


def rerun_config(cell: Scenario, seeds: list[int], name: str) -> dict:
    """The scenario file that reruns a setting as an ordinary sweep (the same run ids)."""
    data = cell.model_dump(mode="json", exclude={"search"})
    data["name"] = name
    data["noise"]["seeds"] = list(seeds)
    return data


def grid_steps(a: Setting, b: Setting, search: Search) -> float:
    """How many grid steps apart two settings are: the largest step count over the axes
    (a list's neighbour is one step; a continuous axis counts its span in tenths)."""
    steps = 0.0
    for axis in searched(search):
        if axis not in a or axis not in b:
            continue
        values = axis_values(search, axis)
        if values is not None:
            steps = max(steps, abs(_index(values, a[axis]) - _index(values, b[axis])))
        else:
            spec = getattr(search, axis)
            span = (math.log(spec.high / spec.low) if spec.log else spec.high - spec.low) or 1.0
            gap = abs(math.log(a[axis] / b[axis]) if spec.log else a[axis] - b[axis])
            steps = max(steps, 10 * gap / span)
    return steps


def _index(values: list, value: object) -> int:
    """Where a value sits on a finite axis (the nearest grid point of a number)."""
    if isinstance(value, (int, float)) and all(isinstance(v, (int, float)) for v in values):
        return min(range(len(values)), key=lambda i: abs(values[i] - value))
    return [json.dumps(v) for v in values].index(json.dumps(value))
