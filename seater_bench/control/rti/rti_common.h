/* The compiled real-time iteration of seater_bench.control.rti, part 1 of 3: what the other two share.
 *
 * rti.py compiles one source: the CasADi-generated stage functions, the sizes (#defines), then
 * rti_common.h, rti_qp.c and rti_driver.c, in this order. Defined in front: NW, NG, NP (sizes of
 * the controls w, the keep-outs g, the parameters p), NSTAGE (the horizon), NOBS (obstacles),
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
