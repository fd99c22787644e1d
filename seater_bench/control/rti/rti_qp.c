/* The compiled real-time iteration of seater_bench.control.rti, part 2 of 3: the QP.
 *
 * DAQP's dual active-set method (DAQP 0.5, the version CasADi ships, in CasADi's libdaqp: its
 * workspace, setup and LDL' routines), with the problem's LDP formed and kept here as rows of
 * four-column blocks (rti_v4) and the routines that read its rows rewritten on them, line for
 * line with DAQP's but vectorised: rti_form_ldp, rti_update_v_d, the slacks of rti_add_infeasible,
 * rti_update_LDL_add, rti_compute_primal_and_fval, rti_ldp2qp_solution, and the working-set
 * bookkeeping that calls them. rti_qp solves one QP from the data rti_driver.c forms:
 *     min 0.5 dw' H dw + q' dw  s.t.  blower <= dw <= bupper (simple bounds),
 *                                     blower <= A dw <= bupper (the rows after NW),
 * its working set started from the constraints the given multipliers mark as active (or a second
 * guess's, rti_qp).
 */

/* A guess's constraint states into DAQP's workspace, as DAQP's update_ldp(UPDATE_sense) marks
 * them: from multipliers in CasADi's sign convention (< 0: at the lower bound, > 0: at the upper
 * bound); rows whose bounds meet (or nearly) active and immutable, a zero row of M (rti_form_ldp)
 * immutable and inactive. Returns EXIT_INFEASIBLE for crossed bounds. */
static int rti_guess_senses(rti_context *c, const double *lam_w, const double *lam_g) {
  DAQPWorkspace *work = &c->work;
  int i;
  for (i = 0; i < NC; ++i) {
    const double lam = i < NW ? lam_w[i] : lam_g[i - NW], gap = c->bupper[i] - c->blower[i];
    int sense = 0;
    if (c->blower[i] == c->bupper[i]) sense = ACTIVE | IMMUTABLE;
    else if (lam < 0 && c->blower[i] > -RTI_INF) sense = ACTIVE | LOWER;
    else if (lam > 0 && c->bupper[i] < RTI_INF) sense = ACTIVE;
    if (i >= NW && c->zero_row[i - NW]) sense = IMMUTABLE;
    if (!(sense & IMMUTABLE)) {
      if (gap < -work->settings->primal_tol) return EXIT_INFEASIBLE;
      if (gap < work->settings->zero_tol) sense |= ACTIVE + IMMUTABLE;
    }
    work->sense[i] = sense;
  }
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
  rti_v4 *R = c->R, *X = c->R; /* H's rows, then R's in their place, then its inverse X in R's */
  for (i = 0; i < NW; ++i) { /* row i of R, R'R = H + eps I: each block summed over the rows above */
    double *ri = (double *)(R + i * NB), inverse;
    for (b = i / 4; b < NB; ++b) {
      rti_v4 sum = R[i * NB + b], other = {0, 0, 0, 0}; /* two sums: half the latency */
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
    double a[4][4 * NB]; /* A's rows, copied: M's are written in their place */
    for (q = 0; q < 4; ++q) { /* past the last row: repeat it (computed, not stored) */
      const int row = k + (q < rows ? q : 0);
      memcpy(a[q], c->M + row * NB, sizeof(a[q]));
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
      c->a_scale[k + q] = 1;
      c->zero_row[k + q] = norm < zero_tol;
      if (c->zero_row[k + q]) continue;
      c->a_scale[k + q] = sqrt(norm);
      norm = 1.0 / c->a_scale[k + q];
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

/* out[i] = rows[i] . x for n rows, four at a time (four independent sums in registers; not
 * eight: the working set's products are often fewer than eight). */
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

/* DAQP's update_ldp(UPDATE_v | UPDATE_d) on this file's LDP: v = R^-T q (R^-T from the
 * normalised rows: Rinv' = sum over rows j of row_j / scaling_j), and d = b scaled + rows . v. */
RTI_KERNEL static void rti_update_v_d(rti_context *c) {
  DAQPWorkspace *work = &c->work;
  double mu[NC];
  rti_v4 v[NB];
  int i, b;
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
 * would trade them one per iteration, about twice the iterations of a start from nothing (where
 * the plan switches to the other side of an obstacle). Computed at the guessed set's stationary
 * point, as DAQP's first iteration does (which reuses the factorisation); the QP's solution is
 * the same either way. */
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

/* Whether the guess whose states rti_guess_senses marked is a start worth taking: its working set
 * is linearly independent and not poor (rti_guess_is_poor). */
static int rti_guess_is_good(rti_context *c) {
  reset_daqp_workspace(&c->work);
  return rti_activate_constraints(c) >= 0 && !rti_guess_is_poor(c);
}

/* One QP from the data in c: its LDP, a working set to start from, DAQP's iterations; returns
 * DAQP's exit flag. The start: the guess's working set (multipliers lam_w, lam_g), else that of
 * the second guess (alt_w, alt_g, if not NULL), else the equalities alone. */
static int rti_qp(rti_context *c, const double *lam_w, const double *lam_g, const double *alt_w,
                  const double *alt_g) {
  int flag;
  if ((flag = rti_form_ldp(c)) < 0) return flag;
  rti_update_v_d(c);
  if ((flag = rti_guess_senses(c, lam_w, lam_g)) < 0) return flag;
  if (!rti_guess_is_good(c) && !(alt_w && rti_guess_senses(c, alt_w, alt_g) == 0 && rti_guess_is_good(c)))
    if (rti_cold_start(c) < 0) return EXIT_OVERDETERMINED_INITIAL;
  rti_daqp_solve(c);
  return c->result.exitflag;
}
