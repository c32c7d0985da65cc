"""The report's scale section: Theorem 2's claims against N, and run time against N (log-log).

Built only from the ledger (results whose ``params.scope`` is the scale scope, written by the ``scale``
checker, and the ledger's ``scale`` object) and, optionally, the benchmark table
``benchmarks/bench_simulate.py --json FILE`` (``flexflock report --bench FILE``), read as data: a malformed
file is an :class:`~flexflock_base.errors.InputError` naming the file and the field. No simulator import.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from flexflock_base.errors import InputError
from flexflock_base.inputs import load_json, read_text

from .ledger import Ledger

__all__ = ["BENCH_SCHEMA", "SCALE_SCOPE", "BenchRow", "ScaleView", "build_scale", "load_bench", "scale_figure"]

BENCH_SCHEMA = "flexflock-bench/1"
#: the ``scope`` parameter of the scale results (proofs_numeric.sampling.scale.SCALE_SCOPE; spelled out here: the
#: report does not import the checker)
SCALE_SCOPE = "at scale: seeded jittered triangular lattice"
NO_BENCH = ("the numpy baseline's curve comes from the benchmark: run `make bench` (it writes out/bench.json) "
            "and pass it with `flexflock report LEDGER --bench out/bench.json`; flexflock's runs only are shown")


@dataclass(frozen=True)
class BenchRow:
    """One row of the benchmark table: N, horizon, wall seconds of flexflock and of the baseline (None: not run)."""

    n: int
    t_end: float
    ref_wall: float
    base_wall: float | None
    ref_engine: str = ""


@dataclass(frozen=True)
class Bench:
    source: str
    potential: str
    rows: tuple


@dataclass(frozen=True)
class ScaleCell:
    n: int
    verdict: str
    text: str            #: e.g. "2/2 holds"


@dataclass(frozen=True)
class ScaleRowView:
    claim_id: str
    anchor: str          #: the claim's section in the report ('' when unknown)
    cells: tuple         #: of ScaleCell, in N order


@dataclass
class ScaleView:
    """What both renderings show in the scale section (``figure`` is filled by :mod:`reports.render`)."""

    ns: tuple
    rows: tuple                  #: of ScaleRowView (main report: one compact table)
    runs: tuple                  #: ((name, value-text), ...) per run, for the appendix
    run_columns: tuple
    details: tuple               #: (claim, N, verdict, summary) for the appendix
    bench: Bench | None
    domain: str
    walls: tuple = ()            #: ((N, wall seconds), ...) of every run that records one (the figure)
    notes: list = field(default_factory=list)
    figure: object = None


def _fail(src: str, where: str, problem: str):
    raise InputError(problem, source=src, field=where)


def _number(row: dict, key: str, src: str, where: str, *, required: bool = True, positive: bool = False):
    if key not in row or row[key] is None:
        if required:
            _fail(src, f"{where}.{key}", "missing")
        return None
    v = row[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        _fail(src, f"{where}.{key}", f"expected a finite number, got {v!r}")
    if v < 0 or (positive and v == 0):
        _fail(src, f"{where}.{key}", f"must be {'positive' if positive else 'non-negative'}, got {v!r}")
    return float(v)


def parse_bench(data, src: str) -> Bench:
    """Validate the decoded benchmark JSON (``bench_simulate.py --json``)."""
    if not isinstance(data, dict):
        _fail(src, "", "top level is not a JSON object")
    if data.get("schema") != BENCH_SCHEMA:
        _fail(src, "schema", f"expected {BENCH_SCHEMA!r}, got {data.get('schema')!r}")
    rows = data.get("rows")
    if not isinstance(rows, list) or not rows:
        _fail(src, "rows", "expected a non-empty list of objects")
    out = []
    for k, r in enumerate(rows):
        w = f"rows[{k}]"
        if not isinstance(r, dict):
            _fail(src, w, "expected an object")
        n = r.get("n")
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            _fail(src, f"{w}.n", f"expected a positive integer, got {n!r}")
        eng = r.get("ref_engine", "")
        out.append(BenchRow(n, _number(r, "t_end", src, w, positive=True), _number(r, "ref_wall", src, w),
                            _number(r, "base_wall", src, w, required=False), eng if isinstance(eng, str) else ""))
    pot = data.get("potential", "")
    return Bench(src, pot if isinstance(pot, str) else "", tuple(out))


def load_bench(path) -> Bench:
    """Read and validate a benchmark table file (UTF-8 JSON, size and depth bounded)."""
    src = str(path)
    return parse_bench(load_json(read_text(Path(path), what="benchmark JSON file"), src), src)


def _outcome_text(counts: dict, runs: int) -> str:
    return ", ".join(f"{n}/{runs} {k.replace('_', ' ')}" for k, n in sorted(counts.items())) or f"{runs} run(s)"


_RUN_COLUMNS = (("N", "n"), ("seed", "seed"), ("engine", "engine"), ("method", "method"), ("steps", "steps"),
                ("RHS evals", "rhs_evaluations"), ("joins", "joins"), ("leaves", "leaves"), ("wall s", "wall_s"),
                ("status", "status"))


def _fmt(v) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, float):
        return f"{v:.3g}"
    return str(v)


def build_scale(ledger: Ledger, anchors: dict, bench: Bench | None = None) -> ScaleView | None:
    """The scale view, or None when the ledger has no result at scale."""
    cells: dict = {}
    details, runs = [], {}
    for c in ledger.claims:
        for r in c.results:
            if r.params.get("scope") != SCALE_SCOPE or not isinstance(r.params.get("n"), int):
                continue
            v = next((v for v in r.verdicts if v.get("checker") == "scale"), {})
            ev = v.get("evidence", {}) or {}
            det = ev.get("details", {}) or {}
            outs = [o for o in det.get("outcomes", []) if isinstance(o, str)]
            counts = {o: outs.count(o) for o in set(outs)}
            n = r.params["n"]
            cells.setdefault(c.id, {})[n] = ScaleCell(n, r.verdict, _outcome_text(counts, len(outs)))
            details.append((c.id, n, r.verdict, r.summary))
            for rec in det.get("runs", []) or []:
                if isinstance(rec, dict) and isinstance(rec.get("n"), int):
                    runs[(rec["n"], rec.get("seed", 0))] = rec
    if not cells:
        return None
    ns = tuple(sorted({n for by_n in cells.values() for n in by_n}))
    rows = tuple(ScaleRowView(cid, anchors.get(cid, ""), tuple(by_n.get(n, ScaleCell(n, "", "not run")) for n in ns))
                 for cid, by_n in cells.items())
    run_rows = tuple(tuple(_fmt(runs[k].get(key)) for _, key in _RUN_COLUMNS) for k in sorted(runs, key=str))
    sc = ledger.scale
    fam = sc.get("family", {}) if isinstance(sc.get("family"), dict) else {}
    domain = ("seeded jittered triangular lattice, log barrier"
              + (f", r = {fam['r']}, lambda = {fam['lam']}, jitter {fam['jitter']} x spacing" if
                 {"r", "lam", "jitter"} <= set(fam) else ""))
    walls = tuple((k[0], float(runs[k]["wall_s"])) for k in sorted(runs, key=str)
                  if isinstance(runs[k].get("wall_s"), (int, float)) and not isinstance(runs[k]["wall_s"], bool))
    view = ScaleView(ns, rows, run_rows, tuple(c for c, _ in _RUN_COLUMNS), tuple(details), bench, domain, walls)
    if bench is None:
        view.notes.append(NO_BENCH)
    return view


def _runs_by_n(view: ScaleView) -> dict:
    out: dict = {}
    for n, wall in view.walls:
        out.setdefault(n, []).append(wall)
    return out


def scale_figure(view: ScaleView, name: str = "scale-runtime"):
    """Run time against N on log-log axes: flexflock's scale runs (ledger) and, with a benchmark table,
    flexflock and the numpy baseline on the benchmark's lattice."""
    import matplotlib.pyplot as plt

    from . import figures as F
    by_n = _runs_by_n(view)
    with plt.rc_context(F._STYLE):
        fig, ax = plt.subplots(figsize=(5.2, 3.0), layout="constrained")
        ns = sorted(by_n)
        if ns:
            for n in ns:
                ax.plot([n] * len(by_n[n]), by_n[n], "o", color="C0", ms=3, alpha=0.5)
            ax.plot(ns, [sum(by_n[n]) / len(by_n[n]) for n in ns], "-o", color="C0",
                    label="flexflock, Theorem-2 lattice (ledger)")
        if view.bench is not None:
            b = sorted(view.bench.rows, key=lambda r: r.n)
            ax.plot([r.n for r in b], [r.ref_wall for r in b], "-s", color="C1",
                    label=f"flexflock, benchmark lattice ({view.bench.potential or 'bench'})")
            base = [r for r in b if r.base_wall is not None]
            if base:
                ax.plot([r.n for r in base], [r.base_wall for r in base], "--^", color="C2",
                        label="numpy + solve_ivp baseline (benchmark)")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set(xlabel="number of agents $N$", ylabel="wall time per run (s)", title="Run time against N")
        ax.legend(fontsize=7)
    caption = ("Wall time per simulation against N (log-log). Dots: each Theorem-2 run of the ledger (its "
               "horizon); line: their mean." + (
                   f" Benchmark table {view.bench.source}: flexflock and the event-restart numpy baseline on the "
                   "benchmark's lattice (its own horizon per N, see the appendix)." if view.bench is not None else
                   " No baseline curve: it comes from `make bench` (see the note above)."))
    return F.render(fig, name, caption)
