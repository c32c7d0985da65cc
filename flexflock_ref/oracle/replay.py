"""Fixed-step replay: is a trace the reference's (or a known mistake's) discrete map of a scheme?

From each sample k of the trace the discrete map of the scheme (:mod:`.schemes`, composed from the
generated right-hand side) is applied ``m_k`` times with step ``dt`` (``m_k`` = sample interval / dt,
an integer), and the result is compared with the trace's sample k+1 at floating-point tolerance
(``CheckOptions.replay_tol`` of each quantity's scale). The graph of a step is the simulator's
switching rule (:mod:`.graphpath`) applied at the start of the step, held over the step (as robot
code recomputes its neighbours once per control period). Internal states the trace lacks (d without
``d`` columns) are carried by the replay itself, from the scenario's d(t0); a pair that joins starts
at ``join_d``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flexflock_base.errors import InputError
from flexflock_base.limits import LIMITS

from .compare import Samples, first_divergence, wrap_angle
from .graphpath import Path, has_full_d
from .periods import PeriodStats, period_stats
from .report import CheckOptions, Divergence
from .schemes import replay_function
from .splits import identifiable, run_periods, solve_split
from .stepping import advance
from .trace import Trace
from .view import ScenarioView

#: most steps of a replay over one trace (each candidate mistake replays them too): the simulator's sample bound
MAX_REPLAY_STEPS = LIMITS.max_samples


@dataclass(frozen=True)
class StepGrid:
    """The fixed-step grid behind a trace's samples.

    Attributes
    ----------
    dt : float
        The scheme's step.
    substeps : ndarray (T-1,) int
        Steps of ``dt`` between sample k and k+1.
    detected : bool
        ``dt`` was read off the trace's uniform time grid (not given).
    """

    dt: float
    substeps: np.ndarray
    detected: bool
    #: logged periods: the step of each interval (T-1,) (its length / substeps; None: ``dt`` everywhere)
    step_dt: np.ndarray | None = None
    #: logged periods: their distribution and the intervals spanning dropped messages
    periods: PeriodStats | None = None
    #: logged periods: steps per period (``--dt``: round(nominal period / dt), else 1)
    per_period: int = 1

    @property
    def uniform(self) -> bool:
        return bool(np.all(self.substeps == self.substeps[0]))

    @property
    def constant_dt(self) -> bool:
        """One step size over the whole trace (not a log of jittered periods)."""
        return self.step_dt is None

    def spans(self, k: int) -> int:
        """Nominal periods interval ``k`` spans (1 unless logged periods with a drop)."""
        return 1 if self.periods is None else int(self.periods.periods[k])

    def step_of(self, k: int) -> float:
        return self.dt if self.step_dt is None else float(self.step_dt[k])


def logged_grid(tr: Trace, dt: float | None) -> StepGrid:
    """The grid of a robot's log: each interval one period of the scheme with dt = its length (``dt`` given:
    ``round(nominal / dt)`` equal steps per period); an interval spanning dropped messages is k periods."""
    stats = period_stats(tr.t)
    per = 1 if dt is None else max(1, round(stats.nominal / dt))
    m = stats.periods * per
    if int(np.sum(m)) > MAX_REPLAY_STEPS:
        raise InputError(f"{int(np.sum(m))} steps of dt = {dt!r} over the trace, above the limit of "
                         f"{MAX_REPLAY_STEPS}", source="command line", field="--dt")
    return StepGrid(stats.nominal / per, m, dt is None, np.diff(np.asarray(tr.t, dtype=float)) / m, stats, per)


def step_grid(tr: Trace, dt: float | None, tol: CheckOptions, *, logged: bool = False) -> StepGrid:
    """The step grid of ``tr``: ``dt`` given (every interval a whole number of steps) or detected; with
    ``logged`` the logged periods themselves (:func:`logged_grid`).

    Raises
    ------
    InputError
        A non-uniform grid without ``dt``, or an interval that is not a whole number of steps.
    """
    if logged:
        return logged_grid(tr, dt)
    t = np.asarray(tr.t, dtype=float)
    h = np.diff(t)
    slack = tol.grid_rtol * max(1.0, float(np.max(np.abs(t))))
    if dt is None:
        h0 = float(t[-1] - t[0]) / (len(t) - 1)
        bad = np.abs(h - h0) > slack
        if np.any(bad):
            k = int(np.argmax(bad))
            raise InputError(f"sample times are not uniform (interval {k} is {float(h[k])!r}, the mean is {h0!r}); a "
                             f"fixed-step scheme needs a uniform time grid, or --dt dividing every interval",
                             source=tr.source, field="column t")
        return StepGrid(h0, np.ones(len(h), dtype=int), True)
    with np.errstate(all="ignore"):
        steps = h / dt
    if not np.all(steps <= MAX_REPLAY_STEPS) or float(np.sum(steps)) > MAX_REPLAY_STEPS:
        raise InputError(f"{float(np.sum(steps)):.3g} steps of dt = {dt!r} over the trace, above the limit of "
                         f"{MAX_REPLAY_STEPS}", source="command line", field="--dt")
    m = np.rint(steps).astype(int)
    bad = (m < 1) | (np.abs(h - m * dt) > slack)
    if np.any(bad):
        k = int(np.argmax(bad))
        raise InputError(f"interval {k} ({float(h[k])!r}) is not a whole number of steps dt = {dt!r}", source=tr.source,
                         field="column t")
    return StepGrid(float(dt), m, False)


@dataclass(frozen=True)
class Replay:
    """One candidate's fixed-step replay of a trace.

    Attributes
    ----------
    mutation : str
        "reference" or a name of :data:`.mutations.MUTATIONS`.
    divergence : Divergence or None
        First sample k+1 where the map from sample k misses the trace beyond ``replay_tol`` (sample 0:
        a trace starting at t = 0 is not at the scenario's initial state).
    max_errors : dict
        Per quantity: largest error, its tolerance and their ratio.
    residual : float
        Median one-step miss relative to the step length (positions / L, angles / pi): ranks the
        candidates when none is the trace's map.
    """

    mutation: str
    divergence: Divergence | None
    max_errors: dict
    residual: float
    #: intervals not compared (a gap of too many periods, or after it when the replay carries changing d)
    unchecked: tuple = ()
    #: intervals spanning drops replayed with their inner stamps solved for
    split: int = 0

    @property
    def matches(self) -> bool:
        return self.divergence is None

    @property
    def worst_ratio(self) -> float:
        return max((v["ratio"] for v in self.max_errors.values()), default=0.0)


def replay(view: ScenarioView, tr: Trace, path: Path, grid: StepGrid, scheme: str, mutation: str,
           tol: CheckOptions) -> Replay | None:
    """Apply the (mistaken) discrete map from every sample and compare with the next (None: not applicable).

    Parameters
    ----------
    path : Path
        The trace in the pair layout, with its graph over time (:func:`.graphpath.trace_path`).
    """
    T = tr.n_samples
    full_d = has_full_d(path)
    px, py, pth = tr.x.copy(), tr.y.copy(), tr.theta.copy()
    pd = np.full((T, len(view.pairs)), np.nan)
    pd[0] = path.d[0] if full_d else np.where(path.masks[0], view.d0, np.nan)
    carried = view.d0.copy()
    skip = unchecked_intervals(view, grid, full_d, tol)
    split = 0
    fast = view.graph_kind != "radius" and grid.uniform  # one graph, one step count: one CasADi call
    with np.errstate(all="ignore"):  # a mistaken map may blow up: the comparison then fails
        if fast:
            out = _replay_static(view, tr, path, grid, scheme, mutation, full_d)
            if out is None:
                return None
            px[1:], py[1:], pth[1:], pd[1:] = out
        for k in range(0 if not fast else T - 1, T - 1):
            if full_d:
                d_k = np.where(path.masks[k], path.d[k], np.nan)
            else:  # d carried by the replay; a pair joining at sample k starts at join_d
                if k > 0:
                    carried = np.where(path.masks[k] & ~path.masks[k - 1], view.join_d, carried)
                d_k = carried
            start = (tr.x[k], tr.y[k], tr.theta[k], d_k, path.masks[k])
            span = grid.spans(k)
            if span == 1:
                out = advance(view, mutation, scheme, grid.step_of(k), *start, int(grid.substeps[k]))
            elif k in skip:  # left unchecked: equal periods carry the internal states on
                out = run_periods(view, mutation, scheme, np.full(span, grid.step_of(k) * grid.per_period),
                                  grid.per_period, *start)
            else:
                d_next = np.where(path.masks[k + 1], path.d[k + 1], np.nan) if full_d else None
                solved = solve_split(view, mutation, scheme, float(tr.t[k + 1] - tr.t[k]), span, grid.per_period,
                                     start, (tr.x[k + 1], tr.y[k + 1], tr.theta[k + 1], d_next))
                out = None if solved is None else solved[0]
                split += 1
            if out is None:
                return None
            px[k + 1], py[k + 1], pth[k + 1], dk1, act = out
            carried = dk1
            pd[k + 1] = np.where(act, dk1, np.nan)
    # a trace that starts at t = 0 must start at the scenario's initial state (the map says nothing about it)
    rows = np.array([k + 1 for k in range(T - 1) if k not in skip], dtype=int)
    if float(tr.t[0]) == 0.0:
        px[0], py[0], pth[0] = view.x0, view.y0, view.theta0
        pd[0] = np.where(path.masks[0], view.d0, np.nan)
        rows = np.concatenate([[0], rows])
    d_cols = [view.pairs.index(e) for e in tr.d_edges]
    found = Samples(tr.t, tr.x, tr.y, tr.theta, tr.d)
    expected = Samples(tr.t, px, py, pth, pd[:, d_cols] if tr.d is not None else None)
    div, maxes = first_divergence(view, found, expected, tr.d_edges, tol.replay_tol, rows=rows)
    return Replay(mutation, div, maxes, _median_residual(view, tr, px, py, pth, tol, rows), tuple(sorted(skip)),
                  split)


def unchecked_intervals(view: ScenarioView, grid: StepGrid, full_d: bool, tol: CheckOptions) -> frozenset:
    """Intervals the replay cannot check: a gap of dropped messages whose split is not determined
    (:func:`.splits.identifiable`), and -- when the replay carries d that changes (ASP, no d in the trace) --
    every interval after such a gap, since d is not known there any more."""
    if grid.periods is None:
        return frozenset()
    spans = grid.periods.periods
    gaps = [k for k in range(len(spans)) if spans[k] > 1
            and not identifiable(int(spans[k]), view.n, tol.max_split_periods)]
    if not gaps:
        return frozenset()
    if not full_d and view.model.policy.adaptive:
        return frozenset(range(gaps[0], len(spans)))
    return frozenset(gaps)


def _replay_static(view: ScenarioView, tr: Trace, path: Path, grid: StepGrid, scheme: str, mutation: str,
                   full_d: bool):
    """Predictions for samples 1..T-1 on a static graph (arrays (T-1, N) and (T-1, len(pairs))), or None."""
    T, n = tr.n_samples, view.n
    R = replay_function(view.model, n, view.pairs, mutation, scheme, int(grid.substeps[0]), T - 1, not full_d)
    if R is None:
        return None
    Q = np.concatenate([tr.x[:-1], tr.y[:-1], tr.theta[:-1]], axis=1).T    # (3N, T-1)
    dt = grid.dt if grid.step_dt is None else grid.step_dt[None, :]  # logged periods: one dt per interval
    if full_d:
        Z = np.asarray(R(np.concatenate([Q, path.d[:-1].T]), view.params, dt), dtype=float)
        Qn, Dn = Z[:3 * n], Z[3 * n:]
    else:
        Dn, Qn = (np.asarray(a, dtype=float) for a in R(view.d0, Q, view.params, dt))
    return Qn[:n].T, Qn[n:2 * n].T, Qn[2 * n:].T, Dn.T


def _median_residual(view: ScenarioView, tr: Trace, px, py, pth, tol: CheckOptions, rows=None) -> float:
    """Median over the compared intervals of |predicted - trace| / |trace step| (positions / L, angles / pi)."""
    L = view.length_scale
    step = np.concatenate([np.diff(tr.x, axis=0) / L, np.diff(tr.y, axis=0) / L,
                           wrap_angle(np.diff(tr.theta, axis=0)) / np.pi], axis=1)
    miss = np.concatenate([(px[1:] - tr.x[1:]) / L, (py[1:] - tr.y[1:]) / L,
                           wrap_angle(pth[1:] - tr.theta[1:]) / np.pi], axis=1)
    with np.errstate(all="ignore"):
        r = np.linalg.norm(miss, axis=1) / (np.linalg.norm(step, axis=1) + tol.atol)
    r = np.where(np.isfinite(r), r, math.inf)
    if rows is not None:
        r = r[np.asarray([q - 1 for q in rows if q > 0], dtype=int)]
    return float(np.median(r)) if r.size else math.inf
