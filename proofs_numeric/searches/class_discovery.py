"""A class-seeded search that pays for its own class: find it by screening, carry it to the target, seed there.

:func:`~.class_seeded.class_search` needs a trapping class alive at the target lambda; the thresholds run has one
only after its bisection found a witness of it. :func:`paid_class_search` finds its own and is charged for it:

1. **discovery** (:func:`discover_alive`): uniform starts at ``lam_discover`` (a lower lambda, where failures are
   more common, or the target itself) are screened in batches (the problem's batched trap rule, no replay); the
   end states of the runs that did not converge are polished into classes (:func:`.undecided.discover`: Newton,
   arb certificate, continuation to the class's end; no simulation);
2. **continuation**: every class found is carried to the target lambda by Newton continuation
   (:meth:`.undecided.KnownClass.at`) and kept only if its member there is certified in arb, attracting for the
   holonomic linearisation and its certified max|e*| is at least conv_tol
   (:func:`.class_confirm.attracting_alive`: the conditions under which the thresholds' class rule can confirm a
   witness on it); discovery stops at the first batch after which one is kept, or at its budget;
3. **seeding**: :func:`~.class_seeded.class_search` at the target with the kept classes and the rest of the budget.

Every simulation is charged: the screened starts of the discovery (one each) plus the search's screened starts
and replays. Newton, continuation and certificates cost no simulation (their CPU is the caller's to measure).

Where it does not pay (measured, ``docs/results/class_search_bench.md``): a class whose basin is as rare below the
target as at it. N = 7, the 5/7/9 class (ends 0.474465): 64 of 64 uniform starts converge at each of 0.435, 0.445,
0.449, 0.455; the classes found where failures are common (0.37-0.42) end below 0.44; at 0.462-0.473, 0 to 3 of
512 screen ends lie at the class (0-0.6 %), about random's confirmed hit rate (0.14 % at 0.468, session 25). The discovery
then costs about what random's first hit costs, and the class search's own 20-350 simulations come on top. N = 5
at 0.3148 the other way round: the 3/5/2 class is found in the first 16 starts, but near its end the class-shaped
starts are mostly undecided on the screen (not replayed), so the search after it is slow.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from flexflock_base.settings import Validated, at_least, checked
from proofs_numeric.searches.class_confirm import attracting_alive
from proofs_numeric.searches.class_seeded import ClassSearch, class_search
from proofs_numeric.searches.targeted import SearchResult
from proofs_numeric.searches.undecided import UndecidedRule, classify_runs, discover

__all__ = ["CLASS_SEARCH", "DISCOVERY", "Discovered", "Discovery", "PaidSearch", "discover_alive", "paid_class_search"]


@dataclass(frozen=True)
class Discovery(Validated):
    """Settings of :func:`discover_alive`.

    Attributes
    ----------
    budget : int
        Screened starts at most spent on the discovery.
    batch : int
        Uniform starts screened per batch (the check for a kept class runs after each).
    polish : int
        Unmatched non-converged end states polished into classes per batch (screen-trapped first, then
        undecided, best score first).
    """

    budget: int = checked(256, at_least(1))
    batch: int = checked(16, at_least(1))
    polish: int = checked(4, at_least(0))


@dataclass(frozen=True)
class Discovered:
    """The outcome of :func:`discover_alive`.

    Attributes
    ----------
    alive : tuple of KnownClass
        Classes certified, attracting and above conv_tol at the target.
    known : tuple of KnownClass
        Every class polished (alive at the target or not).
    simulations : int
        Screened starts spent.
    lam_discover, lam : float
    polished : int
        End states polished.
    """

    alive: tuple
    known: tuple
    simulations: int
    lam_discover: float
    lam: float
    polished: int


#: the default settings (module-level singletons: frozen)
DISCOVERY = Discovery()
CLASS_SEARCH = ClassSearch()


def discover_alive(problem, lam_discover: float, lam: float, rng: np.random.Generator,
                   settings: Discovery = DISCOVERY) -> Discovered:
    """Classes alive at ``lam`` from uniform starts screened at ``lam_discover`` (module docstring, steps 1-2).

    ``problem``: a :class:`~.problems.StaticProblem` (``evaluate_ends``: the screen's end states (nz, K))."""
    n, fld, d_nom = problem.n, problem.field, problem.batch.base.d_nom
    conv_tol = problem.rule.conv_tol
    known: list = []
    sims = polished = 0
    alive: list = []
    while sims < settings.budget and not alive:
        U = rng.uniform(size=(min(settings.batch, settings.budget - sims), problem.dim))
        scores, status, _ZT, ends = problem.evaluate_ends(lam_discover, U)
        sims += len(U)
        order = np.argsort(-np.nan_to_num(scores, nan=-np.inf))
        cand = [k for st in ("trapped", "undecided") for k in order if status[k] == st
                and np.all(np.isfinite(ends[:, k]))]
        done = 0
        for k in cand:
            if done >= settings.polish:
                break
            z = ends[:, k][:, None]
            if known and classify_runs(z, n, fld, lam_discover, d_nom, known, UndecidedRule())[0] is not None:
                continue     # at a class already polished: Newton would find it again
            known.extend(discover(z, n, fld, lam_discover, d_nom, known))
            done += 1
        polished += done
        if done:
            alive = attracting_alive(known, n, lam, conv_tol)
    return Discovered(tuple(alive), tuple(known), sims, float(lam_discover), float(lam), polished)


@dataclass(frozen=True)
class PaidSearch:
    """:func:`paid_class_search`'s outcome: the discovery and the class search after it.

    ``search`` is None when the discovery kept no class (its whole cost is then ``discovery.simulations``)."""

    discovery: Discovered
    search: SearchResult | None

    @property
    def simulations(self) -> int:
        """Every simulation: the discovery's screened starts, the search's screened starts and replays."""
        s = self.search
        return self.discovery.simulations + (0 if s is None else s.n_sims + s.n_replays)

    @property
    def sims_to_hit(self) -> int | None:
        """Simulations up to and including the first hit (discovery + the search's starts to it + its replays)."""
        s = self.search
        if s is None or s.sims_to_hit is None:
            return None
        return self.discovery.simulations + s.sims_to_hit + s.n_replays


def paid_class_search(problem, lam: float, rng: np.random.Generator, ce: ClassSearch = CLASS_SEARCH, *,
                      lam_discover: float, discovery: Discovery = DISCOVERY, replay=None) -> PaidSearch:
    """Discover a class at ``lam_discover``, keep those alive at ``lam``, search near them at ``lam`` (module
    docstring); ``ce.budget`` caps the whole: the search gets what the discovery left (at least one
    population), ``discovery.budget`` is capped by ``ce.budget`` too."""
    disc = discover_alive(problem, lam_discover, lam, rng,
                          replace(discovery, budget=min(discovery.budget, ce.budget)))
    if not disc.alive or disc.simulations >= ce.budget:
        return PaidSearch(disc, None)
    # per class the member that exists at lam (a family's members differ in where their free agents sit)
    seeds = [next((s for s in (kc.seed, *kc.members) if s.at(lam) is not None), kc.seed) for kc in disc.alive]
    rest = replace(ce, budget=max(ce.budget - disc.simulations, ce.population))
    return PaidSearch(disc, class_search(problem, lam, seeds, rng, rest, replay=replay))
