"""Independent plain-numpy closed loop, written from the paper's equations (not from analysis/).

Used twice: as the benchmark baseline (vectorised numpy + ``scipy.integrate.solve_ivp``, as a careful
user would write it) and by tests/test_simulate.py as an independent check of the CasADi RHS.

Equations (paper numbering): X_i = grad J(x_i, y_i) (two fields hand-differentiated below),
mu_ij = ||X_j - X_i|| (eq. muij), s_ij = exp(lambda tanh((d_ij - d_nom)/2)) (eq. sij),
D*_ij = d_nom s_ij (eq. D*), e_ij = mu_ij - D*_ij (eq. eij), d_ij' = tanh(e_ij / 2) (eq. d_dot),
P_i = sum_j p(e_ij, mu_ij) with p = e^2/2 (eq. poten) or e^2/2 (ln((r - mu) mu)^2 + 1)
(eq. potential_constr), v_i = -(k_f/N_i) o_i H_i (dP_i/dX_i)^T, omega_i = (k_f/N_i) o_i^perp H_i
(dP_i/dX_i)^T (eq. flocking_controller), unicycle kinematics (eq. unicycle_model).

State layout as in the reference: [x(N), y(N), theta(N), d(M)], one d per undirected edge.
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp


def field_grad_hess(field: str, x: np.ndarray, y: np.ndarray):
    """(X (N, 2), Hxx, Hxy, Hyy (N,)) for J = -x^2 - y^2 or J = -y^3 - 2 (x^2 + y)."""
    if field == "quadratic":
        X = np.stack([-2.0 * x, -2.0 * y], axis=1)
        return X, np.full_like(x, -2.0), np.zeros_like(x), np.full_like(x, -2.0)
    if field == "cubic":
        X = np.stack([-4.0 * x, -3.0 * y ** 2 - 2.0], axis=1)
        return X, np.full_like(x, -4.0), np.zeros_like(x), -6.0 * y
    raise ValueError(f"numpy baseline knows only the quadratic and cubic fields, not {field!r}")


class NumpyFlock:
    """Vectorised closed loop on a fixed undirected edge list (M, 2)."""

    def __init__(self, n, edges, *, field="cubic", policy="asp", potential="quadratic", d_nom=2.0, lam=1.0,
                 k_f=1.0, r=None):
        self.n = int(n)
        self.edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
        self.I, self.J = self.edges[:, 0], self.edges[:, 1]
        self.field, self.policy, self.potential = field, policy, potential
        self.d_nom, self.lam, self.k_f, self.r = d_nom, lam, k_f, r
        self.deg = np.maximum(np.bincount(np.concatenate([self.I, self.J]), minlength=self.n), 1).astype(float)
        self.nfev = 0

    def edge_terms(self, X, d):
        """mu, s, D*, e, d-dot, potential p and dp/dmu_total (each (M,)), and unit u = (X_j - X_i)/mu."""
        diff = X[self.J] - X[self.I]
        mu = np.sqrt(diff[:, 0] ** 2 + diff[:, 1] ** 2)
        if self.policy == "asp":
            s = np.exp(self.lam * np.tanh((d - self.d_nom) / 2.0))
            ddot = None
        else:
            s = np.ones_like(mu)
        Ds = self.d_nom * s
        e = mu - Ds
        ddot = np.tanh(e / 2.0) if self.policy == "asp" else np.zeros_like(mu)
        if self.potential == "quadratic":
            p = 0.5 * e ** 2
            dp_dmu = e                                  # d/dmu at fixed s
        else:
            c = self.r - mu
            L = np.log(c * mu)
            p = 0.5 * e ** 2 * (L ** 2 + 1.0)
            dL = (c - mu) / (c * mu)                    # d ln((r - mu) mu) / dmu
            dp_dmu = e * (L ** 2 + 1.0) + e ** 2 * L * dL
        return mu, s, Ds, e, ddot, p, dp_dmu, diff / mu[:, None]

    def rhs(self, t, z):
        self.nfev += 1
        n = self.n
        x, y, th, d = z[:n], z[n:2 * n], z[2 * n:3 * n], z[3 * n:]
        X, hxx, hxy, hyy = field_grad_hess(self.field, x, y)
        _mu, _s, _Ds, _e, ddot, _p, dp_dmu, u = self.edge_terms(X, d)
        # dp_ij/dX_i = dp/dmu * dmu/dX_i = -dp/dmu u ; dp_ij/dX_j = +dp/dmu u (P_j contains p_ji = p_ij)
        w = dp_dmu[:, None] * u
        G = np.zeros((n, 2))
        np.add.at(G, self.I, -w)
        np.add.at(G, self.J, w)
        HG0 = hxx * G[:, 0] + hxy * G[:, 1]
        HG1 = hxy * G[:, 0] + hyy * G[:, 1]
        c, sn = np.cos(th), np.sin(th)
        gain = self.k_f / self.deg
        v = -gain * (c * HG0 + sn * HG1)
        om = gain * (sn * HG0 - c * HG1)
        return np.concatenate([v * c, v * sn, om, ddot])

    def lyapunov(self, z):
        n = self.n
        X = field_grad_hess(self.field, z[:n], z[n:2 * n])[0]
        p = self.edge_terms(X, z[3 * n:])[5]
        th = z[2 * n:3 * n]
        return 2.0 * p.sum() + 0.5 * np.sum(np.cos(th) ** 2 + np.sin(th) ** 2)

    def simulate(self, z0, t_end, *, rtol=1e-9, atol=1e-11, method="DOP853", t_eval=None):
        """solve_ivp from z0 over [0, t_end]; returns the OdeResult."""
        return solve_ivp(self.rhs, (0.0, t_end), np.asarray(z0, float), method=method, rtol=rtol, atol=atol,
                         t_eval=t_eval)
