"""Step-size advice: the largest dt at which a scheme stays within a distance of the continuous reference.

For a scenario and a scheme, the reference's fixed-step trajectory from the scenario's initial state is
compared with the continuous reference (CVODES, the checker's reference tolerances) at ``points``
evenly spaced times over the horizon; its *distance* is the largest error over those times and all
quantities, each in units of its scale (L for positions, pi for headings, d_nom for d). Candidate
steps are h0 m (m dividing points - 1) and h0 / m (h0 = horizon / (points - 1)), so every comparison
time is a step time. The search assumes the distance grows with dt (bisection over the candidates)
and then checks the next smaller candidate too; the answer is a measurement at the compared times
and candidates, not a bound.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flexflock_base.errors import InvalidArgument
from flexflock_base.settings import settings_type

from .compare import Samples, first_divergence, reference_at
from .report import CheckOptions
from .schemes import get_scheme
from .stepping import reference_rollout
from .view import ScenarioView


@settings_type("advice")
@dataclass(frozen=True)
class AdviceOptions:
    """Named choices of the advice search.

    Attributes
    ----------
    points : int
        Comparison times over the horizon (points - 1 should have many divisors).
    divisors : tuple of int
        Finer candidates h0 / m for these m (roughly geometric: the bisection needs few of them).
    max_steps : int
        Budget: candidates needing more steps over the horizon are not tried.
    """

    points: int = 1001
    divisors: tuple = (2, 3, 4, 5, 6, 8, 10, 12, 15, 20, 25, 30, 40, 50, 60, 80, 100, 120, 150, 200, 250, 300,
                       400, 500, 600, 800, 1000)
    max_steps: int = 400_000


ADVICE = AdviceOptions()


@dataclass(frozen=True)
class DtAdvice:
    """The advice for one scheme (``dt`` None: no candidate met the tolerance within the budget)."""

    scheme: str
    tolerance: float
    horizon: float
    points: int
    dt: float | None
    distance: float
    coarser_dt: float | None
    coarser_distance: float
    tried: tuple          #: ((dt, distance), ...) in the order measured
    max_steps: int = ADVICE.max_steps

    def line(self) -> str:
        where = f"over [0, {self.horizon:g}] at {self.points} times"
        if self.dt is None:
            finest = min(d for d, _ in self.tried)
            return (f"{self.scheme}: no tried dt keeps the distance from the continuous reference within "
                    f"{self.tolerance:g} {where} (finest tried {finest:.6g}: {self.distance:.3g}; finer steps "
                    f"exceed the budget of {self.max_steps} steps over the horizon)")
        tail = "" if self.coarser_dt is None else (f"; the next larger candidate dt = {self.coarser_dt:.6g} gives "
                                                   f"{self.coarser_distance:.3g}")
        return (f"{self.scheme}: largest dt = {self.dt:.6g} keeps the distance from the continuous reference "
                f"within {self.tolerance:g} ({self.distance:.3g}) {where}{tail}; {len(self.tried)} step sizes tried")

    def to_json(self) -> dict:
        return {"scheme": self.scheme, "tolerance": self.tolerance, "horizon": self.horizon, "points": self.points,
                "dt": self.dt, "distance": self.distance, "coarser_dt": self.coarser_dt,
                "coarser_distance": self.coarser_distance, "tried": [list(p) for p in self.tried]}


def _candidates(intervals: int, settings: AdviceOptions) -> list[tuple[int, int]]:
    """(steps per comparison interval ``m``, comparison intervals per step ``q``), coarsest first."""
    coarse = [(1, q) for q in range(intervals, 0, -1) if intervals % q == 0]  # dt = h0 q
    fine = [(m, 1) for m in settings.divisors]                                 # dt = h0 / m
    return [c for c in coarse + fine if intervals * c[0] // c[1] <= settings.max_steps]


def advise_dt(view: ScenarioView, scheme: str, tolerance: float, horizon: float | None = None,
              tol: CheckOptions | None = None, settings: AdviceOptions = ADVICE) -> DtAdvice:
    """The largest candidate dt whose reference map stays within ``tolerance`` of the continuous reference."""
    get_scheme(scheme)
    if not (tolerance > 0 and math.isfinite(tolerance)):
        raise InvalidArgument(f"--advise-dt needs a positive distance, got {tolerance!r}")
    tol = tol or CheckOptions()
    H = float(view.t_end if horizon is None else horizon)
    intervals = settings.points - 1
    t = np.linspace(0.0, H, settings.points)
    ref = reference_at(view, t, tol)
    cont = Samples(ref.t, ref.x, ref.y, ref.theta, ref.d)
    h0 = H / intervals
    cands = _candidates(intervals, settings)
    seen: dict[int, float] = {}

    def distance(k: int) -> float:
        if k not in seen:
            m, q = cands[k]
            count = intervals // q
            ro = reference_rollout(view, scheme, h0 * q / m, m, count)
            rows = np.arange(0, intervals + 1, q)[: len(ref.t)]
            ro_d = ro.d[: len(rows)]
            # d only where both have the edge (a radius graph may switch a step apart)
            found = Samples(t[rows], ro.x[: len(rows)], ro.y[: len(rows)], ro.theta[: len(rows)], ro_d)
            exp = Samples(t[rows], cont.x[rows], cont.y[rows], cont.theta[rows],
                          np.where(np.isfinite(ro_d), cont.d[rows], np.nan))
            _, m_err = first_divergence(view, found, exp, view.pairs, 1.0)
            worst = max(v["ratio"] for v in m_err.values())
            seen[k] = worst if math.isfinite(worst) else math.inf
        return seen[k]

    # bisection for the first (coarsest) candidate that passes, assuming the distance grows with dt
    lo, hi = 0, len(cands) - 1
    while lo < hi:
        mid = (lo + hi) // 2
        if distance(mid) <= tolerance:
            hi = mid
        else:
            lo = mid + 1
    best = lo if distance(lo) <= tolerance else None
    if best is not None and best + 1 < len(cands) and distance(best + 1) > tolerance:
        # not monotone here: take the coarsest candidate whose next finer one passes too
        best = next((k for k in range(best + 1, len(cands)) if distance(k) <= tolerance and
                     (k + 1 >= len(cands) or distance(k + 1) <= tolerance)), None)
    dt_of = (lambda k: h0 * cands[k][1] / cands[k][0])
    tried = tuple((dt_of(k), seen[k]) for k in seen)
    if best is None:
        finest = min(seen, key=lambda k: dt_of(k))
        return DtAdvice(scheme, tolerance, H, settings.points, None, seen[finest], None, math.nan, tried,
                        settings.max_steps)
    coarser = max((k for k in seen if k < best), default=None)  # the nearest larger dt measured
    return DtAdvice(scheme, tolerance, H, settings.points, dt_of(best), distance(best),
                    None if coarser is None else dt_of(coarser),
                    math.nan if coarser is None else distance(coarser), tried, settings.max_steps)
