/* The compiled real-time iteration of seater_bench.control.rti, part 3 of 3: the Gauss-Newton SQP / real-
 * time iteration in one C call, and one whole closed loop.
 *
 * From the two small CasADi-generated functions of one stage of single shooting's rollout,
 * rti_stage(x, u, p) -> (x_next, A, B, r, R_x, R_u, g, G_x) (the Euler step x_next and its
 * Jacobians A, B; the stage's least-squares residual r and its Jacobians; the keep-outs g at
 * x_next and their Jacobian) and rti_terminal(x, p) -> (r_N, R_N) (with a terminal weight), this
 * file condenses (rti_linearise: the states' sensitivities to the controls, stage by stage) into
 * the Gauss-Newton QP in the step dw of the controls w (H = 2 J_r' J_r + regularisation,
 * q = 2 J_r' r, f = ||r||^2, A = J_g),
 *     min 0.5 dw' H dw + q' dw  s.t.  lbw - w <= dw <= ubw - w,  lbg - g <= A dw <= ubg - g,
 * which rti_qp (rti_qp.c) solves. The DAQP workspace is allocated once per context and only
 * updated afterwards; nothing else carries over between calls: the same inputs give the same
 * outputs.
 */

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
  memset(c, 0, sizeof(rti_context)); /* touched now, not page-faulted in by the first solve */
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
  c->qp.A = (double *)c->M; /* read only by the stand-in's setup below (all zero then) */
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

/* `count` rows of the residual's Jacobian (nonzero in their first `end` columns) and their
 * residuals into the Gauss-Newton QP data: f += r^2, q += 2 r row', H += 2 row' row per row, in
 * that order (H blocked, in c->R; for each row i only the blocks from i's on: the upper
 * triangle, all that rti_form_ldp reads). Several rows at once pass over H once; a column
 * that is zero in every row is skipped. */
static inline __attribute__((always_inline)) void rti_add_residual_rows(rti_context *c, const rti_v4 *rows, int count,
                                                                        int end, const double *r) {
  const int last_block = (end - 1) / 4;
  int i, b, l;
  for (l = 0; l < count; ++l) c->f += r[l] * r[l];
  for (i = 0; i < end; ++i) {
    double a[RTI_NRS];
    int nonzero = 0;
    for (l = 0; l < count; ++l) {
      a[l] = 2.0 * ((const double *)(rows + l * NB))[i];
      nonzero |= a[l] != 0;
    }
    if (!nonzero) continue;
    for (l = 0; l < count; ++l) c->q[i] += a[l] * r[l];
    for (b = i / 4; b <= last_block; ++b) {
      rti_v4 sum = c->R[i * NB + b];
      for (l = 0; l < count; ++l) sum += a[l] * rows[l * NB + b];
      c->R[i * NB + b] = sum;
    }
  }
}

/* H's regularisation. */
static void rti_finish_hessian(rti_context *c) {
  int i;
  for (i = 0; i < NW; ++i) ((double *)(c->R + i * NB))[i] += RTI_REGULARISATION;
}

/* Single shooting's rollout from x_0 = p[0:3] at the controls w, condensed into the QP data:
 * x_{k+1} = F(x_k, u_k) with the sensitivities S_k = dx_k/dw (S_{k+1} = A_k S_k + B_k E_k, E_k
 * picking u_k); the residual's Jacobian rows R_x S_k + R_u E_k go straight into H, q and f, the
 * keep-outs' rows G_x S_{k+1} into A. S_k is nonzero in the columns of u_0 .. u_{k-1} only, so
 * stage k touches the first RTI_NU (k + 1) columns: O(N^2) work, and generated code of one stage
 * whatever N. Returns nonzero if a generated function failed. CasADi's dense outputs are
 * column-major. */
/* out = row `row` of the column-major (rows x RTI_NX) matrix m times the sensitivities S (RTI_NX
 * rows of blocks), over the first `blocks` blocks. */
static inline __attribute__((always_inline)) void rti_times_sensitivities(const double *m, int rows, int row, const rti_v4 *sens,
                                           int blocks, rti_v4 *out) {
  int l, block;
  for (block = 0; block < blocks; ++block) {
    rti_v4 sum = {0, 0, 0, 0};
    for (l = 0; l < RTI_NX; ++l) sum += m[row + rows * l] * sens[l * NB + block];
    out[block] = sum;
  }
}

RTI_KERNEL static int rti_linearise(rti_context *c, const double *w, const double *p) {
  double x[RTI_NX], x_next[RTI_NX], a[RTI_NX * RTI_NX], b[RTI_NX * RTI_NU], r[RTI_NRS], rx[RTI_NRS * RTI_NX], ru[RTI_NRS * RTI_NU];
  double gx[RTI_AT_LEAST_1(NOBS * RTI_NX)];
  rti_v4 sens[RTI_NX * NB], next[RTI_NX * NB], rows[RTI_NRS * NB];
  int k, i, j;
#if RTI_MOVING
  /* The stage functions' p: x_0, the target and (x, y, r) per obstacle, its centre that of the
   * stage (filled per stage below, as ocp.stage_obstacles picks it). */
  double moved[RTI_NP_STAGE];
  const double *sp = moved;
  memcpy(moved, p, 6 * sizeof(double));
  for (j = 0; j < NOBS; ++j) moved[8 + 3 * j] = p[6 + RTI_OBS_WIDTH * j + 2];
#else
  const double *sp = p;
#endif
  memcpy(x, p, sizeof(x));
  memset(sens, 0, sizeof(sens));
  memset(next, 0, sizeof(next));
  memset(c->R, 0, sizeof(c->R));
  memset(c->q, 0, sizeof(c->q));
  c->f = 0;
  for (k = 0; k < NSTAGE; ++k) {
    const int columns = RTI_NU * k + RTI_NU, blocks = (columns + 3) / 4;
    c->arg[0] = x;
    c->arg[1] = w + RTI_NU * k;
#if RTI_MOVING
    for (j = 0; j < NOBS; ++j) { /* stage k's keep-outs are at x_{k+1}: stage k + 1's centres */
      const double *row = p + 6 + RTI_OBS_WIDTH * j;
      moved[6 + 3 * j] = row[3 + 2 * k];
      moved[7 + 3 * j] = row[4 + 2 * k];
    }
#endif
    c->arg[2] = sp;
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
      rti_times_sensitivities(rx, RTI_NRS, i, sens, blocks, rows + i * NB);
      for (j = 0; j < RTI_NU; ++j) ((double *)(rows + i * NB))[RTI_NU * k + j] += ru[i + RTI_NRS * j];
    }
    /* The state's rows (sqrt(Q) e(x), dense) at once; the controls' (sqrt(R) u: u_k's columns
     * only) one by one, each then skipping its zero columns. */
    rti_add_residual_rows(c, rows, RTI_NX, columns, r);
    for (i = RTI_NX; i < RTI_NRS; ++i) rti_add_residual_rows(c, rows + i * NB, 1, columns, r + i);
    for (i = 0; i < RTI_NX; ++i) { /* S_{k+1} = A_k S_k + B_k E_k */
      rti_times_sensitivities(a, RTI_NX, i, sens, blocks, next + i * NB);
      for (j = 0; j < RTI_NU; ++j) ((double *)(next + i * NB))[RTI_NU * k + j] += b[i + RTI_NX * j];
    }
    memcpy(sens, next, sizeof(sens));
    for (i = 0; i < NOBS; ++i) { /* the keep-out rows: G_x S_{k+1}, in M's place */
      rti_v4 *keep_out = c->M + (NOBS * k + i) * NB;
      rti_times_sensitivities(gx, NOBS, i, sens, blocks, keep_out);
      memset(keep_out + blocks, 0, (NB - blocks) * sizeof(rti_v4)); /* M's row was here */
    }
    memcpy(x, x_next, sizeof(x));
  }
#if HAS_TERMINAL
  c->arg[0] = x;
  c->arg[1] = sp;
  c->res[0] = r;
  c->res[1] = rx;
  if (rti_terminal(c->arg, c->res, c->iw, c->w, 0)) return 1;
  for (i = 0; i < RTI_NX; ++i) rti_times_sensitivities(rx, RTI_NX, i, sens, NB, rows + i * NB);
  rti_add_residual_rows(c, rows, RTI_NX, NW, r);
#endif
  rti_finish_hessian(c);
  return 0;
}

/* After a QP: out[0:NG] = A dw (= a_scale_j M_j . (R dw)) and out[NG] = dw' H dw, from R dw by
 * back substitution in R's normalised inverse X (row i of c->R is X_i scaling_i). */
RTI_KERNEL static void rti_step_products(const rti_context *c, double *out) {
  const double eps = c->work.settings->eps_prox;
  rti_v4 y[NB] = {{0}};
  double *yd = (double *)y, square = 0;
  int i, j;
  for (i = NW - 1; i >= 0; --i) {
    const double *xi = (const double *)(c->R + i * NB);
    double sum = c->dw[i] * c->work.scaling[i];
    for (j = i + 1; j < NW; ++j) sum -= xi[j] * yd[j];
    yd[i] = sum / xi[i];
    square += yd[i] * yd[i] - eps * c->dw[i] * c->dw[i];
  }
  if (NG > 0) rti_dots(c->rows + NW, NG, y, out);
  for (j = 0; j < NG; ++j) out[j] *= c->a_scale[j];
  out[NG] = square;
}

/* The SQP from inputs->w0 (max_iter iterations at most; stop when |dw|_inf < tol), as
 * sqp.GaussNewtonSQP.solve does it. The first QP's working set starts from the multipliers
 * lam_w0, lam_g0 (the previous solution's, shifted), else from alt_w0, alt_g0 if not NULL (the
 * guess the previous solve started from, shifted once more: see rti_qp), the later QPs' from the
 * iteration before. Returns 1 if the step failed (DAQP's exit flag < 0 or the linearised
 * violation above feasibility_tol), -1 if a generated function failed, else 0. */
static int rti_solve(rti_context *c, const rti_solve_inputs *in, rti_solve_outputs *out) {
  int it, i, j, flag = 0, qp_iterations = 0, failed = 0;
  double t_lin = 0, t_qp = 0, step = 0, violation = 0, cost = 0, ad[NG + 1];
  double *w_out = out->w, *lam_w = out->lam_w, *lam_g = out->lam_g;
  const double *lw = in->lam_w0, *lg = in->lam_g0, *aw = in->alt_w0, *ag = in->alt_g0;
#if defined(__GNUC__)
  { /* The whole context towards the caches now, while the rollout computes: a controller that
     * runs once per control period finds them filled by other programs. */
    const char *byte;
    for (byte = (const char *)c; byte < (const char *)(c + 1); byte += 64) __builtin_prefetch(byte, 1, 3);
  }
#endif
  if (w_out != in->w0) memcpy(w_out, in->w0, NW * sizeof(double));
  for (it = 1; it <= in->max_iter; ++it) {
    double t0 = rti_now(), t1, t2;
    if (rti_linearise(c, w_out, in->p)) return -1;
    for (i = 0; i < NW; ++i) {
      c->blower[i] = rti_clamp(in->lbw[i] - w_out[i]);
      c->bupper[i] = rti_clamp(in->ubw[i] - w_out[i]);
    }
    for (j = 0; j < NG; ++j) {
      c->blower[NW + j] = rti_clamp(c->lbg[j] - c->g[j]);
      c->bupper[NW + j] = rti_clamp(c->ubg[j] - c->g[j]);
    }
    t1 = rti_now();
    flag = rti_qp(c, lw, lg, aw, ag);
    t2 = rti_now();
    t_lin += t1 - t0;
    t_qp += t2 - t1;
    qp_iterations += c->result.iter;
    /* Model cost and linearised feasibility of the step (as the CasADi iteration function), from
     * what the QP's LDP keeps of H and A: dw' H dw = |R dw|^2 - eps_prox |dw|^2, A dw. */
    rti_step_products(c, ad);
    cost = c->f + 0.5 * ad[NG];
    step = 0;
    violation = 0;
    for (i = 0; i < NW; ++i) {
      double d = c->dw[i];
      cost += c->q[i] * d;
      if (fabs(d) > step || d != d) step = d != d ? NAN : fabs(d);
      if (c->blower[i] - d > violation) violation = c->blower[i] - d;
      if (d - c->bupper[i] > violation) violation = d - c->bupper[i];
    }
    for (j = 0; j < NG; ++j) {
      if (c->blower[NW + j] - ad[j] > violation) violation = c->blower[NW + j] - ad[j];
      if (ad[j] - c->bupper[NW + j] > violation) violation = ad[j] - c->bupper[NW + j];
    }
    for (i = 0; i < NW; ++i) {
      w_out[i] += c->dw[i];
      lam_w[i] = c->lam[i];
    }
    for (j = 0; j < NG; ++j) lam_g[j] = c->lam[NW + j];
    if (flag < 0 || !(violation <= in->feasibility_tol)) {
      failed = 1;
      break;
    }
    if (step < in->tol || it == in->max_iter) break;
    lw = lam_w;
    lg = lam_g;
    aw = ag = 0;
  }
  out->cost = cost;
  out->step = step;
  out->violation = violation;
  out->sqp_iterations = it > in->max_iter ? in->max_iter : it;
  out->qp_iterations = qp_iterations;
  out->qp_exitflag = flag;
  out->linearisation_s = t_lin;
  out->qp_s = t_qp;
  return failed;
}

/* rti_solve for a call from Python: one struct (its ctypes mirror is bound once), not fifteen
 * ctypes arguments, whose conversion would cost microseconds per call. */
CASADI_SYMBOL_EXPORT int rti_solve_call_run(void *handle, rti_solve_call *call) {
  return rti_solve((rti_context *)handle, &call->inputs, &call->outputs);
}

/* The layout of the argument structs, for rti/__init__.py to compare with its ctypes mirrors:
 * which = 0 (rti_solve_call) or 1 (rti_loop_call); out[0] = sizeof, out[1 + i] = the offset of
 * field i (in RTI_*_FIELDS order). Returns how many values there are (writes at most n). */
#define RTI_SOLVE_OFFSET(field) values[count++] = offsetof(rti_solve_call, field);
#define RTI_LOOP_OFFSET(field) values[count++] = offsetof(rti_loop_call, field);
CASADI_SYMBOL_EXPORT int rti_layout(int which, size_t *out, int n) {
  size_t values[64];
  int count = 0, i;
  if (which == 0) {
    values[count++] = sizeof(rti_solve_call);
    RTI_SOLVE_FIELDS(RTI_SOLVE_OFFSET)
  } else {
    values[count++] = sizeof(rti_loop_call);
    RTI_LOOP_FIELDS(RTI_LOOP_OFFSET)
  }
  for (i = 0; i < count && i < n; ++i) out[i] = values[i];
  return count;
}

/* ---- One closed loop of closed_loop.simulate, for what it can run here: single shooting (w
 * holds the controls u_0..u_{N-1}), the kinematic plant, a target run, one initial guess
 * ("shifted"). Step for step as closed_loop.simulate does it (its docstring): the same noise
 * draws (drawn by numpy beforehand, standard normal), the same plant step and angle wrap. */

#define RTI_PI 3.141592653589793

/* model.wrap_angle: np.mod(a + pi, 2 pi) - pi, then +2 pi where <= -pi. */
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

/* guesses.shifted on the controls w = u_0..u_{N-1}: one step on, the last control repeated. */
static void rti_shifted_plan(const double *w, double *out) {
  int i;
  for (i = 0; i < NW - 2; ++i) out[i] = w[i + 2];
  out[NW - 2] = w[NW - 2];
  out[NW - 1] = w[NW - 1];
}

/* NMPCController._dual_guess on a row of NC multipliers (w's, then g's): shifted one stage. */
static void rti_shifted_duals(const double *duals, const int *shift_w, const int *shift_g, double *out) {
  int i;
  for (i = 0; i < NW; ++i) out[i] = duals[shift_w[i]];
  for (i = 0; i < NG; ++i) out[NW + i] = duals[NW + shift_g[i]];
}

static double rti_cpu_now(void) {
  struct timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* ---- controller.max_obstacles: obstacle_slots.py in C, operation for operation (the same
 * rounding, so the same obstacles are chosen as in the Python loop). */

#if NOBS > 0
/* obstacle_slots.path_distances for one obstacle: centre-to-polyline distance minus radius. */
static double rti_path_distance(const double *path, int points, const double *obstacle) {
  const double cx = obstacle[0], cy = obstacle[1];
  double best = INFINITY;
  int i;
  if (points == 1) {
    const double dx = path[0] - cx, dy = path[1] - cy;
    return sqrt(dx * dx + dy * dy) - obstacle[2];
  }
  for (i = 0; i + 1 < points; ++i) {
    const double ax = path[2 * i], ay = path[2 * i + 1];
    const double abx = path[2 * i + 2] - ax, aby = path[2 * i + 3] - ay;
    const double length2 = abx * abx + aby * aby;
    double s = ((cx - ax) * abx + (cy - ay) * aby) / (length2 > 0 ? length2 : 1.0), dx, dy, d;
    s = s < 0.0 ? 0.0 : (s > 1.0 ? 1.0 : s);
    dx = (ax + s * abx) - cx;
    dy = (ay + s * aby) - cy;
    d = sqrt(dx * dx + dy * dy);
    if (d < best) best = d;
  }
  return best - obstacle[2];
}

/* obstacle_slots.ObstacleSlots.choose: the predicted path (the previous plan shifted, rolled out
 * from `measured` with the Euler model; without a plan the line to the target), its NOBS nearest
 * obstacles (ties: lower index), kept in their slots (`slots`, updated), into p's slots. */
static void rti_choose_obstacles(const rti_loop_inputs *in, const double *obstacles, const double *measured,
                                 const double *prev, int have_prev, int *slots, double *p) {
  double path[2 * (NSTAGE + 1)], distance[NOBS], shifted[NW], low[2] = {0, 0}, high[2] = {0, 0};
  int chosen[NOBS], next[NOBS], points = 2, count = 0, i, j, s;
  double x = measured[0], y = measured[1], theta = measured[2];
  path[0] = x;
  path[1] = y;
  if (have_prev) {
    rti_shifted_plan(prev, shifted);
    for (i = 0; i < NSTAGE; ++i) {
      const double v = shifted[2 * i], omega = shifted[2 * i + 1];
      const double x_next = x + in->dt * (v * cos(theta)), y_next = y + in->dt * (v * sin(theta));
      theta = theta + in->dt * omega;
      x = x_next;
      y = y_next;
      path[2 * i + 2] = x;
      path[2 * i + 3] = y;
    }
    points = NSTAGE + 1;
  } else {
    path[2] = in->target[0];
    path[3] = in->target[1];
  }
  for (i = 0; i < points; ++i) { /* the path's bounding box */
    if (i == 0 || path[2 * i] < low[0]) low[0] = path[2 * i];
    if (i == 0 || path[2 * i] > high[0]) high[0] = path[2 * i];
    if (i == 0 || path[2 * i + 1] < low[1]) low[1] = path[2 * i + 1];
    if (i == 0 || path[2 * i + 1] > high[1]) high[1] = path[2 * i + 1];
  }
  for (j = 0; j < in->n_obstacles; ++j) { /* insertion into the nearest so far, nearest first */
    const double *obstacle = obstacles + RTI_OBS_WIDTH * j;
    double d;
    if (count == NOBS) {
      /* Skipped when even the box is no nearer than the K-th (with 1 nm to spare for rounding):
       * the polyline lies in its box, so this obstacle would not be taken, and the choice is
       * the same as obstacle_slots.py's, which has no such shortcut. */
      const double bx = fmax(fmax(low[0] - obstacle[0], obstacle[0] - high[0]), 0.0);
      const double by = fmax(fmax(low[1] - obstacle[1], obstacle[1] - high[1]), 0.0);
      if (sqrt(bx * bx + by * by) - obstacle[2] - 1e-9 >= distance[NOBS - 1]) continue;
    }
    d = rti_path_distance(path, points, obstacle);
    if (count == NOBS && !(d < distance[NOBS - 1])) continue;
    for (i = count < NOBS ? count++ : NOBS - 1; i > 0 && d < distance[i - 1]; --i) {
      distance[i] = distance[i - 1];
      chosen[i] = chosen[i - 1];
    }
    distance[i] = d;
    chosen[i] = j;
  }
  for (s = 0; s < NOBS; ++s) { /* still chosen: keeps its slot */
    next[s] = -1;
    for (i = 0; i < count; ++i)
      if (slots[s] == chosen[i]) next[s] = slots[s];
  }
  for (i = 0, s = 0; i < count; ++i) { /* newly chosen: the free slots in order */
    int kept = 0;
    for (j = 0; j < NOBS; ++j) kept |= next[j] == chosen[i];
    if (kept) continue;
    while (next[s] != -1) ++s;
    next[s] = chosen[i];
  }
  for (s = 0; s < NOBS; ++s) { /* the slot's whole row; parked: its x, y at every stage */
    double *slot = p + 6 + RTI_OBS_WIDTH * s;
    slots[s] = next[s];
    if (next[s] < 0) {
      for (j = 0; j < RTI_OBS_WIDTH; ++j) slot[j] = in->parked[j < 3 ? j : (j - 3) % 2];
    } else {
      memcpy(slot, obstacles + RTI_OBS_WIDTH * next[s], RTI_OBS_WIDTH * sizeof(double));
    }
  }
}
#endif

/* One closed loop (rti_loop_inputs, rti_loop_outputs in rti_common.h). Returns < 0 if a
 * generated function failed. */
CASADI_SYMBOL_EXPORT int rti_closed_loop(void *handle, rti_loop_call *call) {
  rti_context *c = (rti_context *)handle;
  const rti_loop_inputs *in = &call->inputs;
  rti_loop_outputs *out = &call->outputs;
  const double sigma = in->localisation_sigma, rel = in->control_noise_rel, dt = in->dt;
  const double *target = in->target, *loc_noise = in->loc_noise, *ctrl_noise = in->ctrl_noise;
  const int max_steps = in->max_steps, warm_duals = in->warm_start_duals;
  /* Multipliers as one row of NC: those of w, then those of g. duals: the last solution's;
   * earlier: the dual guess the solve that gave them started from; lam0, alt0: both shifted. */
  double p[NP], guess[NW], w_out[NW], lam[NC];
  double prev[NW], duals[NC], earlier[NC], lam0[NC], alt0[NC];
  double state[3], measured[3], controls0[2], u[2];
#if NOBS > 0
  int slots[NOBS]; /* max_obstacles: each slot's obstacle index, -1 empty */
#endif
  int k, i, have_prev = 0, have_duals = 0, have_earlier = 0, reached = 0, timed_out = 0, steps = 0;
  double started = rti_now();
  rti_solve_inputs solve_in;
  rti_solve_outputs solve_out;
  solve_in.w0 = guess;
  solve_in.p = p;
  solve_in.lbw = in->lbw;
  solve_in.ubw = in->ubw;
  solve_in.lam_w0 = lam0;
  solve_in.lam_g0 = lam0 + NW;
  solve_in.alt_g0 = alt0 + NW;
  solve_in.feasibility_tol = in->feasibility_tol;
  solve_in.tol = in->sqp_tol;
  solve_in.max_iter = in->sqp_max_iter;
  solve_out.w = w_out;
  solve_out.lam_w = lam;
  solve_out.lam_g = lam + NW;
  memcpy(state, in->start, 3 * sizeof(double));
  memcpy(out->true_states, state, 3 * sizeof(double));
  memcpy(p + 3, target, 3 * sizeof(double));
#if NOBS > 0
  for (i = 0; i < NOBS; ++i) slots[i] = -1;
#endif
  if (!in->choose_obstacles && !RTI_MOVING)
    for (i = 6; i < NP; ++i) p[i] = in->obstacles[i - 6];
  for (k = 0; k <= max_steps; ++k) {
    double t0, c0, step_started = rti_now();
    int failed, ok;
    memcpy(measured, state, 3 * sizeof(double));
    measured[0] += loc_noise[2 * k] * sigma;
    measured[1] += loc_noise[2 * k + 1] * sigma;
    memcpy(out->measured_states + 3 * k, measured, 3 * sizeof(double));
    if (hypot(measured[0] - target[0], measured[1] - target[1]) <= in->goal_position_tol &&
        fabs(rti_wrap(measured[2] - target[2])) <= in->goal_rotation_tol) {
      reached = 1;
      break;
    }
    if (k == max_steps) break;
    if (in->timeout_s >= 0 && rti_now() - started > in->timeout_s) {
      timed_out = 1;
      break;
    }
    /* guesses.initial_guess("shifted"), NMPCController._dual_guess and CompiledRTI's second guess */
    if (have_prev && in->warm_start) rti_shifted_plan(prev, guess);
    else memset(guess, 0, sizeof(guess));
    if (have_duals && warm_duals) rti_shifted_duals(duals, in->shift_w, in->shift_g, lam0);
    else memset(lam0, 0, sizeof(lam0));
    if (have_earlier && warm_duals) rti_shifted_duals(earlier, in->shift_w, in->shift_g, alt0);
    memcpy(p, measured, 3 * sizeof(double));
#if NOBS > 0
    { /* with moving obstacles, this step's predictions */
      const double *obstacles = in->obstacles + (RTI_MOVING ? (size_t)k * in->n_obstacles * RTI_OBS_WIDTH : 0);
      if (RTI_MOVING && !in->choose_obstacles) memcpy(p + 6, obstacles, (NP - 6) * sizeof(double));
      if (in->choose_obstacles) {
        rti_choose_obstacles(in, obstacles, measured, prev, have_prev, slots, p);
        memcpy(out->obstacle_slots + (size_t)k * NOBS, slots, NOBS * sizeof(int));
      }
    }
#endif
    out->prev_flags[k] = (have_prev ? 1 : 0) | (have_duals ? 2 : 0) | (have_earlier ? 4 : 0);
    if (have_prev) memcpy(out->prev_plans + (size_t)k * NW, prev, sizeof(prev));
    if (have_duals) memcpy(out->prev_duals + (size_t)k * NC, duals, sizeof(duals));
    if (have_earlier) memcpy(out->prev_earlier + (size_t)k * NC, earlier, sizeof(earlier));
    solve_in.alt_w0 = have_earlier && warm_duals ? alt0 : 0;
    c0 = rti_cpu_now();
    t0 = rti_now();
    failed = rti_solve(c, &solve_in, &solve_out);
    out->solve_times[k] = rti_now() - t0;
    out->cpu_times[k] = rti_cpu_now() - c0;
    if (failed < 0) return -1;
    ok = !failed;
    if (ok) {
      double sum = 0;
      for (i = 0; i < NW; ++i) sum += w_out[i];
      ok = isfinite(sum);
    }
    if (ok) {
      have_earlier = have_duals && warm_duals; /* this solve's dual guess, for the next one */
      if (have_earlier) memcpy(earlier, lam0, sizeof(lam0));
      memcpy(duals, lam, sizeof(lam));
      have_duals = 1;
      memcpy(prev, w_out, sizeof(prev));
    } else if (have_prev) {
      /* closed_loop: apply the previous plan shifted (it becomes the previous plan) */
      rti_shifted_plan(prev, guess);
      memcpy(prev, guess, sizeof(prev));
    } else {
      memset(prev, 0, sizeof(prev));
    }
    have_prev = 1;
    controls0[0] = prev[0];
    controls0[1] = prev[1];
    u[0] = controls0[0] * (1.0 + rel * ctrl_noise[2 * k]);
    u[1] = controls0[1] * (1.0 + rel * ctrl_noise[2 * k + 1]);
    rti_advance(in->rk4, state, u, dt, state);
    memcpy(out->true_states + 3 * (k + 1), state, 3 * sizeof(double));
    out->commanded[2 * k] = controls0[0];
    out->commanded[2 * k + 1] = controls0[1];
    out->applied[2 * k] = u[0];
    out->applied[2 * k + 1] = u[1];
    out->phases[2 * k] = solve_out.linearisation_s;
    out->phases[2 * k + 1] = solve_out.qp_s;
    out->sqp_iterations[k] = solve_out.sqp_iterations;
    out->qp_iterations[k] = solve_out.qp_iterations;
    out->success[k] = ok;
    steps = k + 1;
    out->step_times[k] = rti_now() - step_started;
  }
  out->steps = steps;
  out->reached = reached;
  out->timed_out = timed_out;
  return 0;
}
