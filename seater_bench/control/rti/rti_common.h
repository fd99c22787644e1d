/* The compiled real-time iteration of seater_bench.control.rti, part 1 of 3: what the other two share.
 *
 * rti/__init__.py compiles one source: the CasADi-generated stage functions, the sizes (#defines), then
 * rti_common.h, rti_qp.c and rti_driver.c, in this order. Defined in front: NW, NG, NP (sizes of
 * the controls w, the keep-outs g, the parameters p), NSTAGE (the horizon), NOBS (obstacles),
 * RTI_OBS_WIDTH (parameters per obstacle in p: x, y, r, and with moving obstacles x_k, y_k of
 * each stage k = 1..NSTAGE: 3 + 2 NSTAGE), HAS_TERMINAL and RTI_REGULARISATION.
 */
#include <daqp/api.h>
#include <daqp/auxiliary.h>
#include <daqp/daqp.h>
#include <daqp/factorization.h>
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define NC (NW + NG)
#define RTI_INF 1e30
#define RTI_AT_LEAST_1(n) ((n) > 0 ? (n) : 1)
#define RTI_MOVING (RTI_OBS_WIDTH > 3) /* per-stage obstacle centres in p */
#define RTI_NP_STAGE (6 + 3 * NOBS)    /* p of the generated stage functions: (x, y, r) each */
#define NB ((NW + 3) / 4) /* blocks of four columns in a row of NW */
#define RTI_NX 3 /* state and control sizes, and residual rows per stage */
#define RTI_NU 2
#define RTI_NRS (RTI_NX + RTI_NU)
/* The keep-outs of stage k (at x_{k+1}) depend on u_0 .. u_k only: a row's nonzero columns. */
#define RTI_KEEP_OUT_END(row) (RTI_NU * ((row) / RTI_AT_LEAST_1(NOBS)) + RTI_NU)

/* Four doubles, operated on at once (GCC/Clang vector extension: one AVX register where the CPU
 * has them, two SSE2 ones otherwise); loaded unaligned, so no allocation needs aligning. */
typedef double rti_v4 __attribute__((vector_size(32), aligned(8)));

/* The dense kernels (RTI_KERNEL) are short loops over contiguous rows: this part and the two after
 * it are compiled at -O3 (the generated code in front stays at the project's -O1) and, on x86-64,
 * the kernels also for AVX2 + FMA, picked at load time where the CPU has them. */
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC optimize("O3")
#endif
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && __GNUC__ >= 11
#define RTI_KERNEL __attribute__((target_clones("arch=x86-64-v3", "default")))
#else
#define RTI_KERNEL
#endif

typedef struct {
  DAQPWorkspace work;
  DAQPProblem qp;
  DAQPResult result;
  double q[NW], g[RTI_AT_LEAST_1(NG)], f;
  /* As rows of NB blocks, for the kernels of rti_qp.c, each written over what it is formed from
   * (half the memory a solve touches, which the caches lose between control periods):
   * R: H (its upper blocks), then in place its Cholesky factor, then the factor's normalised
   *    inverse (the simple bounds' rows of DAQP's LDP);
   * M: the keep-outs' Jacobian A (zero past each row's NW columns), then the normalised rows of
   *    M = A R^-1, with a_scale[j] * M_j = A_j R^-1 (rti_step_products reads A dw from them). */
  rti_v4 R[NW * NB], M[RTI_AT_LEAST_1(NG * NB)];
  double a_scale[RTI_AT_LEAST_1(NG)];
  unsigned char zero_row[RTI_AT_LEAST_1(NG)]; /* M's row is zero: immutable, never active */
  rti_v4 u[NB]; /* DAQP's u (blocked, zero past NW) */
  const rti_v4 *rows[NC]; /* row i of the LDP's constraints: R's (normalised inverse) or M's */
  double blower[NC], bupper[NC], lam[NC], dw[NW], lbg[RTI_AT_LEAST_1(NG)], ubg[RTI_AT_LEAST_1(NG)];
  int sense[NC];
  const casadi_real **arg;
  casadi_real **res;
  casadi_int *iw;
  casadi_real *w;
} rti_context;


/* ---- The two calls from Python, each with one argument struct mirrored field for field by a
 * ctypes.Structure in rti/__init__.py. rti_layout checks the mirror when the library is loaded:
 * sizeof each struct and the offset of each field, in declaration order (RTI_*_FIELDS). */

/* rti_solve: one SQP / real-time iteration. Arrays: w0, w: NW; p: NP; lbw, ubw, lam_w0, alt_w0,
 * lam_w: NW; lam_g0, alt_g0, lam_g: NG. alt_w0 == NULL: no second guess. */
typedef struct {
  const double *w0, *p, *lbw, *ubw, *lam_w0, *lam_g0;
  const double *alt_w0, *alt_g0; /* the dual guess the previous solve started from, shifted */
  double feasibility_tol;        /* a step whose linearised violation exceeds it has failed */
  double tol;                    /* stop when |dw|_inf < tol */
  int max_iter;                  /* SQP iterations at most */
} rti_solve_inputs;

typedef struct {
  double *w, *lam_w, *lam_g;
  double cost;            /* model cost f + QP cost of the last iteration */
  double step;            /* |dw|_inf of the last iteration */
  double violation;       /* its linearised constraint violation */
  double linearisation_s; /* seconds in rti_linearise, the QP data and bounds */
  double qp_s;            /* seconds in the QP (its LDP, warm start, DAQP) */
  int sqp_iterations, qp_iterations, qp_exitflag;
} rti_solve_outputs;

typedef struct {
  rti_solve_inputs inputs;
  rti_solve_outputs outputs;
} rti_solve_call;

#define RTI_SOLVE_FIELDS(X)                                                                     \
  X(inputs.w0) X(inputs.p) X(inputs.lbw) X(inputs.ubw) X(inputs.lam_w0) X(inputs.lam_g0)       \
  X(inputs.alt_w0) X(inputs.alt_g0) X(inputs.feasibility_tol) X(inputs.tol) X(inputs.max_iter) \
  X(outputs.w) X(outputs.lam_w) X(outputs.lam_g) X(outputs.cost) X(outputs.step)               \
  X(outputs.violation) X(outputs.linearisation_s) X(outputs.qp_s) X(outputs.sqp_iterations)    \
  X(outputs.qp_iterations) X(outputs.qp_exitflag)

/* rti_closed_loop: one whole closed loop (rti_driver.c). K = max_steps; noise draws standard
 * normal: loc_noise (K + 1) x 2, ctrl_noise max(K, 1) x 2. Per step k (arrays sized for K):
 * true/measured (K + 1) x 3, commanded/applied K x 2, phases K x 2 (linearisation, QP), the
 * previous plan K x NW, previous duals and the dual guess their solve started from K x NC each
 * (prev_flags: bit 0 a previous plan, bit 1 previous duals, bit 2 their guess).
 * obstacles: n_obstacles rows of RTI_OBS_WIDTH (x, y, radius, then with moving obstacles the
 * predicted x_k, y_k of each stage), and with moving obstacles one such block per step (K x
 * n_obstacles x RTI_OBS_WIDTH: the step's predictions). choose_obstacles == 0: they are the NOBS
 * of p; else each step the NOBS nearest to the predicted path (by their centres now) take p's
 * slots with their whole rows (rti_choose_obstacles, obstacle_slots.py's twin), empty slots hold
 * `parked` (3 values; at every stage its x, y), and obstacle_slots (K x NOBS) records each step's
 * slots (obstacle index, -1 empty). */
typedef struct {
  const double *start, *target, *obstacles, *parked, *lbw, *ubw;
  const int *shift_w, *shift_g; /* the duals' shift by one stage (NW, NG indices) */
  const double *loc_noise, *ctrl_noise;
  double localisation_sigma, control_noise_rel, dt, goal_position_tol, goal_rotation_tol;
  double sqp_tol, timeout_s /* < 0: none */, feasibility_tol;
  int max_steps, rk4, warm_start, warm_start_duals, sqp_max_iter, n_obstacles, choose_obstacles;
} rti_loop_inputs;

typedef struct {
  double *true_states, *measured_states, *commanded, *applied, *solve_times, *cpu_times, *phases;
  int *sqp_iterations, *qp_iterations, *success;
  double *step_times; /* wall time of the whole step (measure, solve, plant step, record) */
  double *prev_plans, *prev_duals, *prev_earlier;
  int *prev_flags, *obstacle_slots;
  int steps, reached, timed_out;
} rti_loop_outputs;

typedef struct {
  rti_loop_inputs inputs;
  rti_loop_outputs outputs;
} rti_loop_call;

#define RTI_LOOP_FIELDS(X)                                                                        \
  X(inputs.start) X(inputs.target) X(inputs.obstacles) X(inputs.parked) X(inputs.lbw)            \
  X(inputs.ubw)                                                                                   \
  X(inputs.shift_w) X(inputs.shift_g) X(inputs.loc_noise) X(inputs.ctrl_noise)                   \
  X(inputs.localisation_sigma) X(inputs.control_noise_rel) X(inputs.dt)                          \
  X(inputs.goal_position_tol) X(inputs.goal_rotation_tol) X(inputs.sqp_tol) X(inputs.timeout_s)  \
  X(inputs.feasibility_tol) X(inputs.max_steps) X(inputs.rk4) X(inputs.warm_start)               \
  X(inputs.warm_start_duals) X(inputs.sqp_max_iter) X(inputs.n_obstacles)                        \
  X(inputs.choose_obstacles) X(outputs.true_states)                                               \
  X(outputs.measured_states) X(outputs.commanded) X(outputs.applied) X(outputs.solve_times)      \
  X(outputs.cpu_times) X(outputs.phases) X(outputs.sqp_iterations) X(outputs.qp_iterations)      \
  X(outputs.success) X(outputs.step_times) X(outputs.prev_plans) X(outputs.prev_duals)           \
  X(outputs.prev_earlier) X(outputs.prev_flags) X(outputs.obstacle_slots) X(outputs.steps)       \
  X(outputs.reached)                                                                              \
  X(outputs.timed_out)
