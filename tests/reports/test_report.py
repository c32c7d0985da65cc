"""The report from the synthetic ledger (every verdict kind, every equation verdict): content, escaping,
bad input, atomic output. The browser and pdflatex checks live in test_report_browser.py / _latex.py."""
from __future__ import annotations

import copy
import json
import re
import subprocess
import sys
from html import escape
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from flexflock_base.errors import InputError
from reports.content import build_report
from reports.html import render_html
from reports.latex import render_latex
from reports.ledger import EQUATION_VERDICTS, VERDICTS, fold_results, load_ledger, parse_ledger
from reports.render import RenderOptions, render_report
from reports.texescape import tex_escape, verbatim_block
from tests.paths import ROOT
from tests.paths import SYNTHETIC_LEDGER as DATA


@pytest.fixture(scope="module")
def raw():
    return json.loads(DATA.read_text())


@pytest.fixture(scope="module")
def rendered(synthetic_report):
    res = synthetic_report  # rendered once per run (tests/reports/conftest.py)
    return res, res.html.read_text(), res.tex.read_text()


def test_fixture_has_every_verdict_kind(raw):
    kinds = {r["verdict"] for c in raw["claims"] for r in c["results"]}
    assert kinds == set(VERDICTS)
    assert {e["verdict"] for e in raw["equations"]} == set(EQUATION_VERDICTS)


def test_counts_are_recomputed_from_results(raw):
    rep = build_report(parse_ledger(raw, "x.json"))
    expect = {k: sum(r["verdict"] == k for c in raw["claims"] for r in c["results"]) for k in VERDICTS}
    assert rep.counts == expect and rep.count_warning == ""
    bad = copy.deepcopy(raw)
    bad["summary"]["PROVED"] += 5
    rep2 = build_report(parse_ledger(bad, "x.json"))
    assert rep2.counts == expect and "matches neither" in rep2.count_warning


def test_summary_without_comparisons_is_no_defect(raw):
    """A summary that leaves out the comparisons (group "extra") counts honestly: no warning."""
    led = copy.deepcopy(raw)
    extra = {"id": "extra:cmp", "location": "not a claim of the paper", "statement": "x", "hypotheses": [],
             "group": "extra", "results": [{"params": {}, "verdict": "FALSIFIED", "summary": "s", "verdicts": []}]}
    led["claims"].append(extra)
    rep = build_report(parse_ledger(led, "x.json"))
    assert rep.count_warning == ""
    assert rep.extra_counts["FALSIFIED"] == 1 and rep.n_paper_claims == len(raw["claims"])


@pytest.mark.parametrize("verdicts, claim", [
    (["PROVED", "PROVED"], "PROVED"),
    (["PROVED", "SUPPORTED"], "SUPPORTED"),          # proved on one set, sampled on another
    (["SUPPORTED", "INCONCLUSIVE", "PROVED"], "INCONCLUSIVE"),
    (["PROVED", "FALSIFIED", "INCONCLUSIVE"], "FALSIFIED"),
    ([], "INCONCLUSIVE"),
])
def test_claim_fold(verdicts, claim):
    assert fold_results(verdicts) == claim


def test_claim_table_counts_are_claim_level(raw):
    rep = build_report(parse_ledger(raw, "x.json"))
    rows = [row for g in rep.groups for row in g.rows]
    assert len(rows) == len(raw["claims"])
    expect = {k: sum(c["claim_verdict"]["verdict"] == k for c in raw["claims"]) for k in VERDICTS}
    assert rep.claim_counts == expect
    thm1 = next(row for row in rows if row.id == "thm1_convergence")
    assert thm1.verdict == "FALSIFIED" and dict(thm1.counts) == {"SUPPORTED": 1, "FALSIFIED": 1}
    # the ledger's claim_verdict is shown as recorded (after attribution it may differ from the fold)
    led = copy.deepcopy(raw)
    led["claims"][1]["claim_verdict"].update(verdict="INCONCLUSIVE", tier="proof gap")
    rep2 = build_report(parse_ledger(led, "x.json"))
    row = next(r for g in rep2.groups for r in g.rows if r.id == "thm1_convergence")
    assert row.verdict == "INCONCLUSIVE" and not row.computed and row.tier == "proof gap"
    assert rep2.tier_source == "ledger"
    # a ledger of the first schema (no claim_verdict): the fold of the results, tiers derived
    old = copy.deepcopy(raw)
    for c in old["claims"]:
        c.pop("claim_verdict")
    rep3 = build_report(parse_ledger(old, "x.json"))
    assert rep3.claim_counts == {k: sum(fold_results(r["verdict"] for r in c["results"]) == k for c in raw["claims"])
                                 for k in VERDICTS}
    assert rep3.tier_source != "ledger"


def test_findings_by_tier_come_from_the_ledger_with_links(raw):
    rep = build_report(parse_ledger(raw, "x.json"))
    got = [(f.tier, f.text) for f in rep.theory.findings]
    want = [(t, s) for t in ("fatal", "proof gap", "slip") for s in raw["findings_by_tier"][t]]
    assert got == want and got                                   # the ledger's sentences, fatal first
    anchors = {c.id: c.anchor for c in rep.claims}
    for f in rep.theory.findings:
        assert f.text.startswith(f.link.text + " (") and f.link.anchor == anchors[f.link.text]
    # an old ledger without findings_by_tier: one derived sentence per falsified / undecided claim
    old = copy.deepcopy(raw)
    old.pop("findings_by_tier")
    rep2 = build_report(parse_ledger(old, "x.json"))
    assert rep2.theory.findings == () and "findings_by_tier" in rep2.theory.missing
    assert {f.claim_id for f in rep2.findings} == {c["id"] for c in raw["claims"]
                                                   if c["claim_verdict"]["verdict"] in ("FALSIFIED", "INCONCLUSIVE")}


def test_html_has_one_row_per_result_linked_to_its_section(rendered, raw):
    _, html, _ = rendered
    n = sum(len(c["results"]) for c in raw["claims"])
    links = re.findall(r'<a class="rowlink" href="#([^"]+)">', html)
    assert len(links) == n
    ids = set(re.findall(r'\bid="([^"]+)"', html))
    assert all(a in ids for a in links)
    for k in VERDICTS:
        assert f'class="v v-{k}">{k}<' in html


def test_html_shows_summary_findings_witness_and_manifest(rendered, raw):
    _, html, _ = rendered
    assert html.index('id="summary"') < html.index('id="findings"') < html.index('id="ledger"') < html.index(
        'id="claims"')
    assert html.index('id="theorem-table"') < html.index('id="findings"') < html.index('id="theorems"') < html.index(
        'id="corrections"') < html.index('id="readings"') < html.index('id="implicit"') < html.index(
        'id="root-causes"') < html.index('id="claim-table"')
    assert "synthetic-banner" in html
    fals = [r for c in raw["claims"] for r in c["results"] if r["verdict"] == "FALSIFIED"]
    wit = fals[0]["verdicts"][0]["evidence"]["witness"]
    assert escape(wit["rerun"]) in html and escape(wit["check"]) in html
    assert 'class="scenario"' in html
    assert str(raw["manifest"]["seed"]) in html
    assert raw["manifest"]["expression_hashes"]["cubic/asp/quadratic"] in html
    inc = next(r for c in raw["claims"] for r in c["results"] if r["verdict"] == "INCONCLUSIVE")
    assert inc["verdicts"][0]["evidence"]["reason"] in html


def test_html_escapes_claim_text_and_math_is_mathml(rendered):
    _, html, _ = rendered
    assert "{bad} \\latex ~ ^ # characters" in html          # hypothesis text shown verbatim
    assert "<math" in html and "<mfrac>" in html               # derivations typeset as MathML
    assert "the ledger&#39;s text differs" not in html         # fixture derivations match the model


def test_html_is_self_contained(rendered):
    _, html, _ = rendered
    for m in re.finditer(r'\b(?:src|href)="([^"]*)"', html):
        assert m.group(1).startswith(("#", "data:")), m.group(0)
    assert "<script" not in html and "@import" not in html and "url(http" not in html


def test_series_figure_inline_and_pdf(rendered):
    res, html, tex = rendered
    appendix = res.appendix_tex.read_text()
    assert any(name.endswith("-series") for name in res.figures)
    assert html.count("<svg") == len(res.figures)
    for name in res.figures:
        pdf = res.tex.parent / "figures" / f"{name}.pdf"
        assert pdf.read_bytes().startswith(b"%PDF")
        assert f"figures/{name}.pdf" in tex + appendix


def test_svg_ids_unique_across_figures(rendered):
    _, html, _ = rendered
    ids = re.findall(r'\bid="([^"]+)"', html)
    assert len(ids) == len(set(ids))


def test_derivation_mismatch_is_flagged_not_typeset(raw):
    bad = copy.deepcopy(raw)
    bad["derivations"]["cubic/asp/quadratic"]["s_ij"] = "exp(2*lambda)"
    rep = build_report(parse_ledger(bad, "x.json"))
    d = next(m for m in rep.derivations if m.model == "cubic/asp/quadratic")
    row = next(e for e in d.exprs if e.name == "s_ij")
    assert not row.rederived and "s_ij" in d.note
    assert all(e.rederived for e in d.exprs if e.name in ("J", "mu_ij", "v_i"))


@pytest.mark.parametrize("mutate, field", [
    (lambda d: d.update(schema="other/9"), "schema"),
    (lambda d: d["claims"][0]["results"][0].update(verdict="MAYBE"), "claims[0].results[0].verdict"),
    (lambda d: d["claims"][1].pop("statement"), "claims[1].statement"),
    (lambda d: d["summary"].update(PROVED=-1), "summary.PROVED"),
    (lambda d: d["equations"][0].update(verdict="same"), "equations[0].verdict"),
    (lambda d: d["claims"].append(copy.deepcopy(d["claims"][0])), "claims[6].id"),
])
def test_bad_ledger_names_field(raw, mutate, field):
    bad = copy.deepcopy(raw)
    mutate(bad)
    with pytest.raises(InputError) as exc:
        parse_ledger(bad, "bad.json")
    assert exc.value.field == field and exc.value.source == "bad.json"


def test_cli_bad_input_exit_2_one_line(tmp_path):
    p = tmp_path / "broken.json"
    p.write_text("{ not json")
    out = tmp_path / "o"
    proc = subprocess.run([sys.executable, "-m", "flexflock.cli", "report", str(p), "--out", str(out),
                           "--no-paper-figures", "--no-pdf"], capture_output=True, text=True, cwd=ROOT,
                          check=False)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "broken.json" in proc.stderr and "Traceback" not in proc.stderr
    assert not (out / "report.html").exists()
    with pytest.raises(InputError):
        load_ledger(tmp_path / "missing.json")


def test_failed_render_leaves_previous_report_intact(tmp_path, monkeypatch):
    render_report(DATA, tmp_path, RenderOptions(paper_figures=False, claim_figures=False, pdf=False))
    before = (tmp_path / "report.html").read_text()
    import reports.render as R

    def boom(report):
        raise RuntimeError("renderer failed")
    monkeypatch.setattr("reports.html.render_html", boom)
    with pytest.raises(RuntimeError):
        R.render_report(DATA, tmp_path, RenderOptions(paper_figures=False, claim_figures=False, pdf=False))
    assert (tmp_path / "report.html").read_text() == before
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".report-")]


_TEX_SPECIAL = set("\\{}$&#%_~^")


@given(st.text(max_size=60))
def test_tex_escape_leaves_no_active_character(s):
    esc = tex_escape(s)
    assert esc.isascii()
    # remove the escapes we emit; what is left must contain no character that LaTeX treats specially
    stripped = re.sub(r"\\[A-Za-z]+(\{\})?|\\[{}$&#%_~^]|\{\}|\$[^$]*\$|\{\\char34\}|\{\[\}|\{\]\}|\[U\+[0-9A-F]+\]", "", esc)
    assert not (_TEX_SPECIAL & set(stripped)), (s, esc, stripped)


def test_verbatim_block_cannot_end_the_document():
    out = verbatim_block("x = 1\n\\end{document}\n[section]\n" + "y" * 300)
    assert "\\end{document}" not in out and "\\textbackslash{}end" in out
    assert "\\\\\n[" not in out   # a line starting with [ must not become \\[dimen]


def test_latex_escapes_every_claim_text(raw):
    tex = render_latex(build_report(parse_ledger(raw, "x.json")), document="appendix", date="2000-01-01")
    assert "\\{bad\\} \\textbackslash{}latex \\~{} \\^{} \\# characters" in tex
    assert "$\\lambda$ $\\leq$ 1" in tex
    assert tex.isascii()


def test_html_render_is_deterministic(raw):
    rep = build_report(parse_ledger(raw, "x.json"))
    assert render_html(rep) == render_html(build_report(parse_ledger(raw, "x.json")))


def test_figures_drawn_from_saved_artifacts(rendered, raw):
    res, html, _ = rendered
    for k in "abcdef":
        assert f"fig1{k}" in res.figures
    for k in "abcdev":
        assert f"fig2{k}" in res.figures
    assert any("-w" in n for n in res.figures)                 # the witness figure
    assert "not reproduced" not in html and "witness figure not drawn" not in html
    # the number beside the panels is the saved trajectory's, not a constant
    from proofs_numeric.artifacts import load_trajectory
    ref = raw["artifacts"]["figures"]["fig1_flexible"]
    flex = load_trajectory(DATA.parent / ref["path"], ref["sha256"])
    assert f"<td>{float(flex.E[-1]):.4g}</td>" in html


@pytest.mark.slow
def test_report_runs_no_simulation_and_imports_no_simulator(synthetic_report_imports):
    # the shared synthetic report was rendered whole in a process of its own, every figure drawn there (one
    # drawing worker), so the modules the figure code imports are checked too (tests/reports/conftest.py)
    assert synthetic_report_imports == []
    assert not (ROOT / "reports" / "simcache.py").exists()


def _copy_fixture(tmp_path) -> Path:
    import shutil
    shutil.copytree(DATA.parent / "artifacts", tmp_path / "artifacts")
    shutil.copy(DATA, tmp_path / "ledger.json")
    return tmp_path / "ledger.json"


def test_missing_artifact_gives_a_clear_message(tmp_path):
    led = _copy_fixture(tmp_path)
    ref = json.loads(led.read_text())["artifacts"]["figures"]["fig2_switching"]
    (tmp_path / ref["path"]).unlink()
    # the paper's figures only: the missing file is one of theirs (the claim figures cost time, test nothing here)
    res = render_report(led, tmp_path / "out", RenderOptions(pdf=False, claim_figures=False))
    html = res.html.read_text()
    assert "Fig. 2 not reproduced" in html and "artifact missing" in html and "flexflock verify --json" in html
    assert "fig1a" in res.figures and "fig2a" not in res.figures


@pytest.mark.slow
def test_altered_artifact_is_refused(tmp_path):
    from proofs_numeric.artifacts import load_trajectory, write_npz
    led = _copy_fixture(tmp_path)
    ref = json.loads(led.read_text())["artifacts"]["witnesses"][0]
    tr = load_trajectory(tmp_path / ref["path"], ref["sha256"])
    arrays = dict(tr.arrays, V=tr.V * 0.5)                      # a planted change of the saved data
    write_npz(tmp_path / ref["path"], arrays, tr.meta)
    # the witness figures only: the altered file is a witness (the paper's figures are most of the drawing time)
    res = render_report(led, tmp_path / "out", RenderOptions(pdf=False, paper_figures=False))
    assert "differs from the hash in the ledger" in res.html.read_text()
    assert not any("-w" in n for n in res.figures)


def test_ledger_without_artifacts_says_so(raw, tmp_path):
    led = copy.deepcopy(raw)
    led.pop("artifacts")
    p = tmp_path / "ledger.json"
    p.write_text(json.dumps(led))
    html = render_report(p, tmp_path / "out", RenderOptions(pdf=False)).html.read_text()
    assert "no saved trajectories" in html


def test_artifact_path_must_stay_beside_the_ledger(raw):
    bad = copy.deepcopy(raw)
    bad["artifacts"]["figures"]["fig1_flexible"]["path"] = "../../etc/x.npz"
    with pytest.raises(InputError) as exc:
        parse_ledger(bad, "bad.json")
    assert exc.value.field == "artifacts.figures.fig1_flexible.path"


def test_every_plot_needs_a_y_label():
    from flexflock_base.errors import InvalidArgument
    from reports import figures as F
    with pytest.raises(InvalidArgument):
        F.curves_figure("x", "c", [("a", [0, 1], [1, 2], None)], ylabel="")


def test_symlog_only_when_a_series_spans_decades():
    from reports.figures import spans_decades, symlog_threshold
    t = np.linspace(0, 10, 200)
    assert symlog_threshold(12 * np.exp(-3 * t)) is not None     # start-up spike over a converged tail
    assert symlog_threshold(1 + 0.1 * np.sin(t)) is None
    assert spans_decades(np.exp(-3 * t)) and not spans_decades(1 + t)
