"""An interval of a robot's log that spans dropped messages: k periods whose inner stamps were not logged.

The robot stepped its map k times, with k unknown period lengths summing to the interval. Given the
sample before and after, the k - 1 inner stamps are solved for (least squares on the landing point,
positions / L, headings / pi and d / d_nom where the trace has d), from one start per ordering of unequal
periods (:func:`_starts`), the best fit kept. An exact
fit says the map reproduces the interval with *some* split; the split is determined because the k - 1
unknowns are far fewer than the 3N observed coordinates (:func:`identifiable`). The fitted landing point
is then compared with the trace like every other step (at ``replay_tol``).
"""
from __future__ import annotations

import itertools

import numpy as np

from .compare import wrap_angle
from .stepping import advance
from .view import ScenarioView

#: a non-finite landing point (a blown-up mistaken map) counts as this far off, per coordinate
_FAR = 1e6


def identifiable(periods: int, n: int, max_periods: int) -> bool:
    """The inner stamps of an interval of ``periods`` periods are solved for (else it is left unchecked):
    at most ``max_periods`` periods, and the k - 1 unknowns at most half the 3N observed coordinates."""
    return 2 <= periods <= max_periods and 2 * (periods - 1) <= 3 * n


def run_periods(view: ScenarioView, mutation: str, scheme: str, lengths, per_period: int, x, y, th, d, active):
    """The map stepped over consecutive periods of the given ``lengths``, ``per_period`` equal steps each.

    Returns (x, y, th, d, active) or None (the mistake cannot show for this model)."""
    out = (x, y, th, d, active)
    for j, h in enumerate(lengths):
        out = advance(view, mutation, scheme, float(h) / per_period, *out, per_period, reevaluate_first=j > 0)
        if out is None:
            return None
    return out


def solve_split(view: ScenarioView, mutation: str, scheme: str, span: float, periods: int, per_period: int,
                start: tuple, target: tuple):
    """The landing point of ``periods`` periods over ``span`` whose split best reproduces ``target``.

    Parameters
    ----------
    start : (x, y, th, d, active)
        The state at the interval's start (pair layout).
    target : (x, y, th, d or None)
        The trace's sample at its end (d None: not observed).

    Returns
    -------
    ((x, y, th, d, active), lengths (periods,)) or None when the mistake cannot show.
    """
    from scipy.optimize import least_squares  # only when a log has drops

    L, dn = view.length_scale, float(view.params[0])
    tx, ty, tth, td = target

    def lengths(c):
        return span * np.diff(np.concatenate([[0.0], np.sort(np.clip(c, 0.0, 1.0)), [1.0]]))

    def land(c):
        return run_periods(view, mutation, scheme, lengths(c), per_period, *start)

    def residual(c):
        out = land(c)
        x, y, th, d, _ = out
        parts = [(x - tx) / L, (y - ty) / L, wrap_angle(th - tth) / np.pi]
        if td is not None:
            parts.append(np.where(np.isnan(td), 0.0, d - td) / dn)
        r = np.concatenate(parts)
        return np.where(np.isfinite(r), r, _FAR)

    if land(np.arange(1, periods) / periods) is None:
        return None
    best = None
    with np.errstate(all="ignore"):
        for c0 in _starts(periods):
            # the landing point is weakly sensitive to the split (~ f' f per unit of period): stop on the step
            # size only, not on a small gradient or cost, which come long before the fit is at rounding level
            sol = least_squares(residual, c0, bounds=(0.0, 1.0), method="trf", x_scale="jac", xtol=1e-15,
                                ftol=None, gtol=None, max_nfev=60 * periods)
            if best is None or sol.cost < best.cost:
                best = sol
    return land(best.x), lengths(best.x)


def _starts(periods: int) -> list:
    """Starting splits, one per ordering of unequal periods. To leading order the landing point is symmetric
    in the period lengths (Euler over two periods a, b: z + (a + b) f + a b f' f), so each ordering is its own
    basin and the equal split is a saddle; the higher-order terms tell the orderings apart."""
    base = np.linspace(0.85, 1.15, periods)
    out = []
    for perm in sorted(set(itertools.permutations(range(periods)))):
        h = base[list(perm)]
        out.append(np.cumsum(h)[:-1] / h.sum())
    return out
