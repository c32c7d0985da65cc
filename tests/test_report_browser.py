"""The HTML report opened in real headless Chromium (DevTools protocol over --remote-debugging-pipe).

Checks: no console errors, no failed or remote requests, every figure and formula has non-zero size,
every ledger row links to an existing section, unique ids, no horizontal overflow on a phone-sized
viewport. Screenshots are kept as artefacts in reports/out/ (paths printed)."""
from __future__ import annotations

from pathlib import Path

import pytest

from reports.browser import BrowserOptions, chromium_path, inspect_page
from reports.render import RenderOptions, render_report

DATA = Path(__file__).parent / "data" / "synthetic_ledger.json"
ROOT = Path(__file__).resolve().parents[1]
ARTEFACTS = ROOT / "reports" / "out"

pytestmark = pytest.mark.skipif(chromium_path() is None, reason="chromium not installed (apt-get install chromium)")


@pytest.fixture(scope="module")
def html(tmp_path_factory):
    out = tmp_path_factory.mktemp("browser")
    res = render_report(DATA, out, RenderOptions(pdf=False, cache_dir=ROOT / ".flexflock_cache" / "report"))
    return res.html


@pytest.fixture(scope="module")
def desktop(html):
    shot = ARTEFACTS / "screenshot.png"
    rep = inspect_page(html, shot, BrowserOptions(full_page=True))
    print(f"\nscreenshot: {shot}")
    return rep


def test_loads_without_console_errors_or_failed_requests(desktop, html):
    assert desktop.console_errors == ()
    assert desktop.failed_requests == ()
    assert list(desktop.requests) == [html.resolve().as_uri()]   # the document itself, nothing else
    assert desktop.checks["external"] == []


def test_every_graphic_and_formula_has_size(desktop):
    g = desktop.checks["graphics"]
    assert g, "no figures on the page"
    assert all(x["w"] > 0 and x["h"] > 0 for x in g), [x for x in g if not (x["w"] > 0 and x["h"] > 0)]
    m = desktop.checks["maths"]
    assert m and all(x["w"] > 0 and x["h"] > 0 for x in m)


def test_every_ledger_row_links_to_a_section(desktop):
    rows = desktop.checks["rows"]
    assert len(rows) == 7
    assert all(r["href"] and r["target"] for r in rows), rows
    assert desktop.checks["broken_links"] == []
    assert desktop.checks["duplicate_ids"] == []
    for s in ("summary", "ledger", "claims", "derivations", "equations", "figures", "manifest"):
        assert s in desktop.checks["sections"]


def test_paper_figures_rendered_when_builtins_exist(desktop, html):
    scn = pytest.importorskip("flexflock_ref.scenario")
    from reports.paperfigs import FIG1, FIG2
    missing = [n for n in (*FIG1.values(), FIG2) if n not in scn.BUILTIN_SCENARIOS]
    if missing:
        pytest.skip(f"built-in scenarios not available: {', '.join(missing)}")
    ids = {g["id"] for g in desktop.checks["graphics"]}
    for k in "abcdef":
        assert f"fig-fig1{k}" in ids
    for k in "abcdev":
        assert f"fig-fig2{k}" in ids
    text = html.read_text()
    assert "not reproduced" not in text
    from reports.simcache import cached_simulation
    flex = cached_simulation(FIG1["flex"], ROOT / ".flexflock_cache" / "report")
    # the number beside the panels is the simulation's, not a constant
    assert f"<dt>E_f (final, simulated)</dt><dd>{float(flex.E[-1]):.6g}</dd>" in text


def test_screenshot_saved(desktop):
    data = desktop.screenshot.read_bytes()
    assert data.startswith(b"\x89PNG") and len(data) > 10_000


def test_phone_viewport_has_no_horizontal_overflow(html):
    shot = ARTEFACTS / "screenshot-phone.png"
    rep = inspect_page(html, shot, BrowserOptions(width=390, height=844, mobile=True, scale=2))
    print(f"\nphone screenshot: {shot}")
    assert rep.console_errors == ()
    assert rep.checks["scroll_width"] <= rep.checks["inner_width"], rep.checks["scroll_width"]
