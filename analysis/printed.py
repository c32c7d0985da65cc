"""The paper's printed equations, encoded **as they stand in the paper**, as data.

Each entry is a chain of sides ``A = B = C ...``; side 0 is usually the derived quantity the equation
speaks about (computed by :class:`analysis.instance.Instance` from the model by differentiation), the
other sides are the printed right-hand sides, built from the paper's notation:

``dPde(i,j)`` = dP_i/de_ij (at fixed mu), ``dPdmu`` = dP_i/dmu_ij (at fixed s), ``o_mu(i,j)`` =
(X_j - X_i)/mu_ij, ``N(i)`` = |N_i|, ``E(i)`` = G_i H_i o_i^T, ``Xdot(i)``, ``esum`` (edge sums under a
convention), ``asum`` (sums over agents). Printed typos are kept (e.g. the sign inside tanh of K_ij);
where a reading is ambiguous, each reading is its own entry, named ``label~reading``.
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from . import model as M
from .terms import PDOT_SUM, VDOT, X_PART, PerAgent, PerPair, asum, esum


@dataclass(frozen=True)
class PrintedEquation:
    label: str
    ref: str
    latex: str
    sides: tuple  # ((name, side), ...): side is an analysis.terms PerPair, PerAgent or Lin
    potentials: tuple = ("quadratic",)
    uses_convention: bool = False
    note: str = ""


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1]


def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1])


def _ed(inst, attr, i, j):
    return inst.edge(attr, i, j)


def _u(inst, i, j):
    return inst.d(i, j) - M.D_NOM


def _ds_dd_printed(inst, i, j):
    """ds_ij/dd_ij as eq. (sij_dot) prints it (the factor before d_ij-dot)."""
    u = _u(inst, i, j)
    return sp.exp(M.LAM * sp.tanh(u / 2)) * 2 * M.LAM * sp.exp(-u) / (1 + sp.exp(-u)) ** 2


def _s_dot_printed_1(inst, i, j):
    return _ds_dd_printed(inst, i, j) * inst.rates[inst.d(i, j)]


def _s_dot_printed_2(inst, i, j):
    u = _u(inst, i, j)
    return (sp.exp(M.LAM * sp.tanh(u / 2)) * 2 * M.LAM * sp.exp(-u) / (1 + sp.exp(-u)) ** 2
            * sp.tanh(_ed(inst, "e", i, j) / 2))


def _K_printed(inst, i, j):
    u = _u(inst, i, j)
    return sp.exp(M.LAM * sp.tanh(-u / 2)) * 2 * M.LAM * sp.exp(-u) / (1 + sp.exp(-u)) ** 2


def _H_printed(inst, i, j):
    return _ed(inst, "g_e", i, j) * sp.tanh(_ed(inst, "e", i, j) / 2)


def _mu_dot_printed(inst, i, j):
    return _dot(inst.o_mu(i, j), _sub(inst.Xdot[j], inst.Xdot[i]))


def _X_dot_printed(inst, i):
    """X_i' as printed before eq. (term_1): -(K_f/N_i) H_i o_i^T o_i H_i G_i^T."""
    HG, o = inst.Hmul(i, inst.G[i]), inst.o(i)
    return tuple(-M.K_F / inst.N(i) * inst.Hmul(i, o)[c] * _dot(o, HG) for c in range(2))


def _cos_sin_atan2(inst, i, j):
    """(cos beta_ij, sin beta_ij) with beta_ij = atan2(X_j,y - X_i,y, X_j,x - X_i,x), the quadrant kept."""
    b = sp.atan2(inst.X[j][1] - inst.X[i][1], inst.X[j][0] - inst.X[i][0])
    return sp.cos(b), sp.sin(b)


def _s_dot(inst, i, j):
    return inst.ddt(_ed(inst, "s", i, j))


def _term1_agent_sum():
    return -asum(lambda inst, i: 2 * M.K_F / inst.N(i) * inst.E[i] ** 2)


EQUATIONS: tuple[PrintedEquation, ...] = (
    PrintedEquation(
        "sij_dot", "eq. (sij_dot)",
        r"\dot s_{ij} = e^{\lambda\tanh(\frac{d_{ij}-d_{nom}}{2})}\frac{2\lambda e^{-(d_{ij}-d_{nom})}}"
        r"{(1+e^{-(d_{ij}-d_{nom})})^2}\dot d_{ij} = \dots\tanh(\frac{e_{ij}}{2})",
        (("derived ds/dt", PerPair(_s_dot)), ("printed, line 1", PerPair(_s_dot_printed_1)),
         ("printed, line 2", PerPair(_s_dot_printed_2)))),
    PrintedEquation(
        "K_ij", "eq. after (term_1): K_ij",
        r"K_{ij} = \frac{ds_{ij}}{dd_{ij}} = e^{\lambda\tanh(\frac{d_{nom}-d_{ij}}{2})}"
        r"\frac{2\lambda e^{-(d_{ij}-d_{nom})}}{(1+e^{-(d_{ij}-d_{nom})})^2}",
        (("derived ds/dd", PerPair(lambda inst, i, j: _ed(inst, "K", i, j))),
         ("printed K_ij", PerPair(_K_printed))),
        note="the printed exponent has tanh((d_nom - d)/2), the opposite sign of eq. (sij)"),
    PrintedEquation(
        "K_ij~sign", "eq. after (term_1): K_ij with the exponent of eq. (sij)",
        r"K_{ij} = \frac{ds_{ij}}{dd_{ij}} = e^{\lambda\tanh(\frac{d_{ij}-d_{nom}}{2})}"
        r"\frac{2\lambda e^{-(d_{ij}-d_{nom})}}{(1+e^{-(d_{ij}-d_{nom})})^2}",
        (("derived ds/dd", PerPair(lambda inst, i, j: _ed(inst, "K", i, j))),
         ("K_ij as eq. (sij_dot) line 1", PerPair(_ds_dd_printed)))),
    PrintedEquation(
        "H_ij", "eq. after (term_1): H_ij",
        r"H_{ij} = \frac{\partial P_i}{\partial e_{ij}}\dot d_{ij} = \frac{\partial P_i}{\partial e_{ij}}\tanh(\frac{e_{ij}}{2})",
        (("dP/de . derived d-dot", PerPair(lambda inst, i, j: _ed(inst, "g_e", i, j) * inst.rates[inst.d(i, j)])),
         ("printed H_ij", PerPair(_H_printed))), potentials=("quadratic", "log_barrier")),
    PrintedEquation(
        "mu_dot", "eq. after (sij_dot)",
        r"\dot\mu_{ij} = \frac{X_j-X_i}{\|X_j-X_i\|}(\dot X_j - \dot X_i)",
        (("derived d mu/dt", PerPair(lambda inst, i, j: inst.ddt(_ed(inst, "mu", i, j)))),
         ("printed", PerPair(_mu_dot_printed)))),
    PrintedEquation(
        "beta", "eq. (beta)",
        r"\vec o_{\mu_{ij}} = [\cos\beta_{ij}, \sin\beta_{ij}],\ \beta_{ij} = \tan^{-1}\frac{X_{j,y}-X_{i,y}}{X_{j,x}-X_{i,x}}",
        (("(X_j - X_i)/mu_ij", PerPair(lambda inst, i, j: inst.o_mu(i, j))),
         ("printed (cos beta, sin beta)", PerPair(lambda inst, i, j: (
             sp.cos(sp.atan((inst.X[j][1] - inst.X[i][1]) / (inst.X[j][0] - inst.X[i][0]))),
             sp.sin(sp.atan((inst.X[j][1] - inst.X[i][1]) / (inst.X[j][0] - inst.X[i][0]))))))),
        note="tan^-1 of a quotient loses the quadrant; atan2 would be exact"),
    PrintedEquation(
        "beta~atan2", "eq. (beta) with the two-argument inverse tangent",
        r"\vec o_{\mu_{ij}} = [\cos\beta_{ij}, \sin\beta_{ij}],\ "
        r"\beta_{ij} = \mathrm{atan2}(X_{j,y}-X_{i,y},\, X_{j,x}-X_{i,x})",
        (("(X_j - X_i)/mu_ij", PerPair(lambda inst, i, j: inst.o_mu(i, j))),
         ("(cos beta, sin beta), beta = atan2", PerPair(_cos_sin_atan2)))),
    PrintedEquation(
        "e_dot", "eq. (e_dot)",
        r"\dot e_{ij} = \frac{\partial e_{ij}}{\partial\mu_{ij}}\dot\mu_{ij} + \frac{\partial e_{ij}}{\partial s_{ij}}\dot s_{ij}"
        r" = \dot\mu_{ij} - d_{nom}\dot s_{ij}",
        (("derived de/dt", PerPair(lambda inst, i, j: inst.ddt(_ed(inst, "e", i, j)))),
         ("printed", PerPair(lambda inst, i, j: _mu_dot_printed(inst, i, j) - M.D_NOM * _s_dot(inst, i, j)))),
        potentials=("quadratic", "log_barrier")),
    PrintedEquation(
        "dPdX", "text before eq. (V_dot)",
        r"\frac{\partial P_i}{\partial X_i} = -\sum_{(i,j)\in\mathcal E}\frac{\partial P_i}{\partial e_{ij}}\vec o_{\mu_{ij}}",
        (("derived dP_i/dX_i", PerAgent(lambda inst, i: tuple(inst.G[i]))),
         ("printed", PerAgent(nsum=lambda inst, i, j: tuple(-_ed(inst, "g_e", i, j) * inst.o_mu(i, j)[c] for c in range(2))))),
        potentials=("quadratic", "log_barrier"),
        note="for the log-barrier potential dP/de at fixed mu is not dP/dmu"),
    PrintedEquation(
        "symmetry", "eq. (symmetry)",
        r"e_{ij} = e_{ji},\ \vec o_{\mu_{ij}} = -\vec o_{\mu_{ji}},\ \frac{\partial P_i}{\partial e_{ij}} = \frac{\partial P_j}{\partial e_{ji}}",
        (("e_ij, o_ij, dP_i/de_ij", PerPair(lambda inst, i, j: (_ed(inst, "e", i, j), *inst.o_mu(i, j), _ed(inst, "g_e", i, j)))),
         ("e_ji, -o_ji, dP_j/de_ji", PerPair(lambda inst, i, j: (_ed(inst, "e", j, i), *(-c for c in inst.o_mu(j, i)),
                                                                   _ed(inst, "g_e", j, i))))),
        potentials=("quadratic", "log_barrier")),
    PrintedEquation(
        "state_z_dot", "eq. (state_z_dot)",
        r"\dot z_{i3} = -\cos\theta_i\sin\theta_i\dot\theta_i,\ \dot z_{i4} = \cos\theta_i\sin\theta_i\dot\theta_i",
        (("derived d/dt (cos th, sin th)", PerAgent(lambda inst, i: (inst.ddt(sp.cos(inst.th[i])), inst.ddt(sp.sin(inst.th[i]))))),
         ("printed", PerAgent(lambda inst, i: (-sp.cos(inst.th[i]) * sp.sin(inst.th[i]) * inst.omega[i],
                                                 sp.cos(inst.th[i]) * sp.sin(inst.th[i]) * inst.omega[i])))),
        note="the time derivative of cos(theta_i) is -sin(theta_i) theta_i-dot: the printed entries carry an extra "
             "factor cos(theta_i), resp. sin(theta_i)"),
    PrintedEquation(
        "state_z_dot~chain_rule", "eq. (state_z_dot) differentiated by the chain rule",
        r"\dot z_{i3} = -\sin\theta_i\,\dot\theta_i,\ \dot z_{i4} = \cos\theta_i\,\dot\theta_i",
        (("derived d/dt (cos th, sin th)", PerAgent(lambda inst, i: (inst.ddt(sp.cos(inst.th[i])), inst.ddt(sp.sin(inst.th[i]))))),
         ("chain rule", PerAgent(lambda inst, i: (-sp.sin(inst.th[i]) * inst.omega[i], sp.cos(inst.th[i]) * inst.omega[i]))))),
    PrintedEquation(
        "v_dot_expres", "eq. (v_dot_expres)",
        r"\dot V = \sum_i\dot P_i + \sum_i(-\cos\theta_i\sin\theta_i\dot\theta + \cos\theta_i\sin\theta_i\dot\theta)"
        r" = \sum_{(i,j)\in\mathcal E}\frac{\partial P_i}{\partial e_{ij}}\dot e_{ij}",
        (("derived dV/dt", VDOT),
         ("sum_i P_i' + 0", PDOT_SUM + asum(
             lambda inst, i: -sp.cos(inst.th[i]) * sp.sin(inst.th[i]) * inst.omega[i] + sp.cos(inst.th[i]) * sp.sin(inst.th[i]) * inst.omega[i])),
         ("edge sum", esum(lambda inst, i, j: _ed(inst, "g_e", i, j) * inst.ddt(_ed(inst, "e", i, j))))),
        uses_convention=True),
    PrintedEquation(
        "V_dot", "eq. (V_dot)",
        r"\dot V = \sum_{(i,j)}\frac{\partial P_i}{\partial e_{ij}}(\dot\mu_{ij} - d_{nom}\dot s_{ij}) = "
        r"\sum_{(i,j)}\frac{\partial P_i}{\partial e_{ij}}\vec o_{\mu_{ij}}(\dot X_j-\dot X_i) - d_{nom}\frac{\partial P_i}{\partial e_{ij}}\dot s_{ij}",
        (("derived dV/dt", VDOT),
         ("line 2", esum(lambda inst, i, j: _ed(inst, "g_e", i, j) * (
             inst.ddt(_ed(inst, "mu", i, j)) - M.D_NOM * _s_dot(inst, i, j)))),
         ("line 3", esum(lambda inst, i, j: _ed(inst, "g_e", i, j) * (
             _mu_dot_printed(inst, i, j) - M.D_NOM * _s_dot(inst, i, j))))),
        uses_convention=True),
    PrintedEquation(
        "V_dot_conn", "eq. (V_dot_conn)",
        r"\dot V = \sum_{(i,j)\in\mathcal E}\frac{\partial P_i}{\partial\mu_{ij}}\dot\mu_{ij} + \frac{\partial P_i}{\partial s_{ij}}\dot s_{ij}",
        (("derived dV/dt", VDOT),
         ("printed", esum(lambda inst, i, j: _ed(inst, "g_mu", i, j) * inst.ddt(_ed(inst, "mu", i, j))
                          + _ed(inst, "g_s", i, j) * _s_dot(inst, i, j)))),
        potentials=("quadratic", "log_barrier"), uses_convention=True),
    PrintedEquation(
        "term_1_1", "eq. (term_1_1)",
        r"\sum_{(i,j)}\frac{\partial P_i}{\partial e_{ij}}\vec o_{\mu_{ij}}(\dot X_j-\dot X_i) = -2\sum_{(i,j)}\frac{\partial P_i}{\partial e_{ij}}"
        r"\vec o_{\mu_{ij}}\dot X_i = 2\sum_{(i,j)}\frac{\partial P_i}{\partial X_i}\dot X_i",
        (("line 1", esum(lambda inst, i, j: _ed(inst, "g_e", i, j) * _mu_dot_printed(inst, i, j))),
         ("line 2", -2 * esum(lambda inst, i, j: _ed(inst, "g_e", i, j) * _dot(inst.o_mu(i, j), inst.Xdot[i]))),
         ("line 3", 2 * esum(lambda inst, i, j: _dot(inst.G[i], inst.Xdot[i])))),
        uses_convention=True,
        note="summed over edges, the last line counts each agent's term N_i times; it is a sum over agents"),
    PrintedEquation(
        "term_1_1~agent_sum", "eq. (term_1_1), last sum read over agents",
        r"\dots = 2\sum_{i\in\mathcal V}\frac{\partial P_i}{\partial X_i}\dot X_i",
        (("line 1", esum(lambda inst, i, j: _ed(inst, "g_e", i, j) * _mu_dot_printed(inst, i, j))),
         ("2 sum_i G_i X_i'", 2 * asum(lambda inst, i: _dot(inst.G[i], inst.Xdot[i])))),
        uses_convention=True),
    PrintedEquation(
        "X_dot", "eq. before (term_1)",
        r"\dot X_i = \nabla^2 J_i [\cos\theta_i, \sin\theta_i]^\top v_i = -\frac{K_f}{N_i}\nabla^2J_i\vec o_i^\top\vec o_i\nabla^2J_i(\frac{\partial P_i}{\partial X_i})^\top",
        (("derived X_i'", PerAgent(lambda inst, i: tuple(inst.Xdot[i]))),
         ("printed", PerAgent(_X_dot_printed))),
        potentials=("quadratic", "log_barrier")),
    PrintedEquation(
        "term_1", "eq. (term_1)",
        r"\sum_{(i,j)}\frac{\partial P_i}{\partial\mu_{ij}}\vec o_{\mu_{ij}}(\dot X_j-\dot X_i) = -\sum_{(i,j)\in\mathcal E}\frac{2K_f}{N_i}"
        r"(\frac{\partial P_i}{\partial X_i}\nabla^2J_i\vec o_i^\top)^2",
        (("line 1", esum(lambda inst, i, j: _ed(inst, "g_mu", i, j) * _mu_dot_printed(inst, i, j))),
         ("printed", -esum(lambda inst, i, j: 2 * M.K_F / inst.N(i) * inst.E[i] ** 2))),
        potentials=("quadratic", "log_barrier"), uses_convention=True,
        note="the summand depends on i only; summed over edges it is counted N_i times"),
    PrintedEquation(
        "term_1~agent_sum", "eq. (term_1) with the right-hand sum over agents",
        r"\sum_{(i,j)}\frac{\partial P_i}{\partial\mu_{ij}}\vec o_{\mu_{ij}}(\dot X_j-\dot X_i) = -\sum_{i\in\mathcal V}\frac{2K_f}{N_i}"
        r"(\frac{\partial P_i}{\partial X_i}\nabla^2J_i\vec o_i^\top)^2",
        (("line 1", esum(lambda inst, i, j: _ed(inst, "g_mu", i, j) * _mu_dot_printed(inst, i, j))),
         ("agent sum", _term1_agent_sum())),
        potentials=("quadratic", "log_barrier"), uses_convention=True),
    PrintedEquation(
        "term_2", "eq. (term_2) and the line before it",
        r"\sum_{(i,j)}\frac{\partial P_i}{\partial e_{ij}}\dot s_{ij} = \sum_{(i,j)}\frac{\partial P_i}{\partial e_{ij}}\frac{ds_{ij}}{dd_{ij}}\dot d_{ij} = \sum_{(i,j)} H_{ij}K_{ij}",
        (("derived", esum(lambda inst, i, j: _ed(inst, "g_e", i, j) * _s_dot(inst, i, j))),
         ("chain rule", esum(lambda inst, i, j: _ed(inst, "g_e", i, j) * _ed(inst, "K", i, j) * inst.rates[inst.d(i, j)])),
         ("printed H K", esum(lambda inst, i, j: _H_printed(inst, i, j) * _K_printed(inst, i, j)))),
        potentials=("quadratic", "log_barrier"), uses_convention=True,
        note="K_ij here is the printed expression of K_ij, whose exponent has the wrong sign; with K_ij = ds_ij/dd_ij it holds"),
    PrintedEquation(
        "term_2~K_is_ds_dd", "eq. (term_2) with K_ij = ds_ij/dd_ij, the first equality of its definition",
        r"\sum_{(i,j)}\frac{\partial P_i}{\partial e_{ij}}\dot s_{ij} = \sum_{(i,j)}\frac{\partial P_i}{\partial e_{ij}}"
        r"\frac{ds_{ij}}{dd_{ij}}\dot d_{ij} = \sum_{(i,j)} H_{ij}\frac{ds_{ij}}{dd_{ij}}",
        (("derived", esum(lambda inst, i, j: _ed(inst, "g_e", i, j) * _s_dot(inst, i, j))),
         ("chain rule", esum(lambda inst, i, j: _ed(inst, "g_e", i, j) * _ed(inst, "K", i, j) * inst.rates[inst.d(i, j)])),
         ("H ds/dd", esum(lambda inst, i, j: _H_printed(inst, i, j) * _ed(inst, "K", i, j)))),
        potentials=("quadratic", "log_barrier"), uses_convention=True),
    PrintedEquation(
        "V_dot_final", "eq. (V_dot_final)",
        r"\dot V = -\sum_{(i,j)\in\mathcal E}\frac{2K_f}{N_i}(\frac{\partial P_i}{\partial X_i}\nabla^2J_i\vec o_i^\top)^2 - d_{nom}\sum_{(i,j)\in\mathcal E}H_{ij}K_{ij}",
        (("derived dV/dt", VDOT),
         ("printed", -esum(lambda inst, i, j: 2 * M.K_F / inst.N(i) * inst.E[i] ** 2)
          - M.D_NOM * esum(lambda inst, i, j: _H_printed(inst, i, j) * _K_printed(inst, i, j)))),
        potentials=("quadratic", "log_barrier"), uses_convention=True,
        note="it inherits the slips of eqs. (term_1) and (K_ij): the first sum is over agents and K_ij is ds_ij/dd_ij"),
    PrintedEquation(
        "V_dot_final~K_from_sij_dot", "eq. (V_dot_final) with K_ij = ds/dd as in eq. (sij_dot)",
        r"\dots - d_{nom}\sum H_{ij}\,ds_{ij}/dd_{ij}",
        (("derived dV/dt", VDOT),
         ("printed first term, corrected K", -esum(lambda inst, i, j: 2 * M.K_F / inst.N(i) * inst.E[i] ** 2)
          - M.D_NOM * esum(lambda inst, i, j: _H_printed(inst, i, j) * _ed(inst, "K", i, j)))),
        potentials=("quadratic", "log_barrier"), uses_convention=True),
    PrintedEquation(
        "V_dot_final~agent_sum", "eq. (V_dot_final) with the first sum over agents and K = ds/dd",
        r"\dot V = -\sum_{i\in\mathcal V}\frac{2K_f}{N_i}E_i^2 - d_{nom}\sum_{(i,j)} H_{ij}\,ds_{ij}/dd_{ij}",
        (("derived dV/dt", VDOT),
         ("agent sum", _term1_agent_sum()
          - M.D_NOM * esum(lambda inst, i, j: _H_printed(inst, i, j) * _ed(inst, "K", i, j)))),
        potentials=("quadratic", "log_barrier"), uses_convention=True),
    PrintedEquation(
        "E_i", "eq. (E_i)",
        r"E_i := \frac{\partial P_i}{\partial X_i}\nabla^2J_i\vec o_i^\top = -\frac{\partial P_i}{\partial e_{ij}}\vec o_{\mu_{ij}}\nabla^2J_i\vec o_i^\top",
        (("E_i", PerPair(lambda inst, i, j: inst.E[i])),
         ("printed, for each neighbour j", PerPair(lambda inst, i, j: -_ed(inst, "g_e", i, j) * _dot(inst.o_mu(i, j), inst.Hmul(i, inst.o(i)))))),
        note="the printed right-hand side has no sum over j"),
    PrintedEquation(
        "E_i~summed", "eq. (E_i) with an implied sum over j in N_i",
        r"E_i = -\sum_{j\in\mathcal N_i}\frac{\partial P_i}{\partial e_{ij}}\vec o_{\mu_{ij}}\nabla^2J_i\vec o_i^\top",
        (("E_i", PerAgent(lambda inst, i: inst.E[i])),
         ("summed", PerAgent(nsum=lambda inst, i, j: -_ed(inst, "g_e", i, j) * _dot(inst.o_mu(i, j), inst.Hmul(i, inst.o(i))))))),
    PrintedEquation(
        "V_dot_X_part", "eq. (V_dot) first term = eq. (term_1) (derived check of the X-part)",
        r"\sum_i \frac{\partial V}{\partial X_i}\dot X_i = -\sum_i \frac{2K_f}{N_i}E_i^2",
        (("derived X-part", X_PART), ("agent sum", _term1_agent_sum())),
        potentials=("quadratic", "log_barrier")),
)

EQUATION_LABELS = tuple(e.label for e in EQUATIONS)
