"""A row shows the evidence that carries its verdict (issue 27 item 4): the counts cell of a claim leads with the
proof steps behind a PROVED, the witnesses charged to a FALSIFIED, else the claim's own results of that verdict;
a verdict nothing in its row carries is a warning of the report. Planted rows on the fixture ledger here; the
same rule over the real quick ledger in :func:`test_real_ledger_every_row_carries_its_verdict`."""
from __future__ import annotations

import copy
import json
import re

import pytest

from reports.carrier import carrier
from reports.content import build_report
from reports.html import render_html
from reports.latex import render_latex
from reports.ledger import parse_ledger
from tests.paths import ROOT
from tests.paths import SYNTHETIC_LEDGER as DATA

REAL = ROOT / "out" / "ledger.json"


def _sv(verdict):
    return {"claim_id": "x", "params": {}, "kind": verdict, "checker": "c",
            "evidence": {"method": "", "summary": f"one {verdict}", "samples": 1, "domain": "d", "tolerances": {},
                         "witness": {}, "reason": "", "details": {}}}


def _claim(cid, verdict, results, **cv):
    counts = {k: sum(r == k for r in results) for k in ("PROVED", "SUPPORTED", "FALSIFIED", "INCONCLUSIVE")}
    return {"id": cid, "location": "Thm 1 proof", "statement": f"planted {cid}", "hypotheses": [],
            "group": "theorem1",
            "results": [{"params": {"k": k}, "verdict": r, "summary": f"result {k}: {r}", "verdicts": [_sv(r)]}
                        for k, r in enumerate(results)],
            "claim_verdict": {"verdict": verdict, "tier": "none", "counts": counts, "charged_counts": counts,
                              "attributed_in": [], "n_attributed_in": 0, "broken_steps": [], "note": "", **cv}}


@pytest.fixture(scope="module")
def planted():
    led = json.loads(DATA.read_text())
    led = copy.deepcopy(led)
    step = led["theorems"][0]["id"] + ":" + led["theorems"][0]["steps"][0]["step"]
    led["claims"] += [
        # PROVED by a proof step although its own results are samples and one undecided set
        _claim("planted_by_step", "PROVED", ["SUPPORTED", "SUPPORTED", "INCONCLUSIVE"], proved_by=[step],
               n_not_charged=2),
        # FALSIFIED by witnesses of another claim charged to it; its own results all hold
        _claim("planted_by_witness", "FALSIFIED", ["SUPPORTED", "SUPPORTED"], n_attributed_in=2,
               attributed_in=[{"claim_id": "thm1_convergence"}, {"claim_id": "thm1_convergence"}]),
        # FALSIFIED by its own result: that count leads, before the sets that hold
        _claim("planted_own", "FALSIFIED", ["SUPPORTED", "FALSIFIED"]),
        # a defect: PROVED, but nothing in its row is a proof
        _claim("planted_uncarried", "PROVED", ["SUPPORTED"]),
    ]
    rep = build_report(parse_ledger(led, "planted.json"))
    return rep, step


def _row(rep, cid):
    return next(c for g in rep.groups for c in g.rows if c.id == cid)


def _cells(html: str) -> dict:
    """claim id -> (row verdict, the Results cell's HTML) of the claim table."""
    out = {}
    for m in re.finditer(r'<tr class="claimrow" data-claim="([^"]+)" data-verdict="(\w+)".*?'
                         r'<td data-label="Results">(.*?)</td>', html, re.DOTALL):
        out[m.group(1)] = (m.group(2), m.group(3))
    return out


def _first_verdict(cell: str) -> str:
    m = re.search(r'class="[^"]*\bv-(PROVED|SUPPORTED|FALSIFIED|INCONCLUSIVE)\b', cell)
    return m.group(1) if m else ""


def test_planted_rows_lead_with_what_carries_the_verdict(planted):
    rep, step = planted
    k = _row(rep, "planted_by_step").carrier
    assert k.carried and k.steps and k.steps[0][0] == step.split(":")[1] and not k.results_carry
    assert k.lead.startswith("proof step") and dict(k.counts) == {"SUPPORTED": 2, "INCONCLUSIVE": 1}
    k = _row(rep, "planted_by_witness").carrier
    assert k.carried and k.witnesses_in == 2 and k.witness_claims == ("thm1_convergence",)
    assert k.lead == "2 witnesses of thm1_convergence charged here" and not k.results_carry
    k = _row(rep, "planted_own").carrier
    assert k.carried and k.results_carry and k.lead == "" and k.counts[0] == ("FALSIFIED", 1)
    assert not _row(rep, "planted_uncarried").carrier.carried


def test_planted_uncarried_verdict_is_a_warning(planted):
    rep, _ = planted
    bad = [w for w in rep.warnings if "carries no evidence" in w]
    assert len(bad) == 1 and bad[0].startswith("planted_uncarried: PROVED")


def test_planted_cells_in_html_and_latex(planted):
    rep, _ = planted
    cells = _cells(render_html(rep))
    verdict, cell = cells["planted_by_step"]
    assert _first_verdict(cell) == verdict == "PROVED" and 'data-carried="yes"' in cell
    assert "proof step" in cell and "its own results:" in cell and "2 not charged" in cell
    assert re.search(r'href="#step-[^"]+"', cell)            # the step links to its details
    assert _first_verdict(cells["planted_by_witness"][1]) == "FALSIFIED"
    assert _first_verdict(cells["planted_own"][1]) == "FALSIFIED"
    # the defect stays visible as what it is: its cell leads with the results it has, marked not carried
    assert 'data-carried="no"' in cells["planted_uncarried"][1]
    tex = render_latex(rep)
    assert re.search(r"\\verdict\{PROVED\}\{proof step [^}]*\} \(own: 2~S, 1~I of 3; 2 not charged\)", tex)
    assert r"\verdict{FALSIFIED}{2 witnesses of thm1\_convergence charged here} (own: 2~S of 2)" in tex


def test_old_rule_would_contradict():
    """The cell as it was (every charged result, in the fixed verdict order): the planted PROVED row read
    "2 S · 1 I" first; the rule puts the verdict's own evidence first."""
    led = json.loads(DATA.read_text())
    c = parse_ledger({**led, "claims": led["claims"] + [_claim("p", "PROVED", ["SUPPORTED"], proved_by=["t:T"])]},
                     "p.json").claims[-1]
    assert carrier(c).steps and carrier(c).counts == (("SUPPORTED", 1),)
    assert not carrier(parse_ledger({**led, "claims": led["claims"] + [_claim("q", "PROVED", ["SUPPORTED"])]},
                                    "q.json").claims[-1]).carried


def _real():
    if not REAL.exists():
        import os
        if os.environ.get("FLEXFLOCK_REQUIRE_REAL_LEDGER") == "1":
            pytest.fail(f"no real ledger {REAL}, but FLEXFLOCK_REQUIRE_REAL_LEDGER=1")
        pytest.skip(f"no real ledger {REAL}: run `make verify` first")
    from reports.ledger import load_ledger
    return build_report(load_ledger(REAL))


def test_real_ledger_every_row_carries_its_verdict():
    rep = _real()
    rows = [c for g in rep.groups for c in g.rows]
    assert rows
    assert [(c.id, c.verdict, c.carrier.counts) for c in rows if not c.carrier.carried] == []
    assert [w for w in rep.warnings if "carries no evidence" in w] == []
    for row in rep.theory.rows:          # the first screen's counts column: one line per claim
        assert [(row.id, link.text) for link, k in row.counts if not k.carried] == []
    cells = _cells(render_html(rep))
    assert len(cells) == len(rows)
    assert [(cid, v, _first_verdict(cell)) for cid, (v, cell) in cells.items() if _first_verdict(cell) != v] == []
    # the contradiction the issue names: PROVED beside "3 S · 1 I" now leads with its proof steps
    inv = next((c for c in rows if c.id == "thm1_invariant_set_only_e0"), None)
    if inv is not None and inv.verdict == "PROVED" and not dict(inv.counts).get("PROVED"):
        assert inv.carrier.steps and inv.carrier.lead.startswith("proof step")
