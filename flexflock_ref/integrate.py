"""The closed loop on a set of candidate pairs, and CVODES integrators over it.

A :class:`ClosedLoop` is built once per (model, N, candidate pairs). Which candidates are edges *now*
is a 0/1 ``mask`` parameter, so a graph switch is a change of parameter and a CVODES restart, not a
rebuild. State layout (length 3N + Mc): ``[x(N), y(N), theta(N), d(Mc)]``, one d per candidate pair;
an inactive pair's d is frozen (its d-dot is multiplied by the mask).

Every equation comes from the generated kernels of :mod:`analysis.codegen` (``field``, ``edge``,
``agent``), mapped over agents and pairs and joined by constant sparse incidence matrices -- nothing
of the paper is written again here.

An inactive pair must not poison the sum with a NaN (the log barrier is NaN for mu > r, and
0 * NaN = NaN), so its kernel is evaluated at a harmless stand-in ``X_j = X_i + (min(d_nom, r/2), 0)``;
for mask in {0, 1} this is exact: an active pair sees its true X_j.

Time is scaled: the integrators solve dz/dtau = dt f(z) on tau in [0, 1] with ``dt`` a parameter,
so one integrator (per output count) serves every interval length.
"""
from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from analysis.lowered import kernels_of as kernels
from flexflock_base.settings import Validated, checked, one_of, settings_type

from .callbacks import native_call

if TYPE_CHECKING:
    from analysis.model import Model


@settings_type("cvodes")
@dataclass(frozen=True)
class CvodesOptions(Validated):
    """Options of the CVODES engine (:class:`~flexflock_ref.engines.cvodes.CvodesEngine`).

    Attributes
    ----------
    auto_bdf_max_states : int
        Method "auto" (the scenario's ``run.method``): BDF up to this many states, Adams above --
        CVODES factorises the Jacobian densely, which grows with the cube of the size and is out of
        reach at 10^4 states, while Adams needs no Jacobian (a stiff large system is then slow, not
        wrong: the error control is the same).
    max_num_steps : int
        CVODES steps allowed between two outputs before it gives up (a failure, not a hang).
    sx_max_pairs : int
        Up to this many candidate pairs the right-hand side is one expanded SX graph (fastest for
        small N); above it an MX graph of mapped kernels (built in O(1) Python calls).
    jit : bool
        Compile the integrator's functions to C with the system compiler (CasADi "shell" JIT): faster
        per step, but a compilation per integrator; for repeated runs.
    native : str
        "on": the right-hand side and its Jacobian come from a shared library compiled once per machine
        (:mod:`flexflock_ref.native.build`, cached on disk by content); "off": CasADi's SX virtual machine;
        "auto": switch to the library after ``native_after`` integrations of the same closed loop, for
        systems of at most ``native_max_states`` states (gcc's time grows fast with the system's size). Results are bit-identical; a failed compile falls back to SX.
    native_max_states, native_after : int
        Thresholds of "auto".
    """

    auto_bdf_max_states: int = 400
    max_num_steps: int = 200_000
    sx_max_pairs: int = 2000
    jit: bool = False
    native: str = checked("auto", one_of("auto", "on", "off"))
    native_max_states: int = 200
    native_after: int = 3


@settings_type("integrator")
@dataclass(frozen=True)
class IntegratorOptions(CvodesOptions):
    """How CVODES is run on one closed loop: the engine's options and the run's tolerances and method.

    Attributes
    ----------
    rtol, atol : float
        CVODES relative / absolute tolerances (from the scenario, or simulate's overrides).
    method : str
        "bdf" (stiff: Newton iterations with the AD Jacobian), "adams" (non-stiff, functional
        iteration, no Jacobian) or "auto" (see ``auto_bdf_max_states``).
    """

    rtol: float = 1e-9
    atol: float = 1e-11
    method: str = checked("auto", one_of("auto", "bdf", "adams"))


def _incidence(n: int, pairs: np.ndarray, absolute: bool = False) -> ca.DM:
    """(Mc, N) sparse matrix with +1 at (k, i) and -1 (``absolute``: +1) at (k, j) for pair k = (i, j)."""
    m = len(pairs)
    rows = np.repeat(np.arange(m), 2).tolist()
    cols = np.asarray(pairs, dtype=np.int64).reshape(-1).tolist()
    vals = np.tile([1.0, 1.0 if absolute else -1.0], m).tolist()
    return ca.DM.triplet(rows, cols, ca.DM(vals), m, n)


class Evaluator:
    """``fn`` evaluated on preallocated numpy buffers (CasADi's ``Function.buffer``).

    A plain call converts every argument to a DM and every result back (``DM.full``), which costs more
    than evaluating a small function; here arguments are copied into bound 1-D arrays and results are
    copied out of bound 1-D arrays. Calls are serialised by a lock: closed loops are shared through a
    cache, and a Dask worker may run several threads.
    """

    def __init__(self, fn: ca.Function):
        self.fn = fn
        self._buf, self._eval = fn.buffer()
        self._args = [np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())]
        self._res = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
        self._shape = [(fn.size1_out(i), fn.size2_out(i)) for i in range(fn.n_out())]
        self._lock = threading.Lock()
        for i, a in enumerate(self._args):
            self._buf.set_arg(i, memoryview(a))
        for i, r in enumerate(self._res):
            self._buf.set_res(i, memoryview(r))

    def __call__(self, *args) -> list[np.ndarray]:
        """Outputs as new (size1, size2) arrays."""
        with self._lock:
            for buf, a in zip(self._args, args):
                # column-major nonzeros, as CasADi stores dense matrices
                flat = np.ravel(np.asarray(a, dtype=float), order="F")
                if flat.size != buf.size and flat.size and buf.size % flat.size == 0:
                    flat = np.tile(flat, buf.size // flat.size)  # one column for all columns of a map
                np.copyto(buf, flat)
            self._eval()
            if self._buf.ret() != 0:
                self.fn(*args)  # a plain call raises with CasADi's message (e.g. the CVODES error flag)
                raise RuntimeError(f"{self.fn.name()} failed (return code {self._buf.ret()})")
            return [r.reshape(sh, order="F").copy(order="F") for r, sh in zip(self._res, self._shape)]


def slim_kernel(fn: ca.Function, names: tuple) -> ca.Function:
    """The generated kernel ``fn`` restricted to the outputs ``names``.

    A Function call is atomic inside an MX graph, so unused outputs would still be computed for every
    pair; this keeps the same generated expressions and drops the rest.
    """
    key = (id(fn), names)  # every model's kernels share names: key by object (kept alive below)
    hit = _SLIM.get(key)
    if hit is None:
        ins = fn.sx_in()
        outs = dict(zip(fn.name_out(), fn.call(ins)))
        # common subexpressions merged: the sympy lowering repeats the factors shared by the outputs
        # (three tanh and three exp per edge for F and ddot before, one each after); same operations
        kept = ca.cse([outs[k] for k in names])
        slim = ca.Function(fn.name() + "_" + "_".join(names), ins, kept, fn.name_in(), list(names))
        hit = _SLIM[key] = (fn, slim)
    return hit[1]


_SLIM: dict = {}


class ClosedLoop:
    """CasADi closed loop of ``model`` with ``n`` agents on candidate ``pairs`` (Mc, 2), i < j.

    Functions (``p`` = [d_nom, lambda, k_f, r], ``mask`` (Mc,)):

    ``rhs(z, p, mask) -> f``                 closed-loop vector field, f shape (3N + Mc,)
    ``edges(z, p) -> mu, s, Dstar, e, pval`` per-pair quantities (each (Mc,)), mask-free
    ``v_omega(z, p, mask) -> v, omega``      control inputs (each (N,))
    """

    def __init__(self, model: Model, n: int, pairs: np.ndarray, options: IntegratorOptions):
        self.model, self.n, self.options = model, int(n), options
        self.pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
        self.m = len(self.pairs)
        self.nz = 3 * self.n + self.m
        self.k = kernels(model)
        self.method = options.method
        if self.method == "auto":
            self.method = "bdf" if self.nz <= options.auto_bdf_max_states else "adams"
        self.sym = ca.SX if self.m <= options.sx_max_pairs else ca.MX
        self._integrators: dict[int, ca.Function] = {}
        self.calls = 0
        self.backend = "sx" if self.sym is ca.SX else "mx"
        self._native_dae = None
        self._native_fns: dict = {}
        self.native_error = ""
        self._evaluators: dict = {}
        self._build()

    # ---- symbolic assembly ------------------------------------------------------------------------
    def _build(self):
        n, m, S, k = self.n, self.m, self.sym, self.k
        z, p, mask = S.sym("z", self.nz), S.sym("p", 4), S.sym("mask", m)
        x, y, th, d = z[:n], z[n:2 * n], z[2 * n:3 * n], z[3 * n:]
        X, H = k.field.map(n)(x.T, y.T)                       # (2, N), (3, N)
        I, J = self.pairs[:, 0].tolist(), self.pairs[:, 1].tolist()
        Xi = X[:, I] if m else S(2, 0)
        Xj = X[:, J] if m else S(2, 0)
        standin = ca.vertcat(ca.fmin(p[0], p[3] / 2), 0)  # inside (0, r) for any r
        mrow = mask.T
        Xj_safe = Xi + ca.repmat(mrow, 2, 1) * (Xj - Xi) + ca.repmat(1 - mrow, 2, 1) * ca.repmat(standin, 1, m)
        B = _incidence(n, self.pairs)                         # (Mc, N)
        Babs = _incidence(n, self.pairs, absolute=True)
        if m:
            F, ddot = slim_kernel(k.edge, ("F", "ddot")).map(m)(Xi, Xj_safe, d.T, p)
            Fm = F * ca.repmat(mrow, 2, 1)                    # (2, Mc)
            G = ca.mtimes(Fm, B)                              # (2, N): +F to i, -F to j
            deg = ca.mtimes(mrow, Babs)                       # (1, N)
            dd = (ddot * mrow).T
        else:
            G, deg, dd = S.zeros(2, n), S.zeros(1, n), S(0, 1)
        Ni = ca.fmax(deg, 1)  # an isolated agent has G = 0 and does not move (see analysis.system)
        v, w, xd, yd, thd = slim_kernel(k.agent, ("v", "omega", "xdot", "ydot", "thdot")).map(n)(th.T, H, G, Ni, p[2])
        f = ca.vertcat(xd.T, yd.T, thd.T, dd)
        self.rhs = ca.Function("closed_loop_rhs", [z, p, mask], [f], ["z", "p", "mask"], ["f"])
        self.v_omega = ca.Function("v_omega", [z, p, mask], [v.T, w.T], ["z", "p", "mask"], ["v", "omega"])
        # true (unmasked) pair quantities, for metrics and event functions
        if m:
            outs = [o.T for o in slim_kernel(k.edge, ("mu", "s", "Dstar", "e", "pval")).map(m)(Xi, Xj, d.T, p)]
        else:
            outs = [S(0, 1)] * 5
        self.edges = ca.Function("pair_metrics", [z, p], outs, ["z", "p"], ["mu", "s", "Dstar", "e", "pval"])
        # event functions need only mu (true X_j) and the gradient points
        mu_only = ca.sqrt(ca.sum1((Xj - Xi) ** 2)).T if m else S(0, 1)
        self.mu = ca.Function("pair_mu", [z], [mu_only], ["z"], ["mu"])
        self.X = ca.Function("gradient_points", [z], [X], ["z"], ["X"])
        self._f, self._z, self._p, self._mask = f, z, p, mask

    # ---- integrators ------------------------------------------------------------------------------
    def integrator(self, n_out: int) -> ca.Function:
        """CVODES integrator over tau in [0, 1] with ``n_out`` equally spaced outputs (tau = 1 last).

        Call as ``F(x0=z0, p=[p, mask, dt])``; ``xf`` has shape (nz, n_out).
        """
        hit = self._integrators.get(n_out)
        if hit is not None:
            return hit
        o = self.options
        opts = {"abstol": o.atol, "reltol": o.rtol, "max_num_steps": o.max_num_steps,
                "disable_internal_warnings": True, "print_stats": False, "show_eval_warnings": False}
        if self.method == "adams":
            opts.update({"linear_multistep_method": "adams", "nonlinear_solver_iteration": "functional"})
        grid = np.linspace(0.0, 1.0, n_out + 1)[1:].tolist()
        if self._native_dae is not None:
            F = ca.integrator(f"cvodes_{n_out}", "cvodes", self._native_dae, 0.0, grid, opts)
        else:
            if o.jit:
                opts.update({"jit": True, "compiler": "shell", "jit_options": {"flags": ["-O2"], "verbose": False}})
            F = ca.integrator(f"cvodes_{n_out}", "cvodes", self._dae(), 0.0, grid, opts)
        self._integrators[n_out] = F
        return F

    def _dae(self) -> dict:
        """The scaled closed loop dz/dtau = dt f(z; p, mask) as CasADi's DAE dict."""
        dt = self.sym.sym("dt")
        return {"x": self._z, "p": ca.vertcat(self._p, self._mask, dt), "ode": dt * self._f}

    def use_native(self) -> bool:
        """Switch the integrators to the compiled library (compiling it if this machine has not yet).

        Returns False, with the reason in ``native_error``, when that is impossible (MX graph, no gcc,
        compiler failure); the SX integrators are then kept.
        """
        if self._native_dae is not None:
            return True
        if self.sym is not ca.SX:
            self.native_error = "the right-hand side is an MX graph (too many pairs to expand)"
            return False
        from .native.build import compiled_dae
        d = self._dae()
        try:
            self._native_dae = compiled_dae(ca.Function("flexflock_closed_loop", [d["x"], d["p"]], [d["ode"]],
                                                        ["x", "p"], ["ode"]))
        except RuntimeError as exc:
            self.native_error = str(exc).splitlines()[0][:300]
            return False
        self.backend = "native"
        self._integrators.clear()
        self._evaluators = {}  # integrators and maps are rebuilt on the compiled functions
        return True

    def release_integrators(self):
        """Drop the integrators and their buffers (the largest objects of a closed loop); rebuilt on demand."""
        self._integrators.clear()
        self._evaluators = {k: v for k, v in self._evaluators.items()
                            if not (isinstance(k, tuple) and k[0] == "integrator")}

    def _tier_up(self):
        o = self.options
        wanted = o.native == "on" or (o.native == "auto" and self.calls >= o.native_after
                                      and self.nz <= o.native_max_states and not o.jit)
        if wanted and self._native_dae is None and not self.native_error:
            self.use_native()

    def integrate(self, z0: np.ndarray, p: np.ndarray, mask: np.ndarray, dt: float, n_out: int) -> np.ndarray:
        """States at t0 + dt * (1..n_out)/n_out, shape (nz, n_out).

        Raises RuntimeError when CVODES fails, and what a callback raised inside it (:mod:`.callbacks`).
        """
        self.calls += 1
        self._tier_up()
        # one integrator with SHARED_OUTPUTS outputs serves every n_out dividing it (take every
        # (SHARED_OUTPUTS / n_out)-th column): CVODES interpolates output points without changing its
        # steps, and building an integrator (it generates the Jacobian) is costly at 1000 states
        stride = SHARED_OUTPUTS // n_out if n_out <= SHARED_OUTPUTS and SHARED_OUTPUTS % n_out == 0 else 1
        n_int = n_out * stride
        ev = self._evaluator(("integrator", n_int), lambda: self.integrator(n_int))
        F = ev.fn
        args = [None] * F.n_in()
        args[F.index_in("x0")] = z0
        args[F.index_in("p")] = np.concatenate([p, mask, [dt]])
        for i, a in enumerate(args):
            if a is None:
                args[i] = np.zeros(F.nnz_in(i))
        with native_call():  # a callback's error (a Ctrl-C among them) is raised, not turned into a failure
            out = ev(*args)[F.index_out("xf")].reshape(self.nz, n_int, order="F")
        return np.ascontiguousarray(out[:, stride - 1::stride])

    # ---- numeric helpers --------------------------------------------------------------------------
    def pair_values(self, z: np.ndarray, p: np.ndarray) -> dict[str, np.ndarray]:
        """Per-pair mu, s, Dstar, e, pval at one state (each (Mc,))."""
        out = self._evaluator("edges", lambda: self.edges)(z, p)
        return {k: v.reshape(-1) for k, v in zip(("mu", "s", "Dstar", "e", "pval"), out)}

    def pair_values_many(self, Z: np.ndarray, p: np.ndarray) -> dict[str, np.ndarray]:
        """Per-pair mu, s, Dstar, e, pval at each column of Z (nz, T): each (T, Mc)."""
        T = Z.shape[1]
        outs = self._mapped("edges", T)(Z, p)
        return {k: v.reshape(self.m, T).T for k, v in zip(("mu", "s", "Dstar", "e", "pval"), outs)}

    def mu_many(self, Z: np.ndarray) -> np.ndarray:
        """mu of every candidate pair at each column of Z (nz, K): shape (Mc, K)."""
        K = Z.shape[1]
        if self.m == 0:
            return np.zeros((0, K))
        return self._mapped("mu", K)(Z)[0].reshape(self.m, K)

    def _mapped(self, name: str, K: int) -> Evaluator:
        """Buffered ``getattr(self, name).map(K)``, cached (building a map costs more than calling it).

        With the native backend the mapped function is the compiled one (one library per function,
        whatever K: CasADi loops over the columns).
        """
        return self._evaluator((name, K), lambda: self._pointwise(name).map(K))

    def _pointwise(self, name: str) -> ca.Function:
        fn = getattr(self, name)
        if self.backend != "native" or self.sym is not ca.SX:
            return fn
        hit = self._native_fns.get(name)
        if hit is None:
            from .native.build import compiled_function
            try:
                hit = compiled_function(fn)
            except RuntimeError as exc:  # keep the SX function: same values, slower
                self.native_error = str(exc).splitlines()[0][:300]
                hit = fn
            self._native_fns[name] = hit
        return hit

    def _evaluator(self, key, make) -> Evaluator:
        hit = self._evaluators.get(key)
        if hit is None:
            hit = self._evaluators[key] = Evaluator(make())
        return hit

    def X_many(self, Z: np.ndarray) -> np.ndarray:
        """Gradient points at each column of Z: shape (K, N, 2)."""
        K = Z.shape[1]
        out = self._mapped("X", K)(Z)[0].reshape(2, K, self.n)  # (2, K N): column k N + i is X_i at k
        return out.transpose(1, 2, 0).copy()

    def rhs_value(self, z: np.ndarray, p: np.ndarray, mask: np.ndarray) -> np.ndarray:
        return self._evaluator("rhs", lambda: self.rhs)(z, p, mask)[0].reshape(-1)


#: output count of the integrator shared by all shorter integrations of a closed loop (a power of two)
SHARED_OUTPUTS = 16

_LOOPS: dict = {}
#: closed loops kept for reuse (building one costs far more than a short run)
LOOP_CACHE_SIZE = 32


def closed_loop(model: Model, n: int, pairs: np.ndarray, options: IntegratorOptions) -> ClosedLoop:
    """Cached :class:`ClosedLoop` (same model, N, candidate pairs and options -> same object)."""
    pairs = np.ascontiguousarray(np.asarray(pairs, dtype=np.int64).reshape(-1, 2))
    key = (model, int(n), pairs.tobytes(), options)
    hit = _LOOPS.get(key)
    if hit is None:
        if len(_LOOPS) >= LOOP_CACHE_SIZE:
            _LOOPS.pop(next(iter(_LOOPS)))
        hit = _LOOPS[key] = ClosedLoop(model, n, pairs, options)
    return hit
