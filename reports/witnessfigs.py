"""Witness figures: the witness trajectory beside the violated quantity against its bound over time.

Drawn from the NPZ the ledger run saved for each simulation witness of a FALSIFIED result
(:mod:`proofs_numeric.artifacts`); nothing is simulated here. Which quantity a claim is about is the
dispatch table :data:`QUANTITIES` (claim id -> drawer); the bound comes from the witness verdict's recorded
tolerances (``conv_tol``, ``settle_band_times_dnom2``) or from the trajectory itself (V(t0), r), and a
bound the ledger does not record is said so on the panel.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import figures as F
from .figures import label


@dataclass(frozen=True)
class WitnessView:
    """What a drawer needs: the trajectory, the standard-law companion (if saved) and the verdict's tolerances."""

    claim_id: str
    traj: object                      #: proofs_numeric.artifacts.SavedTrajectory
    tolerances: dict                  #: name -> float, from the witness verdict's evidence
    standard: object | None = None    #: second trajectory of a two-law witness


def _active_abs(traj, name: str) -> np.ndarray:
    v = np.abs(np.asarray(getattr(traj, name), float))
    return np.where(np.asarray(traj.active, bool), v, np.nan)


def _positive_t(t):
    return np.asarray(t, float) > 0


def _note(ax, text):
    ax.text(0.02, 0.02, text, transform=ax.transAxes, fontsize=7, va="bottom",
            bbox={"facecolor": "white", "edgecolor": "0.7", "alpha": 0.85, "pad": 2})


def draw_convergence(ax, w: WitnessView) -> str:
    """max_ij |e_ij|(t) on the active edges, log axis, against the convergence tolerance."""
    tr = w.traj
    m = np.nanmax(_active_abs(tr, "e"), axis=1)
    ax.plot(tr.t, m, lw=1.3, color="C3", label=r"$\max_{ij}|e_{ij}(t)|$")
    tol = w.tolerances.get("conv_tol")
    if tol is not None:
        ax.axhline(tol, color="k", ls="--", lw=0.9, label=f"bound conv_tol = {tol:g}")
        ax.fill_between(tr.t, tol, m, where=m > tol, color="C3", alpha=0.12, label="violation")
    else:
        _note(ax, "the ledger records no convergence tolerance for this verdict")
    if F.spans_decades(m[np.isfinite(m)]) or tol is not None:
        ax.set_yscale("log")
    ax.set(xlabel=label("t"), ylabel=label(r"\max|e_{ij}|", "spacing error"),
           title="violated: $e_{ij}\\to 0$")
    ax.legend(fontsize=7)
    return f"final max|e_ij| = {m[-1]:.4g}" + (f" vs bound {tol:g}" if tol is not None else "")


def draw_state_bound(ax, w: WitnessView) -> str:
    """|d_ij|(t): the auxiliary states the boundedness claim is about; a steady drift grows without bound."""
    tr = w.traj
    d = np.abs(np.asarray(tr.d, float))
    t = np.asarray(tr.t, float)
    for k in range(d.shape[1]):
        ax.plot(t, d[:, k], lw=0.9)
    third = t >= t[-1] * 2 / 3
    rate = float(np.nanmax(np.abs(np.polyfit(t[third], d[third], 1)[0]))) if third.sum() > 2 else float("nan")
    ax.set(xlabel=label("t"), ylabel=label("|d_{ij}|", "auxiliary state"), title="violated: state bounded")
    _note(ax, f"steady drift, no sign of a bound: fastest rate over the last third {rate:.3g} per unit time")
    return f"|d_ij| drifts at up to {rate:.3g} per unit time"


def draw_v_jumps(ax, w: WitnessView) -> str:
    """V(t) with each switch's jump, against the bound V(t0) the proof needs."""
    tr = w.traj
    F.draw_v(ax, tr.t, tr.V, tr.events, title="violated: $V(t)\\leq V(t_0)$ across switches", zoom=True)
    v0 = float(tr.V[0])
    ax.axhline(v0, color="k", ls="--", lw=0.9, label=f"bound $V(t_0)$ = {v0:.4g}")
    ax.legend(fontsize=7, loc="lower left")
    jumps = [ev["V_after"] - ev["V_before"] for ev in tr.events]
    return f"largest V jump {max(jumps):+.4g} at a switch" if jumps else "no switch in the saved run"


def _settle_time(t, q, band) -> float:
    """First time after which ``q`` (T,) stays within ``band``; nan when it never does."""
    outside = np.nonzero(q > band)[0]
    if not outside.size:
        return float(t[0])
    k = outside[-1] + 1
    return float(t[k]) if k < len(t) else float("nan")


def draw_settling(ax, w: WitnessView) -> str:
    """Distance to the final value, |E(t) - E(T)|, for E_asp (flexible) and E_s (standard), against the
    settling band: the claim says the flexible law settles first (the witness check's 2% settling rule)."""
    tr = w.traj
    band_rel = w.tolerances.get("settle_band_times_dnom2")
    d_nom = tr.params.get("d_nom")
    band = band_rel * d_nom ** 2 if band_rel is not None and isinstance(d_nom, (int, float)) else None
    curves = [(r"$E_{\mathrm{ASP}}$ flexible", "E_asp (flexible)", tr.t, np.asarray(tr.E_asp, float))]
    if w.standard is not None:
        curves.append(("$E_s$ standard", "E_s (standard)", w.standard.t, np.asarray(w.standard.E, float)))
    said = []
    for k, (lab, plain, t, E) in enumerate(curves):
        q = np.abs(E - E[-1])
        ax.plot(t, q, lw=1.2, color=f"C{k}", label=lab)
        if band is not None:
            ts = _settle_time(np.asarray(t, float), q, band)
            ax.axvline(ts, color=f"C{k}", ls=":", lw=1.0)
            said.append(f"{plain} settles at t = {ts:.3g}")
    if band is not None:
        ax.axhline(band, color="k", ls="--", lw=0.9, label=f"settling band {band:g}")
    else:
        _note(ax, "the ledger records no settling band for this verdict")
    if w.standard is None:
        _note(ax, "standard-law run not saved: E_s not shown")
    ax.set_yscale("symlog", linthresh=(band or 1e-2) * 1e-3)
    ax.set_ylim(bottom=0.0)   # a distance: the negative half of the symlog axis would be empty
    ax.set(xlabel=label("t"), ylabel=label("|E(t)-E(T)|", "distance to final energy"),
           title="violated: flexible settles first")
    ax.legend(fontsize=7)
    return "; ".join(said) if said else "settling band not recorded"


def draw_saturation(ax, w: WitnessView) -> str:
    """s_ij(t) on the active edges against the bounds e^(+-lambda): the claimed mechanism is an s_ij that
    saturates at a bound (so D* cannot follow mu)."""
    tr = w.traj
    s = np.where(np.asarray(tr.active, bool), np.asarray(tr.s, float), np.nan)
    t = np.asarray(tr.t, float)
    for k in range(s.shape[1]):
        ax.plot(t, s[:, k], lw=0.9)
    lam = tr.params.get("lambda")
    said = "lambda not recorded"
    if isinstance(lam, (int, float)):
        for b, name in ((np.exp(lam), "e^{\\lambda}"), (np.exp(-lam), "e^{-\\lambda}")):
            ax.axhline(b, color="k", ls="--", lw=0.8)
            ax.text(0.99, b, f"${name}$", transform=ax.get_yaxis_transform(), ha="right", va="bottom", fontsize=7)
        end = s[-1][np.isfinite(s[-1])]
        near = int(np.sum(np.minimum(np.abs(end - np.exp(lam)), np.abs(end - np.exp(-lam))) < 1e-2 * np.exp(lam)))
        said = f"{near} of {end.size} active edges end with s_ij within 1 % of a bound"
    ax.set(xlabel=label("t"), ylabel=label("s_{ij}", "scaling factor"), title="$s_{ij}$: saturation")
    return said


def draw_drift(ax, w: WitnessView) -> str:
    """d_ij(t): with s_ij saturated, d_ij keeps drifting at tanh(e_ij/2)."""
    tr = w.traj
    d = np.asarray(tr.d, float)
    t = np.asarray(tr.t, float)
    for k in range(d.shape[1]):
        ax.plot(t, d[:, k], lw=0.9)
    third = t >= t[-1] * 2 / 3
    rate = float(np.nanmax(np.abs(np.polyfit(t[third], d[third], 1)[0]))) if third.sum() > 2 else float("nan")
    ax.set(xlabel=label("t"), ylabel=label("d_{ij}", "auxiliary state"), title="$d_{ij}$: drift")
    return f"fastest d_ij drift over the last third {rate:.3g} per unit time"


#: claim id -> drawer of the violated quantity (default: spacing-error convergence)
QUANTITIES = {
    "thm1_convergence": draw_convergence,
    "thm2_convergence": draw_convergence,
    "sim_switching_converges": draw_convergence,
    "thm1_full_state_bounded": draw_state_bound,
    "thm2_V_nonincreasing_across": draw_v_jumps,
    "sim_faster_convergence": draw_settling,
}


def mechanism_panels(w: WitnessView) -> bool:
    """Whether the witness gets the s_ij and d_ij panels beside max|e|: every witness whose violated quantity is
    convergence (the claimed mechanism of a failure to converge is s_ij saturating at a bound and d_ij drifting),
    when its saved run has both series."""
    return QUANTITIES.get(w.claim_id, draw_convergence) is draw_convergence and {"s", "d"} <= set(w.traj.arrays)


def witness_figure(name: str, w: WitnessView, caption_head: str):
    """The witness trajectory (with the initial and final graphs) and the violated quantity; for a witness of
    non-convergence also s_ij(t) against its bounds and d_ij(t) (:func:`mechanism_panels`)."""
    drawer = QUANTITIES.get(w.claim_id, draw_convergence)
    said = []

    def quantity(ax):
        said.append(drawer(ax, w))

    draws = [lambda ax: F.draw_trajectory(ax, w.traj, "witness trajectory"), quantity]
    extra = mechanism_panels(w)
    if extra:   # the mechanism the root cause names: s_ij at a bound, d_ij drifting
        draws += [lambda ax: said.append(draw_saturation(ax, w)), lambda ax: said.append(draw_drift(ax, w))]
    fig = F.panels_figure(name, caption_head, draws, size=(14.4, 3.6) if extra else (9.6, 3.8))
    # the caption states the numbers the panels show (computed while drawing)
    return type(fig)(fig.name, f"{caption_head} {'; '.join(said)}.", fig.svg, fig.pdf)
