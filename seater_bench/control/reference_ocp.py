"""The frozen reference OCP that the timing rules measure a machine by (runs/machine.py: the
regression gate's yardstick; sim/probe.py: the normalised rule's probe). Frozen on purpose: it
depends on CasADi alone, so no change to the project's controllers can change it."""

from __future__ import annotations

from typing import Any

import casadi as ca

REFERENCE_STAGES = 15  # stages of the reference OCP


def reference_nlp() -> tuple[Any, dict[str, list[float]]]:
    """A single-shooting OCP of a unicycle (RK4, REFERENCE_STAGES stages of 0.1 s, bounded
    speeds, a quadratic cost to a fixed pose): the same kind of work as the controllers (CasADi
    SX expressions, IPOPT with exact Hessians), so it tracks them from one CPU to another. Built
    from CasADi alone and frozen: no change to the project's controllers can change it."""
    x, u = ca.SX.sym("x", 3), ca.SX.sym("u", 2)
    f = ca.Function("f", [x, u], [ca.vertcat(u[0] * ca.cos(x[2]), u[0] * ca.sin(x[2]), u[1])])
    controls = ca.SX.sym("U", 2, REFERENCE_STAGES)
    state, cost, h = ca.DM([0.0, 0.0, 0.0]), 0, 0.1
    goal = ca.DM([1.5, 1.0, 0.5])
    for k in range(REFERENCE_STAGES):
        uk = controls[:, k]
        k1 = f(state, uk)
        k2 = f(state + h / 2 * k1, uk)
        k3 = f(state + h / 2 * k2, uk)
        k4 = f(state + h * k3, uk)
        state = state + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        error = state - goal
        cost += ca.dot(error, error) + 0.05 * ca.dot(uk, uk)
    solver = ca.nlpsol(
        "reference",
        "ipopt",
        {"x": ca.vec(controls), "f": cost},
        {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False},
    )
    bounds = {"lbx": [-0.5, -1.0] * REFERENCE_STAGES, "ubx": [0.5, 1.0] * REFERENCE_STAGES}
    return solver, bounds
