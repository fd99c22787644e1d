"""A Gauss-Newton SQP whose QPs
go to a CasADi conic plugin; with one iteration per control step it is the real-time iteration
(RTI). The Gauss-Newton Hessian 2 J_r' J_r of the least-squares cost ||r(w)||^2 is positive
semi-definite by construction, so every QP is convex (the exact Hessian of the Lagrangian is not:
a full-Newton SQP diverges on the obstacle case).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import casadi as ca
import numpy as np

from .codegen import compiled_function
from .controller import NMPCController
from .protocol import Plan, StepProblem
from .solver_options import QP_DEFAULTS, nested_options

# than this (the constraints are squared distances in m^2, the dynamics in m and rad).
QP_FEASIBILITY_TOL = 1e-6
# Added to the Gauss-Newton Hessian's diagonal: states without a cost (x_N in multiple shooting
# with no terminal cost) would otherwise make it singular, which some QP solvers reject.
GN_REGULARISATION = 1e-8


class GaussNewtonSQP(NMPCController):
    """Gauss-Newton SQP: each iteration one convex QP in the step dw, solved by a conic plugin.

    QP: min 0.5 dw' H dw + q' dw  s.t.  lbg - g(w) <= J_g dw <= ubg - g(w),  lbw - w <= dw <= ubw - w,
    with H = 2 J_r' J_r (+ a tiny regularisation), q = 2 J_r' r at the current w. The whole
    iteration (QP data, QP solve, new iterate, model cost, step size and linearised feasibility)
    is one CasADi Function, so an iteration is one call from Python. With jit the QP data function
    is generated as C, compiled and cached (see codegen)."""

    def _setup(self) -> None:
        ocp, cfg = self.ocp, self.structure.controller
        w, p = ocp.w, ocp.p
        # Interpreted, the products J_r' J_r and J_r' r are cheapest as matrix operations of the
        # iteration function (written out as scalar SX operations they are ~10x more to evaluate).
        # Compiled (jit), the scalar form is cheapest: it multiplies only the structural non-zeros
        # of J_r, at the price of ~10x more C code to compile once.
        jac_r, jac_g = ca.jacobian(ocp.residual, w), ca.jacobian(ocp.g, w)
        if cfg.jit:
            hessian = 2 * ca.mtimes(jac_r.T, jac_r) + GN_REGULARISATION * ca.SX.eye(w.shape[0])
            products = [hessian, 2 * ca.mtimes(jac_r.T, ocp.residual), ca.sumsqr(ocp.residual)]
            data = ca.Function(
                "qp_data", [w, p], [*products, ocp.g, jac_g], ["w", "p"], ["h", "q", "f", "g", "a"]
            )
            data, self.compiled_now = compiled_function(data)
        else:
            data = ca.Function("qp_data", [w, p], [ocp.residual, jac_r, ocp.g, jac_g])
        hessian_sparsity = ca.mtimes(jac_r.T, jac_r).sparsity() + ca.Sparsity.diag(w.shape[0])
        assert cfg.qp_solver is not None  # the schema requires one for sqp_gn
        options = {**QP_DEFAULTS[cfg.qp_solver], **nested_options(cfg.solver_options), "error_on_fail": False}
        if cfg.qp_solver == "hpipm":
            assert ocp.hpipm_structure is not None  # hpipm needs multiple shooting, which sets it
            options.update(ocp.hpipm_structure)
        qp = ca.conic("qp", cfg.qp_solver, {"h": hessian_sparsity, "a": jac_g.sparsity()}, options)

        n_w, n_g = w.shape[0], ocp.g.shape[0]
        W, Pm = ca.MX.sym("w", n_w), ca.MX.sym("p", p.shape[0])
        LBW, UBW = ca.MX.sym("lbw", n_w), ca.MX.sym("ubw", n_w)
        LAM_W, LAM_G = ca.MX.sym("lam_w", n_w), ca.MX.sym("lam_g", n_g)
        if cfg.jit:
            lin_out = data(W, Pm)
        else:
            r, jr, g, a = data(W, Pm)
            h = 2 * ca.mtimes(jr.T, jr) + GN_REGULARISATION * ca.MX.eye(n_w)
            lin_out = [h, 2 * ca.mtimes(jr.T, r), ca.sumsqr(r), g, a]
        # An iteration is two calls, so its phases can be timed apart (as acados' time_lin and
        # time_qp): linearisation (QP data at w) and the QP with the new iterate. The QP data
        # pass between them through numpy buffers unchanged, so the arithmetic is the same.
        linearise = ca.Function("sqp_gn_linearise", [W, Pm], lin_out)
        H, Q, F, G, A = (ca.MX.sym(name, linearise.sparsity_out(i)) for i, name in enumerate("hqfga"))
        lba, uba = ca.DM(ocp.lbg) - G, ca.DM(ocp.ubg) - G
        sol = qp(h=H, g=Q, a=A, lba=lba, uba=uba, lbx=LBW - W, ubx=UBW - W, lam_x0=LAM_W, lam_a0=LAM_G)
        step = sol["x"]
        ax = ca.mtimes(A, step)
        violation = ca.mmax(
            ca.vertcat(0, lba - ax, ax - uba, (LBW - W) - step, step - (UBW - W))
            if n_g
            else ca.vertcat(0, (LBW - W) - step, step - (UBW - W))
        )
        qp_step = ca.Function(
            "sqp_gn_qp_step",
            [W, LBW, UBW, LAM_W, LAM_G, H, Q, F, G, A],
            [W + step, sol["lam_x"], sol["lam_a"], F + sol["cost"], ca.norm_inf(step), violation],
        )
        # Called through buffers: numpy arrays bound once to their inputs and outputs, so a call
        # converts nothing (a plain call spends ~40 us per call on argument conversion).
        self._inputs = [np.zeros(n) for n in (n_w, p.shape[0], n_w, n_w, n_w, n_g)]
        self._outputs = [np.zeros(n) for n in (n_w, n_w, n_g, 1, 1, 1)]
        self._qp_data = [np.zeros(linearise.nnz_out(i)) for i in range(5)]
        w_in, p_in, lbw_in, ubw_in, lam_w_in, lam_g_in = self._inputs
        self._lin_buffer, self._linearise = self._bind(linearise, [w_in, p_in], self._qp_data)
        qp_args = [w_in, lbw_in, ubw_in, lam_w_in, lam_g_in, *self._qp_data]
        self._qp_buffer, self._qp_step = self._bind(qp_step, qp_args, self._outputs)
        self._n_g = n_g
        # First calls allocate the QP solver's memory: charged to the build.
        self._linearise()
        self._qp_step()

    @staticmethod
    def _bind(
        function: ca.Function, inputs: list[np.ndarray], outputs: list[np.ndarray]
    ) -> tuple[ca.FunctionBuffer, Callable[[], None]]:
        buffer, trigger = function.buffer()
        # (ignore: numpy's stubs declare the buffer protocol, __buffer__, from Python 3.12 only)
        for index, array in enumerate(inputs):
            buffer.set_arg(index, memoryview(array))  # type: ignore[arg-type]
        for index, array in enumerate(outputs):
            buffer.set_res(index, memoryview(array))  # type: ignore[arg-type]
        return buffer, trigger

    def solve(self, problem: StepProblem) -> Plan:
        entered = time.perf_counter_ns()
        cfg = self.structure.controller
        w_in, lam_w_in, lam_g_in = self._inputs[0], self._inputs[4], self._inputs[5]
        w_out, lam_w_out, lam_g_out, cost, step, violation = self._outputs
        self._load_inputs(self._inputs, problem)
        iterations, success, lin_ns, qp_ns = 0, True, 0, 0
        linearise, qp_step, clock = self._linearise, self._qp_step, time.perf_counter_ns
        cpu_started, started = time.thread_time_ns(), clock()
        for iterations in range(1, cfg.sqp_max_iter + 1):
            t0 = clock()
            linearise()
            t1 = clock()
            qp_step()
            lin_ns, qp_ns = lin_ns + (t1 - t0), qp_ns + (clock() - t1)
            if not violation[0] <= QP_FEASIBILITY_TOL:  # also catches NaN
                success = False
                break
            if step[0] < cfg.sqp_tol or iterations == cfg.sqp_max_iter:
                break
            w_in[:], lam_w_in[:], lam_g_in[:] = w_out, lam_w_out, lam_g_out
        finished = clock()
        cpu = (time.thread_time_ns() - cpu_started) * 1e-9
        success = success and math.isfinite(w_out.sum())
        status = "QP_Succeeded" if success else "QP_Failed"
        controls = w_out[self.ocp.control_index]
        duals_out = (lam_w_out.copy(), lam_g_out.copy())
        python_ns = time.perf_counter_ns() - entered - lin_ns - qp_ns
        phases = (lin_ns * 1e-9, qp_ns * 1e-9, python_ns * 1e-9)
        elapsed = (finished - started) * 1e-9
        return Plan(controls, float(cost[0]), success, status, iterations, elapsed, duals_out, cpu, phases)
