"""An independent implementation of the closed loop, written from the paper's equations.

It imports nothing from ``analysis`` or ``flexflock_ref``: it reads the scenario TOML itself and
integrates with ``scipy.integrate.solve_ivp``. Static graphs only (complete or an edge list; a radius
scenario only with an explicit ``edges`` argument, for evaluating the right-hand side at one state).

    X_i = grad J(x_i, y_i),  mu_ij = |X_j - X_i|,  s_ij = exp(lambda tanh((d_ij - d_nom)/2)),
    e_ij = mu_ij - d_nom s_ij,  d_ij' = tanh(e_ij / 2),
    P_i = sum_{j in N_i} p(e_ij, mu_ij),  G_i = dP_i/dX_i,
    v_i = -(k_f/N_i) o_i H_i G_i,  omega_i = (k_f/N_i) o_i^perp H_i G_i,
    o_i = (cos th, sin th),  o_i^perp = (sin th, -cos th)
"""
from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp


def _grad_hess(field, x, y):
    """X (N, 2) and Hessian entries (N, 3) = (J_xx, J_xy, J_yy)."""
    if field == "quadratic":      # J = -x^2 - y^2
        X = np.stack([-2 * x, -2 * y], axis=1)
        H = np.stack([np.full_like(x, -2.0), np.zeros_like(x), np.full_like(x, -2.0)], axis=1)
    elif field == "cubic":        # J = -y^3 - 2 (x^2 + y)
        X = np.stack([-4 * x, -3 * y**2 - 2], axis=1)
        H = np.stack([np.full_like(x, -4.0), np.zeros_like(x), -6 * y], axis=1)
    else:
        raise ValueError(field)
    return X, H


class PaperFlock:
    """The closed loop of one scenario (read from its TOML file)."""

    def __init__(self, toml_path, edges=None):
        cfg = tomllib.loads(Path(toml_path).read_text())
        m, g, ini, run = cfg["model"], cfg["graph"], cfg["initial"], cfg.get("run", {})
        self.field, self.policy, self.potential = m["field"], m["policy"], m["potential"]
        self.d_nom, self.lam, self.k_f = float(m["d_nom"]), float(m["lambda"]), float(m["k_f"])
        self.r = float(m.get("r", np.inf))
        self.x0, self.y0, self.th0 = (np.array(ini[k], dtype=float) for k in ("x", "y", "theta"))
        self.n = len(self.x0)
        if edges is not None:       # an explicit graph (e.g. one state of a radius graph)
            self.edges = sorted((min(a, b), max(a, b)) for a, b in edges)
        elif g["kind"] == "complete":
            self.edges = [(i, j) for i in range(self.n) for j in range(i + 1, self.n)]
        elif g["kind"] == "edges":
            self.edges = sorted((min(a, b), max(a, b)) for a, b in g["edges"])
        else:
            raise ValueError("the independent simulator handles static graphs only")
        d0 = ini.get("d", self.d_nom)
        self.d0 = np.full(len(self.edges), float(d0)) if np.isscalar(d0) else np.array(d0, dtype=float)
        self.t_end = float(run.get("t_end", 1.0))
        self.samples = int(run.get("samples", 101))

    # ---- the pieces a real implementation would write ---------------------------------------
    def s(self, d):
        if self.policy == "fixed":
            return np.ones_like(d)
        return np.exp(self.lam * np.tanh((d - self.d_nom) / 2))

    def ddot(self, e):
        if self.policy == "fixed":
            return np.zeros_like(e)
        return np.tanh(e / 2)

    def dp_dmu(self, e, mu):
        """d/dmu of the edge potential p(e(mu), mu) at fixed d."""
        if self.potential == "quadratic":          # p = e^2 / 2
            return e
        L = np.log((self.r - mu) * mu)            # p = e^2/2 (L^2 + 1)
        dL = (self.r - 2 * mu) / ((self.r - mu) * mu)
        return e * (L**2 + 1) + e**2 * L * dL

    def gain(self, n_i):
        return self.k_f / n_i

    def controls(self, theta, HG, n_i):
        o = np.stack([np.cos(theta), np.sin(theta)], axis=1)
        o_perp = np.stack([np.sin(theta), -np.cos(theta)], axis=1)
        k = self.gain(n_i)
        return -k * np.sum(o * HG, axis=1), k * np.sum(o_perp * HG, axis=1)

    # ---- assembly ------------------------------------------------------------------------------
    def rhs(self, t, z):
        n = self.n
        x, y, th, d = z[:n], z[n:2 * n], z[2 * n:3 * n], z[3 * n:]
        X, H = _grad_hess(self.field, x, y)
        G = np.zeros((n, 2))
        n_i = np.zeros(n)
        dd = np.zeros(len(self.edges))
        for k, (i, j) in enumerate(self.edges):
            diff = X[j] - X[i]
            mu = np.hypot(diff[0], diff[1])
            e = mu - self.d_nom * self.s(np.array(d[k]))
            dd[k] = self.ddot(np.array(e))
            grad_i = self.dp_dmu(e, mu) * (-diff / mu)   # dmu/dX_i = (X_i - X_j)/mu
            G[i] += grad_i                                # agent i's P_i contains p_ij ...
            G[j] -= grad_i                                # ... and agent j's P_j contains p_ji
            n_i[i] += 1
            n_i[j] += 1
        HG = np.stack([H[:, 0] * G[:, 0] + H[:, 1] * G[:, 1], H[:, 1] * G[:, 0] + H[:, 2] * G[:, 1]], axis=1)
        v, w = self.controls(th, HG, np.maximum(n_i, 1))
        return np.concatenate([v * np.cos(th), v * np.sin(th), w, dd])

    def simulate(self, t_end=None, samples=None):
        t_end = self.t_end if t_end is None else t_end
        samples = self.samples if samples is None else samples
        t = np.linspace(0.0, t_end, samples)
        z0 = np.concatenate([self.x0, self.y0, self.th0, self.d0])
        sol = solve_ivp(self.rhs, (0.0, t_end), z0, t_eval=t, method="DOP853", rtol=1e-11, atol=1e-12)
        if not sol.success:
            raise RuntimeError(sol.message)
        return sol.t, sol.y.T

    # ---- a robot's fixed-rate loop (as on a Robotarium robot: one control update per period) -------
    def step(self, z, dt, scheme):
        """One period of the controller integrated by the robot's fixed-step scheme."""
        def f(zz):
            return self.rhs(0.0, zz)
        if scheme == "euler":
            return z + dt * f(z)
        if scheme == "rk4":
            k1 = f(z)
            k2 = f(z + dt / 2 * k1)
            k3 = f(z + dt / 2 * k2)
            k4 = f(z + dt * k3)
            return z + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        raise ValueError(scheme)

    def simulate_fixed(self, scheme, dt, t_end=None, log_every=1):
        """Fixed-step run: samples every ``log_every`` periods; times are k dt (k an integer)."""
        t_end = self.t_end if t_end is None else t_end
        steps = round(t_end / dt)
        z = np.concatenate([self.x0, self.y0, self.th0, self.d0])
        t, Z = [0.0], [z]
        for k in range(1, steps + 1):
            z = self.step(z, dt, scheme)
            if k % log_every == 0:
                t.append(k * dt)
                Z.append(z)
        return np.array(t), np.array(Z)

    def write_csv(self, path, t, Z, with_d=True):
        n = self.n
        cols = ["t"] + [f"{q}_{i}" for q in ("x", "y", "theta") for i in range(n)]
        if with_d:
            cols += [f"d_{i}_{j}" for i, j in self.edges]
        else:
            Z = Z[:, :3 * n]
        lines = [",".join(cols)] + [",".join(repr(float(v)) for v in (tk, *row)) for tk, row in zip(t, Z)]
        Path(path).write_text("\n".join(lines) + "\n")
