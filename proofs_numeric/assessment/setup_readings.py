"""Readings of the set-up: quantities the paper fixes differently in two places or leaves unspecified.

* ``d_initial`` -- d_ij(t0): eq. (d_dot) prints d_ij(t0) = d_nom (s = 1, D* = d_nom); the Fig. 1 caption says
  d_ij(t0) = 0 (s = e^(-lambda tanh(d_nom/2)), D* well below d_nom). Evaluated on the paper's two figure
  scenarios (Fig. 1 static ASP, Fig. 2 switching) under both values: the claims those runs decide
  (``sim_faster_convergence`` on Fig. 1's initial state; ``sim_switching_safe`` and ``sim_switching_converges``
  on Fig. 2's).
* ``join_d`` -- the d of an edge that joins at t_k > t0: not stated; eq. (d_dot)'s "d_ij(t0) = d_nom" read at
  the join time, or the caption's 0. Evaluated on the Fig. 2 scenario (joins happen there): the size of the
  V jump at the joins (``thm2_V_nonincreasing_across``) and the switching claims.
* ``initial_positions`` -- neither figure prints its initial positions. The claims of Sec. V are read either for
  the built-in state (positions read off the figure's description, seeded) or for any initial state the
  theorem's hypotheses allow; under the second reading the campaigns' witnesses of the theorem at the same
  settings (N = 5, lambda = 1, log barrier, radius graph) decide ``sim_switching_converges`` (no new run).

A claim is reading-dependent when its verdict differs between the options.
"""
from __future__ import annotations

import numpy as np

from flexflock_ref import load_scenario, simulate
from proofs_numeric.core.rules import CONVERGENCE, REPLAY, SETTLING, settling_time
from proofs_numeric.core.verdict import Kind
from proofs_numeric.measures.invariants import check_trace
from proofs_numeric.measures.robustness import standard_of, tightened
from proofs_numeric.measures.trace_checks import confirm

__all__ = ["SETUP_READINGS", "evaluate_setup_readings", "setup_runs"]

#: (id, location, text, options, claims) in the layout of proofs_numeric.assessment.readings.Reading
SETUP_READINGS = (
    ("d_initial", "eq. (d_dot) vs Fig. 1 caption", "d_ij(t0) = d_nom (eq. d_dot) / d_ij(t0) = 0 (Fig. 1 caption)",
     (("d_nom", "d_ij(t0) = d_nom: s = 1, D* = d_nom at the start (eq. d_dot)"),
      ("0", "d_ij(t0) = 0: D* = d_nom e^(-lambda tanh(d_nom/2)) at the start (Fig. 1 caption)")),
     ("sim_faster_convergence", "sim_switching_safe", "sim_switching_converges")),
    ("join_d", "Sec. IV (not stated)", "the d of an edge that joins at t_k > t0",
     (("d_nom", "eq. (d_dot)'s initial value read at the join time"), ("0", "the Fig. 1 caption's value")),
     ("thm2_V_nonincreasing_across", "sim_switching_safe", "sim_switching_converges")),
    ("initial_positions", "Figs. 1-2 (not printed)", "the initial positions of the simulations",
     (("built-in", "the built-in seeded state standing in for the figure's"),
      ("any", "every initial state the theorem's hypotheses allow (the campaigns' witnesses at the same settings)")),
     ("sim_switching_converges",)),
)


def _band(flex) -> float:
    return SETTLING.band_dnom2 * flex.d_nom ** 2


def _settle(flex, tight: bool) -> tuple[float, float, float]:
    f = tightened(flex, tight, REPLAY.compare_factor if tight else 1.0)
    tf, ts = simulate(f), simulate(standard_of(f))
    return (settling_time(tf.t, np.asarray(tf.E_asp), _band(flex)), settling_time(ts.t, np.asarray(ts.E), _band(flex)),
            float(tf.E[-1]))


def _faster(d0: float) -> dict:
    """Fig. 1's built-in state with d(t0) = d0: does E_ASP settle before E_s? A slower flexible run is re-run at
    tight tolerances on the longer horizon before it counts (as in the ``faster`` reading)."""
    flex = load_scenario("paper_static_asp_cubic").with_overrides(d=d0)
    t_f, t_s, e_f = _settle(flex, False)
    kind, tight = Kind.SUPPORTED, None
    if t_f >= t_s:
        t_f2, t_s2, _ = _settle(flex, True)
        tight = {"T_settle_flexible_E_asp": t_f2, "T_settle_standard_E_s": t_s2}
        kind = Kind.FALSIFIED if t_f2 >= t_s2 else Kind.INCONCLUSIVE
    return {"verdict": kind.value, "T_settle_flexible_E_asp": t_f, "T_settle_standard_E_s": t_s, "tight_replay": tight,
            "E_f_end": e_f, "band": _band(flex),
            "rule": "settling of E_ASP (flexible) before E_s (standard), band 0.005 d_nom^2 (built-in Fig. 1 state)"}


def _switching(d0: float, join_d) -> dict:
    """Fig. 2's built-in state with d(t0) = d0 and joins at d = join_d. Not converged at t_end: confirmed by the
    simulation section's rule (3x horizon, tight tolerances, drift)."""
    sc = load_scenario("paper_switching_asp_cubic").with_overrides(d=d0, join_d=join_d)
    tr = simulate(sc)
    res = check_trace(tr, sc)
    safe = bool(res["mu_in_range"].holds and res["no_edge_lost"].holds)
    e_end = float(np.nanmax(np.abs(np.where(tr.active[-1], tr.e[-1], np.nan))))
    complete = bool(tr.active[-1].all() and tr.active.shape[1] == sc.n * (sc.n - 1) // 2)
    jumps = [ev.V_after - ev.V_before for ev in tr.events if ev.kind == "join"]
    conv = Kind.SUPPORTED.value if (e_end < CONVERGENCE.conv_tol and complete) else None
    if conv is None:
        conv = Kind.FALSIFIED.value if confirm(sc, "converged")[0] else Kind.INCONCLUSIVE.value
    return {"safe": Kind.SUPPORTED.value if safe else Kind.FALSIFIED.value, "converges": conv,
            "V_across": (Kind.FALSIFIED.value if any(j > 0 for j in jumps) else Kind.SUPPORTED.value),
            "max_abs_e_end": e_end, "final_graph_complete": complete, "joins": len(jumps),
            "V_jumps_at_joins": [float(j) for j in jumps], "t_end": float(tr.t[-1]),
            "note": "the built-in Fig. 2 state; a run not converged at t_end is FALSIFIED only when the drift rule "
                    "confirms it on the 3x horizon at tight tolerances (trace_checks.confirm)"}


def _entry(reading: str, verdicts: dict, evidence) -> dict:
    return {"reading": reading, "verdicts": verdicts, "evidence": evidence,
            "depends_on_reading": len(set(verdicts.values())) > 1}


def _witness_verdict(claims_out, cid: str, **match) -> tuple[str, list]:
    c = next((c for c in claims_out if c["id"] == cid), None)
    hits = []
    for r in (c or {}).get("results", []):
        if r["verdict"] == "FALSIFIED" and all(str(r["params"].get(k)) == str(v) for k, v in match.items()):
            hits.append(r["params"])
    return (Kind.FALSIFIED.value if hits else Kind.INCONCLUSIVE.value), hits


def setup_runs() -> dict:
    """The simulations the set-up readings need (no verdict needed: a ledger run does them while its campaigns
    run, :func:`proofs_numeric.assessment.theorem_ledger.verdict_free_sections`)."""
    return {"faster": {opt: _faster(d0) for opt, d0 in (("d_nom", 2.0), ("0", 0.0))},
            "switching": {"d_nom/d_nom": _switching(2.0, "d_nom"), "0/d_nom": _switching(0.0, "d_nom"),
                          "d_nom/0": _switching(2.0, 0.0)}}


def evaluate_setup_readings(claims_out, runs: dict | None = None) -> dict:
    """claim id -> per-reading entries (several readings can bear on one claim: a list per claim)."""
    runs = runs or setup_runs()
    out: dict = {}
    fast = runs["faster"]
    out.setdefault("sim_faster_convergence", []).append(
        _entry("d_initial", {k: v["verdict"] for k, v in fast.items()}, fast))
    sw = runs["switching"]
    runs = {("d_nom", "d_nom"): sw["d_nom/d_nom"], ("0", "d_nom"): sw["0/d_nom"], ("d_nom", "0"): sw["d_nom/0"]}
    d0 = {"d_nom": runs[("d_nom", "d_nom")], "0": runs[("0", "d_nom")]}
    jd = {"d_nom": runs[("d_nom", "d_nom")], "0": runs[("d_nom", "0")]}
    for cid, key in (("sim_switching_safe", "safe"), ("sim_switching_converges", "converges")):
        out.setdefault(cid, []).append(_entry("d_initial", {k: v[key] for k, v in d0.items()}, d0))
        out.setdefault(cid, []).append(_entry("join_d", {k: v[key] for k, v in jd.items()}, jd))
    out.setdefault("thm2_V_nonincreasing_across", []).append(
        _entry("join_d", {k: v["V_across"] for k, v in jd.items()}, jd))
    anyv, hits = _witness_verdict(claims_out, "thm2_convergence", n=5, potential="log_barrier", **{"lambda": 1.0})
    out.setdefault("sim_switching_converges", []).append(
        _entry("initial_positions", {"built-in": d0["d_nom"]["converges"], "any": anyv},
               {"built_in_run": d0["d_nom"], "witnesses_at_same_settings": hits}))
    return out
