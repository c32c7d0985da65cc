"""The paper's closed loop, derived once in sympy.

Per directed edge (i, j) (eqs. muij, sij, d_dot, D*, eij, neighbor):

    mu = ||X_j - X_i||,  s = s(d),  D* = d_nom s,  e = mu - D*,  d' = ddot(e),  c = r - mu

Per agent (eq. flocking_controller), with G_i := dP_i/dX_i (a row vector) and H_i = Hess J(x_i, y_i):

    v_i = -(k_f/N_i) o_i H_i G_i^T,   omega_i = (k_f/N_i) o_i^perp H_i G_i^T

Lyapunov function (eq. Lyapunov) and edge counting: V = sum_i P_i + (1/2) sum_i (cos^2 + sin^2), where
P_i = sum_{j in N_i} p(e_ij, mu_ij). Every undirected edge therefore enters V **twice** (once in P_i
and once in P_j); "sum over (i,j) in E" in the proofs is read as a sum over ordered pairs.

Closed form of dV/dt along the closed loop (derived in :mod:`analysis.instance`, checked there):

    V' = -sum_i (2 k_f / N_i) E_i^2  -  d_nom sum_{ordered (i,j)} (dp/de)_ij K_ij d'_ij,
    E_i = G_i H_i o_i^T,  K_ij = ds/dd.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass
from functools import cached_property

import sympy as sp

from flexflock_base.errors import InvalidArgument

from .catalog import PARAM_NAMES  # noqa: F401 (re-exported: the names of PARAMS)
from .field import Field, get_field
from .potential import POTENTIALS, Potential
from .spacing import POLICIES, SpacingPolicy

#: model parameters, in the order of the parameter vector p of every generated function
D_NOM, LAM, K_F, R = sp.symbols("d_nom lambda k_f r", positive=True)
PARAMS = (D_NOM, LAM, K_F, R)

# per-edge inputs
XIX, XIY, XJX, XJY = sp.symbols("X_ix X_iy X_jx X_jy", real=True)
D = sp.Symbol("d", real=True)
# per-agent inputs
TH = sp.Symbol("theta", real=True)
HXX, HXY, HYY = sp.symbols("H_xx H_xy H_yy", real=True)
GX, GY = sp.symbols("G_x G_y", real=True)
NI = sp.Symbol("N_i", positive=True)
# placeholders for the potential's arguments
E_ARG, MU_ARG = sp.symbols("e mu", real=True)


@dataclass(frozen=True)
class EdgeExprs:
    """Per directed edge (i, j), as sympy expressions in X_i, X_j, d and the parameters."""

    mu: sp.Expr
    s: sp.Expr
    Dstar: sp.Expr
    e: sp.Expr
    ddot: sp.Expr
    c: sp.Expr
    p: sp.Expr        #: this edge's term of P_i
    F: tuple          #: (dp/dX_ix, dp/dX_iy): contribution to G_i; the one to G_j is -F
    g_e: sp.Expr      #: dp/de at fixed mu
    g_mu: sp.Expr     #: dp/dmu at fixed s (total, through e and explicitly)
    g_s: sp.Expr      #: dp/ds at fixed mu
    K: sp.Expr        #: ds/dd
    H: sp.Expr        #: (dp/de) d'  (the paper's H_ij)


@dataclass(frozen=True)
class AgentExprs:
    """Per agent, in theta, H (3 entries), G (2), N_i, k_f."""

    v: sp.Expr
    omega: sp.Expr
    xdot: sp.Expr
    ydot: sp.Expr
    thdot: sp.Expr
    E: sp.Expr        #: E_i = G_i H_i o_i^T (eq. E_i)
    vdot_term: sp.Expr  #: -(2 k_f/N_i) E_i^2, agent i's share of V'


@dataclass(frozen=True)
class Model:
    """Field + spacing policy + potential: everything symbolic about the closed loop."""

    field: Field
    policy: SpacingPolicy
    potential: Potential

    @property
    def name(self) -> str:
        return f"{self.field.name}/{self.policy.name}/{self.potential.name}"

    # the facts the simulator asks of a model, also answered by analysis.lowered.LoweredModel without sympy
    @property
    def field_name(self) -> str:
        return self.field.name

    @property
    def policy_name(self) -> str:
        return self.policy.name

    @property
    def potential_name(self) -> str:
        return self.potential.name

    @property
    def needs_r(self) -> bool:
        return self.potential.needs_r

    @property
    def adaptive(self) -> bool:
        return self.policy.adaptive

    @cached_property
    def key(self) -> str:
        """Hash of the model's defining expressions (used in manifests and caches)."""
        text = "|".join([sp.srepr(self.field.J), sp.srepr(self.policy.s(D, D_NOM, LAM)),
                         sp.srepr(self.policy.ddot(E_ARG)), sp.srepr(self.potential.p(E_ARG, MU_ARG, R))])
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    @cached_property
    def edge(self) -> EdgeExprs:
        dx, dy = XJX - XIX, XJY - XIY
        mu = sp.sqrt(dx**2 + dy**2)
        s = self.policy.s(D, D_NOM, LAM)
        Dstar = D_NOM * s
        e = mu - Dstar
        ddot = self.policy.ddot(e)
        p_args = self.potential.p(E_ARG, MU_ARG, R)
        sub = {E_ARG: e, MU_ARG: mu}
        g_e = sp.diff(p_args, E_ARG).subs(sub)
        g_mu_explicit = sp.diff(p_args, MU_ARG).subs(sub)
        p = p_args.subs(sub)
        F = (sp.diff(p, XIX), sp.diff(p, XIY))
        K = sp.diff(s, D)
        return EdgeExprs(mu=mu, s=s, Dstar=Dstar, e=e, ddot=ddot, c=R - mu, p=p, F=F, g_e=g_e,
                         g_mu=g_e + g_mu_explicit, g_s=-D_NOM * g_e, K=K, H=g_e * ddot)

    @cached_property
    def agent(self) -> AgentExprs:
        o = (sp.cos(TH), sp.sin(TH))
        o_perp = (sp.sin(TH), -sp.cos(TH))
        HG = (HXX * GX + HXY * GY, HXY * GX + HYY * GY)
        v = -(K_F / NI) * (o[0] * HG[0] + o[1] * HG[1])
        omega = (K_F / NI) * (o_perp[0] * HG[0] + o_perp[1] * HG[1])
        E = o[0] * HG[0] + o[1] * HG[1]
        return AgentExprs(v=v, omega=omega, xdot=v * o[0], ydot=v * o[1], thdot=omega, E=E,
                          vdot_term=-(2 * K_F / NI) * E**2)

    @cached_property
    def simplified(self) -> dict:
        """dp/de and ds/dd after ``sympy.simplify`` (a few tenths of a second each), under the names
        :meth:`describe` gives them: the forms shown by ``flexflock derive`` and the report, simplified once."""
        return {"dp/de": sp.simplify(self.edge.g_e), "K_ij = ds/dd": sp.simplify(self.edge.K)}

    def describe(self) -> dict[str, str]:
        """Human-readable derived expressions (sympy ``str``), for ``flexflock derive``."""
        ed, ag = self.edge, self.agent
        gx, gy = self.field.grad
        hxx, hxy, hyy = self.field.hessian
        return {
            "J": str(self.field.J), "X": f"({gx}, {gy})", "Hessian": f"[[{hxx}, {hxy}], [{hxy}, {hyy}]]",
            "mu_ij": str(ed.mu), "s_ij": str(ed.s), "D*_ij": str(ed.Dstar), "e_ij": str(ed.e),
            "d_ij_dot": str(ed.ddot), "c_ij": str(ed.c), "p_ij": str(ed.p),
            "dp/de": str(self.simplified["dp/de"]), "K_ij = ds/dd": str(self.simplified["K_ij = ds/dd"]),
            "H_ij": str(ed.H), "v_i": str(ag.v), "omega_i": str(ag.omega), "E_i": str(ag.E),
            "V": "sum_{ordered (i,j)} p_ij + (1/2) sum_i (cos^2 theta_i + sin^2 theta_i)",
            "V_dot": "sum_i -(2 k_f/N_i) E_i^2 - d_nom sum_{ordered (i,j)} (dp/de)_ij K_ij d'_ij",
        }


def build_model(field: str | Field = "cubic", policy: str = "asp", potential: str = "quadratic") -> Model:
    """Resolve names into a :class:`Model` (the one obvious entry point of :mod:`analysis`)."""
    if policy not in POLICIES:
        raise InvalidArgument(f"unknown policy {policy!r} (known: {', '.join(POLICIES)})")
    if potential not in POTENTIALS:
        raise InvalidArgument(f"unknown potential {potential!r} (known: {', '.join(POTENTIALS)})")
    return Model(get_field(field), POLICIES[policy], POTENTIALS[potential])
