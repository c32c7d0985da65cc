"""The oracle's parts: s and its bounds from the model, mistakes derived from the reference builders,
the graph rule of the simulator, the first-divergence ordering."""
from __future__ import annotations

import math

import numpy as np
import sympy as sp

from analysis.model import D_NOM, E_ARG, LAM, D
from flexflock_ref.oracle.compare import Samples, first_divergence
from flexflock_ref.oracle.graphpath import edge_masks
from flexflock_ref.oracle.invariants import ddot_bound, spacing_bounds, spacing_scale
from flexflock_ref.oracle.mutations import MUTATIONS
from flexflock_ref.oracle.pointoracle import PointOracle, random_states
from flexflock_ref.oracle.view import load_view
from tests.planted import scenarios


def test_s_and_its_bounds_come_from_the_model():
    view = load_view("paper_static_asp_cubic")
    dn, lam = float(view.params[0]), float(view.params[1])
    d = np.linspace(dn - 5, dn + 5, 11)
    s_model = sp.lambdify(D, view.model.edge.s.subs({D_NOM: dn, LAM: lam}), "numpy")(d)
    assert np.allclose(spacing_scale(view, d), s_model, rtol=1e-15, atol=0)
    lo, hi = spacing_bounds(view)
    assert math.isclose(lo, math.exp(-lam), rel_tol=1e-15) and math.isclose(hi, math.exp(lam), rel_tol=1e-15)
    assert ddot_bound(view.model) == 1.0
    fixed = load_view("paper_static_fixed_cubic")
    assert spacing_bounds(fixed) == (1.0, 1.0) and ddot_bound(fixed.model) == 0.0


def test_mistakes_are_the_documented_wrong_formulas():
    """The mistakes are derived from the reference builders; here the wrong formulas are typed on purpose."""
    model = load_view("paper_static_asp_cubic").model
    d, dn, lam, e = 2.7, 2.0, 0.8, 0.9
    wrong_s = {"s_exponent_no_half": math.exp(lam * math.tanh(d - dn)),
               "s_exponent_sign": math.exp(-lam * math.tanh((d - dn) / 2)),
               "s_exponent_no_lambda": math.exp(math.tanh((d - dn) / 2))}
    for name, want in wrong_s.items():
        got = float(MUTATIONS[name].model(model).policy.s(D, D_NOM, LAM).subs({D: d, D_NOM: dn, LAM: lam}))
        assert math.isclose(got, want, rel_tol=1e-14), name
    got = float(MUTATIONS["ddot_no_half"].model(model).policy.ddot(E_ARG).subs({E_ARG: e}))
    assert math.isclose(got, math.tanh(e), rel_tol=1e-14)


def test_control_mistakes_rescale_the_generated_rhs(tmp_path):
    view = load_view(str(scenarios.write(tmp_path, scenarios.STATIC_N4, "n4")))
    orc, n = PointOracle(view), view.n
    for st in random_states(view, 3, seed=1):
        ref = orc.evaluate_rates(st)
        v_sign, w_sign, no_n = (orc.evaluate_rates(st, m) for m in ("v_sign", "omega_sign", "no_1_over_N"))
        assert np.array_equal(v_sign[:2 * n], -ref[:2 * n]) and np.array_equal(v_sign[2 * n:], ref[2 * n:])
        assert np.array_equal(w_sign[2 * n:3 * n], -ref[2 * n:3 * n]) and np.array_equal(w_sign[:2 * n], ref[:2 * n])
        assert np.allclose(no_n[:3 * n], 3 * ref[:3 * n], rtol=1e-15, atol=0)  # complete graph, N_i = 3
        pv = orc.evaluate(st, "v_sign")
        assert np.array_equal(pv.xdot, v_sign[:n]) and np.allclose(pv.v, -orc.evaluate(st).v)


def test_edge_masks_follow_the_simulators_hysteresis(tmp_path):
    view = load_view(str(scenarios.write(tmp_path, scenarios.RADIUS_N4, "radius")))
    r, rj = view.r, view.r_join
    assert rj < r
    c = view.pairs.index((0, 2))
    mu = np.tile(view.pair_mu(view.x0, view.y0), (5, 1))
    # a pair between r_join and r does not join; at <= r_join it does; it stays until mu >= r
    mu[:, c] = [(rj + r) / 2, rj, (rj + r) / 2, r, (rj + r) / 2]
    start = np.zeros(len(view.pairs), dtype=bool)
    masks = edge_masks(view, mu, start=start)
    assert masks[:, c].tolist() == [False, True, True, False, False]


def test_first_divergence_is_the_earliest_then_the_worst(tmp_path):
    view = load_view(str(scenarios.write(tmp_path, scenarios.STATIC_N4, "n4")))
    T, n = 4, view.n
    t = np.arange(T, dtype=float)
    base = np.zeros((T, n))
    x, th = base.copy(), base.copy()
    x[2, 1] = 1.0          # a large x error at sample 2
    th[1, 3] = 1e-3        # a small heading error, but earlier
    th[1, 0] = 2e-3        # ... and a larger one at the same sample
    div, maxes = first_divergence(view, Samples(t, x, base, th), Samples(t, base, base, base), (), 1e-6)
    assert (div.index, div.quantity, div.column) == (1, "theta", "theta_0")
    assert maxes["x"]["error"] == 1.0
