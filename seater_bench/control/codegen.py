"""Code generation of CasADi functions, compiled once and cached on disk for every later build.

A generated C file is compiled with the system C compiler into a shared library named by a hash
of its source (and the CasADi version), in the cache folder (`cache_dir`): never in the working
directory. A second build of the same function, in this process or another, loads the library
instead of compiling again. Writes are atomic (temporary file, then rename), so two processes
compiling the same function at once both end up loading one complete library.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from collections.abc import Callable
from pathlib import Path

import casadi as ca

from ..errors import SeaterBenchError

CACHE_ENV = "SEATER_BENCH_CACHE_DIR"
# -O1: the generated code is long straight-line arithmetic; -O3 compiles it ~3x slower for a
# few microseconds per call.
COMPILE_FLAGS = ("-O1", "-fPIC", "-shared")


def cache_dir() -> Path:
    """$SEATER_BENCH_CACHE_DIR, else $XDG_CACHE_HOME/seater-bench, else ~/.cache/seater-bench."""
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV]).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "seater-bench"


def _compiler() -> str:
    for name in (os.environ.get("CC"), "gcc", "cc", "clang"):
        if name and shutil.which(name):
            return name
    raise SeaterBenchError("controller.jit: no C compiler found (set CC, or install gcc)")


def compiled_library(
    name: str, generate: Callable[[Path], Path], link_flags: tuple[str, ...] = (), key: str | None = None
) -> tuple[Path, bool]:
    """The shared library of generated code; `generate(folder)` writes `<name>.c` into folder.
    link_flags: extra compiler arguments (include and library paths, libraries).
    key: a hash of everything the generated code depends on; given, a cached library is found
    by it without generating the code first (by default the hash of the generated source).

    Returns the library path and whether it was compiled now (False: taken from the cache)."""
    folder = cache_dir() / f"casadi-{ca.__version__}"
    flags = " ".join(COMPILE_FLAGS + link_flags).encode()
    if key is not None:
        digest = hashlib.sha256(key.encode() + flags).hexdigest()[:20]
        if (folder / f"{name}-{digest}.so").exists():
            return folder / f"{name}-{digest}.so", False
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SeaterBenchError(f"{folder}: cannot create the code cache folder: {exc.strerror}") from None
    with tempfile.TemporaryDirectory(dir=folder) as scratch:
        source = Path(generate(Path(scratch)))
        if key is None:
            digest = hashlib.sha256(source.read_bytes() + flags).hexdigest()[:20]
        library = folder / f"{name}-{digest}.so"
        if library.exists():
            return library, False
        partial = Path(scratch) / library.name
        result = subprocess.run(
            [_compiler(), *COMPILE_FLAGS, str(source), "-o", str(partial), *link_flags, "-lm"],
            capture_output=True,
            text=True,
        )
        if result.returncode != 0:
            raise SeaterBenchError(f"controller.jit: compiling {source.name} failed: {result.stderr[-500:]}")
        os.replace(partial, library)
    return library, True


def compiled_function(function: ca.Function) -> tuple[ca.Function, bool]:
    """`function` as compiled C, loaded from the cache (compiled first if it is not there)."""
    name = function.name()

    def generate(folder: Path) -> Path:
        generator = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        generator.add(function)
        generator.generate(str(folder) + os.sep)
        return folder / f"{name}.c"

    library, compiled_now = compiled_library(name, generate)
    return ca.external(name, str(library)), compiled_now


def compiled_nlp(solver: ca.Function, name: str) -> tuple[str, bool]:
    """The NLP functions (objective, constraints, derivatives) of a built nlpsol, compiled.

    nlpsol(name, plugin, <library>, options) builds the same solver on the compiled functions."""

    def generate(folder: Path) -> Path:
        generator = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        generator.add(solver.oracle())  # "nlp": what nlpsol looks up in the library first
        for function in solver.get_function():
            generator.add(solver.get_function(function))
        generator.generate(str(folder) + os.sep)
        return folder / f"{name}.c"

    library, compiled_now = compiled_library(name, generate)
    return str(library), compiled_now
