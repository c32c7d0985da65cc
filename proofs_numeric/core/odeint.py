"""Integrating a plain CasADi ODE function with CVODES (used by the equilibrium and feasibility searches)."""
from __future__ import annotations

import casadi as ca
import numpy as np

from flexflock_ref.callbacks import call  # a callback's error (Ctrl-C) is raised, not a RuntimeError


def integrate(fn: ca.Function, z0, times, *, rtol: float = 1e-9, atol: float = 1e-11, p=None) -> np.ndarray:
    """Integrate z' = fn(z) (or fn(z, p)) with CasADi CVODES; returns the states at ``times[1:]``.

    Returns
    -------
    np.ndarray, shape (len(times) - 1, nz)
    """
    nz = fn.size1_in(0)
    z = ca.MX.sym("z", nz)
    dae = {"x": z, "ode": fn(z)} if p is None else {"x": z, "p": ca.MX.sym("p", fn.size1_in(1))}
    if p is not None:
        dae["ode"] = fn(z, dae["p"])
    f0 = np.asarray(fn(np.asarray(z0, float)) if p is None else fn(np.asarray(z0, float), p)).ravel()
    if not np.all(np.isfinite(f0)):  # e.g. mu >= r in the log-barrier: outside the model's domain
        raise RuntimeError("right-hand side not finite at the initial state")
    F = ca.integrator("F", "cvodes", dae, float(times[0]), [float(t) for t in times[1:]],
                      {"abstol": atol, "reltol": rtol, "max_num_steps": 500000})
    out = call(F, x0=np.asarray(z0, float), **({} if p is None else {"p": np.asarray(p, float)}))
    return np.asarray(out["xf"]).T
