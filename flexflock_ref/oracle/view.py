"""The scenario as the oracle sees it: :class:`ScenarioView`, built from a :class:`flexflock_ref.Scenario`.

The view holds the scenario's model (``sc.model``: built once and cached by the scenario layer), its
graph rules (initial edges, pairs that can be edges, join radius, joining d) and initial state; no
field or equation is rebuilt here.
"""
from __future__ import annotations

import dataclasses
import math
from collections import OrderedDict
from dataclasses import dataclass
from functools import cached_property, lru_cache
from typing import TYPE_CHECKING

import numpy as np

from analysis.catalog import PARAM_NAMES
from analysis.lowered import kernels_of

from ..graph import all_pairs, initial_edges
from ..scenario import load_scenario

if TYPE_CHECKING:
    from analysis.model import Model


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
        return kernels_of(self.model)

    @cached_property
    def length_scale(self) -> float:
        """L = max(d_nom, largest initial pairwise distance): the unit of position tolerances."""
        pts = np.stack([self.x0, self.y0], axis=1)
        spread = max((float(np.hypot(*(pts[i] - pts[j]))) for i in range(self.n) for j in range(i)),
                     default=0.0)
        return max(float(self.params[0]), spread)

    def model_json(self) -> dict:
        return {"field": self.model.field_name, "policy": self.model.policy_name,
                "potential": self.model.potential_name, "key": self.model.key}

    def params_json(self) -> dict:
        """Parameters as JSON (r = null when the scenario has no range)."""
        return {k: (float(v) if math.isfinite(v) else None) for k, v in zip(PARAM_NAMES, self.params)}

    def gradients(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Field gradients X_i = grad J(x_i, y_i) from the model's generated field kernel.

        Parameters
        ----------
        x, y : ndarray (..., N)

        Returns
        -------
        ndarray (..., N, 2)
        """
        return gradients_of(self.model, x, y)

    def pair_mu(self, x, y, pairs=None) -> np.ndarray:
        """mu_ij of every pair (default: ``self.pairs``) from the generated edge kernel.

        Parameters
        ----------
        x, y : ndarray (..., N)
        pairs : sequence of (i, j), optional

        Returns
        -------
        ndarray (..., len(pairs))
        """
        pairs = self.pairs if pairs is None else tuple(pairs)
        X = self.gradients(x, y)
        lead = X.shape[:-2]
        if not pairs:
            return np.zeros((*lead, 0))
        I, J = np.array([i for i, _ in pairs]), np.array([j for _, j in pairs])
        Xi, Xj = X[..., I, :].reshape(-1, 2), X[..., J, :].reshape(-1, 2)
        count = Xi.shape[0]
        # mu does not depend on d or p; d = d_nom keeps the other outputs finite where they can be
        mu = mapped(self.model, "edge", count)(Xi.T, Xj.T, np.full((1, count), self.params[0]), self.params)[0]
        return np.asarray(mu, dtype=float).reshape(*lead, len(pairs))


@lru_cache(maxsize=256)
def mapped(model, kernel: str, count: int):
    """The model's generated ``kernel`` ("field", "edge", "agent") mapped over ``count`` points (built once per
    count: traces of one length share it)."""
    return getattr(kernels_of(model), kernel).map(count)


def gradients_of(model: Model, x, y) -> np.ndarray:
    """X = grad J at every point: x, y (..., N) -> (..., N, 2) (one mapped call of the field kernel)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    flat_x, flat_y = x.reshape(1, -1), y.reshape(1, -1)
    if flat_x.shape[1] == 0:
        return np.zeros((*x.shape, 2))
    X = np.asarray(mapped(model, "field", flat_x.shape[1])(flat_x, flat_y)[0], dtype=float)  # (2, T*N)
    return X.T.reshape(*x.shape, 2)


#: (id(view), key) -> (view, value), least recently used first; the view is held with its value, so its id is
#: not reused while the entry lives
_PER_VIEW: OrderedDict = OrderedDict()
PER_VIEW_ENTRIES = 256


def per_view(view: ScenarioView, key, compute):
    """``compute()`` once per view and ``key`` in this process (many traces of one scenario in one ``check``
    call share what depends on the scenario alone, or on the sample times alone: the work is deterministic)."""
    k = (id(view), key)
    hit = _PER_VIEW.get(k)
    if hit is not None and hit[0] is view:
        _PER_VIEW.move_to_end(k)
        return hit[1]
    value = compute()
    _PER_VIEW[k] = (view, value)
    while len(_PER_VIEW) > PER_VIEW_ENTRIES:
        _PER_VIEW.popitem(last=False)
    return value


def load_view(spec) -> ScenarioView:
    """Built-in scenario name or TOML path -> :class:`ScenarioView` (parsed by the simulator's loader)."""
    # one parser for scenarios: the simulator's
    return view_of(load_scenario(str(spec)))


def view_of(sc) -> ScenarioView:
    """Adapter: a :class:`flexflock_ref.Scenario` as the oracle sees it."""
    model = sc.model  # the scenario's own model (cached): the field is not rebuilt from its name
    x0, y0, th0 = (np.array(v, dtype=float) for v in (sc.x, sc.y, sc.theta))
    e0 = tuple(tuple(map(int, e)) for e in initial_edges(sc, gradients_of(model, x0, y0)))
    pairs = tuple(sorted(sc.edges)) if sc.graph == "edges" else tuple(tuple(map(int, p)) for p in all_pairs(sc.n))
    d_init = np.broadcast_to(np.asarray(sc.d_nom if sc.d0 is None else sc.d0, dtype=float), (len(e0),))
    dmap = dict(zip(e0, d_init))
    join_d = sc.join_d_value
    d0 = np.array([dmap.get(pq, join_d) for pq in pairs], dtype=float)
    r_join = sc.r_join if sc.graph == "radius" else math.inf
    return ScenarioView(sc.name, model, sc.n, sc.graph, e0, pairs, np.asarray(sc.params, dtype=float), x0, y0,
                        th0, d0, float(sc.t_end), float(r_join), float(join_d), source=sc)
