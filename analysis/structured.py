"""A structured symbolic proof of the closed form of dV/dt (eq. V_dot_final, agent-sum reading).

Expanding dV/dt in one piece is beyond sympy's reach for the log barrier, so the identity is split into
lemmas that are each small enough to be proved symbolically, on the generic-field instances:

  L1  dV/dX_i = 2 G_i                      (each edge enters P_i and P_j; G_i = dP_i/dX_i)
  L2  dV/dd_e = -d_nom K_e ((dp/de)_ij + (dp/de)_ji)    (V depends on d only through s)
  L3  dV/dtheta_i = 0                      (the z3^2 + z4^2 terms are constant)
  L4  with G_i replaced by free symbols g_i, the kinematics X_i' = H_i o_i^T v_i and the controller give
      sum_i 2 g_i . X_i' = -sum_i (2 k_f/N_i) (o_i H_i g_i^T)^2   (a polynomial identity)

Together: V' = sum_i dV/dX_i . X_i' + sum_e dV/dd_e d_e' + sum_i dV/dtheta_i omega_i
             = -sum_i (2 k_f/N_i) E_i^2 - d_nom sum_{ordered (i,j)} (dp/de)_ij K_ij d'_ij.
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from . import model as M
from .generic import canonical_zero as _canonical_zero  # one zero test for every symbolic proof
from .instance import Instance, standard_instances


@dataclass(frozen=True)
class Lemma:
    name: str
    instance: str
    proved: bool
    detail: str


def _lemmas(inst: Instance) -> list[Lemma]:
    out = []
    V = inst.V
    for i in range(inst.n):
        ok = all(_canonical_zero(sp.diff(V, inst.X[i][c]) - 2 * inst.G[i][c]) for c in range(2))
        out.append(Lemma(f"L1 dV/dX_{i} = 2 G_{i}", inst.name, ok, "sympy expand with canonical square roots"))
    for (i, j), d in inst.dsym.items():
        K = inst.edge("K", i, j)
        rhs = -M.D_NOM * K * (inst.edge("g_e", i, j) + inst.edge("g_e", j, i))
        ok = _canonical_zero(sp.diff(V, d) - rhs)
        out.append(Lemma(f"L2 dV/dd_{i}{j}", inst.name, ok, "sympy expand with canonical square roots"))
    for i in range(inst.n):
        ok = sp.simplify(sp.diff(V, inst.th[i])) == 0
        out.append(Lemma(f"L3 dV/dtheta_{i} = 0", inst.name, ok, "sympy simplify"))
    g = [sp.symbols(f"g_{i}x g_{i}y", real=True) for i in range(inst.n)]
    lhs, rhs = sp.Integer(0), sp.Integer(0)
    for i in range(inst.n):
        hxx, hxy, hyy = inst.Hm[i]
        sub = {M.TH: inst.th[i], M.HXX: hxx, M.HXY: hxy, M.HYY: hyy, M.GX: g[i][0], M.GY: g[i][1],
               M.NI: max(inst.N(i), 1)}
        v = inst.model.agent.v.subs(sub)
        E = inst.model.agent.E.subs(sub)
        Xd = inst.Hmul(i, (v * sp.cos(inst.th[i]), v * sp.sin(inst.th[i])))
        lhs += 2 * (g[i][0] * Xd[0] + g[i][1] * Xd[1])
        rhs += -2 * M.K_F / max(inst.N(i), 1) * E**2
    out.append(Lemma("L4 agent term (G opaque)", inst.name, sp.expand(lhs - rhs) == 0, "polynomial identity, sympy expand"))
    return out


def prove_vdot_closed_form(potential: str) -> list[Lemma]:
    """All lemmas on the standard instances (path P3, triangle K3) for the ASP with ``potential``."""
    model = M.build_model("cubic", "asp", potential)  # the field is generic in the instances
    return [lem for inst in standard_instances(model) for lem in _lemmas(inst)]
