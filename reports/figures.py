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
import matplotlib.pyplot as plt
import numpy as np

_STYLE = {"svg.fonttype": "path", "font.size": 9, "axes.grid": True, "grid.alpha": 0.3,
          "figure.dpi": 100, "axes.titlesize": 10}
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
    def wrapped(*a, **kw):
        with plt.rc_context(_STYLE):
            return builder(*a, **kw)
    wrapped.__doc__ = builder.__doc__
    wrapped.__name__ = builder.__name__
    return wrapped


def _agent_colors(n: int):
    cmap = plt.get_cmap("tab10")
    return [cmap(i % 10) for i in range(n)]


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


@_styled
def graph_figure(name, caption, x, y, theta, edges, active=None, title=""):
    """One configuration: (N,) positions and headings with the active edges."""
    fig, ax = _new((4.2, 3.6))
    draw_graph(ax, x, y, theta, edges, active)
    for k, (xi, yi) in enumerate(zip(x, y)):
        ax.annotate(str(k + 1), (xi, yi), textcoords="offset points", xytext=(4, 4), fontsize=8)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set(xlabel="x", ylabel="y", title=title)
    return render(fig, name, caption)


@_styled
def trajectory_figure(name, caption, traj, title=""):
    """Paths (T, N) in distinct colours; initial graph faded, final graph with headings."""
    fig, ax = _new((4.6, 3.8))
    x, y, th = np.asarray(traj.x), np.asarray(traj.y), np.asarray(traj.theta)
    active = np.asarray(traj.active, bool)
    for k, c in enumerate(_agent_colors(x.shape[1])):
        ax.plot(x[:, k], y[:, k], color=c, lw=1.0, zorder=2)
    draw_graph(ax, x[0], y[0], th[0], traj.edges, active[0], alpha=0.35)
    draw_graph(ax, x[-1], y[-1], th[-1], traj.edges, active[-1])
    ax.set_aspect("equal", adjustable="datalim")
    ax.set(xlabel="x", ylabel="y", title=title)
    return render(fig, name, caption)


@_styled
def edge_series_figure(name, caption, t, values, edges, active=None, *, ylabel="", title="", bounds=()):
    """Per-edge series (T, M); NaN where the edge is inactive; horizontal lines at ``bounds`` ((value, label), ...)."""
    fig, ax = _new()
    t, v = np.asarray(t, float), np.asarray(values, float).copy()
    if active is not None:
        v[~np.asarray(active, bool)] = np.nan
    edges = np.asarray(edges, int).reshape(-1, 2)
    for m in range(v.shape[1]):
        ax.plot(t, v[:, m], lw=0.9, label=f"({edges[m, 0] + 1},{edges[m, 1] + 1})")
    for val, lab in bounds:
        ax.axhline(val, color="k", ls="--", lw=0.9)
        ax.annotate(lab, (t[-1], val), textcoords="offset points", xytext=(-4, 3), ha="right", fontsize=8)
    if 0 < v.shape[1] <= 10:
        ax.legend(fontsize=7, ncol=2, loc="best")
    ax.set(xlabel="t", ylabel=ylabel, title=title)
    return render(fig, name, caption)


@_styled
def curves_figure(name, caption, curves, *, xlabel="t", ylabel="", title="", logy=False, marks=(),
                  references=()):
    """Several curves ``[(label, t (T,), values (T,), final_text_or_None), ...]``.

    ``marks``: x positions drawn as vertical dotted lines (e.g. switching times); ``references``:
    ``[(label, value), ...]`` drawn as horizontal dashed lines.
    """
    fig, ax = _new()
    for label, t, v, final in curves:
        ax.plot(t, v, lw=1.2, label=label if final is None else f"{label} (final {final})")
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
    ax.set(xlabel=xlabel, ylabel=ylabel, title=title)
    return render(fig, name, caption)


def series_figure(name, caption, series: dict, *, marks_key="switch_times"):
    """Plot a checker's numeric detail series: every series against ``t`` when present, else against index."""
    t = series.get("t")
    curves = []
    for k, v in series.items():
        if k in ("t", marks_key):
            continue
        xs = t if t is not None and len(t) == len(v) else list(range(len(v)))
        curves.append((k, xs, v, None))
    if not curves:
        return None
    logy = all(min(v) > 0 for _, _, v, _ in curves) and max(max(v) / max(min(v), 1e-300) for _, _, v, _ in curves) > 1e3
    return curves_figure(name, caption, curves, xlabel="t" if t is not None else "index",
                         marks=series.get(marks_key, ()), logy=logy)
