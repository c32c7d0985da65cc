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
from reports.ledger import EQUATION_VERDICTS, VERDICTS, load_ledger, parse_ledger
from reports.render import RenderOptions, render_report
from reports.texescape import tex_escape, verbatim_block

DATA = Path(__file__).parent / "data" / "synthetic_ledger.json"
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def raw():
    return json.loads(DATA.read_text())


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    res = render_report(DATA, out, RenderOptions(paper_figures=False, pdf=False,
                                                 cache_dir=ROOT / ".flexflock_cache" / "report"))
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
    assert rep2.counts == expect and "disagrees" in rep2.count_warning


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
    assert html.index('id="summary"') < html.index('id="ledger"') < html.index('id="claims"')
    assert "synthetic-banner" in html
    for f in raw["findings"]:
        assert f.replace("&", "&amp;") in html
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
    assert any(name.endswith("-series") for name in res.figures)
    assert html.count("<svg") == len(res.figures)
    for name in res.figures:
        pdf = res.tex.parent / "figures" / f"{name}.pdf"
        assert pdf.read_bytes().startswith(b"%PDF")
        assert f"figures/{name}.pdf" in tex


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
    tex = render_latex(build_report(parse_ledger(raw, "x.json")), date="2000-01-01")
    assert "\\{bad\\} \\textbackslash{}latex \\~{} \\^{} \\# characters" in tex
    assert "$\\lambda$ $\\leq$ 1" in tex
    assert tex.isascii()


def test_html_render_is_deterministic(raw):
    rep = build_report(parse_ledger(raw, "x.json"))
    assert render_html(rep) == render_html(build_report(parse_ledger(raw, "x.json")))


def test_witness_scenario_is_simulated_and_drawn(rendered):
    res, html, _ = rendered
    assert any(n.endswith("-traj") for n in res.figures) and any(n.endswith("-v") for n in res.figures)
    assert "witness scenario not simulated" not in html


_SMALL = """[scenario]
name = "small_{name}"
[model]
field = "{field}"
policy = "{policy}"
potential = "{potential}"
d_nom = 2.0
lambda = 1.0
k_f = 1.0
{r}
[graph]
kind = "{graph}"
[initial]
x = [-0.5, 0.2, 0.6, -0.2, 0.9]
y = [0.3, -0.4, 0.2, 0.6, 0.9]
theta = [0.3, -1.0, 2.0, 0.5, 1.5]
d = 0.0
[run]
t_end = 3.0
samples = 61
"""


def _small(tmp_path, name, **kw):
    p = tmp_path / f"{name}.toml"
    p.write_text(_SMALL.format(name=name, **kw))
    return str(p)


def test_paper_figures_code_on_small_scenarios(tmp_path, monkeypatch):
    """fig1/fig2 on short custom scenarios, while the built-ins are missing (once they exist, the browser
    test renders and checks the real Fig. 1 / Fig. 2, and this would only repeat that at ~10 s)."""
    scn = pytest.importorskip("flexflock_ref.scenario")
    import reports.paperfigs as P
    if all(n in scn.BUILTIN_SCENARIOS for n in (*P.FIG1.values(), P.FIG2)):
        pytest.skip("built-in paper scenarios exist: Fig. 1/2 are exercised by test_report_browser.py")
    import reports.paperfigs as P
    flex = _small(tmp_path, "flex", field="cubic", policy="asp", potential="quadratic", r="", graph="complete")
    std = _small(tmp_path, "std", field="cubic", policy="fixed", potential="quadratic", r="", graph="complete")
    sw = _small(tmp_path, "sw", field="cubic", policy="asp", potential="log_barrier", r="r = 4.0", graph="radius")
    monkeypatch.setattr(P, "FIG1", {"flex": flex, "standard": std})
    monkeypatch.setattr(P, "FIG2", sw)
    cache = tmp_path / "cache"
    g1, g2 = P.fig1(cache), P.fig2(cache)
    assert [f.name for f in g1.figures] == ["fig1a", "fig1b", "fig1c", "fig1d", "fig1e", "fig1f"]
    assert [f.name for f in g2.figures] == ["fig2a", "fig2b", "fig2c", "fig2d", "fig2e", "fig2v"]
    from reports.simcache import cached_simulation
    tr = cached_simulation(flex, cache)
    notes = dict(g1.notes)
    assert notes["E_f (final, simulated)"] == f"{float(tr.E[-1]):.6g}" and notes["E_f (paper)"] == "0.57"
    assert dict(g2.notes)["r"] == "4"
    assert all(f.svg.startswith("<svg") and f.pdf.startswith(b"%PDF") for f in (*g1.figures, *g2.figures))


def test_simulation_cache_hit_does_not_simulate(tmp_path, monkeypatch):
    pytest.importorskip("flexflock_ref.simulate")
    import reports.simcache as S
    spec = _small(tmp_path, "c", field="quadratic", policy="asp", potential="quadratic", r="", graph="complete")
    first = S.cached_simulation(spec, tmp_path)
    load, _, to_toml = S.simulator()

    def no_sim(*a, **k):
        raise AssertionError("simulated although cached")
    monkeypatch.setattr(S, "simulator", lambda: (load, no_sim, to_toml))
    again = S.cached_simulation(spec, tmp_path)
    assert np.array_equal(first.x, again.x) and again.params == first.params
    (tmp_path / "c.toml").write_text((tmp_path / "c.toml").read_text().replace("t_end = 3.0", "t_end = 2.0"))
    with pytest.raises(AssertionError, match="simulated although cached"):
        S.cached_simulation(spec, tmp_path)   # changed content: a new key
