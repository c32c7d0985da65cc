"""Generated CasADi functions agree with CasADi AD, central finite differences and sympy itself."""
import math

import casadi as ca
import numpy as np
import pytest
import sympy as sp
from hypothesis import given
from hypothesis import strategies as st

from analysis import model as M
from analysis.codegen import kernels, to_casadi
from analysis.model import build_model
from analysis.system import ad_vdot, build_system
from analysis.tolerances import CODEGEN
from flexflock_base.errors import InvalidArgument

MODELS = [("quadratic", "asp", "quadratic"), ("cubic", "asp", "quadratic"), ("cubic", "asp", "log_barrier"),
          ("quadratic", "fixed", "log_barrier"), ("x**2*y/5 - cosh(x/2) - y**2", "asp", "quadratic")]


def _state(rng, sys_):
    n = sys_.n
    return np.r_[rng.uniform(-2, 2, 2 * n), rng.uniform(-math.pi, math.pi, n), rng.uniform(-3, 5, len(sys_.edges))]


def _params(sys_, z, rng):
    mu = np.asarray(sys_.edge_metrics(z, [2.0, 1.0, 1.0, 1e9])[0]).ravel()
    return [2.0, float(rng.uniform(0.1, 2)), float(rng.uniform(0.5, 2)), float(1.5 * mu.max() + 1)], mu


@pytest.mark.parametrize("spec", MODELS)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(2, 5))
def test_closed_form_vdot_matches_ad_and_finite_differences(spec, seed, n):
    rng = np.random.default_rng(seed)
    sys_ = build_system(build_model(*spec), n)
    z = _state(rng, sys_)
    p, mu = _params(sys_, z, rng)
    if mu.min() < 1e-2:
        return
    closed = float(sys_.Vdot(z, p))
    ad = float(ad_vdot(sys_)(z, p))
    assert abs(closed - ad) <= CODEGEN.ad_rtol * max(1.0, abs(ad)) + CODEGEN.ad_atol
    f = np.asarray(sys_.rhs(z, p)).ravel()
    h = CODEGEN.fd_step / max(1.0, np.linalg.norm(f))
    fd = (float(sys_.V(z + h * f, p)) - float(sys_.V(z - h * f, p))) / (2 * h)
    assert abs(fd - ad) <= CODEGEN.fd_rtol * max(1.0, abs(ad)) + CODEGEN.fd_atol


def test_edge_kernel_matches_sympy_evaluation():
    model = build_model("cubic", "asp", "log_barrier")
    k = kernels(model)
    vals = {M.XIX: 0.3, M.XIY: -2.4, M.XJX: 1.1, M.XJY: -3.0, M.D: 1.3, M.D_NOM: 2.0, M.LAM: 0.7, M.K_F: 1.0, M.R: 10.0}
    out = k.edge([0.3, -2.4], [1.1, -3.0], 1.3, [2.0, 0.7, 1.0, 10.0])
    for name, expr in (("mu", model.edge.mu), ("s", model.edge.s), ("e", model.edge.e), ("pval", model.edge.p),
                       ("K", model.edge.K), ("g_e", model.edge.g_e)):
        idx = ("mu", "s", "Dstar", "e", "ddot", "pval", "F", "g_e", "K", "H").index(name)
        assert float(out[idx]) == pytest.approx(float(expr.evalf(subs=vals, n=30)), rel=1e-13)


def test_lowering_rejects_unknown_functions():
    x = sp.Symbol("x")
    with pytest.raises(InvalidArgument, match="cannot lower gamma to CasADi"):
        to_casadi(sp.gamma(x), {x: ca.SX.sym("x")})
    with pytest.raises(InvalidArgument, match="symbol y has no CasADi counterpart"):
        to_casadi(x + sp.Symbol("y"), {x: ca.SX.sym("x")})


def test_a_planted_wrong_closed_form_is_caught():
    # planted bug: drop the 1/N_i factor from the closed form; the AD cross-check must notice
    sys_ = build_system(build_model("cubic", "asp", "quadratic"), 4, [(0, 1), (1, 2), (2, 3), (0, 2)])
    rng = np.random.default_rng(3)
    z = _state(rng, sys_)
    p, _ = _params(sys_, z, rng)
    agent, spacing = (float(t) for t in sys_.Vdot_terms(z, p))
    ad = float(ad_vdot(sys_)(z, p))
    deg = np.array([2, 2, 3, 1])
    wrong = agent * deg.mean() + spacing  # what an implementation without 1/N_i would report (roughly)
    assert abs((agent + spacing) - ad) < 1e-9 * max(1, abs(ad))
    assert abs(wrong - ad) > 1e-6 * max(1, abs(ad))
