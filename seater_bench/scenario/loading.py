"""Reading scenario files: YAML with every key mapped to its line, validation against the schema,
and problems rendered as one line each: `file:line: key.path: what was expected`.

Checks that need more than the schema live here too, at the edge: poses that overlap obstacles,
a MuJoCo vehicle that does not fit its footprint, and solver plugins this CasADi build lacks.
"""

from __future__ import annotations

import typing
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import yaml
from pydantic import BaseModel, ValidationError

from ..errors import SeaterBenchError
from ..files import read_text
from .compose import DIRECTIVES, Composed, Layer, compose, format_path, split_variant, variant_names
from .named_axes import NAMED_SECTIONS, ProblemFinder
from .schema import Case, Grid, Noise, Scenario

if TYPE_CHECKING:
    from .spec import RunSpec

# The checks beyond the schema (config_problems, spec, worlds) are imported once a file has passed
# its schema: they bring numpy and the world generators, and a file the schema refuses is
# refused without them (tests/test_startup.py counts the modules).

# A scenario is a few hundred values; aliases could make a small file expand to billions.
MAX_YAML_VALUES = 100_000
# A scenario nests about 5 deep (grid.cases[0].obstacles[0].x); PyYAML composes recursively, so
# a file 5,000 deep would exhaust the stack: the depth is counted on the event stream first.
MAX_YAML_DEPTH = 32
# libyaml's safe loader, where PyYAML is built with it: the same events and values, several times
# faster (counting a 300,000-key file: 0.2 s against 3 s). Where a file is bad YAML, PyYAML's own
# parser reads it again, so that its errors (and bounds) are what a user sees.
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class _Refused(Exception):
    """A YAML shape no scenario has, found before validation: where (a 1-based line) and what."""

    def __init__(self, line: int | None, message: str) -> None:
        self.line, self.message = line, message


def _check_depth(text: str) -> None:
    """Refuse collections nested deeper than MAX_YAML_DEPTH, and more than MAX_YAML_VALUES written
    values (scalars and collections, aliases not yet expanded: _expanded_size counts those),
    reading the events without recursion and stopping at the first too many: a file of plain
    values is refused before a tree of them is composed."""
    try:
        _count_events(text, _LOADER)
    except yaml.YAMLError:  # libyaml's word on bad YAML may differ: PyYAML's is the one shown
        _count_events(text, yaml.SafeLoader)


def _count_events(text: str, loader: type) -> None:
    depth = values = 0
    for event in yaml.parse(text, Loader=loader):
        if isinstance(event, (yaml.ScalarEvent, yaml.CollectionStartEvent)):
            values += 1
            if values > MAX_YAML_VALUES:
                raise _Refused(
                    event.start_mark.line + 1 if event.start_mark else None,
                    f"more than {MAX_YAML_VALUES} values (scalars, lists and mappings); expected a "
                    "scenario (a few hundred)",
                )
        if isinstance(event, yaml.CollectionStartEvent):
            depth += 1
            if depth > MAX_YAML_DEPTH:
                raise _Refused(
                    event.start_mark.line + 1 if event.start_mark else None,
                    f"lists and mappings nested deeper than {MAX_YAML_DEPTH} levels; "
                    "expected a scenario (about 5 deep)",
                )
        elif isinstance(event, yaml.CollectionEndEvent):
            depth -= 1


def _construct(text: str, line: int | None = None) -> object:
    """yaml.safe_load; what PyYAML's constructors raise on a value they cannot make (ValueError
    for an int of 5,000 digits or 2020-13-45, KeyError for `!!bool maybe`, AttributeError for
    `!!timestamp 2020`) is _Refused, naming the value's line if known."""
    try:
        return yaml.load(text, Loader=_LOADER)  # noqa: S506 - a safe loader
    except yaml.YAMLError:
        raise
    except Exception as exc:
        reason = " ".join(str(exc).split())[:200] or type(exc).__name__
        raise _Refused(line, f"a value that cannot be read: {reason}") from None


def _unreadable_scalar(root: yaml.Node) -> _Refused | None:
    """The first scalar PyYAML's constructors cannot make, with its line and tag (a tree of
    bounded size and depth: _check_depth, _expanded_size)."""
    stack, seen = [root], set()
    while stack:
        node = stack.pop()
        if id(node) in seen:
            continue
        seen.add(id(node))
        if isinstance(node, yaml.ScalarNode):
            try:
                yaml.SafeLoader("").construct_object(node)
            except Exception:
                tag = node.tag.rsplit(":", 1)[-1]
                value = node.value if len(node.value) <= 40 else node.value[:40] + "..."
                return _Refused(node.start_mark.line + 1, f"{value!r} cannot be read as a YAML {tag}")
        stack.extend(reversed(_children(node)))
    return None


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.MappingNode):
        return [child for pair in node.value for child in pair]
    return list(node.value) if isinstance(node, yaml.SequenceNode) else []


def _expanded_size(node: yaml.Node, sizes: dict[int, int | None]) -> int:
    """How many values the node stands for once its aliases are expanded (memoised: linear time).
    Call only on a tree of bounded depth (_check_depth); a node that contains itself is refused."""
    if id(node) in sizes:
        size = sizes[id(node)]
        if size is None:  # still being counted: an alias to one of its own parents
            raise _Refused(node.start_mark.line + 1, "a YAML alias refers to a value that contains it")
        return size
    sizes[id(node)] = None
    size = 1 + sum(_expanded_size(child, sizes) for child in _children(node))
    sizes[id(node)] = size
    return size


def _key_lines(node: yaml.Node, path: tuple = (), lines: dict | None = None) -> dict[tuple, int]:
    """Map every key path in a composed YAML tree to its 1-based line; reject duplicate keys.
    Call only on a tree whose expanded size is bounded (_expanded_size); keys are scalars or
    _Refused is raised."""
    lines = {} if lines is None else lines
    lines.setdefault(path, node.start_mark.line + 1)
    if isinstance(node, yaml.MappingNode):
        seen = set()
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode):
                kind = "list" if isinstance(key_node, yaml.SequenceNode) else "mapping"
                raise _Refused(
                    key_node.start_mark.line + 1,
                    f"{format_path(path)}: a {kind} used as a key; expected a plain key (a name)",
                )
            key = key_node.value
            if key in seen:
                raise _DuplicateKey(path + (key,), key_node.start_mark.line + 1)
            seen.add(key)
            line = key_node.start_mark.line + 1
            lines[path + (key,)] = line
            if key_node.tag.endswith((":int", ":float", ":bool")):
                # pydantic names such a key by its value (1, not "1"): map that path too.
                lines.setdefault(path + (_construct(key, line),), line)
            _key_lines(value_node, path + (key,), lines)
    elif isinstance(node, yaml.SequenceNode):
        for index, item in enumerate(node.value):
            _key_lines(item, path + (index,), lines)
    return lines


class _DuplicateKey(Exception):
    def __init__(self, path: tuple, line: int) -> None:
        self.path, self.line = path, line


def _describe_yaml_error(exc: yaml.YAMLError, text: str, source: str) -> str:
    mark = getattr(exc, "problem_mark", None)
    if mark is not None:
        line: int | None = mark.line + 1
    elif isinstance(exc, yaml.reader.ReaderError):  # a character YAML forbids: at a position
        line = text[: exc.position].count("\n") + 1
    else:
        line = None
    problem = getattr(exc, "problem", None) or getattr(exc, "reason", None) or str(exc)
    problem = " ".join(str(problem).split())  # one line, whatever PyYAML put in its message
    return f"{source}:{line}: not valid YAML: {problem}" if line else f"{source}: not valid YAML: {problem}"


def parse_scenario(
    text: str, source: str = "<string>", checks: Sequence[ProblemFinder] = (), base_dir: Path | None = None
) -> Scenario:
    """Validate scenario YAML text; raise SeaterBenchError naming source, line, key and problem.

    `checks` are further problem finders a higher layer adds, such as the control layer's check
    that this CasADi build has the solver and accepts its options; they run after the built-in ones.
    The files its `extends:` names, and a world's map file, are read relative to `base_dir`
    (load_scenario: the file's folder; default: the current folder)."""
    return _validated(compose_text(text, source, base_dir), checks, base_dir)


def load_scenario(path: str | Path, checks: Sequence[ProblemFinder] = ()) -> Scenario:
    """Read and validate a scenario file, or one of its variants as `FILE:NAME` (see
    parse_scenario; compose.py)."""
    return _validated(compose_file(path), checks, split_variant(path)[0].parent)


# A scenario that passed its schema, and the function that runs the further checks on it.
Loaded = tuple[Scenario, Callable[[Sequence[ProblemFinder]], None]]


def load_in_two_steps(path: str | Path) -> Loaded:
    """load_scenario without `checks`, and a function that runs them later on the same file (a
    problem is the same one line as load_scenario's): a sweep refuses a file that fails its
    schema before it starts anything, and runs the solver checks (CasADi) once its pool boots."""
    composed = compose_file(path)
    scenario = _validated(composed, (), split_variant(path)[0].parent)

    def check(checks: Sequence[ProblemFinder]) -> None:
        from .named_axes import per_variant

        _report_problems(composed, scenario, [per_variant(check) for check in checks])

    return scenario, check


def compose_file(path: str | Path) -> Composed:
    """A scenario file (or its variant, `FILE:NAME`) merged over the files its `extends:` chain
    names (compose.py), each file checked as YAML (bounded, no duplicate keys) but the merged
    mapping not yet validated."""
    file, variant = split_variant(path)
    text = read_text(file, "scenario file")  # a regular file within the size cap
    return compose_text(text, str(file), file.parent, file, variant)


def scenario_variants(path: str | Path) -> list[str]:
    """The names of a scenario file's variants (`FILE:NAME` loads one), in the file's order."""
    file = split_variant(path)[0]
    return variant_names(_read_layer(read_text(file, "scenario file"), str(file)))


def compose_text(
    text: str,
    source: str = "<string>",
    base_dir: Path | None = None,
    path: Path | None = None,
    variant: str | None = None,
) -> Composed:
    """compose_file of YAML text (`path`: the file it was read from, if any)."""
    return compose(_read_layer(text, source), base_dir, _read_piece, MAX_YAML_VALUES, path, variant)


def composed_yaml(composed: Composed) -> str:
    """The merged mapping as one YAML file (what `validate --show` prints): loaded from the
    scenario file's folder it gives the same scenario. Top-level keys in the schema's order."""
    order = {name: index for index, name in enumerate(Scenario.model_fields)}
    data = dict(sorted(composed.data.items(), key=lambda item: order.get(item[0], len(order))))
    return yaml.dump(
        data, Dumper=_ShowDumper, sort_keys=False, allow_unicode=True, default_flow_style=None, width=100
    )


class _ShowDumper(yaml.SafeDumper):
    """SafeDumper writing text of several lines as a literal block (`|`), as a person would."""


def _text(dumper: yaml.SafeDumper, text: str) -> yaml.ScalarNode:
    style = "|" if "\n" in text else None
    return dumper.represent_scalar("tag:yaml.org,2002:str", text, style=style)


_ShowDumper.add_representer(str, _text)


def _read_piece(path: Path, source: str) -> Layer:
    try:
        text = read_text(path, "scenario file")
    except SeaterBenchError as exc:  # named as the chain shows it
        message = str(exc)
        raise SeaterBenchError(source + message.removeprefix(str(path))) from None
    return _read_layer(text, source)


def _read_layer(text: str, source: str) -> Layer:
    """One file's YAML, bounded and checked (depth, aliases, duplicate keys, unreadable values),
    as a Layer: its keys without the loader's directives, and the line of every key path."""
    try:
        _check_depth(text)
        node = yaml.compose(text, Loader=_LOADER)
        size = _expanded_size(node, {}) if node is not None else 0
        if size > MAX_YAML_VALUES:
            raise SeaterBenchError(
                f"{source}: expands to more than {MAX_YAML_VALUES} values through YAML aliases; "
                "expected a scenario of plain values"
            )
        lines = _key_lines(node) if node is not None else {}
        try:
            data = _construct(text)
        except _Refused as refused:  # name the value and its line, not just the file
            located = _unreadable_scalar(node) if node is not None else None
            raise (located or refused) from None
    except _DuplicateKey as dup:
        raise SeaterBenchError(f"{source}:{dup.line}: {format_path(dup.path)}: key given twice") from None
    except _Refused as refused:
        where = f"{source}:{refused.line}" if refused.line else source
        raise SeaterBenchError(f"{where}: {refused.message}") from None
    except yaml.YAMLError as exc:
        raise SeaterBenchError(_describe_yaml_error(exc, text, source)) from None
    if not isinstance(data, dict):
        raise SeaterBenchError(f"{source}: expected a mapping of scenario fields at the top level")
    directives = {key: data[key] for key in DIRECTIVES if key in data}
    if directives:
        data = {key: value for key, value in data.items() if key not in directives}
    return Layer(source, data, lines, size, directives)


def _validated(composed: Composed, checks: Sequence[ProblemFinder], base_dir: Path | None) -> Scenario:
    """The merged mapping validated, then checked by the finders; a problem is one line naming
    the file of the chain and the line its key came from."""
    try:
        scenario = Scenario.model_validate(composed.data)
    except ValidationError as exc:
        raise SeaterBenchError(_describe_validation_error(exc, composed)) from None
    from .config_problems import scenario_problems
    from .worlds import resolve_map_path

    if scenario.world is not None and base_dir is not None:
        scenario = scenario.model_copy(update={"world": resolve_map_path(scenario.world, base_dir)})
    _report_problems(composed, scenario, scenario_problems(checks))
    return scenario


def _report_problems(composed: Composed, scenario: Scenario, finders: Sequence[ProblemFinder]) -> None:
    for find_problems in finders:
        problems = find_problems(scenario)
        if problems:
            path, message = problems[0]
            raise SeaterBenchError(f"{composed.where(path)}: {format_path(path)}: {message}")


# The command-line options that stand for a scenario field, by the field's name.
_RUN_OPTIONS = {"dt_s": "--dt", "horizon": "--horizon", "seeds": "--seed"}


def checked_run_spec(
    scenario: Scenario,
    dt_s: float | None = None,
    horizon: int | None = None,
    target_index: int = 0,
    seed: int | None = None,
    world: int | None = None,
) -> RunSpec:
    """spec.first_run_spec with dt, N and seed given outside the file (command-line options)
    checked first by the same schema fields and size checks as the file's own values; a problem
    is one line naming the option and the field: `--dt: dt_s: what was expected`. `world`: the run
    is on that world of the scenario's world section (default: world 0)."""
    from .config_problems import budget_problems, size_problems
    from .spec import first_run_spec, run_spec

    if world is not None and scenario.world is None:
        raise SeaterBenchError("--world: the scenario has no world section; expected one (docs/worlds.md)")
    if world is not None and world < 0:
        raise SeaterBenchError(f"--world: expected a world index >= 0, got {world}")
    first = scenario.grid.all_cases()[0]
    try:
        case = Case(
            dt_s=first.dt_s if dt_s is None else dt_s, horizon=first.horizon if horizon is None else horizon
        )
        if seed is not None:
            Noise(seeds=[seed])
    except ValidationError as exc:
        error = max(exc.errors(), key=lambda e: len(e["loc"]))  # of a union, the deepest branch
        field = next(str(p) for p in reversed(error["loc"]) if p in _RUN_OPTIONS)
        message = error["msg"].removeprefix("Value error, ")
        raise SeaterBenchError(
            f"{_RUN_OPTIONS[field]}: {field}: {message}, got {_shown(error['input'])}"
        ) from None
    one_case = scenario.model_copy(update={"grid": Grid(cases=[case])})
    for path, message in size_problems(one_case):
        if path == ("stop", "max_time_s"):
            raise SeaterBenchError(f"--dt: dt_s: {message}")
    for path, message in budget_problems(one_case):  # the run's own dt and N, within the budget
        raise SeaterBenchError(f"--dt/--horizon: {format_path(path)}: {message}")
    spec = first_run_spec(scenario, dt_s, horizon, target_index, seed)
    if world is None:
        return spec
    return run_spec(scenario, spec.dt_s, spec.horizon, target_index, spec.seed, world=world)


def _describe_validation_error(exc: ValidationError, composed: Composed) -> str:
    # Of a union's alternatives, the one that got deepest into the input says most; of those as
    # deep, one that took the input's type (a range's "low is above high", not "a valid list").
    errors = exc.errors()
    error = max(errors, key=lambda e: (len(_yaml_path(e["loc"])), not e["type"].endswith("_type")))
    loc = error["loc"]
    if error["type"] == "extra_forbidden":
        path = _yaml_path(loc[:-1]) + (loc[-1],)
        message = f"unknown key (allowed here: {', '.join(_allowed_keys(path[:-1]))})"
    elif error["type"] == "missing":
        path, message = _yaml_path(loc), "required key is missing"
    else:
        path, message = _yaml_path(loc), error["msg"].removeprefix("Value error, ")
        if "input" in error and not isinstance(error["input"], dict):
            message += f", got {_shown(error['input'])}"
    chosen = _yaml_path(error["loc"])
    others = {p for e in errors if (p := _yaml_path(e["loc"])) != chosen[: len(p)]}
    more = f" (and problems at {len(others)} other key(s))" if others else ""
    return f"{composed.where(path)}: {format_path(path)}: {message}{more}"


def _shown(value: object, most: int = 100) -> str:
    # A value as a message quotes it: its repr, cut short (a 10 MB string stays one short line).
    text = repr(value)
    return text if len(text) <= most else text[:most] + "..."


def _yaml_path(loc: tuple) -> tuple:
    # pydantic puts union branch names ("list[...]", "int") into loc; keep only the YAML key path
    # (and the block name after `controllers` or `vehicles`, a key of the file's own).
    return tuple(
        p
        for i, p in enumerate(loc)
        if isinstance(p, int) or p in _FIELD_NAMES or (i == 1 and loc[0] in NAMED_SECTIONS and p != "[key]")
    )


def _nested_models(annotation: object) -> list[type[BaseModel]]:
    """The pydantic models an annotation refers to, however deeply wrapped (list[X], X | None, ...)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    return [model for argument in typing.get_args(annotation) for model in _nested_models(argument)]


def all_models(model: type[BaseModel] = Scenario, seen: dict | None = None) -> dict[str, type[BaseModel]]:
    """Every pydantic model a scenario is made of (`model` and those its fields nest), by name."""
    seen = {} if seen is None else seen
    if model.__name__ not in seen:
        seen[model.__name__] = model
        for field in model.model_fields.values():
            for nested in _nested_models(field.annotation):
                all_models(nested, seen)
    return seen


_FIELD_NAMES = {name for model in all_models().values() for name in model.model_fields}


def _allowed_keys(parent: tuple) -> list[str]:
    model: type[BaseModel] = Scenario
    for part in parent:
        if isinstance(part, int) or part not in model.model_fields:  # a list index, a block's name
            continue
        candidates = _nested_models(model.model_fields[part].annotation)
        if not candidates:
            return []
        model = candidates[0]
    # At the top level, the loader's own directives too (a misspelt `extend:` lands here).
    return sorted([*model.model_fields, *(DIRECTIVES if not parent else ())])
