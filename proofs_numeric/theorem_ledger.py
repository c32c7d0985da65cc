"""The theorem-level sections of the ledger, computed from its claim results.

:func:`theorem_sections` adds to a ledger: ``theorems`` (Theorem 1, Theorem 2, Lemma 1 as trees with step
verdicts and the statement's verdict), a ``claim_verdict`` (verdict, tier, counts, attribution) on every
claim, ``tier_counts``, ``readings``, ``implicit_hypotheses`` and ``root_causes``.
"""
from __future__ import annotations

import math

from .assessment import assess
from .claims import REPAIRS_OF
from .implicit import implicit_hypotheses
from .readings import evaluate_readings
from .root_causes import barrier_limits, critical_points, feasibility_cause, join_cause

__all__ = ["root_cause_section", "theorem_sections"]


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
            "log_barrier_critical_points": crit}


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
        out.append({"repair": rid, "theorem": thm, "repairs": target, "change": change, "statement": c["statement"],
                    "hypotheses": c["hypotheses"], "verdict": verdict, "evidence": evidence,
                    "followed_by": nxt if verdict == "FALSIFIED" else None})
    return out


def theorem_sections(claims_out: list, *, seed: int = 0, section_sims: int = 4) -> dict:
    implicit = [h.to_dict() for h in implicit_hypotheses()]
    causes = root_cause_section()
    readings, per_claim_readings = evaluate_readings(claims_out, seed=seed, section_sims=section_sims)
    out = assess(claims_out, implicit, causes["barrier_limits"], per_claim_readings)
    return {"theorems": out["theorems"], "claim_verdicts": out["claim_verdicts"], "tier_counts": out["tier_counts"],
            "readings": readings, "implicit_hypotheses": implicit, "root_causes": causes}


def add_repairs(ledger: dict) -> None:
    """The repairs section, once every claim carries its claim_verdict."""
    ledger["repairs"] = repair_section(ledger["claims"])
