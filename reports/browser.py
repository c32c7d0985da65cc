"""Open the HTML report in the system's headless Chromium through Playwright (nothing is downloaded).

Playwright drives the Debian ``chromium`` binary given by ``executable_path``. :func:`inspect_page` loads a
local file and reports console errors, page errors, every request and failed request, and the in-page
checks of :data:`PAGE_CHECKS` (graphics and formulas with their sizes, links and their targets, the
first-screen theorem table and the claim table, horizontal overflow); :func:`screenshots` photographs the top of the report at
desktop and phone width.
"""
from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

from playwright.sync_api import sync_playwright

from flexflock_base.atomic import atomic_path
from flexflock_base.settings import settings_type

#: quiet, offline, sandbox-free headless Chromium (root in CI)
FLAGS = ("--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--disable-default-apps", "--disable-extensions",
         "--mute-audio", "--hide-scrollbars")

PAGE_CHECKS = r"""
() => {
  const out = {};
  const vis = el => { const r = el.getBoundingClientRect(); return {w: r.width, h: r.height}; };
  out.graphics = [...document.querySelectorAll('img, svg')].filter(e => !e.parentElement.closest('svg'))
      .map(e => Object.assign({id: (e.closest('figure') || {}).id || e.tagName}, vis(e)));
  out.maths = [...document.querySelectorAll('math')].map(vis);
  out.mathboxes = [...document.querySelectorAll('.mathbox')].map(b => ({
      overflow: getComputedStyle(b).overflowX, scroll: b.scrollWidth, client: b.clientWidth}));
  const ids = [...document.querySelectorAll('[id]')].map(e => e.id);
  out.duplicate_ids = ids.filter((x, i) => ids.indexOf(x) !== i);
  out.links = [...document.querySelectorAll('a[href]')].map(a => a.getAttribute('href'));
  out.broken_links = out.links.filter(h => !(h.startsWith('#') && document.getElementById(h.slice(1))));
  out.rows = [...document.querySelectorAll('table.ledger tbody tr')].map(tr => {
      const a = tr.querySelector('a.rowlink'); const h = a ? a.getAttribute('href') : null;
      return {href: h, target: !!(h && h.startsWith('#') && document.getElementById(h.slice(1)))}; });
  out.claim_rows = [...document.querySelectorAll('#claim-table tr.claimrow')].map(tr => ({
      claim: tr.dataset.claim, verdict: tr.dataset.verdict, extra: tr.dataset.extra === 'yes', origin: tr.dataset.origin,
      shown: tr.querySelector('td:nth-child(3)').innerText.trim()}));
  out.claim_counts = Object.fromEntries([...document.querySelectorAll('#claim-counts li')].map(li =>
      [li.dataset.verdict, parseInt(li.querySelector('.n').innerText, 10)]));
  out.proposal_counts = Object.fromEntries([...document.querySelectorAll('#proposal-counts li[data-origin]')].map(li =>
      [li.dataset.origin, Object.fromEntries([...li.querySelectorAll('[data-verdict]')].map(s =>
          [s.dataset.verdict, parseInt(s.dataset.n, 10)]))]));
  out.paper_total = [...document.querySelectorAll('#claim-counts li .n')].reduce((a, e) => a + parseInt(e.innerText, 10), 0);
  out.erratum = [...document.querySelectorAll('li.erratum-entry')].map(li => {
      const c = li.querySelector('.corrected');
      return {number: parseInt(li.id.replace('erratum-', ''), 10), label: li.dataset.label, method: li.dataset.method,
              shown: li.dataset.shown === 'yes', chars: c ? c.textContent.replace(/\s+/g, '').length : 0,
              reason: li.innerText.includes('Not shown:') || li.dataset.shown === 'yes'}; });
  out.corrected_chars = [...document.querySelectorAll('.mathbox.corrected')].map(b =>
      b.textContent.replace(/\s+/g, '').length);
  const table = document.getElementById('claim-table');
  out.claim_table_top = table ? table.getBoundingClientRect().top + window.scrollY : null;
  out.theorem_rows = [...document.querySelectorAll('#theorem-table tr.theoremrow')].map(tr => ({
      id: tr.dataset.id, kind: tr.dataset.kind, verdict: tr.dataset.verdict,
      shown: tr.querySelector('td:nth-child(2) .v').innerText.trim(),
      detail: (tr.querySelector('a.detail') || {getAttribute: () => null}).getAttribute('href')}));
  const tt = document.getElementById('theorem-table');
  out.theorem_table_top = tt ? tt.getBoundingClientRect().top + window.scrollY : null;
  out.theorem_table_bottom = tt ? tt.getBoundingClientRect().bottom + window.scrollY : null;
  out.external = [...document.querySelectorAll('[src], [href]')]
      .map(e => e.getAttribute('src') || e.getAttribute('href'))
      .filter(u => !u.startsWith('#') && !u.startsWith('data:'));
  out.scroll_width = document.documentElement.scrollWidth; out.inner_width = window.innerWidth;
  out.body_scroll_width = document.body.scrollWidth;
  out.height = document.documentElement.scrollHeight; out.title = document.title;
  out.sections = [...document.querySelectorAll('section[id]')].map(s => s.id);
  out.warning = !!document.getElementById('count-warning');
  return out;
}
"""


@dataclass(frozen=True)
class PageReport:
    """What Chromium saw. ``checks`` is the result of :data:`PAGE_CHECKS`."""

    console_errors: tuple
    failed_requests: tuple
    requests: tuple           #: every URL the page requested (the document itself included)
    checks: dict
    screenshot: Path | None


@settings_type("browser")
@dataclass(frozen=True)
class BrowserOptions:
    width: int = 1280
    height: int = 900
    mobile: bool = False
    scale: float = 1.0
    full_page: bool = False        #: screenshot the whole page instead of the first screen
    element: str = ""              #: CSS selector: screenshot only this element (e.g. the erratum block)
    max_element_height: int = 4000  #: px: an element taller than this is cut at its first 4000 px
    load_timeout_s: float = 120.0  #: page load (large inline SVGs take a moment on 2 shared cores)


PHONE = BrowserOptions(width=390, height=844, mobile=True, scale=2)


def chromium_path() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        p = shutil.which(name)
        if p:
            return p
    return None


def inspect_page(html: Path, screenshot: Path | None = None, opts: BrowserOptions = BrowserOptions()) -> PageReport:
    """Load ``html`` (a local file) and report console errors, requests and the in-page checks."""
    return inspect_pages(html, [(screenshot, opts)])[0]


def inspect_pages(html: Path, views) -> list[PageReport]:
    """:func:`inspect_page` for several ``views`` ((screenshot path or None, :class:`BrowserOptions`), ...) of
    one page, in one browser: every view starts loading before the first is awaited, so the loads (seconds
    each for a report of large inline SVGs) overlap instead of queueing."""
    exe = chromium_path()
    if exe is None:
        raise FileNotFoundError("chromium is not installed")
    uri = Path(html).resolve().as_uri()
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=exe, args=list(FLAGS))
        try:
            opened = []
            for screenshot, opts in views:
                console, failed, requests = [], [], []
                page = browser.new_page(viewport={"width": opts.width, "height": opts.height},
                                        device_scale_factor=opts.scale, is_mobile=opts.mobile)
                page.on("console", lambda m, c=console: c.append(m.text) if m.type in ("error", "assert") else None)
                page.on("pageerror", lambda exc, c=console: c.append(f"page error: {exc}"))
                page.on("request", lambda r, q=requests: q.append(r.url))
                page.on("requestfailed", lambda r, f=failed: f.append(f"{r.url}: {r.failure}"))
                page.goto(uri, wait_until="commit", timeout=opts.load_timeout_s * 1000)
                opened.append((page, screenshot, opts, console, failed, requests))
            out = []
            for page, screenshot, opts, console, failed, requests in opened:
                page.wait_for_load_state("load", timeout=opts.load_timeout_s * 1000)
                checks = page.evaluate(PAGE_CHECKS)
                shot = None
                if screenshot is not None:
                    shot = Path(screenshot)
                    with atomic_path(shot, suffix=".png") as tmp:
                        box = page.evaluate(_BOX, opts.element) if opts.element else None
                        if box:   # the element in a viewport as tall as it is (a full-page shot of the real
                            # report's inline SVGs takes longer than the timeout on shared cores)
                            h = min(int(box["height"]) + 1, opts.max_element_height)
                            page.set_viewport_size({"width": opts.width, "height": h})
                            top = page.evaluate(_SCROLL_TO, opts.element)
                            page.screenshot(path=str(tmp), clip={"x": box["x"], "y": top, "width": box["width"],
                                                                 "height": h}, type="png",
                                            timeout=opts.load_timeout_s * 1000)
                        else:
                            page.screenshot(path=str(tmp), full_page=opts.full_page, type="png")
                out.append(PageReport(tuple(console), tuple(failed), tuple(requests), checks, shot))
        finally:
            browser.close()
    return out


#: the page box of the element a selector names (None when the page has none)
_BOX = """sel => { const e = document.querySelector(sel); if (!e) return null; const r = e.getBoundingClientRect();
  return {x: r.left + window.scrollX, y: r.top + window.scrollY, width: r.width, height: r.height}; }"""
#: scroll the element to the top of the viewport; its top in viewport coordinates
_SCROLL_TO = """sel => { const e = document.querySelector(sel); window.scrollTo(0, e.getBoundingClientRect().top
  + window.scrollY); return e.getBoundingClientRect().top; }"""
#: the erratum block, photographed on its own (desktop width)
ERRATUM_VIEW = BrowserOptions(element="#erratum-block")


def screenshots(html: Path, out_dir: Path) -> list[Path]:
    """``out_dir``/screenshot.png (top of the report, desktop), screenshot-phone.png (phone width) and
    screenshot-erratum.png (the erratum block)."""
    out_dir = Path(out_dir)
    shots = [out_dir / "screenshot.png", out_dir / "screenshot-phone.png", out_dir / "screenshot-erratum.png"]
    inspect_pages(html, [(shots[0], BrowserOptions()), (shots[1], PHONE), (shots[2], ERRATUM_VIEW)])
    return shots
