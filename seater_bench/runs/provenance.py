"""What every process computing results must share with the one that stores them: the
seater-bench version and a hash of the code that decides results (a Dask worker may run another
install than its client)."""

from __future__ import annotations

import functools
import hashlib
import subprocess
from collections.abc import Callable
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, ParamSpec, TypeVar

from .. import solver_stack
from ..architecture import PACKAGE_DIR, c_sources, module_files
from ..errors import SeaterBenchError

if TYPE_CHECKING:  # the optional `dask` extra
    import distributed

_P = ParamSpec("_P")
_T = TypeVar("_T")

# The packages whose versions can change a result or a timing (recorded in every manifest).
SOLVER_STACK = ("casadi", "numpy", "scipy", "pandas", "pydantic", "mujoco", "daqp", "dask", "distributed")


@functools.cache
def result_sources() -> tuple[Path, ...]:
    """The files the code hash covers: every module of the package and its C sources and headers.

    The whole package, not only the modules a run can reach: hashing it takes 22 ms, finding the
    reachable modules in the import graph 0.61 s (2-core AMD EPYC, measured when the import-graph
    cache was dropped), and a stricter hash costs nothing but a warning when a sweep reuses runs
    of an edited package (a reused run keeps the hash it was computed with)."""
    return tuple(sorted(module_files().values())) + tuple(c_sources())


@functools.cache
def code_hash() -> str:
    """The first 16 hex digits of a SHA-256 over result_sources (path and content), as installed here."""
    digest = hashlib.sha256()
    for path in result_sources():
        digest.update(path.relative_to(PACKAGE_DIR).as_posix().encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def fingerprint() -> dict[str, str]:
    """This process's seater-bench version, code hash, CasADi version and DAQP check: what a
    run id and its result depend on (a worker with another CasADi, or one on the daqp plugin's
    fallback, computes other results under other run ids)."""
    from .. import __version__  # here, not at import: the package sets it after importing us

    casadi, daqp_verified = solver_stack.stack_identity()
    return {
        "version": __version__,
        "code_hash": code_hash(),
        "casadi": casadi,
        "daqp": "verified" if daqp_verified else "unverified",
    }


def describe(info: dict[str, str]) -> str:
    stack = f", CasADi {info.get('casadi', '?')}, DAQP {info.get('daqp', '?')}"
    return f"seater-bench {info['version']} (code hash {info['code_hash']}{stack})"


def mismatch(worker: str, theirs: dict[str, str], ours: dict[str, str]) -> str:
    return (
        f"Dask worker {worker} runs {describe(theirs)}, this client {describe(ours)}: "
        "install the same seater-bench and CasADi on every worker and on the client"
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

    versions = dict(package_versions())
    return {"seater_bench": __version__, "code_hash": code_hash(), **git_state(), "packages": versions}


@functools.cache
def package_versions() -> tuple[tuple[str, str | None], ...]:
    """The installed version of each package of SOLVER_STACK (None: not installed), looked up
    once per process (a few milliseconds each: a sweep of several configs asks for each)."""
    versions: list[tuple[str, str | None]] = []
    for name in SOLVER_STACK:
        try:
            versions.append((name, metadata.version(name)))
        except metadata.PackageNotFoundError:
            versions.append((name, None))
    return tuple(versions)
