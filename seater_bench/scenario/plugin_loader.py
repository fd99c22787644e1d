"""Find a plugin controller's factory (`module:Factory` or an entry point of the group
`seater_bench.controllers`) and the version its run ids hash.

Checked when the scenario is validated, so a bad path is one line and exit 2 before any run:
the module must import, the attribute exist and be callable, and Factory(options) return an
object with the controller interface's `start` and `compute` (seater_bench/control/interface.py).

A plugin is untrusted code: validation (resolve_plugin) loads it in a child process of its own
session, bounded by PLUGIN_LOAD_TIMEOUT_S, and only its version comes back; this process never
imports it. Whatever the plugin does there (raise anything, exit, crash, hang, fork) is one
ValueError line, and every process it started is killed with the child. Runs load it in a
sweep's worker (control/kinds.py), which records any failure as that run's.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import importlib.metadata
import importlib.util
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

# How long loading a plugin to validate it may take (its import and one factory call), in
# seconds; the environment variable SEATER_BENCH_PLUGIN_LOAD_TIMEOUT_S sets another bound.
PLUGIN_LOAD_TIMEOUT_S = 10.0
TIMEOUT_VARIABLE = "SEATER_BENCH_PLUGIN_LOAD_TIMEOUT_S"

ENTRY_POINT_GROUP = "seater_bench.controllers"


def _entry_point(name: str) -> importlib.metadata.EntryPoint | None:
    found = importlib.metadata.entry_points(group=ENTRY_POINT_GROUP).select(name=name)
    return next(iter(found), None)


def plugin_target(path: str) -> str:
    """The `module:Factory` a plugin path names: itself, or the target of the entry point of
    that name (read from the installed metadata; nothing is imported)."""
    if ":" in path:
        return path
    entry = _entry_point(path)
    return entry.value if entry is not None else path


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
        except BaseException as exc:  # noqa: BLE001 - the user's code: any failure is the plugin's
            raise ValueError(
                f"plugin {path!r}: entry point does not load ({type(exc).__name__}: {exc})"
            ) from None
        label = f"{entry.dist.name} {entry.dist.version}" if entry.dist else entry.module
        version = f"{label} sha256 {source_hash(entry.module)}"
    else:
        module_name, _, attribute = path.partition(":")
        try:
            module = importlib.import_module(module_name)
        except BaseException as exc:  # noqa: BLE001 - sys.exit or an exception class of its own too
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


def _resolve_here(path: str, options: tuple) -> str:
    """The plugin's version, once it is known to build a controller (in this process)."""
    factory, version = load_factory(path)
    try:
        controller = factory(dict(options))
    except BaseException as exc:  # noqa: BLE001 - the user's code
        detail = str(exc).splitlines()[0] if str(exc) else ""
        raise ValueError(
            f"plugin {path!r}: the factory failed ({type(exc).__name__}{': ' + detail if detail else ''})"
        ) from None
    check_controller(controller, path)
    return version


def load_timeout_s() -> float:
    """PLUGIN_LOAD_TIMEOUT_S, or the environment's SEATER_BENCH_PLUGIN_LOAD_TIMEOUT_S if it is a
    number of seconds in (0, 3600]."""
    try:
        value = float(os.environ.get(TIMEOUT_VARIABLE, ""))
    except ValueError:
        return PLUGIN_LOAD_TIMEOUT_S
    return value if math.isfinite(value) and 0 < value <= 3600 else PLUGIN_LOAD_TIMEOUT_S


def _child_main() -> None:
    """The child of _resolve_in_child: read the request (path, options, sys.path) from stdin,
    write {"version"} or {"error"} as JSON to the answer file, and leave at once."""
    request = json.loads(sys.stdin.read())
    sys.path[:] = request["sys_path"]
    try:
        answer = {"version": _resolve_here(request["path"], tuple(map(tuple, request["options"])))}
    except ValueError as exc:
        answer = {"error": str(exc).splitlines()[0] if str(exc) else type(exc).__name__}
    except BaseException as exc:  # noqa: BLE001 - whatever the plugin raised
        answer = {"error": f"plugin {request['path']!r}: loading it raised {type(exc).__name__}"}
    try:
        Path(request["answer"]).write_text(json.dumps(answer))
    finally:
        os._exit(0)  # no atexit handler or thread of the plugin's runs or waits


def _resolve_in_child(path: str, options: tuple) -> str:
    timeout = load_timeout_s()
    with tempfile.TemporaryDirectory(prefix="seater-plugin-") as folder:
        answer = Path(folder, "answer.json")
        request = {"path": path, "options": list(options), "sys_path": sys.path, "answer": str(answer)}
        child = subprocess.Popen(
            [
                sys.executable,
                "-c",
                "from seater_bench.scenario.plugin_loader import _child_main; _child_main()",
            ],
            stdin=subprocess.PIPE,
            stdout=subprocess.DEVNULL,  # what the plugin prints is not ours to show
            stderr=subprocess.DEVNULL,
            start_new_session=True,  # its own process group: killed with whatever it started
            env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},  # finds seater_bench as we do
        )
        try:
            assert child.stdin is not None
            try:
                child.stdin.write(json.dumps(request).encode())
                child.stdin.close()
            except BrokenPipeError:
                pass  # gone already: its exit status says how
            code = child.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            code = None
        finally:
            try:
                os.killpg(child.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
            child.wait()
        try:
            reply = json.loads(answer.read_text())
        except (OSError, ValueError):
            reply = None
    if isinstance(reply, dict) and isinstance(reply.get("version"), str):
        return reply["version"]
    if isinstance(reply, dict) and isinstance(reply.get("error"), str):
        raise ValueError(reply["error"])
    if code is None:
        raise ValueError(
            f"plugin {path!r}: loading it (import and factory) took more than {timeout:g} s "
            f"(bounded by {TIMEOUT_VARIABLE})"
        )
    how = f"exited with code {code}" if code >= 0 else f"was killed by signal {-code}"
    if code < 0 and -code in signal.valid_signals():
        how = f"was killed by {signal.Signals(-code).name}"
    raise ValueError(f"plugin {path!r}: the process loading it {how} before it answered")


@functools.cache
def _resolved(path: str, options: tuple) -> str:
    return _resolve_in_child(path, options)


def resolve_plugin(path: str, options: dict) -> str:
    """The version of the plugin at `path`, once it is known to build a controller from `options`."""
    try:
        key = tuple(sorted(options.items()))
        hash(key)
    except TypeError:
        raise ValueError("options: expected a mapping of option names to plain values") from None
    return _resolved(path, key)
