"""matplotlib (Agg) figure primitives: trajectories with the graph and headings, per-edge series, energies, V(t).

Every builder returns a :class:`Figure`: the same drawing as inline SVG (text as paths, so no fonts are
needed) for the HTML and as PDF bytes for LaTeX. Arrays follow the simulator's ``Trajectory``:
``t`` (T,), ``x``, ``y``, ``theta`` (T, N), ``edges`` (M, 2), per-edge series (T, M), ``active`` (T, M) bool.
"""
from __future__ import annotations

import io
import re
from dataclasses import dataclass

import matplotlib

matplotlib.use("Agg")
import functools

import matplotlib.mathtext as _mathtext
import matplotlib.pyplot as plt
import numpy as np

from flexflock_base.errors import InvalidArgument

_STYLE = {"svg.fonttype": "path", "font.size": 9, "axes.grid": True, "grid.alpha": 0.3,
          "figure.dpi": 100, "axes.titlesize": 10, "mathtext.fontset": "cm"}
# matplotlib caches parsed mathtext per parser object, and every savefig makes a new renderer with a new
# parser, so each figure re-parsed every label and log-axis tick label (the same few strings, again and
# again: a large part of the report's time). The parse is a pure function of the parser's output type and the
# arguments, so one cache shared by all parsers returns the same objects; left alone if the internals differ.
_MATHTEXT_CACHE = 2048


def _share_mathtext_cache(parser_cls) -> bool:
    parse = getattr(getattr(parser_cls, "_parse_cached", None), "__wrapped__", None)
    if parse is None or not hasattr(parser_cls("path"), "_output_type"):
        return False

    @functools.lru_cache(_MATHTEXT_CACHE)
    def shared(output_type, *args):
        return parse(parser_cls("path" if output_type == "vector" else "agg"), *args)

    parser_cls._parse_cached = lambda self, *args: shared(self._output_type, *args)
    return True


_share_mathtext_cache(_mathtext.MathTextParser)

#: the paper's quantities carry no physical units (positions, time, field values are dimensionless)
UNIT = "dimensionless"


def label(sym: str, what: str = "") -> str:
    """Axis label: mathtext symbol, optional words, and the unit (``label("t")`` -> ``$t$ (dimensionless)``)."""
    return f"{what} ${sym}$ ({UNIT})".strip() if what else f"${sym}$ ({UNIT})"


@dataclass(frozen=True)
class ScaleRule:
    """When an axis switches to a log or symlog scale (named thresholds)."""

    decades: float = 3.0          #: a positive series spanning more than this many decades -> log
    symlog_floor: float = 1e-4    #: symlog linear threshold relative to the series' peak magnitude


SCALE = ScaleRule()


def spans_decades(values, rule: ScaleRule = SCALE) -> bool:
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    return bool(v.size and np.all(v > 0) and v.max() / v.min() > 10 ** rule.decades)


def symlog_threshold(values, rule: ScaleRule = SCALE) -> float | None:
    """Linear threshold for a signed series spanning decades, or None when a linear axis shows it well."""
    v = np.abs(np.asarray(values, float))
    v = v[np.isfinite(v) & (v > 0)]
    if not v.size:
        return None
    peak, tail = v.max(), np.percentile(v, 10)
    if peak / max(tail, 1e-300) <= 10 ** rule.decades:
        return None
    return float(max(peak * rule.symlog_floor, tail))
_EDGE_COLOR = "#7fb8e6"   # the paper draws edges in light blue
_SIZE = (5.2, 3.6)


@dataclass(frozen=True)
class Figure:
    """A rendered figure.

    Attributes
    ----------
    name : str
        File stem, unique within a report (``[a-z0-9-]``).
    caption : str
    svg : str
        ``<svg>`` element (no XML prolog), ids salted by ``name`` so several can share a page.
    pdf : bytes
    """

    name: str
    caption: str
    svg: str
    pdf: bytes


def render(fig, name: str, caption: str) -> Figure:
    """Serialise a matplotlib figure to SVG and PDF, then close it."""
    with plt.rc_context({"svg.hashsalt": name, "svg.id": name}):
        buf = io.StringIO()
        fig.savefig(buf, format="svg", metadata={"Date": None})
        svg = buf.getvalue()
        # the layout of the first save is kept for the second: both formats draw at 72 dpi on the same canvas,
        # so the PDF gets exactly the SVG's positions (a second constrained-layout pass only nudged them, at a
        # quarter of the report's drawing time). No engine at all, not "none": savefig draws a figure that has
        # any engine (a placeholder included) once more without output before printing it, a pass that
        # changes no byte of the PDF
        with plt.rc_context({"figure.autolayout": False, "figure.constrained_layout.use": False}):
            fig.set_layout_engine(None)
        pbuf = io.BytesIO()
        fig.savefig(pbuf, format="pdf", metadata={"CreationDate": None, "ModDate": None})
    plt.close(fig)
    svg = svg[svg.index("<svg"):]
    svg = re.sub(r"<!DOCTYPE[^>]*>", "", svg)
    svg = _prefix_ids(svg, name)
    svg = svg.replace("<svg ", f'<svg role="img" aria-label="{_attr(caption)}" ', 1)
    return Figure(name, caption, svg, pbuf.getvalue())


_ID = re.compile(r'\bid="([^"]+)"')


def _prefix_ids(svg: str, prefix: str) -> str:
    """Prefix every id (and every reference to it) so that several inline SVGs share one page safely."""
    ids = set(_ID.findall(svg))
    svg = _ID.sub(lambda m: f'id="{prefix}-{m.group(1)}"', svg)
    ref = re.compile(r'(url\(#|href="#)([^)"]+)')
    return ref.sub(lambda m: m.group(1) + (f"{prefix}-{m.group(2)}" if m.group(2) in ids else m.group(2)), svg)


def _attr(text: str) -> str:
    return (text.replace("&", "&amp;").replace('"', "&quot;").replace("<", "&lt;").replace(">", "&gt;"))


def _new(size=_SIZE):
    with plt.rc_context(_STYLE):
        fig, ax = plt.subplots(figsize=size, layout="constrained")
    return fig, ax


def _styled(builder):
    # functools.wraps also sets __qualname__, so a builder is picklable by reference (figures are drawn in
    # worker processes: reports.drawing)
    @functools.wraps(builder)
    def wrapped(*a, **kw):
        with plt.rc_context(_STYLE):
            return builder(*a, **kw)
    return wrapped


def _agent_colors(n: int):
    cmap = plt.get_cmap("tab10")
    return [cmap(i % 10) for i in range(n)]


def _require_label(ylabel: str) -> str:
    if not ylabel:
        raise InvalidArgument("every plot needs a y-label")
    return ylabel


def draw_graph(ax, x, y, theta, edges, active=None, *, heading_len: float | None = None, alpha: float = 1.0):
    """Agents at (x, y) (N,), their headings theta (N,) as arrows, and the active edges (M, 2)."""
    x, y, theta = np.asarray(x, float), np.asarray(y, float), np.asarray(theta, float)
    edges = np.asarray(edges, int).reshape(-1, 2)
    active = np.ones(len(edges), bool) if active is None else np.asarray(active, bool)
    for (i, j), on in zip(edges, active):
        if on:
            ax.plot([x[i], x[j]], [y[i], y[j]], color=_EDGE_COLOR, lw=1.0, alpha=alpha, zorder=1)
    span = max(np.ptp(x), np.ptp(y), 1e-9)
    L = heading_len if heading_len is not None else 0.08 * span + 0.05
    colors = _agent_colors(len(x))
    ax.quiver(x, y, L * np.cos(theta), L * np.sin(theta), color=colors, angles="xy", scale_units="xy", scale=1,
              width=0.006, zorder=3, alpha=alpha)
    ax.scatter(x, y, c=colors, s=22, zorder=4, edgecolors="k", linewidths=0.4, alpha=alpha)


def _plane(ax, title=""):
    ax.set_aspect("equal", adjustable="datalim")
    ax.set(xlabel=label("x"), ylabel=label("y"), title=title)


@_styled
def graph_figure(name, caption, x, y, theta, edges, active=None, title=""):
    """One configuration: (N,) positions and headings with the active edges."""
    fig, ax = _new((4.2, 3.6))
    draw_graph(ax, x, y, theta, edges, active)
    for k, (xi, yi) in enumerate(zip(x, y)):
        ax.annotate(str(k + 1), (xi, yi), textcoords="offset points", xytext=(4, 4), fontsize=8)
    _plane(ax, title)
    return render(fig, name, caption)


def draw_trajectory(ax, traj, title=""):
    """Paths (T, N) in distinct colours; initial graph faded, final graph with headings."""
    x, y, th = np.asarray(traj.x), np.asarray(traj.y), np.asarray(traj.theta)
    active = np.asarray(traj.active, bool)
    for k, c in enumerate(_agent_colors(x.shape[1])):
        ax.plot(x[:, k], y[:, k], color=c, lw=1.0, zorder=2)
    draw_graph(ax, x[0], y[0], th[0], traj.edges, active[0], alpha=0.35)
    draw_graph(ax, x[-1], y[-1], th[-1], traj.edges, active[-1])
    _plane(ax, title)


@_styled
def trajectory_figure(name, caption, traj, title=""):
    fig, ax = _new((4.6, 3.8))
    draw_trajectory(ax, traj, title)
    return render(fig, name, caption)


def _apply_symlog(ax, values, axis="y"):
    thr = symlog_threshold(values)
    if thr is not None:
        (ax.set_yscale if axis == "y" else ax.set_xscale)("symlog", linthresh=thr)
    return thr


@_styled
def edge_series_figure(name, caption, t, values, edges, active=None, *, ylabel="", title="", bounds=(),
                       symlog=True):
    """Per-edge series (T, M); NaN where the edge is inactive; horizontal lines at ``bounds`` ((value, label), ...).

    A series spanning decades (start-up spikes beside a converged tail) gets a symlog axis, so the tail stays
    readable; the caption of the figure should say so (the axis shows it too).
    """
    fig, ax = _new()
    t, v = np.asarray(t, float), np.asarray(values, float).copy()
    if active is not None:
        v[~np.asarray(active, bool)] = np.nan
    edges = np.asarray(edges, int).reshape(-1, 2)
    for m in range(v.shape[1]):
        ax.plot(t, v[:, m], lw=0.9, label=f"$({edges[m, 0] + 1},{edges[m, 1] + 1})$")
    for val, lab in bounds:
        ax.axhline(val, color="k", ls="--", lw=0.9)
        ax.annotate(lab, (t[-1], val), textcoords="offset points", xytext=(-4, 3), ha="right", fontsize=8)
    if symlog:
        _apply_symlog(ax, v)
    if 0 < v.shape[1] <= 10:
        ax.legend(fontsize=6, ncol=2, loc="best", title="edge $(i,j)$", title_fontsize=6)
    ax.set(xlabel=label("t"), ylabel=_require_label(ylabel), title=title)
    return render(fig, name, caption)


@_styled
def curves_figure(name, caption, curves, *, xlabel=None, ylabel="", title="", logy=False, marks=(),
                  references=(), size=_SIZE):
    """Several curves ``[(label, t (T,), values (T,), final_text_or_None), ...]``.

    ``marks``: x positions drawn as vertical dotted lines (e.g. switching times); ``references``:
    ``[(label, value), ...]`` drawn as horizontal dashed lines.
    """
    fig, ax = _new(size)
    for lab, t, v, final in curves:
        ax.plot(t, v, lw=1.2, label=lab if final is None else f"{lab} (final {final})")
    for m in marks:
        ax.axvline(m, color="0.4", ls=":", lw=0.9)
    for k, (lab, val) in enumerate(references):
        ax.axhline(val, color="0.2", ls="--", lw=0.8)
        # labels staggered along x so that close reference values do not overprint each other
        ax.text(0.03 + 0.35 * k, val, lab, transform=ax.get_yaxis_transform(), fontsize=7, va="bottom",
                bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.7, "pad": 0.5})
    if logy:
        ax.set_yscale("log")
    ax.legend(fontsize=7)
    ax.set(xlabel=label("t") if xlabel is None else xlabel, ylabel=_require_label(ylabel), title=title)
    return render(fig, name, caption)


def draw_v(ax, t, V, events, *, title="", zoom=True):
    """V(t) on a log axis with the switching times marked and each jump drawn (V_before -> V_after).

    Switches of the radius graph happen early (t < 1e-2 in the paper's setup), so a zoomed inset on a log
    time axis shows them; the jumps (hundreds) are visible on the log V axis.
    """
    t, V = np.asarray(t, float), np.asarray(V, float)
    ax.plot(t, V, lw=1.2, color="C0", label="$V(t)$")
    for k, ev in enumerate(events):
        ax.axvline(ev["time"], color="0.4", ls=":", lw=0.9, label="switch" if k == 0 else None)
        # the jump itself (V just before -> just after the switch), which the sampled curve may step over
        ax.vlines(ev["time"], ev["V_before"], ev["V_after"], color="C3", lw=1.8,
                  label="jump of $V$ at a switch" if k == 0 else None)
        ax.plot([ev["time"]], [ev["V_after"]], marker="^", color="C3", ms=4)
    if spans_decades(V) or events:
        ax.set_yscale("log")
    ax.set(xlabel=label("t"), ylabel=label("V", "Lyapunov function"), title=title)
    if zoom and events:
        t_last = max(ev["time"] for ev in events)
        ins = ax.inset_axes([0.45, 0.45, 0.52, 0.5])
        sel = (t > 0) & (t <= max(3 * t_last, t[t > 0][min(5, (t > 0).sum() - 1)]))
        ins.plot(t[sel], V[sel], lw=1.0, color="C0")
        for ev in events:
            ins.vlines(ev["time"], ev["V_before"], ev["V_after"], color="C3", lw=1.6)
            ins.annotate(f"{ev['kind']} $({ev['pair'][0] + 1},{ev['pair'][1] + 1})$: "
                         f"{ev['V_after'] - ev['V_before']:+.4g}", (ev["time"], ev["V_after"]), fontsize=6,
                         textcoords="offset points", xytext=(3, -2))
        ins.set_xscale("log")
        ins.set_yscale("log")
        ins.tick_params(labelsize=6)
        ins.set_title("switching window (log $t$)", fontsize=7)
        ins.set_ylabel("$V$", fontsize=7)
    ax.legend(fontsize=7, loc="lower left")


@_styled
def v_figure(name, caption, t, V, events, title="Lyapunov function $V(t)$"):
    fig, ax = _new((5.6, 3.8))
    draw_v(ax, t, V, events, title=title)
    return render(fig, name, caption)


@_styled
def panels_figure(name, caption, draws, size=(9.6, 3.8)):
    """Side-by-side panels: ``draws`` is a list of callables ``f(ax)`` (each sets its own labels)."""
    with plt.rc_context(_STYLE):
        fig, axes = plt.subplots(1, len(draws), figsize=size, layout="constrained")
    for ax, draw in zip(np.atleast_1d(axes), draws):
        draw(ax)
        if not ax.get_ylabel():
            raise InvalidArgument(f"panel of {name} has no y-label")
    return render(fig, name, caption)


#: how a checker's numeric detail series is shown: key -> (y-label, x-label)
DETAIL_SERIES = {
    "max_abs_e": (r"$\max_{ij}|e_{ij}|$ at the point", "stationary point found (number)"),
    "characters": ("character code of the point", "stationary point found (number)"),
}


@_styled
def series_figure(name, caption, series: dict, *, marks_key="switch_times"):
    """A checker's numeric detail series: against ``t`` when present, else as numbered samples (markers).

    Every panel has a y-label (from :data:`DETAIL_SERIES`, else the series' name).
    """
    t = series.get("t")
    keys = [k for k in series if k not in ("t", marks_key)]
    if not keys:
        return None
    with plt.rc_context(_STYLE):
        fig, axes = plt.subplots(1, len(keys), figsize=(min(4.2 * len(keys), 9.6), 3.2), layout="constrained")
    for ax, k in zip(np.atleast_1d(axes), keys):
        v = np.asarray(series[k], float)
        ylab, xlab = DETAIL_SERIES.get(k, (k.replace("_", " "), "sample (number)"))
        if t is not None and len(t) == len(v):
            ax.plot(t, v, lw=1.2)
            xlab = label("t")
            for m in series.get(marks_key, ()):
                ax.axvline(m, color="0.4", ls=":", lw=0.9)
        else:
            ax.plot(np.arange(1, len(v) + 1), v, "o", ms=4)
            ax.set_xticks(np.arange(1, len(v) + 1))
        if spans_decades(v):
            ax.set_yscale("log")
        ax.set(xlabel=xlab, ylabel=ylab)
    return render(fig, name, caption)
