"""The compactified gradient flow of the ASP in X-space: the way to a trapping state and its linearisation.

State z = (X (N x 2), s (M)); X_i' = -G_i / N_i (the holonomic reduction of the unicycle's X-motion, the
field's constant Hessian absorbed into the time scale) and s' = K(s) tanh(e/2) with
K(s) = (lambda/2) s (1 - (ln s/lambda)^2) (ds/dd in s, 0 exactly at the bounds), every edge with its force
phi(mu; d_nom s). Its rest points with an edge at a bound are the trapping states of
:mod:`proofs_numeric.equilibria.critical`.

* :func:`flow_end` -- integrate (stiff, BDF) from a run's final state: a run that ends near the threshold is
  still on its way (s not yet at its bound, |e| of a few 1e-2); only the end point is used, to start Newton;
* :func:`linearisation` -- the Jacobian (central differences) at a class's critical point: the saturated s
  decouple with rates -tanh(|e|/2) (K'(e^+-lambda) = -+1); the rigid motions give 3 zero eigenvalues; a trap
  attracts for the holonomic reduction when every other eigenvalue has a negative real part (floats; the
  unicycle adds its own zero eigenvalues, judged by the witness runs, not here).
"""
from __future__ import annotations

import math

import numpy as np

from proofs_numeric.equilibria.critical import HI, LO, REST, TrapProblem, edge_force, positions

__all__ = ["compact_rhs", "flow_end", "linearisation"]


def compact_rhs(n: int, edges, lam: float, d_nom: float, potential: str, r: float):
    """rhs(z) of the compactified flow, z = (X.ravel() (2N), s (M))."""
    f0 = edge_force(potential, r)[0]
    I = np.array([e[0] for e in edges])
    J = np.array([e[1] for e in edges])
    deg = np.bincount(np.r_[I, J], minlength=n).astype(float)
    deg[deg == 0] = 1.0
    lo, hi = math.exp(-lam), math.exp(lam)

    def rhs(z):
        X, s = z[:2 * n].reshape(n, 2), np.clip(z[2 * n:], lo, hi)
        dl = X[I] - X[J]
        mu = np.hypot(dl[:, 0], dl[:, 1])
        f = (np.asarray(f0(mu, d_nom * s), float) / mu)[:, None] * dl
        G = np.zeros((n, 2))
        np.add.at(G, I, f)
        np.add.at(G, J, -f)
        u = np.log(s) / lam
        ds = lam / 2 * s * (1 - u * u) * np.tanh((mu - d_nom * s) / 2)
        return np.r_[(-G / deg[:, None]).ravel(), ds]
    return rhs


def flow_end(st, horizon: float, sat: float) -> tuple[tuple, np.ndarray]:
    """(modes, X) at the end of the flow from the asymptotic state ``st`` (an AsymptoticState); an edge is
    saturated when |ln(s)/lambda| > 1 - ``sat`` with e of the matching sign, else at rest."""
    from scipy.integrate import solve_ivp
    n, lam, dn = st.n, st.lam, st.d_nom
    rhs = compact_rhs(n, st.edges, lam, dn, st.potential, st.r)
    z0 = np.r_[st.X.ravel(), np.exp(lam * np.clip(st.s_log_frac, -1, 1))]
    z = solve_ivp(lambda _t, v: rhs(v), (0.0, horizon), z0, method="BDF", rtol=1e-9, atol=1e-11).y[:, -1]
    X, s = z[:2 * n].reshape(n, 2), z[2 * n:]
    I = np.array([e[0] for e in st.edges])
    J = np.array([e[1] for e in st.edges])
    e = np.hypot(*(X[I] - X[J]).T) - dn * s
    frac = np.log(np.clip(s, math.exp(-lam), math.exp(lam))) / lam
    modes = tuple(HI if (fr > 1 - sat and ev > 0) else LO if (fr < -1 + sat and ev < 0) else REST
                  for fr, ev in zip(frac, e))
    return modes, X


def linearisation(prob: TrapProblem, u: np.ndarray, lam: float, *, h: float = 1e-6, zero_rel: float = 1e-6) -> dict:
    """Eigenvalues of the flow's Jacobian at the class's critical point (s at its bound on saturated edges,
    s = mu/d_nom on rest edges). ``zero_rel``: |Re| <= zero_rel x max|eig| counts as zero."""
    n = prob.n
    X = positions(u, n)
    mu = np.array([math.hypot(*(X[i] - X[j])) for i, j in prob.edges])
    s = np.array([math.exp(m * lam) if m != REST else v / prob.d_nom for m, v in zip(prob.modes, mu)])
    rhs = compact_rhs(n, prob.edges, lam, prob.d_nom, prob.potential, prob.r)
    z = np.r_[X.ravel(), s]
    Jm = np.empty((len(z), len(z)))
    sat = np.array([m != REST for m in prob.modes])
    for k in range(len(z)):
        dz = np.zeros_like(z)
        step = h * max(1.0, abs(z[k]))
        dz[k] = step
        if k >= 2 * n and sat[k - 2 * n]:   # a saturated s sits at its bound: one-sided, into the range
            inward = -1.0 if prob.modes[k - 2 * n] == HI else 1.0
            Jm[:, k] = (rhs(z + inward * dz) - rhs(z)) / (inward * step)
        else:
            Jm[:, k] = (rhs(z + dz) - rhs(z - dz)) / (2 * step)
    ev = np.linalg.eigvals(Jm)
    scale = max(1e-300, float(np.max(np.abs(ev))))
    zero = np.abs(ev.real) <= zero_rel * scale
    nonzero = ev.real[~zero]
    rigid = 3
    return {"max_real_nonzero": float(np.max(nonzero)) if len(nonzero) else None, "n_zero": int(zero.sum()),
            "n_positive": int(np.sum(nonzero > 0)), "rigid_motions": rigid,
            "attracting_holonomic": bool(len(nonzero) and np.max(nonzero) < 0 and zero.sum() == rigid),
            "method": "central differences of the compactified flow (one-sided into the range for a saturated s), "
                      "eigenvalues in floats; the 3 zero eigenvalues of the rigid motions are expected"}
