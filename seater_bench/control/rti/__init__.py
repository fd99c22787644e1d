"""The Gauss-Newton SQP (real-time iteration with sqp_max_iter 1) as one compiled C call.

Chosen by `solver: sqp_gn, qp_solver: daqp, jit: true` with single shooting. The same method as
control.sqp.GaussNewtonSQP with DAQP, in one C function per control step instead of a CasADi Function
graph around the QP plugin:
- linearise + condense (rti_driver.c): CasADi generates one stage of the rollout with its
  Jacobians (stage_functions); the driver rolls the states out with their sensitivities to the
  controls and forms H = 2 J_r' J_r, q and the keep-outs' rows from them, so the generated code
  does not grow with N;
- the QP (rti_qp.c): DAQP's dual active-set method, the version CasADi ships, with its workspace
  and LDL' routines from CasADi's libdaqp and the parts that read the problem's rows rewritten on
  blocks of four columns (vectorised); the workspace is set up once, nothing is allocated per
  step, and the working set starts from the constraints active in the previous solution shifted
  one stage (with warm_start_duals; otherwise from none, as the plugin does); where that guess
  leaves more constraints violated than it holds, from the guess the previous solve started from
  (shifted once more: the working set two steps back, RTIDuals.earlier), else from none;
- the SQP loop, step norm, model cost and the linearised feasibility check are in C too, and so
  is a whole closed loop of a run that can use it (run_closed_loop).
The generated code and the three C parts (C_SOURCES) are compiled into one library, cached on
disk by codegen like every jit build, and called through ctypes with its arguments bound once.

Plan.solve_time_s is the wall clock of that one C call. The C side also times its two phases:
`last_phase_times` holds (linearisation incl. QP data and bounds, QP) of the last solve, in seconds.
"""

from __future__ import annotations

import ctypes
import functools
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from ...errors import SeaterBenchError
from ...scenario.schema import Vehicle
from ...scenario.spec import RunSpec
from ..codegen import compiled_library
from ..controller import NMPCController
from ..guesses import keep_outs
from ..model import CONTROL_DIM, STATE_DIM, euler_step, rate_casadi
from ..ocp import (
    OCP,
    Structure,
    keep_out_constraints,
    single_shooting_layout,
    sqrt_weights,
    stage_error,
    transcribe,
)
from ..protocol import Plan
from ..sqp import GN_REGULARISATION, QP_FEASIBILITY_TOL

# The C side, in the order it is compiled after the generated code (see rti_common.h).
C_SOURCES = tuple(Path(__file__).with_name(name) for name in ("rti_common.h", "rti_qp.c", "rti_driver.c"))


class RTIDuals(tuple):
    """A compiled solve's Plan.duals: (lam_w, lam_g), as every controller's, and `earlier`, the
    dual guess that solve started from (None without one). The next solve shifts it once more
    for its second guess: where the plan alternates between two sides of an obstacle from step to
    step (a robot stalled in front of one), the working set of two steps back is the right one
    when the previous is not."""

    earlier: tuple[np.ndarray, np.ndarray] | None

    def __new__(
        cls, lam_w: np.ndarray, lam_g: np.ndarray, earlier: tuple[np.ndarray, np.ndarray] | None
    ) -> RTIDuals:
        duals = super().__new__(cls, (lam_w, lam_g))
        duals.earlier = earlier
        return duals


@dataclass(frozen=True)
class CompiledLoop:
    """What one closed loop in C leaves: the trajectory's arrays (steps k = 0..steps-1), and per
    step the warm start it was solved from (previous_flags bit 1: a plan, bit 2: duals, bit 3:
    the guess those duals' solve started from) so the slowest steps can be replayed."""

    steps: int
    reached: bool
    timed_out: bool
    wall_time_s: float
    true_states: np.ndarray
    measured_states: np.ndarray
    commanded: np.ndarray
    applied: np.ndarray
    solve_times: np.ndarray
    cpu_times: np.ndarray
    phases: np.ndarray  # (steps, 2): linearisation, QP
    iterations: np.ndarray
    success: np.ndarray
    previous_plans: np.ndarray
    previous_duals: np.ndarray
    previous_earlier: np.ndarray
    previous_flags: np.ndarray
    n_w: int

    def warm_start(self, k: int) -> tuple[np.ndarray | None, RTIDuals | None]:
        """The previous plan (N, 2) and duals step k started from (None where it had none)."""
        flags = self.previous_flags[k]
        plan = self.previous_plans[k].reshape(-1, 2).copy() if flags & 1 else None
        row, earlier = self.previous_duals[k], self.previous_earlier[k]
        guess = (earlier[: self.n_w].copy(), earlier[self.n_w :].copy()) if flags & 4 else None
        duals = RTIDuals(row[: self.n_w].copy(), row[self.n_w :].copy(), guess) if flags & 2 else None
        return plan, duals


_CONTROL = Path(__file__).parent.parent
_GENERATOR_SOURCES = (
    *(_CONTROL / name for name in ("ocp.py", "controller.py", "protocol.py", "sqp.py", "model.py")),
    Path(__file__),
    *C_SOURCES,
)
_DOUBLE_P = ctypes.POINTER(ctypes.c_double)


def daqp_flags() -> tuple[str, ...]:
    """Compiler arguments that find DAQP's headers and library inside the CasADi package."""
    root = Path(ca.__file__).parent
    if not (root / "include" / "daqp" / "api.h").exists() or not (root / "libdaqp.so").exists():
        raise SeaterBenchError(
            f"controller.jit with qp_solver daqp: this CasADi ({ca.__version__}) ships no DAQP "
            f"headers/library under {root} (expected include/daqp/api.h and libdaqp.so)"
        )
    return (f"-I{root / 'include'}", f"-L{root}", "-ldaqp", f"-Wl,-rpath,{root}")


def stage_functions(structure: Structure) -> list[ca.Function]:
    """rti_stage(x, u, p) -> (x_next, A, B, r, R_x, R_u, g, G_x) and, with a terminal weight,
    rti_terminal(x, p) -> (r_N, R_N): one stage of single shooting's rollout, from the pieces
    ocp.single_shooting_ocp builds it of (the Euler step of eq. 3, the stage residual
    [sqrt(Q) e(x), sqrt(R) u], the keep-outs at the next state), with their Jacobians; every
    output dense. p is the OCP's parameter vector: x0, target, (x, y, radius) per obstacle."""
    cfg, n_obs = structure.controller, structure.n_obstacles
    x, u = ca.SX.sym("x", STATE_DIM), ca.SX.sym("u", CONTROL_DIM)
    p = ca.SX.sym("p", 2 * STATE_DIM + 3 * n_obs)
    target, obstacles = p[3:6], ca.reshape(p[6:], 3, n_obs)
    sqrt_q, sqrt_r = sqrt_weights(cfg)
    x_next = euler_step(x, u, structure.dt_s, rate=rate_casadi)
    residual = ca.vertcat(sqrt_q * stage_error(x, target), sqrt_r * u)
    # The keep-outs and their Jacobian with respect to the next state itself (the driver chains
    # it with that state's sensitivities), evaluated at x_next.
    after = ca.SX.sym("x_next", STATE_DIM)
    keep_outs = ca.vertcat(*keep_out_constraints(after, obstacles, n_obs)) if n_obs else ca.SX(0, 1)
    keep_out_jacobian = ca.jacobian(keep_outs, after)
    keep_outs, keep_out_jacobian = ca.substitute([keep_outs, keep_out_jacobian], [after], [x_next])
    outputs = [x_next, ca.jacobian(x_next, x), ca.jacobian(x_next, u), residual]
    outputs += [ca.jacobian(residual, x), ca.jacobian(residual, u), keep_outs, keep_out_jacobian]
    functions = [ca.Function("rti_stage", [x, u, p], [ca.densify(e) for e in outputs])]
    if cfg.terminal_Q is not None:
        terminal = ca.DM(np.sqrt(cfg.terminal_Q)) * stage_error(x, target)
        functions.append(
            ca.Function("rti_terminal", [x, p], [ca.densify(terminal), ca.densify(ca.jacobian(terminal, x))])
        )
    return functions


class _SingleShootingLayout:
    """What a cached build of single shooting needs of its OCP, without building its symbols:
    the index maps and constraint bounds. The rest (w, p, g, ...) is transcribed on first use,
    which only generating the code does."""

    def __init__(self, structure: Structure):
        n, n_obs = structure.horizon, structure.n_obstacles
        self.control_index, self.shift_w, self.shift_g = single_shooting_layout(n, n_obs)
        self.lbg, self.ubg = np.zeros(n * n_obs), np.full(n * n_obs, np.inf)
        self._structure = structure

    def __getattr__(self, name: str) -> Any:  # only for what __init__ did not set
        if "_ocp" not in self.__dict__:
            self.__dict__["_ocp"] = transcribe(self._structure)
        return getattr(self.__dict__["_ocp"], name)


class CompiledRTI(NMPCController):
    """The compiled Gauss-Newton SQP on DAQP (see the module docstring)."""

    def _transcribe(self) -> OCP:
        return _SingleShootingLayout(self.structure)  # type: ignore[return-value]

    def _setup(self) -> None:
        ocp, cfg, structure = self.ocp, self.structure.controller, self.structure
        n_w, n_g, n_p = len(ocp.shift_w), len(ocp.shift_g), 6 + 3 * structure.n_obstacles
        name = f"rti_N{structure.horizon}_obs{structure.n_obstacles}"

        def generate(folder: Path) -> Path:
            generator = ca.CodeGenerator("rti_stage.c", {"with_header": False})
            for function in stage_functions(structure):
                generator.add(function)
            generator.generate(str(folder) + os.sep)
            source = folder / f"{name}.c"
            defines: dict[str, object] = {"NW": n_w, "NG": n_g, "NP": n_p, "NSTAGE": structure.horizon}
            defines |= {"NOBS": structure.n_obstacles, "HAS_TERMINAL": int(cfg.terminal_Q is not None)}
            defines["RTI_REGULARISATION"] = repr(GN_REGULARISATION)
            sizes = "".join(f"#define {key} {value}\n" for key, value in defines.items())
            parts = [(folder / "rti_stage.c").read_text(), sizes, *(part.read_text() for part in C_SOURCES)]
            source.write_text("".join(parts))
            return source

        # Found in the cache by what the code is generated from (this structure and the source
        # of the modules that write the OCP), so a cached build generates nothing.
        shape = (cfg.Q, cfg.R, cfg.terminal_Q)
        key = repr((structure.dt_s, structure.horizon, structure.n_obstacles, shape))
        key += "".join(source.read_text() for source in _GENERATOR_SOURCES)
        library_path, self.compiled_now = compiled_library(name, generate, daqp_flags(), key)
        library = ctypes.CDLL(str(library_path))
        library.rti_new.restype = ctypes.c_void_p
        library.rti_new.argtypes = [_DOUBLE_P, _DOUBLE_P]
        library.rti_free.argtypes = [ctypes.c_void_p]
        library.rti_solve_args.restype = ctypes.c_int
        library.rti_solve_args.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
        self._library = library
        lbg, ubg = (np.ascontiguousarray(b, dtype=float) for b in (ocp.lbg, ocp.ubg))
        self._context = library.rti_new(lbg.ctypes.data_as(_DOUBLE_P), ubg.ctypes.data_as(_DOUBLE_P))
        if not self._context:
            raise MemoryError("rti_new: out of memory")
        self._free = library.rti_free  # kept: module globals may be gone when __del__ runs
        # Inputs: w0, p, lbw, ubw, lam_w0, lam_g0; outputs: w, lam_w, lam_g, info (info[8:12] are
        # inputs: the feasibility tolerance, max_iter, tol, whether the second guess is given);
        # then the second guess alt_w0, alt_g0. One array of their addresses is the call's only
        # argument besides the context.
        sizes_in, sizes_out = (n_w, n_p, n_w, n_w, n_w, n_g), (n_w, n_w, n_g, 12)
        self._inputs = [np.zeros(n) for n in sizes_in]
        self._outputs = [np.zeros(n) for n in sizes_out]
        self._second_guess = [np.zeros(n_w), np.zeros(n_g)]
        self._outputs[3][8:11] = QP_FEASIBILITY_TOL, cfg.sqp_max_iter, cfg.sqp_tol
        addresses = [a.ctypes.data for a in self._inputs + self._outputs + self._second_guess]
        self._arguments = np.array(addresses, dtype=np.uintp)
        self._call = functools.partial(library.rti_solve_args, self._context, self._arguments.ctypes.data)
        library.rti_closed_loop.restype = ctypes.c_int
        library.rti_closed_loop.argtypes = [ctypes.c_void_p] * 28
        self._closed_loop = library.rti_closed_loop
        self._shifts = tuple(np.ascontiguousarray(shift, np.int32) for shift in (ocp.shift_w, ocp.shift_g))
        self._n_g = n_g
        self.last_phase_times = (0.0, 0.0)
        self.last_qp_iterations = 0

    def __del__(self) -> None:
        context = getattr(self, "_context", None)
        if context:
            self._free(context)
            self._context = None

    def solve(
        self,
        measured: np.ndarray,
        target: np.ndarray,
        obstacles: np.ndarray,
        vehicle: Vehicle,
        initial_guess: np.ndarray | None,
        duals: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> Plan:
        entered = time.perf_counter()
        w_out, lam_w_out, lam_g_out, info = self._outputs
        self._load_inputs(self._inputs, measured, target, obstacles, vehicle, initial_guess, duals)
        # _load_inputs shifted the duals into inputs 4 and 5 (with warm_start_duals); the second
        # guess is the dual guess those duals' solve started from, shifted once more.
        guessed = duals is not None and self.structure.controller.warm_start_duals
        second = self._dual_guess(getattr(duals, "earlier", None))
        info[11] = second is not None
        if second is not None:
            self._second_guess[0][:], self._second_guess[1][:] = second
        cpu_started, started = time.thread_time_ns(), time.perf_counter()
        failed = self._call()
        elapsed = time.perf_counter() - started
        cpu = (time.thread_time_ns() - cpu_started) * 1e-9
        if failed < 0:
            raise RuntimeError("rti_data: the generated QP data function failed")
        success = not failed and math.isfinite(w_out.sum())
        self.last_phase_times = (float(info[6]), float(info[7]))
        self.last_qp_iterations = int(info[4])
        return Plan(
            w_out[self.ocp.control_index],
            float(info[0]),
            success,
            "QP_Succeeded" if success else "QP_Failed",
            int(info[3]),
            elapsed,
            RTIDuals(
                lam_w_out.copy(),
                lam_g_out.copy(),
                (self._inputs[4].copy(), self._inputs[5].copy()) if guessed else None,
            ),
            cpu,
            # As GaussNewtonSQP's: the third phase is the rest of solve() (Python, the ctypes call
            # and the SQP bookkeeping in C).
            (*self.last_phase_times, time.perf_counter() - entered - sum(self.last_phase_times)),
        )

    def can_run(self, spec: RunSpec) -> bool:
        """Whether run_closed_loop can run this spec's closed loop (else closed_loop.simulate does)."""
        return (
            self.structure.controller.transcription == "single_shooting"
            and spec.plant.type == "kinematic"
            and spec.plant.localisation == "ground_truth"
            and not spec.waypoints
            and spec.controller.initial_guesses == ("shifted",)
        )

    def run_closed_loop(self, spec: RunSpec, timeout_s: float | None) -> CompiledLoop:
        """The whole closed loop of a spec this can run (can_run) in one C call: the same steps,
        noise draws and plant as closed_loop.simulate (see rti_driver.c), so the same trajectory.
        Returns the loop's raw arrays; closed_loop.simulate turns them into a RunResult."""
        started = time.perf_counter()
        k_max = spec.max_steps
        localisation_rng, control_rng = (
            np.random.default_rng(seed) for seed in np.random.SeedSequence(spec.seed).spawn(2)
        )
        # Drawn in one go: the same numbers, in the same order, as two per step in the loop.
        loc_noise = localisation_rng.normal(0.0, 1.0, (k_max + 1, 2))
        ctrl_noise = control_rng.normal(0.0, 1.0, (max(k_max, 1), 2))
        obstacles = keep_outs(spec).reshape(-1)
        lower, upper = self.bounds(spec.vehicle)
        cfg = spec.controller
        fp = np.array(
            [
                spec.localisation_sigma_m,
                spec.control_noise_rel,
                spec.dt_s,
                spec.stop.goal_position_tol_m,
                spec.stop.goal_rotation_tol_rad,
                cfg.sqp_tol,
                -1.0 if timeout_s is None else timeout_s,
                QP_FEASIBILITY_TOL,
            ]
        )
        integrator = {"euler": 0, "rk4": 1}[spec.plant.integrator]
        ip = np.array([k_max, integrator, cfg.warm_start, cfg.warm_start_duals, cfg.sqp_max_iter], np.int32)
        n = max(k_max, 1)
        true_states, measured = np.zeros((k_max + 1, 3)), np.zeros((k_max + 1, 3))
        commanded, applied, phases = np.zeros((n, 2)), np.zeros((n, 2)), np.zeros((n, 2))
        solve_times, cpu_times, step_times = np.zeros(n), np.zeros(n), np.zeros(n)
        sqp_iterations, qp_iterations, success = (np.zeros(n, np.int32) for _ in range(3))
        result = np.zeros(3, np.int32)
        n_w, n_g = len(self.ocp.shift_w), self._n_g
        prev_plans, prev_duals, prev_earlier = (
            np.zeros((n, n_w)),
            np.zeros((n, n_w + n_g)),
            np.zeros((n, n_w + n_g)),
        )
        prev_flags = np.zeros(n, np.int32)
        arrays = [np.asarray(spec.start, float), np.asarray(spec.target, float), obstacles, lower, upper]
        arrays += [*self._shifts, loc_noise, ctrl_noise, fp, ip, true_states, measured, commanded]
        arrays += [applied, solve_times, cpu_times, phases, sqp_iterations, qp_iterations, success]
        arrays += [step_times, prev_plans, prev_duals, prev_earlier, prev_flags, result]
        if self._closed_loop(self._context, *(a.ctypes.data for a in arrays)) < 0:
            raise RuntimeError("rti_data: the generated QP data function failed")
        steps, reached, timed_out = (int(v) for v in result)
        # Per step, beside the trajectory: CPU time of each solve, its two phases and the wall
        # time of the whole step (C clocks).
        self.last_run_timing = {
            "step_times": step_times[:steps].copy(),
            "cpu_times": cpu_times[:steps].copy(),
            "linearisation_times": phases[:steps, 0].copy(),
            "qp_times": phases[:steps, 1].copy(),
            "qp_iterations": qp_iterations[:steps].copy(),
        }
        return CompiledLoop(
            steps=steps,
            reached=bool(reached),
            timed_out=bool(timed_out),
            wall_time_s=time.perf_counter() - started,
            true_states=true_states[: steps + 1],
            measured_states=measured[: steps + 1],
            commanded=commanded[:steps],
            applied=applied[:steps],
            solve_times=solve_times[:steps],
            cpu_times=cpu_times[:steps],
            phases=phases[:steps],
            iterations=sqp_iterations[:steps].astype(int),
            success=success[:steps].astype(bool),
            previous_plans=prev_plans,
            previous_duals=prev_duals,
            previous_earlier=prev_earlier,
            previous_flags=prev_flags,
            n_w=n_w,
        )
