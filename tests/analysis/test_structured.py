"""Proofs by structure (analysis.structural): they prove the true identities for every graph, agree with the
instance numerics, and refuse planted errors."""
import pytest
import sympy as sp

from analysis import model as M
from analysis.checks import GENERIC, STRUCTURAL, check_equation, equation_verdicts
from analysis.compare import EQUAL, NOT_EQUAL, compare
from analysis.generic import ANY_INPUTS, CLOSED_LOOP, GenericPair, canonical_zero, numerically_nonzero
from analysis.instance import Instance
from analysis.model import build_model
from analysis.printed import EQUATIONS, _mu_dot_printed
from analysis.structural import _euler_w, prove_link
from analysis.terms import VDOT, X_PART, PerAgent, PerPair, asum, esum
from analysis.tolerances import CompareOptions

FAST = CompareOptions(n_points=4, screen_points=2)
#: the numbers only (no symbolic simplification first, which was most of the time and is not what the
#: cross-check is about): every side evaluated at 4 random points, 30 digits
NUMBERS = CompareOptions(n_points=4, screen_points=0, expand_max_ops=0, symbolic_max_ops=0)
BY_LABEL = {e.label: e for e in EQUATIONS}

#: the identities of issue 17 that were "equal, numeric only", with the potentials and the edge-sum reading
ISSUE_17 = [("mu_dot", "quadratic", "n/a"), ("e_dot", "quadratic", "n/a"), ("e_dot", "log_barrier", "n/a"),
            ("v_dot_expres", "quadratic", "ordered"), ("V_dot", "quadratic", "ordered"),
            ("V_dot_conn", "quadratic", "ordered"), ("V_dot_conn", "log_barrier", "ordered"),
            ("X_dot", "log_barrier", "n/a"), ("term_1_1~agent_sum", "quadratic", "ordered"),
            ("V_dot_final~agent_sum", "quadratic", "ordered"), ("V_dot_final~agent_sum", "log_barrier", "ordered"),
            ("V_dot_X_part", "quadratic", "n/a"), ("V_dot_X_part", "log_barrier", "n/a")]


def _model(pot):
    return build_model("cubic", "asp", pot)


def _links(eq):
    return list(zip(eq.sides, eq.sides[1:]))


@pytest.mark.parametrize("label,pot,conv", ISSUE_17)
def test_the_issue_17_identities_are_proved_for_every_graph(label, pot, conv):
    eq = BY_LABEL[label]
    for (_, a), (_, b) in _links(eq):
        res = prove_link(a, b, _model(pot), conv)
        assert res.proved, (label, pot, res.reason)
        assert res.method.startswith("symbolic proof") and "arbitrary graph" in res.method


@pytest.mark.parametrize("pot", ["quadratic", "log_barrier"])
@pytest.mark.slow
def test_structural_proofs_agree_with_the_numbers_on_a_larger_graph(pot):
    """Every link proved by structure is equal at random points on a 4-agent graph with degrees 1..3 (a graph
    the old checks never used); a disagreement would mean an unsound proof rule."""
    model = _model(pot)
    inst = Instance(model, 4, [(0, 1), (1, 2), (2, 0), (2, 3)], "triangle with a tail")
    n = 0
    for eq in EQUATIONS:
        if pot not in eq.potentials:
            continue
        for conv in (("ordered", "unordered") if eq.uses_convention else ("n/a",)):
            for (_, a), (_, b) in _links(eq):
                if not prove_link(a, b, model, conv).proved:
                    continue
                c = conv if conv != "n/a" else "ordered"
                assert compare(a(inst, c), b(inst, c), inst, tol=NUMBERS).verdict == EQUAL, (eq.label, conv)
                n += 1
    assert n >= 8


def test_the_false_readings_stay_not_equal_with_a_witness():
    for label, conv in [("term_1_1", "ordered"), ("term_1", "ordered"), ("V_dot_final", "ordered"),
                        ("V_dot_final~agent_sum", "unordered"), ("v_dot_expres", "unordered")]:
        checks = check_equation(BY_LABEL[label], "quadratic", tol=FAST, use_cache=False)
        sub = [c for c in checks if c.convention == conv]
        assert any(c.comparison.verdict == NOT_EQUAL and c.comparison.witness for c in sub), label


@pytest.mark.slow
def test_every_equal_verdict_names_its_method():
    for v in equation_verdicts(potential="quadratic", use_cache=False, workers=1, tol=FAST):
        if v.verdict == EQUAL:
            assert v.proof in ("structural", "instances", "numeric")
            assert v.method.startswith(("symbolic", "numeric only: ")), v.method
            if v.proof == STRUCTURAL:
                assert all(c.instance == GENERIC for c in v.checks) and "arbitrary graph" in v.method
                assert v.symbolic and "every graph" in v.domain


# ---- planted errors: the prover must not prove them ------------------------------------------------------

def test_planted_per_pair_sign_error_is_not_proved():
    wrong = PerPair(lambda c, i, j: _mu_dot_printed(c, i, j) + 2 * sum(
        c.o_mu(i, j)[k] * c.Xdot[i][k] for k in range(2)))  # o_mu (X_j' + X_i') instead of (X_j' - X_i')
    right = BY_LABEL["mu_dot"].sides[0][1]
    assert not prove_link(right, wrong, _model("quadratic"), "n/a").proved


def test_planted_miscount_of_the_agent_term_is_not_proved():
    # V' = -sum_i (k_f/N_i) E_i^2 - ...: half of the true agent term (forgetting that V counts every edge twice)
    half = -asum(lambda c, i: M.K_F / c.N(i) * c.E[i] ** 2)
    assert not prove_link(X_PART, half, _model("quadratic"), "n/a").proved
    assert not prove_link(X_PART, half, _model("log_barrier"), "n/a").proved


def test_edge_sum_of_an_agent_term_is_not_an_agent_sum():
    # sum over ordered pairs of 2 G_i.X_i' counts agent i N_i times (term_1_1's last line)
    line1 = BY_LABEL["term_1_1"].sides[0][1]
    per_edge = 2 * esum(lambda c, i, j: c.G[i][0] * c.Xdot[i][0] + c.G[i][1] * c.Xdot[i][1])
    assert not prove_link(line1, per_edge, _model("quadratic"), "ordered").proved


def test_planted_wrong_spacing_term_is_not_proved():
    wrong = -asum(lambda c, i: 2 * M.K_F / c.N(i) * c.E[i] ** 2) - M.D_NOM * esum(
        lambda c, i, j: c.edge("g_e", i, j) * c.edge("ddot", i, j))  # K_ij dropped
    assert not prove_link(VDOT, wrong, _model("quadratic"), "ordered").proved


def test_per_agent_expansion_needs_the_true_per_edge_lemma():
    # dP/dX_i = -sum_j (dp/de) o_mu is exact for the quadratic potential only (the barrier also depends on mu)
    eq = BY_LABEL["dPdX"]
    (_, a), (_, b) = eq.sides
    assert prove_link(a, b, _model("quadratic"), "n/a").proved
    assert not prove_link(a, b, _model("log_barrier"), "n/a").proved
    assert not prove_link(a, PerAgent(nsum=lambda c, i, j: tuple(2 * x for x in c.edge("F", i, j))),
                          _model("quadratic"), "n/a").proved


def test_levels_name_what_the_lemma_holds_for():
    (_, a), (_, b) = BY_LABEL["mu_dot"].sides
    assert "any inputs" in prove_link(a, b, _model("quadratic"), "n/a").method
    (_, a), (_, b) = BY_LABEL["X_dot"].sides
    assert "closed loop" in prove_link(a, b, _model("quadratic"), "n/a").method


# ---- the zero test and the collection rule ---------------------------------------------------------------

def test_canonical_zero_is_not_fooled_by_square_roots_or_atoms():
    x, y = sp.symbols("x y", real=True)
    assert not canonical_zero(sp.sqrt(x**2) - x)  # |x| - x
    assert not canonical_zero(sp.log(x**2) - 2 * sp.log(x + 0 * y) + 1)
    mu = sp.sqrt(x**2 + y**2)
    assert canonical_zero((x / mu) ** 2 + (y / mu) ** 2 - 1)  # needs r^2 = base
    assert canonical_zero(sp.tanh(x) - (sp.exp(2 * x) - 1) / (sp.exp(2 * x) + 1))
    assert numerically_nonzero(sp.sqrt(x**2 + 1) - x) and not numerically_nonzero(sp.sin(x) ** 2 + sp.cos(x) ** 2 - 1)


def test_euler_split_reproduces_the_agent_difference():
    ctx = GenericPair(_model("quadratic"), CLOSED_LOOP)
    dA = 2 * M.K_F / ctx.N(0) * ctx.E[0] ** 2 + 3 * ctx.G[0][0]
    W = _euler_w(dA, ctx.G[0])
    assert sp.expand(ctx.G[0][0] * W[0] + ctx.G[0][1] * W[1] - dA) == 0
    assert _euler_w(dA + 1, ctx.G[0]) is None  # a part without G_i cannot be moved into the edges
    assert _euler_w(sp.exp(ctx.G[0][0]), ctx.G[0]) is None


def test_generic_pair_levels():
    ctx = GenericPair(_model("quadratic"), ANY_INPUTS)
    assert ctx.rates[ctx.th[0]] == ctx.win[0]
    closed = GenericPair(_model("quadratic"), CLOSED_LOOP)
    assert closed.rates[closed.dsym[(0, 1)]] == closed.edge("ddot", 0, 1)
    with pytest.raises(ValueError):
        GenericPair(_model("quadratic"), "nonsense")


def test_an_agent_sum_that_reads_an_edge_is_not_collected():
    # an "agent" summand that secretly uses the edge (0, 1) must not be moved into the edge sums
    ctx_bad = asum(lambda c, i: c.G[i][0] * c.edge("e", i, (i + 1) % 2))
    good = esum(lambda c, i, j: c.edge("F", i, j)[0] * c.edge("e", i, j), fixed="ordered")
    assert not prove_link(good, ctx_bad, _model("quadratic"), "ordered").proved
