"""Find a plugin controller's factory (`module:Factory` or an entry point of the group
`seater_bench.controllers`) and the version its run ids hash.

Checked when the scenario is validated, so a bad path is one line and exit 2 before any run:
the module must import, the attribute exist and be callable, and Factory(options) return an
object with the controller interface's `start` and `compute` (seater_bench/control/interface.py).
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import importlib.metadata
import importlib.util
from collections.abc import Callable
from pathlib import Path

ENTRY_POINT_GROUP = "seater_bench.controllers"


def _entry_point(name: str) -> importlib.metadata.EntryPoint | None:
    found = importlib.metadata.entry_points(group=ENTRY_POINT_GROUP).select(name=name)
    return next(iter(found), None)


def _version_label(module: object) -> str:
    """The plugin's distribution and version, else its module's __version__, else its name."""
    top = getattr(module, "__name__", "").split(".")[0]
    for dist in importlib.metadata.packages_distributions().get(top, []):
        try:
            return f"{dist} {importlib.metadata.version(dist)}"
        except importlib.metadata.PackageNotFoundError:
            continue
    version = getattr(module, "__version__", None)
    return f"{top} {version}" if isinstance(version, str) else top


def source_hash(module_name: str) -> str:
    """sha256 (16 hex digits) over the Python sources of the top-level package that holds
    `module_name` (or of its one file): an edited plugin is a new run, even under the same
    version (an editable install). "unhashed" if its sources cannot be found."""
    spec = importlib.util.find_spec(module_name.split(".")[0])
    if spec is None:
        return "unhashed"
    if spec.submodule_search_locations:
        roots = [Path(folder) for folder in spec.submodule_search_locations]
        files = sorted((root, path) for root in roots for path in root.rglob("*.py"))
    elif spec.origin and Path(spec.origin).is_file():
        files = [(Path(spec.origin).parent, Path(spec.origin))]
    else:
        return "unhashed"
    digest = hashlib.sha256()
    for root, path in files:
        try:
            digest.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
        except OSError:
            return "unhashed"
    return digest.hexdigest()[:16]


def _module_version(module: object) -> str:
    """What a plugin's run ids hash: its version label and the hash of its sources."""
    return f"{_version_label(module)} sha256 {source_hash(getattr(module, '__name__', ''))}"


def load_factory(path: str) -> tuple[Callable[..., object], str]:
    """The factory named by `path` and its version; ValueError (one line) if there is none."""
    if ":" not in path:
        entry = _entry_point(path)
        if entry is None:
            raise ValueError(
                f"plugin {path!r}: no entry point of that name in group {ENTRY_POINT_GROUP} "
                "(expected one, or module:Factory)"
            )
        try:
            factory = entry.load()
        except Exception as exc:  # the user's code: any failure is the plugin's
            raise ValueError(
                f"plugin {path!r}: entry point does not load ({type(exc).__name__}: {exc})"
            ) from None
        label = f"{entry.dist.name} {entry.dist.version}" if entry.dist else entry.module
        version = f"{label} sha256 {source_hash(entry.module)}"
    else:
        module_name, _, attribute = path.partition(":")
        try:
            module = importlib.import_module(module_name)
        except Exception as exc:
            raise ValueError(
                f"plugin {path!r}: module {module_name!r} does not import ({type(exc).__name__})"
            ) from None
        factory = module
        for part in attribute.split("."):
            if not part or not hasattr(factory, part):
                raise ValueError(f"plugin {path!r}: module {module_name!r} has no attribute {attribute!r}")
            factory = getattr(factory, part)
        version = _module_version(module)
    if not callable(factory):
        raise ValueError(f"plugin {path!r}: {type(factory).__name__} is not callable (expected a factory)")
    return factory, version


def check_controller(controller: object, path: str) -> object:
    """`controller` if it has the interface's start and compute; else ValueError."""
    if not all(callable(getattr(controller, name, None)) for name in ("start", "compute")):
        raise ValueError(
            f"plugin {path!r}: the factory returned {type(controller).__name__}, "
            "expected a controller with start(spec) and compute(observation, state)"
        )
    return controller


@functools.cache
def _resolved(path: str, options: tuple) -> str:
    factory, version = load_factory(path)
    try:
        controller = factory(dict(options))
    except Exception as exc:
        raise ValueError(f"plugin {path!r}: the factory failed ({type(exc).__name__}: {exc})") from None
    check_controller(controller, path)
    return version


def resolve_plugin(path: str, options: dict) -> str:
    """The version of the plugin at `path`, once it is known to build a controller from `options`."""
    try:
        key = tuple(sorted(options.items()))
        hash(key)
    except TypeError:
        raise ValueError("options: expected a mapping of option names to plain values") from None
    return _resolved(path, key)
