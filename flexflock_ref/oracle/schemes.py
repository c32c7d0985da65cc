"""Fixed-step schemes and the reference's discrete map under each of them.

Robot code runs the controller at a fixed rate, with forward Euler (the Robotarium steps at 0.033 s)
or a Runge-Kutta method. The discrete map of a scheme is composed here, symbolically in CasADi, from
the closed loop's generated right-hand side (:func:`analysis.system.build_system`, or a mistake's
variant of it from :mod:`.pointoracle`): the equations are not written again, only the scheme's
Butcher tableau is data (:mod:`.tableaus`). ``rk4`` agrees with CasADi's own ``simpleRK`` (tested).

    k_s = f(z + dt sum_{q<s} a_sq k_q, p),   z_next = z + dt sum_s b_s k_s

A *step function* is ``F(z, p, dt) -> z_next`` on one fixed graph; :func:`step_function` caches one
per (model, N, edges, mistake, scheme).
"""
from __future__ import annotations

from functools import lru_cache
from typing import TYPE_CHECKING

import casadi as ca

from .pointoracle import rhs_function_of
from .tableaus import SCHEMES, Scheme, get_scheme

__all__ = ["SCHEMES", "Scheme", "discrete_map", "get_scheme", "replay_function", "rollout_function",
           "step_function"]

if TYPE_CHECKING:
    from analysis.model import Model


def discrete_map(rhs: ca.Function, scheme: Scheme, name: str = "step") -> ca.Function:
    """``F(z, p, dt) -> z_next``: one step of ``scheme`` on the vector field ``rhs(z, p)``.

    Parameters
    ----------
    rhs : casadi.Function
        (z (nz,), p (np,)) -> f (nz,).
    """
    z, p, dt = ca.SX.sym("z", rhs.size1_in(0)), ca.SX.sym("p", rhs.size1_in(1)), ca.SX.sym("dt")
    ks = []
    for row in scheme.a:
        arg = z
        for coef, k in zip(row, ks):
            if coef:
                arg = arg + dt * coef * k
        ks.append(rhs(arg, p))
    incr = 0
    for coef, k in zip(scheme.b, ks):
        if coef:
            incr = incr + coef * k
    return ca.Function(name, [z, p, dt], [z + dt * incr], ["z", "p", "dt"], ["z_next"])


@lru_cache(maxsize=512)
def step_function(model: Model, n: int, edges: tuple, mutation: str, scheme: str) -> ca.Function | None:
    """The discrete map of ``scheme`` for the closed loop on ``edges`` under ``mutation`` (None: the
    mistake cannot show for this model)."""
    rhs = rhs_function_of(model, n, tuple(edges), mutation)
    if rhs is None:
        return None
    return discrete_map(rhs, get_scheme(scheme), f"{scheme}_{mutation}")


@lru_cache(maxsize=128)
def rollout_function(model: Model, n: int, edges: tuple, scheme: str, substeps: int, steps: int) -> ca.Function:
    """``R(z0, p, dt) -> Z (nz, steps)``: ``steps`` outputs, each after ``substeps`` steps of the reference
    map on a fixed graph (CasADi ``mapaccum``: one call for the whole rollout)."""
    F = step_function(model, n, tuple(edges), "reference", scheme)
    block = F if substeps == 1 else F.fold(substeps)  # fold: the last of ``substeps`` accumulated steps
    return block.mapaccum("rollout", steps, [0], [0])


@lru_cache(maxsize=256)
def replay_function(model: Model, n: int, edges: tuple, mutation: str, scheme: str, substeps: int, samples: int,
                    carry_d: bool) -> ca.Function | None:
    """The replay of ``samples`` sample intervals on a fixed graph in one CasADi call.

    ``carry_d`` False: ``R(Z, p, dt) -> Z_next``, columns are states (nz, samples), each advanced by
    ``substeps`` steps. ``carry_d`` True: ``R(d0, Q, p, dt) -> (D, Q_next)``: positions and headings
    Q (3N, samples) come from the trace, d is carried from each prediction to the next (``mapaccum``).
    None when the mistake cannot show for this model.
    """
    F = step_function(model, n, tuple(edges), mutation, scheme)
    if F is None:
        return None
    block = F if substeps == 1 else F.fold(substeps)
    if not carry_d:
        return block.map(samples)
    m = F.size1_in(0) - 3 * n
    d, q, p, dt = ca.SX.sym("d", m), ca.SX.sym("q", 3 * n), ca.SX.sym("p", 4), ca.SX.sym("dt")
    z = block(ca.vertcat(q, d), p, dt)
    G = ca.Function("carry", [d, q, p, dt], [z[3 * n:], z[:3 * n]], ["d", "q", "p", "dt"], ["d_next", "q_next"])
    return G.mapaccum("replay", samples, [0], [0])
