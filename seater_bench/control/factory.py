"""Which controller a Structure gets, and the per-thread cache of built ones.

Above nlp.py (IPOPT, FATROP), sqp.py (the Gauss-Newton SQP on a CasADi QP plugin) and rti/ (the
same SQP on DAQP as one compiled C call), so that none has to import another.
"""

from __future__ import annotations

import threading

from .controller import NMPCController
from .nlp import NLPController
from .ocp import Structure
from .rti import CompiledRTI, unverified_daqp, warn_fallback
from .sqp import GaussNewtonSQP


def build_controller(structure: Structure) -> NMPCController:
    cfg = structure.controller
    if (
        cfg.solver == "sqp_gn"
        and cfg.qp_solver == "daqp"
        and cfg.jit
        and cfg.transcription == "single_shooting"
        and structure.bicycle is None  # the C takes no bicycle (v, delta): docs/vehicles.md#fallback
    ):
        reason = unverified_daqp()  # rti_qp.c reads DAQP's workspace: only a verified one
        if reason is None:
            return CompiledRTI(structure)  # the whole iteration in one C call
        warn_fallback(reason)  # the same method on CasADi's daqp plugin
    if cfg.solver == "sqp_gn":
        return GaussNewtonSQP(structure)
    return NLPController(structure)


# The solver cache. Per thread, not only per process: a CasADi solver object must not be called
# from two threads at once, and thread-based executors (a Dask worker's threads) would do that.
_LOCAL = threading.local()


def get_controller(structure: Structure) -> tuple[NMPCController, bool]:
    """The solver cache: build once per Structure (per thread), reuse for every later run.

    Returns the controller and whether this call built it (so its build time is charged once).
    Safe to share between runs: controllers keep no warm-start state (see Plan.duals)."""
    cache = _LOCAL.__dict__.setdefault("controllers", {})
    built_now = structure not in cache
    if built_now:
        cache[structure] = build_controller(structure)
    return cache[structure], built_now


def solver_implementation(solver: object) -> str:
    """What a run's `controller_impl` names for an NMPC solver (docs/metrics.md#provenance)."""
    if isinstance(solver, CompiledRTI):
        return "compiled_rti"
    if isinstance(solver, GaussNewtonSQP):
        return f"casadi_sqp_gn/{solver.structure.controller.qp_solver}"
    if isinstance(solver, NLPController):
        return f"casadi_nlp/{solver.structure.controller.solver}"
    return type(solver).__name__  # a peer behind the solvers' interface (benchmarks/)
