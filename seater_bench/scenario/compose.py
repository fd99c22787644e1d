"""Scenario files that compose: `extends:` deep-merges other YAML files (pieces) under a file's own
keys, and each merged key remembers the file and line it came from.

An error therefore names the piece where a bad key was written.

Merge rules (docs/scenarios.md#pieces-extends): mappings merge key by key, the later file winning; a list
or any other value replaces what it overrides, whole. `extends: [a.yaml, b.yaml]` applies a, then b,
then the file's own keys; each piece may extend others. The chain is walked depth first and a file
reached twice (two pieces that extend the same one) is applied once, at its first place, so every
file lies over all the files it extends. Paths are relative to the file that names them and must
stay inside the tree of the scenario file (its folder, or the folder its `extends_root:` names).

Variants (docs/scenarios.md#variants): a scenario file's `variants:` maps names to studies that
differ from the file's own in a few keys. `FILE:NAME` is the file's merged mapping, less the
variant's `remove:` key paths, with the variant's pieces (`extends:`, each file still applied once)
and then its own keys over it (a study with a controller axis removes the file's `controller`).
`FILE` alone is the file without its variants.

This module knows nothing of YAML: loading.py reads each file into a Layer (the checks of a file of
its own) and hands the reader in.
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import SeaterBenchError
from ..files import checked_file

# Directives of the loader, not scenario keys: removed from each file before the merge.
EXTENDS, EXTENDS_ROOT, VARIANTS, REMOVE = "extends", "extends_root", "variants", "remove"
DIRECTIVES = (EXTENDS, EXTENDS_ROOT, VARIANTS)
# `configs/table1.yaml:fast`: the variant `fast` of configs/table1.yaml.
_VARIANT_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")
_WITH_VARIANT = re.compile(rf"(?P<file>.+\.ya?ml):(?P<variant>{_VARIANT_NAME.pattern})")
# Distinct files in one chain, the scenario file included: a real chain has a handful.
MAX_EXTENDS_FILES = 32


@dataclass(frozen=True)
class Layer:
    """One file of a chain: the name messages give it, its keys (the directives removed), the
    1-based line of every key path, how many values it expands to, and its directives' values."""

    source: str
    data: dict
    lines: dict[tuple, int]
    size: int
    directives: dict = field(default_factory=dict)


# Reads the file at `path` (shown as `source` in messages) into a Layer, or raises SeaterBenchError.
LayerReader = Callable[[Path, str], Layer]


@dataclass(frozen=True)
class Composed:
    """The merged mapping of a chain and the layers it came from, lowest first (the scenario
    file last)."""

    data: dict
    layers: tuple[Layer, ...]

    @property
    def top(self) -> Layer:
        return self.layers[-1]

    def origin(self, path: tuple) -> tuple[str, int | None]:
        """The file and line a key path of the merged mapping came from; a path the mapping
        does not have (a missing key) is placed at the nearest parent it has."""
        best: tuple[str, int | None] = (self.top.source, self.top.lines.get(()))
        # Each layer's value at the path so far, highest first; only those the merge kept.
        candidates: list[tuple[Layer, object]] = [(layer, layer.data) for layer in reversed(self.layers)]
        for depth, part in enumerate(path):
            kept: list[tuple[Layer, object]] = []
            for layer, node in candidates:
                child = _child(node, part)
                if child is _ABSENT:
                    continue
                if kept and not isinstance(child, dict):
                    break  # replaced by the mapping above it, and so is everything below it
                kept.append((layer, child))
                if not isinstance(child, dict):
                    break  # the highest value is not a mapping: it replaced all below, whole
            if not kept:
                break
            candidates = kept
            owner = kept[0][0]
            line = owner.lines.get(path[: depth + 1])
            if line is not None:
                best = (owner.source, line)
        return best

    def where(self, path: tuple) -> str:
        """`file:line` of a key path (origin), and the scenario file when the key is in a piece."""
        source, line = self.origin(path)
        where = f"{source}:{line}" if line else source
        return where if source == self.top.source else f"{where} (via {self.top.source})"


_ABSENT = object()


def _child(node: object, part: object) -> object:
    if isinstance(node, dict):
        return node.get(part, _ABSENT) if _hashable(part) else _ABSENT
    if isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
        return node[part]
    return _ABSENT


def _hashable(value: object) -> bool:
    try:
        hash(value)
    except TypeError:
        return False
    return True


def format_path(path: tuple) -> str:
    """A key path as a config names it: grid.cases[0].dt_s."""
    text = ""
    for part in path:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else str(part))
    return text or "(top level)"


def deep_merge(low: Mapping, high: Mapping) -> dict:
    """`high` over `low`: mappings merge key by key, anything else in `high` replaces, whole.
    Neither is changed; the result shares their unchanged values."""
    merged = dict(low)
    for key, value in high.items():
        below = merged.get(key, _ABSENT)
        merged[key] = (
            deep_merge(below, value) if isinstance(value, dict) and isinstance(below, dict) else value
        )
    return merged


def split_variant(path: str | Path) -> tuple[Path, str | None]:
    """`FILE:NAME` as (FILE, NAME); any other path (an existing file whatever its name) as
    (path, None)."""
    match = _WITH_VARIANT.fullmatch(str(path))
    if match is None or _exists(Path(path)):
        return Path(path), None
    return Path(match["file"]), match["variant"]


def _exists(path: Path) -> bool:
    try:
        return path.exists()
    except (OSError, ValueError):  # a name too long, or with a NUL byte: reading it says so
        return False


def variant_names(top: Layer) -> list[str]:
    """The names of a scenario file's variants (SeaterBenchError for a `variants:` that is no
    mapping of names to mappings)."""
    variants = top.directives.get(VARIANTS)
    if variants is None:
        return []
    if not isinstance(variants, dict) or not variants:
        raise SeaterBenchError(
            f"{_at(top, (VARIANTS,))}: {VARIANTS}: expected a mapping of variant names to the keys "
            f"each one changes, got {_shown(variants)}"
        )
    for name, keys in variants.items():
        if not isinstance(name, str) or not _VARIANT_NAME.fullmatch(name):
            raise SeaterBenchError(
                f"{_at(top, (VARIANTS, name))}: {VARIANTS}: {_shown(name)}: expected a name of letters, "
                "digits, '-', '_' and '.' (up to 64, a letter or digit first)"
            )
        if not isinstance(keys, dict):
            raise SeaterBenchError(
                f"{_at(top, (VARIANTS, name))}: {VARIANTS}.{name}: expected a mapping of scenario keys, "
                f"got {_shown(keys)}"
            )
    return list(variants)


def compose(
    top: Layer,
    base_dir: Path | None,
    read: LayerReader,
    max_values: int,
    top_path: Path | None = None,
    variant: str | None = None,
) -> Composed:
    """The scenario file `top` merged over every file its `extends:` chain names, and, for a
    `variant`, that variant over it. Its names are relative to `base_dir` (the file's folder;
    None: the current folder), and `top_path` is the file itself (None: text that is no file).
    SeaterBenchError, one line naming the file and line, for a bad chain or an unknown variant.
    A file without directives touches no other file."""
    names = variant_names(top)
    if variant is not None and variant not in names:
        known = f"its variants: {', '.join(names)}" if names else "it has no `variants:`"
        raise SeaterBenchError(f"{top.source}: no variant {variant!r} ({known})")
    if not top.directives:
        return Composed(top.data, (top,))
    base_dir = Path.cwd() if base_dir is None else base_dir
    chain = _Chain(read, _tree_root(top, base_dir), top.source)
    stack = [(top_path.resolve() if top_path else None, top.source)]
    chain.visit(top, base_dir, stack)
    own = _variant_layer(top, variant) if variant is not None else None
    base_files = len(chain.order)
    if own is not None:
        chain.visit(own, base_dir, stack)
    if len(chain.order) == 1:
        return Composed(top.data, (top,))
    if sum(layer.size for layer in chain.order) > max_values:
        raise SeaterBenchError(
            f"{top.source}: its extends chain expands to more than {max_values} values; "
            "expected a scenario of plain values"
        )
    data: dict = {}
    for index, layer in enumerate(chain.order):
        if index == base_files and own is not None:  # the file's scenario: what the variant removes
            for entry, key_path in _removals(own):
                data = _without(data, key_path, own, entry)
        data = deep_merge(data, layer.data)
    return Composed(data, tuple(chain.order))


def _variant_layer(top: Layer, name: str) -> Layer:
    """A variant of the scenario file as a layer of its own: its keys, their lines in the file,
    and its `extends:` and `remove:` as directives."""
    keys = top.directives[VARIANTS][name]
    prefix = (VARIANTS, name)
    lines = {path[2:]: line for path, line in top.lines.items() if path[:2] == prefix}
    directives = {key: keys[key] for key in (EXTENDS, REMOVE) if key in keys}
    for key in (EXTENDS_ROOT, VARIANTS):
        if key in keys:
            raise SeaterBenchError(
                f"{_at(top, (*prefix, key))}: {VARIANTS}.{name}.{key}: only the scenario file's top "
                "level may set it"
            )
    data = {key: value for key, value in keys.items() if key not in directives}
    return Layer(top.source, data, lines, 0, directives)


def _removals(layer: Layer) -> Iterator[tuple[int | None, str]]:
    """The key paths a variant's `remove:` takes out, with their index (None: a single one)."""
    return _strings(layer, REMOVE, "a dotted key path")


def _without(data: dict, dotted: str, layer: Layer, index: int | None) -> dict:
    """`data` without the key at a dotted path (the others shared, not copied)."""

    def drop(node: dict, parts: list[str]) -> dict:
        head, rest = parts[0], parts[1:]
        if head not in node or (rest and not isinstance(node[head], dict)):
            where = _at(layer, (REMOVE,) if index is None else (REMOVE, index))
            raise SeaterBenchError(
                f"{where}: {REMOVE}: {_printable(dotted)}: no such key in the merged scenario; "
                "expected a key the file or its pieces give"
            )
        if not rest:
            return {key: value for key, value in node.items() if key != head}
        return {**node, head: drop(node[head], rest)}

    return drop(data, dotted.split("."))


def _tree_root(top: Layer, base_dir: Path) -> Path:
    """The folder every file of the chain must lie in: the scenario file's, or its extends_root."""
    if EXTENDS_ROOT not in top.directives:
        return base_dir.resolve()
    value = top.directives[EXTENDS_ROOT]
    if not isinstance(value, str) or not value.strip():
        raise SeaterBenchError(
            f"{_at(top, (EXTENDS_ROOT,))}: {EXTENDS_ROOT}: expected a folder (relative to this file), "
            f"got {_shown(value)}"
        )
    try:
        return (base_dir / value).resolve()
    except (OSError, ValueError) as exc:  # a name too long, or with a NUL byte
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise SeaterBenchError(
            f"{_at(top, (EXTENDS_ROOT,))}: {EXTENDS_ROOT}: {_printable(value)}: not a folder name this "
            f"system can open ({reason})"
        ) from None


class _Chain:
    """The depth-first walk of a chain: each file read once, kept in the order the merge applies
    them (every file after the files it extends)."""

    def __init__(self, read: LayerReader, root: Path, top_source: str) -> None:
        self.read, self.root, self.top_source = read, root, top_source
        self.order: list[Layer] = []
        self.seen: set[Path] = set()

    def visit(self, layer: Layer, folder: Path, stack: list[tuple[Path | None, str]]) -> None:
        """Visit what `layer` (in `folder`) extends, then the layer; `stack`: the files being
        visited, resolved and as shown, the scenario file first and this one last."""
        for index, entry in _entries(layer):
            where = _at(layer, (EXTENDS,) if index is None else (EXTENDS, index))
            named = f"{where}: {EXTENDS}: {_printable(entry)}"  # how each problem below begins
            path, shown = folder / entry, _printable(os.path.normpath(Path(layer.source).parent / entry))
            try:
                resolved, exists = path.resolve(), path.exists()
            except (OSError, ValueError) as exc:  # a name too long, or with a NUL byte
                reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
                raise SeaterBenchError(f"{named}: not a file name this system can open ({reason})") from None
            if not _inside(resolved, self.root):
                raise SeaterBenchError(
                    f"{named}: outside {self.root}, the folder of {self.top_source}; expected a file "
                    f"inside it (or `{EXTENDS_ROOT}:` in {self.top_source}, naming a folder that holds both)"
                )
            if resolved in [on_stack for on_stack, _ in stack]:
                names = " -> ".join([source for _, source in stack] + [shown])
                raise SeaterBenchError(f"{named}: a cycle: {names}")
            if resolved in self.seen:
                continue  # applied once, at its first place
            if len(self.seen) + 1 >= MAX_EXTENDS_FILES:
                raise SeaterBenchError(
                    f"{where}: {EXTENDS}: more than {MAX_EXTENDS_FILES} files in the chain; "
                    "expected a few pieces"
                )
            if not exists:
                raise SeaterBenchError(f"{named}: no such file (looked for {shown})")
            try:
                checked_file(path, "scenario file")
            except SeaterBenchError as exc:  # its message begins with the path: say where it is named
                raise SeaterBenchError(f"{named}: {str(exc).removeprefix(f'{path}: ')}") from None
            piece = self.read(path, shown)
            if EXTENDS_ROOT in piece.directives:
                raise SeaterBenchError(
                    f"{_at(piece, (EXTENDS_ROOT,))}: {EXTENDS_ROOT}: only the scenario file may set it, "
                    f"not a piece it extends ({layer.source} extends this one)"
                )
            if VARIANTS in piece.directives:
                raise SeaterBenchError(
                    f"{_at(piece, (VARIANTS,))}: {VARIANTS}: only the scenario file may have them, "
                    f"not a piece it extends ({layer.source} extends this one)"
                )
            self.seen.add(resolved)
            self.visit(piece, path.parent, [*stack, (resolved, shown)])
        self.order.append(layer)


def _entries(layer: Layer) -> Iterator[tuple[int | None, str]]:
    """The file names of a layer's extends, with their index (None: a single name)."""
    return _strings(layer, EXTENDS, "a file name")


def _strings(layer: Layer, directive: str, one: str) -> Iterator[tuple[int | None, str]]:
    """A directive's strings (`one`, or a list of them), each with its index (None: a single
    string); SeaterBenchError naming the line of anything else."""
    if directive not in layer.directives:
        return
    value = layer.directives[directive]
    if isinstance(value, str):
        items: list[tuple[int | None, object]] = [(None, value)]
    elif isinstance(value, list):
        items = list(enumerate(value))
    else:
        raise SeaterBenchError(
            f"{_at(layer, (directive,))}: {directive}: expected {one} or a list of them, got {_shown(value)}"
        )
    for index, item in items:
        if not isinstance(item, str) or not item.strip():
            key = f"{directive}[{index}]" if index is not None else directive
            where = _at(layer, (directive, index) if index is not None else (directive,))
            raise SeaterBenchError(f"{where}: {key}: expected {one}, got {_shown(item)}")
        yield index, item


def _inside(path: Path, root: Path) -> bool:
    return path == root or root in path.parents


def _at(layer: Layer, path: tuple) -> str:
    for end in range(len(path), -1, -1):
        if path[:end] in layer.lines:
            return f"{layer.source}:{layer.lines[path[:end]]}"
    return layer.source


def _printable(name: str) -> str:
    """A file name as a one-line message shows it: itself if printable and short, else quoted."""
    return name if name.isprintable() and len(name) <= 200 else _shown(name)


def _shown(value: object, most: int = 100) -> str:
    text = repr(value)
    return text if len(text) <= most else text[:most] + "..."
