"""The closed loop compiled once per model and driven by the topology as data.

The generated kernels of :mod:`analysis.codegen` (``field``, ``edge``, ``agent``; sympy -> CasADi, no
equation written again) are emitted as C by ``ca.CodeGenerator`` and linked with a small driver that
loops over agents and over a pair list given *at call time*: pair index arrays ``I, J`` (Mc,), the
active mask (Mc,) and the state. A Verlet refresh or a graph switch changes these arrays, never the
compiled code: one shared library per model (cached on disk by content, like :mod:`.build`), loaded
through ``ctypes``.

Driver semantics equal :class:`flexflock_ref.integrate.ClosedLoop` for masks in {0, 1}: an active pair
adds ``+F`` to agent i and ``-F`` to agent j and counts in both degrees, its d moves with ``ddot``;
an inactive pair is skipped (so the log barrier's NaN beyond r never enters a sum) and its d is
frozen; ``N_i = max(deg_i, 1)``. Only the order of the floating-point sums differs from the CasADi
graph (agreement to rounding, tested).

State layout as everywhere: ``z = [x(N), y(N), theta(N), d(Mc)]``; ``p = [d_nom, lambda, k_f, r]``.
"""
from __future__ import annotations

import ctypes
import os
import threading
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from analysis.lowered import kernels_of as kernels
from flexflock_base.cache import load_native

from ..integrate import slim_kernel
from .build import compile_library, content_key, default_cache_dir
from .simd_kernels import SIMD_FLAGS, chunk_loop, cpu_tag, simd_declarations

if TYPE_CHECKING:
    from analysis.model import Model

#: gcc flags of the kernel library (part of the cache key); no -ffast-math: results stay IEEE
FLAGS = ("-O2",)
#: build the vectorised right-hand side (:mod:`.simd_kernels`) when the kernels allow it; False: the
#: scalar driver only (``FLEXFLOCK_SIMD=0`` in the environment, read at import)
SIMD = os.environ.get("FLEXFLOCK_SIMD", "1") != "0"

# The driver: loops over the topology given as data, calling the generated scalar kernels.
# ``ws`` is caller-provided scratch of ws_size(n) doubles (no allocation per call).
_DRIVER = r"""
#include <math.h>
#include <string.h>
#define FF_W (FF_W_FIELD + FF_W_EDGE + FF_W_AGENT + FF_W_EMET + 8)

long long ff_ws_size(long long n) { return 8 * n + FF_W; }

static void ff_points(long long n, const double* z, double* X, double* H, double* w) {
  const double *x = z, *y = z + n;
  for (long long i = 0; i < n; ++i) {
    const casadi_real* arg[2] = {x + i, y + i};
    casadi_real* res[2] = {X + 2 * i, H + 3 * i};
    ff_field(arg, res, 0, w, 0);
  }
}

int ff_rhs(long long n, long long m, const double* z, const double* p, const long long* I,
           const long long* J, const double* mask, double* f, double* ws) {
  double *X = ws, *H = ws + 2 * n, *G = ws + 5 * n, *deg = ws + 7 * n, *w = ws + 8 * n;
  const double *th = z + 2 * n, *d = z + 3 * n;
  double F[2], ddot, Ni;
  ff_points(n, z, X, H, w);
  memset(G, 0, sizeof(double) * 3 * n);
  for (long long k = 0; k < m; ++k) {
    double a = mask[k];
    if (a == 0.0) { f[3 * n + k] = 0.0; continue; }
    long long i = I[k], j = J[k];
    const casadi_real* arg[4] = {X + 2 * i, X + 2 * j, d + k, p};
    casadi_real* res[2] = {F, &ddot};
    ff_edge(arg, res, 0, w, 0);
    G[2 * i] += a * F[0]; G[2 * i + 1] += a * F[1];
    G[2 * j] -= a * F[0]; G[2 * j + 1] -= a * F[1];
    deg[i] += a; deg[j] += a;
    f[3 * n + k] = a * ddot;
  }
  for (long long i = 0; i < n; ++i) {
    Ni = fmax(deg[i], 1.0);
    const casadi_real* arg[5] = {th + i, H + 3 * i, G + 2 * i, &Ni, p + 2};
    casadi_real* res[3] = {f + i, f + n + i, f + 2 * n + i};
    ff_agent(arg, res, 0, w, 0);
  }
  return 0;
}

/* the same on a list of the active pairs (A,): no branch per pair (a mispredicted branch per
   inactive candidate costs more than its skipped kernel); inactive d frozen */
int ff_rhs_active(long long n, long long m, long long na, const double* z, const double* p, const long long* I,
                  const long long* J, const long long* act, double* f, double* ws) {
  double *X = ws, *H = ws + 2 * n, *G = ws + 5 * n, *deg = ws + 7 * n, *w = ws + 8 * n;
  const double *th = z + 2 * n, *d = z + 3 * n;
  double F[2], ddot, Ni;
  ff_points(n, z, X, H, w);
  memset(G, 0, sizeof(double) * 3 * n);
  memset(f + 3 * n, 0, sizeof(double) * m);
  for (long long a = 0; a < na; ++a) {
    long long k = act[a], i = I[k], j = J[k];
    const casadi_real* arg[4] = {X + 2 * i, X + 2 * j, d + k, p};
    casadi_real* res[2] = {F, &ddot};
    ff_edge(arg, res, 0, w, 0);
    G[2 * i] += F[0]; G[2 * i + 1] += F[1];
    G[2 * j] -= F[0]; G[2 * j + 1] -= F[1];
    deg[i] += 1.0; deg[j] += 1.0;
    f[3 * n + k] = ddot;
  }
  for (long long i = 0; i < n; ++i) {
    Ni = fmax(deg[i], 1.0);
    const casadi_real* arg[5] = {th + i, H + 3 * i, G + 2 * i, &Ni, p + 2};
    casadi_real* res[3] = {f + i, f + n + i, f + 2 * n + i};
    ff_agent(arg, res, 0, w, 0);
  }
  return 0;
}

void ff_gradient_points(long long n, long long K, const double* Z, long long nz, double* X, double* ws) {
  for (long long c = 0; c < K; ++c) ff_points(n, Z + c * nz, X + 2 * n * c, ws + 2 * n, ws + 8 * n);
}

/* true (unmasked) pair quantities mu, s, Dstar, e, pval at each of K states (columns of Z) */
void ff_pair_values(long long n, long long m, long long K, const double* Z, long long nz, const double* p,
                    const long long* I, const long long* J, double* out, double* ws) {
  double *X = ws, *H = ws + 2 * n, *w = ws + 8 * n;
  for (long long c = 0; c < K; ++c) {
    const double* z = Z + c * nz;
    ff_points(n, z, X, H, w);
    double* o = out + 5 * m * c;
    for (long long k = 0; k < m; ++k) {
      const casadi_real* arg[4] = {X + 2 * I[k], X + 2 * J[k], z + 3 * n + k, p};
      casadi_real* res[5] = {o + k, o + m + k, o + 2 * m + k, o + 3 * m + k, o + 4 * m + k};
      ff_emet(arg, res, 0, w, 0);
    }
  }
}

/* the potential of each active pair act[a] (na,) at one state z (its own d), no sub-state copy */
void ff_pval_active(long long n, long long na, const double* z, const double* p, const long long* I,
                    const long long* J, const long long* act, double* out, double* ws) {
  double *X = ws, *H = ws + 2 * n, *w = ws + 8 * n, o[5];
  ff_points(n, z, X, H, w);
  for (long long a = 0; a < na; ++a) {
    long long k = act[a];
    const casadi_real* arg[4] = {X + 2 * I[k], X + 2 * J[k], z + 3 * n + k, p};
    casadi_real* res[5] = {o, o + 1, o + 2, o + 3, out + a};
    ff_emet(arg, res, 0, w, 0);
  }
}

void ff_mu(long long n, long long m, long long K, const double* Z, long long nz, const long long* I,
           const long long* J, double* out, double* ws) {
  double *X = ws, *H = ws + 2 * n, *w = ws + 8 * n;
  for (long long c = 0; c < K; ++c) {
    ff_points(n, Z + c * nz, X, H, w);
    double* o = out + m * c;
    for (long long k = 0; k < m; ++k) {
      double dx = X[2 * J[k]] - X[2 * I[k]], dy = X[2 * J[k] + 1] - X[2 * I[k] + 1];
      o[k] = sqrt(dx * dx + dy * dy);  /* mu_ij = ||X_j - X_i|| (eq. muij), as ClosedLoop.mu */
    }
  }
}
"""


# The vectorised right-hand side: the same sums as ff_rhs_active in the same order, with the kernels
# evaluated on structure-of-arrays chunks (ff_*_v from simd_kernels): agents all at once, edges
# gathered FF_CHUNK at a time, their forces scattered back in list order.
_SIMD_DRIVER = r"""
#define FF_CHUNK 256
long long ff_ws_size_v(long long n) { return 8 * n + 8 * FF_CHUNK; }

/* here I, J (na,) are the agents of the active pairs themselves (I[a] = pair act[a]'s i): one
   indirection less per edge than ff_rhs_active's candidate-indexed I, J */
int ff_rhs_active_v(long long n, long long m, long long na, const double* z, const double* p, const long long* I,
                    const long long* J, const long long* act, double* f, double* ws) {
  double *X0 = ws, *X1 = ws + n, *H0 = ws + 2 * n, *H1 = ws + 3 * n, *H2 = ws + 4 * n;
  double *G0 = ws + 5 * n, *G1 = ws + 6 * n, *deg = ws + 7 * n, *b = ws + 8 * n;
  double *xi0 = b, *xi1 = b + FF_CHUNK, *xj0 = b + 2 * FF_CHUNK, *xj1 = b + 3 * FF_CHUNK;
  double *dk = b + 4 * FF_CHUNK, *F0 = b + 5 * FF_CHUNK, *F1 = b + 6 * FF_CHUNK, *dd = b + 7 * FF_CHUNK;
  const double *d = z + 3 * n;
  {
    const double* in[2] = {z, z + n};
    double* out[5] = {X0, X1, H0, H1, H2};
    ff_field_v(n, in, 0, out);
  }
  memset(G0, 0, sizeof(double) * 3 * n);
  memset(f + 3 * n, 0, sizeof(double) * m);
  const double* ein[5] = {xi0, xi1, xj0, xj1, dk};
  const double* eun[1] = {p};
  double* eout[3] = {F0, F1, dd};
  for (long long a0 = 0; a0 < na; a0 += FF_CHUNK) {
    long long c = na - a0 < FF_CHUNK ? na - a0 : FF_CHUNK;
    for (long long u = 0; u < c; ++u) {
      long long i = I[a0 + u], j = J[a0 + u];
      xi0[u] = X0[i]; xi1[u] = X1[i]; xj0[u] = X0[j]; xj1[u] = X1[j]; dk[u] = d[act[a0 + u]];
    }
    ff_edge_v(c, ein, eun, eout);
    for (long long u = 0; u < c; ++u) {
      long long k = act[a0 + u], i = I[a0 + u], j = J[a0 + u];
      G0[i] += F0[u]; G1[i] += F1[u];
      G0[j] -= F0[u]; G1[j] -= F1[u];
      deg[i] += 1.0; deg[j] += 1.0;
      f[3 * n + k] = dd[u];
    }
  }
  for (long long i = 0; i < n; ++i) deg[i] = fmax(deg[i], 1.0);  /* N_i = max(deg_i, 1) */
  {
    const double* in[7] = {z + 2 * n, H0, H1, H2, G0, G1, deg};
    const double* un[1] = {p + 2};
    double* out[3] = {f, f + n, f + 2 * n};
    ff_agent_v(n, in, un, out);
  }
  return 0;
}
"""


def renamed(fn: ca.Function, name: str) -> ca.Function:
    """``fn`` under the C name ``name``, common subexpressions merged (the sympy lowering repeats the
    shared factors of each output: three tanh and three exp per edge before, one each after)."""
    ins = fn.sx_in()
    outs = ca.cse(fn.call(ins))
    return ca.Function(name, ins, outs, fn.name_in(), fn.name_out())


@lru_cache(maxsize=32)
def kernel_source(model: Model, simd: bool = False) -> str:
    """The library's C: the generated kernels and the driver; with ``simd``, also the vectorised
    right-hand side ``ff_rhs_active_v`` (:mod:`.simd_kernels`) when every kernel can be rewritten
    (else the scalar source, and :func:`library` reports ``simd`` False).

    Kept per process: this library and the ARKODE glue's (:mod:`.arkode_library`) both start from it, and
    generating it (CasADi's code generator and cse) is paid on the first call of a run."""
    k = kernels(model)
    fns = {"ff_field": renamed(k.field, "ff_field"),
           "ff_edge": renamed(slim_kernel(k.edge, ("F", "ddot")), "ff_edge"),
           "ff_agent": renamed(slim_kernel(k.agent, ("xdot", "ydot", "thdot")), "ff_agent"),
           "ff_emet": renamed(slim_kernel(k.edge, ("mu", "s", "Dstar", "e", "pval")), "ff_emet")}
    cg = ca.CodeGenerator("ff_topology", {"with_header": False})
    for fn in fns.values():
        cg.add(fn)
    sizes = "".join(f"#define FF_W_{name[3:].upper()} {fn.sz_w()}\n" for name, fn in fns.items())
    src = cg.dump() + "\n" + sizes + _DRIVER
    if simd:
        # uniform inputs (one value for all elements): the edge's parameters p, the agent's k_f
        loops = [chunk_loop(fns["ff_field"], "ff_field_v", ()), chunk_loop(fns["ff_edge"], "ff_edge_v", (3,)),
                 chunk_loop(fns["ff_agent"], "ff_agent_v", (4,))]
        if all(lp is not None for lp in loops):
            src += f"\n/* host {cpu_tag()} */\n" + simd_declarations() + "".join(loops) + _SIMD_DRIVER
    return src


_LIBS: dict = {}
BUILD_LOCK = threading.Lock()

# pointers are passed as plain addresses (``ndarray.ctypes.data``): ``data_as`` costs a microsecond
# per argument, more than a small kernel call
_D = _L = ctypes.c_void_p
_LL = ctypes.c_longlong


def _load(src: str, flags, root: Path) -> ctypes.CDLL:
    path = root / f"topology_{content_key(src, flags)}.so"
    with BUILD_LOCK:  # verified before it is loaded (a private copy), rebuilt when missing or damaged
        return load_native(path, build=lambda out: compile_library(src, out, flags), load=ctypes.CDLL)


@lru_cache(maxsize=16)
def library(model: Model, cache_dir: str | None = None) -> ctypes.CDLL:
    """The model's kernel library (compiled on first use on this machine, then loaded from disk).

    Raises RuntimeError when gcc is missing or fails.
    """
    root = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    lib = None
    if SIMD:
        src = kernel_source(model, simd=True)
        if "ff_rhs_active_v" in src:
            try:
                lib = _load(src, SIMD_FLAGS, root)
            except (RuntimeError, OSError):  # e.g. a glibc without libmvec's tanh: the scalar library
                lib = None
    lib = lib if lib is not None else _load(kernel_source(model), FLAGS, root)
    lib.simd = hasattr(lib, "ff_rhs_active_v")
    if lib.simd:
        lib.ff_ws_size_v.restype = _LL
        lib.ff_ws_size_v.argtypes = [_LL]
        lib.ff_rhs_active_v.restype = ctypes.c_int
        lib.ff_rhs_active_v.argtypes = [_LL, _LL, _LL, _D, _D, _L, _L, _L, _D, _D]
    lib.ff_ws_size.restype = _LL
    lib.ff_ws_size.argtypes = [_LL]
    lib.ff_rhs.restype = ctypes.c_int
    lib.ff_rhs.argtypes = [_LL, _LL, _D, _D, _L, _L, _D, _D, _D]
    lib.ff_rhs_active.restype = ctypes.c_int
    lib.ff_rhs_active.argtypes = [_LL, _LL, _LL, _D, _D, _L, _L, _L, _D, _D]
    lib.ff_gradient_points.restype = None
    lib.ff_gradient_points.argtypes = [_LL, _LL, _D, _LL, _D, _D]
    lib.ff_pair_values.restype = None
    lib.ff_pair_values.argtypes = [_LL, _LL, _LL, _D, _LL, _D, _L, _L, _D, _D]
    lib.ff_pval_active.restype = None
    lib.ff_pval_active.argtypes = [_LL, _LL, _D, _D, _L, _L, _L, _D, _D]
    lib.ff_mu.restype = None
    lib.ff_mu.argtypes = [_LL, _LL, _LL, _D, _LL, _L, _L, _D, _D]
    return lib


def _dp(a: np.ndarray) -> int:
    return a.ctypes.data


_lp = _dp


@dataclass(frozen=True)
class Topology:
    """Candidate pairs and which of them are edges: the data the compiled kernels are driven by.

    Attributes
    ----------
    pairs : int64 array (Mc, 2), i < j
    mask : float array (Mc,), 1.0 for an active edge, 0.0 otherwise
    """

    pairs: np.ndarray
    mask: np.ndarray

    @property
    def m(self) -> int:
        return len(self.pairs)


class TopologyKernels:
    """The compiled closed loop of ``model`` for ``n`` agents; topology passed per call.

    One object per (model, N); its methods take the candidate pairs as arrays. Not thread-safe
    (shared scratch buffer): one per thread.
    """

    def __init__(self, model: Model, n: int):
        self.model, self.n = model, int(n)
        self.lib = library(model)
        size = int(self.lib.ff_ws_size(self.n))
        self.simd = bool(self.lib.simd)
        if self.simd:
            size = max(size, int(self.lib.ff_ws_size_v(self.n)))
        self._ws = np.zeros(size)
        self.nfev = 0
        self._I = self._J = None
        self._pairs_id = None

    @property
    def workspace(self) -> np.ndarray:
        """The kernels' scratch buffer (callers of the library's functions pass its address)."""
        return self._ws

    def _index(self, pairs: np.ndarray):
        # the I, J arrays of the current pair list, cached by identity (the engine keeps one array per list)
        if self._pairs_id is not pairs:
            self._I = np.ascontiguousarray(pairs[:, 0], dtype=np.int64)
            self._J = np.ascontiguousarray(pairs[:, 1], dtype=np.int64)
            self._pairs_id = pairs
        return self._I, self._J

    def rhs(self, z: np.ndarray, p: np.ndarray, pairs: np.ndarray, mask: np.ndarray,
            out: np.ndarray | None = None) -> np.ndarray:
        """Closed-loop vector field at ``z`` (3N + Mc,) with the edges ``mask`` (Mc,) of ``pairs`` (Mc, 2)."""
        self.nfev += 1
        I, J = self._index(pairs)
        z = np.ascontiguousarray(z, dtype=float)
        f = np.empty_like(z) if out is None else out
        self.lib.ff_rhs(self.n, len(I), _dp(z), _dp(p), _lp(I), _lp(J), _dp(mask), _dp(f), _dp(self._ws))
        return f

    def bound_rhs(self, p: np.ndarray, pairs: np.ndarray, mask: np.ndarray):
        """``f(t, z)`` for scipy's solvers with the topology bound: the constant arrays' addresses are
        taken once (per call only the state's and the result's)."""
        I, J = self._index(pairs)
        p = np.ascontiguousarray(p, dtype=float)
        mask = np.asarray(mask, dtype=float)
        if np.any((mask != 0.0) & (mask != 1.0)):
            raise ValueError("bound_rhs needs a 0/1 mask (use rhs for weights)")
        act = np.flatnonzero(mask).astype(np.int64)
        m = len(I)
        if self.simd:  # the vectorised driver takes the active pairs' own agent indices
            I, J = np.ascontiguousarray(I[act]), np.ascontiguousarray(J[act])
        const = (p.ctypes.data, I.ctypes.data, J.ctypes.data, act.ctypes.data)
        ws = self._ws.ctypes.data
        call = self.lib.ff_rhs_active_v if self.simd else self.lib.ff_rhs_active
        n, na = self.n, len(act)
        keep = (I, J, p, act)  # the addresses above stay valid while f lives

        def f(_t, z):
            self.nfev += 1
            if not z.flags.c_contiguous or z.dtype != np.float64:
                z = np.ascontiguousarray(z, dtype=float)
            out = np.empty(z.shape[0])
            call(n, m, na, z.ctypes.data, const[0], const[1], const[2], const[3], out.ctypes.data, ws)
            return out

        f.keep = keep
        return f

    def gradient_points(self, Z: np.ndarray) -> np.ndarray:
        """X_i at each column of ``Z`` (nz, K): shape (K, N, 2)."""
        Zf = np.asfortranarray(Z, dtype=float)
        K, nz = Zf.shape[1], Zf.shape[0]
        X = np.empty((K, self.n, 2))
        self.lib.ff_gradient_points(self.n, K, _dp(Zf), nz, _dp(X), _dp(self._ws))
        return X

    def mu_many(self, Z: np.ndarray, pairs: np.ndarray, n_agents: int | None = None) -> np.ndarray:
        """mu of every pair at each column of ``Z`` (nz, K): shape (Mc, K).

        ``n_agents`` (at most N): Z holds a sub-state of that many agents (event location on two).
        """
        n = self.n if n_agents is None else int(n_agents)
        I, J = (pairs[:, 0], pairs[:, 1]) if n_agents is not None else self._index(pairs)
        I, J = np.ascontiguousarray(I, dtype=np.int64), np.ascontiguousarray(J, dtype=np.int64)
        Zf = np.asfortranarray(Z, dtype=float)
        K, nz = Zf.shape[1], Zf.shape[0]
        out = np.empty((K, len(I)))
        self.lib.ff_mu(n, len(I), K, _dp(Zf), nz, _lp(I), _lp(J), _dp(out), _dp(self._ws))
        return out.T

    def pair_values_many(self, Z: np.ndarray, p: np.ndarray, pairs: np.ndarray) -> dict:
        """mu, s, Dstar, e, pval of every pair at each column of ``Z`` (nz, T): dict of (T, Mc) arrays."""
        I, J = self._index(pairs)
        Zf = np.asfortranarray(Z, dtype=float)
        K, nz, m = Zf.shape[1], Zf.shape[0], len(I)
        out = np.empty((K, 5, m))
        if m:
            self.lib.ff_pair_values(self.n, m, K, _dp(Zf), nz, _dp(np.asarray(p, float)), _lp(I), _lp(J),
                                    _dp(out), _dp(self._ws))
        return {k: out[:, c, :] for c, k in enumerate(("mu", "s", "Dstar", "e", "pval"))}


class PairLoop:
    """The compiled kernels bound to one candidate list: the per-pair interface the metrics and the
    event rules use (same as :class:`~flexflock_ref.integrate.ClosedLoop`'s)."""

    def __init__(self, tk: TopologyKernels, pairs: np.ndarray):
        self.tk, self.n = tk, tk.n
        self.pairs = np.ascontiguousarray(np.asarray(pairs, dtype=np.int64).reshape(-1, 2))
        self.m = len(self.pairs)
        self.nz = 3 * self.n + self.m

    def mu_many(self, Z: np.ndarray) -> np.ndarray:
        """(Mc, K) for states Z (nz, K)."""
        return self.tk.mu_many(Z, self.pairs)

    def pair_values_many(self, Z: np.ndarray, p: np.ndarray) -> dict:
        """dict of (T, Mc) arrays for states Z (nz, T)."""
        return self.tk.pair_values_many(Z, p, self.pairs)

    def pair_values(self, z: np.ndarray, p: np.ndarray) -> dict:
        """dict of (Mc,) arrays at one state."""
        return {k: v[0] for k, v in self.pair_values_many(z.reshape(-1, 1), p).items()}

    def _sub(self, z: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The state and pair list restricted to the candidate pairs ``rows`` (their d kept)."""
        n3 = 3 * self.n
        return np.concatenate([z[:n3], z[n3:][rows]]), self.pairs[rows]

    def lyapunov(self, z: np.ndarray, p: np.ndarray, active: np.ndarray) -> float:
        """V at z with the edges ``active`` (Mc,) bool, evaluated on the active pairs only."""
        pv = self.pval_active(z, p, active)
        th = z[2 * self.n:3 * self.n]
        return float(2.0 * pv.sum() + 0.5 * np.sum(np.cos(th) ** 2 + np.sin(th) ** 2))

    def pval_active(self, z: np.ndarray, p: np.ndarray, active: np.ndarray) -> np.ndarray:
        """The potential of each active pair (A,) at z, in candidate order (one compiled call)."""
        act = np.flatnonzero(active).astype(np.int64)
        z = np.ascontiguousarray(z, dtype=float)
        p = np.ascontiguousarray(p, dtype=float)
        I, J = self.tk._index(self.pairs)
        out = np.empty(len(act))
        self.tk.lib.ff_pval_active(self.n, len(act), _dp(z), _dp(p), _lp(I), _lp(J), _lp(act), _dp(out),
                                   _dp(self.tk._ws))
        return out

    def pval_of(self, z: np.ndarray, p: np.ndarray, q: int) -> float:
        """The potential of candidate pair q at z."""
        zs, pairs = self._sub(z, np.array([q]))
        return float(self.tk.pair_values_many(zs.reshape(-1, 1), p, pairs)["pval"][0, 0])

    def X_many(self, Z: np.ndarray) -> np.ndarray:
        """(K, N, 2) gradient points."""
        return self.tk.gradient_points(Z)
