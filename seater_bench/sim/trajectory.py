"""What one run records: the trajectory (per-step arrays) and the run's result."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..scenario.spec import RunSpec


@dataclass(frozen=True)
class Trajectory:
    """Samples k = 0..K of the true and measured pose; controls and solver data per solved step."""

    dt_s: float
    true_states: np.ndarray  # (K+1, 3)
    measured_states: np.ndarray  # (K+1, 3)
    commanded: np.ndarray  # (K, 2) u_0 of the plan that was applied
    applied: np.ndarray  # (K, 2) after control noise
    solve_times: np.ndarray  # (K,) wall clock of each step's solver call(s)
    iterations: np.ndarray  # (K,)
    solver_success: np.ndarray  # (K,) bool
    reached: bool
    # The plant's odometry at every sample (the true pose on the kinematic plant), and the index
    # of the waypoint each step steered to (0 for target runs).
    odometry_states: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    waypoint_index: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    # This thread's CPU time over the same solver call(s) (NaN where the controller does not
    # measure it); sqp_gn: (K, 3) wall seconds in linearisation, QP, Python around (else (0, 3)).
    cpu_solve_times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    phase_times: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    # The K slowest steps re-solved after the run (see replay_slowest): step index and the
    # minimum wall time over the repeats, per replayed step.
    replay_steps: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    replay_times: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def times(self) -> np.ndarray:
        return np.arange(len(self.true_states)) * self.dt_s

    def as_arrays(self) -> dict[str, np.ndarray]:
        return {name: np.asarray(getattr(self, name)) for name in self.__dataclass_fields__}


def steps_trajectory(
    dt_s: float,
    reached: bool,
    states: tuple[list, list, list],
    controls: tuple[list, list],
    solves: tuple[list, list, list | np.ndarray, list, list],
    steered_to: list,
    replay: tuple[np.ndarray, np.ndarray],
) -> Trajectory:
    """A Trajectory from the lists a Python loop appends to (closed_loop's):
    states (true, measured, odometry), controls (commanded, applied), solves (wall, CPU,
    phases, iterations, success), the waypoint index per step, replay (steps, times)."""
    true_states, measured_states, odometry_states = states
    commanded, applied = controls
    solve_times, cpu_times, phase_times, iterations, success = solves
    return Trajectory(
        dt_s=dt_s,
        true_states=np.array(true_states),
        measured_states=np.array(measured_states),
        commanded=np.array(commanded).reshape(-1, 2),
        applied=np.array(applied).reshape(-1, 2),
        solve_times=np.array(solve_times, dtype=float),
        iterations=np.array(iterations, dtype=int),
        solver_success=np.array(success, dtype=bool),
        reached=reached,
        odometry_states=np.array(odometry_states),
        waypoint_index=np.array(steered_to, dtype=int),
        cpu_solve_times=np.array(cpu_times, dtype=float),
        phase_times=np.array(phase_times, dtype=float).reshape(-1, 3),
        replay_steps=replay[0],
        replay_times=replay[1],
    )


# Trajectory arrays that hold measured times (or depend on them): they vary between identical runs.
TIMING_ARRAYS = ("solve_times", "cpu_solve_times", "phase_times", "replay_steps", "replay_times")


@dataclass(frozen=True)
class RunResult:
    spec: RunSpec
    metrics: dict
    trajectory: Trajectory
