/* The Gauss-Newton SQP / real-time iteration of seater_bench.rti in one C call.
 *
 * Appended (by rti.py) to two small CasADi-generated functions of one stage of single shooting's
 * rollout: rti_stage(x, u, p) -> (x_next, A, B, r, R_x, R_u, g, G_x) (the Euler step x_next and
 * its Jacobians A, B; the stage's least-squares residual r and its Jacobians; the keep-outs g at
 * x_next and their Jacobian) and rti_terminal(x, p) -> (r_N, R_N) (with a terminal weight). From
 * them this file condenses (rti_linearise: the states' sensitivities to the controls, stage by
 * stage) and forms the Gauss-Newton QP in the step dw of the controls w (H = 2 J_r' J_r +
 * regularisation, q = 2 J_r' r, f = ||r||^2, A = J_g),
 *     min 0.5 dw' H dw + q' dw  s.t.  lbw - w <= dw <= ubw - w,  lbg - g <= A dw <= ubg - g,
 * and solves it with DAQP (the library CasADi ships) through its C API: the workspace is allocated
 * once per context and only updated afterwards, and the working set starts from the constraints
 * the given multipliers mark as active (the caller passes the previous solution's, shifted one
 * stage). Nothing else carries over between calls: the same inputs give the same outputs.
 * Defined in front of this file: NW, NG, NP (sizes of w, g, p), NSTAGE (the horizon), NOBS,
 * HAS_TERMINAL and RTI_REGULARISATION.
 */
#include <daqp/api.h>
#include <daqp/auxiliary.h>
#include <daqp/daqp.h>
#include <daqp/factorization.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define NC (NW + NG)
#define RTI_INF 1e30
#define RTI_AT_LEAST_1(n) ((n) > 0 ? (n) : 1)
#define NB ((NW + 3) / 4) /* blocks of four columns in a row of NW */
#define RTI_NX 3 /* state and control sizes, and residual rows per stage */
#define RTI_NU 2
#define RTI_NRS (RTI_NX + RTI_NU)
/* The keep-outs of stage k (at x_{k+1}) depend on u_0 .. u_k only: a row's nonzero columns. */
#define RTI_KEEP_OUT_END(row) (RTI_NU * ((row) / NOBS) + RTI_NU)

/* Four doubles, operated on at once (GCC/Clang vector extension: one AVX register where the CPU
 * has them, two SSE2 ones otherwise); loaded unaligned, so no allocation needs aligning. */
typedef double rti_v4 __attribute__((vector_size(32), aligned(8)));

/* The dense kernels below are short loops over contiguous rows: compiled at -O3 (the generated
 * code in front stays at the project's -O1) and, on x86-64, also for AVX2 + FMA, picked at load
 * time where the CPU has them. */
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
  double q[NW], A[RTI_AT_LEAST_1(NG * NW)], g[RTI_AT_LEAST_1(NG)], f;
  rti_v4 Hb[NW * NB]; /* H as rows of NB blocks */
  /* H's Cholesky factor R, then its normalised inverse (the simple bounds' rows of DAQP's LDP),
   * and the normalised rows of M: as rows of NB blocks, for the vectorised kernels below */
  rti_v4 R[NW * NB], M[RTI_AT_LEAST_1(NG * NB)];
  rti_v4 u[NB]; /* DAQP's u (blocked, zero past NW) */
  const rti_v4 *rows[NC]; /* row i of the LDP's constraints: R's (normalised inverse) or M's */
  double blower[NC], bupper[NC], lam[NC], dw[NW], lbg[RTI_AT_LEAST_1(NG)], ubg[RTI_AT_LEAST_1(NG)];
  int sense[NC];
  const casadi_real **arg;
  casadi_real **res;
  casadi_int *iw;
  casadi_real *w;
} rti_context;

static double rti_now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static double rti_clamp(double value) {
  return value > RTI_INF ? RTI_INF : (value < -RTI_INF ? -RTI_INF : value);
}

static void rti_free_buffers(rti_context *c) {
  free(c->arg);
  free(c->res);
  free(c->iw);
  free(c->w);
  free(c);
}

CASADI_SYMBOL_EXPORT void *rti_new(const double *lbg, const double *ubg) {
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  rti_context *c = (rti_context *)calloc(1, sizeof(rti_context));
  if (!c) return 0;
  rti_stage_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
#if HAS_TERMINAL
  { /* one working memory for both functions */
    casadi_int a, r, i, w;
    rti_terminal_work(&a, &r, &i, &w);
    if (a > sz_arg) sz_arg = a;
    if (r > sz_res) sz_res = r;
    if (i > sz_iw) sz_iw = i;
    if (w > sz_w) sz_w = w;
  }
#endif
  c->arg = (const casadi_real **)calloc(sz_arg > 0 ? sz_arg : 1, sizeof(casadi_real *));
  c->res = (casadi_real **)calloc(sz_res > 0 ? sz_res : 1, sizeof(casadi_real *));
  c->iw = (casadi_int *)calloc(sz_iw > 0 ? sz_iw : 1, sizeof(casadi_int));
  c->w = (casadi_real *)calloc(sz_w > 0 ? sz_w : 1, sizeof(casadi_real));
  if (NG > 0) {
    memcpy(c->lbg, lbg, NG * sizeof(double));
    memcpy(c->ubg, ubg, NG * sizeof(double));
  }
  c->qp.n = NW;
  c->qp.m = NC;
  c->qp.ms = NW;
  c->qp.f = c->q;
  c->qp.A = c->A;
  c->qp.blower = c->blower;
  c->qp.bupper = c->bupper;
  c->qp.sense = c->sense;
  c->result.x = c->dw;
  c->result.lam = c->lam;
  {
    int i;
    for (i = 0; i < NC; ++i) c->rows[i] = i < NW ? c->R + i * NB : c->M + (i - NW) * NB;
  }
  { /* DAQP's workspace, set up on a stand-in QP (H = I + 0.1 ones: not diagonal, so that DAQP
     * allocates a full Rinv). Its LDP is this file's from then on (rti_form_ldp, rti_update_v_d):
     * DAQP's own update, which would read qp.H, never runs. */
    int i, j, flag;
    double *hessian = (double *)malloc(NW * NW * sizeof(double));
    if (!hessian) {
      rti_free_buffers(c);
      return 0;
    }
    for (i = 0; i < NW; ++i)
      for (j = 0; j < NW; ++j) hessian[i * NW + j] = i == j ? 1.1 : 0.1;
    for (i = 0; i < NC; ++i) {
      c->blower[i] = -1;
      c->bupper[i] = 1;
    }
    c->qp.H = hessian;
    c->work.settings = 0;
    flag = setup_daqp(&c->qp, &c->work, &c->result.setup_time);
    free(hessian);
    c->qp.H = 0;
    if (flag < 0) {
      rti_free_buffers(c);
      return 0;
    }
  }
  return c;
}

CASADI_SYMBOL_EXPORT void rti_free(void *handle) {
  rti_context *c = (rti_context *)handle;
  if (!c) return;
  free_daqp_workspace(&c->work);
  free_daqp_ldp(&c->work);
  rti_free_buffers(c);
}

/* Constraint states from multipliers in CasADi's sign convention (< 0: at the lower bound, > 0:
 * at the upper bound); equality rows are always active and immutable. */
static void rti_sense(rti_context *c, const double *lam_w, const double *lam_g) {
  int i;
  for (i = 0; i < NC; ++i) {
    double lam = i < NW ? lam_w[i] : lam_g[i - NW];
    if (c->blower[i] == c->bupper[i]) c->sense[i] = ACTIVE | IMMUTABLE;
    else if (lam < 0 && c->blower[i] > -RTI_INF) c->sense[i] = ACTIVE | LOWER;
    else if (lam > 0 && c->bupper[i] < RTI_INF) c->sense[i] = ACTIVE;
    else c->sense[i] = 0;
  }
}

/* One row of the residual's Jacobian (nonzero in its first `end` columns) and its residual into
 * the Gauss-Newton QP data: f += r^2, q += 2 r row', H += 2 row' row (H blocked; for each column
 * i only the blocks from i's on, the rest is mirrored by rti_finish_hessian). */
static inline void rti_add_residual_row(rti_context *c, const rti_v4 *row, int end, double r) {
  const int last_block = (end - 1) / 4;
  int i, b;
  c->f += r * r;
  for (i = 0; i < end; ++i) {
    const double a = 2.0 * ((const double *)row)[i];
    if (a == 0) continue;
    c->q[i] += a * r;
    for (b = i / 4; b <= last_block; ++b) c->Hb[i * NB + b] += a * row[b];
  }
}

/* H's lower triangle left of each diagonal block from the upper one, and the regularisation. */
static void rti_finish_hessian(rti_context *c) {
  int i, j;
  for (i = 0; i < NW; ++i) {
    double *h = (double *)(c->Hb + i * NB);
    h[i] += RTI_REGULARISATION;
    for (j = 0; j < 4 * (i / 4); ++j) h[j] = ((const double *)(c->Hb + j * NB))[i];
  }
}

/* Single shooting's rollout from x_0 = p[0:3] at the controls w, condensed into the QP data:
 * x_{k+1} = F(x_k, u_k) with the sensitivities S_k = dx_k/dw (S_{k+1} = A_k S_k + B_k E_k, E_k
 * picking u_k); the residual's Jacobian rows R_x S_k + R_u E_k go straight into H, q and f, the
 * keep-outs' rows G_x S_{k+1} into A. S_k is nonzero in the columns of u_0 .. u_{k-1} only, so
 * stage k touches the first RTI_NU (k + 1) columns: O(N^2) work, and generated code of one stage
 * whatever N. Returns nonzero if a generated function failed. CasADi's dense outputs are
 * column-major. */
RTI_KERNEL static int rti_linearise(rti_context *c, const double *w, const double *p) {
  double x[RTI_NX], x_next[RTI_NX], a[RTI_NX * RTI_NX], b[RTI_NX * RTI_NU], r[RTI_NRS], rx[RTI_NRS * RTI_NX], ru[RTI_NRS * RTI_NU];
  double gx[RTI_AT_LEAST_1(NOBS * RTI_NX)];
  rti_v4 sens[RTI_NX * NB], next[RTI_NX * NB], row[NB];
  int k, i, j, l, block;
  memcpy(x, p, sizeof(x));
  memset(sens, 0, sizeof(sens));
  memset(next, 0, sizeof(next));
  memset(c->Hb, 0, sizeof(c->Hb));
  memset(c->q, 0, sizeof(c->q));
  c->f = 0;
  for (k = 0; k < NSTAGE; ++k) {
    const int columns = RTI_NU * k + RTI_NU, blocks = (columns + 3) / 4;
    c->arg[0] = x;
    c->arg[1] = w + RTI_NU * k;
    c->arg[2] = p;
    c->res[0] = x_next;
    c->res[1] = a;
    c->res[2] = b;
    c->res[3] = r;
    c->res[4] = rx;
    c->res[5] = ru;
    c->res[6] = c->g + NOBS * k;
    c->res[7] = gx;
    if (rti_stage(c->arg, c->res, c->iw, c->w, 0)) return 1;
    for (i = 0; i < RTI_NRS; ++i) { /* the residual rows: R_x S_k + R_u E_k */
      for (block = 0; block < blocks; ++block) {
        rti_v4 sum = {0, 0, 0, 0};
        for (l = 0; l < RTI_NX; ++l) sum += rx[i + RTI_NRS * l] * sens[l * NB + block];
        row[block] = sum;
      }
      for (j = 0; j < RTI_NU; ++j) ((double *)row)[RTI_NU * k + j] += ru[i + RTI_NRS * j];
      rti_add_residual_row(c, row, columns, r[i]);
    }
    for (i = 0; i < RTI_NX; ++i) { /* S_{k+1} = A_k S_k + B_k E_k */
      for (block = 0; block < blocks; ++block) {
        rti_v4 sum = {0, 0, 0, 0};
        for (l = 0; l < RTI_NX; ++l) sum += a[i + RTI_NX * l] * sens[l * NB + block];
        next[i * NB + block] = sum;
      }
      for (j = 0; j < RTI_NU; ++j) ((double *)(next + i * NB))[RTI_NU * k + j] += b[i + RTI_NX * j];
    }
    memcpy(sens, next, sizeof(sens));
    for (i = 0; i < NOBS; ++i) { /* the keep-out rows: G_x S_{k+1} */
      double *keep_out = c->A + (NOBS * k + i) * NW;
      for (j = 0; j < columns; ++j) {
        double sum = 0;
        for (l = 0; l < RTI_NX; ++l) sum += gx[i + NOBS * l] * ((const double *)(sens + l * NB))[j];
        keep_out[j] = sum;
      }
    }
    memcpy(x, x_next, sizeof(x));
  }
#if HAS_TERMINAL
  c->arg[0] = x;
  c->arg[1] = p;
  c->res[0] = r;
  c->res[1] = rx;
  if (rti_terminal(c->arg, c->res, c->iw, c->w, 0)) return 1;
  for (i = 0; i < RTI_NX; ++i) {
    for (block = 0; block < NB; ++block) {
      rti_v4 sum = {0, 0, 0, 0};
      for (l = 0; l < RTI_NX; ++l) sum += rx[i + RTI_NX * l] * sens[l * NB + block];
      row[block] = sum;
    }
    rti_add_residual_row(c, row, NW, r[i]);
  }
#endif
  rti_finish_hessian(c);
  return 0;
}

/* DAQP's LDP of the QP, as its update_ldp(UPDATE_Rinv | UPDATE_M, ...) forms it (DAQP 0.5, the
 * version CasADi ships: R'R = H + eps_prox I, Rinv = R^-1, M = A Rinv, each row of Rinv and of M
 * normalised to unit length with the factor kept in scaling, a zero row of M made immutable),
 * kept here as blocked rows (c->R, c->M; DAQP's own packed copies are not written: nothing of
 * DAQP that reads them runs on this path). Each entry is a sum in a register over four columns
 * at once (rti_v4), where DAQP's loops run along rows of varying length. Returns < 0 if H is not
 * positive definite (DAQP's EXIT_NONCONVEX). */
RTI_KERNEL static int rti_form_ldp(rti_context *c) {
  int i, j, k, b;
  const double eps = c->work.settings->eps_prox, zero_tol = c->work.settings->zero_tol;
  rti_v4 *R = c->R, *X = c->R; /* R, then its inverse X in its place */
  for (i = 0; i < NW; ++i) { /* row i of R, R'R = H + eps I: each block summed over the rows above */
    double *ri = (double *)(R + i * NB), inverse;
    for (b = i / 4; b < NB; ++b) {
      rti_v4 sum = c->Hb[i * NB + b], other = {0, 0, 0, 0}; /* two sums: half the latency */
      for (k = 0; k + 1 < i; k += 2) {
        sum -= ((const double *)(R + k * NB))[i] * R[k * NB + b];
        other -= ((const double *)(R + (k + 1) * NB))[i] * R[(k + 1) * NB + b];
      }
      if (k < i) sum -= ((const double *)(R + k * NB))[i] * R[k * NB + b];
      R[i * NB + b] = sum + other;
    }
    for (j = 0; j < i; ++j) ri[j] = 0; /* the lower triangle stays zero: later rows sum over it */
    ri[i] += eps;
    if (!(ri[i] > 0)) return EXIT_NONCONVEX;
    ri[i] = sqrt(ri[i]);
    inverse = 1.0 / ri[i];
    for (j = i + 1; j < NW; ++j) ri[j] *= inverse;
  }
  for (i = NW - 1; i >= 0; --i) { /* row i of X = R^-1 (R X = I) from the rows below it, */
    const double *ri = (const double *)(R + i * NB), inverse = 1.0 / ri[i];
    rti_v4 xi[NB]; /* in place of R's row i once done (the rows above still need R's) */
    for (b = 0; b < NB; ++b) {
      rti_v4 sum = {0, 0, 0, 0}, other = {0, 0, 0, 0};
      const int end = 4 * b + 4 < NW ? 4 * b + 4 : NW; /* X[k, block b] = 0 for k >= end */
      if (i >= 4 * b && i < 4 * b + 4) sum[i - 4 * b] = 1;
      for (k = i + 1; k + 1 < end; k += 2) {
        sum -= ri[k] * X[k * NB + b];
        other -= ri[k + 1] * X[(k + 1) * NB + b];
      }
      if (k < end) sum -= ri[k] * X[k * NB + b];
      xi[b] = (sum + other) * inverse;
    }
    memcpy(X + i * NB, xi, sizeof(xi));
  }
  for (k = 0; k < NG; k += 4) { /* M = A X, four rows at a time, then each row normalised */
    const int rows = NG - k < 4 ? NG - k : 4;
    int q, end = 0;
    const double *a[4];
    for (q = 0; q < 4; ++q) { /* past the last row: repeat it (computed, not stored) */
      const int row = k + (q < rows ? q : 0);
      a[q] = c->A + row * NW;
      if (RTI_KEEP_OUT_END(row) > end) end = RTI_KEEP_OUT_END(row);
    }
    for (b = 0; b < NB; b += 2) { /* two blocks at a time: eight sums in registers */
      rti_v4 sum[4][2] = {{{0}}};
      const int second = b + 1 < NB ? b + 1 : b; /* past NB: block b again, not stored */
      const int last = end < 4 * b + 4 ? end : 4 * b + 4; /* X[i, block b] = 0 for i >= 4b + 4 */
      const int last2 = end < 4 * second + 4 ? end : 4 * second + 4;
      for (i = 0; i < last; ++i) {
        const rti_v4 x = X[i * NB + b], y = X[i * NB + second];
        for (q = 0; q < 4; ++q) {
          sum[q][0] += a[q][i] * x;
          sum[q][1] += a[q][i] * y;
        }
      }
      for (; i < last2; ++i) {
        const rti_v4 y = X[i * NB + second];
        for (q = 0; q < 4; ++q) sum[q][1] += a[q][i] * y;
      }
      for (q = 0; q < rows; ++q) {
        c->M[(k + q) * NB + b] = sum[q][0];
        if (second != b) c->M[(k + q) * NB + second] = sum[q][1];
      }
    }
    for (q = 0; q < rows; ++q) {
      rti_v4 *m = c->M + (k + q) * NB;
      double norm = 0;
      for (j = 0; j < NW; ++j) norm += ((const double *)m)[j] * ((const double *)m)[j];
      if (norm < zero_tol) {
        c->sense[NW + k + q] = IMMUTABLE;
        continue;
      }
      norm = 1.0 / sqrt(norm);
      c->work.scaling[NW + k + q] = norm;
      for (b = 0; b < NB; ++b) m[b] *= norm;
    }
  }
  for (i = 0; i < NW; ++i) { /* the simple bounds: rows of X, normalised */
    rti_v4 *xi = X + i * NB;
    double norm = 0;
    for (j = i; j < NW; ++j) norm += ((const double *)xi)[j] * ((const double *)xi)[j];
    norm = 1.0 / sqrt(norm);
    c->work.scaling[i] = norm;
    for (b = i / 4; b < NB; ++b) xi[b] *= norm;
  }
  return 0;
}

/* out[i] = rows[i] . x for n rows, four at a time (four independent sums in registers; eight
 * measured slower: the working set's products are often fewer than eight). */
RTI_KERNEL static void rti_dots(const rti_v4 *const *rows, int n, const rti_v4 *x, double *out) {
  int i, b, q;
  for (i = 0; i < n; i += 4) {
    rti_v4 sum[4] = {{0, 0, 0, 0}, {0, 0, 0, 0}, {0, 0, 0, 0}, {0, 0, 0, 0}};
    const rti_v4 *r[4];
    for (q = 0; q < 4; ++q) r[q] = rows[i + q < n ? i + q : n - 1]; /* past n: repeat, unused */
    for (b = 0; b < NB; ++b) {
      sum[0] += r[0][b] * x[b];
      sum[1] += r[1][b] * x[b];
      sum[2] += r[2][b] * x[b];
      sum[3] += r[3][b] * x[b];
    }
    for (q = 0; q < 4 && i + q < n; ++q) out[i + q] = (sum[q][0] + sum[q][1]) + (sum[q][2] + sum[q][3]);
  }
}

/* DAQP's update_ldp(UPDATE_v | UPDATE_d | UPDATE_sense) on this file's LDP: the constraint
 * states from c->sense (unmarked equalities marked, EXIT_INFEASIBLE for crossed bounds),
 * v = R^-T q (R^-T from the normalised rows: Rinv' = sum over rows j of row_j / scaling_j), and
 * d = b scaled + rows . v. */
RTI_KERNEL static int rti_update_v_d(rti_context *c) {
  DAQPWorkspace *work = &c->work;
  double mu[NC];
  rti_v4 v[NB];
  int i, b;
  memcpy(work->sense, c->sense, NC * sizeof(int));
  for (i = 0; i < NC; ++i) {
    const double gap = c->bupper[i] - c->blower[i];
    if (work->sense[i] & IMMUTABLE) continue;
    if (gap < -work->settings->primal_tol) return EXIT_INFEASIBLE;
    if (gap < work->settings->zero_tol) work->sense[i] |= ACTIVE + IMMUTABLE;
  }
  memset(v, 0, sizeof(v));
  for (i = 0; i < NW; ++i) {
    const double weight = c->q[i] / work->scaling[i];
    const rti_v4 *row = c->R + i * NB;
    for (b = i / 4; b < NB; ++b) v[b] += weight * row[b];
  }
  for (i = 0; i < NW; ++i) work->v[i] = ((const double *)v)[i];
  rti_dots(c->rows, NC, v, mu);
  for (i = 0; i < NC; ++i) {
    work->dupper[i] = c->bupper[i] * work->scaling[i] + mu[i];
    work->dlower[i] = c->blower[i] * work->scaling[i] + mu[i];
  }
  work->reuse_ind = 0;
  return 0;
}

/* DAQP's compute_primal_and_fval (non-soft): u = -M_W' lambda*, fval = ||u||^2 (blocked u kept
 * in c->u for the slacks). */
RTI_KERNEL static void rti_compute_primal_and_fval(rti_context *c) {
  DAQPWorkspace *work = &c->work;
  double fval = 0;
  int i, b;
  memset(c->u, 0, sizeof(c->u));
  for (i = 0; i < work->n_active; ++i) {
    const rti_v4 *row = c->rows[work->WS[i]];
    const double lam = work->lam_star[i];
    for (b = 0; b < NB; ++b) c->u[b] -= lam * row[b];
  }
  for (i = 0; i < NW; ++i) {
    work->u[i] = ((const double *)c->u)[i];
    fval += work->u[i] * work->u[i];
  }
  work->soft_slack = 0;
  work->fval = fval;
}

/* DAQP's ldp2qp_solution: x = R^-1 (u - v), from the normalised rows (x_i = row_i . (u - v) /
 * scaling_i), and the multipliers unscaled. */
static void rti_ldp2qp_solution(rti_context *c) {
  DAQPWorkspace *work = &c->work;
  rti_v4 difference[NB];
  int i;
  for (i = 0; i < 4 * NB; ++i) ((double *)difference)[i] = i < NW ? work->u[i] - work->v[i] : 0;
  rti_dots(c->rows, NW, difference, work->x); /* the first NW rows: R's */
  for (i = 0; i < NW; ++i) work->x[i] /= work->scaling[i];
  for (i = 0; i < work->n_active; ++i) work->lam_star[i] *= work->scaling[work->WS[i]];
}

/* DAQP's update_LDL_add (non-soft): the new row's products with the working set's rows, then
 * L's new row by forward substitution and D's new entry; singular if D's entry vanishes or the
 * working set would exceed NW. */
static void rti_update_LDL_add(rti_context *c, int add_ind) {
  DAQPWorkspace *work = &c->work;
  const int na = work->n_active, start = na * (na + 1) / 2;
  const rti_v4 *rows[NC], *added = c->rows[add_ind];
  double *l = work->L + start, sum;
  int i, j, disp;
  work->sing_ind = EMPTY_IND;
  rti_dots(&added, 1, added, work->D + na);
  if (na == 0) return;
  for (i = 0; i < na; ++i) rows[i] = c->rows[work->WS[i]];
  rti_dots(rows, na, added, l);
  for (i = 0, disp = 0; i < na; ++i, ++disp) { /* l <- L \ l (L's unit diagonal skipped) */
    for (j = 0, sum = l[i]; j < i; ++j) sum -= work->L[disp++] * l[j];
    l[i] = sum;
  }
  for (i = 0, sum = work->D[na]; i < na; ++i) { /* l_i <- l_i / d_i, d_new -= l' D l */
    const double unscaled = l[i];
    l[i] /= work->D[i];
    sum -= unscaled * l[i];
  }
  work->D[na] = sum;
  if (work->D[na] < work->settings->zero_tol || na >= NW) {
    work->sing_ind = na;
    work->D[na] = 0;
  }
}

static void rti_pivot_last(rti_context *c);

/* DAQP's add_constraint (non-soft) with rti_update_LDL_add. */
static void rti_add_constraint(rti_context *c, int add_ind, double lam) {
  DAQPWorkspace *work = &c->work;
  work->sense[add_ind] |= ACTIVE;
  rti_update_LDL_add(c, add_ind);
  work->WS[work->n_active] = add_ind;
  work->lam[work->n_active] = lam;
  work->n_active++;
  rti_pivot_last(c);
}

/* DAQP's remove_constraint: out of the working set (DAQP's LDL downdate), singular if the last
 * pivot vanished, else pivoted. */
static void rti_remove_constraint(rti_context *c, int rm_ind) {
  DAQPWorkspace *work = &c->work;
  int i;
  work->sense[work->WS[rm_ind]] &= ~ACTIVE;
  update_LDL_remove(work, rm_ind);
  work->n_active--;
  for (i = rm_ind; i < work->n_active; ++i) {
    work->WS[i] = work->WS[i + 1];
    work->lam[i] = work->lam[i + 1];
  }
  if (rm_ind < work->reuse_ind) work->reuse_ind = rm_ind;
  if (work->n_active > 0 && work->D[work->n_active - 1] < work->settings->zero_tol) {
    work->sing_ind = work->n_active - 1;
    work->D[work->n_active - 1] = 0;
  } else {
    rti_pivot_last(c);
  }
}

/* DAQP's pivot_last (without branch and bound): a small second-to-last pivot swaps places with
 * the last constraint, for the factorisation's numerics. */
static void rti_pivot_last(rti_context *c) {
  DAQPWorkspace *work = &c->work;
  const int rm_ind = work->n_active - 2;
  if (work->n_active > 1 && work->D[rm_ind] < work->settings->pivot_tol &&
      work->D[rm_ind] < work->D[work->n_active - 1]) {
    const int ind_old = work->WS[rm_ind];
    const double lam_old = work->lam[rm_ind];
    rti_remove_constraint(c, rm_ind);
    if (work->sing_ind != EMPTY_IND) return;
    rti_add_constraint(c, ind_old, lam_old);
  }
}

/* DAQP's remove_blocking (non-soft): step lambda towards lambda* until the first multiplier
 * reaches zero, and drop that constraint; 0 if lambda* is dual feasible. */
static int rti_remove_blocking(rti_context *c) {
  DAQPWorkspace *work = &c->work;
  const double dual_tol = work->settings->dual_tol;
  double alpha = DAQP_INF;
  int i, rm_ind = EMPTY_IND;
  for (i = 0; i < work->n_active; ++i) {
    double candidate;
    const int row = work->WS[i];
    if (work->sense[row] & IMMUTABLE) continue;
    if (work->sense[row] & LOWER) {
      if (work->lam_star[i] < dual_tol) continue; /* lambda <= 0 at a lower bound: feasible */
    } else if (work->lam_star[i] > -dual_tol) {
      continue;
    }
    candidate = work->sing_ind == EMPTY_IND ? -work->lam[i] / (work->lam_star[i] - work->lam[i])
                                            : -work->lam[i] / work->lam_star[i];
    if (candidate < alpha) {
      alpha = candidate;
      rm_ind = i;
    }
  }
  if (rm_ind == EMPTY_IND) return 0;
  for (i = 0; i < work->n_active; ++i)
    work->lam[i] += work->sing_ind == EMPTY_IND ? alpha * (work->lam_star[i] - work->lam[i])
                                                : alpha * work->lam_star[i];
  work->sing_ind = EMPTY_IND;
  rti_remove_constraint(c, rm_ind);
  return 1;
}

/* DAQP's activate_constraints (non-soft): the rows marked active join the working set in order. */
static int rti_activate_constraints(rti_context *c) {
  DAQPWorkspace *work = &c->work;
  int i;
  for (i = 0; i < NC; ++i) {
    if (work->sense[i] & ACTIVE) rti_add_constraint(c, i, work->sense[i] & LOWER ? -1.0 : 1.0);
    if (work->sing_ind != EMPTY_IND) {
      for (; i < NC; ++i) work->sense[i] &= ~ACTIVE; /* the rest stays inactive */
      return EXIT_OVERDETERMINED_INITIAL;
    }
  }
  return 1;
}

/* DAQP's add_infeasible (DAQP 0.5, non-soft): the most violated constraint at the current
 * u = M_W' lambda, if any, joins the working set. The slacks of all rows are computed at once,
 * four rows at a time on the blocked copies of the LDP (DAQP's loop takes one dot product after
 * the other and is most of an iteration); the choice is DAQP's, row by row, with its tolerances. */
RTI_KERNEL static int rti_add_infeasible(rti_context *c) {
  DAQPWorkspace *work = &c->work;
  const double ep = -work->settings->primal_tol;
  double min_val = ep, mu[NC], *swap;
  int j, add_ind = EMPTY_IND, is_upper = 0;
  rti_dots(c->rows, NC, c->u, mu); /* u as rti_compute_primal_and_fval left it */
  for (j = 0; j < NC; ++j) {
    double candidate;
    if (work->sense[j] & (ACTIVE + IMMUTABLE)) continue; /* never re-add or add immutable rows */
    candidate = work->dupper[j] - mu[j];
    if (candidate < min_val && candidate < ep * work->scaling[j]) {
      add_ind = j;
      is_upper = 1;
      min_val = candidate;
    } else {
      candidate = mu[j] - work->dlower[j];
      if (candidate < min_val && candidate < ep * work->scaling[j]) {
        add_ind = j;
        is_upper = 0;
        min_val = candidate;
      }
    }
  }
  if (add_ind == EMPTY_IND) return 0;
  if (is_upper) work->sense[add_ind] &= ~LOWER;
  else work->sense[add_ind] |= LOWER;
  swap = work->lam; /* lam = lam_star */
  work->lam = work->lam_star;
  work->lam_star = swap;
  rti_add_constraint(c, add_ind, is_upper ? 1 : -1);
  return 1;
}

/* DAQP's daqp_ldp and daqp_solve (DAQP 0.5, the version CasADi ships, without branch and bound
 * or proximal iterations), line for line, on this file's LDP: DAQP's own functions only for what
 * needs no row of it (the working set's LDL' solves and downdate). */
static void rti_daqp_solve(rti_context *c) {
  DAQPWorkspace *work = &c->work;
  int exitflag = EXIT_ITERLIMIT, iter, tried_repair = 0, cycle_counter = 0;
  double best_fval = -1;
  for (iter = 1; iter < work->settings->iter_limit; ++iter) {
    if (work->sing_ind == EMPTY_IND) {
      compute_CSP(work);
      if (!rti_remove_blocking(c)) { /* dual feasible */
        rti_compute_primal_and_fval(c);
        if (work->fval > work->settings->fval_bound) {
          exitflag = EXIT_INFEASIBLE;
          break;
        }
        if (!rti_add_infeasible(c)) { /* primal feasible too: optimal */
          exitflag = work->soft_slack > work->settings->primal_tol ? EXIT_SOFT_OPTIMAL : EXIT_OPTIMAL;
          break;
        }
        if (work->fval - best_fval < work->settings->progress_tol) { /* cycle guard */
          if (cycle_counter++ > work->settings->cycle_tol) {
            if (tried_repair) {
              exitflag = EXIT_CYCLE;
              break;
            }
            tried_repair = 1; /* reorder and refactorise the working set once */
            reset_daqp_workspace(work);
            rti_activate_constraints(c);
            cycle_counter = 0;
            best_fval = -1;
          }
        } else {
          best_fval = work->fval;
          cycle_counter = 0;
        }
      }
    } else {
      compute_singular_direction(work);
      if (!rti_remove_blocking(c)) {
        exitflag = EXIT_INFEASIBLE;
        break;
      }
    }
  }
  work->iterations = iter;
  c->result.exitflag = exitflag;
  if (exitflag > 0) rti_ldp2qp_solution(c);
  daqp_extract_result(&c->result, work);
  c->result.solve_time = 0;
}

/* Whether the guessed working set leaves more constraints violated than it holds: then DAQP
 * would trade them one per iteration, about twice the iterations of a start from nothing (38
 * against 20 at N 20 with 3 obstacles, where the plan switches to the other side of an
 * obstacle). Computed at the guessed set's stationary point, as DAQP's first iteration does
 * (which reuses the factorisation); the QP's solution is the same either way. */
static int rti_guess_is_poor(rti_context *c) {
  DAQPWorkspace *work = &c->work;
  const double ep = -work->settings->primal_tol;
  double mu[NC];
  int i, guessed = 0, violated = 0;
  if (work->sing_ind != EMPTY_IND) return 0;
  for (i = 0; i < work->n_active; ++i) guessed += !(work->sense[work->WS[i]] & IMMUTABLE);
  if (guessed < 2) return 0;
  compute_CSP(work);
  rti_compute_primal_and_fval(c);
  rti_dots(c->rows, NC, c->u, mu);
  for (i = 0; i < NC; ++i) {
    const double limit = ep * work->scaling[i];
    if (work->sense[i] & (ACTIVE + IMMUTABLE)) continue;
    violated += work->dupper[i] - mu[i] < limit || mu[i] - work->dlower[i] < limit;
  }
  return violated > guessed;
}

/* Start from the equalities alone: every other constraint inactive. */
static int rti_cold_start(rti_context *c) {
  int i;
  for (i = 0; i < NC; ++i)
    if (!(c->work.sense[i] & IMMUTABLE)) c->work.sense[i] &= ~(ACTIVE | LOWER);
  reset_daqp_workspace(&c->work);
  return rti_activate_constraints(c);
}

/* One QP from the data in c: its LDP, the guessed working set, DAQP's iterations; returns DAQP's
 * exit flag. */
static int rti_qp(rti_context *c, const double *lam_w, const double *lam_g) {
  int flag;
  rti_sense(c, lam_w, lam_g);
  if ((flag = rti_form_ldp(c)) < 0 || (flag = rti_update_v_d(c)) < 0) return flag;
  reset_daqp_workspace(&c->work);
  /* A linearly dependent guess, or a poor one (rti_guess_is_poor): from the equalities alone. */
  if (rti_activate_constraints(c) < 0 || rti_guess_is_poor(c))
    if (rti_cold_start(c) < 0) return EXIT_OVERDETERMINED_INITIAL;
  rti_daqp_solve(c);
  return c->result.exitflag;
}

/* The SQP from w0 (max_iter iterations at most; stop when |dw|_inf < tol), as
 * nmpc.GaussNewtonSQP.solve does it.
 * info: [0] model cost f + QP cost, [1] |dw|_inf, [2] linearised constraint violation,
 *       [3] SQP iterations, [4] DAQP iterations (sum), [5] last DAQP exit flag,
 *       [6] seconds in rti_linearise, the QP data and bounds, [7] seconds in the QP (its LDP, warm
 *       start, DAQP). */
CASADI_SYMBOL_EXPORT int rti_solve(void *handle, const double *w0, const double *p, const double *lbw,
                                   const double *ubw, const double *lam_w0, const double *lam_g0,
                                   int max_iter, double tol, double *w_out, double *lam_w,
                                   double *lam_g, double *info) {
  rti_context *c = (rti_context *)handle;
  int it, i, j, flag = 0, qp_iterations = 0, failed = 0;
  double t_lin = 0, t_qp = 0, step = 0, violation = 0, cost = 0;
  const double *lw = lam_w0, *lg = lam_g0;
  if (w_out != w0) memcpy(w_out, w0, NW * sizeof(double));
  for (it = 1; it <= max_iter; ++it) {
    double t0 = rti_now(), t1, t2;
    if (rti_linearise(c, w_out, p)) return -1;
    for (i = 0; i < NW; ++i) {
      c->blower[i] = rti_clamp(lbw[i] - w_out[i]);
      c->bupper[i] = rti_clamp(ubw[i] - w_out[i]);
    }
    for (j = 0; j < NG; ++j) {
      c->blower[NW + j] = rti_clamp(c->lbg[j] - c->g[j]);
      c->bupper[NW + j] = rti_clamp(c->ubg[j] - c->g[j]);
    }
    t1 = rti_now();
    flag = rti_qp(c, lw, lg);
    t2 = rti_now();
    t_lin += t1 - t0;
    t_qp += t2 - t1;
    qp_iterations += c->result.iter;
    /* Model cost and linearised feasibility of the step (as the CasADi iteration function). */
    cost = c->f;
    step = 0;
    violation = 0;
    for (i = 0; i < NW; ++i) {
      double hd = 0, d = c->dw[i];
      for (j = 0; j < NW; ++j) hd += ((const double *)(c->Hb + i * NB))[j] * c->dw[j];
      cost += 0.5 * d * hd + c->q[i] * d;
      if (fabs(d) > step || d != d) step = d != d ? NAN : fabs(d);
      if (c->blower[i] - d > violation) violation = c->blower[i] - d;
      if (d - c->bupper[i] > violation) violation = d - c->bupper[i];
    }
    for (j = 0; j < NG; ++j) {
      double ad = 0;
      for (i = 0; i < NW; ++i) ad += c->A[j * NW + i] * c->dw[i];
      if (c->blower[NW + j] - ad > violation) violation = c->blower[NW + j] - ad;
      if (ad - c->bupper[NW + j] > violation) violation = ad - c->bupper[NW + j];
    }
    for (i = 0; i < NW; ++i) {
      w_out[i] += c->dw[i];
      lam_w[i] = c->lam[i];
    }
    for (j = 0; j < NG; ++j) lam_g[j] = c->lam[NW + j];
    if (flag < 0 || !(violation <= info[8])) { /* info[8]: the feasibility tolerance (input) */
      failed = 1;
      break;
    }
    if (step < tol || it == max_iter) break;
    lw = lam_w;
    lg = lam_g;
  }
  info[0] = cost;
  info[1] = step;
  info[2] = violation;
  info[3] = it > max_iter ? max_iter : it;
  info[4] = qp_iterations;
  info[5] = flag;
  info[6] = t_lin;
  info[7] = t_qp;
  return failed;
}

/* rti_solve with its arguments in one array, for a call from Python: one ctypes argument instead
 * of thirteen, whose conversion cost microseconds per call. args = {w0, p, lbw, ubw, lam_w0,
 * lam_g0, w_out, lam_w, lam_g, info}; info[9] and info[10] give max_iter and tol (inputs). */
CASADI_SYMBOL_EXPORT int rti_solve_args(void *handle, double *const *args) {
  double *info = args[9];
  return rti_solve(handle, args[0], args[1], args[2], args[3], args[4], args[5], (int)info[9], info[10],
                   args[6], args[7], args[8], info);
}

/* ---- One closed loop of closed_loop.simulate, for what it can run here: single shooting (w
 * holds the controls u_0..u_{N-1}), the kinematic plant, a target run, one initial guess
 * ("shifted"). Step for step as closed_loop.simulate does it (its docstring): the same noise
 * draws (drawn by numpy beforehand, standard normal), the same plant step and angle wrap. */

#define RTI_PI 3.141592653589793

/* vehicle.wrap_angle: np.mod(a + pi, 2 pi) - pi, then +2 pi where <= -pi. */
static double rti_wrap(double angle) {
  double b = 2.0 * RTI_PI, a = angle + RTI_PI, mod = fmod(a, b);
  if (mod != 0) {
    if ((b < 0) != (mod < 0)) mod += b;
  } else {
    mod = copysign(0.0, b);
  }
  mod -= RTI_PI;
  return mod <= -RTI_PI ? mod + 2.0 * RTI_PI : mod;
}

static void rti_rate(const double *s, const double *u, double *r) {
  r[0] = u[0] * cos(s[2]);
  r[1] = u[0] * sin(s[2]);
  r[2] = u[1];
}

/* plant.KinematicPlant.advance: Euler (eq. 3) or RK4, heading wrapped. */
static void rti_advance(int rk4, const double *s, const double *u, double dt, double *out) {
  int i;
  double k1[3], k2[3], k3[3], k4[3], t[3];
  rti_rate(s, u, k1);
  if (!rk4) {
    for (i = 0; i < 3; ++i) out[i] = s[i] + dt * k1[i];
  } else {
    double half = 0.5 * dt, sixth = dt / 6.0;
    for (i = 0; i < 3; ++i) t[i] = s[i] + half * k1[i];
    rti_rate(t, u, k2);
    for (i = 0; i < 3; ++i) t[i] = s[i] + half * k2[i];
    rti_rate(t, u, k3);
    for (i = 0; i < 3; ++i) t[i] = s[i] + dt * k3[i];
    rti_rate(t, u, k4);
    for (i = 0; i < 3; ++i) out[i] = s[i] + sixth * (((k1[i] + 2 * k2[i]) + 2 * k3[i]) + k4[i]);
  }
  out[2] = rti_wrap(out[2]);
}

static double rti_cpu_now(void) {
  struct timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* fp: [sigma, control_rel, dt, goal_position_tol, goal_rotation_tol, sqp_tol, timeout_s (< 0:
 *      none), feasibility_tol];
 * ip: [max_steps, rk4, warm_start, warm_start_duals, sqp_max_iter];
 * loc_noise: (max_steps + 1) x 2, ctrl_noise: max_steps x 2 standard normal draws;
 * out per step k (arrays sized for max_steps): true/measured (K+1) x 3, commanded/applied K x 2,
 *      solve wall and CPU time, phases K x 2 (linearisation, DAQP), SQP and DAQP iterations,
 *      success, wall time of the whole step (measure, solve, plant step, record), the previous
 *      plan K x NW and previous duals K x (NW + NG) each solve was warm-started from (flags: bit 0
 *      a previous plan, bit 1 previous duals; what a replay of the step needs); result:
 *      [steps K, reached, timed out]. Returns < 0 if a generated function failed. */
CASADI_SYMBOL_EXPORT int rti_closed_loop(void *handle, const double *start, const double *target,
                                         const double *obstacles, const double *lbw, const double *ubw,
                                         const int *shift_w, const int *shift_g, const double *loc_noise,
                                         const double *ctrl_noise, const double *fp, const int *ip,
                                         double *true_states, double *measured_states, double *commanded,
                                         double *applied, double *solve_times, double *cpu_times,
                                         double *phases, int *sqp_iterations, int *qp_iterations,
                                         int *success, double *step_times, double *prev_plans,
                                         double *prev_duals, int *prev_flags, int *result) {
  double sigma = fp[0], rel = fp[1], dt = fp[2], pos_tol = fp[3], rot_tol = fp[4], tol = fp[5];
  double timeout = fp[6];
  int max_steps = ip[0], rk4 = ip[1], warm_start = ip[2], warm_duals = ip[3], max_iter = ip[4];
  double p[NP], guess[NW], w_out[NW], lam_w[NW], lam_g[RTI_AT_LEAST_1(NG)], info[9];
  double prev[NW], duals_w[NW], duals_g[RTI_AT_LEAST_1(NG)], lam_w0[NW], lam_g0[RTI_AT_LEAST_1(NG)];
  double state[3], measured[3], controls0[2], u[2];
  int k, i, have_prev = 0, have_duals = 0, reached = 0, timed_out = 0, steps = 0;
  double started = rti_now();
  memcpy(state, start, 3 * sizeof(double));
  memcpy(true_states, state, 3 * sizeof(double));
  memcpy(p + 3, target, 3 * sizeof(double));
  for (i = 6; i < NP; ++i) p[i] = obstacles[i - 6];
  info[8] = fp[7];
  for (k = 0; k <= max_steps; ++k) {
    double t0, c0, step_started = rti_now();
    int failed, ok;
    memcpy(measured, state, 3 * sizeof(double));
    measured[0] += loc_noise[2 * k] * sigma;
    measured[1] += loc_noise[2 * k + 1] * sigma;
    memcpy(measured_states + 3 * k, measured, 3 * sizeof(double));
    if (hypot(measured[0] - target[0], measured[1] - target[1]) <= pos_tol &&
        fabs(rti_wrap(measured[2] - target[2])) <= rot_tol) {
      reached = 1;
      break;
    }
    if (k == max_steps) break;
    if (timeout >= 0 && rti_now() - started > timeout) {
      timed_out = 1;
      break;
    }
    /* nmpc.initial_guess("shifted") and NMPCController._dual_guess */
    if (have_prev && warm_start) {
      for (i = 0; i < NW - 2; ++i) guess[i] = prev[i + 2];
      guess[NW - 2] = prev[NW - 2];
      guess[NW - 1] = prev[NW - 1];
    } else {
      for (i = 0; i < NW; ++i) guess[i] = 0;
    }
    if (have_duals && warm_duals) {
      for (i = 0; i < NW; ++i) lam_w0[i] = duals_w[shift_w[i]];
      for (i = 0; i < NG; ++i) lam_g0[i] = duals_g[shift_g[i]];
    } else {
      for (i = 0; i < NW; ++i) lam_w0[i] = 0;
      for (i = 0; i < NG; ++i) lam_g0[i] = 0;
    }
    memcpy(p, measured, 3 * sizeof(double));
    prev_flags[k] = (have_prev ? 1 : 0) | (have_duals ? 2 : 0);
    if (have_prev) memcpy(prev_plans + (size_t)k * NW, prev, NW * sizeof(double));
    if (have_duals) {
      memcpy(prev_duals + (size_t)k * NC, duals_w, NW * sizeof(double));
      if (NG > 0) memcpy(prev_duals + (size_t)k * NC + NW, duals_g, NG * sizeof(double));
    }
    c0 = rti_cpu_now();
    t0 = rti_now();
    failed = rti_solve(handle, guess, p, lbw, ubw, lam_w0, lam_g0, max_iter, tol, w_out, lam_w, lam_g, info);
    solve_times[k] = rti_now() - t0;
    cpu_times[k] = rti_cpu_now() - c0;
    if (failed < 0) return -1;
    ok = !failed;
    if (ok) {
      double sum = 0;
      for (i = 0; i < NW; ++i) sum += w_out[i];
      ok = isfinite(sum);
    }
    if (ok) {
      memcpy(duals_w, lam_w, NW * sizeof(double));
      if (NG > 0) memcpy(duals_g, lam_g, NG * sizeof(double));
      have_duals = 1;
      memcpy(prev, w_out, NW * sizeof(double));
    } else if (have_prev) {
      /* closed_loop: apply the previous plan shifted (it becomes the previous plan) */
      for (i = 0; i < NW - 2; ++i) guess[i] = prev[i + 2];
      guess[NW - 2] = prev[NW - 2];
      guess[NW - 1] = prev[NW - 1];
      memcpy(prev, guess, NW * sizeof(double));
    } else {
      for (i = 0; i < NW; ++i) prev[i] = 0;
    }
    have_prev = 1;
    controls0[0] = prev[0];
    controls0[1] = prev[1];
    u[0] = controls0[0] * (1.0 + rel * ctrl_noise[2 * k]);
    u[1] = controls0[1] * (1.0 + rel * ctrl_noise[2 * k + 1]);
    rti_advance(rk4, state, u, dt, state);
    memcpy(true_states + 3 * (k + 1), state, 3 * sizeof(double));
    commanded[2 * k] = controls0[0];
    commanded[2 * k + 1] = controls0[1];
    applied[2 * k] = u[0];
    applied[2 * k + 1] = u[1];
    phases[2 * k] = info[6];
    phases[2 * k + 1] = info[7];
    sqp_iterations[k] = (int)info[3];
    qp_iterations[k] = (int)info[4];
    success[k] = ok;
    steps = k + 1;
    step_times[k] = rti_now() - step_started;
  }
  result[0] = steps;
  result[1] = reached;
  result[2] = timed_out;
  return 0;
}
