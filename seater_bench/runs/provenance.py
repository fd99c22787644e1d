"""What every process computing results must share with the one that stores them: the
seater-bench version and a hash of the code that decides results (a Dask worker may run another
install than its client)."""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import subprocess
from collections.abc import Callable
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, ParamSpec, TypeVar

from ..architecture import PACKAGE_DIR, c_sources, import_graph, module_files, reachable
from ..control.codegen import cache_dir
from ..errors import SeaterBenchError
from ..files import atomic_write

if TYPE_CHECKING:  # the optional `dask` extra
    import distributed

_P = ParamSpec("_P")
_T = TypeVar("_T")

# Where a run executes: a sweep's worker (runs.sweep.execute) and, for ROS runs, the node
# processes (ros.nodes). Every module they can import, and every C file compiled into a
# controller, can change a result: the code hash covers all of them (see result_sources).
RUN_ENTRY_MODULES = ("runs.sweep", "ros.nodes")
# The packages whose versions can change a result or a timing (recorded in every manifest).
SOLVER_STACK = ("casadi", "numpy", "scipy", "pandas", "pydantic", "mujoco", "daqp", "dask", "distributed")


@functools.cache
def result_sources() -> tuple[Path, ...]:
    """The files whose content decides results: the modules reachable from RUN_ENTRY_MODULES in
    the import graph (with the packages that hold them) and the package's C sources and headers.

    Parsing every module for the graph takes half a second of each sweep's start-up, so the
    modules' names are kept in the cache folder under a hash of every module's path and content:
    any edit is a new key."""
    modules = module_files()
    digest = hashlib.sha256()
    for name, path in modules.items():
        digest.update(name.encode() + b"\0" + path.read_bytes() + b"\0")
    cached = cache_dir() / "code-hash" / f"{digest.hexdigest()[:32]}.json"
    try:
        names = json.loads(cached.read_text(encoding="utf-8"))
        if not (isinstance(names, list) and all(isinstance(name, str) for name in names)):
            raise ValueError("not a list of module names")
    except (OSError, ValueError, RecursionError):
        names = _reached_modules(modules)
        with contextlib.suppress(OSError):  # only a cache
            cached.parent.mkdir(parents=True, exist_ok=True)
            atomic_write(cached, lambda handle: handle.write(json.dumps(names).encode()))
    return tuple(sorted({modules[name] for name in names if name in modules} | set(c_sources())))


def _reached_modules(modules: dict[str, Path]) -> list[str]:
    """The modules reachable from RUN_ENTRY_MODULES, and the packages that hold them (importing
    a.b.c runs a/__init__.py and a/b/__init__.py first)."""
    names = reachable(import_graph(), RUN_ENTRY_MODULES)
    packages = {name.rsplit(".", depth)[0] for name in names for depth in range(1, name.count(".") + 1)}
    return sorted(name for name in names | packages if name in modules)


@functools.cache
def code_hash() -> str:
    """The first 16 hex digits of a SHA-256 over result_sources (path and content), as installed here."""
    digest = hashlib.sha256()
    for path in result_sources():
        digest.update(path.relative_to(PACKAGE_DIR).as_posix().encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def fingerprint() -> dict[str, str]:
    """This process's seater-bench version and code hash."""
    from .. import __version__  # here, not at import: the package sets it after importing us

    return {"version": __version__, "code_hash": code_hash()}


def describe(info: dict[str, str]) -> str:
    return f"seater-bench {info['version']} (code hash {info['code_hash']})"


def mismatch(worker: str, theirs: dict[str, str], ours: dict[str, str]) -> str:
    return (
        f"Dask worker {worker} runs {describe(theirs)}, this client {describe(ours)}: "
        "install the same seater-bench on every worker and on the client"
    )


def check_workers(client: distributed.Client) -> None:
    """Ask every worker connected to a Dask `client` for its fingerprint; raise SeaterBenchError
    (one line: the worker, both versions and both hashes) at the first that differs from ours."""
    ours = fingerprint()
    # on_error="return": a worker without seater-bench (or too old to have this module) cannot
    # even load the function; its exception comes back instead of being raised here.
    answers = client.run(fingerprint, on_error="return")
    for worker, theirs in sorted(answers.items()):
        if isinstance(theirs, BaseException):
            # Dask wraps an error it met loading the function (e.g. a SyntaxError) in an Exception.
            detail = str(theirs) if type(theirs) is Exception else f"{type(theirs).__name__}: {theirs}"
            raise SeaterBenchError(
                f"Dask worker {worker} cannot report its seater-bench version and code hash "
                f"({detail}); this client runs {describe(ours)}: "
                "install the same seater-bench on every worker"
            )
        if theirs != ours:
            raise SeaterBenchError(mismatch(worker, theirs, ours))


def checked(expected: dict[str, str], fn: Callable[_P, _T], *args: _P.args, **kwargs: _P.kwargs) -> _T:
    """In a Dask worker: run fn(*args, **kwargs) only if this process has the `expected`
    fingerprint. A worker that joins after the client checked the cluster is caught by the first
    task it is given (that run is recorded as an error, and run again by the next sweep)."""
    ours = fingerprint()
    if ours != expected:
        from distributed import get_worker

        raise SeaterBenchError(mismatch(get_worker().address, ours, expected))
    return fn(*args, **kwargs)


@functools.cache
def git_state() -> dict[str, str | bool | None]:
    """The git commit of the source tree this package runs from and whether it has uncommitted
    changes (None for both outside a git checkout, e.g. an installed wheel)."""
    source = Path(__file__).resolve().parent

    def git(*args: str) -> str | None:
        try:
            done = subprocess.run(
                ["git", *args], cwd=source, capture_output=True, text=True, timeout=10, check=True
            )
        except (OSError, subprocess.SubprocessError):
            return None
        return done.stdout.strip()

    commit = git("rev-parse", "HEAD")
    status = git("status", "--porcelain", "--untracked-files=no") if commit else None
    return {"git_commit": commit, "git_dirty": None if status is None else bool(status)}


def software() -> dict:
    """Versions of seater-bench, its code hash, its git state and the solver stack."""
    from .. import __version__

    versions: dict[str, str | None] = {}
    for name in SOLVER_STACK:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return {"seater_bench": __version__, "code_hash": code_hash(), **git_state(), "packages": versions}
