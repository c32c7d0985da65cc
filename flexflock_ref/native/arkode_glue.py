"""C glue between SUNDIALS ARKODE (ERKStep) and the compiled topology kernels, built into one library.

The stepping, error control, dense output and root finding are ARKODE's (an explicit table chosen
by name, ``ArkodeOptions.table``, looked up by ``ff_ark_table_id``; ``ERKStepRootInit``; ``ERKStepGetDky``;
``ERKStepReset`` after a switch). This file only connects them to the generated kernels of
:mod:`.topology_kernels` (the same C source, compiled into the same library, so a right-hand side
is a C call) and applies the event rules of :mod:`flexflock_ref.events` in C:

* event functions, two per candidate pair k: ``g[2k] = r - mu`` for an active pair (``range_reached``),
  ``mu - r_join`` for an inactive one (``join``), ``g[2k+1] = mu - collision_mu`` for an active pair
  (``collision``), 1 otherwise. ARKODE gets one root function, the smallest *armed* one (direction -1:
  decreasing crossings). A function is armed while it is above zero; one that fired stays disarmed
  until it is back above zero (a crossing is a change from > 0 to <= 0, as in
  ``EventRules.conditions``). One function instead of 2 Mc: ARKODE's root search then loops over one
  value, not over every pair at each of its ~10 iterations per event;
* a batch of roots at one time is applied in the order of ``events.APPLY_ORDER`` (collisions, ranges
  reached with their leaves, joins; pairs ascending), V evaluated in full before the batch and
  changed by twice the entering / leaving edge's potential per switch, exactly as
  :func:`flexflock_ref.events.apply_events`; then the level-triggered joins at the new state (a second
  batch at the same time), then ``ERKStepReset`` (the root functions changed meaning);
* each event is written to a log row (t, kind, pair index, mu, V before, V after) for Python.

It returns to Python only at the end, when the Verlet list is stale at a step's end (the state of
the step's start is handed back: the step is redone on a new list), at every event when
``apply_events`` is 0 (Python applies them: stop conditions), or on a failure.
"""
from __future__ import annotations

from .arkode_vector_ops import VECTOR_OPS

#: libraries the glue links against (Debian: libsundials-dev)
SUNDIALS_LIBS = ("-lsundials_arkode", "-lsundials_nvecserial", "-lsundials_generic")

#: return codes of ``ff_ark_run`` (dispatch table in :mod:`flexflock_ref.engines.arkode`)
CODES = {0: "end", 1: "stale", 2: "event", -1: "failed"}
#: event kinds of the log rows (``events.APPLY_ORDER`` numbering, plus the leave)
KINDS = {0: "collision", 1: "range_reached", 2: "join", 3: "leave"}

# The fields of ``ffa_run`` in order; every one 8 bytes (long long, double or a pointer), so the ctypes
# mirror in arkode_library has no padding questions.
FIELDS = (
    # sizes and topology (caller's arrays)
    ("n", "i"), ("m", "i"), ("I", "p"), ("J", "p"), ("p", "p"),
    # state: z (nz) and active (m) at t, updated in place
    ("z", "p"), ("active", "p"), ("t", "d"), ("t_end", "d"), ("h", "d"), ("rtol", "d"), ("atol", "d"),
    # event rules
    ("r", "d"), ("r_join", "d"), ("coll_mu", "d"), ("join_d", "d"), ("radius", "i"), ("has_range", "i"),
    ("apply_events", "i"), ("verify", "i"), ("interp_degree", "i"), ("max_etf", "i"), ("fast_ops", "i"),
    # the Butcher table (an ARKODE_ERKTableID)
    ("table", "i"),
    # Verlet list: gradient points at build (2n interleaved) and the displacement allowed (NULL: none)
    ("Xb", "p"), ("max_disp", "d"),
    # output times and samples (rows of nz and of m)
    ("tout", "p"), ("ntout", "i"), ("next_out", "i"), ("Zout", "p"), ("Aout", "p"), ("out_cap", "i"),
    ("n_out", "i"),
    # event log (rows of 6) and, with apply_events 0, the root indices fired
    ("ev", "p"), ("ev_cap", "i"), ("n_ev", "i"), ("fired", "p"), ("n_fired", "i"),
    ("max_steps", "i"),
    # counters
    ("steps", "i"), ("attempts", "i"), ("nfe", "i"), ("nge", "i"), ("nroot_returns", "i"), ("resets", "i"),
    ("verify_steps", "i"), ("netf", "i"),
    ("priv", "p"), ("msg", "p"),
)

_C_TYPE = {"i": "long long", "d": "double", "p": "void*"}


def _struct() -> str:
    return "typedef struct {\n" + "".join(f"  {_C_TYPE[t]} {name};\n" for name, t in FIELDS) + "} ffa_run;\n"


GLUE = r"""
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <arkode/arkode_erkstep.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>

""" + _struct() + r"""

""" + VECTOR_OPS + r"""

typedef struct {
  SUNContext sun;
  void *mem, *vmem;           /* the integrator with roots, and one without (the verifying step) */
  N_Vector y, yout, ytn, yv;
  long long n, m, nz, na;
  const long long *I, *J;
  long long *act, *Ia, *Ja;   /* the active pairs (na) and their agents */
  double *mu, *ws, *X, *Xs, *yold, *pv, *a0, *a_pre;  /* a0: the active set before a batch */
  int *roots;                /* the functions that fired at a root (2m) */
  long long *hitq;           /* the pairs of a batch (m) */
  char *armed;
  double *gk;                 /* event function values (2m) */
  double *o_range, *o_join, *o_coll;  /* the root function's masks (m each, see ffa_arm) */
  long long n_disarmed;
  int act_dirty;              /* the active list (act, Ia, Ja) is not that of R->active */
  ffa_run* R;
} ffa_ctx;

static int ffa_f(realtype t, N_Vector y, N_Vector ydot, void* ud) {
  ffa_ctx* c = (ffa_ctx*) ud;
  (void) t;
#ifdef FF_HAVE_SIMD
  ff_rhs_active_v(c->n, c->m, c->na, N_VGetArrayPointer(y), (const double*) c->R->p, c->Ia, c->Ja, c->act,
                  N_VGetArrayPointer(ydot), c->ws);
#else
  ff_rhs_active(c->n, c->m, c->na, N_VGetArrayPointer(y), (const double*) c->R->p, c->I, c->J, c->act,
                N_VGetArrayPointer(ydot), c->ws);
#endif
  return 0;
}

/* gradient points X (2n, interleaved) at state z: the vectorised field kernel where the library has
   it (one call for all agents instead of one per agent); every mu of the glue comes from here, so the
   root function and the tests of which pairs fired see the same numbers */
static void ffa_points(ffa_ctx* c, const double* z) {
#ifdef FF_HAVE_SIMD
  long long n = c->n;
  double* w = c->Xs;
  const double* in[2] = {z, z + n};
  double* out[5] = {w, w + n, w + 2 * n, w + 3 * n, w + 4 * n};
  ff_field_v(n, in, 0, out);
  for (long long i = 0; i < n; ++i) { c->X[2 * i] = w[i]; c->X[2 * i + 1] = w[n + i]; }
#else
  ff_gradient_points(c->n, 1, z, c->nz, c->X, c->ws);
#endif
}

/* mu of every candidate pair at z into c->mu (as ff_mu: ||X_j - X_i||) */
static void ffa_mu(ffa_ctx* c, const double* z) {
  ffa_points(c, z);
  const double* X = c->X;
  const long long *I = c->I, *J = c->J;
  for (long long k = 0; k < c->m; ++k) {
    double dx = X[2 * J[k]] - X[2 * I[k]], dy = X[2 * J[k] + 1] - X[2 * I[k] + 1];
    c->mu[k] = sqrt(dx * dx + dy * dy);
  }
}

/* the event functions of every pair at state z into c->gk (2m): > 0 before the event, <= 0 at/after.
   have_mu: c->mu already holds mu at z's positions (the callers at a root: the batch, the level batch
   and the re-arming all see the same x, y; only d and the activity change), not computed again */
static void ffa_gvals(ffa_ctx* c, const double* z, int have_mu) {
  ffa_run* R = c->R;
  const double* a = (const double*) R->active;
  double* g = c->gk;
  if (!have_mu) ffa_mu(c, z);
  for (long long k = 0; k < c->m; ++k) {
    double mu = c->mu[k];
    if (a[k] != 0.0) {
      g[2 * k] = R->has_range ? R->r - mu : 1.0;
      g[2 * k + 1] = mu - R->coll_mu;
    } else {
      g[2 * k] = R->radius ? mu - R->r_join : 1.0;
      g[2 * k + 1] = 1.0;
    }
  }
}

/* armed: the functions positive at z (a crossing is a change from > 0 to <= 0, as in
   EventRules.conditions: a collided pair that stays close does not fire again); the values as in
   ffa_gvals (c->gk), the arming and the root function's masks in the same pass over the pairs */
static void ffa_arm(ffa_ctx* c, const double* z, int after_batch, int have_mu) {
  ffa_run* R = c->R;
  if (!have_mu) ffa_mu(c, z);
  const double* a = (const double*) R->active;
  double* g = c->gk;
  long long off = 0;
  for (long long k = 0; k < c->m; ++k) {
    double mu = c->mu[k];
    int on = a[k] != 0.0;
    if (on) {
      g[2 * k] = R->has_range ? R->r - mu : 1.0;
      g[2 * k + 1] = mu - R->coll_mu;
    } else {
      g[2 * k] = R->radius ? mu - R->r_join : 1.0;
      g[2 * k + 1] = 1.0;
    }
    char arm0 = g[2 * k] > 0.0, arm1 = g[2 * k + 1] > 0.0;
    /* a function that just fired on a pair whose activity it did not change (a collision, a range
       reached on a fixed graph) has crossed: it must go back above zero before it fires again, even
       where the state at the event (from the verifying step) puts it a rounding error above */
    if (after_batch && a[k] == c->a_pre[k]) {
      if (c->roots[2 * k]) arm0 = 0;
      if (c->roots[2 * k + 1]) arm1 = 0;
    }
    c->armed[2 * k] = arm0; c->armed[2 * k + 1] = arm1;
    off += !arm0 + !arm1;
    /* the root function's masks: an offset 0 where the function is armed (it takes part in the max
       or min of ffa_g), -inf / +inf where it does not */
    c->o_range[k] = on && R->has_range && arm0 ? 0.0 : -INFINITY;
    c->o_join[k] = !on && R->radius && arm0 ? 0.0 : INFINITY;
    c->o_coll[k] = on && arm1 ? 0.0 : INFINITY;
  }
  c->n_disarmed = off;
}

/* ARKODE's one root function: the smallest armed event function (continuous; it crosses zero
   where the first pair does; the pairs that fired are read off c->gk at the root). The armed functions
   are r - mu (active, range), mu - r_join (inactive, join) and mu - coll_mu (active, collision); the
   constant ones (1) and the disarmed ones do not count, and 1 bounds the value, as in c->gk. The min
   of r - mu over a set is r - sqrt(max q) with q = mu^2 (sqrt and a subtraction are correctly rounded,
   so monotone: the same double as the min of the pairs' r - mu), the mins of the others likewise:
   one sqrt per function kind instead of one per pair, the same value. */
static int ffa_g(realtype t, N_Vector y, realtype* g, void* ud) {
  ffa_ctx* c = (ffa_ctx*) ud;
  ffa_run* R = c->R;
  (void) t;
  R->nge++;  /* counted here: ARKODE's own counter restarts at each ERKStepReset */
  ffa_points(c, N_VGetArrayPointer(y));
  const double* X = c->X;
  const double *orr = c->o_range, *oj = c->o_join, *oc = c->o_coll;
  const long long *I = c->I, *J = c->J;
  double hi = -INFINITY, lj = INFINITY, lc = INFINITY;
  /* max / min reductions gcc vectorises only when told (their order does not change their value) */
#pragma omp simd reduction(max:hi) reduction(min:lj, lc)
  for (long long k = 0; k < c->m; ++k) {
    double dx = X[2 * J[k]] - X[2 * I[k]], dy = X[2 * J[k] + 1] - X[2 * I[k] + 1];
    double q = dx * dx + dy * dy;  /* as ff_mu, before its sqrt */
    double ar = q + orr[k], aj = q + oj[k], ac = q + oc[k];  /* q or -inf / +inf: exact */
    hi = ar > hi ? ar : hi;
    lj = aj < lj ? aj : lj;
    lc = ac < lc ? ac : lc;
  }
  double lo = 1.0;
  if (hi > -INFINITY) { double v = R->r - sqrt(hi); lo = v < lo ? v : lo; }
  if (lj < INFINITY) { double v = sqrt(lj) - R->r_join; lo = v < lo ? v : lo; }
  if (lc < INFINITY) { double v = sqrt(lc) - R->coll_mu; lo = v < lo ? v : lo; }
  g[0] = lo;
  return 0;
}

static void ffa_msg(ffa_run* R, const char* what, long long flag) {
  snprintf((char*) R->msg, 256, "%s (ARKODE flag %lld: %s)", what, flag, ERKStepGetReturnFlagName(flag));
}

static void ffa_active_list(ffa_ctx* c) {
  c->act_dirty = 0;
  const double* a = (const double*) c->R->active;
  long long na = 0;
  for (long long k = 0; k < c->m; ++k)
    if (a[k] != 0.0) { c->act[na] = k; c->Ia[na] = c->I[k]; c->Ja[na] = c->J[k]; ++na; }
  c->na = na;
}

/* V at z with the current active set: 2 sum of the active pairs' potentials + the heading term
   (as PairLoop.lyapunov); c->X holds the gradient points at z (the batch's caller computed them) */
static double ffa_lyapunov(ffa_ctx* c, const double* z) {
  if (c->act_dirty) ffa_active_list(c);
  double s = 0.0, h = 0.0;
#ifdef FF_HAVE_EMET_V
  /* the pair values vectorised like ff_rhs_active_v (chunks of gathered agents; the potentials summed
     in list order): V in full is taken at every batch, 6000 edges at N = 1000 */
  enum { CH = 256 };
  double b[10 * CH];
  double *xi0 = b, *xi1 = b + CH, *xj0 = b + 2 * CH, *xj1 = b + 3 * CH, *dk = b + 4 * CH;
  const double* in[5] = {xi0, xi1, xj0, xj1, dk};
  const double* un[1] = {(const double*) c->R->p};
  double* out[5] = {b + 5 * CH, b + 6 * CH, b + 7 * CH, b + 8 * CH, b + 9 * CH};
  const double *X = c->X, *d = z + 3 * c->n;
  for (long long a0 = 0; a0 < c->na; a0 += CH) {
    long long cnt = c->na - a0 < CH ? c->na - a0 : CH;
    for (long long u = 0; u < cnt; ++u) {
      long long i = c->Ia[a0 + u], j = c->Ja[a0 + u];
      xi0[u] = X[2 * i]; xi1[u] = X[2 * i + 1]; xj0[u] = X[2 * j]; xj1[u] = X[2 * j + 1]; dk[u] = d[c->act[a0 + u]];
    }
    ff_emet_v(cnt, in, un, out);
    for (long long u = 0; u < cnt; ++u) s += out[4][u];
  }
#pragma omp simd reduction(+:h)
  for (long long i = 0; i < c->n; ++i) { double th = z[2 * c->n + i]; h += cos(th) * cos(th) + sin(th) * sin(th); }
#else
  ff_pval_active(c->n, c->na, z, (const double*) c->R->p, c->I, c->J, c->act, c->pv, c->ws);
  for (long long a = 0; a < c->na; ++a) s += c->pv[a];
  for (long long i = 0; i < c->n; ++i) { double th = z[2 * c->n + i]; h += cos(th) * cos(th) + sin(th) * sin(th); }
#endif
  return 2.0 * s + 0.5 * h;
}

static double ffa_pval(ffa_ctx* c, const double* z, long long q) {
  double out;
  ff_pval_active(c->n, 1, z, (const double*) c->R->p, c->I, c->J, &q, &out, c->ws);
  return out;
}

static int ffa_log(ffa_ctx* c, double t, int kind, long long q, double mu, double V0, double V1) {
  ffa_run* R = c->R;
  if (R->n_ev >= R->ev_cap) return -1;
  double* row = (double*) R->ev + 6 * R->n_ev++;
  row[0] = t; row[1] = kind; row[2] = (double) q; row[3] = mu; row[4] = V0; row[5] = V1;
  return 0;
}

/* one batch at time t on the state z (in place): the roots flagged in c->roots, or (level == 1) the
   inactive pairs with mu <= r_join; returns the number of events, -1 when the log is full; have_mu as
   in ffa_gvals (a batch changes no position: c->mu is mu at z afterwards either way) */
static long long ffa_batch(ffa_ctx* c, double t, double* z, int level, int have_mu) {
  ffa_run* R = c->R;
  double* a = (double*) R->active;
  long long n = c->n, m = c->m, count = 0;
  int have_V = 0;
  double V = 0.0;
  if (!have_mu) ffa_mu(c, z);
  /* the pairs that can take part, ascending, in one pass (a switch changes neither mu nor the roots
     nor a0, so the set is the batch's from the start; the kinds below go over it in order) */
  long long nh = 0, *hq = c->hitq;
  if (level) {
    if (R->radius)
      for (long long q = 0; q < m; ++q) if (a[q] == 0.0 && c->mu[q] <= R->r_join) hq[nh++] = q;
  } else {
    for (long long q = 0; q < m; ++q) if (c->roots[2 * q] | c->roots[2 * q + 1]) hq[nh++] = q;
  }
  if (!nh) return 0;
  memcpy(c->a0, a, sizeof(double) * m);  /* a pair's kind is decided by its activity before the batch */
  const double* a0 = c->a0;
  for (int kind = 0; kind < 3; ++kind) {          /* events.APPLY_ORDER: collision, range_reached, join */
    for (long long u = 0; u < nh; ++u) {
      long long q = hq[u];
      int hit;
      if (level) hit = kind == 2 && R->radius && a0[q] == 0.0 && c->mu[q] <= R->r_join;
      else if (kind == 0) hit = c->roots[2 * q + 1] != 0 && a0[q] != 0.0;
      else if (kind == 1) hit = c->roots[2 * q] != 0 && a0[q] != 0.0 && R->has_range;
      else hit = c->roots[2 * q] != 0 && a0[q] == 0.0 && R->radius;
      if (!hit) continue;
      if (!have_V) { V = ffa_lyapunov(c, z); have_V = 1; }
      double V0 = V, mu = c->mu[q];
      ++count;
      if (kind == 2) {
        a[q] = 1.0; c->act_dirty = 1;
        z[3 * n + q] = R->join_d;
        V = V0 + 2.0 * ffa_pval(c, z, q);
        if (ffa_log(c, t, 2, q, mu, V0, V)) return -1;
        continue;
      }
      if (ffa_log(c, t, kind, q, mu, V0, V0)) return -1;
      if (kind == 1 && R->radius) {
        V = V0 - 2.0 * ffa_pval(c, z, q);
        a[q] = 0.0; c->act_dirty = 1;
        if (ffa_log(c, t, 3, q, mu, V0, V)) return -1;
      }
    }
  }
  return count;
}

static int ffa_setup(ffa_ctx* c, void* mem, int roots) {
  ffa_run* R = c->R;
  if (ERKStepSetTableNum(mem, (ARKODE_ERKTableID) R->table)) return -1;
  if (ERKStepSStolerances(mem, R->rtol, R->atol)) return -1;
  if (ERKStepSetUserData(mem, c)) return -1;
  if (ERKStepSetMaxNumSteps(mem, -1)) return -1;  /* the step budget is counted here */
  if (ERKStepSetStopTime(mem, R->t_end)) return -1;
  if (ERKStepSetMaxErrTestFails(mem, (int) R->max_etf)) return -1;
  if (R->interp_degree >= 0 && ERKStepSetInterpolantDegree(mem, (int) R->interp_degree)) return -1;
  if (roots && c->m > 0) {
    int dir = -1;  /* only decreasing crossings */
    if (ERKStepRootInit(mem, 1, ffa_g) || ERKStepSetRootDirection(mem, &dir)) return -1;
    ERKStepSetNoInactiveRootWarn(mem);
  }
  return 0;
}

/* ARKODE's explicit Butcher tables by name (the enum's values are the header's, not assumed here) */
long long ff_ark_table_id(const char* name) {
#define FFA_T(x) if (!strcmp(name, #x)) return (long long) x;
  FFA_T(ARKODE_HEUN_EULER_2_1_2) FFA_T(ARKODE_BOGACKI_SHAMPINE_4_2_3) FFA_T(ARKODE_ARK324L2SA_ERK_4_2_3)
  FFA_T(ARKODE_ZONNEVELD_5_3_4) FFA_T(ARKODE_ARK436L2SA_ERK_6_3_4) FFA_T(ARKODE_SAYFY_ABURUB_6_3_4)
  FFA_T(ARKODE_CASH_KARP_6_4_5) FFA_T(ARKODE_FEHLBERG_6_4_5) FFA_T(ARKODE_DORMAND_PRINCE_7_4_5)
  FFA_T(ARKODE_ARK548L2SA_ERK_8_4_5) FFA_T(ARKODE_VERNER_8_5_6) FFA_T(ARKODE_FEHLBERG_13_7_8)
  FFA_T(ARKODE_ARK437L2SA_ERK_7_3_4) FFA_T(ARKODE_ARK548L2SAb_ERK_8_4_5)
#undef FFA_T
  return -1;
}

void ff_ark_free(ffa_run* R) {
  ffa_ctx* c = (ffa_ctx*) R->priv;
  if (!c) return;
  if (c->mem) ERKStepFree(&c->mem);
  if (c->vmem) ERKStepFree(&c->vmem);
  N_Vector vs[4] = {c->y, c->yout, c->ytn, c->yv};
  for (int k = 0; k < 4; ++k) if (vs[k]) N_VDestroy(vs[k]);
  free(c->act); free(c->Ia); free(c->Ja); free(c->mu); free(c->ws); free(c->X); free(c->Xs); free(c->yold); free(c->pv); free(c->a0); free(c->a_pre);
  free(c->roots); free(c->hitq); free(c->armed); free(c->gk); free(c->o_range); free(c->o_join); free(c->o_coll);
  if (c->sun) SUNContext_Free(&c->sun);
  free(c);
  R->priv = NULL;
}

/* restart at (R->t, R->z, R->active) with the first step R->h (0: ARKODE's estimate) */
static int ffa_reset(ffa_ctx* c, int after_batch, int have_mu) {
  ffa_run* R = c->R;
  if (c->act_dirty) ffa_active_list(c);
  ffa_arm(c, (const double*) R->z, after_batch, have_mu);
  memcpy(N_VGetArrayPointer(c->y), R->z, sizeof(double) * c->nz);
  if (R->h > 0.0) ERKStepSetInitStep(c->mem, R->h);
  R->resets++;
  return ERKStepReset(c->mem, R->t, c->y);
}

/* an integrator for the current candidate list at R->t, R->z; level-triggered joins applied first */
long long ff_ark_new(ffa_run* R) {
  ffa_ctx* c = (ffa_ctx*) calloc(1, sizeof(ffa_ctx));
  long long n = R->n, m = R->m, nz = 3 * n + m;
  R->priv = c;
  c->R = R; c->n = n; c->m = m; c->nz = nz; c->act_dirty = 1;
  c->I = (const long long*) R->I; c->J = (const long long*) R->J;
  long long mm = m > 0 ? m : 1;
  c->act = malloc(sizeof(long long) * mm); c->Ia = malloc(sizeof(long long) * mm);
  c->Ja = malloc(sizeof(long long) * mm); c->mu = malloc(sizeof(double) * mm); c->pv = malloc(sizeof(double) * mm);
  c->a0 = malloc(sizeof(double) * mm); c->a_pre = calloc(mm, sizeof(double));
  c->roots = calloc(2 * mm, sizeof(int));
  c->hitq = malloc(sizeof(long long) * mm);
  c->armed = calloc(2 * mm, 1);
  c->gk = calloc(2 * mm, sizeof(double));
  c->o_range = calloc(mm, sizeof(double)); c->o_join = calloc(mm, sizeof(double));
  c->o_coll = calloc(mm, sizeof(double));
  long long w = ff_ws_size(n);
#ifdef FF_HAVE_SIMD
  if (ff_ws_size_v(n) > w) w = ff_ws_size_v(n);
#endif
  c->ws = calloc(w, sizeof(double)); c->X = malloc(sizeof(double) * 2 * n); c->Xs = malloc(sizeof(double) * 5 * (n > 0 ? n : 1)); c->yold = malloc(sizeof(double) * nz);
  if (SUNContext_Create(NULL, &c->sun)) { snprintf((char*) R->msg, 256, "SUNContext_Create failed"); return -1; }
  c->y = N_VNew_Serial(nz, c->sun); c->yout = N_VNew_Serial(nz, c->sun);
  c->ytn = N_VNew_Serial(nz, c->sun); c->yv = N_VNew_Serial(nz, c->sun);
  /* SUNDIALS' fused vector operations (one loop for a linear combination instead of one N_VLinearSum
     per term, where an unfused run spends much of its time); ARKODE's clones inherit it */
  N_Vector all[4] = {c->y, c->yout, c->ytn, c->yv};
  for (int k = 0; k < 4; ++k) ffv_install(all[k], (int) R->fast_ops);
  if (R->apply_events && ffa_batch(c, R->t, (double*) R->z, 1, 0) < 0) {
    snprintf((char*) R->msg, 256, "more events than the log holds (%lld)", R->ev_cap); return -1;
  }
  ffa_active_list(c);
  ffa_arm(c, (const double*) R->z, 0, (int) R->apply_events);
  memcpy(N_VGetArrayPointer(c->y), R->z, sizeof(double) * nz);
  c->mem = ERKStepCreate(ffa_f, R->t, c->y, c->sun);
  c->vmem = R->verify ? ERKStepCreate(ffa_f, R->t, c->y, c->sun) : NULL;
  if (!c->mem || (R->verify && !c->vmem) || ffa_setup(c, c->mem, 1) || (c->vmem && ffa_setup(c, c->vmem, 0))) {
    snprintf((char*) R->msg, 256, "ERKStep setup failed"); return -1;
  }
  if (R->h > 0.0) ERKStepSetInitStep(c->mem, R->h);
  return 0;
}

/* restart after Python applied events (apply_events 0): R->t, R->z, R->active are the new state */
long long ff_ark_restart(ffa_run* R) {
  ((ffa_ctx*) R->priv)->act_dirty = 1;  /* Python changed the activity */
  return ffa_reset((ffa_ctx*) R->priv, 1, 0);
}

/* samples at the output times in [t0, t1) (or [t0, t1] with incl) from the dense output of the last step */
static int ffa_samples(ffa_ctx* c, double t1, int incl, N_Vector at_t1) {
  ffa_run* R = c->R;
  const double* tout = (const double*) R->tout;
  while (R->next_out < R->ntout && (tout[R->next_out] < t1 || (incl && tout[R->next_out] == t1))) {
    if (R->n_out >= R->out_cap) return -1;
    double* zk = (double*) R->Zout + c->nz * R->n_out;
    double tk = tout[R->next_out];
    if (tk == t1 && at_t1) memcpy(zk, N_VGetArrayPointer(at_t1), sizeof(double) * c->nz);
    else {
      N_Vector v = N_VMake_Serial(c->nz, zk, c->sun);
      ffv_install(v, (int) R->fast_ops);
      int flag = ERKStepGetDky(c->mem, tk, 0, v);
      N_VDestroy(v);
      if (flag) return flag;
    }
    memcpy((double*) R->Aout + c->m * R->n_out, R->active, sizeof(double) * c->m);
    R->n_out++; R->next_out++;
  }
  return 0;
}

static int ffa_stale(ffa_ctx* c, const double* z) {
  ffa_run* R = c->R;
  if (!R->Xb) return 0;
  ffa_points(c, z);
  const double* Xb = (const double*) R->Xb;
  for (long long i = 0; i < c->n; ++i) {
    double dx = c->X[2 * i] - Xb[2 * i], dy = c->X[2 * i + 1] - Xb[2 * i + 1];
    if (sqrt(dx * dx + dy * dy) > R->max_disp) return 1;
  }
  return 0;
}

/* the state at te by integration from the step's start (t0, yold): usually one step, error-controlled
   like every other (no root functions on this integrator) */
static int ffa_verify(ffa_ctx* c, double t0, double te, double* out) {
  ffa_run* R = c->R;
  if (te <= t0) { memcpy(out, c->yold, sizeof(double) * c->nz); return 0; }
  memcpy(N_VGetArrayPointer(c->yv), c->yold, sizeof(double) * c->nz);
  ERKStepSetInitStep(c->vmem, te - t0);
  if (ERKStepReset(c->vmem, t0, c->yv)) return -1;
  ERKStepSetStopTime(c->vmem, te);
  double tr;
  N_Vector v = N_VMake_Serial(c->nz, out, c->sun);
  ffv_install(v, (int) R->fast_ops);
  int flag = ERKStepEvolve(c->vmem, te, v, &tr, ARK_NORMAL);
  N_VDestroy(v);
  long int ns = 0;
  ERKStepGetNumSteps(c->vmem, &ns);
  R->verify_steps = ns;
  return flag < 0 ? flag : 0;
}

static void ffa_counters(ffa_ctx* c) {
  long int v = 0, w = 0;
  ffa_run* R = c->R;
  ERKStepGetNumSteps(c->mem, &v); R->steps = v;
  ERKStepGetNumStepAttempts(c->mem, &v); R->attempts = v;
  ERKStepGetNumRhsEvals(c->mem, &v); R->nfe = v;
  if (c->vmem) { ERKStepGetNumRhsEvals(c->vmem, &w); R->nfe += w; }
  ERKStepGetNumErrTestFails(c->mem, &v); R->netf = v;
}

/* integrate until t_end, a stale list, an event for Python, or a failure (codes as arkode_glue.CODES) */
long long ff_ark_run(ffa_run* R) {
  ffa_ctx* c = (ffa_ctx*) R->priv;
  long long nz = c->nz, code = 0;
  while (R->t < R->t_end) {
    if (R->steps >= R->max_steps) { snprintf((char*) R->msg, 256, "more than %lld steps", R->max_steps); code = -1; break; }
    double t0 = R->t, tret, tn, hl;
    memcpy(c->yold, R->z, sizeof(double) * nz);
    int flag = ERKStepEvolve(c->mem, R->t_end, c->yout, &tret, ARK_ONE_STEP);
    ffa_counters(c);
    if (flag < 0) { ffa_msg(R, "ERKStep failed", flag); code = -1; break; }
    ERKStepGetCurrentTime(c->mem, &tn);
    ERKStepGetLastStep(c->mem, &hl);
    N_Vector end = c->yout;
    if (flag == ARK_ROOT_RETURN) {
      if (ERKStepGetDky(c->mem, tn, 0, c->ytn)) { ffa_msg(R, "dense output failed", 0); code = -1; break; }
      end = c->ytn;
    }
    const double* ze = N_VGetArrayPointer(end);
    /* x * 0 is 0 for a finite x, NaN for inf or NaN: one vectorised pass instead of a branch per element */
    double probe = 0.0;
#pragma omp simd reduction(+:probe)
    for (long long k = 0; k < nz; ++k) probe += ze[k] * 0.0;
    if (probe != 0.0) { snprintf((char*) R->msg, 256, "non-finite state at t = %.10g", tn); code = -1; break; }
    if (ffa_stale(c, ze)) { R->h = hl; code = 1; break; }   /* R->t, R->z still the step's start */
    if (flag != ARK_ROOT_RETURN) {
      if (ffa_samples(c, tn, 1, end)) { snprintf((char*) R->msg, 256, "output failed"); code = -1; break; }
      R->t = tn;
      memcpy(R->z, ze, sizeof(double) * nz);
      if (c->n_disarmed) ffa_arm(c, ze, 0, 0);  /* a function back above zero can fire again */
      continue;
    }
    /* a root at tret: samples before the switch, the state there, the batch */
    R->nroot_returns++;
    if (ffa_samples(c, tret, 0, NULL)) { snprintf((char*) R->msg, 256, "output failed"); code = -1; break; }
    /* the pairs that fired: armed functions <= 0 on ARKODE's state at the root (the one its root
       finder decided on) */
    ffa_gvals(c, N_VGetArrayPointer(c->yout), 0);
    for (long long k = 0; k < 2 * c->m; ++k) c->roots[k] = c->armed[k] && c->gk[k] <= 0.0;
    memcpy(c->a_pre, R->active, sizeof(double) * c->m);
    double* z = (double*) R->z;
    if (R->verify) {
      if (ffa_verify(c, t0, tret, z)) { snprintf((char*) R->msg, 256, "verifying step failed at t = %.10g", tret); code = -1; break; }
    } else memcpy(z, N_VGetArrayPointer(c->yout), sizeof(double) * nz);
    R->t = tret;
    R->h = hl;
    if (!R->apply_events) {
      long long nf = 0;
      for (long long k = 0; k < 2 * c->m; ++k) if (c->roots[k]) ((long long*) R->fired)[nf++] = k;
      R->n_fired = nf;
      code = 2;
      break;
    }
    /* without the verifying step z is ARKODE's state at the root: its mu is the one just computed */
    if (ffa_batch(c, tret, z, 0, !R->verify) < 0 || ffa_batch(c, tret, z, 1, 1) < 0) {
      snprintf((char*) R->msg, 256, "more than %lld events (chattering?)", R->ev_cap); code = -1; break;
    }
    if (ffa_reset(c, 1, 1)) { snprintf((char*) R->msg, 256, "ERKStepReset failed at t = %.10g", tret); code = -1; break; }
  }
  ffa_counters(c);
  return code;
}
"""
