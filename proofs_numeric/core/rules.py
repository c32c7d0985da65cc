"""The decision rules every simulation-based verdict uses, with their named tolerances.

One convergence rule, one drift rule, one replay rule, one settling rule: the trace checks, the Hypothesis
search and the falsification campaigns all call these, so a claim is judged the same way wherever it is
checked.

Convergence (``ConvergenceRule.conv_tol`` = 1e-3, units of mu). A run *has converged* at time T when
max_ij |e_ij(T)| over the edges active at T is below ``conv_tol``. Why 1e-3: it is far above the
integration error of e (rtol 1e-9 keeps e accurate to ~1e-7 in these settings) and far below every
non-convergent |e| seen (the drift witnesses sit at |e| ~ 0.05-1, the feasibility lower bound of the
complete graph below lambda* is of that order), so "supported" means converged to a thousandth of a
length unit. Until this wave the campaigns used 0.05, which would have counted a run stuck at |e| = 0.04
as converged. The threshold never decides a falsification by itself: a run that is not converged at T is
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
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from flexflock_base.settings import settings_type

__all__ = [
    "CONVERGENCE",
    "DRIFT",
    "REPLAY",
    "RULES",
    "SETTLING",
    "ConvergenceRule",
    "DriftAssessment",
    "DriftRule",
    "ReplayRule",
    "Rules",
    "SettlingRule",
    "assess_drift",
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


def settling_time(t: np.ndarray, E: np.ndarray, width: float) -> float:
    """First sample time after which |E - E(T)| <= width for all later samples (t, E shape (T,))."""
    E = np.asarray(E, dtype=float)
    final = E[-1]
    outside = np.flatnonzero(np.abs(E - final) > width)
    if outside.size == 0:
        return float(t[0])
    return float(t[min(outside[-1] + 1, len(t) - 1)])
