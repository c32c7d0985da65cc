"""Search methods on the unit cube: uniform random sampling and derivative-free optimisers (scipy).

All methods minimise a robustness (negative = violated) through one :class:`Evaluator`, which

* counts *simulations* against the budget (a point whose decode is invalid costs none, up to
  ``max_invalid_factor`` x budget of them),
* stops the search at the first **accepted** violation (``accept`` may confirm a finite-horizon
  candidate on a longer horizon; a rejected candidate is kept as "slow" and the search goes on),
* records every robustness value in order, so a run is reproducible from its seed.

Methods (:data:`METHODS`): ``random`` (the baseline), ``nelder-mead`` (an initial uniform design of
``design_fraction`` x budget points, then bounded Nelder-Mead from the best design points, then from
fresh uniform points, until the budget is spent) and ``de`` (scipy differential evolution, Latin
hypercube initialisation, no polishing) and ``cma-es`` (CMA-ES from the ``cma`` library, bounded to the cube,
restarted until the budget is spent). The optimisers get the same budget as the baseline.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import differential_evolution, minimize

from flexflock_base.settings import settings_type


@settings_type("search_options")
@dataclass(frozen=True)
class SearchOptions:
    """Named settings of the search methods.

    Attributes
    ----------
    invalid_penalty : float
        Objective value of an invalid point or a failed simulation (above every robustness).
    max_invalid_factor : int
        At most this many x budget invalid points before the search gives up.
    design_fraction : float
        Nelder-Mead: share of the budget spent on the initial uniform design.
    simplex_step : float
        Nelder-Mead: initial simplex edge in unit-cube coordinates.
    de_popsize : int
        Differential evolution: population multiplier (scipy's ``popsize``).
    cma_sigma0 : float
        CMA-ES: initial step size in unit-cube coordinates.
    cma_popsize : int
        CMA-ES: population size (0: the library's default 4 + 3 ln D).
    """

    invalid_penalty: float = 1e6
    max_invalid_factor: int = 20
    design_fraction: float = 0.2
    simplex_step: float = 0.15
    de_popsize: int = 1
    cma_sigma0: float = 0.25
    cma_popsize: int = 0


OPTIONS = SearchOptions()


class _Stop(Exception):
    pass


@dataclass(frozen=True)
class SearchOutcome:
    """Result of one search run.

    Attributes
    ----------
    method : str
    n_sims : int
        Simulated points (the budget unit; confirmations are counted separately).
    n_invalid : int
        Points outside the hypotheses (not simulated).
    sims_to_falsify : int or None
        Simulations up to and including the first accepted violation.
    witness_u : list of float or None
        That point (unit cube).
    best_u, best_robustness
        Lowest robustness seen (a violation or not).
    robustness : tuple of float
        Robustness of every simulated point, in order (NaN for a failed simulation).
    n_slow : int
        Candidates rejected by ``accept`` (finite-horizon violations not shown non-convergent).
    n_confirm_sims : int
        Simulations spent by ``accept``.
    slow_u : list of float or None
        The first rejected candidate.
    """

    method: str
    n_sims: int
    n_invalid: int
    sims_to_falsify: int | None
    witness_u: list | None
    best_u: list | None
    best_robustness: float
    robustness: tuple = ()
    n_slow: int = 0
    n_confirm_sims: int = 0
    slow_u: list | None = None
    details: dict = field(default_factory=dict)

    @property
    def falsified(self) -> bool:
        return self.sims_to_falsify is not None


class Evaluator:
    """Budgeted objective: ``measure(u) -> (search value or None if invalid, violated, failed)``;
    ``accept(u) -> (bool, n_confirm_sims)`` decides a violation."""

    def __init__(self, measure, accept, budget: int, opts: SearchOptions = OPTIONS):
        self.measure, self.accept, self.budget, self.opts = measure, accept, int(budget), opts
        self.n_sims = self.n_invalid = self.n_slow = self.n_confirm = 0
        self.values: list[float] = []
        self.best_u, self.best = None, math.inf
        self.witness_u = self.slow_u = None
        self.sims_to_falsify = None

    def __call__(self, u) -> float:
        if self.n_sims >= self.budget or self.n_invalid >= self.opts.max_invalid_factor * self.budget:
            raise _Stop
        u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
        rho, violated, failed = self.measure(u)
        if rho is None:
            self.n_invalid += 1
            return self.opts.invalid_penalty
        self.n_sims += 1
        self.values.append(float("nan") if failed else float(rho))
        if failed:
            return self.opts.invalid_penalty
        if rho < self.best:
            self.best, self.best_u = float(rho), u.tolist()
        if violated:
            ok, n_conf = self.accept(u)
            self.n_confirm += n_conf
            if ok:
                self.sims_to_falsify, self.witness_u = self.n_sims, u.tolist()
                raise _Stop
            self.n_slow += 1
            if self.slow_u is None:
                self.slow_u = u.tolist()
        return float(rho)

    def outcome(self, method: str) -> SearchOutcome:
        return SearchOutcome(method, self.n_sims, self.n_invalid, self.sims_to_falsify, self.witness_u, self.best_u,
                             self.best, tuple(self.values), self.n_slow, self.n_confirm, self.slow_u)


def _random(ev: Evaluator, dim: int, rng: np.random.Generator, opts: SearchOptions) -> None:
    while True:
        ev(rng.uniform(size=dim))


def _simplex(x0: np.ndarray, step: float) -> np.ndarray:
    S = np.tile(x0, (len(x0) + 1, 1))
    for i in range(len(x0)):
        S[i + 1, i] += step if x0[i] + step <= 1.0 else -step
    return S


def _nelder_mead(ev: Evaluator, dim: int, rng: np.random.Generator, opts: SearchOptions) -> None:
    n0 = max(2, round(opts.design_fraction * ev.budget))
    design = []
    while ev.n_sims < n0:
        u = rng.uniform(size=dim)
        design.append((ev(u), u))
    starts = [u for _r, u in sorted(design, key=lambda ru: ru[0])]
    bounds = [(0.0, 1.0)] * dim
    while True:
        x0 = starts.pop(0) if starts else rng.uniform(size=dim)
        minimize(ev, x0, method="Nelder-Mead", bounds=bounds,
                 options={"initial_simplex": _simplex(x0, opts.simplex_step), "maxfev": 10 * ev.budget,
                          "xatol": 1e-4, "fatol": 1e-9, "adaptive": True})


def _de(ev: Evaluator, dim: int, rng: np.random.Generator, opts: SearchOptions) -> None:
    while True:  # restart with a fresh population if scipy declares convergence before the budget is spent
        differential_evolution(ev, [(0.0, 1.0)] * dim, popsize=opts.de_popsize, maxiter=10 * ev.budget, tol=0.0,
                               atol=0.0, init="latinhypercube", polish=False, seed=rng)


def _cma_es(ev: Evaluator, dim: int, rng: np.random.Generator, opts: SearchOptions) -> None:
    """CMA-ES (the ``cma`` library) on the unit cube, restarted from a fresh uniform mean until the budget is
    spent; its seed comes from ``rng`` (so a task stays a pure function of its seed)."""
    import cma  # optional at import time: only this method needs it

    while True:
        x0 = rng.uniform(size=dim)
        es = cma.CMAEvolutionStrategy(x0, opts.cma_sigma0, {"bounds": [0.0, 1.0], "seed": int(rng.integers(1, 2**31)),
                                                             "verbose": -9, "popsize": opts.cma_popsize or None,
                                                             "maxfevals": 10 * ev.budget})
        while not es.stop():
            xs = es.ask()
            es.tell(xs, [ev(x) for x in xs])


METHODS = {"random": _random, "nelder-mead": _nelder_mead, "de": _de, "cma-es": _cma_es}


def run_search(method: str, measure, accept, dim: int, budget: int, rng: np.random.Generator,
               opts: SearchOptions = OPTIONS) -> SearchOutcome:
    """Run ``method`` until the budget is spent or a violation is accepted."""
    ev = Evaluator(measure, accept, budget, opts)
    try:
        METHODS[method](ev, dim, rng, opts)
    except _Stop:
        pass
    return ev.outcome(method)
