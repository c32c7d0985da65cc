"""Open a page in real headless Chromium over the DevTools protocol (``--remote-debugging-pipe``).

No websocket and no port: Chromium reads NUL-separated JSON commands on fd 3 and writes replies and
events on fd 4. Used by the browser test to check that the HTML report loads cleanly (no console
errors, no failed or remote requests, figures with non-zero size, intact links) and to take a screenshot.
"""
from __future__ import annotations

import base64
import fcntl
import json
import os
import queue
import shutil
import subprocess
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

#: the flags the team agreed on for a quiet, offline, sandbox-free headless Chromium
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--disable-default-apps", "--disable-extensions", "--mute-audio", "--hide-scrollbars")

_PAGE_CHECKS = r"""
(() => {
  const out = {};
  const vis = el => { const r = el.getBoundingClientRect(); return {w: r.width, h: r.height}; };
  out.graphics = [...document.querySelectorAll('img, svg')].filter(e => !e.parentElement.closest('svg'))
      .map(e => Object.assign({id: (e.closest('figure') || {}).id || e.tagName}, vis(e)));
  out.maths = [...document.querySelectorAll('math')].map(vis);
  const ids = [...document.querySelectorAll('[id]')].map(e => e.id);
  out.duplicate_ids = ids.filter((x, i) => ids.indexOf(x) !== i);
  out.rows = [...document.querySelectorAll('table.ledger tbody tr')].map(tr => {
      const a = tr.querySelector('a.rowlink'); const h = a ? a.getAttribute('href') : null;
      return {href: h, target: !!(h && h.startsWith('#') && document.getElementById(h.slice(1)))}; });
  out.broken_links = [...document.querySelectorAll('a[href]')].map(a => a.getAttribute('href'))
      .filter(h => h.startsWith('#') && !document.getElementById(h.slice(1)));
  out.external = [...document.querySelectorAll('[src], [href]')]
      .map(e => e.getAttribute('src') || e.getAttribute('href'))
      .filter(u => !u.startsWith('#') && !u.startsWith('data:'));
  out.scroll_width = document.documentElement.scrollWidth; out.inner_width = window.innerWidth;
  out.height = document.documentElement.scrollHeight; out.title = document.title;
  out.sections = [...document.querySelectorAll('section[id]')].map(s => s.id);
  return out;
})()
"""


@dataclass(frozen=True)
class PageReport:
    """What Chromium saw. ``checks`` is the result of the in-page script (see ``_PAGE_CHECKS``)."""

    console_errors: tuple
    failed_requests: tuple
    requests: tuple           #: every URL the page requested (the document itself included)
    checks: dict
    screenshot: Path | None


@dataclass(frozen=True)
class BrowserOptions:
    width: int = 1280
    height: int = 900
    mobile: bool = False
    scale: float = 1.0
    full_page: bool = False        #: screenshot the whole page (capped at max_shot_height pixels)
    max_shot_height: int = 12000
    load_timeout_s: float = 60.0   #: page load (large inline SVGs take a moment on 2 shared cores)
    start_timeout_s: float = 60.0


def chromium_path() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        p = shutil.which(name)
        if p:
            return p
    return None


class _Pipe:
    """A DevTools session over fds 3/4 of a Chromium child process."""

    def __init__(self, exe: str, profile: str, timeout: float):
        to_child_r, self._w = os.pipe()
        self._r, from_child_w = os.pipe()

        def child_fds():  # runs in the child before exec: put the pipe ends on fds 3 and 4
            hi_r = fcntl.fcntl(to_child_r, fcntl.F_DUPFD, 100)
            hi_w = fcntl.fcntl(from_child_w, fcntl.F_DUPFD, 100)
            os.dup2(hi_r, 3)
            os.dup2(hi_w, 4)

        self.proc = subprocess.Popen([exe, *FLAGS, f"--user-data-dir={profile}", "--remote-debugging-pipe",
                                      "about:blank"], stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                     stderr=subprocess.PIPE, preexec_fn=child_fds,  # noqa: PLW1509  (fcntl/dup2 only, no locks)
                                     pass_fds=(3, 4))
        os.close(to_child_r)
        os.close(from_child_w)
        self._id = 0
        self._events: queue.Queue[dict] = queue.Queue()
        self._replies: dict[int, dict] = {}
        self._cv = threading.Condition()
        self._timeout = timeout
        threading.Thread(target=self._read, daemon=True).start()
        threading.Thread(target=self.proc.stderr.read, daemon=True).start()  # drain, never block Chromium

    def _read(self):
        buf = b""
        while True:
            chunk = os.read(self._r, 1 << 16)
            if not chunk:
                with self._cv:
                    self._replies[-1] = {"closed": True}
                    self._cv.notify_all()
                return
            buf += chunk
            while b"\0" in buf:
                raw, buf = buf.split(b"\0", 1)
                msg = json.loads(raw)
                if "id" in msg:
                    with self._cv:
                        self._replies[msg["id"]] = msg
                        self._cv.notify_all()
                else:
                    self._events.put(msg)

    def send(self, method: str, params: dict | None = None, session: str | None = None) -> dict:
        self._id += 1
        mid = self._id
        msg = {"id": mid, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self._w, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + self._timeout
        with self._cv:
            while mid not in self._replies:
                if -1 in self._replies:
                    raise RuntimeError(f"chromium closed the DevTools pipe during {method}")
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError(f"no reply to {method} within {self._timeout} s")
                self._cv.wait(left)
            reply = self._replies.pop(mid)
        if "error" in reply:
            raise RuntimeError(f"{method}: {reply['error']}")
        return reply.get("result", {})

    def events(self, timeout: float):
        try:
            return self._events.get(timeout=timeout)
        except queue.Empty:
            return None

    def close(self):
        try:
            self.send("Browser.close")
        except (RuntimeError, TimeoutError, OSError):  # already gone: fall through to terminate
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.terminate()
            self.proc.wait(timeout=10)
        for fd in (self._w, self._r):
            try:
                os.close(fd)
            except OSError:
                pass


def _event_problem(ev: dict, sink: dict):
    m, p = ev.get("method"), ev.get("params", {})
    if m == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
        sink["console"].append(" ".join(str(a.get("value", a.get("description", ""))) for a in p.get("args", [])))
    elif m == "Runtime.exceptionThrown":
        sink["console"].append(p.get("exceptionDetails", {}).get("text", "exception"))
    elif m == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
        e = p["entry"]
        sink["console"].append(f"{e.get('source')}: {e.get('text')} {e.get('url', '')}".strip())
    elif m == "Network.loadingFailed":
        sink["failed"].append(f"{p.get('requestId')}: {p.get('errorText')} {p.get('blockedReason', '')}".strip())
    elif m == "Network.requestWillBeSent":
        sink["requests"].append(p.get("request", {}).get("url", ""))
    elif m == "Page.loadEventFired":
        sink["loaded"] = True


def inspect_page(html: Path, screenshot: Path | None = None, opts: BrowserOptions = BrowserOptions()) -> PageReport:
    """Load ``html`` (a local file) and report console errors, requests and the in-page checks."""
    exe = chromium_path()
    if exe is None:
        raise FileNotFoundError("chromium is not installed")
    profile = tempfile.mkdtemp(prefix="flexflock-chromium-")
    pipe = _Pipe(exe, profile, opts.start_timeout_s)
    try:
        target = pipe.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        sid = pipe.send("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        for dom in ("Page", "Runtime", "Log", "Network"):
            pipe.send(f"{dom}.enable", {}, sid)
        pipe.send("Emulation.setDeviceMetricsOverride", {"width": opts.width, "height": opts.height,
                                                         "deviceScaleFactor": opts.scale, "mobile": opts.mobile}, sid)
        sink = {"console": [], "failed": [], "requests": [], "loaded": False}
        pipe.send("Page.navigate", {"url": Path(html).resolve().as_uri()}, sid)
        deadline = time.monotonic() + opts.load_timeout_s
        while not sink["loaded"] and time.monotonic() < deadline:
            ev = pipe.events(0.5)
            if ev is not None:
                _event_problem(ev, sink)
        if not sink["loaded"]:
            raise TimeoutError(f"{html} did not finish loading within {opts.load_timeout_s} s")
        res = pipe.send("Runtime.evaluate", {"expression": _PAGE_CHECKS, "returnByValue": True}, sid)
        checks = res.get("result", {}).get("value", {})
        shot = None
        if screenshot is not None:
            args = {"format": "png"}
            if opts.full_page:
                h = min(int(checks.get("height", opts.height)), opts.max_shot_height)
                args.update(captureBeyondViewport=True, clip={"x": 0, "y": 0, "width": opts.width, "height": h,
                                                              "scale": 1})
            data = pipe.send("Page.captureScreenshot", args, sid)["data"]
            screenshot = Path(screenshot)
            screenshot.parent.mkdir(parents=True, exist_ok=True)
            screenshot.write_bytes(base64.b64decode(data))
            shot = screenshot
        while (ev := pipe.events(0.2)) is not None:  # late events (e.g. a failed request after load)
            _event_problem(ev, sink)
        return PageReport(tuple(sink["console"]), tuple(sink["failed"]), tuple(sink["requests"]), checks, shot)
    finally:
        pipe.close()
        shutil.rmtree(profile, ignore_errors=True)
