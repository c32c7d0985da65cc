"""The ledger and its checkers: planted cases they must catch, cases they must pass, determinism."""
import json
from types import SimpleNamespace

import casadi as ca
import numpy as np
import pytest

from analysis.model import build_model
from analysis.potential import POTENTIALS, Potential
from analysis.system import build_system
from flexflock.cli import main
from proofs_numeric.checkers import RunContext
from proofs_numeric.core.verdict import Evidence, Kind, Verdict, combine
from proofs_numeric.ledger import run_ledger, strip_timings
from proofs_numeric.measures import invariants


def _integrate(model, n=4, t_end=4.0, samples=41, k_f=1.0):
    sys_ = build_system(model, n)
    rng = np.random.default_rng(0)
    z0 = np.r_[rng.uniform(-2, 2, 2 * n), rng.uniform(-3, 3, n), np.full(len(sys_.edges), 2.0)]
    p = [2.0, 1.0, k_f, 1e9]
    z, pp = ca.MX.sym("z", sys_.nx), ca.MX.sym("p", 4)
    ts = np.linspace(0, t_end, samples)
    F = ca.integrator("F", "cvodes", {"x": z, "p": pp, "ode": sys_.rhs(z, pp)}, 0.0, ts[1:], {"abstol": 1e-11, "reltol": 1e-9})
    Z = np.c_[z0, np.asarray(F(x0=z0, p=p)["xf"])]
    V = np.array([float(sys_.V(Z[:, k], p)) for k in range(samples)])
    return SimpleNamespace(t=ts, V=V, active=np.ones((samples, len(sys_.edges)), bool), events=[])


def test_v_check_catches_a_planted_wrong_potential(monkeypatch):
    # planted bug: a concave potential. The motion still descends P, but the adaptive spacing term
    # -d_nom sum (dp/de) K d' becomes positive; with slow agents (small k_f) it dominates and V rises.
    monkeypatch.setitem(POTENTIALS, "planted_concave", Potential("planted_concave", lambda e, mu, r: -e**2 / 2, False, "-"))
    bad = invariants.v_between(_integrate(build_model("quadratic", "asp", "planted_concave"), k_f=1e-3))
    good = invariants.v_between(_integrate(build_model("quadratic", "asp", "quadratic"), k_f=1e-3))
    assert not bad.holds and bad.margin < 0
    assert good.holds


def test_v_across_reports_a_jump_and_passes_without_switches():
    ev = SimpleNamespace(kind="join", V_after=10.0, V_before=1.0, time=2.0, pair=(0, 1))
    tr = SimpleNamespace(events=[ev])
    assert not invariants.v_across(tr).holds
    assert invariants.v_across(SimpleNamespace(events=[])).holds


def test_combine_precedence():
    def v(k):
        return Verdict("c", {}, k, Evidence("m", "s"), "t")
    assert combine([v(Kind.PROVED), v(Kind.PROVED)]) is Kind.PROVED
    assert combine([v(Kind.PROVED), v(Kind.SUPPORTED)]) is Kind.PROVED  # a proof is not weakened by sampling
    assert combine([v(Kind.SUPPORTED), v(Kind.INCONCLUSIVE)]) is Kind.INCONCLUSIVE
    assert combine([v(Kind.SUPPORTED), v(Kind.FALSIFIED)]) is Kind.FALSIFIED
    assert combine([]) is Kind.INCONCLUSIVE
    assert Verdict.from_dict(v(Kind.FALSIFIED).to_dict()) == v(Kind.FALSIFIED)


@pytest.mark.slow
def test_ledger_subset_is_deterministic_and_complete(tmp_path):
    ctx = RunContext.named("quick", seed=3, out_dir=tmp_path)
    ids = ["d_dot_range", "Dstar_range", "K_ij_positive", "Vdot_closed_form"]
    a = run_ledger(ctx, ids, command="test")
    b = run_ledger(ctx, ids, command="test")
    assert json.dumps(strip_timings(a), sort_keys=True) == json.dumps(strip_timings(b), sort_keys=True)
    got = {c["id"]: {r["verdict"] for r in c["results"]} for c in a["claims"]}
    assert set(got) >= set(ids)
    assert got["d_dot_range"] == got["K_ij_positive"] == {"PROVED"}
    assert got["Vdot_closed_form"] == {"SUPPORTED"}
    assert sum(a["summary"].values()) == sum(len(c["results"]) for c in a["claims"])


def test_verify_rejects_unknown_claims(capsys):
    assert main(["verify", "--claims", "no_such_claim"]) == 2
    err = capsys.readouterr().err
    assert "no_such_claim" in err and "Traceback" not in err



def test_background_checkers_overlap_the_others_and_keep_checker_order(monkeypatch):
    """The campaigns (work in Dask workers) start first on a thread while the other checkers run: a planted
    campaign checker that waits for a later checker finishes only if they overlap; the verdicts still come in
    checker order, and a crash in the background checker is reported like any other."""
    import threading

    from proofs_numeric import ledger

    started = threading.Event()

    def verdict(name):
        return Verdict(f"checker:{name}", {}, Kind.SUPPORTED, Evidence(name, name), name)

    def campaigns(ctx):
        if not started.wait(timeout=30):
            raise RuntimeError("not overlapped")
        return [verdict("campaigns")]

    def second(ctx):
        started.set()
        return [verdict("second")]

    from proofs_numeric.checkers import Checker

    table = {"first": Checker("first", lambda ctx: [verdict("first")]),
             "campaigns": Checker("campaigns", campaigns, background=True), "second": Checker("second", second)}
    monkeypatch.setattr(ledger, "CHECKERS", table)
    vs, timings = ledger.run_checkers(None, ["first", "campaigns", "second"])
    assert [v.checker for v in vs] == ["first", "campaigns", "second"]
    assert [v.kind for v in vs] == [Kind.SUPPORTED] * 3 and list(timings) == ["first", "campaigns", "second"]

    def crashing(ctx):
        raise ValueError("planted")

    table["campaigns"] = Checker("campaigns", crashing, background=True)
    vs, _t = ledger.run_checkers(None, ["first", "campaigns", "second"])
    assert vs[1].kind == Kind.INCONCLUSIVE and "planted" in vs[1].evidence.reason


def test_the_background_checkers_run_side_by_side_on_one_cluster(monkeypatch):
    """The campaigns and the scale runs submit their tasks at the same time (each waits here for the other to
    have started: run one after the other, neither would finish), on the one cluster opened before both."""
    import threading
    from contextlib import contextmanager
    from types import SimpleNamespace

    from proofs_numeric import ledger

    opened = []

    @contextmanager
    def fake_client(scheduler=None):
        opened.append(scheduler)
        yield None

    monkeypatch.setattr(ledger, "dask_client", fake_client)
    flags = {"campaigns": threading.Event(), "scale": threading.Event()}

    def waits_for(me, other):
        def checker(ctx):
            flags[me].set()
            if not flags[other].wait(timeout=30):
                raise RuntimeError(f"{me} ran without {other}")
            return [Verdict(f"checker:{me}", {}, Kind.SUPPORTED, Evidence(me, me), me)]
        return checker

    from proofs_numeric.checkers import Checker

    table = {"campaigns": Checker("campaigns", waits_for("campaigns", "scale"), background=True),
             "scale": Checker("scale", waits_for("scale", "campaigns"), background=True),
             "main": Checker("main", lambda ctx: [Verdict("checker:main", {}, Kind.SUPPORTED, Evidence("main", "main"),
                                                          "main")])}
    monkeypatch.setattr(ledger, "CHECKERS", table)
    vs, _t = ledger.run_checkers(SimpleNamespace(scheduler="tcp://planted:1"), ["campaigns", "main", "scale"])
    assert [v.checker for v in vs] == ["campaigns", "main", "scale"]
    assert [v.kind for v in vs] == [Kind.SUPPORTED] * 3
    assert opened == ["tcp://planted:1"]


def test_meanwhile_work_runs_while_the_background_checkers_wait(monkeypatch):
    """``run_checkers(meanwhile=...)``: the work runs after the other checkers and before the wait on the
    background (the planted campaigns finish only once it ran); one that raises is skipped, not fatal."""
    import threading

    from proofs_numeric import ledger

    ran = threading.Event()
    seen = []

    def campaigns(ctx):
        if not ran.wait(timeout=30):
            raise RuntimeError("meanwhile did not run during the wait")
        return [Verdict("checker:campaigns", {}, Kind.SUPPORTED, Evidence("c", "c"), "campaigns")]

    def boom():
        raise ValueError("planted")

    from proofs_numeric.checkers import Checker

    monkeypatch.setattr(ledger, "CHECKERS", {"campaigns": Checker("campaigns", campaigns, background=True),
                                             "main": Checker("main", lambda ctx: [Verdict("checker:main", {},
                                                                                          Kind.SUPPORTED,
                                                                                          Evidence("m", "m"), "main")])})
    vs, _t = ledger.run_checkers(None, ["campaigns", "main"],
                                 meanwhile=(lambda _vs: boom(), lambda vs: seen.extend(vs) or ran.set()))
    assert [v.checker for v in seen] == ["main"]   # the verdicts so far: those of the checkers run here
    assert [v.kind for v in vs] == [Kind.SUPPORTED, Kind.SUPPORTED]
