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
disk by codegen like every jit build, and called through ctypes with one argument struct per
call (SolveCall, LoopCall: mirrors of rti_common.h's, their layout checked at load). rti_qp.c
reads DAQP's workspace, so it is compiled only against a DAQP it was verified with
(unverified_daqp); build_controller falls back to the plugin path otherwise. Internals:
docs/rti-internals.md.

Plan.solve_time_s is the wall clock of that one C call. The C side also times its two phases:
`last_phase_times` holds (linearisation incl. QP data and bounds, QP) of the last solve, in seconds.
"""

from __future__ import annotations

import ctypes
import functools
import math
import os
import time
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from ...errors import SeaterBenchError
from ...scenario.spec import RunSpec
from ..codegen import compiled_library
from ..controller import NMPCController
from ..guesses import keep_outs
from ..model import CONTROL_DIM, STATE_DIM, euler_step, rate_casadi
from ..obstacle_slots import EMPTY_SLOT, PARKED_KEEP_OUT
from ..ocp import (
    OCP,
    Structure,
    keep_out_constraints,
    single_shooting_layout,
    sqrt_weights,
    stage_error,
    transcribe,
)
from ..prediction import ObstaclePredictor
from ..protocol import CompiledLoop, Plan, RTIDuals, StepProblem
from ..sqp import GN_REGULARISATION, QP_FEASIBILITY_TOL
from .abi import (  # noqa: F401 - re-exported
    DOUBLE_P,
    INT_P,
    LoopCall,
    LoopInputs,
    LoopOutputs,
    SolveCall,
    SolveInputs,
    SolveOutputs,
    check_layout,
    layout,
    pointer,
)
from .coverage import refusal
from .toolchain import (  # noqa: F401 - re-exported: the compiled RTI's public face
    CFLAGS_ENV,
    VERIFIED_DAQP,
    UnverifiedDAQPWarning,
    casadi_version,
    daqp_flags,
    daqp_headers_digest,
    extra_cflags,
    unverified_daqp,
    warn_fallback,
)

# The C side, in the order it is compiled after the generated code (see rti_common.h).
C_SOURCES = tuple(Path(__file__).with_name(name) for name in ("rti_common.h", "rti_qp.c", "rti_driver.c"))


_CONTROL = Path(__file__).parent.parent
_GENERATOR_SOURCES = (
    *(_CONTROL / name for name in ("ocp.py", "controller.py", "protocol.py", "sqp.py", "model.py")),
    Path(__file__),
    Path(__file__).with_name("toolchain.py"),
    Path(__file__).with_name("abi.py"),
    *C_SOURCES,
)
_IGNORE_UNUSED_PARAMETERS = (
    '#pragma GCC diagnostic push\n#pragma GCC diagnostic ignored "-Wunused-parameter"\n'
)


def stage_functions(structure: Structure) -> list[ca.Function]:
    """rti_stage(x, u, p) -> (x_next, A, B, r, R_x, R_u, g, G_x) and, with a terminal weight,
    rti_terminal(x, p) -> (r_N, R_N): one stage of single shooting's rollout, from the pieces
    ocp.single_shooting_ocp builds it of (the Euler step of eq. 3, the stage residual
    [sqrt(Q) e(x), sqrt(R) u], the keep-outs at the next state), with their Jacobians; every
    output dense. p: x0, target, (x, y, radius) per obstacle (with moving obstacles the driver
    fills in each stage's predicted centres from the OCP's longer p: RTI_OBS_WIDTH)."""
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
        reason = unverified_daqp()
        if reason is not None:  # build_controller falls back to GaussNewtonSQP instead
            raise SeaterBenchError(f"controller.jit with qp_solver daqp: {reason}")
        ocp, cfg, structure = self.ocp, self.structure.controller, self.structure
        width = structure.obstacle_width  # (x, y, r), and with moving obstacles 2 per stage
        n_w, n_g, n_p = len(ocp.shift_w), len(ocp.shift_g), 6 + width * structure.n_obstacles
        suffix = "_moving" if structure.moving else ""  # another build: per-stage centres
        name = f"rti_N{structure.horizon}_obs{structure.n_obstacles}{suffix}"

        def generate(folder: Path) -> Path:
            generator = ca.CodeGenerator("rti_stage.c", {"with_header": False})
            for function in stage_functions(structure):
                generator.add(function)
            generator.generate(str(folder) + os.sep)
            source = folder / f"{name}.c"
            defines: dict[str, object] = {"NW": n_w, "NG": n_g, "NP": n_p, "NSTAGE": structure.horizon}
            defines |= {"NOBS": structure.n_obstacles, "RTI_OBS_WIDTH": width}
            defines["HAS_TERMINAL"] = int(cfg.terminal_Q is not None)
            defines["RTI_REGULARISATION"] = repr(GN_REGULARISATION)
            sizes = "".join(f"#define {key} {value}\n" for key, value in defines.items())
            # CasADi's generated functions leave parameters unused (iw, w, mem): not ours to warn of.
            generated = (folder / "rti_stage.c").read_text()
            generated = f"{_IGNORE_UNUSED_PARAMETERS}{generated}#pragma GCC diagnostic pop\n"
            parts = [generated, sizes, *(part.read_text() for part in C_SOURCES)]
            source.write_text("".join(parts))
            return source

        # Found in the cache by what the code is generated from (this structure and the source
        # of the modules that write the OCP), so a cached build generates nothing.
        shape = (cfg.Q, cfg.R, cfg.terminal_Q)
        key = repr((structure.dt_s, structure.horizon, structure.n_obstacles, shape))
        key += ", moving" if structure.moving else ""
        key += "".join(source.read_text() for source in _GENERATOR_SOURCES)
        library_path, self.compiled_now = compiled_library(name, generate, daqp_flags() + extra_cflags(), key)
        library = ctypes.CDLL(str(library_path))
        check_layout(library, library_path, (SolveCall, LoopCall))
        library.rti_new.restype = ctypes.c_void_p
        library.rti_new.argtypes = [DOUBLE_P, DOUBLE_P]
        library.rti_free.argtypes = [ctypes.c_void_p]
        library.rti_solve_call_run.restype = ctypes.c_int
        library.rti_solve_call_run.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
        library.rti_closed_loop.restype = ctypes.c_int
        library.rti_closed_loop.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
        self._library = library
        lbg, ubg = (np.ascontiguousarray(b, dtype=float) for b in (ocp.lbg, ocp.ubg))
        self._context = library.rti_new(pointer(lbg), pointer(ubg))
        if not self._context:
            raise MemoryError("rti_new: out of memory")
        self._free = library.rti_free  # kept: module globals may be gone when __del__ runs
        # The buffers solve() fills and reads, bound once into the call's struct.
        self._w0, self._p, self._lbw, self._ubw = np.zeros(n_w), np.zeros(n_p), np.zeros(n_w), np.zeros(n_w)
        self._lam_w0, self._lam_g0 = np.zeros(n_w), np.zeros(n_g)
        self._alt_w0, self._alt_g0 = np.zeros(n_w), np.zeros(n_g)
        self._w, self._lam_w, self._lam_g = np.zeros(n_w), np.zeros(n_w), np.zeros(n_g)
        call = SolveCall()
        for field in ("w0", "p", "lbw", "ubw", "lam_w0", "lam_g0", "alt_w0", "alt_g0"):
            setattr(call.inputs, field, pointer(getattr(self, f"_{field}")))
        call.inputs.feasibility_tol, call.inputs.tol = QP_FEASIBILITY_TOL, cfg.sqp_tol
        call.inputs.max_iter = cfg.sqp_max_iter
        for field in ("w", "lam_w", "lam_g"):
            setattr(call.outputs, field, pointer(getattr(self, f"_{field}")))
        self._solve_call = call  # and its two halves' wrappers, made once (each access makes one)
        self._solve_inputs, self._solve_outputs = call.inputs, call.outputs
        # Its own pointer: a pointer read from the struct would share the field's memory.
        self._alt_w0_pointer = pointer(self._alt_w0)
        self._call = functools.partial(library.rti_solve_call_run, self._context, ctypes.addressof(call))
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

    def solve(self, problem: StepProblem) -> Plan:
        entered = time.perf_counter()
        inputs = [self._w0, self._p, self._lbw, self._ubw, self._lam_w0, self._lam_g0]
        self._load_inputs(inputs, problem)
        duals = problem.duals
        # _load_inputs shifted the duals into lam_w0, lam_g0 (with warm_start_duals); the second
        # guess is the dual guess those duals' solve started from, shifted once more.
        guessed = duals is not None and self.structure.controller.warm_start_duals
        second = self._dual_guess(getattr(duals, "earlier", None))
        self._solve_inputs.alt_w0 = self._alt_w0_pointer if second is not None else None
        if second is not None:
            self._alt_w0[:], self._alt_g0[:] = second
        cpu_started, started = time.thread_time_ns(), time.perf_counter()
        failed = self._call()
        elapsed = time.perf_counter() - started
        cpu = (time.thread_time_ns() - cpu_started) * 1e-9
        if failed < 0:
            raise RuntimeError("rti_data: the generated QP data function failed")
        outputs = self._solve_outputs
        success = not failed and math.isfinite(self._w.sum())
        self.last_phase_times = (outputs.linearisation_s, outputs.qp_s)
        self.last_qp_iterations = outputs.qp_iterations
        return Plan(
            self._w[self.ocp.control_index],
            outputs.cost,
            success,
            "QP_Succeeded" if success else "QP_Failed",
            outputs.sqp_iterations,
            elapsed,
            RTIDuals(
                self._lam_w.copy(),
                self._lam_g.copy(),
                (self._lam_w0.copy(), self._lam_g0.copy()) if guessed else None,
            ),
            cpu,
            # As GaussNewtonSQP's: the third phase is the rest of solve() (Python, the ctypes call
            # and the SQP bookkeeping in C).
            (*self.last_phase_times, time.perf_counter() - entered - sum(self.last_phase_times)),
        )

    def can_run(self, spec: RunSpec) -> bool:
        """Whether run_closed_loop may run this spec (else closed_loop's Python loop does): only
        where the allow-list covers every field of it (coverage.py), and for this build."""
        return Structure.of(spec) == self.structure and refusal(spec) is None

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
        obstacles = keep_outs(spec)
        n_obstacles = len(obstacles)
        if self.structure.moving:  # each step's predictions (K, M, 3 + 2N), as Steering makes them
            predictor = ObstaclePredictor(spec)
            obstacles = np.array([predictor.parameters() for _ in range(max(k_max, 1))], dtype=float)
        choose = spec.controller.max_obstacles is not None
        parked = np.array(PARKED_KEEP_OUT, dtype=float)
        lower, upper = self.bounds(spec.vehicle)
        cfg = spec.controller
        n = max(k_max, 1)
        n_w, n_g = len(self.ocp.shift_w), self._n_g
        start, target = np.asarray(spec.start, float), np.asarray(spec.target, float)
        true_states, measured = np.zeros((k_max + 1, 3)), np.zeros((k_max + 1, 3))
        commanded, applied, phases = np.zeros((n, 2)), np.zeros((n, 2)), np.zeros((n, 2))
        solve_times, cpu_times, step_times = np.zeros(n), np.zeros(n), np.zeros(n)
        sqp_iterations, qp_iterations, success = (np.zeros(n, np.int32) for _ in range(3))
        prev_plans, prev_duals, prev_earlier = (
            np.zeros((n, n_w)),
            np.zeros((n, n_w + n_g)),
            np.zeros((n, n_w + n_g)),
        )
        prev_flags = np.zeros(n, np.int32)
        obstacle_slots = np.full((n, max(self.structure.n_obstacles, 1)), EMPTY_SLOT, np.int32)
        call = LoopCall()
        inputs, outputs = call.inputs, call.outputs
        inputs.start, inputs.target, inputs.obstacles = pointer(start), pointer(target), pointer(obstacles)
        inputs.parked, inputs.n_obstacles, inputs.choose_obstacles = pointer(parked), n_obstacles, choose
        inputs.lbw, inputs.ubw = pointer(lower), pointer(upper)
        inputs.shift_w, inputs.shift_g = (pointer(shift, INT_P) for shift in self._shifts)
        inputs.loc_noise, inputs.ctrl_noise = pointer(loc_noise), pointer(ctrl_noise)
        inputs.localisation_sigma, inputs.control_noise_rel = (
            spec.localisation_sigma_m,
            spec.control_noise_rel,
        )
        inputs.dt = spec.dt_s
        inputs.goal_position_tol = spec.stop.goal_position_tol_m
        inputs.goal_rotation_tol = spec.stop.goal_rotation_tol_rad
        inputs.sqp_tol, inputs.feasibility_tol = cfg.sqp_tol, QP_FEASIBILITY_TOL
        inputs.timeout_s = -1.0 if timeout_s is None else timeout_s
        inputs.max_steps, inputs.rk4 = k_max, {"euler": 0, "rk4": 1}[spec.plant.integrator]
        inputs.warm_start, inputs.warm_start_duals = cfg.warm_start, cfg.warm_start_duals
        inputs.sqp_max_iter = cfg.sqp_max_iter
        for name, array in {
            "true_states": true_states,
            "measured_states": measured,
            "commanded": commanded,
            "applied": applied,
            "solve_times": solve_times,
            "cpu_times": cpu_times,
            "phases": phases,
            "step_times": step_times,
            "prev_plans": prev_plans,
            "prev_duals": prev_duals,
            "prev_earlier": prev_earlier,
        }.items():
            setattr(outputs, name, pointer(array))
        for name, counts in {
            "sqp_iterations": sqp_iterations,
            "qp_iterations": qp_iterations,
            "success": success,
            "prev_flags": prev_flags,
            "obstacle_slots": obstacle_slots,
        }.items():
            setattr(outputs, name, pointer(counts, INT_P))
        if self._closed_loop(self._context, ctypes.addressof(call)) < 0:
            raise RuntimeError("rti_data: the generated QP data function failed")
        steps, reached, timed_out = outputs.steps, outputs.reached, outputs.timed_out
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
            obstacle_slots=obstacle_slots[:steps].astype(int) if choose else None,
            obstacle_rows=obstacles[:steps] if self.structure.moving else None,
        )
