"""Point oracle: every quantity of the closed loop at one state, from :func:`analysis.system.build_system`.

The STATE.json reader is :mod:`.state`, the scenario adapter :mod:`.view`, the candidate mistakes
:mod:`.mutations`; they are re-exported here (the oracle's historical surface).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from analysis.system import System, ad_vdot, build_system
from flexflock_base.errors import InputError

from ..graph import pairs_within
from ..scenario import TOL as SCENARIO_TOL
from .mutations import MUTATIONS, Mutation, mutated_model
from .state import STATE_FORMAT, STATE_VERSION, State, read_state, state_from_dict
from .view import ScenarioView, gradients_of, load_view, view_of

if TYPE_CHECKING:
    from analysis.model import Model

__all__ = [
    "EVAL_FORMAT",
    "EVAL_VERSION",
    "MUTATIONS",
    "STATE_FORMAT",
    "STATE_VERSION",
    "Mutation",
    "PointOracle",
    "PointValues",
    "ScenarioView",
    "State",
    "check_state_domain",
    "gradients_of",
    "load_view",
    "random_states",
    "read_state",
    "rhs_function_of",
    "state_from_dict",
    "values_to_json",
    "view_of",
]

EVAL_FORMAT = "flexflock-eval"
EVAL_VERSION = 1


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
def rhs_function_of(model: Model, n: int, edges: tuple, mutation: str) -> ca.Function | None:
    """Closed-loop vector field ``f(z, p)`` of ``model`` with ``n`` agents on ``edges`` under ``mutation``
    (None: the mistake cannot show for this model)."""
    mut = MUTATIONS[mutation]
    mmodel = mutated_model(model, mutation)
    if mmodel is None:
        return None
    sysm = build_system(mmodel, n, edges)
    z, p = ca.SX.sym("z", sysm.nx), ca.SX.sym("p", 4)
    f = sysm.rhs(z, p)  # the generated closed loop; a control mistake only rescales its blocks
    g_v, g_w = mut.gains(ca.DM(np.maximum(_degrees(n, edges), 1.0)))
    f = ca.vertcat(g_v * f[:n], g_v * f[n:2 * n], g_w * f[2 * n:3 * n], f[3 * n:])
    return ca.Function(f"rhs_{mutation}", [z, p], [f], ["z", "p"], ["f"])


#: CVODES tolerances of the one-interval flow used by the checker's diagnosis
STEP_RTOL, STEP_ATOL, STEP_MAX_STEPS = 1e-8, 1e-10, 2000


@lru_cache(maxsize=256)
def _step_function(model: Model, n: int, edges: tuple, mutation: str) -> ca.Function | None:
    fn = rhs_function_of(model, n, edges, mutation)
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
        # the simulator's neighbour rule (eq. neighbor: mu_ij < r, strict)
        out = tuple(tuple(map(int, e)) for e in pairs_within(self.gradients(state.x, state.y), sc.r))
        return out, "radius"

    def gradients(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Field gradients X_i: x, y (N,) -> (N, 2) (also (T, N) -> (T, N, 2))."""
        return self.scenario.gradients(x, y)

    gradients_many = gradients

    def system(self, edges: tuple, mutation: str = "reference") -> tuple[System, Model] | None:
        model = mutated_model(self.scenario.model, mutation)
        if model is None:
            return None
        return build_system(model, self.scenario.n, edges), model

    def rhs_function(self, edges: tuple, mutation: str = "reference") -> ca.Function | None:
        """Closed-loop vector field ``f(z, p)`` on ``edges`` under ``mutation`` (None: not applicable)."""
        return rhs_function_of(self.scenario.model, self.scenario.n, tuple(edges), mutation)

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
        g_v, g_w = MUTATIONS[mutation].gains(ni_eff)
        v, w = (np.asarray(a, dtype=float).reshape(-1) for a in sysm.controls(z, p))
        v, w = g_v * v, g_w * w
        mu, s, Ds, e, dd = (np.asarray(a, dtype=float).reshape(-1) for a in sysm.edge_metrics(z, p))
        f = np.asarray(sysm.rhs(z, p), dtype=float).reshape(-1)
        n = sc.n
        f = np.concatenate([g_v * f[:n], g_v * f[n:2 * n], g_w * f[2 * n:3 * n], f[3 * n:]])
        xd, yd = f[:n], f[n:2 * n]
        at, st = (float(a) for a in sysm.Vdot_terms(z, p))
        if mutation == "reference":
            ad = float(_ad((model, sc.n, edges))(z, p))
        else:
            ad = float("nan")  # dV/dt is the reference's; a mutated field has no Lyapunov claim
        return PointValues(edges=edges, edge_source=source, n_i=ni, v=v, omega=w, xdot=xd, ydot=yd,
                           thetadot=w, mu=mu, s=s, Dstar=Ds, e=e, ddot=dd, V=float(sysm.V(z, p)),
                           Vdot=at + st, Vdot_ad=ad, Vdot_agent_term=at, Vdot_spacing_term=st, f=f, z=z)


def check_state_domain(orc: PointOracle, state: State, src: str) -> tuple:
    """Refuse a state at which the closed loop is undefined; returns its graph (as ``edges_for``).

    The rules are the scenario's at t0 (``flexflock_ref.scenario``): field gradients finite at every
    agent; no edge whose agents' gradients coincide (mu_ij <= ``coincide_mu``: the controller divides by
    mu_ij); with a log-barrier potential no edge at mu_ij >= r (outside the potential's domain).

    Raises
    ------
    InputError
        Naming ``src`` and the field (``x, y`` for positions, ``edges`` for a listed edge).
    """
    edges, source = orc.edges_for(state)
    X = orc.gradients(state.x, state.y)
    bad = np.flatnonzero(~np.all(np.isfinite(X), axis=1))
    if bad.size:
        i = int(bad[0])
        raise InputError(f"field gradient is not finite at agent {i} ({state.x[i]:g}, {state.y[i]:g})", source=src,
                         field=f"x[{i}], y[{i}]")
    fld = "edges" if source == "state" else "x, y"
    if edges:
        e = np.array(edges)
        with np.errstate(all="ignore"):  # an overflowing mu (far out) is inf: not coinciding, outside r
            mu = np.hypot(*(X[e[:, 1]] - X[e[:, 0]]).T)
        close = np.flatnonzero(mu <= SCENARIO_TOL.coincide_mu)
        if close.size:
            i, j = edges[int(close[0])]
            raise InputError(f"agents {i} and {j} of edge ({i}, {j}) have coinciding field gradients "
                             f"(mu = {mu[close[0]]:.3g}): the controller is undefined", source=src, field=fld)
        sc = orc.scenario
        if sc.model.needs_r:
            far = np.flatnonzero(mu >= sc.r)
            if far.size:
                i, j = edges[int(far[0])]
                raise InputError(f"edge ({i}, {j}) has mu = {mu[far[0]]:.4g} >= r = {sc.r:g}: the log-barrier "
                                 "potential is undefined there", source=src, field=fld)
    return edges, source


#: what the eval output says where a value is not finite (its key then holds null)
NONFINITE_NOTE = ("these values overflowed or are undefined in double precision at this state; they are written "
                  "as null (JSON has no NaN or Infinity)")


def _finite_json(obj, path: str, found: list):
    """``obj`` with every non-finite float replaced by None; the replaced paths appended to ``found``."""
    if isinstance(obj, float):
        if math.isfinite(obj):
            return obj
        found.append(path)
        return None
    if isinstance(obj, dict):
        return {k: _finite_json(v, f"{path}.{k}" if path else k, found) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_finite_json(v, f"{path}[{k}]", found) for k, v in enumerate(obj)]
    return obj


def values_to_json(sc: ScenarioView, state: State, pv: PointValues) -> dict:
    """The ``flexflock eval`` output object (see docs/oracle.md).

    Every value is finite or null: a quantity that is not finite in double precision (an overflow far
    from the origin) is written as null and listed, with a note, under ``"nonfinite"`` (present only then).
    """
    out = _values_to_json(sc, state, pv)
    found: list = []
    out = _finite_json(out, "", found)
    if found:
        out["nonfinite"] = {"count": len(found), "fields": found[:50], "note": NONFINITE_NOTE}
    return out


def _values_to_json(sc: ScenarioView, state: State, pv: PointValues) -> dict:
    n = sc.n
    agents = [{"i": i, "N_i": int(pv.n_i[i]), "v": float(pv.v[i]), "omega": float(pv.omega[i]),
               "xdot": float(pv.xdot[i]), "ydot": float(pv.ydot[i]), "thetadot": float(pv.thetadot[i])}
              for i in range(n)]
    edges = [{"i": i, "j": j, "d": float(pv.z[3 * n + k]), "mu": float(pv.mu[k]), "s": float(pv.s[k]),
              "Dstar": float(pv.Dstar[k]), "e": float(pv.e[k]), "ddot": float(pv.ddot[k])}
             for k, (i, j) in enumerate(pv.edges)]
    scale = max(abs(pv.Vdot), abs(pv.Vdot_ad), 1.0)
    with np.errstate(all="ignore"):
        rel = float(np.float64(abs(pv.Vdot - pv.Vdot_ad)) / scale)
    return {
        "format": EVAL_FORMAT, "version": EVAL_VERSION,
        "scenario": sc.name, "model": sc.model_json(), "params": sc.params_json(),
        "n": n, "edge_source": pv.edge_source, "state": state.to_json(),
        "agents": agents, "edges": edges,
        "V": pv.V, "Vdot": pv.Vdot, "Vdot_ad": pv.Vdot_ad,
        "Vdot_agent_term": pv.Vdot_agent_term, "Vdot_spacing_term": pv.Vdot_spacing_term,
        "Vdot_ad_rel_diff": rel,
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
    barrier = sc.model.needs_r and sc.graph_kind != "radius"
    out = []
    for _ in range(count):
        for _try in range(max_tries):
            x = sc.x0 + rng.normal(0.0, 0.5 * sc.length_scale, sc.n)
            y = sc.y0 + rng.normal(0.0, 0.5 * sc.length_scale, sc.n)
            th = rng.uniform(-np.pi, np.pi, sc.n)
            edges, _ = orc.edges_for(State(x, y, th))
            mus = sc.pair_mu(x, y, edges)
            if not barrier or all(0 < m < sc.r for m in mus):
                break
        else:
            raise ValueError(f"no state with every edge inside the barrier after {max_tries} draws")
        d = sc.params[0] + rng.uniform(-1.5, 1.5, len(edges))
        out.append(State(x, y, th, edges, d))
    return out

