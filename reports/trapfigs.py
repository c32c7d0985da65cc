"""One picture per trapping class (ledger key ``trapping_classes``, docs/ledger.md): the agents at the class's
critical point, each edge coloured by which bound of s_ij is active there, labelled with its distance ratio.

Drawn from the ledger's numbers only (``critical_point_X``, ``active_bounds``; nothing is simulated or solved
here): the ratio of an edge is |X_i - X_j| / min over the class's edges, which is the ledger's ``ratios`` list
edge by edge (the critical problem's mu_ij is the distance of the positions X).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from matplotlib import colormaps

from flexflock_base.errors import InputError

from . import figures as F
from .figures import label
from .truth import trap_figure_name

#: active bound -> (edge colour, line style, legend text); the ledger's names (``active_bounds`` keys)
BOUNDS = {
    "upper": ("#b2261e", "-", r"$s_{ij}=e^{\lambda}$ ($e_{ij}>0$)"),
    "lower": ("#2c6fb7", "-", r"$s_{ij}=e^{-\lambda}$ ($e_{ij}<0$)"),
    "rest": ("0.45", "--", r"at rest ($e_{ij}=0$)"),
}


@dataclass(frozen=True)
class TrapView:
    """What the picture needs of one class.

    Attributes
    ----------
    id : str
    n : int
        Agents.
    X : numpy.ndarray
        (N, 2) positions of the critical point.
    edges : tuple
        ((i, j, bound), ...) with bound a key of :data:`BOUNDS`.
    lam : float or None
        The lambda at which the critical point was found.
    potential : str
    certificate : str
        The certificate's status ('' when the ledger has none).
    lambda_vanish : float or None
        Lower end of the bracket of the lambda where the class stops existing.
    """

    id: str
    n: int
    X: np.ndarray
    edges: tuple
    lam: float | None
    potential: str
    certificate: str
    lambda_vanish: float | None

    def ratios(self) -> np.ndarray:
        """(M,) mu_ij / min mu over the edges, in the order of :attr:`edges`."""
        mu = np.array([math.dist(self.X[i], self.X[j]) for i, j, _ in self.edges])
        return mu / mu.min() if mu.size and mu.min() > 0 else np.full(mu.shape, np.nan)


#: the agents' colours, as in the trajectory figures
AGENT_COLOURS = colormaps["tab10"]


def _num(v) -> float | None:
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else None


def trap_view(row: dict, where: str = "trapping_classes", source: str | None = None) -> TrapView | None:
    """The view of one ledger class, or None when it carries no critical point or no edge groups to draw (an
    older or hand-written row: the table still lists it). Indices outside the point list are an input error."""
    X, groups = row.get("critical_point_X"), row.get("active_bounds")
    if not isinstance(X, list) or not isinstance(groups, dict):
        return None
    try:
        X = np.asarray(X, float).reshape(-1, 2)
    except (TypeError, ValueError) as exc:
        raise InputError(f"not a list of [x, y] pairs ({exc})", source=source,
                         field=f"{where}.critical_point_X") from None
    edges = []
    for bound in BOUNDS:
        for e in groups.get(bound) or []:
            if not (isinstance(e, list) and len(e) == 2 and all(isinstance(k, int) and 0 <= k < len(X) for k in e)):
                raise InputError(f"{e!r} is not a pair of agent indices below {len(X)}", source=source,
                                 field=f"{where}.active_bounds.{bound}")
            edges.append((e[0], e[1], bound))
    if not edges:
        return None
    cert = row.get("certificate")
    van = row.get("lambda_vanish")
    return TrapView(str(row.get("id", "")), len(X), X, tuple(edges), _num(row.get("lambda")),
                    str(row.get("potential", "")), str(cert.get("status", "")) if isinstance(cert, dict) else "",
                    _num(van.get("lambda_vanish_lo")) if isinstance(van, dict) else None)


#: an edge shorter than this fraction of the picture's span gets an inset around it (it would be a dot)
INSET_BELOW = 0.05
#: where the insets go (axes fractions: x0, y0, width, height), at most one per entry
INSETS = ([0.62, 0.06, 0.34, 0.34], [0.04, 0.06, 0.34, 0.34])


def _draw_edges_and_agents(ax, v: TrapView, *, numbers: bool = True) -> None:
    for (i, j, bound), r in zip(v.edges, v.ratios()):
        colour, ls, _ = BOUNDS[bound]
        (xi, yi), (xj, yj) = v.X[i], v.X[j]
        ax.plot([xi, xj], [yi, yj], color=colour, ls=ls, lw=1.6, zorder=1)
        ax.annotate(f"{r:.3g}", ((xi + xj) / 2, (yi + yj) / 2), fontsize=6.5, ha="center", va="center", zorder=2,
                    color=colour, bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.8, "pad": 0.6},
                    annotation_clip=True)
    ax.scatter(v.X[:, 0], v.X[:, 1], c=[AGENT_COLOURS(k % 10) for k in range(v.n)], s=28, zorder=3,
               edgecolors="k", linewidths=0.5)
    if numbers:
        for k, (x, y) in enumerate(v.X):
            ax.annotate(str(k + 1), (x, y), textcoords="offset points", xytext=(4, 4), fontsize=7, zorder=4,
                        annotation_clip=True)


def draw_trap(ax, v: TrapView) -> None:
    """The agents (numbered) at the critical point, edges coloured by active bound, ratio at each edge's middle;
    an inset around the shortest edge when it is too short to see at the picture's scale."""
    _draw_edges_and_agents(ax, v)
    for bound, (colour, ls, text) in BOUNDS.items():   # a legend entry for each bound that occurs
        if any(b == bound for *_, b in v.edges):
            ax.plot([], [], color=colour, ls=ls, lw=1.6, label=text)
    ax.legend(fontsize=6.5, loc="best", framealpha=0.85)
    lam = f", $\\lambda$ = {v.lam:.4g}" if v.lam is not None else ""
    ax.set_aspect("equal", adjustable="datalim")
    ax.margins(0.12)
    ax.set(xlabel=label("X_x"), ylabel=label("X_y"), title=f"N = {v.n}, {v.potential.replace('_', ' ')}{lam}")
    lengths = [math.dist(v.X[i], v.X[j]) for i, j, _ in v.edges]
    span = float(np.ptp(v.X, axis=0).max())
    shown: set = set()
    for k in np.argsort(lengths):
        i, j, _ = v.edges[k]
        if span <= 0 or lengths[k] >= INSET_BELOW * span or len(shown) // 2 >= len(INSETS):
            break
        if {i, j} & shown:       # a pair already enlarged
            continue
        c, h = (v.X[i] + v.X[j]) / 2, 1.5 * lengths[k]
        inset = ax.inset_axes(INSETS[len(shown) // 2])
        shown |= {i, j}
        _draw_edges_and_agents(inset, v)
        inset.set(xlim=(c[0] - h, c[0] + h), ylim=(c[1] - h, c[1] + h), xticks=[], yticks=[], aspect="equal")
        inset.set_title(f"agents {i + 1}, {j + 1} enlarged", fontsize=6)


def trap_figure(name: str, v: TrapView, caption: str):
    """One class's picture (a :class:`reports.figures.Figure`)."""
    return F.panels_figure(name, caption, [lambda ax: draw_trap(ax, v)], size=(3.9, 3.6))


def trap_caption(v: TrapView) -> str:
    """The class in words, from the view's numbers (said beside the picture in both renderings)."""
    n = {b: sum(e[2] == b for e in v.edges) for b in BOUNDS}
    parts = [f"Class {v.id}: the agents at its critical point"
             + (f" (lambda = {v.lam:.4g})" if v.lam is not None else ""),
             (f"{n['upper']} edge(s) with s at its upper bound e^lambda (red), {n['lower']} at its lower bound "
              f"e^-lambda (blue), {n['rest']} at rest (grey, dashed); each edge labelled mu_ij / min mu")]
    if v.lambda_vanish is not None:
        parts.append(f"the class exists up to lambda = {v.lambda_vanish:.6g}")
    if v.certificate:
        parts.append(f"interval certificate: {v.certificate}")
    return "; ".join(parts) + "."


__all__ = ["BOUNDS", "TrapView", "draw_trap", "trap_caption", "trap_figure", "trap_figure_name", "trap_view"]
