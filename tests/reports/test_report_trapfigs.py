"""One picture per trapping class (issue 27 item 6): drawn from the ledger's ``trapping_classes`` numbers only
(the critical point's positions and the edges' active bounds), placed after the class table in the HTML and
the PDF, and linked from the table."""
from __future__ import annotations

import copy
import json
import math
import re

import numpy as np
import pytest

from flexflock_base.errors import InputError
from reports.render import RenderOptions, render_report
from reports.trapfigs import trap_caption, trap_figure, trap_view
from tests.paths import SYNTHETIC_LEDGER

H = math.sqrt(3) / 2
#: the N = 4 class of the real quick ledger (an equilateral triangle with its centre), trimmed
TRIANGLE = {
    "id": "trap-N4-quadratic-0e0c0346", "description": "triangle with its centre", "n": 4, "field": ["quadratic"],
    "potential": "quadratic", "lambda": 0.1678,
    "active_bounds": {"upper": [[1, 2], [1, 3], [2, 3]], "lower": [[0, 1], [0, 2], [0, 3]], "rest": [],
                      "counts": {"upper": 3, "lower": 3, "rest": 0}},
    "ratios": [1.0, 1.0, 1.0, math.sqrt(3), math.sqrt(3), math.sqrt(3)],
    "critical_point_X": [[0.0, 0.0], [1.0, 0.0], [-0.5, -H], [-0.5, H]],
    "lambda_vanish": {"lambda_vanish_lo": 0.274653, "lambda_vanish_hi": 0.274654,
                      "reason": "Newton loses the branch (a fold: the critical point merges with another)",
                      "method": "continuation in lambda (Newton on the gauge-fixed G = 0)"},
    "witnesses": [{"claim": "thm1_convergence"}], "certificate": {"status": "PROVED", "method": "arb (python-flint)"}}


def test_the_view_reads_positions_and_bounds_and_its_ratios_are_the_ledgers():
    v = trap_view(TRIANGLE)
    assert v.n == 4 and v.X.shape == (4, 2) and len(v.edges) == 6
    assert {b for *_, b in v.edges} == {"upper", "lower"}
    assert np.allclose(sorted(v.ratios()), TRIANGLE["ratios"])
    # the spokes (lower bound) have ratio 1, the sides (upper bound) sqrt 3
    for (i, j, b), r in zip(v.edges, v.ratios()):
        assert math.isclose(r, 1.0 if b == "lower" else math.sqrt(3), rel_tol=1e-12)
    cap = trap_caption(v)
    assert "3 edge(s) with s at its upper bound" in cap and "3 at its lower bound" in cap and "0 at rest" in cap
    assert "0.274653" in cap and "PROVED" in cap


def test_the_picture_has_an_edge_per_ledger_edge_and_the_ratio_labels():
    import matplotlib.pyplot as plt

    from reports.trapfigs import BOUNDS, draw_trap
    v = trap_view(TRIANGLE)
    fig, ax = plt.subplots()
    draw_trap(ax, v)
    drawn = [ln for ln in ax.get_lines() if len(ln.get_xdata()) == 2]
    assert len(drawn) == 6
    assert sorted(ln.get_color() for ln in drawn) == sorted([BOUNDS["upper"][0]] * 3 + [BOUNDS["lower"][0]] * 3)
    labels = sorted(t.get_text() for t in ax.texts)
    assert labels == sorted(["1", "1", "1", "1.73", "1.73", "1.73", "1", "2", "3", "4"])
    plt.close(fig)
    out = trap_figure("trap-x", v, trap_caption(v))
    assert out.svg.startswith("<svg") and out.pdf.startswith(b"%PDF")


def test_an_edge_too_short_to_see_gets_an_inset():
    import matplotlib.pyplot as plt

    from reports.trapfigs import draw_trap
    row = copy.deepcopy(TRIANGLE)
    row["critical_point_X"][1] = [0.001, 0.0]       # agents 1 and 2 almost on top of each other
    fig, ax = plt.subplots()
    draw_trap(ax, trap_view(row))
    assert [a.get_title() for a in ax.child_axes] == ["agents 1, 2 enlarged"]
    plt.close(fig)
    fig, ax = plt.subplots()
    draw_trap(ax, trap_view(TRIANGLE))
    assert not ax.child_axes
    plt.close(fig)


def test_a_row_without_a_critical_point_gets_no_picture_and_bad_indices_are_input_errors():
    assert trap_view({k: v for k, v in TRIANGLE.items() if k != "critical_point_X"}) is None
    bad = copy.deepcopy(TRIANGLE)
    bad["active_bounds"]["upper"].append([1, 7])
    with pytest.raises(InputError, match=r"trapping_classes\[3\]\.active_bounds\.upper"):
        trap_view(bad, "trapping_classes[3]")
    with pytest.raises(InputError, match="critical_point_X"):
        trap_view(dict(TRIANGLE, critical_point_X=[[0.0, 1.0, 2.0]]))


def _section(html: str, sid: str) -> str:
    m = re.search(rf'<section id="{sid}".*?</section>', html, re.DOTALL)
    return m.group(0) if m else ""


def test_the_report_places_one_picture_per_class_after_the_table(tmp_path):
    led = json.loads(SYNTHETIC_LEDGER.read_text())
    led.pop("artifacts", None)
    second = dict(copy.deepcopy(TRIANGLE), id="trap-second")
    no_point = {k: v for k, v in dict(TRIANGLE, id="trap-no-point").items() if k != "critical_point_X"}
    led["trapping_classes"] = [TRIANGLE, second, no_point]
    p = tmp_path / "ledger.json"
    p.write_text(json.dumps(led))
    res = render_report(p, tmp_path / "out", RenderOptions(pdf=False, claim_figures=False, paper_figures=False))
    sec = _section(res.html.read_text(), "trapping-classes")
    assert sec.count("<figure id=\"fig-trap-") == 2 and sec.count("<svg") == 2
    assert sec.index('id="trapping-table"') < sec.index('id="trapping-figures"')
    assert 'href="#fig-trap-trap-second"' in sec and 'href="#fig-trap-trap-no-point"' not in sec
    # the table's cells are words, not the ledger's objects: bound counts, distinct ratios, no solver method
    row = re.search(r'<tr data-id="trap-N4-quadratic-0e0c0346">.*?</tr>', sec, re.DOTALL).group(0)
    assert "3 at the upper bound, 3 at the lower, 0 at rest" in row and "1 ×3, 1.73 ×3" in row
    assert "the branch ends (a fold: the critical point merges with another)" in row
    assert "Newton" not in row and "python-flint" not in row
    assert (tmp_path / "out" / "figures" / "trap-trap-second.pdf").exists()
    tex = (tmp_path / "out" / "report.tex").read_text()
    assert tex.count("figures/trap-trap-") == 2 and r"\hyperref[fig-trap-trap-second]" in tex
