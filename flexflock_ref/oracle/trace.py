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
  ``V``, ...) are accepted and ignored.

Both are read through :mod:`flexflock_base.inputs` (UTF-8 text within the size limit; NPZ members checked
before they are allocated, never unpickled), within :data:`flexflock_base.limits.LIMITS`: at most
``max_samples`` samples, times finite, strictly increasing (spaced at least ``min_trace_dt`` and ``min_trace_dt_rel``
times ``|t|`` apart) and in [0, ``max_t_end``], positions,
headings and d of magnitude at most ``max_abs_value``. Every problem raises
:class:`flexflock_base.errors.InputError` naming the file and the line / sample, column or array.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from flexflock_base.errors import InputError
from flexflock_base.inputs import read_npz, read_text
from flexflock_base.limits import LIMITS as BASE_LIMITS

# ASCII digits only: Python's float() also takes other scripts' digits, which a CSV writer never means
_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_NONFINITE = re.compile(r"[+-]?(?:nan|inf|infinity)", re.IGNORECASE)
_D_COL = re.compile(r"d_([0-9]+)_([0-9]+)")

#: arrays of the simulator's NPZ that a trace may carry and the checker ignores
NPZ_IGNORED = frozenset({"mu", "s", "Dstar", "e", "V", "E", "E_asp", "lambda2", "min_mu", "max_mu", "min_dist",
                         "status"})
NPZ_USED = frozenset({"t", "x", "y", "theta", "d", "edges", "active"})


@dataclass(frozen=True)
class TraceLimits:
    """Guards against absurd inputs (a trace is data from outside); sizes come from ``flexflock_base.limits``.

    Attributes
    ----------
    min_samples : int
        Fewest samples a trace may have (the diagnosis needs three for finite differences).
    max_samples : int
        Most samples (``LIMITS.max_samples``, the simulator's own bound: the reference is re-simulated there).
    max_values : int
        Most stored values, samples x columns (``LIMITS.max_output_values``).
    max_t : float
        Largest sample time (``LIMITS.max_t_end``: the reference is integrated up to the last one).
    max_abs_value : float
        Largest magnitude of a position, heading or d (``LIMITS.max_abs_value``).
    min_dt, min_dt_rel : float
        Smallest spacing of the sample times, absolute and relative to ``|t|`` (``LIMITS.min_trace_dt``,
        ``LIMITS.min_trace_dt_rel``): a finer grid makes the finite differences rounding noise.
    """

    min_samples: int = 2
    max_samples: int = BASE_LIMITS.max_samples
    max_values: int = BASE_LIMITS.max_output_values
    max_t: float = BASE_LIMITS.max_t_end
    max_abs_value: float = BASE_LIMITS.max_abs_value
    min_dt: float = BASE_LIMITS.min_trace_dt
    min_dt_rel: float = BASE_LIMITS.min_trace_dt_rel


LIMITS = TraceLimits()


@dataclass(frozen=True)
class Trace:
    """A validated trace.

    Attributes
    ----------
    source : str
        File name, for messages.
    t : ndarray (T,)
        Strictly increasing, finite sample times in [0, max_t].
    x, y, theta : ndarray (T, N)
        Finite positions and headings (headings unwrapped or not: compared modulo 2 pi).
    d_edges : tuple of (i, j), i < j
        Edges of the ``d`` columns (empty when the trace has none).
    d : ndarray (T, M) or None
        Auxiliary spacing states; ``nan`` only where a switching edge is absent.
    active : ndarray (T, M) of bool or None
        Edge membership as recorded by the implementation (NPZ only).
    lines : ndarray (T,) of int or None
        CSV: the file's line number of each sample (for messages); None for NPZ.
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
    lines: np.ndarray | None = field(default=None, compare=False, repr=False)

    @property
    def n(self) -> int:
        return self.x.shape[1]

    @property
    def n_samples(self) -> int:
        return self.t.shape[0]

    def where(self, k: int, column: str) -> str:
        """The field of sample ``k`` in ``column``, as a message names it (CSV: with the line number)."""
        if self.lines is not None:
            return f"line {int(self.lines[k])} (sample {k}), column {column}"
        return f"sample {k}, column {column}"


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
    if not p.exists():
        raise InputError("no such file", source=src)
    if p.is_dir():
        raise InputError("is a directory, expected a trace file (CSV or NPZ)", source=src)
    try:
        size = p.stat().st_size
        with open(p, "rb") as fh:
            magic = fh.read(4)
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror or exc}", source=src) from None
    if size == 0:
        raise InputError("empty file", source=src)
    allowed = {tuple(e) for e in allowed_edges}
    if magic == b"PK\x03\x04" or p.suffix.lower() == ".npz":
        tr = _read_npz(read_npz(p, limits=_npz_limits(n, len(allowed))), src, n, allowed, nan_d_allowed)
    else:
        tr = _read_csv(read_text(p, what="trace file (CSV or NPZ)"), src, n, allowed, nan_d_allowed)
    _check_common(tr, nan_d_allowed)
    return tr


def _npz_limits(n: int, pairs: int):
    """The input limits with the decompressed-size cap lowered to what a trace of ``n`` agents can hold:
    ``max_samples`` samples of t, x, y, theta, the per-edge arrays (d, active, mu, s, Dstar, e) and the
    simulator's scalar series, in doubles (a larger NPZ is refused before it is inflated)."""
    per_sample = 1 + 3 * n + 6 * pairs + len(NPZ_IGNORED)
    cap = 8 * LIMITS.max_samples * per_sample + 16 * pairs + 2**20
    return replace(BASE_LIMITS, max_npz_unpacked_bytes=min(BASE_LIMITS.max_npz_unpacked_bytes, cap))


def _check_size(T: int, ncols: int, src: str, fld: str) -> None:
    if T > LIMITS.max_samples:
        raise InputError(f"{T} samples, above the limit of {LIMITS.max_samples}", source=src, field=fld)
    if T * ncols > LIMITS.max_values:
        raise InputError(f"{T} samples x {ncols} columns, above the limit of {LIMITS.max_values} values",
                         source=src, field=fld)


# ---- CSV ----------------------------------------------------------------------------------------
def _parse_cell(cell: str, src: str, row: int, col: str, nan_ok: bool) -> float:
    s = cell.strip()
    if _NUMBER.fullmatch(s):
        v = float(s)
        if v in (float("inf"), float("-inf")):
            shown = s if len(s) <= 30 else f"a number of {len(s)} characters"
            raise InputError(f"{shown} overflows a double", source=src, field=f"line {row}, column {col}")
        return v
    if nan_ok and (s == "" or s.lower() == "nan"):
        return float("nan")
    if _NONFINITE.fullmatch(s):
        raise InputError(f"value {s!r} is not finite", source=src, field=f"line {row}, column {col}")
    shown = s if len(s) <= 30 else s[:27] + "..."
    raise InputError(f"{shown!r} is not a number", source=src, field=f"line {row}, column {col}")


def _header_d_edges(cols: list[str], src: str, n: int, allowed: set) -> tuple:
    base = expected_header(n)
    if len(cols) < len(base) or cols[:len(base)] != base:
        counts = {q: sum(1 for c in cols if re.fullmatch(rf"{q}_[0-9]+", c)) for q in ("x", "y", "theta")}
        if counts["x"] and counts["x"] != n:
            raise InputError(f"trace has {counts['x']} agents (x_ columns), the scenario has {n}",
                             source=src, field="header")
        for k, want in enumerate(base):
            got = cols[k] if k < len(cols) else None
            if got != want:
                shown = got if got is None or len(got) <= 30 else got[:27] + "..."
                what = f"column {k + 1} is {shown!r}" if got is not None else f"column {k + 1} is missing"
                raise InputError(f"{what}, expected {want!r} (order: t, x_*, y_*, theta_*, d_*)",
                                 source=src, field="header")
    edges = []
    for k, c in enumerate(cols[len(base):], start=len(base) + 1):
        m = _D_COL.fullmatch(c)
        shown = c if len(c) <= 30 else c[:27] + "..."
        if not m or len(c) > 30:
            raise InputError(f"unexpected column {shown!r} (column {k})", source=src, field="header")
        e = (int(m.group(1)), int(m.group(2)))
        if e not in allowed:
            raise InputError(f"column {c!r} names an edge that is not in the scenario's graph",
                             source=src, field="header")
        edges.append(e)
    if edges != sorted(set(edges)):
        raise InputError("d_ columns must be distinct and sorted by (i, j)", source=src, field="header")
    return tuple(edges)


def _read_csv(text: str, src: str, n: int, allowed: set, nan_d: bool) -> Trace:
    lines = text.splitlines()
    k = 0
    while k < len(lines) and (not lines[k].strip() or lines[k].lstrip().startswith("#")):
        k += 1
    if k == len(lines):
        raise InputError("no header line", source=src)
    cols = [c.strip() for c in lines[k].split(",")]
    d_edges = _header_d_edges(cols, src, n, allowed)
    ncols = len(cols)
    data_lines = [q for q in range(k + 1, len(lines)) if lines[q].strip()]
    # bounded before any row is parsed
    _check_size(len(data_lines), ncols, src, "rows")
    base = 1 + 3 * n
    rows = []
    for lineno in data_lines:
        cells = lines[lineno].split(",")
        if len(cells) != ncols:
            raise InputError(f"has {len(cells)} fields, the header has {ncols}", source=src,
                             field=f"line {lineno + 1}")
        rows.append([_parse_cell(c, src, lineno + 1, cols[q], nan_d and q >= base) for q, c in enumerate(cells)])
    if not rows:
        raise InputError("header but no data rows", source=src)
    a = np.array(rows, dtype=float)
    d = a[:, base:] if d_edges else None
    return Trace(src, a[:, 0], a[:, 1:1 + n], a[:, 1 + n:1 + 2 * n], a[:, 1 + 2 * n:base], d_edges, d, None,
                 tuple(cols), np.array(data_lines, dtype=int) + 1)


# ---- NPZ ----------------------------------------------------------------------------------------
def _numeric(a, src: str, name: str, ndim: int) -> np.ndarray:
    if a.dtype.kind not in "fiu":
        raise InputError(f"dtype {a.dtype} is not a real number type", source=src, field=f"array {name!r}")
    if a.ndim != ndim:
        raise InputError(f"has shape {a.shape}, expected {ndim} dimensions", source=src,
                         field=f"array {name!r}")
    return a.astype(float)


def _read_npz(arrs: dict, src: str, n: int, allowed: set, nan_d: bool) -> Trace:
    for name in ("t", "x", "y", "theta"):
        if name not in arrs:
            raise InputError("missing array", source=src, field=f"array {name!r}")
    unknown = sorted(set(arrs) - NPZ_USED - NPZ_IGNORED)
    if unknown:
        shown = ", ".join(repr(u if len(u) <= 30 else u[:27] + "...") for u in unknown[:3])
        raise InputError(f"unexpected array(s) {shown}", source=src, field=f"array {unknown[0][:30]!r}")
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
        raise InputError("'d' and 'edges' must come together", source=src, field="array 'd'" if "d" in arrs
                         else "array 'edges'")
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
    _check_size(T, 1 + 3 * n + len(d_edges), src, "array 't'")
    return Trace(src, t, xyz["x"], xyz["y"], xyz["theta"], d_edges, d, active)


# ---- checks common to both containers -----------------------------------------------------------
def _column(tr: Trace, name: str, idx: tuple) -> str:
    """Column name of entry ``idx`` = (sample, [column]) of the array ``name``."""
    if len(idx) == 1:
        return name
    if name == "d":
        i, j = tr.d_edges[idx[1]]
        return f"d_{i}_{j}"
    return f"{name}_{idx[1]}"


def _bounded(tr: Trace, a: np.ndarray, name: str, lo: float, hi: float, nan_ok: bool = False) -> None:
    """Every entry finite (nan allowed where ``nan_ok``) and within [lo, hi]."""
    nan = np.isnan(a)
    bad = (nan & (not nan_ok)) | np.isinf(a) | (~nan & ((a < lo) | (a > hi)))
    if np.any(bad):
        idx = tuple(int(q) for q in np.argwhere(bad)[0])
        v = float(a[idx])
        problem = (f"value {v!r} is not finite" if not np.isfinite(v) else
                   f"value {v:.6g} is outside [{lo:g}, {hi:g}]")
        raise InputError(problem, source=tr.source, field=tr.where(idx[0], _column(tr, name, idx)))


def _check_common(tr: Trace, nan_d: bool) -> None:
    src = tr.source
    if tr.n_samples < LIMITS.min_samples:
        raise InputError(f"{tr.n_samples} sample(s), need at least {LIMITS.min_samples}", source=src,
                         field="column t")
    # the reference starts at t = 0 and is integrated up to the trace's last time
    _bounded(tr, tr.t, "t", 0.0, LIMITS.max_t)
    big = LIMITS.max_abs_value
    for name in ("x", "y", "theta"):
        _bounded(tr, getattr(tr, name), name, -big, big)
    if tr.d is not None:
        _bounded(tr, tr.d, "d", -big, big, nan_ok=nan_d)
    dt = np.diff(tr.t)
    if np.any(dt <= 0):
        k = int(np.argmax(dt <= 0)) + 1
        raise InputError(f"time is not increasing (t = {float(tr.t[k])!r} after {float(tr.t[k - 1])!r})",
                         source=src, field=tr.where(k, "t"))
    floor = np.maximum(LIMITS.min_dt, LIMITS.min_dt_rel * np.abs(tr.t[1:]))
    if np.any(dt < floor):
        k = int(np.argmax(dt < floor)) + 1
        raise InputError(f"samples {float(dt[k - 1]):.3g} s apart (t = {float(tr.t[k])!r} after "
                         f"{float(tr.t[k - 1])!r}); the spacing must be at least {LIMITS.min_dt:g} s and "
                         f"{LIMITS.min_dt_rel:g} |t| (docs/limits.md)", source=src, field=tr.where(k, "t"))
    # nan marks an absent switching edge; it must not hide a present one (active says present)
    if tr.d is not None and tr.active is not None and np.any(np.isnan(tr.d)):
        bad = np.argwhere(np.isnan(tr.d) & tr.active)
        if bad.size:
            r, c = map(int, bad[0])
            raise InputError("d is nan on an edge marked active", source=src,
                             field=tr.where(r, f"d_{tr.d_edges[c][0]}_{tr.d_edges[c][1]}"))



def validate_trace(tr: Trace, *, nan_d_allowed: bool = False) -> None:
    """The checks every container's trace passes (sample count, time and value bounds, increasing times),
    for a trace built by another reader (e.g. :mod:`.bag`)."""
    _check_common(tr, nan_d_allowed)
