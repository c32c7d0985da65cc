"""Theorem 2's claims at scale: the lattice family, per-N results in the ledger, a planted violation, the
report's scale section with and without a benchmark table."""
from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest

from flexflock_base.errors import InvalidArgument
from flexflock_ref.families import THEOREM2_LATTICE, LatticeFamily, theorem2_facts, theorem2_lattice
from proofs_numeric import checkers
from proofs_numeric.assessment.attribution import attribute, facts_of
from proofs_numeric.checkers import RunContext
from proofs_numeric.core.profiles import ScaleProfile, profile_named
from proofs_numeric.ledger import run_ledger, strip_timings
from proofs_numeric.sampling import scale
from tests.paths import DATA

#: small and short: two agent counts, the second with two seeds
SMALL = ScaleProfile(((10, 1), (12, 2)), 3.0, 13)


def _settings(prof: ScaleProfile):
    return replace(profile_named("quick"), scale=prof)


def test_lattice_is_seeded_and_satisfies_theorem2_at_t0():
    a, b = theorem2_lattice(30, 4, 5.0), theorem2_lattice(30, 4, 5.0)
    assert a.x == b.x and a.theta == b.theta
    assert theorem2_lattice(30, 5, 5.0).x != a.x
    f = theorem2_facts(a)
    assert f["initial_graph_connected"] and f["pairs_near_r"] == 0 and f["lambda_le_ln_r_over_dnom"]
    assert f["max_initial_mu_over_r"] < 1 - THEOREM2_LATTICE.r_gap
    assert a.potential == "log_barrier" and a.graph == "radius"


@pytest.mark.parametrize("family", [LatticeFamily(jitter=0.01, r=2.02),     # nearest neighbours at the barrier
                                    LatticeFamily(jitter=0.01, r=3.73, lam=1.0),   # lambda > ln(r / d_nom)
                                    LatticeFamily(jitter=0.01, r=1.5)])     # no edge at all: disconnected
def test_lattice_outside_theorem2_is_refused(family):
    with pytest.raises(InvalidArgument, match="hypotheses"):
        theorem2_lattice(12, 0, 1.0, family=family)


@pytest.fixture(scope="module")
def small_ledger(tmp_path_factory) -> dict:
    """The scale checker alone (serially) on SMALL, through the ledger."""
    out = tmp_path_factory.mktemp("scale")
    with pytest.MonkeyPatch.context() as mp:
        mp.setitem(checkers.CHECKERS, "scale",
                   checkers.Checker("scale", lambda ctx: scale.scale_verdicts(ctx.settings, out_dir=ctx.out_dir,
                                                                              serial=True)))
        ctx = RunContext(profile=_settings(SMALL), seed=0, out_dir=out)
        led = run_ledger(ctx, list(scale.SCALE_CLAIMS), command="test",
                         skip=tuple(n for n in checkers.CHECKERS if n != "scale"))
    return led


def test_per_n_results_are_in_the_ledger_with_counts(small_ledger):
    led = small_ledger
    by_id = {c["id"]: c for c in led["claims"]}
    for cid in scale.SCALE_CLAIMS:
        res = {r["params"]["n"]: r for r in by_id[cid]["results"] if r["params"].get("scope") == scale.SCALE_SCOPE}
        assert set(res) == {10, 12}, cid
        for n, k in ((10, 1), (12, 2)):
            v = res[n]["verdicts"][0]
            assert v["checker"] == "scale" and v["evidence"]["samples"] == k
            assert res[n]["verdict"] != "PROVED"     # sampling never proves
            assert f"N = {n}" in res[n]["summary"] and str(n) in v["evidence"]["domain"]
            runs = v["evidence"]["details"]["runs"]
            assert [r["seed"] for r in runs] == list(range(k))
            for r in runs:
                assert r["engine"] in ("cvodes", "compiled") and r["wall_s"] >= 0 and r["joins"] >= 0
    # V jumps at every join (the log barrier's join potential): T2.2's step, re-checked tightly, at each N
    vac = [r for r in by_id["thm2_V_nonincreasing_across"]["results"] if r["params"].get("scope") == scale.SCALE_SCOPE]
    assert {r["verdict"] for r in vac} == {"FALSIFIED"}
    w = vac[0]["verdicts"][0]["evidence"]["witness"]
    assert "robustness_tight" in w["values"] and w["values"]["robustness_tight"] < 0
    assert "[run]" in Path(w["scenario_path"]).read_text() and w["scenario_lattice"]["n"] == vac[0]["params"]["n"]
    # ... charged to T2.2, the step whose premises the finite witness satisfies
    steps = {(a.theorem, a.step) for a in attribute(facts_of("thm2_V_nonincreasing_across", vac[0]["verdicts"][0]))}
    assert ("theorem2", "T2.2") in steps
    # the repaired step holds on the same runs
    rep = [r for r in by_id["repair_thm2_V_join_budget"]["results"] if r["params"].get("scope") == scale.SCALE_SCOPE]
    assert {r["verdict"] for r in rep} == {"SUPPORTED"}
    # the ledger's scale table, and timings are what strip_timings drops
    table = {(r["claim_id"], r["n"]): r for r in led["scale"]["results"]}
    assert table[("thm2_connectivity", 12)]["runs"] == 2
    assert sum(table[("thm2_connectivity", 12)]["counts"].values()) == 2
    assert len(led["scale"]["runs"]) == 3
    assert "wall_s" not in json.dumps(strip_timings(led))
    assert json.loads(json.dumps(led["manifest"]["profile_settings"]))["scale"]["runs"] == [[10, 1], [12, 2]]


def test_a_planted_violation_at_scale_is_falsified_and_charged_to_no_theorem2_step(tmp_path):
    """The quadratic potential has no barrier at r: edges of the contracting lattice reach r and leave."""
    planted = ScaleProfile(((50, 1),), 5.0, 21, potential="quadratic")
    vs = {v.claim_id: v for v in scale.scale_verdicts(_settings(planted), out_dir=tmp_path, serial=True,
                                                      claims=("thm2_edges_never_removed",))}
    v = vs["thm2_edges_never_removed"]
    assert v.kind.value == "FALSIFIED", v.evidence.summary
    w = v.evidence.witness
    assert w["values"]["robustness_tight"] < 0 and w["values"]["tight"]["n_leave_events"] > 0
    assert (tmp_path / "witnesses").is_dir() and w["scenario_path"].endswith(".toml")
    from flexflock_ref import load_scenario
    replayed = load_scenario(w["scenario_path"])   # the witness file is a scenario: replayable as data
    assert replayed.potential == "quadratic" and replayed.n == 50 and replayed.rtol < THEOREM2_LATTICE.rtol
    assert v.evidence.details["runs"][0]["leaves"] > 0
    # outside Theorem 2's hypotheses (potential): the witness falsifies none of its steps
    assert attribute(facts_of(v.claim_id, v.to_dict())) == []


def test_a_violation_that_vanishes_at_tight_tolerances_is_inconclusive(tmp_path, monkeypatch):
    """Planted checker input: the first run's measure says violated, the tight re-run's says it holds."""
    from proofs_numeric.measures.robustness import MEASURES, Measurement
    calls = {"n": 0}
    real = MEASURES["connectivity"]

    def flaky(tr, sc, rules):
        calls["n"] += 1
        m = real(tr, sc, rules)
        return Measurement(-1.0, m.values, m.status) if sc.rtol == THEOREM2_LATTICE.rtol else m
    monkeypatch.setitem(MEASURES, "connectivity", flaky)
    vs = scale.scale_verdicts(_settings(ScaleProfile(((10, 1),), 2.0, 9)), out_dir=tmp_path, serial=True,
                              claims=("thm2_connectivity",))
    v = next(v for v in vs if v.claim_id == "thm2_connectivity")
    assert v.kind.value == "INCONCLUSIVE" and "vanished" in v.evidence.reason and calls["n"] == 2


def test_report_scale_section_with_and_without_bench(tmp_path, small_ledger):
    from reports.render import RenderOptions, render_report
    led = json.loads(json.dumps(small_ledger, default=str))
    led["manifest"]["profile"] = "quick"
    lp = tmp_path / "ledger.json"
    lp.write_text(json.dumps(led))
    opts = RenderOptions(claim_figures=False, paper_figures=False, pdf=False)
    res = render_report(lp, tmp_path / "plain", opts)
    html = res.html.read_text()
    assert 'id="scale-table"' in html and "N = 12" in html and "fig-scale-runtime" in html
    assert "curve comes from the benchmark" in html and "numpy + solve_ivp baseline" not in html
    tex = res.tex.read_text()
    assert "Theorem 2 at scale" in tex and "scale-runtime.pdf" in tex
    assert "Theorem 2 at scale: runs and results" in res.appendix_tex.read_text()
    bench = tmp_path / "bench.json"
    bench.write_text(json.dumps({"schema": "flexflock-bench/1", "potential": "quadratic",
                                 "rows": [{"n": 100, "t_end": 10.0, "ref_wall": 0.6, "base_wall": 1.9},
                                          {"n": 1000, "t_end": 10.0, "ref_wall": 5.6, "base_wall": 60.3}]}))
    res2 = render_report(lp, tmp_path / "bench", replace(opts, bench=bench))
    html2 = res2.html.read_text()
    assert "numpy + solve_ivp baseline" in html2 and "curve comes from the benchmark" not in html2
    # verdicts against N: one row per claim, one cell per N, with the run counts
    row = html2.split('data-id="thm2_V_nonincreasing_across"')[1].split("</tr>")[0]
    assert row.count('data-verdict="FALSIFIED"') == 2 and "1/1 violated" in row and "2/2 violated" in row


def test_a_ledger_without_scale_results_has_no_scale_section(tmp_path):
    from reports.render import RenderOptions, render_report
    src = DATA / "synthetic_ledger.json"
    d = json.loads(src.read_text())
    d.pop("artifacts", None)
    lp = tmp_path / "l.json"
    lp.write_text(json.dumps(d))
    res = render_report(lp, tmp_path / "r", RenderOptions(claim_figures=False, paper_figures=False, pdf=False))
    assert 'id="scale-table"' not in res.html.read_text()
