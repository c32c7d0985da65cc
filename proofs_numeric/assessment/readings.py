"""Readings: where the paper's text admits more than one reading, every affected claim under each reading.

* ``edge_sum`` -- eqs. (V_dot)-(V_dot_final) sum over edges; read as ordered pairs (each edge twice, the
  reading the derivation supports) or unordered (each edge once). Per printed equation, from the
  equation checker's per-convention results.
* ``thm1_conclusion`` -- Theorem 1 prints lim sum_{(i,j) in E} e_ij = 0; the text says the agents converge
  to the desired spacing (every e_ij -> 0). The "every" reading is what the ledger checks; the printed sum
  reading is evaluated on each non-convergence witness (|sum e| on [T, 3T] by the drift rule's window).
* ``faster`` -- "converges faster" (Sec. V): which curve (E_ASP or E_f against E_s) and which settling band
  (absolute: ``SETTLING.band_dnom2`` d_nom^2; relative: ``SETTLING.band_excursion`` of the curve's
  excursion). All four on the same initial states (the built-in Fig. 1 state, the seeded draws of the
  simulation section, the campaign's witness); a slower flexible run is re-checked at tight tolerances on
  a 2x horizon.
* ``eps`` -- "E <= eps^2 d_nom^2 with eps << 1": read as eps <= 0.1 (an order of magnitude) or eps < 1, on
  the paper's own E values and on ours.
* ``d_initial``, ``join_d``, ``initial_positions`` -- the set-up's quantities the paper fixes twice or not at
  all (:mod:`proofs_numeric.assessment.setup_readings`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flexflock_ref import load_scenario, simulate
from proofs_numeric.assessment.setup_readings import SETUP_READINGS, evaluate_setup_readings
from proofs_numeric.core.rules import CONVERGENCE, DRIFT, REPLAY, SETTLING, settling_time
from proofs_numeric.core.verdict import Kind
from proofs_numeric.measures.robustness import standard_of, tightened
from proofs_numeric.measures.trace_checks import PAPER_E_F, PAPER_E_S, draw_initial

__all__ = ["READINGS", "Reading", "evaluate_readings"]


@dataclass(frozen=True)
class Reading:
    id: str
    location: str
    text: str
    options: tuple       # ((name, description), ...)
    claims: tuple


READINGS = (
    Reading("edge_sum", "eqs. (V_dot)-(V_dot_final)", "sum over (i, j) in E", (
        ("ordered", "each edge as (i, j) and (j, i): the reading the derivation of V' supports"),
        ("unordered", "each edge once")), ("eq:*",)),
    Reading("thm1_conclusion", "Theorem 1", "lim sum_{(i,j) in E} e_ij = 0", (
        ("every", "every e_ij -> 0 (the text: 'converge to ... desired inter-agent space')"),
        ("sum", "the printed sum of the e_ij -> 0")), ("thm1_convergence",)),
    Reading("faster", "Sec. V, Fig. 1(f)", "the flexible law results in a faster convergence speed", (
        ("E_asp/absolute", "settling of E_ASP (flexible) vs E_s, band 0.005 d_nom^2"),
        ("E_asp/relative", "settling of E_ASP vs E_s, band 2 % of each curve's excursion"),
        ("E_f/absolute", "settling of E_f vs E_s, band 0.005 d_nom^2"),
        ("E_f/relative", "settling of E_f vs E_s, band 2 % of each curve's excursion")), ("sim_faster_convergence",)),
    Reading("eps", "Sec. V", "E <= eps^2 d_nom^2 with eps << 1", (
        ("eps<=0.1", "eps at most an order of magnitude below 1"), ("eps<1", "eps below 1")), ("sim_E_small",)),
) + tuple(Reading(*r) for r in SETUP_READINGS)   # the set-up's quantities: d(t0), join d, initial positions


def _fold(kinds) -> str:
    ks = set(kinds)
    for k in ("FALSIFIED", "PROVED", "INCONCLUSIVE", "SUPPORTED"):
        if k in ks:
            return k
    return "none"


def _edge_sum(claims_out) -> dict:
    out = {}
    for c in claims_out:
        if c["group"] != "equations":
            continue
        by: dict = {}
        for r in c["results"]:
            conv = r["params"].get("edge_sum")
            if conv in ("ordered", "unordered"):
                by.setdefault(conv, []).append(r["verdict"])
        if len(by) == 2:
            verdicts = {k: _fold(v) for k, v in sorted(by.items())}
            out[c["id"]] = {"reading": "edge_sum", "verdicts": verdicts,
                            "depends_on_reading": len(set(verdicts.values())) > 1}
    return out


def _sum_e_verdict(w: dict) -> dict:
    """The printed sum reading on one witness: is |sum_ij e_ij| bounded away from 0 on [T, 3T]?"""
    sc = load_scenario(w["scenario_path"])
    tr = simulate(sc)
    T = sc.t_end / REPLAY.confirm_factor
    win = tr.t >= T
    s = np.abs(np.nansum(np.where(tr.active, tr.e, 0.0), axis=1))
    s_T, s_end, s_min = float(s[win][0]), float(s[-1]), float(np.min(s[win]))
    bounded = s_min >= CONVERGENCE.conv_tol and s_end >= (1 - DRIFT.decay_tol) * s_T
    return {"abs_sum_e_at_T": s_T, "abs_sum_e_at_end": s_end, "min_on_window": s_min,
            "max_abs_e_at_end": float(np.nanmax(np.abs(tr.e[-1]))), "sum_bounded_away": bool(bounded)}


def _thm1_conclusion(claims_out) -> dict:
    c = next((c for c in claims_out if c["id"] == "thm1_convergence"), None)
    if c is None:
        return {}
    every = _fold(r["verdict"] for r in c["results"])
    rows = []
    for r in c["results"]:
        for v in r["verdicts"]:
            w = v["evidence"]["witness"]
            if v["kind"] == "FALSIFIED" and w.get("scenario_path"):
                rows.append(_sum_e_verdict(w) | {"checker": v["checker"], "params": r["params"]})
    if any(x["sum_bounded_away"] for x in rows):
        s = "FALSIFIED"
    else:
        s = "INCONCLUSIVE"
    return {"thm1_convergence": {"reading": "thm1_conclusion", "verdicts": {"every": every, "sum": s},
                                 "depends_on_reading": every != s, "evidence": rows,
                                 "note": "" if s == "FALSIFIED" else "the witnesses of the 'every' reading have "
                                 "sum e -> 0 (errors of both signs cancel); no search was run under the sum reading"}}


def _settle(t, E, band: str, d_nom: float) -> float:
    width = (SETTLING.band_dnom2 * d_nom ** 2 if band == "absolute"
             else SETTLING.band_excursion * float(np.abs(E - E[-1]).max()))
    return settling_time(t, E, width)


def _times(flex_sc, tight: bool = False, horizon: float = 1.0) -> dict:
    f = simulate(tightened(flex_sc, tight, horizon))
    s = simulate(tightened(standard_of(flex_sc), tight, horizon))
    out = {}
    for curve, E in (("E_asp", f.E_asp), ("E_f", f.E)):
        for band in ("absolute", "relative"):
            out[f"{curve}/{band}"] = (_settle(f.t, np.asarray(E), band, flex_sc.d_nom),
                                      _settle(s.t, np.asarray(s.E), band, flex_sc.d_nom))
    return out


def _faster(claims_out, seed: int, k: int) -> dict:
    base = load_scenario("paper_static_asp_cubic")
    states = [("built-in", base)]
    rng = np.random.default_rng(seed + 202)   # the simulation section's draws
    for i in range(k):
        x, y, th = draw_initial(rng, 5, ((-2, 2), (0.3, 2.5)))
        states.append((f"random {i}", base.with_overrides(x=x, y=y, theta=th)))
    c = next((c for c in claims_out if c["id"] == "sim_faster_convergence"), None)
    for r in (c or {}).get("results", []):
        for v in r["verdicts"]:
            w = v["evidence"]["witness"]
            if v["kind"] == "FALSIFIED" and w.get("scenario_path") and v["checker"] == "proofs_numeric.searches.campaign":
                states.append(("campaign witness", load_scenario(w["scenario_path"])))
    names = [o[0] for o in READINGS[2].options]
    slower, ties = {n: [] for n in names}, {n: 0 for n in names}
    for label, sc in states:
        times = _times(sc)
        for n in names:
            tf, ts = times[n]
            if tf > ts:
                slower[n].append((label, sc, tf, ts))
            elif tf == ts:   # equal at the sampling resolution: neither faster
                ties[n] += 1
    verdicts, evidence = {}, {}
    for n in names:
        confirmed = None
        for label, sc, tf, ts in slower[n]:
            tf2, ts2 = _times(sc, tight=True, horizon=REPLAY.compare_factor)[n]
            if tf2 > ts2:
                confirmed = {"initial_state": label, "T_flexible": tf2, "T_standard": ts2}
                break
        if confirmed:
            verdicts[n] = Kind.FALSIFIED.value
        elif ties[n]:
            verdicts[n] = Kind.INCONCLUSIVE.value
        else:
            verdicts[n] = Kind.SUPPORTED.value
        evidence[n] = {"n_states": len(states), "n_slower": len(slower[n]), "n_ties_at_sampling_resolution": ties[n],
                       "sample_spacing": float(base.t_end / (base.samples - 1)), "witness": confirmed}
    return {"sim_faster_convergence": {"reading": "faster", "verdicts": verdicts, "evidence": evidence,
                                       "depends_on_reading": len(set(verdicts.values())) > 1}}


def _eps(claims_out) -> dict:
    c = next((c for c in claims_out if c["id"] == "sim_E_small"), None)
    det = {}
    for r in (c or {}).get("results", []):
        for v in r["verdicts"]:
            det |= v["evidence"]["details"]
    values = {"paper_eps_f": math.sqrt(PAPER_E_F) / 2.0, "paper_eps_s": math.sqrt(PAPER_E_S) / 2.0}
    values |= {k: det[k] for k in ("ours_eps_f", "ours_eps_s") if k in det}
    verdicts = {}
    worst = max(values.values())
    verdicts["eps<=0.1"] = Kind.FALSIFIED.value if worst > 0.1 else Kind.SUPPORTED.value
    verdicts["eps<1"] = Kind.FALSIFIED.value if worst >= 1.0 else Kind.SUPPORTED.value
    return {"sim_E_small": {"reading": "eps", "verdicts": verdicts, "evidence": values,
                            "depends_on_reading": len(set(verdicts.values())) > 1}}


def evaluate_readings(claims_out, *, seed: int = 0, section_sims: int = 4,
                      setup_runs: dict | None = None) -> tuple[list, dict]:
    """(the readings for the ledger, claim id -> its per-reading verdicts). A claim several readings bear on keeps
    one entry in the second (a reading-dependent one first: the claim-level note names it); the first lists all.
    ``setup_runs``: :func:`proofs_numeric.assessment.setup_readings.setup_runs`, simulated ahead (else here)."""
    per_claim = {}
    per_claim |= _edge_sum(claims_out)
    per_claim |= _thm1_conclusion(claims_out)
    per_claim |= _faster(claims_out, seed, section_sims)
    per_claim |= _eps(claims_out)
    entries = list(per_claim.items())
    for cid, es in evaluate_setup_readings(claims_out, setup_runs).items():
        for e in es:
            entries.append((cid, e))
            if cid not in per_claim or (e["depends_on_reading"] and not per_claim[cid]["depends_on_reading"]):
                per_claim[cid] = e
    listed = []
    for rd in READINGS:
        affected = {cid: v for cid, v in entries if v["reading"] == rd.id}
        listed.append({"id": rd.id, "location": rd.location, "text": rd.text,
                       "options": [{"name": n, "description": d} for n, d in rd.options],
                       "claims": affected,
                       "n_reading_dependent": sum(v["depends_on_reading"] for v in affected.values())})
    return listed, per_claim
