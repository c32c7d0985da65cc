"""The paper's Fig. 1 and Fig. 2, redrawn from the trajectories the ledger run saved (no simulation here).

Fig. 1 (static complete graph, cubic field): (a) initial graph, (b)-(c) flexible (ASP) law trajectories and
spacing errors, (d)-(e) standard law, (f) E_f, E_s, E_asp on one horizon. Fig. 2 (switching radius graph):
(a) initial graph, (b) trajectories, (c) spacing errors, (d) mu_ij with the bounds 0 and r, (e) s_ij, plus
V(t) with the switches. Each group carries a comparison with the paper: item, paper, ours, and whether it
matches (computed with the named tolerance of :class:`PaperValues`), differs, or cannot be compared.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import figures as F
from .content import FigureGroup
from .figures import label


@dataclass(frozen=True)
class PaperValues:
    """Numbers printed in the paper's simulation section, and how close counts as a match."""

    E_f: float = 0.57
    E_s: float = 0.33
    rel_match: float = 0.10     #: |ours - paper| <= rel_match * paper counts as matching


PAPER = PaperValues()
#: artifact roles (proofs_numeric.artifacts.FIGURE_SCENARIOS) the figures read
FIG1 = {"flex": "fig1_flexible", "standard": "fig1_standard"}
FIG2 = "fig2_switching"


@dataclass(frozen=True)
class Comparison:
    item: str
    paper: str
    ours: str
    outcome: str               #: "matches" | "differs" | "not comparable"


def _value_comparison(item: str, paper: float, ours: float, rule: PaperValues = PAPER) -> Comparison:
    ok = abs(ours - paper) <= rule.rel_match * abs(paper)
    return Comparison(item, f"{paper:g}", f"{ours:.4g}", "matches" if ok else "differs")


def _caption(rows) -> str:
    same = [r.item for r in rows if r.outcome == "matches"]
    diff = [r.item for r in rows if r.outcome == "differs"]
    na = [r.item for r in rows if r.outcome == "not comparable"]
    parts = []
    if same:
        parts.append("Matches the paper: " + "; ".join(same) + ".")
    if diff:
        parts.append("Differs from the paper: " + "; ".join(diff) + ".")
    if na:
        parts.append("Not comparable: " + "; ".join(na) + ".")
    return " ".join(parts)


_POSITIONS = Comparison("initial positions and headings", "drawn, values not printed",
                        "drawn once from a recorded seed (scenario file)", "not comparable")


def fig1(trajs: dict) -> FigureGroup:
    """``trajs``: role -> saved trajectory (:class:`proofs_numeric.artifacts.SavedTrajectory`)."""
    flex, std = trajs[FIG1["flex"]], trajs[FIG1["standard"]]
    T = float(flex.t[-1])
    e_lab = label("e_{ij}", "spacing error")
    figs = [
        F.graph_figure("fig1a", "(a) Initial complete graph and headings.", flex.x[0], flex.y[0], flex.theta[0],
                       flex.edges, flex.active[0], title="(a) initial graph"),
        F.trajectory_figure("fig1b", "(b) ASP-based flexible flocking: trajectories, final graph and headings.",
                            flex, title="(b) flexible law"),
        F.edge_series_figure("fig1c", "(c) Spacing errors e_ij = mu_ij - D*_ij (flexible law); symlog axis when "
                             "the start-up transient hides the converged tail.", flex.t, flex.e, flex.edges,
                             flex.active, ylabel=e_lab, title=r"(c) $e_{ij}=\mu_{ij}-D^*_{ij}$, flexible"),
        F.trajectory_figure("fig1d", "(d) Standard flocking with fixed spacing d_nom: trajectories.", std,
                            title="(d) standard law"),
        F.edge_series_figure("fig1e", "(e) Spacing errors e_ij = mu_ij - d_nom (standard law).", std.t, std.e,
                             std.edges, std.active, ylabel=e_lab,
                             title=r"(e) $e_{ij}=\mu_{ij}-d_{\mathrm{nom}}$, standard"),
    ]
    Ef, Es, Ea = float(flex.E[-1]), float(std.E[-1]), float(flex.E_asp[-1])
    figs.append(F.curves_figure(
        "fig1f", f"(f) Mean-square spacing errors on one horizon t = {T:g} for both laws; final E_f = {Ef:.4g} "
                 f"(paper {PAPER.E_f}), E_s = {Es:.4g} (paper {PAPER.E_s}), E_asp = {Ea:.3g}.",
        [("$E_f$ (flexible)", flex.t, flex.E, f"{Ef:.3g}"), ("$E_s$ (standard)", std.t, std.E, f"{Es:.3g}"),
         (r"$E_{\mathrm{ASP}}$ (flexible, vs $D^*$)", flex.t, flex.E_asp, f"{Ea:.3g}")],
        ylabel=label("E", "deviation energy"), title="(f) deviation energy",
        logy=F.spans_decades(np.concatenate([flex.E_asp[1:], std.E[1:]])),
        references=[(f"paper $E_f$ = {PAPER.E_f}", PAPER.E_f), (f"paper $E_s$ = {PAPER.E_s}", PAPER.E_s)]))
    same_horizon = float(std.t[-1]) == T
    rows = (_value_comparison("final E_f (flexible law)", PAPER.E_f, Ef),
            _value_comparison("final E_s (standard law)", PAPER.E_s, Es),
            Comparison("E_f > E_s (flexible ends farther from the alpha-lattice)", "yes (0.57 > 0.33)",
                       "yes" if Ef > Es else "no", "matches" if Ef > Es else "differs"),
            Comparison("both laws on the same horizon", "one time axis", f"t = {T:g} and {float(std.t[-1]):g}",
                       "matches" if same_horizon else "differs"),
            _POSITIONS)
    notes = (("scenarios", f"{flex.meta.get('scenario', '')}, {std.meta.get('scenario', '')}"),
             ("E_asp (final)", f"{Ea:.6g}"))
    return FigureGroup("fig-paper-1", "Fig. 1: static complete graph (N = 5, cubic field)",
                       "The paper's Fig. 1 (a)-(f), redrawn from the trajectories saved by the ledger run. "
                       + _caption(rows), tuple(figs), notes, rows)


def fig2(trajs: dict) -> FigureGroup:
    tr = trajs[FIG2]
    r = tr.params.get("r")
    r = float(r) if isinstance(r, (int, float)) and not isinstance(r, bool) else None
    bounds = [(0.0, "0")] + ([(r, f"$r = {r:g}$")] if r is not None else [])
    figs = [
        F.graph_figure("fig2a", "(a) Initial radius graph (pairs with mu_ij < r connected) and headings.",
                       tr.x[0], tr.y[0], tr.theta[0], tr.edges, tr.active[0], title="(a) initial graph"),
        F.trajectory_figure("fig2b", "(b) Trajectories, final graph and headings.", tr, title="(b) trajectories"),
        F.edge_series_figure("fig2c", "(c) Spacing errors e_ij = mu_ij - D*_ij on the connected edges.", tr.t,
                             tr.e, tr.edges, tr.active, ylabel=label("e_{ij}", "spacing error"),
                             title="(c) spacing errors"),
        F.edge_series_figure("fig2d", "(d) mu_ij = |X_i - X_j|, the distance between the agents' field gradients "
                             "(the paper calls it the inter-agent space), with the bounds 0 and r.", tr.t, tr.mu,
                             tr.edges, tr.active, ylabel=label(r"\mu_{ij}", "gradient distance"),
                             title=r"(d) $\mu_{ij}=\|X_i-X_j\|$", bounds=bounds, symlog=False),
        F.edge_series_figure("fig2e", "(e) Scaling factors s_ij on the connected edges.", tr.t, tr.s, tr.edges,
                             tr.active, ylabel=label("s_{ij}", "scaling factor"), title="(e) $s_{ij}$",
                             symlog=False),
        F.v_figure("fig2v", "V(t) on a log axis; dotted lines: switching times; inset: the switching window on a "
                   "log time axis with each jump of V drawn in red.", tr.t, tr.V, tr.events),
    ]
    act = np.asarray(tr.active, bool)
    mu = np.where(act, np.asarray(tr.mu, float), np.nan)
    finite = mu[np.isfinite(mu)]
    ups = [ev for ev in tr.events if ev["V_after"] > ev["V_before"]]
    complete = bool(act[-1].all()) and act.shape[1] == tr.x.shape[1] * (tr.x.shape[1] - 1) // 2
    safe = bool(finite.size and finite.min() > 0 and (r is None or finite.max() < r))
    rows = (Comparison("final topology complete", "yes (Fig. 2(b))", "yes" if complete else "no",
                       "matches" if complete else "differs"),
            Comparison("0 < mu_ij < r on connected edges", "yes (Fig. 2(d))",
                       f"min {finite.min():.4g}, max {finite.max():.4g}" if finite.size else "no active edge",
                       "matches" if safe else "differs"),
            Comparison("V non-increasing across switches (proof of Thm 2)", "claimed",
                       f"{len(ups)} of {len(tr.events)} switches raise V", "differs" if ups else "matches"),
            Comparison("initial graph incomplete", "yes (Fig. 2(a))",
                       f"{int(act[0].sum())} of {act.shape[1]} pairs connected",
                       "matches" if act[0].sum() < act.shape[1] else "differs"),
            _POSITIONS)
    notes = [("switching events", str(len(tr.events))), ("events where V jumps up", str(len(ups)))]
    if r is not None:
        notes.append(("r", f"{r:g}"))
    return FigureGroup("fig-paper-2", "Fig. 2: switching graph (N = 5, cubic field)",
                       "The paper's Fig. 2 (a)-(e), redrawn from the trajectory saved by the ledger run, and V(t). "
                       + _caption(rows), tuple(figs), tuple(notes), rows)
