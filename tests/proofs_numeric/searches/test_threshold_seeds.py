"""Seed robustness of the threshold rule (issue 22 item 6): a slow power-law decay to 0 is not a trapped run,
so two seeds bracket a planted lambda_c with overlapping brackets even where slow runs exist above it, and a
witness that escapes after 30 T does not set lambda_c_lo."""
import math
from dataclasses import dataclass, field, replace

import numpy as np
import pytest

from proofs_numeric.core.rules import TRAP, TrapRule, assess_trap
from proofs_numeric.searches.thresholds import DecisionRule, bisect_threshold


def _slow(t, T):
    """m(t) of a run converging like a power law (20 % per decade of t): to 0, never trapped."""
    return 0.05 * (t / T) ** -0.1


def _plateau(t, T, tau=1.0):
    return 0.05 + 0.05 * np.exp(-(t - T) / (tau * T))


@dataclass(frozen=True)
class SlowBandProblem:
    """Planted: below lambda_c = 0.3 half the starts (u[0] < 0.5) are trapped on a plateau; in the band
    [lambda_c, 0.45) the starts with u[0] < 0.05 converge slowly (power law); all others converge (m = 1e-4)."""

    lambda_c: float = 0.3
    band: float = 0.45
    slow_fraction: float = 0.05
    escape_at: float | None = None     # the slow runs instead sit at m = 0.05 until escape_at x T, then converge
    trap_fraction: float = 0.5
    trap_tau: float = 1.0              # the trapped runs' approach to their plateau, in units of T
    T: float = 60.0
    rule: TrapRule = TRAP
    dim: int = 2
    lambda_star: float = 0.0
    calls: list = field(default_factory=list)

    def _m(self, lam, u, times):
        if lam < self.lambda_c and u[0] > 1 - self.trap_fraction:
            return _plateau(times, self.T, self.trap_tau)
        if lam < self.band and u[0] < self.slow_fraction:
            if self.escape_at is not None:
                return np.where(times < self.escape_at * self.T, 0.05, 1e-4)
            return _slow(times, self.T)
        return np.full_like(times, 1e-4)

    def _assess(self, lam, u, factor):
        ends = np.geomspace(self.T, factor * self.T, self.rule.windows + 1)
        m = self._m(lam, u, ends)
        if m[0] < self.rule.conv_tol:
            return None
        m_plateau = float(self._m(lam, u, np.array([0.5 * (1 + factor) * self.T]))[0])
        return assess_trap(m, float(m.min()), ends[-1], self.rule, m_plateau=m_plateau)

    def evaluate(self, lam, U):
        lams = np.broadcast_to(np.asarray(lam, float), (len(U),))
        scores = np.array([math.log10(self._m(la, u, np.array([self.T]))[0]) for la, u in zip(lams, U)])
        status = []
        for la, u in zip(lams, U):
            a = self._assess(la, u, self.rule.horizon_factor)
            status.append("converged" if a is None else a.status)
        return scores, np.array(status, dtype=object)

    def replay(self, lam, u):
        return self._assess(lam, u, self.rule.replay_factor)

    def describe(self):
        return {"claim": "planted_slow_band"}


def test_a_power_law_decay_to_zero_is_not_trapped():
    """On geometrically spaced ends the slow run's bound is 0 (undecided); on the equally spaced ends of the
    previous rule the same run was called trapped -- the hit that moved lambda_c_lo with the seed."""
    T = 60.0
    geo = TRAP.sample_times(T)
    assert np.allclose(np.diff(np.log(geo)), np.log(10) / TRAP.windows)
    a = assess_trap(_slow(geo, T), _slow(geo, T).min(), geo[-1])
    assert a.status == "undecided" and abs(a.limit_bound) < 1e-9
    lin = np.linspace(T, 10 * T, TRAP.windows + 1)
    assert assess_trap(_slow(lin, T), _slow(lin, T).min(), lin[-1]).status == "trapped"
    mid = TRAP.plateau_start(T)
    assert assess_trap(_plateau(geo, T), _plateau(geo, T).min(), geo[-1],
                       m_plateau=float(_plateau(mid, T))).status == "trapped"
    # a power law to a positive limit is trapped, with the limit as its bound
    m = 0.03 + _slow(geo, T)
    b = assess_trap(m, m.min(), geo[-1], TrapRule(settle_fraction=0.3))
    assert b.status == "trapped" and b.limit_bound == pytest.approx(0.03, rel=1e-6)


@pytest.mark.parametrize("seed", [0, 1])
def test_two_seeds_give_overlapping_brackets_that_hold_lambda_c(seed):
    pr = SlowBandProblem()
    th = bisect_threshold(pr, 1.0, DecisionRule(n_uniform=64, rel_width=0.01, targeted=None, n_above=64), seed=seed)
    assert th.status == "bracketed"
    assert th.lo < pr.lambda_c <= th.hi <= pr.lambda_c * 1.01 + 1e-12


def test_a_witness_that_escapes_after_30T_does_not_set_lambda_c_lo():
    """Slow runs above lambda_c sit on a plateau until 50 T (the 30 T replay calls them trapped), then converge:
    the replay on 300 T that a witness must also pass drops them; without it lo lands above lambda_c."""
    pr = SlowBandProblem(escape_at=50.0, slow_fraction=0.2)
    rule = DecisionRule(n_uniform=64, rel_width=0.01, targeted=None, n_above=64)
    th = bisect_threshold(pr, 1.0, rule, seed=0)
    assert th.status == "bracketed" and th.lo < pr.lambda_c <= th.hi
    unconfirmed = bisect_threshold(pr, 1.0, replace(rule, confirm_factor=0.0), seed=0)
    assert unconfirmed.lo > pr.lambda_c


def test_rare_slowly_settling_traps_below_lambda_c_are_found():
    """Below lambda_c only 10 % of the starts are trapped and they settle slowly (the screen on 10 T leaves them
    undecided, fewer than the 25 % that would stop a lambda from being clear): the undecided starts are replayed
    on 300 T, so no seed clears a lambda below lambda_c."""
    pr = SlowBandProblem(trap_fraction=0.1, trap_tau=5.0)
    screen = pr.evaluate(0.2, np.random.default_rng(0).uniform(size=(64, 2)))[1]
    assert "trapped" not in set(screen) and 0 < np.sum(screen == "undecided") <= 0.25 * 64
    for seed in (0, 1):
        th = bisect_threshold(pr, 1.0, DecisionRule(n_uniform=64, rel_width=0.01, targeted=None, n_above=64), seed=seed)
        assert th.status == "bracketed" and th.lo < pr.lambda_c <= th.hi
