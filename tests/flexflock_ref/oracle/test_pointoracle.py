"""Point oracle: STATE.json parsing, the eval output, and agreement with an independent implementation."""
from __future__ import annotations

import contextlib
import io
import json

import numpy as np
import pytest

from flexflock.cli import main
from flexflock_ref.oracle.pointoracle import MUTATIONS, PointOracle, State, load_view, random_states
from tests.planted import scenarios
from tests.planted.paper import PaperFlock


def _eval(tmp_path, scenario, state_obj=None, raw=None):
    p = tmp_path / "state.json"
    p.write_text(raw if raw is not None else json.dumps(state_obj))
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["eval", "--scenario", str(scenario), "--state", str(p)])
    return rc, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def toml(tmp_path_factory):
    return scenarios.write(tmp_path_factory.mktemp("sc"), scenarios.STATIC_N4, "static_n4")


STATE = {"format": "flexflock-state", "version": 1, "x": [0.1, 1.0, 2.0, 0.4], "y": [0.3, 1.1, -0.9, 2.0],
         "theta": [0.2, -0.5, 1.0, 3.0], "edges": [[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]],
         "d": [2.0, 1.5, 2.5, 2.2, 1.9, 2.1]}


def test_eval_output_is_complete_and_consistent(tmp_path, toml):
    rc, out, err = _eval(tmp_path, toml, STATE)
    assert rc == 0, err
    res = json.loads(out)
    assert res["format"] == "flexflock-eval" and res["version"] == 1 and res["edge_source"] == "state"
    assert len(res["agents"]) == 4 and len(res["edges"]) == 6
    # closed-form dV/dt agrees with CasADi AD; the agent and spacing terms add up
    assert res["Vdot_ad_rel_diff"] < 1e-9
    assert res["Vdot"] == pytest.approx(res["Vdot_agent_term"] + res["Vdot_spacing_term"], rel=1e-12)
    f = np.array(res["f"])
    xdot = np.array([a["xdot"] for a in res["agents"]])
    th = np.array(STATE["theta"])
    v = np.array([a["v"] for a in res["agents"]])
    np.testing.assert_allclose(xdot, v * np.cos(th), rtol=1e-14)
    np.testing.assert_allclose(f[:4], xdot, rtol=1e-14)
    e = res["edges"][1]
    assert (e["i"], e["j"], e["d"]) == (0, 2, 1.5)
    assert e["e"] == pytest.approx(e["mu"] - e["Dstar"], rel=1e-12)
    assert e["ddot"] == pytest.approx(np.tanh(e["e"] / 2), rel=1e-12)
    assert all(a["N_i"] == 3 for a in res["agents"])


def test_independent_implementation_agrees_with_the_oracle(toml):
    """Cross-implementation check at seeded random states (independent numpy code, tests/planted)."""
    view = load_view(str(toml))
    orc = PointOracle(view)
    for st in random_states(view, 20, seed=7):
        sim = PaperFlock(toml, edges=st.edges)
        z = np.concatenate([st.x, st.y, st.theta, st.d])
        ours = orc.evaluate(st).f
        theirs = sim.rhs(0.0, z)
        assert np.max(np.abs(ours - theirs)) <= 1e-12 * (1 + np.max(np.abs(ours)))


def test_barrier_scenario_agrees_too(tmp_path):
    toml = scenarios.write(tmp_path, scenarios.PATH_N3, "path")
    view = load_view(str(toml))
    orc = PointOracle(view)
    for st in random_states(view, 10, seed=3):
        z = np.concatenate([st.x, st.y, st.theta, st.d])
        ours, theirs = orc.evaluate(st).f, PaperFlock(toml, edges=st.edges).rhs(0.0, z)
        assert np.max(np.abs(ours - theirs)) <= 1e-12 * (1 + np.max(np.abs(ours)))


def test_radius_graph_edges_follow_mu_below_r(tmp_path):
    toml = scenarios.write(tmp_path, scenarios.RADIUS_N4, "radius")
    view = load_view(str(toml))
    orc = PointOracle(view)
    # quadratic field: mu = 2 * distance; r = 6 -> pairs closer than 3
    st = State(np.array([0.0, 1.0, 5.0, 5.5]), np.zeros(4), np.zeros(4))
    edges, source = orc.edges_for(st)
    assert source == "radius" and edges == ((0, 1), (2, 3))
    pv = orc.evaluate(st)
    np.testing.assert_allclose(pv.mu, [2.0, 1.0])


def test_mutations_change_what_they_say(toml):
    view = load_view(str(toml))
    orc = PointOracle(view)
    st = random_states(view, 1, seed=11)[0]
    ref = orc.evaluate(st)
    flipped = orc.evaluate(st, "omega_sign")
    np.testing.assert_allclose(flipped.omega, -ref.omega)
    np.testing.assert_allclose(flipped.v, ref.v)
    no_n = orc.evaluate(st, "no_1_over_N")
    np.testing.assert_allclose(no_n.v, ref.v * 3)
    s_bad = orc.evaluate(st, "s_exponent_no_half")
    lam, dn = view.params[1], view.params[0]
    np.testing.assert_allclose(s_bad.s, np.exp(lam * np.tanh(st.d - dn)), rtol=1e-14)
    assert set(MUTATIONS) >= {"reference", "omega_sign", "no_1_over_N", "s_exponent_no_half"}


BAD_STATES = [
    ('{"version": 1, "x": [0, 1, 2, 3], "y": [0, 0, 0, NaN], "theta": [0, 0, 0, 0]}', "NaN is not a JSON number"),
    ('{"x": [0, 1, 2, 3], "y": [0, 0, 0, 0], "theta": [0, 0, 0, 0]}', "version"),
    ('{"version": 1, "x": [0, 1, 2], "y": [0, 0, 0], "theta": [0, 0, 0]}', "agents"),
    ('{"version": 1, "x": [0, 1, 2, 3], "y": [0, 0, 0], "theta": [0, 0, 0, 0]}', "y"),
    ('{"version": 1, "x": [0, 1, 2, "3"], "y": [0, 0, 0, 0], "theta": [0, 0, 0, 0]}', "x"),
    ('{"version": 1, "x": [0, 1, 2, 3], "y": [0, 0, 0, 0], "theta": [0, 0, 0, 0], "d": [1]}', "edges"),
    ('{"version": 1, "x": [0, 1, 2, 3], "y": [0, 0, 0, 0], "theta": [0, 0, 0, 0], "edges": [[0, 9]]}', "edges"),
    (('{"version": 1, "x": [0, 1, 2, 3], "y": [0, 0, 0, 0], "theta": [0, 0, 0, 0], "edges": [[0, 1]],'
     ' "d": [1, 2]}'), "d"),
    ('{"version": 1, "x": [0, 1, 2, 3], "y": [0, 0, 0, 0], "theta": [0, 0, 0, 0], "typo": 1}', "unknown key"),
    ('[1, 2, 3]', "object"),
    ('\xff\xfe', "JSON"),
]


@pytest.mark.parametrize("raw, expect", BAD_STATES)
def test_bad_state_files_are_one_line_exit_2(tmp_path, toml, raw, expect):
    rc, _out, err = _eval(tmp_path, toml, raw=raw)
    lines = err.strip().splitlines()
    assert rc == 2 and len(lines) == 1 and "Traceback" not in err, err
    assert expect in lines[0] and "state.json" in lines[0], lines[0]
