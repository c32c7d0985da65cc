"""The decision rules every simulation-based verdict uses, with their named tolerances.

One convergence rule, one drift rule, one replay rule, one settling rule, one trapped-run rule: the trace checks, the Hypothesis
search and the falsification campaigns all call these, so a claim is judged the same way wherever it is
checked.

Convergence (``ConvergenceRule.conv_tol`` = 1e-3, units of mu). A run *has converged* at time T when
max_ij |e_ij(T)| over the edges active at T is below ``conv_tol``. Why 1e-3: it is far above the
integration error of e (rtol 1e-9 keeps e accurate to ~1e-7 in these settings) and far below every
non-convergent |e| seen (the drift witnesses sit at |e| ~ 0.05-1, the feasibility lower bound of the
complete graph below lambda* is of that order), so "supported" means converged to a thousandth of a
length unit (a threshold of 0.05 would count a run stuck at |e| = 0.04 as converged). The threshold never decides a falsification by itself: a run that is not converged at T is
only a *candidate*, and becomes a counterexample only through the drift rule on a longer horizon.

Drift (``DriftRule``). A candidate is *non-convergent* (not merely slow) when, on a window [t0, t_end]:
max|e| stays >= conv_tol and decays by at most ``decay_tol`` (fraction) from t0 to t_end; and the worst
edge's d moves at a steady rate, at least ``fraction`` x tanh(min|e| / 2) (the saturation mechanism: s
pinned at a bound, d' = tanh(e/2)), with the mean rates on the two halves of the window agreeing within
``agree`` (fraction). The trace checks classify a single run on its last third; confirmation reruns on
``ReplayRule.confirm_factor`` x the horizon at ``ReplayRule.tight_factor`` x tighter tolerances and applies
the same rule on [T, confirm_factor T].

Settling (``SettlingRule``): see :func:`settling_time`; the two bands the project has used are the two
readings of the paper's undefined "converges faster" (see :mod:`proofs_numeric.assessment.readings`).

Trapped (``TrapRule``): a run is *trapped* (max|e| bounded away from 0 for ever) rather than slowly
converging. The rule looks at the samples of m(t) = max_ij |e_ij(t)| on a long window
[T, horizon_factor x T] (T: the screening horizon) at ``windows`` + 1 geometrically spaced ends
m_0 = m(T), ..., m_W (t_k = T r^k), split into two halves at m_h (h = W/2). Geometric, not equal, spacing: a
power-law decay to 0 (m ~ c t^-p, the slow convergence seen near lambda_c) is exactly geometric on such ends,
so its bound below is 0 and it is never called trapped; on equally spaced ends its falls shrink faster than
geometrically and the bound came out close to m_W (the N = 5 brackets then moved with the seed). With the net falls D1 = m_0 - m_h and D2 = m_h - m_W of the two halves
and their ratio q = D2 / D1 (0 when D2 <= 0), a run whose fall shrinks at least geometrically from half to half
(q <= q_max < 1) has the limit

    m_inf >= L = m_W - max(D2, 0) q / (1 - q)           (the decay bound)

and it is **trapped** when L >= max(``margin`` x conv_tol, ``settle_fraction`` x m_W), m stays >= conv_tol on the
whole window and falls by at most ``flat_tol`` x m_W over the second half of the window in time,
[(1 + horizon_factor) T / 2, horizon_factor T] (a plateau; on the geometric ends that second half would start at
sqrt(horizon_factor) T, which rejects the slow approach to the weakly attracting trapped states just below the
end of their class, e.g. N = 4 at lambda = 0.2714 with m_inf = 0.0087). Net falls over half
windows, not per-window decrements, and more than the drift rule's two ends of its window: a trapped state's max|e| wanders by a percent or two while its positions
still move (seen at N = 5, lambda = 0.26: 0.1513, 0.1524, 0.1523), which a monotone premise would reject. A run
with m_W < conv_tol is **converged**; anything else (a second-half fall above flat_tol, or L too small: an
exponential decay to 0 has L ~ 0) is **undecided** -- never a witness. The geometric premise is observed on
the window, not proved: a trapped verdict is evidence on a horizon ten times the screening one (thirty at
tight tolerances when it decides a witness, :func:`proofs_numeric.searches.trapped_runs.confirm_trapped`),
not a proof; a metastable state that escapes later than that would pass it.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from flexflock_base.settings import Validated, at_least, checked, greater, interval, settings_type

__all__ = [
    "CONVERGENCE",
    "DRIFT",
    "REPLAY",
    "RULES",
    "SETTLING",
    "TRAP",
    "ConvergenceRule",
    "DriftAssessment",
    "DriftRule",
    "ReplayRule",
    "Rules",
    "SettlingRule",
    "TrapAssessment",
    "TrapRule",
    "assess_drift",
    "assess_trap",
    "final_max_abs_e",
    "max_abs_e_series",
    "settling_time",
]


@dataclass(frozen=True)
class ConvergenceRule:
    """max|e_ij| over the active edges below ``conv_tol`` (units of mu) counts as converged.

    ``sat_tol``: for the repaired (dichotomy) statement, an edge counts as saturated when its s_ij is within
    sat_tol x lambda of a bound (lambda - |ln s| <= sat_tol lambda).
    """

    conv_tol: float = 1e-3
    sat_tol: float = 0.05


@dataclass(frozen=True)
class DriftRule:
    """Non-convergence rather than slow convergence (see the module docstring).

    Attributes
    ----------
    fraction : float
        The worst edge's |d rate| must be at least fraction x tanh(min|e| / 2) on both halves of the window.
    agree : float
        The two half-window rates agree within this fraction of the larger one.
    decay_tol : float
        max|e| may shrink by at most this fraction over the window.
    classify_window : float
        A single run is classified on its last ``classify_window`` fraction of the horizon.
    """

    fraction: float = 0.9
    agree: float = 0.1
    decay_tol: float = 0.1
    classify_window: float = 1.0 / 3.0


@dataclass(frozen=True)
class ReplayRule:
    """How a candidate violation is re-checked before it is called a counterexample.

    Attributes
    ----------
    tight_factor : float
        rtol and atol are divided by this.
    confirm_factor : float
        Convergence claims: horizon multiplier of the confirmation run; comparison claims use 2x.
    compare_factor : float
        Comparison claims: horizon multiplier of the re-check (the final value must be final).
    leave_margin : float
        A located leave / collision counts as a violation by this much at least.
    """

    tight_factor: float = 100.0
    confirm_factor: float = 3.0
    compare_factor: float = 2.0
    leave_margin: float = 1e-12


@dataclass(frozen=True)
class SettlingRule:
    """Settling bands of E(t).

    Attributes
    ----------
    band_dnom2 : float
        Absolute band, as a fraction of d_nom^2 (E has units of mu^2; the paper's yardstick E <= eps^2 d_nom^2).
    band_excursion : float
        Relative band: a fraction of the curve's largest excursion max|E - E(T)| ("2 % settling time").
    """

    band_dnom2: float = 0.005
    band_excursion: float = 0.02


CONVERGENCE = ConvergenceRule()
DRIFT = DriftRule()
REPLAY = ReplayRule()
SETTLING = SettlingRule()


@settings_type("rules")
@dataclass(frozen=True)
class Rules:
    """The four rules together (what a robustness function or a campaign is judged by)."""

    convergence: ConvergenceRule = CONVERGENCE
    drift: DriftRule = DRIFT
    replay: ReplayRule = REPLAY
    settling: SettlingRule = SETTLING


RULES = Rules()


def max_abs_e_series(traj) -> np.ndarray:
    """(T,) max_ij |e_ij(t_k)| over the edges active at t_k (0 where none is active)."""
    a = np.where(traj.active & np.isfinite(traj.e), np.abs(traj.e), -np.inf)
    m = a.max(axis=1) if a.size else np.zeros(len(traj.t))
    return np.where(np.isfinite(m), m, 0.0)


def final_max_abs_e(traj) -> float:
    """max|e_ij| at the last sample over the edges active there."""
    return float(max_abs_e_series(traj)[-1])


@dataclass(frozen=True)
class DriftAssessment:
    """The drift rule applied to a window [t0, t_end] of one run.

    ``status`` is "converged" (max|e(t_end)| < conv_tol), "non_convergent" (bounded away and steady drift)
    or "slow" (anything else).
    """

    status: str
    horizon: float
    window_start: float
    max_abs_e_at_T: float
    max_abs_e_at_end: float
    min_max_abs_e_on_window: float
    worst_edge: list
    d_rate_first_half: float
    d_rate_second_half: float
    tanh_e_over_2_min: float
    s_worst_end: float
    bounded_away: bool
    steady_drift: bool

    def to_dict(self) -> dict:
        return asdict(self)


def assess_drift(traj, t0: float, conv: ConvergenceRule = CONVERGENCE, drift: DriftRule = DRIFT) -> DriftAssessment:
    """Apply the drift rule to the samples of ``traj`` with t >= t0 (the window needs >= 3 samples)."""
    maxe = max_abs_e_series(traj)
    win = traj.t >= t0 - 1e-9 * max(1.0, abs(t0))
    idx = np.flatnonzero(win)
    k0 = int(idx[0])
    mid = int(np.argmin(np.abs(traj.t - 0.5 * (traj.t[k0] + traj.t[-1]))))
    e_T, e_end, e_min = float(maxe[k0]), float(maxe[-1]), float(np.min(maxe[win]))
    last = np.where(traj.active[-1] & np.isfinite(traj.e[-1]), np.abs(traj.e[-1]), -np.inf)
    worst = int(np.argmax(last))
    d = traj.d[:, worst]
    dt1, dt2 = traj.t[mid] - traj.t[k0], traj.t[-1] - traj.t[mid]
    r1 = float((d[mid] - d[k0]) / dt1) if dt1 > 0 else 0.0
    r2 = float((d[-1] - d[mid]) / dt2) if dt2 > 0 else 0.0
    ew = np.abs(traj.e[win, worst])
    expect = math.tanh(float(np.nanmin(ew)) / 2.0) if np.isfinite(ew).any() else 0.0
    bounded = bool(e_min >= conv.conv_tol and e_end >= (1 - drift.decay_tol) * e_T)
    steady = bool(min(abs(r1), abs(r2)) >= drift.fraction * expect > 0
                  and abs(r1 - r2) <= drift.agree * max(abs(r1), abs(r2)))
    if e_end < conv.conv_tol:
        status = "converged"
    else:
        status = "non_convergent" if bounded and steady else "slow"
    return DriftAssessment(status, float(traj.t[-1]), float(traj.t[k0]), e_T, e_end, e_min,
                           traj.edges[worst].tolist(), r1, r2, expect, float(traj.s[-1, worst]), bounded, steady)


@dataclass(frozen=True)
class TrapRule(Validated):
    """Named tolerances of the trapped-run rule (module docstring, "Trapped").

    Attributes
    ----------
    conv_tol : float
        max|e| below this at the end of the window counts as converged (the campaigns' rule).
    horizon_factor : float
        The window is [T, horizon_factor T].
    windows : int
        Number of equal windows the decay bound is computed on.
    q_max : float
        Largest accepted decrement ratio (geometric decay premise).
    margin : float
        The decay bound must reach margin x conv_tol.
    settle_fraction : float
        ... and settle_fraction x m_W (the run has nearly settled: a decay that is still large against its
        level is an extrapolation too far).
    flat_tol : float
        ... and m falls by at most this fraction over the second half of the window in time (a plateau).
    tight_factor : float
        A witness is replayed at rtol / tight_factor, atol / tight_factor ...
    replay_factor : float
        ... on [0, replay_factor T], the rule applied on [T, replay_factor T] (metastable states: a run that
        sat at max|e| = 0.02 until t = 20 T and converged later was seen at N = 5, lambda = 0.334).
    """

    conv_tol: float = CONVERGENCE.conv_tol
    horizon_factor: float = checked(10.0, greater(1))
    windows: int = checked(6, at_least(2))
    q_max: float = checked(0.95, interval(0, 1))
    margin: float = checked(2.0, at_least(1))
    settle_fraction: float = 0.8
    flat_tol: float = checked(0.1, interval(0, 1, closed="lo"))
    tight_factor: float = 100.0
    replay_factor: float = 30.0

    def relations(self) -> tuple:
        return (("horizon_factor <= replay_factor", self.horizon_factor <= self.replay_factor,
                 ("horizon_factor", "replay_factor")),)

    def plateau_start(self, T: float) -> float:
        """Start of the plateau test, the middle of [T, horizon_factor T] in time (module docstring)."""
        return 0.5 * (1.0 + self.horizon_factor) * T

    def sample_times(self, T: float) -> np.ndarray:
        """(windows + 1,) window ends on [T, horizon_factor T], geometrically spaced (module docstring)."""
        return np.geomspace(T, self.horizon_factor * T, self.windows + 1)


TRAP = TrapRule()


@dataclass(frozen=True)
class TrapAssessment:
    """The rule applied to one run: status "trapped" | "converged" | "undecided", with its numbers."""

    status: str
    m_start: float
    m_end: float
    m_min: float
    q: float
    limit_bound: float
    horizon: float

    def to_dict(self) -> dict:
        return asdict(self)


def assess_trap(m_ends: np.ndarray, m_min: float, horizon: float, rule: TrapRule = TRAP, *,
                m_plateau: float | None = None) -> TrapAssessment:
    """Apply the rule to the window-end values ``m_ends`` (W + 1,) of max|e|, its minimum on the window and its
    value ``m_plateau`` at ``rule.plateau_start(T)`` (None: at the middle end)."""
    m = np.asarray(m_ends, dtype=float)
    if m.size < 3 or not np.all(np.isfinite(m)):
        return TrapAssessment("undecided", float(m[0]), float(m[-1]), float(m_min), math.inf, -math.inf, horizon)
    h = (len(m) - 1) // 2
    d1, d2 = float(m[0] - m[h]), float(m[h] - m[-1])
    q = 0.0 if d2 <= 0 else (d2 / d1 if d1 > 0 else math.inf)
    bound = float(m[-1] - max(d2, 0.0) * q / (1 - q)) if q < 1 else -math.inf
    plateau_fall = float((m[h] if m_plateau is None else m_plateau) - m[-1])
    if m[-1] < rule.conv_tol:
        status = "converged"
    elif (q <= rule.q_max and bound >= max(rule.margin * rule.conv_tol, rule.settle_fraction * m[-1])
          and m_min >= rule.conv_tol and plateau_fall <= rule.flat_tol * m[-1]):
        status = "trapped"
    else:
        status = "undecided"
    return TrapAssessment(status, float(m[0]), float(m[-1]), float(m_min), float(q), bound, float(horizon))


def settling_time(t: np.ndarray, E: np.ndarray, width: float) -> float:
    """First sample time after which |E - E(T)| <= width for all later samples (t, E shape (T,))."""
    E = np.asarray(E, dtype=float)
    final = E[-1]
    outside = np.flatnonzero(np.abs(E - final) > width)
    if outside.size == 0:
        return float(t[0])
    return float(t[min(outside[-1] + 1, len(t) - 1)])
