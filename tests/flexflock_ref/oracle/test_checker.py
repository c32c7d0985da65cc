"""The trace checker against independent implementations: one correct, three with planted mistakes."""
from __future__ import annotations

import contextlib
import importlib
import io

import pytest

from flexflock.cli import main
from flexflock_ref import load_scenario, simulate
from flexflock_ref.output import write_npz
from tests.planted import scenarios
from tests.planted.cli import run_check


@pytest.fixture(scope="module")
def toml(tmp_path_factory):
    return scenarios.write(tmp_path_factory.mktemp("sc"), scenarios.STATIC_N4, "static_n4")


@pytest.fixture(scope="module")
def runs(toml):
    """Each planted simulator's trajectory (t, Z) on the N = 4 scenario."""
    out = {}
    for name in ("correct", "omega_sign", "no_inv_n", "s_exponent"):
        sim = importlib.import_module(f"tests.planted.{name}").Simulator(toml)
        out[name] = (sim, *sim.simulate())
    return out


def _check(trace, scenario, tmp_path, *extra):
    rc, out, _err, rep = run_check(trace, scenario, tmp_path, *extra)
    assert rep is not None, "check wrote no report"
    return rc, out, rep


def _write(runs, name, tmp_path, with_d):
    sim, t, Z = runs[name]
    path = tmp_path / f"{name}_{'d' if with_d else 'nod'}.csv"
    sim.write_csv(path, t, Z, with_d=with_d)
    return path


@pytest.mark.parametrize("with_d", [True, False])
def test_correct_independent_implementation_passes(runs, toml, tmp_path, with_d):
    rc, out, rep = _check(_write(runs, "correct", tmp_path, with_d), toml, tmp_path)
    assert rc == 0, out
    assert rep["verdict"] == "match" and rep["first_divergence"] is None
    assert "comparison: MATCH" in out
    assert all(i["status"] != "fail" for i in rep["invariants"]), rep["invariants"]


#: planted simulator -> (diagnosis name, words the message must contain)
PLANTED = {
    "omega_sign": ("omega_sign", ["wrong sign", "turns the wrong way"]),
    "no_inv_n": ("no_1_over_N", ["1/N_i", "N_i = 3 for agent(s) 0, 1, 2, 3"]),
    "s_exponent": ("s_exponent_no_half", ["/2 is missing", "s_ij"]),
}


@pytest.mark.parametrize("with_d", [True, False])
@pytest.mark.parametrize("planted", sorted(PLANTED))
def test_planted_mistakes_are_rejected_and_diagnosed(runs, toml, tmp_path, planted, with_d):
    rc, out, rep = _check(_write(runs, planted, tmp_path, with_d), toml, tmp_path)
    assert rc == 1, out
    first = rep["first_divergence"]
    assert rep["verdict"] == "mismatch" and first is not None
    assert first["t"] > 0 and first["error"] > first["tolerance"]
    assert first["kind"] in ("agent", "edge") and first["quantity"] in ("x", "y", "theta", "d")
    assert "first divergence at t =" in out and f"expected {first['expected']:.10g}" in out
    want, words = PLANTED[planted]
    assert rep["diagnosis"]["best"] == want, rep["diagnosis"]
    text = out[out.index("diagnosis:"):]
    for w in words:
        assert w in text, (w, text)
    # the named candidate explains the trace far better than the reference equations
    res = {c["name"]: c["residual"] for c in rep["diagnosis"]["candidates"]}
    assert res[want] < 0.01 * res["reference"]


def test_wrong_initial_state_is_not_blamed_on_the_equations(runs, toml, tmp_path):
    sim, _t, _Z = runs["correct"]
    sim2 = type(sim)(toml)
    sim2.x0 = sim2.x0 + 0.05          # a different start, the right equations
    t2, Z2 = sim2.simulate()
    p = tmp_path / "shifted.csv"
    sim2.write_csv(p, t2, Z2)
    rc, _out, rep = _check(p, toml, tmp_path)
    assert rc == 1
    assert rep["first_divergence"]["index"] == 0 and rep["first_divergence"]["quantity"] == "x"
    assert rep["diagnosis"]["best"] == "reference"
    assert "equations look right" in rep["diagnosis"]["message"]


def test_invariant_violation_is_reported_separately(runs, toml, tmp_path):
    sim, t, Z = runs["correct"]
    Z = Z.copy()
    Z[50:, 3 * sim.n] += 0.5          # d_0_1 jumps: |delta d / delta t| = 50 > 1
    p = tmp_path / "jump.csv"
    sim.write_csv(p, t, Z)
    rc, _out, rep = _check(p, toml, tmp_path)
    inv = {i["name"]: i for i in rep["invariants"]}
    assert inv["d_rate"]["status"] == "fail"
    assert inv["mu_positive"]["status"] == "pass"
    assert rc == 1 and rep["first_divergence"]["column"] == "d_0_1"
    assert rep["first_divergence"]["index"] == 50


def test_tolerance_options_are_used(runs, toml, tmp_path):
    # the correct trace differs from the reference by ~1e-9: a tolerance of 1e-14 must reject it
    rc, _out, rep = _check(_write(runs, "correct", tmp_path, True), toml, tmp_path, "--rtol", "1e-15", "--atol", "1e-14")
    assert rc == 1 and rep["tolerances"]["atol"] == 1e-14


def test_switching_reference_npz_passes_and_invariants_hold(tmp_path):
    toml = scenarios.write(tmp_path, scenarios.RADIUS_N4, "radius")
    traj = simulate(load_scenario(str(toml)))
    assert traj.events, "the scenario should switch"
    p = tmp_path / "radius.npz"
    write_npz(p, traj)
    rc, out, rep = _check(p, toml, tmp_path)
    assert rc == 0, out
    inv = {i["name"]: i["status"] for i in rep["invariants"]}
    assert inv["switching"] == "pass" and inv["mu_below_r"] == "pass"


def test_bad_tolerance_argument_is_exit_2(runs, toml, tmp_path):
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        rc = main(["check", str(_write(runs, "correct", tmp_path, True)), "--scenario", str(toml), "--rtol", "nan"])
    assert rc == 2 and "--rtol" in err.getvalue() and len(err.getvalue().strip().splitlines()) == 1
