"""``flexflock check --scheme``: the three outcomes for a fixed-step implementation, and the hint without it.

Outcomes (exit codes in :data:`OUTCOME_EXIT`):

* ``reference_map`` (0): from every sample the reference's discrete map lands on the next sample at
  floating-point tolerance -- the equations match. Reported separately: the trace's distance from
  the continuous reference, and the reference map's distance at dt/2, giving the observed order.
* ``known_mistake`` (3): a candidate mistake's discrete map reproduces the trace instead.
* ``neither`` (1): the first divergence from the reference's map, and the closest candidate.
* ``unchecked`` (4): a log of jittered periods none of whose intervals could be checked (all span drops).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from flexflock_base.errors import InputError

from .compare import Reference, Samples, first_divergence
from .diagnosis import distinguishable
from .graphpath import trace_path
from .mutations import MUTATIONS
from .pointoracle import PointOracle
from .replay import StepGrid, replay, step_grid
from .report import Candidate, CheckOptions, Divergence
from .schemes import SCHEMES, get_scheme
from .stepping import reference_rollout
from .trace import Trace
from .view import ScenarioView, per_view

#: exit code of each outcome (2 stays "malformed input")
OUTCOME_EXIT = {"reference_map": 0, "neither": 1, "known_mistake": 3, "unchecked": 4}


@dataclass(frozen=True)
class ContinuousDistance:
    """How far a fixed-step trace is from the continuous reference, and how that scales with dt.

    Distances are the largest error over samples, agents and quantities in units of each quantity's
    scale (positions / L, headings / pi; d is not included: a trace may lack it).
    """

    dt: float
    distance: float          #: the trace vs the continuous reference
    distance_half: float     #: the reference's map at dt/2 vs the continuous reference (same times)
    scheme_order: int

    @property
    def observed_order(self) -> float:
        if not (self.distance > 0 and self.distance_half > 0):
            return math.nan
        return math.log2(self.distance / self.distance_half)

    def line(self, scheme: str) -> str:
        return (f"distance from the continuous reference: {self.distance:.3g} of scale at dt = {self.dt:g}; the "
                f"reference's {scheme} map at dt/2 = {self.dt / 2:g}: {self.distance_half:.3g} -> observed order "
                f"{self.observed_order:.2f} ({scheme} has order {self.scheme_order})")


@dataclass(frozen=True)
class FixedStepResult:
    """The fixed-step verdict on a trace (``--scheme``)."""

    scheme: str
    dt: float
    dt_detected: bool
    substeps: int
    outcome: str
    mistake: str | None
    verdict: str
    divergence: Divergence | None   #: first miss of the reference's map (None for reference_map)
    reference_worst: float          #: largest one-step error / tolerance of the reference's map
    candidates: tuple               #: Candidate per applicable candidate, by median one-step residual
    continuous: ContinuousDistance | None
    #: logged periods (a bag): the grid, with the intervals checked / spanning drops / left unchecked
    grid: StepGrid | None = None
    checked: int | None = None      #: intervals compared (None: all)
    split: int = 0                  #: of them, intervals spanning drops replayed with the split solved for

    def details(self) -> tuple:
        """Lines under the verdict: the logged periods and what was checked."""
        if self.grid is None or self.grid.periods is None:
            return ()
        st = self.grid.periods
        left = st.n_intervals - (st.n_intervals if self.checked is None else self.checked)
        checked = (f"intervals checked: {self.checked} of {st.n_intervals} ({self.split} spanning drops replayed "
                   f"with their inner stamps solved for; {left} left unchecked: a gap of more than the solvable "
                   f"periods, or after it while the replay carries d)")
        return st.line(), checked

    @property
    def exit_code(self) -> int:
        return OUTCOME_EXIT[self.outcome]

    def to_json(self) -> dict:
        div = None if self.divergence is None else {k: getattr(self.divergence, k)
                                                    for k in self.divergence.__dataclass_fields__}
        cont = None if self.continuous is None else {
            "dt": self.continuous.dt, "distance": self.continuous.distance,
            "distance_half": self.continuous.distance_half, "observed_order": self.continuous.observed_order,
            "scheme_order": self.continuous.scheme_order}
        logged = None if self.grid is None or self.grid.periods is None else {
            **self.grid.periods.to_json(), "checked": self.checked, "split_solved": self.split,
            "unchecked": self.grid.periods.n_intervals - self.checked, "steps_per_period": self.grid.per_period}
        return {"logged_periods": logged,
                "scheme": self.scheme, "dt": self.dt, "dt_detected": self.dt_detected, "substeps": self.substeps,
                "outcome": self.outcome, "mistake": self.mistake, "exit_code": self.exit_code,
                "verdict": self.verdict, "first_divergence": div, "reference_worst_ratio": self.reference_worst,
                "candidates": [{"name": c.name, "description": c.description, "residual": c.residual}
                               for c in self.candidates], "continuous": cont}


def _dt_text(grid: StepGrid) -> str:
    if not grid.constant_dt:
        sub = "" if grid.per_period == 1 else f", {grid.per_period} steps per period"
        return f"dt = each logged period (nominal {grid.periods.nominal:.6g} s){sub}"
    sub = "" if grid.uniform and grid.substeps[0] == 1 else f", {int(grid.substeps.max())} steps per sample"
    return f"dt = {grid.dt:g}{' (from the trace)' if grid.detected else ''}{sub}"


def _divergence_text(d: Divergence) -> str:
    if d.index == 0:
        return (f"t = {d.t:.6g} (sample 0, not the scenario's initial state): {d.where} {d.quantity} (column "
                f"{d.column}): expected {d.expected:.10g}, found {d.found:.10g}")
    return (f"t = {d.t:.6g} (sample {d.index}): {d.where} {d.quantity} (column {d.column}): expected "
            f"{d.expected:.10g}, found {d.found:.10g} (error {d.error:.3g} > tolerance {d.tolerance:.3g})")


def continuous_distance(view: ScenarioView, tr: Trace, ref: Reference, grid: StepGrid,
                        scheme: str) -> ContinuousDistance | None:
    """The trace's distance from the continuous reference and the reference map's at dt/2 (None when the
    trace does not start at t = 0 on a uniform grid, where the reference map starts)."""
    if not grid.uniform or not grid.constant_dt or abs(float(tr.t[0])) > 0 or len(ref.t) < tr.n_samples:
        return None
    found = Samples(tr.t, tr.x, tr.y, tr.theta)
    cont = Samples(ref.t, ref.x, ref.y, ref.theta)
    _, m_trace = first_divergence(view, found, cont, (), 1.0)
    args = (scheme, grid.dt / 2, 2 * int(grid.substeps[0]), tr.n_samples - 1)  # from the scenario's initial state
    half = per_view(view, ("rollout", *args), lambda: reference_rollout(view, *args))
    _, m_half = first_divergence(view, Samples(tr.t, half.x, half.y, half.theta), cont, (), 1.0)
    worst = (lambda m: max(v["ratio"] for v in m.values()))  # band 1: ratio = error / scale
    return ContinuousDistance(grid.dt, worst(m_trace), worst(m_half), get_scheme(scheme).order)


def fixed_step_check(view: ScenarioView, tr: Trace, ref: Reference, scheme: str, dt: float | None,
                     tol: CheckOptions, *, logged: bool = False) -> FixedStepResult:
    """Replay ``tr`` under the reference's and every applicable mistake's map of ``scheme`` (``logged``: on the
    trace's logged periods, :func:`.replay.logged_grid`)."""
    get_scheme(scheme)
    grid = step_grid(tr, dt, tol, logged=logged)
    path = trace_path(view, tr)
    ref_rep = replay(view, tr, path, grid, scheme, "reference", tol)
    reps = {"reference": ref_rep}
    # which mistakes can show depends on the scenario alone: decided once per scenario and process
    for name in per_view(view, "distinguishable", lambda: distinguishable(PointOracle(view), MUTATIONS)):
        if name != "reference":
            rep = replay(view, tr, path, grid, scheme, name, tol)
            if rep is not None:
                reps[name] = rep
    cands = tuple(sorted((Candidate(k, MUTATIONS[k].description, r.residual) for k, r in reps.items()),
                         key=lambda c: c.residual))
    sub, dtt = int(grid.substeps.max()), _dt_text(grid)
    steps = tr.n_samples - 1 - len(ref_rep.unchecked)
    extra = {} if grid.constant_dt else {"grid": grid, "checked": steps, "split": ref_rep.split}
    what = "steps" if grid.constant_dt else "checked intervals"
    if steps == 0:  # nothing compared: never a verdict on the equations
        verdict = (f"INCOMPLETE: no interval of the trace could be checked under {scheme} at {dtt} (every one spans "
                   f"dropped messages whose split is not determined, or follows one while the replay carries d)")
        return FixedStepResult(scheme, grid.dt, grid.detected, sub, "unchecked", None, verdict, None,
                               ref_rep.worst_ratio, cands, None, **extra)
    if ref_rep.matches:
        cont = continuous_distance(view, tr, ref, grid, scheme)
        verdict = (f"REFERENCE MAP: the trace is the reference equations stepped by {scheme} at {dtt} (all {steps} "
                   f"{what} within {tol.replay_tol:g} of scale; largest error/tolerance {ref_rep.worst_ratio:.3g})")
        return FixedStepResult(scheme, grid.dt, grid.detected, sub, "reference_map", None, verdict, None,
                               ref_rep.worst_ratio, cands, cont, **extra)
    fits = [k for k, r in reps.items() if k != "reference" and r.matches]
    if fits:
        best = min(fits, key=lambda k: reps[k].worst_ratio)
        verdict = (f"KNOWN MISTAKE {best}: the trace is {scheme} at {dtt} of the equations with this mistake: "
                   f"{MUTATIONS[best].description} (all {steps} {what} within {tol.replay_tol:g} of scale); the "
                   f"reference's map first misses at {_divergence_text(ref_rep.divergence)}")
        return FixedStepResult(scheme, grid.dt, grid.detected, sub, "known_mistake", best, verdict,
                               ref_rep.divergence, ref_rep.worst_ratio, cands, None, **extra)
    close = cands[0]
    other = next((s for s in SCHEMES if s != scheme and replay(view, tr, path, grid, s, "reference", tol).matches),
                 None)  # the right equations under another scheme: say so
    tail = "" if other is None else f"; the reference's {other} map at the same dt does (--scheme {other})"
    verdict = (f"MISMATCH: neither the reference's nor a known mistake's {scheme} map at {dtt} reproduces the "
               f"trace; first divergence from the reference's map at {_divergence_text(ref_rep.divergence)}; "
               f"closest: {close.name} (median one-step residual {close.residual:.3g}){tail}")
    return FixedStepResult(scheme, grid.dt, grid.detected, sub, "neither", None, verdict, ref_rep.divergence,
                           ref_rep.worst_ratio, cands, None, **extra)


def scheme_hint(view: ScenarioView, tr: Trace, exact_residual: float, tol: CheckOptions, *,
                logged: bool = False) -> str | None:
    """Without ``--scheme``: the reference's fixed-step map that explains the trace's steps, as a hint.

    Tried only on a uniform time grid, or on the logged periods of a robot's log (``logged``). A scheme is named
    when its replay reproduces the trace, or when its median one-step residual is below ``scheme_hint_ratio``
    times the exact flow's (CVODES).
    """
    try:
        grid = step_grid(tr, None, tol, logged=logged)
    except InputError:  # a non-uniform grid: no fixed-step hint
        return None
    path = trace_path(view, tr)
    best: tuple | None = None
    for name in SCHEMES:
        rep = replay(view, tr, path, grid, name, "reference", tol)
        key = (not rep.matches, rep.residual)
        if best is None or key < best[0]:
            best = (key, name, rep)
    _, name, rep = best
    at = f"dt = {grid.dt:g}" if grid.constant_dt else "dt = each logged period"
    if rep.matches:
        how = f"every step of the trace is the reference's {name} map at {at}"
    elif rep.residual <= tol.scheme_hint_ratio * exact_residual:
        how = (f"the trace's steps are close to the reference's {name} map at {at} (median one-step "
               f"residual {rep.residual:.3g} vs {exact_residual:.3g} for the exact flow)")
    else:
        return None
    return (f"the equations look right: {how}; the mismatch is the fixed step's. Rerun with --scheme {name} "
            f"({at} is taken from the trace)")
