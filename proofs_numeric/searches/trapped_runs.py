"""When is a run *trapped* (max|e| bounded away from 0 for ever) rather than slowly converging?

The rule (:class:`TrapRule`) looks at the samples of m(t) = max_ij |e_ij(t)| on a long window
[T, horizon_factor x T] (T: the screening horizon) at ``windows`` + 1 equally spaced ends m_0 = m(T), ..., m_W,
split into two halves at m_h (h = W/2). With the net falls D1 = m_0 - m_h and D2 = m_h - m_W of the two halves
and their ratio q = D2 / D1 (0 when D2 <= 0), a run whose fall shrinks at least geometrically from half to half
(q <= q_max < 1) has the limit

    m_inf >= L = m_W - max(D2, 0) q / (1 - q)           (the decay bound)

and it is **trapped** when L >= max(``margin`` x conv_tol, ``settle_fraction`` x m_W), m stays >= conv_tol on the
whole window and falls by at most ``flat_tol`` x m_W over the second half (a plateau). Net falls over half
windows, not per-window decrements: a trapped state's max|e| wanders by a percent or two while its positions
still move (seen at N = 5, lambda = 0.26: 0.1513, 0.1524, 0.1523), which a monotone premise would reject. A run
with m_W < conv_tol is **converged**; anything else (a second-half fall above flat_tol, or L too small: an
exponential decay to 0 has L ~ 0) is **undecided** -- never a witness. The geometric premise is observed on
the window, not proved: a trapped verdict is evidence on a horizon ten times the screening one (thirty at
tight tolerances when it decides a witness, :func:`confirm_trapped`), not a proof; a metastable state that
escapes later than that would pass it.
Today's 10 % drift rule (``proofs_numeric.core.rules.DriftRule``) compared only two samples (t = T and 3T).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from flexflock_base.errors import InvalidArgument

from proofs_numeric.core.rules import CONVERGENCE, max_abs_e_series

__all__ = ["TRAP", "TrapAssessment", "TrapRule", "assess_trap", "confirm_trapped"]


@dataclass(frozen=True)
class TrapRule:
    """Named tolerances of the trapped-run rule (module docstring).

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
        ... and m falls by at most this fraction over the second half of the windows (a plateau).
    tight_factor : float
        A witness is replayed at rtol / tight_factor, atol / tight_factor ...
    replay_factor : float
        ... on [0, replay_factor T], the rule applied on [T, replay_factor T] (metastable states: a run that
        sat at max|e| = 0.02 until t = 20 T and converged later was seen at N = 5, lambda = 0.334).
    """

    conv_tol: float = CONVERGENCE.conv_tol
    horizon_factor: float = 10.0
    windows: int = 6
    q_max: float = 0.95
    margin: float = 2.0
    settle_fraction: float = 0.8
    flat_tol: float = 0.1
    tight_factor: float = 100.0
    replay_factor: float = 30.0

    def __post_init__(self):
        if not (1 < self.horizon_factor <= self.replay_factor and self.windows >= 2 and 0 < self.q_max < 1
                and self.margin >= 1 and 0 <= self.flat_tol < 1):
            raise InvalidArgument(f"TrapRule: bad settings {asdict(self)}")

    def sample_times(self, T: float) -> np.ndarray:
        """(windows + 1,) window ends on [T, horizon_factor T]."""
        return np.linspace(T, self.horizon_factor * T, self.windows + 1)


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


def assess_trap(m_ends: np.ndarray, m_min: float, horizon: float, rule: TrapRule = TRAP) -> TrapAssessment:
    """Apply the rule to the window-end values ``m_ends`` (W + 1,) of max|e| and its minimum on the window."""
    m = np.asarray(m_ends, dtype=float)
    if m.size < 3 or not np.all(np.isfinite(m)):
        return TrapAssessment("undecided", float(m[0]), float(m[-1]), float(m_min), math.inf, -math.inf, horizon)
    h = (len(m) - 1) // 2
    d1, d2 = float(m[0] - m[h]), float(m[h] - m[-1])
    q = 0.0 if d2 <= 0 else (d2 / d1 if d1 > 0 else math.inf)
    bound = float(m[-1] - max(d2, 0.0) * q / (1 - q)) if q < 1 else -math.inf
    if m[-1] < rule.conv_tol:
        status = "converged"
    elif (q <= rule.q_max and bound >= max(rule.margin * rule.conv_tol, rule.settle_fraction * m[-1])
          and m_min >= rule.conv_tol and d2 <= rule.flat_tol * m[-1]):
        status = "trapped"
    else:
        status = "undecided"
    return TrapAssessment(status, float(m[0]), float(m[-1]), float(m_min), float(q), bound, float(horizon))


def confirm_trapped(sc, T: float, rule: TrapRule = TRAP) -> TrapAssessment:
    """Replay the scenario ``sc`` with the reference simulator on [0, replay_factor T] at tight tolerances
    and apply the rule (windows on [T, replay_factor T]) to its samples at the window ends (the decider of a
    witness)."""
    from dataclasses import replace

    from flexflock_ref import simulate

    rule = replace(rule, horizon_factor=rule.replay_factor)
    times = rule.sample_times(T)
    long = sc.with_overrides(t_end=float(times[-1]), samples=round(rule.horizon_factor * 4) + 1,
                             rtol=sc.rtol / rule.tight_factor, atol=sc.atol / rule.tight_factor)
    tr = simulate(long, t_eval=np.unique(np.concatenate([np.linspace(0.0, times[-1], long.samples), times])))
    if tr.status == "failed":
        return TrapAssessment("undecided", math.nan, math.nan, math.nan, math.inf, -math.inf, float(times[-1]))
    series = max_abs_e_series(tr)
    idx = [int(np.argmin(np.abs(tr.t - t))) for t in times]
    window = tr.t >= T - 1e-9 * T
    return assess_trap(series[idx], float(np.min(series[window])), float(tr.t[-1]), rule)
