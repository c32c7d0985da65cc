"""STATE.json: one state of the closed loop, read as data (input of ``flexflock eval``).

STATE.json (``"format": "flexflock-state"``, ``"version": 1``)::

    {"format": "flexflock-state", "version": 1,
     "x": [N numbers], "y": [N numbers], "theta": [N numbers],
     "edges": [[i, j], ...],          # optional: the graph at this state (i != j, 0-based)
     "d": [M numbers]}                # optional, needs "edges": d per listed edge (default d_nom)

Without ``edges`` the graph is the scenario's (``complete`` / ``edges``); for a ``radius`` scenario it
is every pair with mu_ij < r at this state. Numbers are JSON numbers (no NaN / Infinity), finite and of
magnitude at most ``LIMITS.max_abs_value``; the file is read within the limits of
:mod:`flexflock_base.inputs` (UTF-8, size, nesting depth, integer digits). Checks that need the
scenario's field (coinciding gradients on an edge, a log-barrier edge with mu >= r) are
:func:`flexflock_ref.oracle.pointoracle.check_state_domain`.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from flexflock_base.errors import InputError
from flexflock_base.inputs import finite_number, load_json, read_text
from flexflock_base.limits import LIMITS

STATE_FORMAT = "flexflock-state"
STATE_VERSION = 1
_STATE_KEYS = {"format", "version", "x", "y", "theta", "edges", "d", "comment"}


@dataclass(frozen=True)
class State:
    """One state of the closed loop.

    Attributes
    ----------
    x, y, theta : ndarray (N,)
    edges : tuple of (i, j) with i < j, or None (use the scenario's graph)
    d : ndarray (M,) or None (d_nom on every edge)
    """

    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    edges: tuple | None = None
    d: np.ndarray | None = None

    @property
    def n(self) -> int:
        return self.x.shape[0]

    def to_json(self) -> dict:
        out = {"format": STATE_FORMAT, "version": STATE_VERSION, "x": self.x.tolist(), "y": self.y.tolist(),
               "theta": self.theta.tolist()}
        if self.edges is not None:
            out["edges"] = [list(e) for e in self.edges]
        if self.d is not None:
            out["d"] = self.d.tolist()
        return out


def _short(v, width: int = 40) -> str:
    """``repr(v)`` cut to ``width`` characters (a message stays one short line)."""
    r = repr(v)
    return r if len(r) <= width else r[:width - 3] + "..."


def _numbers(obj, key: str, src: str, n: int | None) -> np.ndarray:
    v = obj.get(key)
    if not isinstance(v, list):
        raise InputError("must be a list of numbers", source=src, field=key)
    if n is not None and len(v) != n:
        raise InputError(f"has {len(v)} entries, expected {n}", source=src, field=key)
    if n is None and not 2 <= len(v) <= LIMITS.max_agents:
        raise InputError(f"{len(v)} agents (need 2..{LIMITS.max_agents})", source=src, field=key)
    return np.array([finite_number(a, src, f"{key}[{k}]") for k, a in enumerate(v)], dtype=float)


def state_from_dict(obj, src: str = "<state>") -> State:
    """Validate a parsed STATE.json object."""
    if not isinstance(obj, dict):
        raise InputError("top level must be a JSON object", source=src)
    extra = sorted(set(obj) - _STATE_KEYS)
    if extra:
        raise InputError(f"unknown key(s) {', '.join(_short(k) for k in extra[:3])}", source=src,
                         field=_short(extra[0]).strip("'"))
    if obj.get("format", STATE_FORMAT) != STATE_FORMAT:
        raise InputError(f"format {_short(obj.get('format'))} is not {STATE_FORMAT!r}", source=src, field="format")
    version = obj.get("version")
    if "version" not in obj:
        raise InputError(f"missing (this reader: {STATE_VERSION})", source=src, field="version")
    if isinstance(version, bool) or version != STATE_VERSION:
        raise InputError(f"version {_short(version)} is not supported (this reader: {STATE_VERSION})",
                         source=src, field="version")
    x = _numbers(obj, "x", src, None)
    n = len(x)
    y, th = _numbers(obj, "y", src, n), _numbers(obj, "theta", src, n)
    edges = d = None
    if "edges" in obj:
        raw = obj["edges"]
        if not isinstance(raw, list):
            raise InputError("must be a list of [i, j] pairs", source=src, field="edges")
        if len(raw) > n * (n - 1) // 2:
            raise InputError(f"{len(raw)} edges, more than the {n * (n - 1) // 2} pairs of {n} agents", source=src,
                             field="edges")
        out = []
        for k, e in enumerate(raw):
            ok = (isinstance(e, list) and len(e) == 2 and all(isinstance(a, int) and not isinstance(a, bool)
                                                                for a in e))
            if not ok or e[0] == e[1] or not all(0 <= a < n for a in e):
                shown = repr(e) if len(repr(e)) <= 40 else repr(e)[:37] + "..."
                raise InputError(f"entry {k} ({shown}) is not a pair of distinct agent indices 0..{n - 1}",
                                 source=src, field=f"edges[{k}]")
            out.append((min(e), max(e)))
        if len(set(out)) != len(out):
            raise InputError("an edge is listed twice", source=src, field="edges")
        order = sorted(range(len(out)), key=lambda k: out[k])
        edges = tuple(out[k] for k in order)
        if "d" in obj:
            d = _numbers(obj, "d", src, len(out))[order]
    elif "d" in obj:
        raise InputError("'d' needs an explicit 'edges' list (d is per edge)", source=src, field="d")
    return State(x, y, th, edges, d)


#: tokens that load_json refuses without knowing where they are: NaN / Infinity, over-long integers
_UNLOCATED = re.compile(r"(?<![\w.])(-?Infinity|NaN|-?[0-9]{" + str(LIMITS.max_int_digits + 1) + r",})(?![\w.])")
_KEY = re.compile(r'"((?:[^"\\]|\\.)*)"\s*:')


def _locate(text: str) -> str | None:
    """The key (and line) of the first refused token, for the message (strings are blanked out first)."""
    blank = re.sub(r'"(?:[^"\\]|\\.)*"', lambda m: '"' + " " * (len(m.group()) - 2) + '"', text)
    m = _UNLOCATED.search(blank)
    if m is None:
        return None
    keys = list(_KEY.finditer(text, 0, m.start()))
    line = text.count("\n", 0, m.start()) + 1
    return f"{_short(keys[-1].group(1), 30).strip(chr(39))} (line {line})" if keys else f"line {line}"


def read_state(path) -> State:
    """Read a STATE.json file (strict JSON within the input limits: NaN / Infinity rejected)."""
    src = str(path)
    text = read_text(path, what="STATE.json file")
    try:
        obj = load_json(text, src)
    except InputError as exc:
        if exc.field is None and ("not a JSON number" in exc.problem or "integer literal" in exc.problem):
            raise InputError(exc.problem, source=src, field=_locate(text)) from None
        raise
    return state_from_dict(obj, src)
