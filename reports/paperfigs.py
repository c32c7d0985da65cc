"""The paper's Fig. 1 and Fig. 2 reproduced from the built-in scenarios, and figures for witnesses.

Fig. 1 (static complete graph, cubic field): (a) initial graph, (b)-(c) flexible (ASP) law trajectories
and spacing errors, (d)-(e) standard law, (f) E_f, E_s, E_asp with their final values beside the
paper's 0.57 and 0.33. Fig. 2 (switching radius graph): (a) initial graph, (b) trajectories, (c) spacing
errors, (d) mu_ij with the bound r, (e) s_ij, plus V(t) with the switching times marked.
Every number shown is read from the simulation; only the paper's printed values are constants here.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import figures as F
from .content import FigureGroup
from .simcache import cached_simulation


@dataclass(frozen=True)
class PaperValues:
    """Numbers printed in the paper's simulation section (for comparison only)."""

    E_f: float = 0.57
    E_s: float = 0.33


PAPER = PaperValues()
FIG1 = {"flex": "paper_static_asp_cubic", "standard": "paper_static_fixed_cubic"}
FIG2 = "paper_switching_asp_cubic"


def _switch_times(traj) -> list[float]:
    return [float(ev["time"]) for ev in traj.events if ev.get("time") is not None]


def _param(traj, *names):
    for n in names:
        v = traj.params.get(n)
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            return float(v)
    return None


def v_figure(name: str, traj, caption: str):
    """V(t) with the switching times as dotted lines; log scale when V stays positive over decades."""
    t, V = np.asarray(traj.t), np.asarray(traj.V)
    logy = bool(np.all(V > 0) and V.max() / max(V.min(), 1e-300) > 1e3)
    return F.curves_figure(name, caption, [("V", t, V, None)], ylabel="V", marks=_switch_times(traj), logy=logy,
                           title="Lyapunov function V(t)")


def fig1(cache: Path) -> FigureGroup:
    flex, std = cached_simulation(FIG1["flex"], cache), cached_simulation(FIG1["standard"], cache)
    figs = [
        F.graph_figure("fig1a", "(a) Initial complete graph and headings.", flex.x[0], flex.y[0], flex.theta[0],
                       flex.edges, flex.active[0], title="(a) initial graph"),
        F.trajectory_figure("fig1b", "(b) ASP-based flexible flocking: trajectories, final graph and headings.",
                            flex, title="(b) flexible law"),
        F.edge_series_figure("fig1c", "(c) Spacing errors e_ij = mu_ij - D*_ij (flexible law).", flex.t, flex.e,
                             flex.edges, flex.active, ylabel="e_ij", title="(c) spacing errors, flexible"),
        F.trajectory_figure("fig1d", "(d) Standard flocking with fixed spacing d_nom: trajectories.", std,
                            title="(d) standard law"),
        F.edge_series_figure("fig1e", "(e) Spacing errors e_ij = mu_ij - d_nom (standard law).", std.t, std.e,
                             std.edges, std.active, ylabel="e_ij", title="(e) spacing errors, standard"),
    ]
    Ef, Es, Ea = float(flex.E[-1]), float(std.E[-1]), float(flex.E_asp[-1])
    figs.append(F.curves_figure(
        "fig1f", f"(f) Mean-square spacing errors; final E_f = {Ef:.4g} (paper {PAPER.E_f}), "
                 f"E_s = {Es:.4g} (paper {PAPER.E_s}), E_asp = {Ea:.3g}.",
        [("E_f (flexible)", flex.t, flex.E, f"{Ef:.3g}"), ("E_s (standard)", std.t, std.E, f"{Es:.3g}"),
         ("E_asp (flexible, vs D*)", flex.t, flex.E_asp, f"{Ea:.3g}")],
        ylabel="E", title="(f) deviation energy", logy=bool(np.all(np.asarray(flex.E_asp) > 0)),
        references=[(f"paper E_f = {PAPER.E_f}", PAPER.E_f), (f"paper E_s = {PAPER.E_s}", PAPER.E_s)]))
    notes = (("E_f (final, simulated)", f"{Ef:.6g}"), ("E_f (paper)", f"{PAPER.E_f}"),
             ("E_s (final, simulated)", f"{Es:.6g}"), ("E_s (paper)", f"{PAPER.E_s}"),
             ("E_asp (final, simulated)", f"{Ea:.6g}"),
             ("scenarios", f"{FIG1['flex']}, {FIG1['standard']}"), ("horizons", f"flexible t = {float(flex.t[-1]):.4g}, standard t = {float(std.t[-1]):.4g}"))
    return FigureGroup("fig-paper-1", "Fig. 1: static complete graph (N = 5, cubic field)",
                       "The paper's Fig. 1 (a)-(f), recomputed from the built-in scenarios.", tuple(figs), notes)


def fig2(cache: Path) -> FigureGroup:
    tr = cached_simulation(FIG2, cache)
    r = _param(tr, "r", "R", "range")
    bounds = [(0.0, "0")] + ([(r, f"r = {r:g}")] if r is not None else [])
    figs = [
        F.graph_figure("fig2a", "(a) Initial radius graph (edges within range r) and headings.", tr.x[0], tr.y[0],
                       tr.theta[0], tr.edges, tr.active[0], title="(a) initial graph"),
        F.trajectory_figure("fig2b", "(b) Trajectories, final graph and headings.", tr, title="(b) trajectories"),
        F.edge_series_figure("fig2c", "(c) Spacing errors e_ij on the connected edges.", tr.t, tr.e, tr.edges,
                             tr.active, ylabel="e_ij", title="(c) spacing errors"),
        F.edge_series_figure("fig2d", "(d) Distances mu_ij with the bounds 0 and r.", tr.t, tr.mu, tr.edges,
                             tr.active, ylabel="mu_ij", title="(d) mu_ij", bounds=bounds),
        F.edge_series_figure("fig2e", "(e) Scaling factors s_ij on the connected edges.", tr.t, tr.s, tr.edges,
                             tr.active, ylabel="s_ij", title="(e) s_ij"),
        v_figure("fig2v", tr, "V(t) with the switching times (dotted)."),
    ]
    mu = np.where(np.asarray(tr.active, bool), np.asarray(tr.mu, float), np.nan)
    finite = mu[np.isfinite(mu)]
    notes = [("switching events", str(len(tr.events))),
             ("min mu_ij on active edges", f"{finite.min():.6g}" if finite.size else "no active edge"),
             ("max mu_ij on active edges", f"{finite.max():.6g}" if finite.size else "no active edge")]
    if r is not None:
        notes.append(("r", f"{r:g}"))
    ups = [ev for ev in tr.events if ev.get("V_before") is not None and ev.get("V_after") is not None
           and ev["V_after"] > ev["V_before"]]
    notes.append(("events where V jumps up", str(len(ups))))
    return FigureGroup("fig-paper-2", "Fig. 2: switching graph (N = 5, cubic field)",
                       "The paper's Fig. 2 (a)-(e), recomputed from the built-in scenario, and V(t).",
                       tuple(figs), tuple(notes))


def witness_figures(name: str, scenario: str, cache: Path) -> list:
    """Trajectory and V(t) of a witness scenario (TOML text, a path, or a built-in name)."""
    text = scenario if ("\n" in scenario or "=" in scenario) else None
    tr = cached_simulation(scenario.strip() if text is None else "", cache, text=text)
    figs = [F.trajectory_figure(f"{name}-traj", "Witness scenario: trajectories, final graph and headings.", tr,
                                title="witness trajectories")]
    if "V" in tr.arrays:
        figs.append(v_figure(f"{name}-v", tr, "Witness scenario: V(t), switching times dotted."))
    return figs
