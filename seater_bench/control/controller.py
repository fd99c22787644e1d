"""The base of every built NMPC solver: one per Structure, no state between solves.

Start pose, target and obstacle positions/radii are NLP parameters, so one built solver serves
every run with the same structure. Built solvers live in one per-thread cache
(`factory.get_controller`); they keep no state between solves: the warm start (primal guess and
duals) is passed in and returned with each `Plan`, so a run's result never depends on what the
cache solved before.
"""

from __future__ import annotations

import time

import numpy as np

from ..scenario.schema import Vehicle
from .ocp import OCP, Structure, transcribe
from .protocol import Plan, StepProblem


class NMPCController:
    """A built solver for one Structure; `solve` answers one OCP. Keeps no state between solves."""

    def __init__(self, structure: Structure):
        self.structure = structure
        started = time.perf_counter()
        self.ocp = self._transcribe()
        self.compiled_now = False  # whether this build compiled code (False: none, or cached)
        self._bounds: dict[Vehicle, tuple[np.ndarray, np.ndarray]] = {}
        self._last_vehicle: Vehicle | None = None
        self._setup()
        self.build_time_s = time.perf_counter() - started

    def _transcribe(self) -> OCP:
        return transcribe(self.structure)

    def _setup(self) -> None:
        raise NotImplementedError

    def bounds(self, vehicle: Vehicle) -> tuple[np.ndarray, np.ndarray]:
        """Bounds on w: the input limits on every u_k, none on states."""
        if vehicle is self._last_vehicle:  # the same run asking again: skip hashing the model
            return self._bounds[vehicle]
        self._last_vehicle = vehicle
        if vehicle not in self._bounds:
            n_w = len(self.ocp.shift_w)  # one entry per element of w
            lower, upper = np.full(n_w, -np.inf), np.full(n_w, np.inf)
            # the second control: omega (unicycle) or the steering angle delta (bicycle)
            turn = vehicle.max_steering_rad if self.structure.bicycle else vehicle.omega_max_radps
            lower[self.ocp.control_index] = [vehicle.v_min_mps, -turn]
            upper[self.ocp.control_index] = [vehicle.v_max_mps, turn]
            self._bounds[vehicle] = (lower, upper)
        return self._bounds[vehicle]

    def _primal_guess(self, measured: np.ndarray, initial_guess: np.ndarray | None) -> np.ndarray:
        n = self.structure.horizon
        controls = np.zeros(2 * n) if initial_guess is None else np.asarray(initial_guess).reshape(-1)
        if self.structure.controller.transcription == "single_shooting":
            return controls
        return np.asarray(self.ocp.guess(controls, measured)).reshape(-1)

    def _load_inputs(self, inputs: list[np.ndarray], problem: StepProblem) -> None:
        """One solve's problem into bound arrays: w (the primal guess), p, lbw, ubw, lam_w, lam_g."""
        w_in, p_in, lbw_in, ubw_in, lam_w_in, lam_g_in = inputs
        lower, upper = self.bounds(problem.vehicle)
        w_in[:] = self._primal_guess(problem.measured, problem.initial_guess)
        p_in[:3], p_in[3:6] = problem.measured, problem.target
        p_in[6:] = np.asarray(problem.obstacles, float).reshape(-1)
        lbw_in[:], ubw_in[:] = lower, upper
        dual_guess = self._dual_guess(problem.duals)
        if dual_guess is None:
            lam_w_in[:], lam_g_in[:] = 0.0, 0.0
        else:
            lam_w_in[:], lam_g_in[:] = dual_guess

    def _dual_guess(
        self, duals: tuple[np.ndarray, np.ndarray] | None
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """The previous solution's multipliers shifted one stage, if dual warm start is on."""
        if duals is None or not self.structure.controller.warm_start_duals:
            return None
        lam_w, lam_g = duals
        return lam_w[self.ocp.shift_w], lam_g[self.ocp.shift_g]

    def solve(self, problem: StepProblem) -> Plan:
        """Solve one step's OCP (StepProblem); the duals are shifted here by one stage."""
        raise NotImplementedError
