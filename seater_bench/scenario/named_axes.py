"""Controllers and vehicles as sweep axes: `controllers:` and `vehicles:` map names to whole
controller and vehicle blocks, and `grid.controller` / `grid.vehicle` list the names to sweep
(default: every name, in the mapping's order).

Each (vehicle, controller) pair is a variant of the scenario: its `vehicle` and `controller` set
to the named blocks. spec.iter_planned expands each variant as it expands a scenario without
these axes, the vehicle outermost, then the controller; the names are no field of RunSpec (the
run id of a block is the same under any name), they label the runs in runs.csv
(`controller_name`, `vehicle_name`: AxisLabels) from the expansion order. The controller is not
in case_id, so the runs of two controllers on one task pair up by construction.
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

from ..errors import SeaterBenchError
from .plugin_loader import plugin_target

if TYPE_CHECKING:
    import numpy as np
    from pydantic import BaseModel

    from .schema import Scenario

# A check of a validated scenario (as loading.py's): the YAML path of each problem, and what.
ProblemFinder = Callable[["Scenario"], list[tuple[tuple, str]]]
# The runs.csv column of each axis, by its scenario section.
LABEL_COLUMNS = {"vehicles": "vehicle_name", "controllers": "controller_name"}
NAMED_SECTIONS = tuple(LABEL_COLUMNS)
# Each section's grid list and the single block it stands in for.
_AXES = (("vehicles", "vehicle", "vehicle"), ("controllers", "controller", "controller"))


def axis_names(scenario: Scenario, section: str) -> list[str]:
    """The names a section's axis sweeps: grid.<axis>, or every name of the section."""
    grid_list = getattr(scenario.grid, next(key for name, key, _ in _AXES if name == section))
    return list(grid_list) if grid_list else list(getattr(scenario, section) or {})


def has_axes(scenario: Scenario) -> bool:
    return scenario.controllers is not None or scenario.vehicles is not None


def variant_count(scenario: Scenario) -> int:
    """How many variants variants() gives (1 without the axes)."""
    count = 1
    for section, _, _ in _AXES:
        if getattr(scenario, section) is not None:
            count *= len(axis_names(scenario, section))
    return count


def variants(scenario: Scenario) -> Iterator[tuple[dict[str, str], Scenario]]:
    """(labels, scenario) per (vehicle, controller) of the axes, vehicle outermost, one at a time:
    the scenario with `vehicle` and `controller` set to the named blocks and the axes taken away.
    Without the axes: the scenario alone, with no labels."""
    if not has_axes(scenario):
        return iter([({}, scenario)])
    problems = axis_problems(scenario)
    if problems:  # loading reports them with their file and line; here for a Scenario built in code
        path, message = problems[0]
        raise SeaterBenchError(f"{'.'.join(map(str, path))}: {message}")
    axes = []
    for section, _, field in _AXES:
        mapping = getattr(scenario, section)
        if mapping is not None:
            names = axis_names(scenario, section)
            axes.append([(LABEL_COLUMNS[section], name, field, mapping[name]) for name in names])
    grid = scenario.grid.model_copy(update={"controller": [], "vehicle": []})
    plain = {"controllers": None, "vehicles": None, "grid": grid}
    return (
        (
            {column: name for column, name, _, _ in combo},
            scenario.model_copy(update={**plain, **{field: block for _, _, field, block in combo}}),
        )
        for combo in itertools.product(*axes)  # each axis a list of names: the pairs stream
    )


def first_variant(scenario: Scenario) -> Scenario:
    """The scenario of its first (vehicle, controller) pair; itself without the axes."""
    return next(variants(scenario))[1] if has_axes(scenario) else scenario


def axis_problems(scenario: Scenario) -> list[tuple[tuple, str]]:
    """A grid list naming a block its section lacks (or with no section), a single block given
    beside the section it would be one of, and one block under two names (its runs would be the
    same runs, twice)."""
    problems: list[tuple[tuple, str]] = []
    for section, grid_key, field in _AXES:
        mapping: Mapping | None = getattr(scenario, section)
        listed = getattr(scenario.grid, grid_key)
        if mapping is None:
            if listed:
                problems.append(
                    (("grid", grid_key), f"names {section} but the scenario has no `{section}:` section")
                )
            continue
        if field in scenario.model_fields_set:
            problems.append(
                (
                    (field,),
                    f"given beside `{section}:`; expected one of them (with `{section}:` each "
                    f"run's {field} is the named block grid.{grid_key} picks)",
                )
            )
        for index, name in enumerate(listed):
            if name not in mapping:
                known = ", ".join(mapping) or "none"
                problems.append(
                    (("grid", grid_key, index), f"unknown {field} name {name!r} (the {section}: {known})")
                )
        seen: dict[str, str] = {}
        for name, block in mapping.items():
            content = _identity(block)
            if content in seen:
                problems.append(
                    (
                        (section, name),
                        f"the same {field} as {section}.{seen[content]} (every run would be its "
                        f"run again; a plugin named by its entry point and by module:Factory is one "
                        f"plugin); expected each block under one name",
                    )
                )
            seen.setdefault(content, name)
    return problems


def _identity(block: BaseModel) -> str:
    """What makes two blocks the same controller or vehicle: their content, a plugin's factory
    by the `module:Factory` it loads (an entry point's name and its target are one plugin)."""
    content = block.model_dump(mode="json")
    params = content.get("params")
    if isinstance(params, dict) and params.get("kind") == "plugin":
        params = {**params, "factory": plugin_target(params["factory"])}
        params.pop("version", None)  # read differently through an entry point and a module path
        content = {**content, "params": params}
    return json.dumps(content, sort_keys=True)


@dataclass(frozen=True)
class AxisLabels:
    """The runs.csv columns of a study with named axes, from a run's place in the expansion:
    the variants come one after the other, `per_variant` runs each."""

    labels: tuple[tuple[tuple[str, str], ...], ...]  # per variant: (column, name) pairs
    per_variant: int

    @property
    def columns(self) -> list[str]:
        return [column for column, _ in self.labels[0]] if self.labels else []

    def values(self, column: str, order: np.ndarray) -> list[str]:
        """The column's value of the runs at these places of the expansion."""
        import numpy as np  # here, not above: loading a scenario file needs NAMED_SECTIONS only

        names = [dict(variant)[column] for variant in self.labels]
        at = np.minimum(np.asarray(order, dtype=np.int64) // max(self.per_variant, 1), len(names) - 1)
        return [names[int(i)] for i in at]

    def key(self) -> str:
        """What the labels are, as text (the table cache compares it)."""
        return repr((self.labels, self.per_variant))


def axis_labels(scenario: Scenario, runs_per_variant: int) -> AxisLabels | None:
    """The labels of a scenario's runs (None without the axes); `runs_per_variant`: count_runs
    of one variant (every variant has as many runs: the axes change no count)."""
    if not has_axes(scenario):
        return None
    return AxisLabels(tuple(tuple(labels.items()) for labels, _ in variants(scenario)), runs_per_variant)


def per_variant(find: ProblemFinder) -> ProblemFinder:
    """A problem finder run on each variant of the axes, its problems' paths put back into the
    named block they came from (`controller.solver` of controller `fast`: controllers.fast.solver)."""

    def found(scenario: Scenario) -> list[tuple[tuple, str]]:
        if not has_axes(scenario):
            return find(scenario)
        for labels, variant in variants(scenario):
            problems = find(variant)
            if problems:
                return [_in_block(path, message, labels) for path, message in problems]
        return []

    return found


def _in_block(path: tuple, message: str, labels: dict[str, str]) -> tuple[tuple, str]:
    """A variant's problem placed in the named block it came from, or, for a problem elsewhere
    (an obstacle that a wide vehicle overlaps), with the names it was found with."""
    for section, _, field in _AXES:
        name = labels.get(LABEL_COLUMNS[section])
        if name is not None and path[:1] == (field,):
            return (section, name, *path[1:]), message
    names = ", ".join(f"{column.removesuffix('_name')} {name}" for column, name in labels.items())
    return path, f"{message} (with {names})"
