"""Point oracle: every quantity of the closed loop at one state, from :func:`analysis.system.build_system`.

STATE.json (``"format": "flexflock-state"``, ``"version": 1``)::

    {"format": "flexflock-state", "version": 1,
     "x": [N numbers], "y": [N numbers], "theta": [N numbers],
     "edges": [[i, j], ...],          # optional: the graph at this state (i != j, 0-based)
     "d": [M numbers]}                # optional, needs "edges": d per listed edge (default d_nom)

Without ``edges`` the graph is the scenario's (``complete`` / ``edges``); for a ``radius`` scenario it
is every pair with mu_ij < r at this state. Numbers are JSON numbers (no NaN / Infinity).

Candidate *mutations* (the usual implementation mistakes) are evaluated here too, for the checker's
diagnosis: see :data:`MUTATIONS`.
"""
from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import casadi as ca
import numpy as np
import sympy as sp

from analysis.codegen import kernels
from analysis.model import PARAM_NAMES, Model
from analysis.system import System, ad_vdot, build_system
from flexflock_base.errors import InputError

STATE_FORMAT = "flexflock-state"
STATE_VERSION = 1
EVAL_FORMAT = "flexflock-eval"
EVAL_VERSION = 1
_STATE_KEYS = {"format", "version", "x", "y", "theta", "edges", "d", "comment"}
_MAX_AGENTS = 10_000


@dataclass(frozen=True)
class State:
    """One state of the closed loop.

    Attributes
    ----------
    x, y, theta : ndarray (N,)
    edges : tuple of (i, j) with i < j, or None (use the scenario's graph)
    d : ndarray (M,) or None (d_nom on every edge)
    """

    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    edges: tuple | None = None
    d: np.ndarray | None = None

    @property
    def n(self) -> int:
        return self.x.shape[0]

    def to_json(self) -> dict:
        out = {"format": STATE_FORMAT, "version": STATE_VERSION, "x": self.x.tolist(), "y": self.y.tolist(),
               "theta": self.theta.tolist()}
        if self.edges is not None:
            out["edges"] = [list(e) for e in self.edges]
        if self.d is not None:
            out["d"] = self.d.tolist()
        return out


def _reject_constant(name):
    raise ValueError(f"{name} is not a JSON number")


def _numbers(obj, key: str, src: str, n: int | None) -> np.ndarray:
    v = obj.get(key)
    if not isinstance(v, list):
        raise InputError("must be a list of numbers", source=src, field=key)
    if n is not None and len(v) != n:
        raise InputError(f"has {len(v)} entries, expected {n}", source=src, field=key)
    for k, a in enumerate(v):
        if isinstance(a, bool) or not isinstance(a, (int, float)) or not math.isfinite(a):
            raise InputError(f"entry {k} ({a!r}) is not a finite number", source=src, field=key)
    return np.array(v, dtype=float)


def state_from_dict(obj, src: str = "<state>") -> State:
    """Validate a parsed STATE.json object."""
    if not isinstance(obj, dict):
        raise InputError("top level must be a JSON object", source=src)
    extra = sorted(set(obj) - _STATE_KEYS)
    if extra:
        raise InputError(f"unknown key(s) {', '.join(map(repr, extra))}", source=src)
    if obj.get("format", STATE_FORMAT) != STATE_FORMAT:
        raise InputError(f"format {obj.get('format')!r} is not {STATE_FORMAT!r}", source=src, field="format")
    if obj.get("version") != STATE_VERSION:
        raise InputError(f"version {obj.get('version')!r} is not supported (this reader: {STATE_VERSION})",
                         source=src, field="version")
    x = _numbers(obj, "x", src, None)
    n = len(x)
    if not 2 <= n <= _MAX_AGENTS:
        raise InputError(f"{n} agents (need 2..{_MAX_AGENTS})", source=src, field="x")
    y, th = _numbers(obj, "y", src, n), _numbers(obj, "theta", src, n)
    edges = d = None
    if "edges" in obj:
        raw = obj["edges"]
        if not isinstance(raw, list):
            raise InputError("must be a list of [i, j] pairs", source=src, field="edges")
        out = []
        for k, e in enumerate(raw):
            ok = (isinstance(e, list) and len(e) == 2 and all(isinstance(a, int) and not isinstance(a, bool)
                                                                for a in e))
            if not ok or e[0] == e[1] or not all(0 <= a < n for a in e):
                raise InputError(f"entry {k} ({e!r}) is not a pair of distinct agent indices 0..{n - 1}",
                                 source=src, field="edges")
            out.append((min(e), max(e)))
        if len(set(out)) != len(out):
            raise InputError("an edge is listed twice", source=src, field="edges")
        order = sorted(range(len(out)), key=lambda k: out[k])
        edges = tuple(out[k] for k in order)
        if "d" in obj:
            d = _numbers(obj, "d", src, len(out))[order]
    elif "d" in obj:
        raise InputError("'d' needs an explicit 'edges' list (d is per edge)", source=src, field="d")
    return State(x, y, th, edges, d)


def read_state(path) -> State:
    """Read a STATE.json file (strict JSON: NaN / Infinity rejected)."""
    src = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError("no such file", source=src) from None
    except (UnicodeDecodeError, OSError) as exc:
        raise InputError(f"cannot read as UTF-8 text ({type(exc).__name__})", source=src) from None
    try:
        obj = json.loads(text, parse_constant=_reject_constant)
    except ValueError as exc:
        raise InputError(f"not valid JSON ({exc})", source=src) from None
    return state_from_dict(obj, src)


# ---- the scenario, as the oracle sees it ---------------------------------------------------------
@dataclass(frozen=True)
class ScenarioView:
    """What the oracle needs of a scenario (an adapter over :class:`flexflock_ref.Scenario`).

    Attributes
    ----------
    name : str
    model : analysis.model.Model
    n : int
    graph_kind : str  ("complete", "edges" or "radius")
    edges : tuple of (i, j)
        The static graph (complete / edges); for a radius graph the initial one (mu < r at t = 0).
    pairs : tuple of (i, j)
        Pairs that can ever be edges (= ``edges`` for a static graph, every pair for radius).
    params : ndarray (4,)  [d_nom, lambda, k_f, r]
    x0, y0, theta0 : ndarray (N,)
    d0 : ndarray (len(pairs),)
    t_end : float
    r_join : float
        Radius graph: a pair joins when mu <= r_join and leaves when mu >= r (the simulator's rule).
    join_d : float
        d of a pair when it joins a radius graph.
    source : object
        The scenario object itself (passed to :func:`flexflock_ref.simulate`).
    """

    name: str
    model: Model
    n: int
    graph_kind: str
    edges: tuple
    pairs: tuple
    params: np.ndarray
    x0: np.ndarray
    y0: np.ndarray
    theta0: np.ndarray
    d0: np.ndarray
    t_end: float
    r_join: float = math.inf
    join_d: float = math.nan
    source: object = dataclasses.field(default=None, compare=False, repr=False)

    @property
    def r(self) -> float:
        return float(self.params[3])

    @property
    def kernels(self):
        return kernels(self.model)

    @property
    def length_scale(self) -> float:
        """L = max(d_nom, largest initial pairwise distance): the unit of position tolerances."""
        pts = np.stack([self.x0, self.y0], axis=1)
        spread = max((float(np.hypot(*(pts[i] - pts[j]))) for i in range(self.n) for j in range(i)),
                     default=0.0)
        return max(float(self.params[0]), spread)

    def model_json(self) -> dict:
        return {"field": self.model.field.name, "policy": self.model.policy.name,
                "potential": self.model.potential.name, "key": self.model.key}

    def params_json(self) -> dict:
        """Parameters as JSON (r = null when the scenario has no range)."""
        return {k: (float(v) if math.isfinite(v) else None) for k, v in zip(PARAM_NAMES, self.params)}


# ---- mutations: the usual implementation mistakes -------------------------------------------------
def _policy_variant(name: str, s_builder) -> Callable[[Model], Model | None]:
    def transform(model: Model) -> Model | None:
        if not model.policy.adaptive:
            return None  # s is constant: the mistake cannot show
        pol = dataclasses.replace(model.policy, name=f"{model.policy.name}~{name}", s=s_builder)
        return Model(model.field, pol, model.potential)
    return transform


def _ddot_variant(name: str, ddot_builder) -> Callable[[Model], Model | None]:
    def transform(model: Model) -> Model | None:
        if not model.policy.adaptive:
            return None
        pol = dataclasses.replace(model.policy, name=f"{model.policy.name}~{name}", ddot=ddot_builder)
        return Model(model.field, pol, model.potential)
    return transform


@dataclass(frozen=True)
class Mutation:
    """A candidate implementation mistake.

    Attributes
    ----------
    name, description : str
    model : callable Model -> Model or None
        Changes the equations (None: the mistake cannot show for this model).
    controls : callable (v, omega, N_i) -> (v, omega)
        Changes the control inputs after the reference computed them.
    """

    name: str
    description: str
    model: Callable[[Model], Model | None] = lambda m: m
    controls: Callable = lambda v, w, ni: (v, w)


MUTATIONS: dict[str, Mutation] = {m.name: m for m in (
    Mutation("reference", "the reference equations"),
    Mutation("omega_sign", "omega_i has the wrong sign (o_perp = (-sin, cos) instead of (sin, -cos))",
             controls=lambda v, w, ni: (v, -w)),
    Mutation("v_sign", "v_i has the wrong sign", controls=lambda v, w, ni: (-v, w)),
    Mutation("no_1_over_N", "the 1/N_i factor of v_i and omega_i is missing",
             controls=lambda v, w, ni: (v * ni, w * ni)),
    Mutation("s_exponent_no_half", "s_ij = exp(lambda tanh(d - d_nom)) (the /2 is missing)",
             model=_policy_variant("s_no_half", lambda d, dn, lam: sp.exp(lam * sp.tanh(d - dn)))),
    Mutation("s_exponent_sign", "s_ij = exp(-lambda tanh((d - d_nom)/2)) (exponent sign flipped)",
             model=_policy_variant("s_sign", lambda d, dn, lam: sp.exp(-lam * sp.tanh((d - dn) / 2)))),
    Mutation("s_exponent_no_lambda", "s_ij = exp(tanh((d - d_nom)/2)) (lambda is missing)",
             model=_policy_variant("s_no_lambda", lambda d, dn, lam: sp.exp(sp.tanh((d - dn) / 2)))),
    Mutation("ddot_no_half", "d_ij' = tanh(e_ij) (the /2 is missing)",
             model=_ddot_variant("ddot_no_half", lambda e: sp.tanh(e))),
)}


# ---- evaluation ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class PointValues:
    """Every quantity at one state (arrays: agents (N,), edges (M,), f (3N + M,))."""

    edges: tuple
    edge_source: str
    n_i: np.ndarray
    v: np.ndarray
    omega: np.ndarray
    xdot: np.ndarray
    ydot: np.ndarray
    thetadot: np.ndarray
    mu: np.ndarray
    s: np.ndarray
    Dstar: np.ndarray
    e: np.ndarray
    ddot: np.ndarray
    V: float
    Vdot: float
    Vdot_ad: float
    Vdot_agent_term: float
    Vdot_spacing_term: float
    f: np.ndarray
    z: np.ndarray


def _degrees(n: int, edges: tuple) -> np.ndarray:
    ni = np.zeros(n)
    for i, j in edges:
        ni[i] += 1
        ni[j] += 1
    return ni


@lru_cache(maxsize=512)
def _rhs_function(model: Model, n: int, edges: tuple, mutation: str) -> ca.Function | None:
    mut = MUTATIONS[mutation]
    mmodel = mut.model(model)
    if mmodel is None:
        return None
    sysm = build_system(mmodel, n, edges)
    z, p = ca.SX.sym("z", sysm.nx), ca.SX.sym("p", 4)
    v, w = sysm.controls(z, p)
    v, w = mut.controls(v, w, ca.DM(np.maximum(_degrees(n, edges), 1.0)))
    th = z[2 * n:3 * n]
    dd = sysm.edge_metrics(z, p)[4]
    f = ca.vertcat(v * ca.cos(th), v * ca.sin(th), w, dd)
    return ca.Function(f"rhs_{mutation}", [z, p], [f], ["z", "p"], ["f"])


#: CVODES tolerances of the one-interval flow used by the checker's diagnosis
STEP_RTOL, STEP_ATOL, STEP_MAX_STEPS = 1e-8, 1e-10, 2000


@lru_cache(maxsize=256)
def _step_function(model: Model, n: int, edges: tuple, mutation: str) -> ca.Function | None:
    fn = _rhs_function(model, n, edges, mutation)
    if fn is None:
        return None
    z, p, dt = ca.SX.sym("z", fn.size1_in(0)), ca.SX.sym("p", 4), ca.SX.sym("dt")
    dae = {"x": z, "p": ca.vertcat(p, dt), "ode": dt * fn(z, p)}  # time scaled to tau in [0, 1]
    # a wrong field can blow up in finite time: give up early (the candidate then does not fit)
    opts = {"abstol": STEP_ATOL, "reltol": STEP_RTOL, "max_num_steps": STEP_MAX_STEPS,
            "disable_internal_warnings": True, "show_eval_warnings": False}
    return ca.integrator(f"step_{mutation}", "cvodes", dae, 0.0, 1.0, opts)


@lru_cache(maxsize=256)
def _ad(system_key) -> ca.Function:
    model, n, edges = system_key
    return ad_vdot(build_system(model, n, edges))


@dataclass(frozen=True)
class PointOracle:
    """Evaluate the closed loop of one scenario at given states."""

    scenario: ScenarioView

    def edges_for(self, state: State) -> tuple[tuple, str]:
        """The graph at ``state`` and where it came from ("state", "scenario" or "radius")."""
        sc = self.scenario
        if state.n != sc.n:
            raise InputError(f"state has {state.n} agents, scenario {sc.name!r} has {sc.n}", field="x")
        if state.edges is not None:
            return state.edges, "state"
        if sc.graph_kind != "radius":
            return sc.edges, "scenario"
        X = self.gradients(state.x, state.y)
        out = tuple((i, j) for i, j in sc.pairs if np.hypot(*(X[j] - X[i])) < sc.r)
        return out, "radius"

    def gradients(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Field gradients X_i, shape (N, 2)."""
        k = self.scenario.kernels
        return np.array([np.asarray(k.field(a, b)[0], dtype=float).reshape(2) for a, b in zip(x, y)])

    def gradients_many(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Field gradients at many points: x, y (T, N) -> X (T, N, 2) (one mapped CasADi call)."""
        k = self.scenario.kernels
        flat_x, flat_y = np.asarray(x, dtype=float).reshape(1, -1), np.asarray(y, dtype=float).reshape(1, -1)
        X = np.asarray(k.field.map(flat_x.shape[1])(flat_x, flat_y)[0], dtype=float)  # (2, T*N)
        return X.T.reshape(*np.shape(x), 2)

    def system(self, edges: tuple, mutation: str = "reference") -> tuple[System, Model] | None:
        model = MUTATIONS[mutation].model(self.scenario.model)
        if model is None:
            return None
        return build_system(model, self.scenario.n, edges), model

    def rhs_function(self, edges: tuple, mutation: str = "reference") -> ca.Function | None:
        """Closed-loop vector field ``f(z, p)`` on ``edges`` under ``mutation`` (None: not applicable)."""
        return _rhs_function(self.scenario.model, self.scenario.n, tuple(edges), mutation)

    def step_function(self, edges: tuple, mutation: str = "reference") -> ca.Function | None:
        """CVODES flow over one interval: ``F(x0=z0, p=[p, dt])["xf"]`` = z(t0 + dt) on fixed ``edges``."""
        return _step_function(self.scenario.model, self.scenario.n, tuple(edges), mutation)

    def evaluate_rates(self, state: State, mutation: str = "reference") -> np.ndarray | None:
        """Only the vector field f (3N + M,) at ``state`` under ``mutation`` (None: not applicable)."""
        edges, _ = self.edges_for(state)
        fn = self.rhs_function(edges, mutation)
        if fn is None:
            return None
        d = state.d if state.d is not None else np.full(len(edges), self.scenario.params[0])
        z = np.concatenate([state.x, state.y, state.theta, d])
        return np.asarray(fn(z, self.scenario.params), dtype=float).reshape(-1)

    def evaluate(self, state: State, mutation: str = "reference") -> PointValues | None:
        """All quantities at ``state`` under ``mutation`` (None if the mutation cannot show here)."""
        edges, source = self.edges_for(state)
        built = self.system(edges, mutation)
        if built is None:
            return None
        sysm, model = built
        sc = self.scenario
        d = state.d if state.d is not None else np.full(len(edges), sc.params[0])
        if len(d) != len(edges):
            raise InputError(f"{len(d)} d values for {len(edges)} edges", field="d")
        z = np.concatenate([state.x, state.y, state.theta, d])
        p = sc.params
        ni = _degrees(sc.n, edges)
        ni_eff = np.maximum(ni, 1.0)  # as analysis.system: an isolated agent does not move
        v, w = (np.asarray(a, dtype=float).reshape(-1) for a in sysm.controls(z, p))
        v, w = MUTATIONS[mutation].controls(v, w, ni_eff)
        mu, s, Ds, e, dd = (np.asarray(a, dtype=float).reshape(-1) for a in sysm.edge_metrics(z, p))
        xd, yd = v * np.cos(state.theta), v * np.sin(state.theta)
        f = np.concatenate([xd, yd, w, dd])
        at, st = (float(a) for a in sysm.Vdot_terms(z, p))
        if mutation == "reference":
            ad = float(_ad((model, sc.n, edges))(z, p))
        else:
            ad = float("nan")  # dV/dt is the reference's; a mutated field has no Lyapunov claim
        return PointValues(edges=edges, edge_source=source, n_i=ni, v=v, omega=w, xdot=xd, ydot=yd,
                           thetadot=w, mu=mu, s=s, Dstar=Ds, e=e, ddot=dd, V=float(sysm.V(z, p)),
                           Vdot=at + st, Vdot_ad=ad, Vdot_agent_term=at, Vdot_spacing_term=st, f=f, z=z)


def values_to_json(sc: ScenarioView, state: State, pv: PointValues) -> dict:
    """The ``flexflock eval`` output object (see docs/oracle.md)."""
    n = sc.n
    agents = [{"i": i, "N_i": int(pv.n_i[i]), "v": float(pv.v[i]), "omega": float(pv.omega[i]),
               "xdot": float(pv.xdot[i]), "ydot": float(pv.ydot[i]), "thetadot": float(pv.thetadot[i])}
              for i in range(n)]
    edges = [{"i": i, "j": j, "d": float(pv.z[3 * n + k]), "mu": float(pv.mu[k]), "s": float(pv.s[k]),
              "Dstar": float(pv.Dstar[k]), "e": float(pv.e[k]), "ddot": float(pv.ddot[k])}
             for k, (i, j) in enumerate(pv.edges)]
    scale = max(abs(pv.Vdot), abs(pv.Vdot_ad), 1.0)
    return {
        "format": EVAL_FORMAT, "version": EVAL_VERSION,
        "scenario": sc.name, "model": sc.model_json(), "params": sc.params_json(),
        "n": n, "edge_source": pv.edge_source, "state": state.to_json(),
        "agents": agents, "edges": edges,
        "V": pv.V, "Vdot": pv.Vdot, "Vdot_ad": pv.Vdot_ad,
        "Vdot_agent_term": pv.Vdot_agent_term, "Vdot_spacing_term": pv.Vdot_spacing_term,
        "Vdot_ad_rel_diff": abs(pv.Vdot - pv.Vdot_ad) / scale,
        "f": pv.f.tolist(),
        "state_layout": "f = [xdot_0..xdot_{N-1}, ydot_.., thetadot_.., ddot per edge in 'edges' order]",
    }


def random_states(sc: ScenarioView, count: int, seed: int, max_tries: int = 1000) -> list[State]:
    """Seeded random states around the scenario's initial configuration (for golden vectors / tests).

    Positions: initial positions + N(0, (0.5 L)^2) with L the scenario's length scale; headings
    uniform in [-pi, pi); d: d_nom + U(-1.5, 1.5) on the scenario's graph at that state (a radius
    graph gets explicit edges: the pairs with mu < r). With a barrier potential on a static graph,
    draws with an edge at mu >= r (outside the barrier's domain) are rejected and redrawn.
    """
    rng = np.random.default_rng(seed)
    orc = PointOracle(sc)
    barrier = sc.model.potential.needs_r and sc.graph_kind != "radius"
    out = []
    for _ in range(count):
        for _try in range(max_tries):
            x = sc.x0 + rng.normal(0.0, 0.5 * sc.length_scale, sc.n)
            y = sc.y0 + rng.normal(0.0, 0.5 * sc.length_scale, sc.n)
            th = rng.uniform(-np.pi, np.pi, sc.n)
            edges, _ = orc.edges_for(State(x, y, th))
            X = orc.gradients(x, y)
            mus = [float(np.hypot(*(X[j] - X[i]))) for i, j in edges]
            if not barrier or all(0 < m < sc.r for m in mus):
                break
        else:
            raise ValueError(f"no state with every edge inside the barrier after {max_tries} draws")
        d = sc.params[0] + rng.uniform(-1.5, 1.5, len(edges))
        out.append(State(x, y, th, edges, d))
    return out


# ---- loading scenarios ----------------------------------------------------------------------------
def load_view(spec) -> ScenarioView:
    """Built-in scenario name or TOML path -> :class:`ScenarioView` (parsed by the simulator's loader)."""
    from .. import load_scenario  # one parser for scenarios: the simulator's
    return view_of(load_scenario(str(spec)))


def view_of(sc) -> ScenarioView:
    """Adapter: a :class:`flexflock_ref.Scenario` as the oracle sees it."""
    from ..graph import all_pairs, gradient_points, initial_edges
    model = sc.model
    x0, y0, th0 = (np.array(v, dtype=float) for v in (sc.x, sc.y, sc.theta))
    e0 = tuple(tuple(map(int, e)) for e in initial_edges(sc, gradient_points(sc.field, x0, y0)))
    pairs = tuple(sorted(sc.edges)) if sc.graph == "edges" else tuple(tuple(map(int, p)) for p in all_pairs(sc.n))
    d_init = np.broadcast_to(np.asarray(sc.d_nom if sc.d0 is None else sc.d0, dtype=float), (len(e0),))
    dmap = dict(zip(e0, d_init))
    join_d = sc.join_d_value
    d0 = np.array([dmap.get(pq, join_d) for pq in pairs], dtype=float)
    r_join = sc.r_join if sc.graph == "radius" else math.inf
    return ScenarioView(sc.name, model, sc.n, sc.graph, e0, pairs, np.asarray(sc.params, dtype=float), x0, y0,
                        th0, d0, float(sc.t_end), float(r_join), float(join_d), source=sc)
