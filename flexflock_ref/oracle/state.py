"""STATE.json: one state of the closed loop, read as data (input of ``flexflock eval``).

STATE.json (``"format": "flexflock-state"``, ``"version": 1``)::

    {"format": "flexflock-state", "version": 1,
     "x": [N numbers], "y": [N numbers], "theta": [N numbers],
     "edges": [[i, j], ...],          # optional: the graph at this state (i != j, 0-based)
     "d": [M numbers]}                # optional, needs "edges": d per listed edge (default d_nom)

Without ``edges`` the graph is the scenario's (``complete`` / ``edges``); for a ``radius`` scenario it
is every pair with mu_ij < r at this state. Numbers are JSON numbers (no NaN / Infinity).
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flexflock_base.errors import InputError

STATE_FORMAT = "flexflock-state"
STATE_VERSION = 1
_STATE_KEYS = {"format", "version", "x", "y", "theta", "edges", "d", "comment"}
_MAX_AGENTS = 10_000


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


def _reject_constant(name):
    raise ValueError(f"{name} is not a JSON number")


def _numbers(obj, key: str, src: str, n: int | None) -> np.ndarray:
    v = obj.get(key)
    if not isinstance(v, list):
        raise InputError("must be a list of numbers", source=src, field=key)
    if n is not None and len(v) != n:
        raise InputError(f"has {len(v)} entries, expected {n}", source=src, field=key)
    for k, a in enumerate(v):
        if isinstance(a, bool) or not isinstance(a, (int, float)) or not math.isfinite(a):
            raise InputError(f"entry {k} ({a!r}) is not a finite number", source=src, field=key)
    return np.array(v, dtype=float)


def state_from_dict(obj, src: str = "<state>") -> State:
    """Validate a parsed STATE.json object."""
    if not isinstance(obj, dict):
        raise InputError("top level must be a JSON object", source=src)
    extra = sorted(set(obj) - _STATE_KEYS)
    if extra:
        raise InputError(f"unknown key(s) {', '.join(map(repr, extra))}", source=src)
    if obj.get("format", STATE_FORMAT) != STATE_FORMAT:
        raise InputError(f"format {obj.get('format')!r} is not {STATE_FORMAT!r}", source=src, field="format")
    if obj.get("version") != STATE_VERSION:
        raise InputError(f"version {obj.get('version')!r} is not supported (this reader: {STATE_VERSION})",
                         source=src, field="version")
    x = _numbers(obj, "x", src, None)
    n = len(x)
    if not 2 <= n <= _MAX_AGENTS:
        raise InputError(f"{n} agents (need 2..{_MAX_AGENTS})", source=src, field="x")
    y, th = _numbers(obj, "y", src, n), _numbers(obj, "theta", src, n)
    edges = d = None
    if "edges" in obj:
        raw = obj["edges"]
        if not isinstance(raw, list):
            raise InputError("must be a list of [i, j] pairs", source=src, field="edges")
        out = []
        for k, e in enumerate(raw):
            ok = (isinstance(e, list) and len(e) == 2 and all(isinstance(a, int) and not isinstance(a, bool)
                                                                for a in e))
            if not ok or e[0] == e[1] or not all(0 <= a < n for a in e):
                raise InputError(f"entry {k} ({e!r}) is not a pair of distinct agent indices 0..{n - 1}",
                                 source=src, field="edges")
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


def read_state(path) -> State:
    """Read a STATE.json file (strict JSON: NaN / Infinity rejected)."""
    src = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError("no such file", source=src) from None
    except (UnicodeDecodeError, OSError) as exc:
        raise InputError(f"cannot read as UTF-8 text ({type(exc).__name__})", source=src) from None
    try:
        obj = json.loads(text, parse_constant=_reject_constant)
    except ValueError as exc:
        raise InputError(f"not valid JSON ({exc})", source=src) from None
    return state_from_dict(obj, src)

