"""Solver options: the quiet defaults per solver and QP plugin, and the check of a scenario's
solver_options against the solver itself (a few milliseconds, on a one-variable problem)."""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator, Sequence
from typing import Any

import casadi as ca

from ..scenario.schema import Controller, Scenario

QUIET_IPOPT: dict[str, object] = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False}
QUIET_FATROP: dict[str, object] = {"fatrop.print_level": -1, "print_time": False}
# Quiet, non-raising options per QP plugin (merged under the scenario's solver_options).
QP_DEFAULTS: dict[str, dict[str, object]] = {
    "qpoases": {"printLevel": "none"},
    "qrqp": {"print_iter": False, "print_header": False, "print_info": False},
    "osqp": {"osqp": {"verbose": False, "eps_abs": 1e-6, "eps_rel": 1e-6}},
    "hpipm": {},
    "daqp": {},
    "piqp": {},
    # proxqp's default eps_abs (1e-3) stops short of the feasibility we accept below.
    "proxqp": {"proxqp": {"eps_abs": 1e-9}},
}
# A QP solution is accepted when it is finite and violates its linearised constraints by no more


def nested_options(options: Sequence[tuple[str, object]]) -> dict[str, Any]:
    """solver_options pairs as a dict; a dotted key a.b goes to a nested dict {a: {b: value}}."""
    result: dict[str, Any] = {}  # values, or {option: value} under a plugin name
    for key, value in options:
        head, _, rest = key.partition(".")
        if rest:
            result.setdefault(head, {})[rest] = value
        else:
            result[key] = value
    return result


@contextlib.contextmanager
def _quiet_stdout() -> Iterator[None]:
    """Send C-level stdout to /dev/null: IPOPT prints option errors there whatever print_level."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def _probe_solver(cfg: Controller, pairs: tuple) -> str | None:
    """Build (and for IPOPT and the QP solvers, run) `cfg`'s solver with the option pairs on a
    one-variable problem, mapped as the real build maps them; the solver's complaint, or None."""
    x = ca.MX.sym("x")
    try:
        with _quiet_stdout():
            if cfg.solver == "sqp_gn":
                assert cfg.qp_solver is not None  # the schema requires one for sqp_gn
                options = {**QP_DEFAULTS[cfg.qp_solver], **nested_options(pairs)}
                structure = {"h": ca.Sparsity.dense(1, 1), "a": ca.Sparsity(0, 1)}
                ca.conic("probe", cfg.qp_solver, structure, options)(h=1.0, g=1.0)
            else:
                quiet = QUIET_IPOPT if cfg.solver == "ipopt" else QUIET_FATROP
                own = {f"{cfg.solver}.{k}": v for k, v in pairs}
                solver = ca.nlpsol("probe", cfg.solver, {"x": x, "f": x**2}, {**quiet, **own})
                if cfg.solver == "ipopt":
                    solver(x0=1.0)
    except RuntimeError as exc:
        return str(exc).strip().splitlines()[-1].split(": ", 1)[-1]
    return None


def solver_option_problem(cfg: Controller) -> str | None:
    """Why the solver rejects `cfg.solver_options` (naming the first bad option), or None.
    A few milliseconds; hpipm's options need the OCP's stage structure and are checked at build."""
    if not cfg.solver_options or cfg.qp_solver == "hpipm":
        return None
    problem = _probe_solver(cfg, cfg.solver_options)
    if problem is None:
        return None
    solver = cfg.qp_solver if cfg.solver == "sqp_gn" else cfg.solver
    for key, value in cfg.solver_options:
        alone = _probe_solver(cfg, ((key, value),))
        if alone is not None:
            return f"{solver} rejects {key}: {value!r} ({alone})"
    return f"{solver} rejects these options together ({problem})"


def has_plugin(kind: str, name: str) -> bool:
    """Whether this CasADi build has the `kind` ("nlpsol" or "conic") plugin `name`."""
    return bool(getattr(ca, f"has_{kind}")(name))


def solver_problems(scenario: Scenario) -> list[tuple[tuple, str]]:
    """A solver or QP solver that this CasADi build does not ship, or options it rejects: the
    check that `validate`, `run` and the sweep add to loading (loading.ProblemFinder)."""
    controller, where = scenario.controller, ("controller",)
    if controller.solver in ("ipopt", "fatrop") and not has_plugin("nlpsol", controller.solver):
        message = f"solver {controller.solver}: this CasADi build has no such NLP plugin"
        return [(where + ("solver",), message)]
    if controller.qp_solver is not None and not has_plugin("conic", controller.qp_solver):
        return [
            (
                where + ("qp_solver",),
                f"qp_solver {controller.qp_solver}: this CasADi build has no such QP plugin",
            )
        ]
    problem = solver_option_problem(controller)
    return [(where + ("solver_options",), problem)] if problem else []


# What callers pass to load_scenario(..., checks=...) to have a scenario that this build can run.
RUNNABLE = (solver_problems,)
