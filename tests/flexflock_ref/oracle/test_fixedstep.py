"""Fixed-step implementations (``flexflock check --scheme``) against the planted robot loops.

The planted implementations (tests/planted, plain numpy, no project code) step the paper's equations
with their own forward Euler / RK4 at dt = 0.033 (the Robotarium's period) and 0.001; the correct one
must be accepted as the reference's map, each planted mistake named under --scheme.
"""
from __future__ import annotations

import contextlib
import importlib
import io

import casadi as ca
import numpy as np
import pytest

from flexflock.cli import main
from flexflock_ref import simulate
from flexflock_ref.oracle.advise import AdviceOptions, advise_dt
from flexflock_ref.oracle.pointoracle import rhs_function_of
from flexflock_ref.oracle.schemes import SCHEMES, step_function
from flexflock_ref.oracle.stepping import reference_rollout
from flexflock_ref.oracle.view import load_view
from tests.planted import scenarios
from tests.planted.cli import run_check as _check

#: planted module -> the mistake the checker must name
PLANTED = {"correct": None, "omega_sign": "omega_sign", "no_inv_n": "no_1_over_N", "s_exponent": "s_exponent_no_half"}
#: (dt, with d columns): both layouts at the robot rate, the carried-d case at the fine rate
GRIDS = [(0.033, True), (0.033, False), (0.001, False)]


@pytest.fixture(scope="module")
def toml(tmp_path_factory):
    return scenarios.write(tmp_path_factory.mktemp("robot"), scenarios.ROBOT_N4, "robot_n4")


@pytest.fixture(scope="module")
def traces(toml, tmp_path_factory):
    """(planted, scheme, dt, with_d) -> CSV path of that planted robot loop."""
    out, d = {}, tmp_path_factory.mktemp("traces")
    for name in PLANTED:
        sim = importlib.import_module(f"tests.planted.{name}").Simulator(toml)
        for scheme in ("euler", "rk4"):
            for dt in (0.033, 0.001):
                t, Z = sim.simulate_fixed(scheme, dt)
                assert np.all(np.isfinite(Z))
                for with_d in (True, False):
                    p = d / f"{name}_{scheme}_{dt}_{int(with_d)}.csv"
                    sim.write_csv(p, t, Z, with_d=with_d)
                    out[name, scheme, dt, with_d] = p
    return out


def test_rk4_tableau_is_casadis_rk4_and_euler_is_one_rhs_step():
    view = load_view("paper_static_asp_cubic")
    z0 = np.concatenate([view.x0, view.y0, view.theta0, view.d0])
    rhs = rhs_function_of(view.model, view.n, view.pairs, "reference")
    mine = np.asarray(step_function(view.model, view.n, view.pairs, "reference", "rk4")(z0, view.params, 0.033))
    casadis = np.asarray(ca.simpleRK(rhs, 1, 4)(z0, view.params, 0.033))
    assert np.max(np.abs(mine - casadis)) <= 1e-14 * (1 + np.max(np.abs(casadis)))
    euler = np.asarray(step_function(view.model, view.n, view.pairs, "reference", "euler")(z0, view.params, 0.033))
    assert np.array_equal(euler.ravel(), z0 + 0.033 * np.asarray(rhs(z0, view.params)).ravel())
    assert {s.name for s in SCHEMES.values()} >= {"euler", "rk4"}


@pytest.mark.parametrize("dt,with_d", GRIDS)
@pytest.mark.parametrize("scheme", ["euler", "rk4"])
@pytest.mark.parametrize("planted", sorted(PLANTED))
def test_planted_robot_loops_under_scheme(traces, toml, tmp_path, planted, scheme, dt, with_d):
    rc, out, _err, rep = _check(traces[planted, scheme, dt, with_d], toml, tmp_path, "--scheme", scheme)
    fs = rep["fixed_step"]
    assert fs["scheme"] == scheme and fs["dt_detected"] and abs(fs["dt"] - dt) < 1e-12
    verdict = [ln for ln in out.splitlines() if ln.startswith("verdict: ")]
    assert len(verdict) == 1 and verdict[0] == f"verdict: {fs['verdict']}"
    want = PLANTED[planted]
    if want is None:
        assert rc == 0 and fs["outcome"] == "reference_map", out
        assert verdict[0].startswith("verdict: REFERENCE MAP") and fs["first_divergence"] is None
        cont = fs["continuous"]
        assert cont is not None and cont["distance"] > 0
        if scheme == "euler":  # the trace is first order: halving dt halves the distance
            assert 0.7 < cont["observed_order"] < 1.3, cont
    else:
        assert rc == 3 and fs["outcome"] == "known_mistake" and fs["mistake"] == want, out
        assert verdict[0].startswith(f"verdict: KNOWN MISTAKE {want}")
        # the reference's own map misses at the very first step, far outside the replay tolerance
        first = fs["first_divergence"]
        assert first["index"] == 1 and first["error"] > 1e3 * first["tolerance"]
    assert rep["exit_code"] == rc


def test_neither_names_the_first_miss_and_the_right_scheme(traces, toml, tmp_path):
    rc, out, _err, rep = _check(traces["correct", "rk4", 0.033, True], toml, tmp_path, "--scheme", "euler")
    fs = rep["fixed_step"]
    assert rc == 1 and fs["outcome"] == "neither"
    assert fs["first_divergence"]["index"] == 1
    assert "verdict: MISMATCH: neither" in out and "(--scheme rk4)" in out


def test_without_scheme_the_equations_look_right_and_scheme_is_suggested(traces, toml, tmp_path):
    rc, _out, _err, rep = _check(traces["correct", "euler", 0.033, False], toml, tmp_path)
    assert rc == 1 and rep["verdict"] == "mismatch" and rep["fixed_step"] is None
    diag = rep["diagnosis"]
    assert diag["best"] == "reference"
    assert "equations look right" in diag["message"] and "--scheme euler" in diag["message"]
    assert "dt = 0.033" in diag["message"]
    # a planted mistake gets no such hint
    rc, _out, _err, rep = _check(traces["omega_sign", "euler", 0.033, False], toml, tmp_path)
    assert rc == 1 and rep["diagnosis"]["best"] == "omega_sign" and "--scheme" not in rep["diagnosis"]["message"]


def test_dt_given_with_several_steps_per_sample(toml, tmp_path):
    sim = importlib.import_module("tests.planted.correct").Simulator(toml)
    t, Z = sim.simulate_fixed("euler", 0.011, log_every=3)   # logged every third period
    p = tmp_path / "every3.csv"
    sim.write_csv(p, t, Z)
    rc, out, _err, rep = _check(p, toml, tmp_path, "--scheme", "euler", "--dt", "0.011")
    assert rc == 0 and rep["fixed_step"]["substeps"] == 3, out
    # the detected dt (the sample interval, 0.033) is the wrong step for this trace
    rc, _out, _err, rep = _check(p, toml, tmp_path, "--scheme", "euler")
    assert rc == 1 and rep["fixed_step"]["outcome"] == "neither"


@pytest.mark.parametrize("extra,words", [
    (["--scheme", "euler"], "not uniform"),
    (["--scheme", "euler", "--dt", "0.007"], "not a whole number of steps"),
    (["--dt", "0.01"], "--dt: needs --scheme"),
    (["--scheme", "euler", "--dt", "-1"], "--dt"),
])
def test_bad_grid_or_options_are_exit_2(traces, toml, tmp_path, extra, words):
    src = traces["correct", "euler", 0.033, True]
    lines = src.read_text().splitlines()
    if "not uniform" in words:  # drop one sample: a gap of 2 dt
        lines = lines[:5] + lines[6:]
    p = tmp_path / "grid.csv"
    p.write_text("\n".join(lines) + "\n")
    rc, _out, err, _rep = _check(p, toml, tmp_path, *extra)
    assert rc == 2 and words in err and len(err.strip().splitlines()) == 1, err


def test_switching_scenario_reference_map_is_accepted(tmp_path):
    """The reference map on a radius graph, joins included, replayed by the checker (self-consistency
    of the rollout and the replay: one switching rule, applied at the start of every step)."""
    toml = scenarios.write(tmp_path, scenarios.RADIUS_N4, "radius")
    view = load_view(str(toml))
    ro = reference_rollout(view, "euler", 0.01, 1, 50)
    assert np.any(np.isfinite(ro.d[-1]) != np.isfinite(ro.d[0])), "the graph should switch"
    n = view.n
    cols = ["t"] + [f"{q}_{i}" for q in ("x", "y", "theta") for i in range(n)]
    rows = [",".join(repr(float(v)) for v in (ro.t[k], *ro.x[k], *ro.y[k], *ro.theta[k])) for k in range(len(ro.t))]
    p = tmp_path / "radius_euler.csv"
    p.write_text("\n".join([",".join(cols), *rows]) + "\n")
    rc, out, _err, rep = _check(p, toml, tmp_path, "--scheme", "euler")
    assert rc == 0 and rep["fixed_step"]["outcome"] == "reference_map", out


def test_advise_dt_is_the_largest_passing_candidate(toml):
    view = load_view(str(toml))
    settings = AdviceOptions(points=101)
    adv = {s: advise_dt(view, s, 1e-3, settings=settings) for s in ("euler", "rk4")}
    for s, a in adv.items():
        assert a.dt is not None and a.distance <= 1e-3
        assert a.coarser_dt is not None and a.coarser_dt > a.dt and a.coarser_distance > 1e-3
        # re-measured outside the search: positions of the rollout vs the simulator at every step
        ro = reference_rollout(view, s, a.dt, 1, round(view.t_end / a.dt))
        traj = simulate(view.source, t_eval=ro.t, rtol=1e-10, atol=1e-12)
        err = max(np.max(np.abs(ro.x - traj.x)), np.max(np.abs(ro.y - traj.y))) / view.length_scale
        assert err <= 1e-3
    assert adv["rk4"].dt > adv["euler"].dt


def test_advise_dt_cli_without_trace(toml, tmp_path):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["check", "--scenario", str(toml), "--scheme", "rk4", "--advise-dt", "1e-4"])
    assert rc == 0 and out.getvalue().startswith("step-size advice: rk4: largest dt = "), (out.getvalue(), err.getvalue())


def test_right_map_from_a_wrong_start_is_not_the_reference(toml, tmp_path):
    sim = importlib.import_module("tests.planted.correct").Simulator(toml)
    sim.x0 = sim.x0 + 0.05             # the right equations and scheme, another initial state
    t, Z = sim.simulate_fixed("euler", 0.033)
    p = tmp_path / "shifted.csv"
    sim.write_csv(p, t, Z)
    rc, out, _err, rep = _check(p, toml, tmp_path, "--scheme", "euler")
    fs = rep["fixed_step"]
    assert rc == 1 and fs["outcome"] == "neither" and fs["first_divergence"]["index"] == 0, out
    assert "not the scenario's initial state" in fs["verdict"]


@pytest.mark.parametrize("mutation", ["reference", "omega_sign", "s_exponent_no_half"])
def test_one_call_replay_equals_the_step_by_step_loop(traces, toml, mutation):
    """The static-graph replay (one mapaccum call, d carried) gives the loop's predictions bit for bit."""
    from flexflock_ref.oracle.graphpath import trace_path
    from flexflock_ref.oracle.replay import _replay_static, step_grid
    from flexflock_ref.oracle.report import CheckOptions
    from flexflock_ref.oracle.stepping import advance
    from flexflock_ref.oracle.trace import read_trace
    view = load_view(str(toml))
    tr = read_trace(traces["correct", "rk4", 0.033, False], view.n, view.pairs)
    path, grid = trace_path(view, tr), step_grid(tr, None, CheckOptions())
    px, _py, pth, pd = _replay_static(view, tr, path, grid, "rk4", mutation, False)
    d = view.d0.copy()
    for k in range(tr.n_samples - 1):
        x, _y, th, d, _act = advance(view, mutation, "rk4", grid.dt, tr.x[k], tr.y[k], tr.theta[k], d,
                                     path.masks[k], 1)
        assert np.array_equal(x, px[k]) and np.array_equal(th, pth[k]) and np.array_equal(d, pd[k]), k
