"""A search that starts where a trapping class lives: initial positions drawn near the class's critical point.

Near lambda_c uniform starts rarely fail: the basin of a trapping class (:mod:`proofs_numeric.equilibria.trapping`)
is a small part of the box. A class is a constrained critical point X* (N x 2, gradient points, up to a rigid
motion) of the saturated edges' potential; :meth:`ClassSeed.at` carries it to the target lambda by Newton
continuation (:func:`proofs_numeric.equilibria.critical.follow`: no simulation) and checks the class's sign and
range conditions there. A candidate start (:func:`class_starts`) is that configuration

* scaled by c (mu_ij -> c mu_ij; c is a search variable: every start has s = 1, d = d_nom, so the positions
  move while s travels to its bounds, and the scale from which the run lands on the trap is not c = 1),
* turned by a uniform angle, moved to a uniform point of the box that keeps every agent inside,
* perturbed by a Gaussian of ``jitter`` x (box half-width) per coordinate, headings uniform,

then mapped back to positions p (grad J(p_i) = X_i, Newton per agent) and to the unit cube of the claim's
sampling space, so a hit is a start of the claim's own domain. :func:`class_search` runs generations of
``population`` such starts: the first draws c uniformly in [scale_lo, scale_hi]; later ones draw c and the
jitter around the elite (cross-entropy on the two numbers) and perturb the best starts seen in the unit cube
(a share ``refine``). The score is the distance of the state at T to the class in the reduced coordinates
(``score`` "distance", :class:`ClassSearch`) or log10 max|e|(T) as in :mod:`.targeted` ("error"). Every
simulation counts; the first hit (a start the problem's trap rule calls trapped and whose replay at tight
tolerances confirms it, :class:`~.targeted.FirstHit`) ends the search. Newton continuations cost no simulation;
building a class from a witness (:func:`discover_classes`) costs the simulations that found the witness plus
one reference run, and they are counted there.

What limits it (measured, ``benchmarks/bench_class_search.py``): near the end of a class (N = 4: ln(3)/4) its
e* is small and s approaches its bound at a rate ~ |e*|/2, so most starts that land on the trap are still
falling by more than the rule's plateau tolerance on [T, 30 T] and stay *undecided*; the rule is not loosened.
The same holds for uniform starts: at N = 4, lambda = 0.2720, 87 of 512 uniform starts are trapped on a
300 T window (replays at tight tolerances confirm them; 13 of 64 at 0.2735 still sit at max|e| = 0.0027 at
3000 T) but 84 of those 87 are undecided on the stock 30 T window. The "hit rate below 5 %" seen there is the
rule's, not the failure fraction's (about 17 % up to where e* falls below the rule's margin, 2 conv_tol).
The same at N = 5 near the end of the attracting 3/5/2 class (0.315472): at 0.3145, 26 of 64 uniform starts end near
that class under the long rule (25 undecided, 1 confirmed): its basin does not shrink towards the end.

Where it pays (session 24): N = 7 just below the end (0.474465) of the certified attracting class with 5 edges
up, 7 down, 9 at rest (found by the full thresholds run at 0.449, after its bisection had cleared 0.46605), where
max|e*| (0.016 at 0.468, 0.0088 at 0.471) is well above the rule's margin but uniform starts rarely land in its
basin (long rule: 0.03-0.2 % of uniform starts; 0.8 % of first-generation class-shaped starts are screen-trapped).
With the class given, the search needs a median of 40-150 simulations (530 on one set) to a witness at that
class against random's 170-2048: 2.4x-14x per set of K = 10 seeds, pooled over 20-30 seeds 8-11x median and
3-10x mean at 0.468-0.473 (``docs/results/class_search_bench.md``). The trapped starts of lower lambda do not
carry: the four witnesses of the thresholds run (0.449-0.464) are trapped at 0.466 but not at 0.468. A witness
found near a class can end on a nearby *saddle* class instead (seen: 4 up, 7 down, 10 at rest at 0.471), which
the trap rule alone passes on 300 T; the benchmark therefore judges every replay by the thresholds' class rule (``--confirm class``:
:func:`~.class_confirm.confirm_by_class`). A search that finds its own class and is charged for it:
:func:`proofs_numeric.searches.class_discovery.paid_class_search`.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import sympy as sp
from scipy.optimize import root

from analysis.field import get_field
from flexflock_base.errors import InvalidArgument
from proofs_numeric.equilibria.critical import TrapProblem, conditions, follow, gauge, positions
from proofs_numeric.equilibria.trapping import asymptotic_state, classify
from proofs_numeric.searches.targeted import FirstHit, SearchResult, uniform_search

__all__ = ["ClassSearch", "ClassSeed", "Discovery", "class_sampler", "class_search", "class_starts", "discover_classes",
           "witness_classes"]


@dataclass(frozen=True)
class ClassSeed:
    """One trapping class as the search uses it: its problem (edges, modes, potential) and a critical point.

    Attributes
    ----------
    id : str
    problem : TrapProblem
    lam : float
        The lambda at which ``X`` solves the class.
    X : tuple of (x, y)
        Gradient points of the critical point, shape (N, 2) as nested tuples (any rigid motion).
    """

    id: str
    problem: TrapProblem
    lam: float
    X: tuple

    @classmethod
    def from_ledger(cls, entry: dict) -> ClassSeed:
        """The class of a ledger ``"trapping_classes"`` entry (its critical point and active bounds)."""
        try:
            n = int(entry["n"])
            groups = entry["active_bounds"]
            modes = {(int(i), int(j)): m for name, m in (("upper", 1), ("lower", -1), ("rest", 0))
                     for i, j in groups.get(name, [])}
            X = tuple(tuple(float(v) for v in p) for p in entry["critical_point_X"])
            lam = float(entry["lambda"])
        except (KeyError, TypeError, ValueError) as exc:
            raise InvalidArgument(f"trapping class {entry.get('id')!r}: malformed entry ({exc})") from None
        edges = tuple(sorted(modes))
        if len(X) != n:
            raise InvalidArgument(f"trapping class {entry.get('id')!r}: {len(X)} points for n = {n}")
        return cls(str(entry["id"]), TrapProblem(n, edges, tuple(modes[e] for e in edges), str(entry["potential"])),
                   lam, X)

    @property
    def n(self) -> int:
        return self.problem.n

    def at(self, lam: float) -> np.ndarray | None:
        """X (N, 2) of the class's critical point at ``lam`` (continuation; None where the class does not
        exist there: Newton loses the branch or a sign or range condition fails)."""
        u = follow(self.problem, gauge(np.asarray(self.X, float)), self.lam, float(lam))
        if u is None or not conditions(self.problem, u, float(lam))[0]:
            return None
        return positions(u, self.n)


@dataclass(frozen=True)
class Discovery:
    """Classes found by :func:`discover_classes`, what they cost, the witnesses' lambda."""

    classes: tuple
    simulations: int
    lam: float
    notes: tuple = ()


def witness_classes(problem, lam: float, u, *, horizon_factor: float = 30.0) -> tuple[list, int, list]:
    """(classes, simulations, notes) of one witness u at ``lam``: one reference run on [0, horizon_factor T]
    whose end is classified (:func:`proofs_numeric.equilibria.trapping.classify`: Newton polish, no
    simulation)."""
    from flexflock_ref import simulate

    sc = problem.batch.scenario(u, lam)
    tr = simulate(sc.with_overrides(t_end=horizon_factor * problem.T, samples=round(10 * horizon_factor) + 1))
    desc = problem.describe()
    # r matters only for the barrier potentials; the static problem has none (the extraction's default then)
    params = {"lam": lam, "d_nom": sc.d_nom, "r": sc.r if sc.r is not None else 10.0, "field": problem.field,
              "potential": desc["potential"], "graph": desc["graph"]}
    st = asymptotic_state(tr, params, {"claim": desc["claim"], "artifact": "discovery"})
    if st is None:
        return [], 1, ["a witness's reference run ends converged"]
    classes, notes = classify([st])
    return [ClassSeed(c.id, c.problem, c.lam, tuple(map(tuple, positions(c.u, c.problem.n)))) for c in classes], 1, notes


def discover_classes(problem, lam: float, rng: np.random.Generator, *, budget: int, witnesses: int = 2,
                     alive_at: float | None = None, horizon_factor: float = 30.0) -> Discovery:
    """Classes from uniform starts at ``lam`` (where failures are common, e.g. below the band): uniform
    search to a replayed witness (:func:`~.targeted.uniform_search`) and its classes (:func:`witness_classes`),
    repeated until ``witnesses`` witnesses or a class alive at ``alive_at`` (when given) or the budget.
    ``simulations`` counts every screened start, replay and reference run."""
    found: list = []
    notes: list = []
    sims = 0
    for _ in range(witnesses):
        if sims >= budget:
            break
        out = uniform_search(problem, lam, rng, budget - sims)
        sims += out.n_sims + out.n_replays
        if out.witness_u is None:
            break
        got, n_ref, more = witness_classes(problem, lam, out.witness_u, horizon_factor=horizon_factor)
        sims += n_ref
        found.extend(got)
        notes.extend(more)
        if alive_at is not None and any(c.at(alive_at) is not None for c in found):
            break
    return Discovery(tuple(found), sims, lam, tuple(notes))


@dataclass(frozen=True)
class ClassSearch:
    """Settings of :func:`class_search` (module docstring).

    Attributes
    ----------
    budget, population, elite : int
        Simulations in all, per generation, and the best starts the next generation is drawn around.
    scale_lo, scale_hi : float
        Range of the scale c of the first generation.
    jitter : float
        Initial perturbation, a fraction of the box's half-width per coordinate.
    spread_min : float
        Smallest spread of c and of the jitter's logarithm in later generations.
    max_replays : int
        Candidates replayed at tight tolerances before the search gives up on replays.
    score : str
        "error": log10 max|e|(T) (the problem's score); "distance": minus the distance of the state at T to the
        class in the reduced coordinates, max_ij |mu_ij - mu*_ij| / d_nom + max over saturated edges of
        (1 - mode tanh((d - d_nom)/2)) (ln s / lambda short of its bound): the slow variable of a trap near its
        end is s, and a run that reaches the trap with s still far from its bound is undecided on 30 T.
    refine : float
        Share of each later generation drawn as Gaussian perturbations (``sigma_u`` in the unit cube) of the
        best starts seen (the rest from the scale and jitter distribution).
    sigma_u : float
    adapt : bool
        False: every generation is drawn like the first (no cross-entropy on scale and jitter).
    """

    budget: int = 48
    population: int = 8
    elite: int = 3
    scale_lo: float = 0.7
    scale_hi: float = 1.5
    jitter: float = 0.01
    spread_min: float = 0.03
    max_replays: int = 6
    score: str = "distance"
    adapt: bool = True
    refine: float = 0.5
    sigma_u: float = 0.01

    def __post_init__(self):
        if not (self.budget >= self.population >= self.elite >= 1 and 0 < self.scale_lo <= self.scale_hi
                and self.jitter >= 0 and self.spread_min > 0 and self.score in ("error", "distance")
                and 0 <= self.refine <= 1 and self.sigma_u > 0):
            raise InvalidArgument(f"ClassSearch: bad settings {self}")


@lru_cache(maxsize=8)
def _gradient(field_name: str):
    f = get_field(field_name)
    g = sp.lambdify(f.symbols, list(f.grad), "numpy")
    h = sp.lambdify(f.symbols, [list(r) for r in sp.Matrix(f.grad).jacobian(f.symbols).tolist()], "numpy")
    return (lambda p: np.asarray(g(*p), float)), (lambda p: np.asarray(h(*p), float).reshape(2, 2))


def _invert(field_name: str, X: np.ndarray, p0: np.ndarray) -> np.ndarray | None:
    """Positions p (N, 2) with grad J(p_i) = X_i (Newton per agent from p0), None where one fails."""
    g, h = _gradient(field_name)
    out = np.empty_like(X)
    for i, (x, q) in enumerate(zip(X, p0)):
        sol = root(lambda p, x=x: g(p) - x, q, jac=h, method="hybr")  # x bound: this iteration's target
        if not sol.success or np.max(np.abs(g(sol.x) - x)) > 1e-9 * max(1.0, float(np.max(np.abs(x)))):
            return None
        out[i] = sol.x
    return out


def class_starts(X: np.ndarray, field_name: str, box, theta_range, rng: np.random.Generator, scales, jitters,
                 *, tries: int = 20) -> np.ndarray:
    """Unit-cube points (K, 3N) of starts near the configuration X (N, 2) of gradient points (module docstring),
    one per (scale, jitter) pair; a draw that leaves the box is redrawn (``tries`` times, then clipped)."""
    (xlo, xhi), (ylo, yhi) = box
    lo, hi = np.array([xlo, ylo]), np.array([xhi, yhi])
    half = 0.5 * (hi - lo)
    n = len(X)
    g, _h = _gradient(field_name)
    centre_X = np.asarray(X, float) - np.mean(X, axis=0)
    out = []
    for c, jit in zip(scales, jitters):
        for _ in range(tries):
            a = rng.uniform(0, 2 * math.pi)
            R = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
            p_mid = rng.uniform(lo, hi)
            Xc = g(p_mid) + c * centre_X @ R.T          # the rigid motion acts on gradient points
            p = _invert(field_name, Xc, np.tile(p_mid, (n, 1)))
            if p is None:
                continue
            p = p + jit * half * rng.standard_normal(p.shape)
            if np.all(p >= lo) and np.all(p <= hi):
                break
        p = np.clip(p if p is not None else np.tile(p_mid, (n, 1)), lo, hi)
        th = rng.uniform(*theta_range, size=n)
        out.append(np.concatenate([(p[:, 0] - xlo) / (xhi - xlo), (p[:, 1] - ylo) / (yhi - ylo),
                                   (th - theta_range[0]) / (theta_range[1] - theta_range[0])]))
    return np.clip(np.asarray(out), 0.0, 1.0)


@dataclass
class _Population:
    """(scale, log jitter) of every start seen, with its score: the cross-entropy state of the two numbers."""

    params: list = field(default_factory=list)
    scores: list = field(default_factory=list)

    def draw(self, ce: ClassSearch, rng: np.random.Generator, k: int) -> np.ndarray:
        if not self.params or not ce.adapt:
            return np.column_stack([rng.uniform(ce.scale_lo, ce.scale_hi, k), np.full(k, math.log(max(ce.jitter, 1e-9)))])
        best = np.asarray(self.params)[np.argsort(-np.asarray(self.scores))[:ce.elite]]
        spread = np.maximum(best.std(axis=0), ce.spread_min)
        picks = best[rng.integers(len(best), size=k)]
        P = picks + spread * rng.standard_normal((k, 2))
        P[:, 0] = np.clip(P[:, 0], 0.5 * ce.scale_lo, 2.0 * ce.scale_hi)
        P[:, 1] = np.minimum(P[:, 1], math.log(0.5))
        return P


def class_search(problem, lam: float, classes, rng: np.random.Generator, ce: ClassSearch = ClassSearch(), *,
                 replay=None) -> SearchResult:
    """Starts near the classes that exist at ``lam`` until a replayed witness or the budget (module docstring).

    ``problem``: a :class:`~.problems.StaticProblem` (its ``batch.space`` gives the box, field and heading range);
    ``classes``: :class:`ClassSeed` of the problem's N. Without a class alive at ``lam`` the search spends its
    budget on uniform starts (the same as :func:`~.targeted.uniform_search`)."""
    replay = replay or (lambda u: problem.replay(lam, u))
    hits = FirstHit(problem, lam, replay, ce.max_replays)
    alive = [(c, X) for c, X in ((c, c.at(lam)) for c in classes if c.n == problem.n) if X is not None]
    configs = [X for _c, X in alive]
    pop = _Population()
    seen_u, seen_w = [], []
    while hits.n_sims < ce.budget and hits.found is None:
        k = min(ce.population, ce.budget - hits.n_sims)
        if not configs:      # the same draws as uniform_search(batch=population): no advantage without a class
            hits(rng.uniform(size=(k, problem.dim)))
            continue
        space = problem.batch.space
        var = space.variants[0]
        P = pop.draw(ce, rng, k)
        which = rng.integers(len(configs), size=k)
        U = np.vstack([class_starts(configs[w], var.field, var.box, space.theta_range, rng, [p[0]], [math.exp(p[1])])
                       for w, p in zip(which, P)])
        n_ref = round(ce.refine * k) if (pop.scores and ce.adapt) else 0
        if n_ref:            # perturb the best starts seen (keeping their class: the labelling is the class's)
            best = np.argsort(-np.asarray(pop.scores))[:ce.elite]
            picks = best[rng.integers(len(best), size=n_ref)]
            U[:n_ref] = np.clip(np.asarray(seen_u)[picks] + ce.sigma_u * rng.standard_normal((n_ref, problem.dim)), 0, 1)
            which[:n_ref] = np.asarray(seen_w)[picks]
        if ce.score == "distance":
            hits.evaluate = lambda X, w=which: _distance_scores(problem, lam, alive, w, X)
        scores = hits(U)
        pop.params.extend(P.tolist())
        pop.scores.extend(np.nan_to_num(scores, nan=-np.inf).tolist())
        seen_u.extend(U)
        seen_w.extend(which)
    return hits.result()


def _distance_scores(problem, lam: float, alive, which, U) -> tuple[np.ndarray, list]:
    """(minus the distance of each run's state at T to its class (ClassSearch.score), statuses)."""
    _scores, status, Z = problem.evaluate_states(lam, U)
    n = problem.n
    g, _h = _gradient(problem.field)
    d_nom = problem.batch.base.d_nom
    out = np.full(len(U), -np.inf)
    for k, w in enumerate(which):
        cls, Xs = alive[w]
        pr = cls.problem
        X = np.array([g(np.array([Z[i, k], Z[n + i, k]])) for i in range(n)])
        I, J = np.array(pr.edges).T
        mu, mu_s = np.hypot(*(X[I] - X[J]).T), np.hypot(*(Xs[I] - Xs[J]).T)
        d = _class_edge_d(Z[:, k], n, pr.edges, d_nom)
        modes = np.asarray(pr.modes)
        sat = modes != 0
        short = 1.0 - modes[sat] * np.tanh((d[sat] - d_nom) / 2)
        if np.all(np.isfinite(mu)) and np.all(np.isfinite(short)):
            out[k] = -(float(np.max(np.abs(mu - mu_s))) / d_nom + float(np.max(short)))
    return out, status


def _class_edge_d(z: np.ndarray, n: int, edges, d_nom: float) -> np.ndarray:
    """d on the class's ``edges`` of one batch state z: the static layout (3N + M,: x, y, theta, d over the pairs
    of K_N in sorted order) or the switching one (3N + 2M,: then the 0/1 mask over the pairs; an inactive pair's d
    reads d_nom, s = 1, as :meth:`.switching_end_states.SwitchingEnds.split` reads it). Why: ``z[3N:]`` is 2M
    entries in the switching layout, and indexing it with the class's edge mask raised IndexError."""
    m = n * (n - 1) // 2
    col = {e: k for k, e in enumerate(itertools.combinations(range(n), 2))}
    ks = np.array([col[tuple(sorted(e))] for e in edges], dtype=np.int64)
    d = np.asarray(z, float)[3 * n + ks]
    if z.shape[0] == 3 * n + 2 * m:
        d = np.where(np.asarray(z, float)[3 * n + m + ks] > 0.5, d, d_nom)
    return d


def class_sampler(problem, lam: float, classes, *, scale_lo: float = 0.7, scale_hi: float = 1.5,
                  jitter: float = 0.01):
    """``fresh(rng, k) -> (k, dim)`` unit-cube starts shaped like the classes alive at ``lam`` (scale uniform in
    [scale_lo, scale_hi], :func:`class_starts`; a class drawn uniformly per start), or None when none is alive
    (the caller then draws uniform starts). For :func:`proofs_numeric.searches.splitting.splitting_search`."""
    configs = [X for X in (c.at(lam) for c in classes if c.n == problem.n) if X is not None]
    if not configs:
        return None
    space = problem.batch.space
    var = space.variants[0]

    def fresh(rng: np.random.Generator, k: int) -> np.ndarray:
        which = rng.integers(len(configs), size=k)
        return np.vstack([class_starts(configs[w], var.field, var.box, space.theta_range, rng,
                                       [rng.uniform(scale_lo, scale_hi)], [jitter]) for w in which])
    return fresh
