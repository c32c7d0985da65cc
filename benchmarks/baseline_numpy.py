"""Independent plain-numpy closed loop, written from the paper's equations (not from analysis/).

Used twice: as the benchmark baseline (vectorised numpy + ``scipy.integrate.solve_ivp``, as a careful
user would write it) and by tests/flexflock_ref/test_simulate.py as an independent check of the CasADi RHS.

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
from scipy.spatial import cKDTree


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
        G = np.stack([np.bincount(self.J, w[:, c], n) - np.bincount(self.I, w[:, c], n) for c in (0, 1)], axis=1)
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


class EventRestartBaseline:
    """A radius graph with switching, as a careful numpy user would write it: ``solve_ivp`` restarted
    at every event.

    Semantics as the reference simulator's: an inactive pair joins at mu <= r (1 - join_margin) with
    d = d_nom, an edge leaves at mu >= r. Three terminal event functions, located by ``solve_ivp``
    itself: the smallest mu - r_join over the inactive pairs within r (1 + skin) in X-space, the
    smallest r - mu over the edges, and skin r / 2 minus the largest X displacement since the restart
    (the candidate pairs are searched again, with a cKDTree, at every restart).
    """

    def __init__(self, n, x, y, theta, *, field="quadratic", potential="quadratic", d_nom=2.0, lam=0.5, k_f=1.0,
                 r=3.8, join_margin=1e-3, skin=0.3, method="RK45"):
        self.n, self.field, self.potential = int(n), field, potential
        self.d_nom, self.lam, self.k_f, self.r = d_nom, lam, k_f, r
        self.r_join = r * (1.0 - join_margin)
        self.skin, self.method = skin, method
        self.state0 = np.concatenate([x, y, theta]).astype(float)
        self.nfev = 0

    def _X(self, z):
        return field_grad_hess(self.field, z[:self.n], z[self.n:2 * self.n])[0]

    def run(self, t_end, t_eval, *, rtol=1e-6, atol=1e-8):
        """Returns dict: joins, leaves, restarts, nfev, samples (T, 3N), E_asp (T,), edges_final."""
        n = self.n
        X = self._X(self.state0)
        pr = cKDTree(X).query_pairs(self.r_join, output_type="ndarray")
        pr = np.sort(pr, axis=1)
        pr = pr[np.linalg.norm(X[pr[:, 1]] - X[pr[:, 0]], axis=1) < self.r_join]
        edges = {tuple(map(int, e)): self.d_nom for e in pr}
        t, xyz = 0.0, self.state0.copy()
        joins = leaves = restarts = 0
        samples, easp = [], []
        t_eval = np.asarray(t_eval, float)
        while True:
            E = np.array(sorted(edges), dtype=np.int64).reshape(-1, 2)
            nf = NumpyFlock(n, E, field=self.field, potential=self.potential, d_nom=self.d_nom, lam=self.lam,
                            k_f=self.k_f, r=self.r)
            z0 = np.concatenate([xyz, [edges[tuple(e)] for e in E.tolist()]])
            X0 = self._X(z0)
            near = cKDTree(X0).query_pairs(self.r * (1 + self.skin), output_type="ndarray")
            near = np.sort(near, axis=1)
            eset = set(edges)
            cand = np.array([q for q in near.tolist() if tuple(q) not in eset], dtype=np.int64).reshape(-1, 2)
            # level-triggered joins at the restart state
            if len(cand):
                mu_c = np.linalg.norm(X0[cand[:, 1]] - X0[cand[:, 0]], axis=1)
                now = cand[mu_c <= self.r_join]
                if len(now):
                    for q in now.tolist():
                        edges[tuple(q)] = self.d_nom
                        joins += 1
                    restarts += 1
                    continue

            def g_join(_t, z, cand=cand):
                if not len(cand):
                    return 1.0
                Xz = self._X(z)
                return float(np.min(np.linalg.norm(Xz[cand[:, 1]] - Xz[cand[:, 0]], axis=1)) - self.r_join)

            def g_leave(_t, z, nf=nf):
                if not len(nf.edges):
                    return 1.0
                Xz = self._X(z)
                return float(self.r - np.max(np.linalg.norm(Xz[nf.J] - Xz[nf.I], axis=1)))

            def g_skin(_t, z, X0=X0):
                return float(0.5 * self.skin * self.r - np.max(np.linalg.norm(self._X(z) - X0, axis=1)))

            for g in (g_join, g_leave, g_skin):
                g.terminal, g.direction = True, -1
            te_eval = t_eval[(t_eval >= t) & (t_eval <= t_end)]
            res = solve_ivp(nf.rhs, (t, t_end), z0, method=self.method, rtol=rtol, atol=atol, t_eval=te_eval,
                            events=[g_join, g_leave, g_skin])
            self.nfev += nf.nfev
            restarts += 1
            Y = np.asarray(res.y, dtype=float).reshape(len(z0), -1)
            for k in range(Y.shape[1]):
                if not samples or res.t[k] > samples[-1][0]:
                    samples.append((res.t[k], Y[:3 * n, k].copy()))
                    easp.append(self._e_asp(nf, Y[:, k]))
            if res.status != 1:  # reached t_end (or failed)
                if res.status < 0:
                    raise RuntimeError(res.message)
                break
            which = next(i for i, te in enumerate(res.t_events) if len(te))
            t = float(res.t_events[which][0])
            ze = res.y_events[which][0]
            xyz = ze[:3 * n].copy()
            edges = {tuple(e): float(dv) for e, dv in zip(E.tolist(), ze[3 * n:])}
            Xe = self._X(ze)
            if which == 0:
                mu_c = np.linalg.norm(Xe[cand[:, 1]] - Xe[cand[:, 0]], axis=1)
                for q in cand[mu_c <= mu_c.min() + 1e-12].tolist():
                    edges[tuple(q)] = self.d_nom
                    joins += 1
            elif which == 1:
                mu_e = np.linalg.norm(Xe[nf.J] - Xe[nf.I], axis=1)
                for q in E[mu_e >= mu_e.max() - 1e-12].tolist():
                    del edges[tuple(q)]
                    leaves += 1
        return {"joins": joins, "leaves": leaves, "restarts": restarts, "nfev": self.nfev,
                "t": np.array([s_[0] for s_ in samples]), "samples": np.array([s_[1] for s_ in samples]),
                "E_asp": np.array(easp), "edges_final": sorted(edges)}

    def _e_asp(self, nf, z):
        if not len(nf.edges):
            return 0.0
        X = self._X(z)
        mu, _s, Ds = nf.edge_terms(X, z[3 * self.n:])[:3]
        return float(np.sum((mu - Ds) ** 2) / (len(nf.edges) + 1))
