"""Reading and validating trace files written by other implementations.

A trace is a sampled trajectory of the closed loop: times ``t`` (T,), positions and headings (T, N)
and, optionally, the auxiliary spacing states ``d`` (T, M) of M undirected edges. Two containers:

* **wide CSV** (the reference simulator's own CSV): a header line
  ``t,x_0,..,x_{N-1},y_0,..,y_{N-1},theta_0,..,theta_{N-1}[,d_<i>_<j>,...]`` in exactly this order
  (``d`` columns with i < j, sorted), then one row per sample. Lines starting with ``#`` before the
  header are comments. For a radius (switching) graph a ``d`` cell may be empty or ``nan`` while the
  edge is not in the graph.
* **NPZ** with the simulator's array names ``t`` (T,), ``x``/``y``/``theta`` (T, N) and optionally
  ``edges`` (M, 2) with ``d`` (T, M) and ``active`` (T, M). Other simulator arrays (``mu``, ``s``,
  ``V``, ...) are accepted and ignored. Loaded with ``allow_pickle=False`` only.

Every problem raises :class:`analysis.errors.InputError` naming the file and the row / column / array.
"""
from __future__ import annotations

import io
import re
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from flexflock_base.errors import InputError

_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
_NONFINITE = re.compile(r"[+-]?(?:nan|inf|infinity)", re.IGNORECASE)
_D_COL = re.compile(r"d_(\d+)_(\d+)")

#: arrays of the simulator's NPZ that a trace may carry and the checker ignores
NPZ_IGNORED = frozenset({"mu", "s", "Dstar", "e", "V", "E", "E_asp", "lambda2", "min_mu", "max_mu", "min_dist",
                         "status"})
NPZ_USED = frozenset({"t", "x", "y", "theta", "d", "edges", "active"})


@dataclass(frozen=True)
class TraceLimits:
    """Guards against absurd inputs (a trace is data from outside).

    Attributes
    ----------
    max_bytes : int
        Largest file read.
    min_samples : int
        Fewest samples a trace may have (the diagnosis needs three for finite differences).
    """

    max_bytes: int = 512 * 2**20
    min_samples: int = 2


LIMITS = TraceLimits()


@dataclass(frozen=True)
class Trace:
    """A validated trace.

    Attributes
    ----------
    source : str
        File name, for messages.
    t : ndarray (T,)
        Strictly increasing, finite sample times.
    x, y, theta : ndarray (T, N)
        Finite positions and headings (headings unwrapped or not: compared modulo 2 pi).
    d_edges : tuple of (i, j), i < j
        Edges of the ``d`` columns (empty when the trace has none).
    d : ndarray (T, M) or None
        Auxiliary spacing states; ``nan`` only where a switching edge is absent.
    active : ndarray (T, M) of bool or None
        Edge membership as recorded by the implementation (NPZ only).
    """

    source: str
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    d_edges: tuple = ()
    d: np.ndarray | None = None
    active: np.ndarray | None = None
    columns: tuple = field(default=(), compare=False)

    @property
    def n(self) -> int:
        return self.x.shape[1]

    @property
    def n_samples(self) -> int:
        return self.t.shape[0]


def expected_header(n: int, d_edges=()) -> list[str]:
    """Column names of a wide CSV trace with ``n`` agents and ``d`` columns for ``d_edges``."""
    cols = ["t"] + [f"{q}_{i}" for q in ("x", "y", "theta") for i in range(n)]
    return cols + [f"d_{i}_{j}" for i, j in d_edges]


def read_trace(path, n: int, allowed_edges, *, nan_d_allowed: bool = False) -> Trace:
    """Read and validate a trace (CSV or NPZ, chosen by content, not by suffix).

    Parameters
    ----------
    path : path-like
    n : int
        Number of agents of the scenario the trace is checked against.
    allowed_edges : iterable of (i, j), i < j
        Edges a ``d`` column may name (the scenario's graph, or every pair for a radius graph).
    nan_d_allowed : bool
        Whether ``d`` may be ``nan`` / empty (switching graphs: the edge is absent).
    """
    src = str(path)
    p = Path(path)
    if not p.is_file():
        raise InputError("no such file", source=src)
    size = p.stat().st_size
    if size == 0:
        raise InputError("empty file", source=src)
    if size > LIMITS.max_bytes:
        raise InputError(f"file is {size} bytes, larger than the limit {LIMITS.max_bytes}", source=src)
    raw = p.read_bytes()
    allowed = {tuple(e) for e in allowed_edges}
    reader = _read_npz if raw[:4] == b"PK\x03\x04" or p.suffix.lower() == ".npz" else _read_csv
    tr = reader(raw, src, n, allowed, nan_d_allowed)
    _check_common(tr)
    return tr


# ---- CSV ----------------------------------------------------------------------------------------
def _parse_cell(cell: str, src: str, row: int, col: str, nan_ok: bool) -> float:
    s = cell.strip()
    if _NUMBER.fullmatch(s):
        return float(s)
    if nan_ok and (s == "" or s.lower() == "nan"):
        return float("nan")
    if _NONFINITE.fullmatch(s):
        raise InputError(f"value {s!r} is not finite", source=src, field=f"line {row}, column {col}")
    shown = s if len(s) <= 30 else s[:27] + "..."
    raise InputError(f"{shown!r} is not a number", source=src, field=f"line {row}, column {col}")


def _header_d_edges(cols: list[str], src: str, n: int, allowed: set) -> tuple:
    base = expected_header(n)
    if len(cols) < len(base) or cols[:len(base)] != base:
        counts = {q: sum(1 for c in cols if re.fullmatch(rf"{q}_\d+", c)) for q in ("x", "y", "theta")}
        if counts["x"] and counts["x"] != n:
            raise InputError(f"trace has {counts['x']} agents (x_ columns), the scenario has {n}",
                             source=src, field="header")
        for k, want in enumerate(base):
            got = cols[k] if k < len(cols) else None
            if got != want:
                what = f"column {k + 1} is {got!r}" if got is not None else f"column {k + 1} is missing"
                raise InputError(f"{what}, expected {want!r} (order: t, x_*, y_*, theta_*, d_*)",
                                 source=src, field="header")
    edges = []
    for k, c in enumerate(cols[len(base):], start=len(base) + 1):
        m = _D_COL.fullmatch(c)
        if not m:
            raise InputError(f"unexpected column {c!r} (column {k})", source=src, field="header")
        e = (int(m.group(1)), int(m.group(2)))
        if e not in allowed:
            raise InputError(f"column {c!r} names an edge that is not in the scenario's graph",
                             source=src, field="header")
        edges.append(e)
    if edges != sorted(set(edges)):
        raise InputError("d_ columns must be distinct and sorted by (i, j)", source=src, field="header")
    return tuple(edges)


def _read_csv(raw: bytes, src: str, n: int, allowed: set, nan_d: bool) -> Trace:
    if b"\x00" in raw:
        raise InputError("binary data (NUL byte), not a CSV text file", source=src)
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"not UTF-8 text (bad byte at offset {exc.start})", source=src) from None
    lines = text.splitlines()
    k = 0
    while k < len(lines) and (not lines[k].strip() or lines[k].lstrip().startswith("#")):
        k += 1
    if k == len(lines):
        raise InputError("no header line", source=src)
    cols = [c.strip() for c in lines[k].split(",")]
    d_edges = _header_d_edges(cols, src, n, allowed)
    ncols = len(cols)
    rows = []
    for lineno in range(k + 1, len(lines)):
        line = lines[lineno]
        if not line.strip():
            continue
        cells = line.split(",")
        if len(cells) != ncols:
            raise InputError(f"has {len(cells)} fields, the header has {ncols}", source=src,
                             field=f"line {lineno + 1}")
        base = 1 + 3 * n
        rows.append([_parse_cell(c, src, lineno + 1, cols[q], nan_d and q >= base)
                     for q, c in enumerate(cells)])
    if not rows:
        raise InputError("header but no data rows", source=src)
    a = np.array(rows, dtype=float)
    d = a[:, 1 + 3 * n:] if d_edges else None
    return Trace(src, a[:, 0], a[:, 1:1 + n], a[:, 1 + n:1 + 2 * n], a[:, 1 + 2 * n:1 + 3 * n],
                 d_edges, d, None, tuple(cols))


# ---- NPZ ----------------------------------------------------------------------------------------
def _npz_arrays(raw: bytes, src: str) -> dict:
    try:
        with np.load(io.BytesIO(raw), allow_pickle=False) as z:
            names = list(z.files)
            out = {}
            for name in names:
                try:
                    out[name] = z[name]
                except ValueError:
                    raise InputError("object array (would need pickle, refused)", source=src,
                                     field=f"array {name!r}") from None
            return out
    except InputError:
        raise
    except (zipfile.BadZipFile, ValueError, OSError, EOFError, KeyError) as exc:
        raise InputError(f"not a readable NPZ archive ({type(exc).__name__})", source=src) from None


def _numeric(a, src: str, name: str, ndim: int) -> np.ndarray:
    if a.dtype.kind not in "fiu":
        raise InputError(f"dtype {a.dtype} is not a real number type", source=src, field=f"array {name!r}")
    if a.ndim != ndim:
        raise InputError(f"has shape {a.shape}, expected {ndim} dimensions", source=src,
                         field=f"array {name!r}")
    return a.astype(float)


def _read_npz(raw: bytes, src: str, n: int, allowed: set, nan_d: bool) -> Trace:
    arrs = _npz_arrays(raw, src)
    for name in ("t", "x", "y", "theta"):
        if name not in arrs:
            raise InputError("missing array", source=src, field=f"array {name!r}")
    unknown = sorted(set(arrs) - NPZ_USED - NPZ_IGNORED)
    if unknown:
        raise InputError(f"unexpected array(s) {', '.join(map(repr, unknown))}", source=src)
    t = _numeric(arrs["t"], src, "t", 1)
    T = t.shape[0]
    xyz = {}
    for name in ("x", "y", "theta"):
        a = _numeric(arrs[name], src, name, 2)
        if a.shape[0] != T:
            raise InputError(f"has {a.shape[0]} rows, 't' has {T}", source=src, field=f"array {name!r}")
        if a.shape[1] != n:
            raise InputError(f"trace has {a.shape[1]} agents, the scenario has {n}", source=src,
                             field=f"array {name!r}")
        xyz[name] = a
    d_edges, d, active = (), None, None
    if ("d" in arrs) != ("edges" in arrs):
        raise InputError("'d' and 'edges' must come together", source=src)
    if "d" in arrs:
        e = arrs["edges"]
        if e.dtype.kind not in "iu" or e.ndim != 2 or e.shape[1] != 2:
            raise InputError(f"must be an (M, 2) integer array, got {e.dtype} {e.shape}", source=src,
                             field="array 'edges'")
        d_edges = tuple((int(i), int(j)) for i, j in e)
        bad = [ed for ed in d_edges if ed not in allowed]
        if bad:
            raise InputError(f"edge {bad[0]} is not in the scenario's graph", source=src, field="array 'edges'")
        if len(set(d_edges)) != len(d_edges):
            raise InputError("repeated edge", source=src, field="array 'edges'")
        d = _numeric(arrs["d"], src, "d", 2)
        if d.shape != (T, len(d_edges)):
            raise InputError(f"has shape {d.shape}, expected {(T, len(d_edges))}", source=src,
                             field="array 'd'")
        if "active" in arrs:
            a = arrs["active"]
            if a.dtype.kind not in "biu" or a.shape != d.shape:
                raise InputError(f"must be a boolean array of shape {d.shape}", source=src,
                                 field="array 'active'")
            active = a.astype(bool)
        order = np.lexsort((np.array([j for _, j in d_edges]), np.array([i for i, _ in d_edges]))) \
            if d_edges else np.arange(0)
        d_edges = tuple(d_edges[k] for k in order)
        d = d[:, order]
        active = active[:, order] if active is not None else None
        if not nan_d:
            _finite(d, src, "d", d_edges)
    return Trace(src, t, xyz["x"], xyz["y"], xyz["theta"], d_edges, d, active)


def _finite(a: np.ndarray, src: str, name: str, edges=()) -> None:
    bad = np.argwhere(~np.isfinite(a))
    if bad.size:
        r = int(bad[0][0])
        c = int(bad[0][1]) if a.ndim == 2 else None
        col = name if c is None else (f"d_{edges[c][0]}_{edges[c][1]}" if edges else f"{name}_{c}")
        raise InputError(f"value {a[tuple(bad[0])]} is not finite", source=src,
                         field=f"sample {r} (t index), column {col}")


# ---- checks common to both containers -----------------------------------------------------------
def _check_common(tr: Trace) -> None:
    src = tr.source
    if tr.n_samples < LIMITS.min_samples:
        raise InputError(f"{tr.n_samples} sample(s), need at least {LIMITS.min_samples}", source=src)
    _finite(tr.t, src, "t")
    for name in ("x", "y", "theta"):
        _finite(getattr(tr, name), src, name)
    dt = np.diff(tr.t)
    if np.any(dt <= 0):
        k = int(np.argmax(dt <= 0)) + 1
        raise InputError(f"time is not increasing (t = {float(tr.t[k])!r} after {float(tr.t[k - 1])!r})",
                         source=src, field=f"sample {k}, column t")
    # nan marks an absent switching edge; it must not hide a present one (active says present)
    if tr.d is not None and tr.active is not None and np.any(np.isnan(tr.d)):
        bad = np.argwhere(np.isnan(tr.d) & tr.active)
        if bad.size:
            r, c = map(int, bad[0])
            raise InputError("d is nan on an edge marked active", source=src,
                             field=f"sample {r}, column d_{tr.d_edges[c][0]}_{tr.d_edges[c][1]}")
    if tr.d is not None and np.any(np.isinf(tr.d)):
        r, c = map(int, np.argwhere(np.isinf(tr.d))[0])
        raise InputError("value is infinite", source=src,
                         field=f"sample {r}, column d_{tr.d_edges[c][0]}_{tr.d_edges[c][1]}")
