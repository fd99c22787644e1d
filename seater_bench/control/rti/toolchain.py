"""What the compiled RTI may be built against and with: the DAQP that rti_qp.c was verified
with (unverified_daqp, else the plugin path with one warning: warn_fallback), the arguments that
find CasADi's DAQP (daqp_flags), and extra compiler flags from the environment (extra_cflags)."""

from __future__ import annotations

import os
import shlex
import warnings
from pathlib import Path

import casadi as ca

from ...errors import SeaterBenchError
from ...solver_stack import (  # noqa: F401 - re-exported: the facts a run id covers
    VERIFIED_DAQP,
    casadi_version,
    daqp_headers_digest,
    unverified_daqp,
)


class UnverifiedDAQPWarning(UserWarning):
    """This CasADi's DAQP is not one rti_qp.c was verified against: the plugin path runs instead."""


def _casadi_root() -> Path:
    return Path(ca.__file__).parent


# The fallback lines said in this process: each once (a warnings registry would not do: it is
# cleared whenever a warnings filter changes, which building a controller can do).
_FALLBACK_WARNINGS: set[str] = set()


def warn_fallback(reason: str) -> None:
    """One line (UnverifiedDAQPWarning) saying the plugin path runs instead of the compiled one."""
    message = f"{reason}: jit with qp_solver daqp runs the Gauss-Newton SQP on CasADi's daqp plugin instead"
    if message in _FALLBACK_WARNINGS:
        return
    _FALLBACK_WARNINGS.add(message)
    # lineno 0: no source line is printed under the message, so the warning stays one line.
    warnings.warn_explicit(message, UnverifiedDAQPWarning, "seater_bench.control.rti", 0, registry={})


def daqp_flags() -> tuple[str, ...]:
    """Compiler arguments that find DAQP's headers and library inside the CasADi package."""
    root = _casadi_root()
    if not (root / "include" / "daqp" / "api.h").exists() or not (root / "libdaqp.so").exists():
        raise SeaterBenchError(
            f"controller.jit with qp_solver daqp: this CasADi ({ca.__version__}) ships no DAQP "
            f"headers/library under {root} (expected include/daqp/api.h and libdaqp.so)"
        )
    return (f"-I{root / 'include'}", f"-L{root}", "-ldaqp", f"-Wl,-rpath,{root}")


# Extra compiler arguments for the compiled RTI (the tests' -Wall -Wextra -Werror, make
# test-sanitize's -fsanitize=...); part of the cache key like every flag.
CFLAGS_ENV = "SEATER_BENCH_RTI_CFLAGS"


def extra_cflags() -> tuple[str, ...]:
    return tuple(shlex.split(os.environ.get(CFLAGS_ENV, "")))
