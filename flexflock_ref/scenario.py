"""Scenarios: what to simulate, read from TOML (``tomllib``) or a built-in name, validated up front.

A :class:`Scenario` is a frozen, flat dataclass. Every malformed input raises
:class:`flexflock_base.errors.InputError` naming the file and the dotted key (``model.lambda``,
``initial.x``, ...), before anything runs. Facts that are legal but void a theorem hypothesis
(initial graph not connected, lambda > ln(r / d_nom) on a radius graph) are not refused; they are
reported by :func:`hypothesis_facts` and land in ``Trajectory.meta``.

``initial.random = {n, seed, box}`` draws x, y uniformly in ``box`` (``[lo, hi]`` for both, or
``[[xlo, xhi], [ylo, yhi]]``) and theta uniformly in [-pi, pi) from ``numpy.random.default_rng(seed)``;
the scenario keeps the spec (so :func:`scenario_to_toml` round-trips) and the drawn arrays.
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, fields, replace
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from analysis.catalog import POLICY_ADAPTIVE as POLICIES
from analysis.catalog import POTENTIAL_NEEDS_R as NEEDS_R
from flexflock_base.errors import InputError
from flexflock_base.inputs import finite_number, read_text
from flexflock_base.limits import LIMITS

if TYPE_CHECKING:
    from analysis.lowered import LoweredModel

# Everything a malformed file can be refused for is checked from the names (analysis.catalog) and plain
# numbers; the model (CasADi, from the per-user cache) is loaded only for the checks that need the field
# (graph and models are imported there), and sympy only when the model is not cached yet.

GRAPH_KINDS = ("complete", "radius", "edges")
RANGE_ACTIONS = ("continue", "stop")
METHODS = ("auto", "bdf", "adams")

#: allowed keys per section, with a type check each (name -> (types, description))
_NUM = (int, float)
SCHEMA: dict[str, dict[str, tuple]] = {
    "scenario": {"name": ((str,), "text"), "description": ((str,), "text")},
    "model": {"field": ((str,), "text"), "policy": ((str,), "text"), "potential": ((str,), "text"),
              "d_nom": (_NUM, "number"), "lambda": (_NUM, "number"), "k_f": (_NUM, "number"),
              "r": (_NUM, "number")},
    "graph": {"kind": ((str,), "text"), "edges": ((list,), "list of [i, j]")},
    "initial": {"x": ((list,), "list of numbers"), "y": ((list,), "list of numbers"),
                "theta": ((list,), "list of numbers"), "d": ((int, float, list), "number or list"),
                "random": ((dict,), "table {n, seed, box}")},
    "run": {"t_end": (_NUM, "number"), "samples": ((int,), "integer"), "rtol": (_NUM, "number"),
            "atol": (_NUM, "number"), "join_d": ((str, int, float), '"d_nom" or a number'),
            "on_range_reached": ((str,), "text"), "join_margin": (_NUM, "number"),
            "collision_mu": (_NUM, "number"), "method": ((str,), "text")},
}
_RANDOM_KEYS = {"n", "seed", "box"}


@dataclass(frozen=True)
class ScenarioTolerances:
    """Named thresholds of scenario validation.

    ``coincide_mu``: two agents whose gradient difference mu_ij is at most this at t0 are refused
    (the controller divides by mu_ij). ``dense_coincide_max_n``: up to this N the pairs are compared
    densely (no SciPy import), above through a k-d tree (no N x N matrix: N may be 10 000).
    """

    coincide_mu: float = 1e-12
    dense_coincide_max_n: int = 200


TOL = ScenarioTolerances()


@dataclass(frozen=True)
class Scenario:
    """A validated simulation setup (see the module docstring for the TOML format).

    Attributes
    ----------
    x, y, theta : tuple of float, length N
    d0 : float or tuple of float
        Initial d per edge of the initial edge set (sorted pairs i < j), or one value for all.
    edges : tuple of (i, j) or None
        Only for ``graph == "edges"``.
    join_margin : float
        Radius graph: a pair joins when mu <= r (1 - join_margin). The log barrier is infinite at
        mu = r, so an edge cannot enter exactly there; the margin sets how large (finite) its
        potential is on entry. The same threshold defines the initial edge set.
    collision_mu : float
        An active edge whose mu falls to this value is a "collision" event.
    """

    name: str
    description: str
    source: str
    field: str
    policy: str
    potential: str
    d_nom: float
    lam: float
    k_f: float
    r: float | None
    graph: str
    edges: tuple | None
    x: tuple
    y: tuple
    theta: tuple
    d0: float | tuple | None
    random: dict | None
    t_end: float
    samples: int
    rtol: float
    atol: float
    join_d: str | float
    on_range_reached: str
    join_margin: float
    collision_mu: float
    method: str

    # ---- construction -----------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, d: dict, source: str = "<dict>") -> Scenario:
        """Validate a nested dict with the TOML layout (same rules as a file)."""
        return _parse(d, source)

    def with_overrides(self, **kw) -> Scenario:
        """A new validated scenario with flat fields replaced (``lam=0.1, x=[...], t_end=5``, ...)."""
        d = self.to_dict()
        init = d["initial"]
        for key, value in kw.items():
            if key not in _FLAT:
                raise InputError(f"unknown override {key!r}", source=self.source, field=key)
            sec, k = _FLAT[key]
            if sec == "initial" and k in ("x", "y", "theta") and "random" in init:
                # explicit positions replace the draw; the other arrays keep their drawn values
                init.pop("random")
                init.update(x=list(self.x), y=list(self.y), theta=list(self.theta))
            if sec == "initial" and k == "random":
                for a in ("x", "y", "theta"):
                    init.pop(a, None)
            if value is None:
                d.setdefault(sec, {}).pop(k, None)
            else:
                d.setdefault(sec, {})[k] = _plain(value)
        return _parse(d, self.source)

    def to_dict(self) -> dict:
        """The TOML layout of this scenario (``from_dict(to_dict())`` is the identity)."""
        model = {"field": self.field, "policy": self.policy, "potential": self.potential,
                 "d_nom": self.d_nom, "lambda": self.lam, "k_f": self.k_f}
        if self.r is not None:
            model["r"] = self.r
        graph = {"kind": self.graph}
        if self.edges is not None:
            graph["edges"] = [list(e) for e in self.edges]
        initial: dict = {}
        if self.random is not None:
            initial["random"] = dict(self.random)
        else:
            initial.update(x=list(self.x), y=list(self.y), theta=list(self.theta))
        if self.d0 is not None:
            initial["d"] = list(self.d0) if isinstance(self.d0, tuple) else self.d0
        run = {"t_end": self.t_end, "samples": self.samples, "rtol": self.rtol, "atol": self.atol,
               "join_d": self.join_d, "on_range_reached": self.on_range_reached,
               "join_margin": self.join_margin, "collision_mu": self.collision_mu, "method": self.method}
        return {"scenario": {"name": self.name, "description": self.description},
                "model": model, "graph": graph, "initial": initial, "run": run}

    # ---- derived ----------------------------------------------------------------------------------
    @property
    def n(self) -> int:
        return len(self.x)

    @property
    def model(self) -> LoweredModel:
        """The scenario's model (field, policy, potential): loaded (or derived) once per process and shared
        (:func:`flexflock_ref.models.model_of`)."""
        from .models import model_of
        return model_of(self.field, self.policy, self.potential)

    @property
    def params(self) -> np.ndarray:
        """Parameter vector p = [d_nom, lambda, k_f, r] of the generated functions (r = inf if unset)."""
        return np.array([self.d_nom, self.lam, self.k_f, math.inf if self.r is None else self.r])

    @property
    def r_join(self) -> float:
        return self.r * (1.0 - self.join_margin)

    @property
    def join_d_value(self) -> float:
        return self.d_nom if self.join_d == "d_nom" else float(self.join_d)


#: with_overrides names -> (section, key)
_FLAT = {"name": ("scenario", "name"), "description": ("scenario", "description"),
         "field": ("model", "field"), "policy": ("model", "policy"), "potential": ("model", "potential"),
         "d_nom": ("model", "d_nom"), "lam": ("model", "lambda"), "k_f": ("model", "k_f"), "r": ("model", "r"),
         "graph": ("graph", "kind"), "edges": ("graph", "edges"),
         "x": ("initial", "x"), "y": ("initial", "y"), "theta": ("initial", "theta"), "d": ("initial", "d"),
         "random": ("initial", "random"),
         **{k: ("run", k) for k in SCHEMA["run"]}}


def _plain(v):
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, tuple):
        return [_plain(a) for a in v]
    if isinstance(v, np.generic):
        return v.item()
    return v


# ---- parsing and validation ---------------------------------------------------------------------------
def _err(src, key, problem):
    return InputError(problem, source=src, field=key)


def _check_types(d: dict, src: str) -> None:
    if not isinstance(d, dict):
        raise _err(src, None, "scenario must be a table")
    for sec, body in d.items():
        if sec not in SCHEMA:
            raise _err(src, sec, f"unknown section (known: {', '.join(SCHEMA)})")
        if not isinstance(body, dict):
            raise _err(src, sec, "must be a table")
        for key, val in body.items():
            if key not in SCHEMA[sec]:
                raise _err(src, f"{sec}.{key}", f"unknown key (known: {', '.join(SCHEMA[sec])})")
            types, desc = SCHEMA[sec][key]
            if isinstance(val, bool) or not isinstance(val, types):
                raise _err(src, f"{sec}.{key}", f"expected {desc}, got {type(val).__name__}")


def _floats(val, src, key, length=None) -> tuple:
    if not isinstance(val, list) or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in val):
        raise _err(src, key, "expected a list of numbers")
    if len(val) > LIMITS.max_agents * LIMITS.max_agents:
        raise _err(src, key, f"{len(val)} values: above every limit")
    out = tuple(finite_number(v, src, key) for v in val)
    if length is not None and len(out) != length:
        raise _err(src, key, f"has {len(out)} values, expected {length}")
    return out


def _positive(val, src, key) -> float:
    v = finite_number(val, src, key)
    if v <= 0:
        raise _err(src, key, f"must be a positive finite number, got {val!r}")
    return v


def _within(val, src, key, lo: float, hi: float) -> float:
    """A positive number in [lo, hi] (the documented limits of flexflock_base.limits); 0 is never allowed."""
    if isinstance(val, bool) or not isinstance(val, (int, float)):
        raise _err(src, key, f"expected a number, got {type(val).__name__}")
    ok = math.isfinite(val) if isinstance(val, float) else True
    if not ok or not lo <= val <= hi or val <= 0:
        shown = repr(val) if not isinstance(val, int) or abs(val) < 10**12 else "a huge integer"
        raise _err(src, key, f"must lie in {'(0' if lo <= 0 else f'[{lo:g}'}, {hi:g}], got {shown}")
    return float(val)


def _draw_random(spec: dict, src: str) -> tuple[tuple, tuple, tuple]:
    key = "initial.random"
    unknown = set(spec) - _RANDOM_KEYS
    if unknown:
        raise _err(src, f"{key}.{min(unknown)}", "unknown key (known: n, seed, box)")
    for k in ("n", "seed", "box"):
        if k not in spec:
            raise _err(src, f"{key}.{k}", "missing")
    n, seed, box = spec["n"], spec["seed"], spec["box"]
    if not isinstance(n, int) or isinstance(n, bool) or not 2 <= n <= LIMITS.max_agents:
        raise _err(src, f"{key}.n", f"must be an integer in [2, {LIMITS.max_agents}]")
    if not isinstance(seed, int) or isinstance(seed, bool) or not 0 <= seed <= LIMITS.max_seed:
        raise _err(src, f"{key}.seed", f"must be an integer in [0, {LIMITS.max_seed}]")
    if isinstance(box, list) and len(box) == 2 and all(isinstance(b, list) for b in box):
        bx, by = _floats(box[0], src, f"{key}.box", 2), _floats(box[1], src, f"{key}.box", 2)
    else:
        bx = by = _floats(box, src, f"{key}.box", 2)
    if bx[0] >= bx[1] or by[0] >= by[1]:
        raise _err(src, f"{key}.box", "each interval needs lo < hi")
    rng = np.random.default_rng(seed)
    x = rng.uniform(bx[0], bx[1], n)
    y = rng.uniform(by[0], by[1], n)
    th = rng.uniform(-math.pi, math.pi, n)
    return tuple(x.tolist()), tuple(y.tolist()), tuple(th.tolist())


def _parse(d: dict, src: str) -> Scenario:
    _check_types(d, src)
    meta, model, graph = d.get("scenario", {}), d.get("model", {}), d.get("graph", {})
    init, run = d.get("initial", {}), d.get("run", {})

    field_spec = model.get("field", "cubic")  # a field text is parsed (whitelist) where the model is loaded
    policy = model.get("policy", "asp")
    if policy not in POLICIES:
        raise _err(src, "model.policy", f"unknown policy {policy!r} (known: {', '.join(POLICIES)})")
    potential = model.get("potential", "quadratic")
    if potential not in NEEDS_R:
        raise _err(src, "model.potential", f"unknown potential {potential!r} (known: {', '.join(NEEDS_R)})")
    d_nom = _positive(model.get("d_nom", 2.0), src, "model.d_nom")
    lam = _positive(model.get("lambda", 1.0), src, "model.lambda")
    k_f = _positive(model.get("k_f", 1.0), src, "model.k_f")
    r = _positive(model["r"], src, "model.r") if "r" in model else None

    kind = graph.get("kind", "complete")
    if kind not in GRAPH_KINDS:
        raise _err(src, "graph.kind", f"unknown graph kind {kind!r} (known: {', '.join(GRAPH_KINDS)})")
    if (kind == "radius" or NEEDS_R[potential]) and r is None:
        why = "a radius graph" if kind == "radius" else f"the {potential} potential"
        raise _err(src, "model.r", f"missing: required by {why}")

    # initial positions
    if "random" in init:
        for k in ("x", "y", "theta"):
            if k in init:
                raise _err(src, f"initial.{k}", "give either initial.random or explicit x, y, theta, not both")
        random = dict(init["random"])
        x, y, th = _draw_random(random, src)
    else:
        random = None
        for k in ("x", "y", "theta"):
            if k not in init:
                raise _err(src, f"initial.{k}", "missing (or give initial.random)")
        if isinstance(init["x"], list) and len(init["x"]) > LIMITS.max_agents:
            raise _err(src, "initial.x", f"{len(init['x'])} agents, above the limit of {LIMITS.max_agents}")
        x = _floats(init["x"], src, "initial.x")
        if len(x) < 2:
            raise _err(src, "initial.x", "need at least two agents")
        y = _floats(init["y"], src, "initial.y", len(x))
        th = _floats(init["theta"], src, "initial.theta", len(x))
    n = len(x)

    edges = None
    if kind == "edges":
        if "edges" not in graph:
            raise _err(src, "graph.edges", 'missing: required by kind = "edges"')
        seen = set()
        for k, e in enumerate(graph["edges"]):
            if (not isinstance(e, list) or len(e) != 2
                    or not all(isinstance(v, int) and not isinstance(v, bool) for v in e)):
                raise _err(src, f"graph.edges[{k}]", "expected [i, j] with integer agent indices")
            i, j = e
            if i == j or not (0 <= i < n and 0 <= j < n):
                raise _err(src, f"graph.edges[{k}]", f"bad edge {e} for {n} agents (indices 0..{n - 1}, i != j)")
            pair = (min(i, j), max(i, j))
            if pair in seen:
                raise _err(src, f"graph.edges[{k}]", f"duplicate edge {e}")
            seen.add(pair)
        if not seen:
            raise _err(src, "graph.edges", "empty edge list")
        edges = tuple(sorted(seen))
    elif "edges" in graph:
        raise _err(src, "graph.edges", f'only allowed with kind = "edges" (kind is {kind!r})')

    # run section
    t_end = _within(run.get("t_end", 50.0), src, "run.t_end", 0.0, LIMITS.max_t_end)
    samples = run.get("samples", 501)
    if not 2 <= samples <= LIMITS.max_samples:
        raise _err(src, "run.samples", f"must lie in [2, {LIMITS.max_samples}], got {samples}")
    # stored values per sample: the agents' states and one d per static edge (a radius graph's edges come
    # and go; its positions are the floor)
    n_edges = {"complete": n * (n - 1) // 2, "edges": len(edges or ())}.get(kind, 0)
    n_states = 3 * n + n_edges
    if samples * n_states > LIMITS.max_output_values:
        raise _err(src, "run.samples", f"{samples} samples of {n_states} states exceed the output limit of "
                                       f"{LIMITS.max_output_values} values")
    rtol = _within(run.get("rtol", 1e-9), src, "run.rtol", LIMITS.min_rtol, LIMITS.max_rtol)
    atol = _within(run.get("atol", 1e-11), src, "run.atol", LIMITS.min_atol, LIMITS.max_atol)
    join_d = run.get("join_d", "d_nom")
    if isinstance(join_d, str):
        if join_d != "d_nom":
            raise _err(src, "run.join_d", f'expected "d_nom" or a number, got {join_d!r}')
    else:
        join_d = finite_number(join_d, src, "run.join_d")
    on_range = run.get("on_range_reached", "continue")
    if on_range not in RANGE_ACTIONS:
        raise _err(src, "run.on_range_reached", f"expected one of {', '.join(RANGE_ACTIONS)}, got {on_range!r}")
    join_margin = finite_number(run.get("join_margin", 1e-3), src, "run.join_margin")
    if not (0 < join_margin < 1):
        raise _err(src, "run.join_margin", f"must lie in (0, 1), got {join_margin}")
    collision_mu = _positive(run.get("collision_mu", 1e-6), src, "run.collision_mu")
    method = run.get("method", "auto")
    if method not in METHODS:
        raise _err(src, "run.method", f"expected one of {', '.join(METHODS)}, got {method!r}")

    sc = Scenario(name=meta.get("name", Path(src).stem if src and not src.startswith("<") else "scenario"),
                  description=meta.get("description", ""), source=src, field=field_spec, policy=policy,
                  potential=potential, d_nom=d_nom, lam=lam, k_f=k_f, r=r, graph=kind, edges=edges,
                  x=x, y=y, theta=th, d0=None, random=random, t_end=t_end, samples=int(samples), rtol=rtol,
                  atol=atol, join_d=join_d, on_range_reached=on_range, join_margin=join_margin,
                  collision_mu=collision_mu, method=method)
    sc = _check_state(sc, init.get("d"), src)
    return sc


def _coinciding(X: np.ndarray, tol: ScenarioTolerances) -> list:
    """Pairs (i < j) of rows of X (N, 2) at most ``tol.coincide_mu`` apart, sorted."""
    if len(X) <= tol.dense_coincide_max_n:
        i, j = np.triu_indices(len(X), 1)
        close = np.hypot(*(X[j] - X[i]).T) <= tol.coincide_mu
        return sorted(zip(i[close].tolist(), j[close].tolist()))
    from scipy.spatial import cKDTree
    return sorted(cKDTree(X).query_pairs(tol.coincide_mu))


def _check_state(sc: Scenario, d_raw, src) -> Scenario:
    """Checks that need the field: coinciding gradients, initial edges outside the barrier, d length."""
    from .graph import gradient_points, initial_edges
    try:
        model = sc.model
    except InputError as exc:  # a field text the whitelist parser refuses (parsed when first derived)
        raise _err(src, "model.field", exc.problem) from None
    X = gradient_points(model, np.array(sc.x), np.array(sc.y))
    if not np.all(np.isfinite(X)):
        raise _err(src, "initial", "field gradient is not finite at an initial position")
    close = _coinciding(X, TOL)
    if close:
        i, j = close[0]
        mu_ij = float(np.linalg.norm(X[j] - X[i]))
        raise _err(src, "initial", f"agents {i} and {j} have coinciding field gradients at t0 "
                                   f"(mu = {mu_ij:.3g}): the controller is undefined")
    edges0 = initial_edges(sc, X)

    def mu(i, j):
        return float(np.linalg.norm(X[j] - X[i]))

    if NEEDS_R[sc.potential] and sc.graph != "radius":  # a barrier at mu = r
        far = [(i, j) for i, j in edges0 if mu(i, j) >= sc.r]
        if far:
            i, j = far[0]
            raise _err(src, "model.r", f"initial edge ({i}, {j}) has mu = {mu(i, j):.4g} >= r = {sc.r}: "
                                       "the log-barrier potential is undefined there")
    d0 = None
    if d_raw is not None:
        if isinstance(d_raw, list):
            d0 = _floats(d_raw, src, "initial.d", len(edges0))
        else:
            d0 = finite_number(d_raw, src, "initial.d")
    return replace(sc, d0=d0)


# ---- loading ----------------------------------------------------------------------------------------------
def _builtin_dir():
    return resources.files("flexflock_ref") / "scenarios"


def _builtin_names() -> tuple:
    return tuple(sorted(p.name[:-5] for p in _builtin_dir().iterdir() if p.name.endswith(".toml")))


BUILTIN_SCENARIOS: tuple = _builtin_names()


def load_scenario(spec: str | Path) -> Scenario:
    """Load a built-in scenario by name, or a TOML file by path."""
    if isinstance(spec, str) and spec in BUILTIN_SCENARIOS:
        text = (_builtin_dir() / f"{spec}.toml").read_text()
        src = f"builtin:{spec}"
    else:
        path = Path(spec)
        if not path.is_file():
            known = ", ".join(BUILTIN_SCENARIOS)
            raise InputError(f"no such file or built-in scenario (built-ins: {known})", source=str(spec))
        text = read_text(path, what="scenario TOML file")
        src = str(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"not valid TOML: {exc}", source=src) from None
    return _parse(data, src)


# ---- writing ----------------------------------------------------------------------------------------------
def toml_value(v) -> str:
    """One value as TOML text (bool, str, int, float incl. inf/nan, list/tuple, dict as an inline table)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):  # a basic string: backslash, quote and control characters escaped (else invalid TOML)
        return '"' + "".join(f"\\u{ord(c):04x}" if ord(c) < 0x20 or c in '"\\\x7f' else c for c in v) + '"'
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("inf" if v > 0 else "-inf") if not math.isnan(v) else "nan"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(a) for a in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {toml_value(a)}" for k, a in v.items()) + " }"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def scenario_to_toml(sc: Scenario) -> str:
    """TOML text of ``sc``; ``load_scenario`` of it gives an equal scenario (up to ``source``)."""
    lines = []
    for sec, body in sc.to_dict().items():
        lines.append(f"[{sec}]")
        for k, v in body.items():
            lines.append(f"{k} = {toml_value(v)}")
        lines.append("")
    return "\n".join(lines)


def scenario_equal(a: Scenario, b: Scenario) -> bool:
    """Equality ignoring where the scenario was read from."""
    return all(getattr(a, f.name) == getattr(b, f.name) for f in fields(Scenario) if f.name != "source")
