"""What a threshold search runs: a *problem* screens many points at one lambda and replays a witness.

A problem has ``dim`` (points u live in [0, 1]^dim), ``horizon`` T (the screening horizon) and

* ``evaluate(lam, U) -> (scores (K,), statuses (K,))``: the score of each point at T, log10 max|e|(T)
  (higher = closer to failing; not flat where the runs converge, since a run near a trapping basin converges
  slowly; NaN for a failed run), and its status: "converged" at T, else the trap rule on [T, horizon_factor T]
  at the screening tolerances (batched; for the static problem an undecided run is judged again on
  [T, replay_factor T]): "trapped" (a candidate), "undecided" or "failed";
* ``replay(lam, u) -> TrapAssessment`` the decider: the reference path at tight tolerances on the long
  horizon;
* ``describe() -> dict`` what the ledger records (claim, graph, n, field, potential, sampling).

:class:`StaticProblem` is Theorem 1's repaired claim on the complete graph (:class:`~.batch.StaticBatch`).
:class:`FrozenEdgeProblem` is the planted one of the tests: the ASP law on edges whose mu is frozen at a
value drawn uniformly in [mu_lo, mu_hi] (positions do not move), so e -> 0 iff |ln(mu/d_nom)| < lambda and
lambda_c = max(|ln(mu_lo/d_nom)|, |ln(mu_hi/d_nom)|) in closed form, with the failure probability at each
lambda known too.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np
from scipy.integrate import solve_ivp

from proofs_numeric.core.profiles import Horizon
from proofs_numeric.core.rules import TRAP, TrapRule, assess_trap
from proofs_numeric.core.search_space import Variant
from proofs_numeric.equilibria.feasibility import reference_lambda
from proofs_numeric.model.spaces import static_space
from proofs_numeric.searches.batch import StaticBatch
from proofs_numeric.searches.trapped_runs import confirm_trapped, confirm_trapped_end, confirm_trapped_path

__all__ = ["FrozenEdgeProblem", "StaticProblem"]

_FLOOR = 1e-12  # log10 of a zero error is taken at this floor


def _score(maxe_T: np.ndarray) -> np.ndarray:
    return np.log10(np.maximum(maxe_T, _FLOOR))


def _long_assess(times, maxe, T, rule: TrapRule) -> list:
    """The trap rule on each row of maxe (K, S) sampled at ``times`` (S,); m at the window ends is interpolated
    linearly in (log t, log m), exact for the power laws the rule must tell from a plateau."""
    ends = np.log(np.append(rule.sample_times(T), rule.plateau_start(T)))
    win = times >= T - 1e-9 * T
    lt = np.log(times[win])
    out = []
    for row in maxe:
        m = np.exp(np.interp(ends, lt, np.log(np.maximum(row[win], _FLOOR))))
        out.append(assess_trap(m[:-1], float(np.min(row[win])), float(times[-1]), rule, m_plateau=float(m[-1])))
    return out


@dataclass(frozen=True)
class StaticProblem:
    """Repaired Theorem 1 (``repair_thm1_feasible``): complete graph on ``n`` agents, ASP, quadratic potential,
    d(0) = d_nom, initial x, y uniform in the static space's box and theta uniform in [-pi, pi)."""

    n: int
    field: str
    horizon: Horizon
    rule: TrapRule = TRAP
    claim: str = "repair_thm1_feasible"

    @cached_property
    def batch(self) -> StaticBatch:
        sp = replace(static_space(self.horizon), variants=(Variant(self.n, self.field),), lam_above=())
        return StaticBatch(sp)

    @property
    def dim(self) -> int:
        return 3 * self.n

    @property
    def T(self) -> float:
        return self.horizon.t_end

    @property
    def lambda_star(self) -> float:
        return reference_lambda(self.n)

    def evaluate(self, lam: float, U: np.ndarray) -> tuple[np.ndarray, list]:
        """(scores (K,), statuses (K,)) of :meth:`evaluate_states`."""
        return self.evaluate_states(lam, U)[:2]

    def evaluate_states(self, lam: float, U: np.ndarray) -> tuple[np.ndarray, list, np.ndarray]:
        """(scores (K,), statuses (K,), states at T (nz, K)) of :meth:`evaluate_ends`."""
        return self.evaluate_ends(lam, U)[:3]

    def evaluate_ends(self, lam: float, U: np.ndarray) -> tuple[np.ndarray, list, np.ndarray, np.ndarray]:
        """(scores (K,), statuses (K,), states at T (nz, K), states at the end (nz, K)): the screen at T; the
        end state of a run is its state where its last continuation stopped (at replay_factor T for a run still
        undecided; NaN for a run converged at T). The runs not converged at T are continued from their
        state at T to horizon_factor T (outputs every T/2, on which the window ends fall) and judged by the
        trap rule ("failed" for a failed run); those still undecided are continued to replay_factor T and
        judged again (slow convergence near lambda_c is common: many runs settle between 10 T and 20 T)."""
        lams = np.broadcast_to(np.asarray(lam, float), (len(U),))   # a number or one per point
        res = self.batch.run(U, lams, self.T, 1)
        scores = np.where(res.failed, np.nan, _score(res.max_abs_e[:, -1]))
        status = np.where(res.failed, "failed", "converged").astype(object)
        cand = np.flatnonzero(~res.failed & (res.max_abs_e[:, -1] >= self.rule.conv_tol))
        times, maxe, Z = np.array([self.T]), res.max_abs_e[cand, -1:], res.final_states[:, cand]
        ends = np.full_like(res.final_states, np.nan)
        for factor in (self.rule.horizon_factor, self.rule.replay_factor):
            if not cand.size:
                break
            rule = replace(self.rule, horizon_factor=factor)
            span = factor * self.T - times[-1]
            cont = self.batch.run(None, lams[cand], span, round(2 * span / self.T), Z0=Z)
            times = np.concatenate([times, times[-1] + cont.times])
            maxe = np.hstack([maxe, cont.max_abs_e])
            verdicts = _long_assess(times, maxe, self.T, rule)
            for j, k in enumerate(cand):
                status[k] = "failed" if cont.failed[j] else verdicts[j].status
            ends[:, cand] = cont.final_states
            keep = np.array([status[k] == "undecided" for k in cand], dtype=bool)
            cand, maxe, Z = cand[keep], maxe[keep], cont.final_states[:, keep]
        return scores, status, res.final_states, ends

    def replay(self, lam: float, u) -> object:
        return confirm_trapped(self.batch.scenario(u, lam), self.T, self.rule)

    def replay_end(self, lam: float, u) -> tuple:
        """(:meth:`replay`'s assessment, the replay's end state (nz,) in the batch layout, or None)."""
        return confirm_trapped_end(self.batch.scenario(u, lam), self.T, self.rule)

    def replay_path(self, lam: float, u, n_path: int) -> tuple:
        """(:meth:`replay`'s assessment, :class:`~.trapped_runs.ReplayPath` of the replay's window's second half or
        None)."""
        return confirm_trapped_path(self.batch.scenario(u, lam), self.T, self.rule, n_path)

    def describe(self) -> dict:
        box = self.batch.space.variants[0].box
        return {"claim": self.claim, "graph": "complete", "n": self.n, "field": self.field, "potential": "quadratic",
                "sampling": f"x uniform in {list(box[0])}, y uniform in {list(box[1])}, theta uniform in [-pi, pi), "
                            f"d(0) = d_nom = {self.batch.base.d_nom}, independent per agent (the campaigns' static space)"}


@dataclass(frozen=True)
class FrozenEdgeProblem:
    """Planted threshold: K independent edges with frozen mu = mu_lo + (mu_hi - mu_lo) u[0] and the ASP law
    d' = tanh(e/2), e = mu - d_nom exp(lambda tanh((d - d_nom)/2)), d(0) = d_nom (u[1:] are ignored)."""

    mu_lo: float = 2.0
    mu_hi: float = 2.0 * math.exp(0.3)
    d_nom: float = 2.0
    horizon: Horizon = field(default=Horizon(60.0, 2))
    rule: TrapRule = TRAP
    dim: int = 2
    rtol: float = 1e-9

    @property
    def T(self) -> float:
        return self.horizon.t_end

    @property
    def lambda_c(self) -> float:
        return max(abs(math.log(self.mu_lo / self.d_nom)), abs(math.log(self.mu_hi / self.d_nom)))

    @property
    def lambda_star(self) -> float:
        return 0.0

    def failure_probability(self, lam: float) -> float:
        """P(|ln(mu/d_nom)| >= lambda) for mu uniform in [mu_lo, mu_hi] (closed form)."""
        lo, hi = max(self.mu_lo, self.d_nom * math.exp(-lam)), min(self.mu_hi, self.d_nom * math.exp(lam))
        return 1.0 - max(hi - lo, 0.0) / (self.mu_hi - self.mu_lo)

    def _mu(self, U) -> np.ndarray:
        U = np.clip(np.asarray(U, float).reshape(-1, self.dim), 0.0, 1.0)
        return self.mu_lo + (self.mu_hi - self.mu_lo) * U[:, 0]

    def _maxe(self, lam, U, times, rtol) -> np.ndarray:
        mu = self._mu(U)
        lam = np.broadcast_to(np.asarray(lam, float), mu.shape)   # a number or one per run

        def e_of(d):
            return mu - self.d_nom * np.exp(lam * np.tanh((d - self.d_nom) / 2))

        sol = solve_ivp(lambda _t, d: np.tanh(e_of(d) / 2), (0.0, times[-1]), np.full(len(mu), self.d_nom),
                        t_eval=times, rtol=rtol, atol=rtol * 1e-2, method="LSODA")
        # (K, S): one edge per run, max|e| = |e|
        return np.abs(mu[:, None] - self.d_nom * np.exp(lam[:, None] * np.tanh((sol.y - self.d_nom) / 2)))

    def evaluate(self, lam: float, U: np.ndarray) -> tuple[np.ndarray, list]:
        times = np.linspace(0.0, self.rule.horizon_factor * self.T, round(2 * self.rule.horizon_factor) + 1)
        maxe = self._maxe(lam, U, times, self.rtol)
        k_T = int(np.argmin(np.abs(times - self.T)))
        status = np.array([a.status for a in _long_assess(times, maxe, self.T, self.rule)], dtype=object)
        status[maxe[:, k_T] < self.rule.conv_tol] = "converged"
        return _score(maxe[:, k_T]), status

    def replay(self, lam: float, u) -> object:
        rule = replace(self.rule, horizon_factor=self.rule.replay_factor)
        times = np.linspace(0.0, rule.horizon_factor * self.T, round(2 * rule.horizon_factor) + 1)
        row = self._maxe(lam, np.atleast_2d(u), times, self.rtol / rule.tight_factor)
        return _long_assess(times, row, self.T, rule)[0]

    def describe(self) -> dict:
        return {"claim": "planted_frozen_edge", "graph": "single edge, mu frozen", "n": 2, "field": "none",
                "potential": "none", "sampling": f"mu uniform in [{self.mu_lo:.6g}, {self.mu_hi:.6g}]"}
