"""The theorem-level sections of the ledger, computed from its claim results.

:func:`theorem_sections` adds to a ledger: ``theorems`` (Theorem 1, Theorem 2, Lemma 1 as trees with step
verdicts and the statement's verdict), a ``claim_verdict`` (verdict, tier, counts, attribution) on every
claim, ``tier_counts``, ``readings``, ``implicit_hypotheses`` and ``root_causes``.
"""
from __future__ import annotations

import math

from proofs_numeric.assessment.assessment import assess
from proofs_numeric.assessment.readings import evaluate_readings
from proofs_numeric.equilibria.root_causes import (
    barrier_limits,
    critical_points,
    feasibility_cause,
    join_cause,
)
from proofs_numeric.model.claims import REPAIRS_OF
from proofs_numeric.proofs.critical_certificate import critical_point_certificate
from proofs_numeric.proofs.implicit import implicit_hypotheses

__all__ = ["critical_point_summary", "falsification_power", "root_cause_section", "root_cause_steps",
           "theorem_sections"]


def root_cause_section(d_nom: float = 2.0, r: float = 10.0, join_margin: float = 0.001) -> dict:
    """The closed-form root causes with their numbers (paper's d_nom and r; the scenarios' join margin)."""
    crit = []
    for lam in (1.0, math.log(r / d_nom)):
        for bound, D in (("lower", d_nom * math.exp(-lam)), ("upper", d_nom * math.exp(lam) * (1 - 1e-12))):
            cp = critical_points(D, r)
            crit.append({"lambda": lam, "s_bound": bound, **cp.to_dict()})
    return {"feasibility": [feasibility_cause(n, 0.5 * feasibility_cause(n, 0.0, d_nom)["lambda_star"], d_nom)
                            for n in (4, 5)],
            "join_potential": join_cause(r, join_margin, d_nom),
            "barrier_limits": barrier_limits(),
            "log_barrier_critical_points": crit,
            "critical_point_certificates": [critical_point_summary(pot, r=r, d_nom=d_nom)
                                            for pot in ("log_barrier", "rational_barrier")]}


def critical_point_summary(potential: str, r: float = 10.0, d_nom: float = 2.0) -> dict:
    """The critical-point certificate over the whole admissible D* range (the repaired potential proves it,
    the log barrier is refuted with its certified spurious critical points)."""
    cert = critical_point_certificate(potential, r=r, d_nom=d_nom)
    res = cert["result"]
    return {"potential": potential, "status": res.status.value, "summary": res.summary(), "domain": cert["domain"],
            "witness": dict(res.witness), "R": cert["R"], "spurious_critical_points": cert["spurious"],
            "argument": res.argument}


def repair_section(claims_out: list) -> list:
    """Each repaired claim: what it repairs, its verdict from the same campaigns, and what follows it."""
    by_id = {c["id"]: c for c in claims_out}
    order = list(REPAIRS_OF)
    out = []
    for i, rid in enumerate(order):
        c = by_id.get(rid)
        if c is None:
            continue
        thm, target, change = REPAIRS_OF[rid]
        cv = c.get("claim_verdict", {})
        verdict = cv.get("verdict") or next((r["verdict"] for r in c["results"]), "INCONCLUSIVE")
        nxt = next((r for r in order[i + 1:] if REPAIRS_OF[r][:2] == (thm, target)), None)
        evidence = [{"params": r["params"], "verdict": r["verdict"], "summary": r["summary"],
                     "samples": sum(v["evidence"]["samples"] for v in r["verdicts"]),
                     "witness": next((v["evidence"]["witness"].get("scenario_path") for v in r["verdicts"]
                                      if v["evidence"]["witness"]), None)} for r in c["results"]]
        entry = {"repair": rid, "theorem": thm, "repairs": target, "change": change, "statement": c["statement"],
                 "hypotheses": c["hypotheses"], "verdict": verdict, "evidence": evidence,
                 "followed_by": nxt if verdict == "FALSIFIED" else None}
        if verdict == "FALSIFIED":
            stats = next((v["evidence"]["details"].get("statistics") for r in c["results"] for v in r["verdicts"]
                          if v["evidence"]["details"].get("statistics")), None)
            if stats:
                entry["falsification_power"] = falsification_power(stats)
        out.append(entry)
    return out


#: where uniform random's per-simulation hit rate is below this, the optimiser should need >= POWER_GOAL x
#: fewer simulations to its first confirmed witness (issue 12, item 6)
POWER_HIT_RATE, POWER_GOAL = 0.05, 10.0
#: the goal is judged only on at least this many seeds per method (the full profile's power study; the quick
#: profile runs each search K = 3 times for the verdict, too few for a median)
POWER_MIN_K = 10


def _median_with_misses(sims: list, budget: int) -> float:
    """Median simulations to the first confirmed witness over K seeds, a seed without one counted as
    +inf (beyond the budget): finite only when at least half of the seeds found a witness."""
    vals = sorted(math.inf if s is None else float(s) for s in sims)
    k = len(vals)
    if not k:
        return math.inf
    return vals[k // 2] if k % 2 else 0.5 * (vals[k // 2 - 1] + vals[k // 2])


def falsification_power(stats: dict) -> dict:
    """Per method: K, seeds with a confirmed witness, median simulations to it (over the seeds that found one,
    and over all seeds with misses counted as beyond the budget), simulations spent and confirmed witnesses per
    simulation (each search stops at its first witness, so for random this is the geometric estimate of its
    hit rate). Per optimiser against random: the ratio of the medians -- exact when both are finite, a lower
    bound budget / median(optimiser) when random's is beyond the budget -- and the geometric estimate
    ln 2 / hit rate of random's median; the 10x goal applies when random's hit rate is below 5 % and is met
    only when the ratio (or its lower bound) reaches 10."""
    out = {}
    for meth, st in stats.items():
        med_all = _median_with_misses(st["sims_to_falsify"], st["budget"])
        out[meth] = {"K": st["K"], "falsified": st["falsified"], "budget": st["budget"], "sims": st["sims"],
                     "median_sims_to_witness_among_hits": st["median_sims_to_falsify"],
                     "median_sims_to_witness": med_all if math.isfinite(med_all) else f"> {st['budget']}",
                     "hits_per_simulation": st["falsified"] / st["sims"] if st["sims"] else 0.0}
    summary = {"methods": out}
    rnd = out.get("random")
    if rnd is None:
        return summary
    rate = rnd["hits_per_simulation"]
    applies = rate < POWER_HIT_RATE
    est = math.log(2) / rate if rate > 0 else math.inf
    k_min = min(st["K"] for st in out.values())
    judged = k_min >= POWER_MIN_K
    summary.update({"random_hit_rate": rate, "random_median_geometric_estimate": est if math.isfinite(est) else None,
                    "goal_applies": applies, "goal_judged": judged,
                    "goal": f">= {POWER_GOAL:g}x fewer simulations than random when random's hit rate < "
                            f"{POWER_HIT_RATE:g}"})
    if not judged:
        summary["goal_not_judged_because"] = (f"K = {k_min} seeds per method, fewer than the {POWER_MIN_K} a median "
                                              "needs (the power study runs in the full profile)")
    per = {}
    for opt in (m for m in out if m != "random"):
        a = out[opt]["median_sims_to_witness"]
        b = rnd["median_sims_to_witness"]
        a = a if isinstance(a, float) else math.inf
        b = b if isinstance(b, float) else math.inf
        ratio, kind = _ratio(a, b, rnd["budget"])
        per[opt] = {"ratio_random_over_optimiser": ratio, "ratio_kind": kind,
                    "ratio_vs_geometric_estimate": (est / a) if math.isfinite(a) and math.isfinite(est) else None,
                    "goal_met": None if not (applies and judged) else bool(ratio is not None and ratio >= POWER_GOAL)}
    summary["optimisers"] = per
    return summary


def _ratio(opt: float, rnd: float, budget: int) -> tuple:
    """(median(random) / median(optimiser), "exact"), or the lower bound budget / median(optimiser) when random's
    median is beyond the budget, or (None, why) when the optimiser's is."""
    if math.isfinite(opt) and math.isfinite(rnd):
        return (rnd / opt if opt > 0 else None), "exact"
    if math.isfinite(opt):
        return budget / opt, "lower bound (random's median beyond the budget)"
    return None, "optimiser's median beyond the budget"


#: which failing implicit hypothesis each closed-form root cause is about, per theorem (None: any): the
#: feasibility threshold and the log barrier's spurious critical points at saturated D* are why d drifts
#: (d_bounded); the barrier's limit at mu -> r is why a join's potential is infinite (join_potential_finite).
#: Domain knowledge, like the claim registry; which steps it names comes from the ledger's verdicts.
ROOT_CAUSE_HYPOTHESES = {
    "feasibility": ((None, "d_bounded"),),
    "log_barrier_critical_points": (("theorem2", "d_bounded"),),
    "critical_point_certificates": (("theorem2", "d_bounded"),),
    "join_potential": (("theorem2", "join_potential_finite"),),
    "barrier_limits": (("theorem2", "join_potential_finite"),),
}


def root_cause_steps(theorems: list, causes: dict) -> dict:
    """cause -> the invalid proof steps it explains, [{"step": "theorem:Tk", "hypothesis": id}, ...]: the steps
    whose verdict is "invalid" and whose implicit hypotheses include one the cause is about."""
    out = {}
    for cause in causes:
        hits = []
        for thm, hyp in ROOT_CAUSE_HYPOTHESES.get(cause, ()):
            for t in theorems:
                if thm is not None and t["id"] != thm:
                    continue
                hits += [{"step": f"{t['id']}:{s['step']}", "hypothesis": hyp} for s in t["steps"]
                         if s["verdict"] == "invalid" and hyp in s.get("implicit", [])]
        out[cause] = hits
    return out


def verdict_free_sections() -> dict:
    """The parts of :func:`theorem_sections` that depend on no verdict (sympy work and the set-up readings'
    simulations): the implicit hypotheses, the root causes and the runs of the set-up readings, computed
    ahead (a ledger run does it while its campaigns run)."""
    from proofs_numeric.assessment.setup_readings import setup_runs
    return {"implicit": [h.to_dict() for h in implicit_hypotheses()], "causes": root_cause_section(),
            "setup_runs": setup_runs()}


def theorem_sections(claims_out: list, *, seed: int = 0, section_sims: int = 4, ahead: dict | None = None) -> dict:
    """The theorem-level sections of the ledger; ``ahead``: :func:`verdict_free_sections` computed earlier."""
    ahead = ahead or verdict_free_sections()
    implicit, causes = ahead["implicit"], ahead["causes"]
    readings, per_claim_readings = evaluate_readings(claims_out, seed=seed, section_sims=section_sims,
                                                     setup_runs=ahead.get("setup_runs"))
    out = assess(claims_out, implicit, causes["barrier_limits"], per_claim_readings)
    return {"theorems": out["theorems"], "claim_verdicts": out["claim_verdicts"], "tier_counts": out["tier_counts"],
            "tier_counts_by_origin": out["tier_counts_by_origin"],
            "readings": readings, "implicit_hypotheses": implicit, "root_causes": causes,
            "root_cause_steps": root_cause_steps(out["theorems"], causes)}


def add_repairs(ledger: dict) -> None:
    """The repairs section, once every claim carries its claim_verdict."""
    ledger["repairs"] = repair_section(ledger["claims"])
