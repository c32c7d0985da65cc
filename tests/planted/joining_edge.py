"""A planted switching threshold: an edge that is not in the graph at t0 and joins when its mu crosses the join
threshold, then follows the ASP law toward a fixed final mu (closed form lambda_c).

Each run (point u in [0, 1]^2): mu(t) = mu_f + (mu0 - mu_f) exp(-t / tau) with mu_f = mu_lo + (mu_hi - mu_lo) u[0]
and mu0 = r + 2 u[1] (outside the range: the pair is no edge at t0). The pair joins at the first t_j with
mu(t_j) <= r (1 - join_margin) (located by Brent's method), with d(t_j) = join_d = d_nom; from then on
d' = tanh(e/2), e = mu - d_nom exp(lambda tanh((d - d_nom)/2)), and max|e| is |e| (0 before the join: no edge).
As mu -> mu_f, e -> 0 iff |ln(mu_f / d_nom)| < lambda, so lambda_c = max(|ln(mu_lo/d_nom)|, |ln(mu_hi/d_nom)|),
as for :class:`proofs_numeric.searches.problems.FrozenEdgeProblem` -- whose decision rule and replay this reuses.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from proofs_numeric.searches.problems import FrozenEdgeProblem


@dataclass(frozen=True)
class JoiningEdgeProblem(FrozenEdgeProblem):
    r: float = 10.0
    join_margin: float = 1e-3
    tau: float = 2.0

    def _runs(self, U):
        U = np.clip(np.asarray(U, float).reshape(-1, self.dim), 0.0, 1.0)
        return self._mu(U), self.r + 2.0 * U[:, 1]

    def join_times(self, U) -> np.ndarray:
        """(K,) join times: roots of mu(t) - r_join by Brent's method (no closed form used)."""
        r_join = self.r * (1 - self.join_margin)
        return np.array([brentq(lambda t, mf=mf, m0=m0: mf + (m0 - mf) * np.exp(-t / self.tau) - r_join,
                                0.0, 100.0, xtol=1e-14) for mf, m0 in zip(*self._runs(U))])

    def _maxe(self, lam, U, times, rtol) -> np.ndarray:
        """All runs in one integration: d' is masked to 0 before each run's join (d stays d_nom = join_d)."""
        mu_f, mu0 = self._runs(U)
        lam = np.broadcast_to(np.asarray(lam, float), mu_f.shape)
        tj = self.join_times(U)

        def e_of(t, d, mf=mu_f, m0=mu0, la=lam):
            return mf + (m0 - mf) * np.exp(-t / self.tau) - self.d_nom * np.exp(la * np.tanh((d - self.d_nom) / 2))

        t0 = float(tj.min())
        sol = solve_ivp(lambda t, d: np.where(t >= tj, np.tanh(e_of(t, d) / 2), 0.0), (t0, times[-1]),
                        np.full(len(mu_f), self.d_nom), t_eval=times[times >= t0], rtol=rtol, atol=rtol * 1e-2,
                        method="LSODA", first_step=1e-6)
        D = np.full((len(mu_f), len(times)), self.d_nom)
        D[:, times >= t0] = sol.y
        E = np.abs(e_of(times[None, :], D, mu_f[:, None], mu0[:, None], lam[:, None]))
        return np.where(times[None, :] >= tj[:, None], E, 0.0)

    def describe(self) -> dict:
        return {**super().describe(), "claim": "planted_joining_edge", "graph": "one pair joining at r (1 - m)"}
