"""The repaired claims' campaign witnesses, re-checked by the thresholds' decider and shrunk (:mod:`.shrink`).

A campaign witness of ``repair_thm1_feasible`` or ``repair_thm2_rational_feasible`` was confirmed by the
campaigns' drift rule on [T, 3 T] (``proofs_numeric.core.rules``). Here it is first re-checked by the stronger rule
the thresholds use -- a replay at tight tolerances on [0, 30 T] and the decay bound on max|e|
(:func:`.trapped_runs.confirm_trapped`) -- and, when that rule calls it trapped, shrunk with that same rule deciding
every step. A witness the trap rule does not confirm is reported as such (not shrunk): it rests on the drift rule
alone.
"""
from __future__ import annotations

import tempfile
from pathlib import Path

from flexflock_ref import load_scenario
from proofs_numeric.core.profiles import RunProfile
from proofs_numeric.core.rules import TRAP
from proofs_numeric.model.claims import CLAIMS
from proofs_numeric.searches.shrink import ShrinkOptions, shrink_witness
from proofs_numeric.searches.threshold_witness import admissible
from proofs_numeric.searches.trapped_runs import confirm_trapped

__all__ = ["REPAIRED", "shrink_repair_witnesses"]

#: the repaired convergence claims whose witnesses are shrunk
REPAIRED = ("repair_thm1_feasible", "repair_thm2_rational_feasible")


def _witnesses(claims_out: list, cid: str) -> list:
    c = next((c for c in claims_out if c["id"] == cid), None)
    out = []
    for r in (c or {}).get("results", []):
        for v in r.get("verdicts", []):
            w = (v.get("evidence") or {}).get("witness") or {}
            if v.get("kind") == "FALSIFIED" and isinstance(w.get("scenario_toml"), str):
                out.append(w["scenario_toml"])
    return out


def _scenario_of(toml: str):
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "witness.toml"
        p.write_text(toml)
        return load_scenario(p)


#: each repair witness: the original's check by the trap rule, then at most 3 shrinking checks
REPAIR_SHRINK = ShrinkOptions(max_checks=3)


def shrink_repair_witnesses(claims_out: list, prof: RunProfile, settings: ShrinkOptions = REPAIR_SHRINK,
                            rule=TRAP) -> list:
    """One entry per repaired claim's first witness: {claim, n, trap_rule_check, shrunk (or None), reason};
    the horizons are ``prof``'s."""
    out = []
    for cid in REPAIRED:
        tomls = _witnesses(claims_out, cid)
        if not tomls:
            continue
        saved = _scenario_of(tomls[0])
        T = prof.campaigns.horizon(CLAIMS[cid].search.profile_family).t_end
        # the saved file holds the tight tolerances; the decider tightens the screening ones itself
        base = saved.with_overrides(rtol=saved.rtol * rule.tight_factor, atol=saved.atol * rule.tight_factor)

        def check(w, base=base, T=T):
            sc = base.with_overrides(lam=float(w["lam"]), x=list(w["x"]), y=list(w["y"]), theta=list(w["theta"]))
            bad = admissible(sc)
            return bad if bad is not None else confirm_trapped(sc, T, rule)

        w0 = {"x": list(base.x), "y": list(base.y), "theta": list(base.theta), "lam": float(base.lam)}
        first = check(w0)
        entry = {"claim": cid, "n": base.n, "graph": base.graph, "potential": base.potential, "horizon": T,
                 "trap_rule_check": first.to_dict(), "shrunk": None, "reason": ""}
        if first.status != "trapped":
            entry["reason"] = (f"the trap rule calls the campaign witness {first.status!r} on [T, 30 T]: it rests on "
                               "the campaigns' drift rule only; not shrunk")
        else:
            entry["shrunk"] = shrink_witness(w0, check, settings=settings).to_dict()
        entry["checks"] = 1 + (entry["shrunk"] or {}).get("checks", 0)
        out.append(entry)
    return out
