"""The NMPC behind the one controller contract (interface.SeaterController).

`NMPC()` serves every run of kind nmpc: start(spec) takes the cached solver of the spec's
Structure (factory.get_controller: IPOPT, FATROP, the Gauss-Newton SQP or the compiled RTI) and
returns the run's state, its warm start (the controls applied last step, the last solution's
duals, the bicycle's steering angle); compute() solves from every initial guess, keeps the best,
falls back to the shifted previous plan if no solve succeeds, and returns the next state. The
state is immutable, so the NMPC declares its steps replayable.

`NMPC(solver)` puts one given solver (a peer such as do-mpc, a test's stand-in) behind the same
contract for every spec; the solver's `replayable = False` (it keeps its own warm start) opts out.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..scenario.spec import RunSpec
from .bicycle import BicycleRun
from .factory import get_controller
from .guesses import initial_guess, shifted
from .interface import Decision, Observation
from .ocp import Structure
from .protocol import ClosedLoopRunner, OCPSolver, Plan, StepProblem


@dataclass(frozen=True)
class NMPCState:
    """One run's warm start; compute() returns a new one and never edits it."""

    spec: RunSpec
    solver: OCPSolver
    previous_plan: np.ndarray | None = None  # (N, 2): the controls applied last step
    previous_duals: tuple[np.ndarray, np.ndarray] | None = None  # the last successful solve's
    delta: float = 0.0  # a bicycle's steering angle (the plant starts with its wheels straight)


def best_plan(
    solver: OCPSolver,
    measured: np.ndarray,
    target: np.ndarray,
    obstacles: np.ndarray,
    spec: RunSpec,
    previous_plan: np.ndarray | None,
    previous_duals: tuple[np.ndarray, np.ndarray] | None = None,
) -> Plan:
    """Solve from every initial guess of the controller; keep the successful one of least cost.

    previous_duals (the last solution's multipliers, this run's own) warm-start the "shifted"
    guess only. Its solve time is the sum over guesses: a real controller would run them one
    after another."""
    plans = [
        solver.solve(
            StepProblem(
                measured,
                target,
                obstacles,
                spec.vehicle,
                initial_guess(name, previous_plan, spec),
                previous_duals if name == "shifted" else None,
            )
        )
        for name in spec.controller.initial_guesses
    ]
    if len(plans) == 1:
        return plans[0]
    successful = [p for p in plans if p.success]
    best = min(successful or plans, key=lambda p: p.cost)
    return replace(
        best,
        solve_time_s=sum(p.solve_time_s for p in plans),
        cpu_time_s=sum(p.cpu_time_s for p in plans),
        iterations=sum(p.iterations for p in plans),
        phases=None if best.phases is None else _summed([p.phases for p in plans if p.phases]),
    )


def _summed(phases: list[tuple[float, float, float]]) -> tuple[float, float, float]:
    lin, qp, python = (sum(values) for values in zip(*phases))
    return lin, qp, python


def solver_rows(observation: Observation) -> np.ndarray:
    """The obstacles as the solvers take them: (x, y, r) rows, with moving obstacles
    (x, y, r, x_1, y_1, ..., x_N, y_N) (control/prediction.py)."""
    if observation.predictions is None:
        return observation.obstacles
    tracks = observation.predictions.reshape(len(observation.obstacles), -1)
    return np.concatenate([observation.obstacles, tracks], axis=1)


class NMPC:
    """The NMPC controller (module docstring)."""

    def __init__(self, solver: OCPSolver | None = None):
        self.solver = solver
        self.replayable = solver is None or getattr(solver, "replayable", True) is True
        self.build_time_s = 0.0 if solver is None else solver.build_time_s

    def solver_for(self, spec: RunSpec) -> OCPSolver:
        return self.solver if self.solver is not None else get_controller(Structure.of(spec))[0]

    def start(self, spec: RunSpec) -> NMPCState:
        return NMPCState(spec, self.solver_for(spec))

    def closed_loop_runner(self, spec: RunSpec) -> ClosedLoopRunner | None:
        """The solver of `spec` if it can run this spec's whole loop itself (the C loop)."""
        solver = self.solver_for(spec)
        return solver if isinstance(solver, ClosedLoopRunner) and solver.can_run(spec) else None

    def compute(self, observation: Observation, state: object) -> Decision:
        assert isinstance(state, NMPCState)
        spec, solver = state.spec, state.solver
        bicycle = getattr(getattr(solver, "structure", None), "bicycle", None) is not None
        if bicycle:  # the solver takes (v, delta): the run's steering angle goes in as a parameter
            solver = BicycleRun(solver, spec.vehicle, spec.dt_s)
            solver.delta = state.delta
        plan = best_plan(
            solver,
            observation.measured,
            observation.target,
            solver_rows(observation),
            spec,
            state.previous_plan,
            state.previous_duals,
        )
        duals = state.previous_duals
        if plan.success:
            controls, duals = plan.controls, plan.duals
        elif state.previous_plan is not None:
            controls = shifted(state.previous_plan)
        else:
            controls = np.zeros_like(plan.controls)
        delta = state.delta
        if isinstance(solver, BicycleRun):  # it steers from the command, as the plant
            solver.commanded(controls[0])
            delta = solver.delta
        return Decision(
            controls[0],
            replace(state, previous_plan=controls, previous_duals=duals, delta=delta),
            plan.solve_time_s,
            plan.cpu_time_s,
            controls,
            plan.cost,
            success=plan.success,
            iterations=plan.iterations,
            phases=plan.phases,
        )

    def state_at(
        self,
        spec: RunSpec,
        previous_plan: np.ndarray | None,
        previous_duals: tuple[np.ndarray, np.ndarray] | None,
    ) -> NMPCState:
        """The state a step of a compiled loop started from (CompiledLoop.warm_start), to replay it."""
        return NMPCState(spec, self.solver_for(spec), previous_plan, previous_duals)
