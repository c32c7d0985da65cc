"""The checkers are rows of one table (issue 23 item 6): a planted row runs and its verdicts land in the
ledger, given the tolerance object of its row; the rows are exactly what the ledger runs, each called with
what its row says it takes, the background rows off this thread, the compositions after the rest on their
verdicts; a malformed row is refused and a row whose module is missing gives one INCONCLUSIVE verdict."""
from __future__ import annotations

import threading
from contextlib import contextmanager
from dataclasses import dataclass, replace

import pytest

from flexflock_base.errors import InvalidArgument
from proofs_numeric import ledger
from proofs_numeric.checkers import CHECKERS, INPUTS, Checker, RunContext
from proofs_numeric.core.verdict import Evidence, Kind, Verdict
from proofs_numeric.model.claims import CLAIMS, Claim


@dataclass(frozen=True)
class PlantedTolerances:
    limit: float = 0.5


def planted_checker(settings, *, out_dir, tol: PlantedTolerances):
    """A computed verdict: the largest of 64 seeded draws in [0, 1) against ``tol.limit``."""
    import numpy as np
    worst = float(np.random.default_rng(settings.seed if hasattr(settings, "seed") else 0).random(64).max())
    kind = Kind.SUPPORTED if worst <= tol.limit else Kind.FALSIFIED
    return [Verdict("planted_claim", {"out": str(out_dir)}, kind,
                    Evidence("planted draws", f"largest draw {worst:.3f} against {tol.limit}", samples=64,
                             domain="[0, 1)"), "planted")]


def planted_composition(verdicts):
    """PROVED only when every planted verdict before it is SUPPORTED (what it composes is what it saw)."""
    seen = [v for v in verdicts if v.claim_id == "planted_claim"]
    kind = Kind.PROVED if seen and all(v.kind is Kind.SUPPORTED for v in seen) else Kind.INCONCLUSIVE
    return [Verdict("planted_composed", {"parts": len(seen)}, kind, Evidence("composition", f"{len(seen)} parts"),
                    "planted_composed")]


def _plant(monkeypatch, limit: float):
    table = dict(CHECKERS)
    table["planted"] = Checker("planted", planted_checker, {"tol": PlantedTolerances(limit)},
                               takes=("settings", "out_dir"))
    table["planted_composed"] = Checker("planted_composed", planted_composition, takes=("verdicts",),
                                        needs=("planted",))
    monkeypatch.setattr(ledger, "CHECKERS", table)
    for cid, checkers in (("planted_claim", ("planted",)), ("planted_composed", ("planted_composed",))):
        monkeypatch.setitem(CLAIMS, cid, Claim(cid, "test", "a planted claim", (), "extra", checkers))


def test_a_planted_row_runs_and_lands_in_the_ledger(monkeypatch, tmp_path):
    """One row is all a checker needs: the ledger runs it (and, for the composition, the row it needs),
    gives it its row's tolerance object and files its verdicts under the claim."""
    _plant(monkeypatch, limit=1.0)
    assert ledger.needed_checkers(["planted_composed"]) == ["planted", "planted_composed"]
    out = ledger.run_ledger(RunContext("quick", out_dir=tmp_path), ["planted_claim", "planted_composed"],
                            command="test")
    by_id = {c["id"]: c for c in out["claims"]}
    (res,) = by_id["planted_claim"]["results"]
    assert res["verdict"] == "SUPPORTED" and res["params"] == {"out": str(tmp_path)}
    assert res["verdicts"][0]["evidence"]["samples"] == 64
    (comp,) = by_id["planted_composed"]["results"]
    assert comp["verdict"] == "PROVED" and comp["params"] == {"parts": 1}
    assert {"planted", "planted_composed"} <= set(out["manifest"]["checker_seconds"])


def test_the_rows_tolerance_object_decides(monkeypatch, tmp_path):
    """The same row with a tolerance no draw can meet: the verdict turns, and the composition sees it."""
    _plant(monkeypatch, limit=-1.0)
    vs, _t = ledger.run_checkers(RunContext("quick", out_dir=tmp_path), ["planted", "planted_composed"])
    assert [(v.claim_id, v.kind) for v in vs] == [("planted_claim", Kind.FALSIFIED),
                                                  ("planted_composed", Kind.INCONCLUSIVE)]


def test_the_table_is_what_the_ledger_runs(monkeypatch, tmp_path):
    """Every row is run by the full ledger and nothing else is; every checker a claim names, and every
    checker a row needs, is a row. Run with each row's function replaced by a recorder (its row otherwise
    unchanged), each is called once with what its row takes; the background rows run off this thread, the
    compositions last, on the verdicts of every other row."""
    names = ledger.needed_checkers()
    assert sorted(names) == sorted(CHECKERS)
    assert {ch for c in CLAIMS.values() for ch in c.checkers} | {d for r in CHECKERS.values() for d in r.needs} \
        <= set(CHECKERS)
    calls: dict = {}
    order: list = []
    lock = threading.Lock()

    def recorder(row):
        def fn(first, **kw):
            with lock:
                calls.setdefault(row.name, []).append((first, kw, threading.current_thread() is threading.main_thread()))
                order.append(row.name)
            return [Verdict(f"recorded:{row.name}", {}, Kind.SUPPORTED, Evidence(row.name, row.name), row.name)]
        return fn

    @contextmanager
    def no_cluster(scheduler=None):
        yield None

    monkeypatch.setattr(ledger, "dask_client", no_cluster)
    monkeypatch.setattr(ledger, "CHECKERS", {n: replace(r, function=recorder(r)) for n, r in CHECKERS.items()})
    ctx = RunContext("quick", out_dir=tmp_path, scheduler="tcp://planted:1")
    vs, timings = ledger.run_checkers(ctx, names)
    assert sorted(calls) == sorted(CHECKERS) and all(len(c) == 1 for c in calls.values())
    assert [v.checker for v in vs] == names and list(timings) == names
    others = {f"recorded:{n}" for n, r in CHECKERS.items() if not r.composes}
    for name, row in CHECKERS.items():
        ((first, kw, on_main),) = calls[name]
        want = {k: INPUTS[k](ctx, None) for k in row.takes[1:]} | row.tolerances
        assert set(kw) == set(want) and all(kw[k] is want[k] or kw[k] == want[k] for k in want), name
        assert on_main is not row.background, name
        if row.composes:
            assert others <= {v.claim_id for v in first}, name
        else:
            assert first is INPUTS[row.takes[0]](ctx, None), name
    composed = [n for n, r in CHECKERS.items() if r.composes]
    assert order[-len(composed):] == composed


@pytest.mark.parametrize("kw, words", [({"takes": ("nothing",)}, "known inputs"), ({"takes": ()}, "known inputs"),
                                       ({"needs": ("equations",)}, "does not take"),
                                       ({"takes": ("verdicts",), "background": True}, "not on Dask")])
def test_a_malformed_row_is_refused(kw, words):
    with pytest.raises(InvalidArgument, match=words):
        Checker("bad", lambda ctx: [], **kw)


def test_a_row_whose_module_is_missing_gives_one_inconclusive_verdict():
    (v,) = Checker("gone", "proofs_numeric.no_such_room.verdicts").run(None)
    assert v.claim_id == "checker:gone" and v.kind is Kind.INCONCLUSIVE and "not available" in v.evidence.summary
