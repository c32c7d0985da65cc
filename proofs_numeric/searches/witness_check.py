"""Campaign witnesses: shrink the first violation, replay it at tight tolerances, build its record.

Per claim, the first accepted violation (lowest task id) becomes the witness: it is shrunk (fewer agents,
then rounded numbers, each step kept only while the claim still fails and the hypotheses still hold),
replayed at ``tight_factor`` x tighter tolerances (and, for convergence claims, confirmed non-convergent by
the drift rule on the longer horizon at those tolerances), and saved through the one witness writer
(:mod:`proofs_numeric.core.witnesses`).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

from flexflock_ref import Scenario, scenario_to_toml
from proofs_numeric.core.profiles import CampaignProfile
from proofs_numeric.core.rules import RULES, Rules
from proofs_numeric.core.search_space import Invalid, SearchSpace
from proofs_numeric.core.witnesses import write_witness as _write
from proofs_numeric.equilibria.feasibility import REFERENCES, error_lower_bound
from proofs_numeric.measures.robustness import run_claim, standard_of
from proofs_numeric.model.claims import Claim, claim_named
from proofs_numeric.searches.campaign_tasks import violation_confirmed

__all__ = ["WitnessJob", "WitnessRecord", "save_witness", "shrink", "verify_witness", "witness_dict"]


@dataclass(frozen=True)
class WitnessJob:
    """Shrink and re-check one claim's first violation (on a worker: it carries its profile and rules)."""

    claim_id: str
    profile_name: str            #: recorded with the witness; the search space comes from ``campaigns``
    u: list
    task_id: int
    method: str
    rep: int
    spawn_key: tuple
    campaign_seed: int
    shrink_sims: int
    campaigns: CampaignProfile
    rules: Rules = RULES


@dataclass(frozen=True)
class WitnessRecord:
    """A checked counterexample (``status`` "verified") or why it is not one."""

    claim_id: str
    status: str                 # "verified" | "not_reproduced"
    robustness: float
    robustness_tight: float | None
    values: dict
    confirmation: dict
    scenario: dict              # Scenario.to_dict() of the saved scenario
    scenario_toml: str
    extra_tomls: dict
    shrink_log: tuple
    job: WitnessJob
    check: str
    n_sims: int


def _arrays_without(sc: Scenario, i: int):
    keep = [k for k in range(sc.n) if k != i]
    return ([sc.x[k] for k in keep], [sc.y[k] for k in keep], [sc.theta[k] for k in keep])


def _fails(claim: Claim, space: SearchSpace, sc, tight: bool = False, rules: Rules = RULES):
    """(failing?, measurement, confirmation details, sims) at ``sc`` (Invalid -> not failing)."""
    if isinstance(sc, Invalid):
        return False, None, {"invalid": sc.reason}, 0
    m = run_claim(claim, sc, tight=tight, rules=rules)
    if not m.violated:
        return False, m, {}, 1
    ok, det, n = violation_confirmed(claim, sc, tight=tight, rules=rules)
    return ok, m, det, 1 + n


def shrink(claim: Claim, space: SearchSpace, sc: Scenario, max_sims: int,
           rules: Rules = RULES) -> tuple[Scenario, list, int]:
    """Fewer agents, then rounder numbers, keeping the claim failing; returns (scenario, log, sims)."""
    log, sims = [], 0
    changed = True
    while changed and sc.n > space.min_n and sims < max_sims:
        changed = False
        for i in range(sc.n):
            if sims >= max_sims:
                break
            x, y, th = _arrays_without(sc, i)
            cand = space.build(sc.field, x, y, th, sc.lam)
            ok, _m, _d, n = _fails(claim, space, cand, rules=rules)
            sims += n
            if ok:
                log.append(f"removed agent {i} (N = {cand.n})")
                sc, changed = cand, True
                break
    for digits in (1, 2, 3):
        if sims >= max_sims:
            break
        lam = round(sc.lam, digits)
        if not (space.lam[0] <= lam <= space.lam[1]):
            lam = math.floor(sc.lam * 10 ** digits) / 10 ** digits
        cand = space.build(sc.field, [round(v, digits) for v in sc.x], [round(v, digits) for v in sc.y],
                           [round(v, digits) for v in sc.theta], lam)
        ok, _m, _d, n = _fails(claim, space, cand, rules=rules)
        sims += n
        if ok:
            log.append(f"rounded to {digits} decimal(s)")
            sc = cand
            break
    return sc, log, sims


def _saved_scenario(claim: Claim, sc: Scenario, rules: Rules) -> Scenario:
    """What the witness file holds: tight tolerances; convergence claims on the confirmation horizon."""
    kw = {"rtol": sc.rtol / rules.replay.tight_factor, "atol": sc.atol / rules.replay.tight_factor,
          "name": f"falsify_{claim.id}", "description": f"counterexample to {claim.id}: {claim.search.encodes}"[:300]}
    if claim.kind in ("convergence", "dichotomy"):   # the file holds the confirmation horizon
        kw.update(t_end=sc.t_end * rules.replay.confirm_factor, samples=round((sc.samples - 1) * rules.replay.confirm_factor) + 1)
    return sc.with_overrides(**kw)


def _check_text(claim: Claim, m, conf: dict, rules: Rules) -> str:
    if claim.kind == "convergence":
        return (f"final max|e_ij| = {conf.get('max_abs_e_at_end', float('nan')):.4g} >= conv_tol = "
                f"{rules.convergence.conv_tol} "
                f"at t = {conf.get('horizon')}, not decaying from t = T ({conf.get('max_abs_e_at_T', float('nan')):.4g});"
                f" d of edge {conf.get('worst_edge')} drifts at {conf.get('d_rate_second_half', float('nan')):.4g}"
                f" per unit time (tanh(|e|/2) = {conf.get('tanh_e_over_2_min', float('nan')):.4g}), s = "
                f"{conf.get('s_worst_end', float('nan')):.4g} at its bound")
    if claim.kind == "comparison":
        v = m.values
        return (f"settling (|E - E(T)| <= {v['settle_width']:.3g}): standard E_s at t = "
                f"{v['T_settle_standard_E_s']:.3g} before flexible E_asp at t = {v['T_settle_flexible_E_asp']:.3g}"
                " (simulate both files)")
    return f"robustness {m.robustness:.6g} < 0: " + ", ".join(f"{k} = {v}" for k, v in m.values.items())


def _feasibility_bound(sc: Scenario) -> dict:
    """Complete graph: the rigorous lower bound on max|e| of every state (proofs_numeric.equilibria.feasibility)."""
    ref = REFERENCES.get(sc.n)
    if ref is None:
        return {}
    bound = error_lower_bound(ref.ratio, sc.lam, sc.d_nom)
    return {"feasibility_lower_bound_max_abs_e": bound, "lambda_star": 0.5 * math.log(ref.ratio),
            "bound_note": "every state has max|e| >= this (> 0 iff lambda < lambda*): e cannot converge"
            if bound > 0 else "lambda >= lambda*: no rigorous bound, the drift evidence stands alone"}


def verify_witness(job: WitnessJob) -> WitnessRecord:
    """Shrink a witness, replay it at tight tolerances, and build its record (files written by the caller)."""
    rules = job.rules
    claim = claim_named(job.claim_id)
    space = claim.space(job.campaigns)
    sc0 = space.decode(job.u)
    ok0, _m0, _c, sims = _fails(claim, space, sc0, rules=rules)
    small, log, n_shrink = shrink(claim, space, sc0, job.shrink_sims, rules) if ok0 else (sc0, [], 0)
    sims += n_shrink
    status, chosen, mt, conf = "not_reproduced", small, None, {}
    for cand in ([small, sc0] if small is not sc0 else [sc0]):
        ok, mt, conf, n = _fails(claim, space, cand, tight=True, rules=rules)
        sims += n
        if ok:
            status, chosen = "verified", cand
            break
    m = run_claim(claim, chosen, rules=rules)
    sims += 1
    if claim.kind == "convergence" and chosen.graph == "complete":
        conf = dict(conf, **_feasibility_bound(chosen))
    saved = _saved_scenario(claim, chosen, rules)
    extra = {}
    if claim.kind == "comparison":
        extra["standard"] = scenario_to_toml(standard_of(saved).with_overrides(name=f"falsify_{claim.id}_standard"))
    return WitnessRecord(claim.id, status, m.robustness, None if mt is None else mt.robustness, m.values, conf,
                         saved.to_dict(), scenario_to_toml(saved), extra, tuple(log), job,
                         _check_text(claim, mt or m, conf, rules), sims)


def save_witness(rec: WitnessRecord, out_dir: Path) -> dict:
    """Write the TOML(s) and the JSON record (the one witness writer); returns the paths and rerun command."""
    return _write(out_dir, rec.claim_id, rec.scenario_toml, witness_dict(rec), extras=rec.extra_tomls)


def witness_dict(rec: WitnessRecord) -> dict:
    d = asdict(rec)
    job = d.pop("job")
    d["seeds"] = {"campaign_seed": job["campaign_seed"], "task_id": job["task_id"], "spawn_key": list(job["spawn_key"]),
                  "method": job["method"], "rep": job["rep"], "profile": job["profile_name"], "unit_point": job["u"]}
    d["claim"] = d.pop("claim_id")
    d["statement"] = claim_named(rec.claim_id).statement
    d["shrink_log"] = list(rec.shrink_log)
    return d
