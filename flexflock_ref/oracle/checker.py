"""Compare another implementation's trace with the reference, find the first divergence, diagnose it.

Three independent parts, reported separately:

1. **Comparison.** The scenario is re-simulated by the reference at the trace's sample times (tight
   integrator tolerances) and every sample is compared: quantity q of the trace passes when

       |found - expected| <= S_q (atol + rtol)                     (positions, headings, d)

   with the scale S_q = L (positions; L = max(d_nom, largest initial pairwise distance)), pi (headings,
   compared modulo 2 pi) and d_nom (d). The first sample with a failing quantity is the first
   divergence; the worst quantity there (largest error / tolerance) is reported.
2. **Diagnosis** (local, so it does not suffer from accumulated divergence): from the trace's own
   state at sample k the closed loop is integrated over one sample interval, under the reference
   equations and under each candidate mistake of :data:`flexflock_ref.oracle.pointoracle.MUTATIONS`, and
   the landing point is compared with the trace's sample k+1 (relative to the step length). The
   candidate with the smallest median residual is named when it fits far better than the reference
   equations do. Without d columns, each candidate carries its own d from one interval to the next
   (starting from the scenario's d0).
3. **Invariants** of the trace itself (mu bounds, s bounds, d rates, switching vs r, unicycle
   kinematics), which hold for any correct implementation whatever its accuracy.
"""
from __future__ import annotations

from dataclasses import replace

from .compare import Reference, compare, first_divergence, reference_at, wrap_angle
from .diagnosis import DETAILS, diagnose, one_step
from .fixedstep import fixed_step_check, scheme_hint
from .invariants import INVARIANTS, invariants
from .pointoracle import ScenarioView
from .report import (
    DEFAULT_TOLERANCES,
    REPORT_FORMAT,
    REPORT_VERSION,
    Candidate,
    CheckOptions,
    CheckReport,
    Diagnosis,
    Divergence,
    Invariant,
)
from .trace import Trace
from .view import per_view

__all__ = ["DETAILS", "INVARIANTS", "REPORT_FORMAT", "REPORT_VERSION", "Candidate", "CheckOptions",
           "CheckReport", "Diagnosis", "Divergence", "Invariant", "Reference", "check", "compare", "diagnose",
           "first_divergence", "invariants", "one_step", "reference_at", "wrap_angle"]


def check(view: ScenarioView, tr: Trace, tol: CheckOptions = DEFAULT_TOLERANCES, scheme: str | None = None,
          dt: float | None = None, *, logged: bool = False, source_info=None) -> CheckReport:
    """Compare, diagnose (only when the comparison fails) and check the invariants.

    With ``scheme`` the trace is also replayed under the fixed-step maps (:mod:`.fixedstep`), whose
    outcome is the verdict; the continuous comparison is then reported for information. ``logged``: the
    replay steps on the trace's logged periods (a robot's log, e.g. a bag). ``source_info``: what the trace's
    reader adds to the report (a :class:`.bag.BagTrace`: topics, types, periods).
    """
    notes = []
    # traces logged at the same times (one scenario, one logging rate) share one reference run
    ref = per_view(view, ("reference", tr.t.tobytes(), tol.ref_rtol, tol.ref_atol),
                   lambda: reference_at(view, tr.t, tol))
    compared = min(len(ref.t), tr.n_samples)  # the reference may stop early (failed / stopped run)
    if compared < tr.n_samples:
        why = f"{ref.status}: {ref.message}" if ref.message else ref.status
        notes.append(f"the reference run ended early ({why}); the trace's samples {compared} to "
                     f"{tr.n_samples - 1} (t = {float(tr.t[compared]):g} to {float(tr.t[-1]):g}) were not compared")
    first, maxes = compare(view, tr, ref, tol)
    fs = diag = None
    if scheme is not None:
        fs = fixed_step_check(view, tr, ref, scheme, dt, tol, logged=logged)
        notes.append(f"under --scheme the verdict is the fixed-step replay's; the comparison with the continuous "
                     f"reference (rtol {tol.rtol:g}, atol {tol.atol:g}) is for information")
    elif first is not None:
        diag = _with_scheme_hint(view, tr, diagnose(view, tr, ref, tol), tol, logged)
    return CheckReport(tr.source, view.name, view.n, tr.n_samples, (float(tr.t[0]), float(tr.t[-1])),
                       first is None, tol, first, maxes, diag, invariants(view, tr, ref, tol),
                       ref.status, tuple(notes), fs, compared=compared, reference_message=ref.message,
                       t_compared=float(tr.t[compared - 1]) if compared else None, source_info=source_info)


def _with_scheme_hint(view: ScenarioView, tr: Trace, diag: Diagnosis, tol: CheckOptions,
                      logged: bool = False) -> Diagnosis:
    """When no mistake explains the trace, try the reference's fixed-step maps (see :func:`.fixedstep.scheme_hint`)."""
    if diag.best not in ("none", "reference"):
        return diag
    exact = {c.name: c.residual for c in diag.candidates}.get("reference")
    if exact is None:
        return diag
    hint = scheme_hint(view, tr, exact, tol, logged=logged)
    if hint is None:
        return diag
    if diag.best == "reference":
        return replace(diag, details=(*diag.details, hint))
    return replace(diag, best="reference", message=hint, details=(diag.message, *diag.details))
