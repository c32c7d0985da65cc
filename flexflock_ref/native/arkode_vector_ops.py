"""Serial N_Vector operations for the ARKODE glue, compiled with the glue's flags (C source text).

SUNDIALS documents the N_Vector operation table as the place where a user supplies vector kernels;
:mod:`.arkode_glue` installs these in the vectors it gives ARKODE (its clones copy the table), unless
``ArkodeOptions.vector_ops = "sundials"``. Why: Debian 12's libsundials is built without optimisation
(-O0 code, every operand through the stack), so that its vector operations, ``N_VLinearCombination`` above
all, took a large share of a run. Each operation computes what SUNDIALS documents for it, per element
in the same order (sums accumulated sequentially; -ffp-contract=off): results equal the library's to
rounding (tests/flexflock_ref/engines/test_arkode_engine.py).
"""
from __future__ import annotations

VECTOR_OPS = r"""
/* serial N_Vector operations (see the module docstring of arkode_vector_ops.py) */
#define FFV(v) NV_DATA_S(v)
#define FFN(v) NV_LENGTH_S(v)
static void ffv_linearsum(realtype a, N_Vector x, realtype b, N_Vector y, N_Vector z) {
  double *restrict zd = FFV(z); const double *xd = FFV(x), *yd = FFV(y); long long n = FFN(z);
  if (b == 1.0 && z == y) { for (long long j = 0; j < n; ++j) zd[j] += a * xd[j]; return; }
  if (a == 1.0 && z == x) { for (long long j = 0; j < n; ++j) zd[j] += b * yd[j]; return; }
  for (long long j = 0; j < n; ++j) zd[j] = a * xd[j] + b * yd[j];
}
static void ffv_const(realtype c, N_Vector z) { double* zd = FFV(z); for (long long j = 0; j < FFN(z); ++j) zd[j] = c; }
static void ffv_prod(N_Vector x, N_Vector y, N_Vector z) {
  double *zd = FFV(z), *xd = FFV(x), *yd = FFV(y); for (long long j = 0; j < FFN(z); ++j) zd[j] = xd[j] * yd[j];
}
static void ffv_div(N_Vector x, N_Vector y, N_Vector z) {
  double *zd = FFV(z), *xd = FFV(x), *yd = FFV(y); for (long long j = 0; j < FFN(z); ++j) zd[j] = xd[j] / yd[j];
}
static void ffv_scale(realtype c, N_Vector x, N_Vector z) {
  double *zd = FFV(z), *xd = FFV(x); for (long long j = 0; j < FFN(z); ++j) zd[j] = c * xd[j];
}
static void ffv_abs(N_Vector x, N_Vector z) { double *zd = FFV(z), *xd = FFV(x); for (long long j = 0; j < FFN(z); ++j) zd[j] = fabs(xd[j]); }
static void ffv_inv(N_Vector x, N_Vector z) { double *zd = FFV(z), *xd = FFV(x); for (long long j = 0; j < FFN(z); ++j) zd[j] = 1.0 / xd[j]; }
static void ffv_addconst(N_Vector x, realtype b, N_Vector z) {
  double *zd = FFV(z), *xd = FFV(x); for (long long j = 0; j < FFN(z); ++j) zd[j] = xd[j] + b;
}
static realtype ffv_wsqrsum(N_Vector x, N_Vector w) {
  const double *xd = FFV(x), *wd = FFV(w); double s = 0.0;
  for (long long j = 0; j < FFN(x); ++j) { double q = xd[j] * wd[j]; s += q * q; }
  return s;
}
static realtype ffv_wrmsnorm(N_Vector x, N_Vector w) { return sqrt(ffv_wsqrsum(x, w) / FFN(x)); }
static realtype ffv_maxnorm(N_Vector x) {
  const double* xd = FFV(x); double m = 0.0; for (long long j = 0; j < FFN(x); ++j) if (fabs(xd[j]) > m) m = fabs(xd[j]);
  return m;
}
static realtype ffv_min(N_Vector x) {
  const double* xd = FFV(x); double m = xd[0]; for (long long j = 1; j < FFN(x); ++j) if (xd[j] < m) m = xd[j];
  return m;
}
/* z = sum_i c_i X_i, accumulated in the order of i (z may be X[0]); in blocks of 512 elements, one
   pass per vector inside a block (each inner loop vectorises; the block of z stays in L1) */
static int ffv_linearcombination(int nv, realtype* c, N_Vector* X, N_Vector z) {
  double* restrict zd = FFV(z); long long n = FFN(z);
  int in_place = X[0] == z;
  for (long long j0 = 0; j0 < n; j0 += 512) {
    long long j1 = n - j0 < 512 ? n : j0 + 512;
    if (in_place) { if (c[0] != 1.0) for (long long j = j0; j < j1; ++j) zd[j] *= c[0]; }
    else { const double* restrict x0 = FFV(X[0]); double c0 = c[0]; for (long long j = j0; j < j1; ++j) zd[j] = c0 * x0[j]; }
    for (int i = 1; i < nv; ++i) {
      const double* restrict xi = FFV(X[i]); double ci = c[i];
      for (long long j = j0; j < j1; ++j) zd[j] += ci * xi[j];
    }
  }
  return 0;
}
/* Z_i = a_i x + Y_i */
static int ffv_scaleaddmulti(int nv, realtype* a, N_Vector x, N_Vector* Y, N_Vector* Z) {
  const double* xd = FFV(x); long long n = FFN(x);
  for (int i = 0; i < nv; ++i) {
    const double* yd = FFV(Y[i]); double* zd = FFV(Z[i]);
    for (long long j = 0; j < n; ++j) zd[j] = a[i] * xd[j] + yd[j];
  }
  return 0;
}
static void ffv_install(N_Vector v, int fast) {
  N_VEnableFusedOps_Serial(v, SUNTRUE);
  if (!fast) return;
  N_Vector_Ops o = v->ops;
  o->nvlinearsum = ffv_linearsum; o->nvconst = ffv_const; o->nvprod = ffv_prod; o->nvdiv = ffv_div;
  o->nvscale = ffv_scale; o->nvabs = ffv_abs; o->nvinv = ffv_inv; o->nvaddconst = ffv_addconst;
  o->nvwrmsnorm = ffv_wrmsnorm; o->nvwsqrsumlocal = ffv_wsqrsum; o->nvmaxnorm = ffv_maxnorm; o->nvmin = ffv_min;
  o->nvlinearcombination = ffv_linearcombination; o->nvscaleaddmulti = ffv_scaleaddmulti;
}
"""
