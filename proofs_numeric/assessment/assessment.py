"""Theorem-level verdicts computed from the ledger's claim results: step verdicts, statement verdicts,
claim-level verdicts and severity tiers.

Inputs are the ledger's ``claims`` list (results per parameter set, each with every checker's verdict),
the implicit-hypothesis checks and the closed-form root causes. Nothing is typed in: a step is "valid"
only when a claim it rests on is PROVED (symbolic or interval), "invalid" only with a counterexample that
satisfies its premises (:mod:`proofs_numeric.assessment.attribution`) or a computed failure of the implicit
hypothesis the inference needs, and "unverified" otherwise.

Tiers (per claim):
  fatal      the statement is false under its own hypotheses (a statement claim, FALSIFIED);
  proof gap  the statement may hold but its proof is invalid (a proof-step claim FALSIFIED after attribution,
             or a claim whose conclusion is observed while a step its proof rests on is invalid);
  slip       a printed error that changes no conclusion (a printed equation FALSIFIED; the proof steps are
             checked on the derived form);
  not reproduced  a simulation claim FALSIFIED on a set-up the paper does not print (its initial states were
             chosen by us): a failure to reproduce, not a refutation;
  none       nothing wrong was found;
  n/a        not a claim of the paper (comparisons; re-readings ``eq:X~r`` are evidence under eq. X).

What a claim's verdict is charged with: its results, except a printed equation's results under a reading the
paper's definitions exclude (:data:`PAPER_READINGS`) or outside the hypotheses of the theorem whose proof
prints it (:data:`PRINTED_IN`), and a proof-step claim's results whose witnesses were charged to another step.
Those are kept as evidence (``not_charged``, with the reason), never folded. The fold over the charged
results is :func:`proofs_numeric.core.verdict.fold_claim` (docs/ledger.md, "Two folds").

Every claim has an ``origin``: "paper" (the paper's own claims), or a toolkit proposal: "repair" (``repair_*``),
"reading" (``eq:X~r``, our re-reading of a printed equation) or "extra" (comparisons outside the paper).
"""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass

from proofs_numeric.assessment.attribution import Attribution, attribute, facts_of, in_scope
from proofs_numeric.core.theorems import THEOREMS, Step, Theorem
from proofs_numeric.core.verdict import Kind, claim_origin, fold_claim
from proofs_numeric.equilibria.root_causes import MECHANISMS, witness_mechanism
from proofs_numeric.model.claims import PROPOSALS, REPAIRS_OF

__all__ = ["PAPER_READINGS", "PRINTED_IN", "StepVerdict", "assess", "claim_roles", "not_charged"]

VALID, INVALID, UNVERIFIED = "valid", "invalid", "unverified"


@dataclass(frozen=True)
class StepVerdict:
    theorem: str
    step: str
    text: str
    premises: tuple
    conclusion: str
    verdict: str                 # valid | invalid | unverified
    method: str
    counterexamples: tuple = ()  # Attribution dicts
    premise_status: str = ""     # "premise(s) invalid: [...]" | "no premise shown invalid"
    broken_premises: tuple = ()  # invalid steps among the premises, transitively ("theorem2:T2.2", ...)
    conclusion_observed: str = ""  # the evidence claims' folded verdict, when the step concludes a claim
    note: str = ""
    #: per mechanism of root_causes.MECHANISMS, how many witnesses charged here exhibit it, and one's numbers:
    #: (name, n, detail), most frequent first; ``root_cause`` is the first (the cause that explains the witnesses)
    mechanisms: tuple = ()
    root_cause: str = ""

    def to_dict(self) -> dict:
        return asdict(self)


def claim_roles(claims_out) -> dict:
    """claim id -> "printed" | "statement" | "proof_step" | "fact" | "extra" (from the registry groups and the trees)."""
    statements = {c for t in THEOREMS.values() for c in t.statement_claims}
    steps = {c for t in THEOREMS.values() for s in t.steps for c in s.evidence}
    out = {}
    for c in claims_out:
        cid = c["id"]
        if c["group"] == "equations":
            out[cid] = "printed"
        elif c["group"] == "extra" or cid in PROPOSALS:   # a toolkit proposal is no finding about the paper
            out[cid] = "extra"
        elif cid in statements or c["group"] == "simulation" or cid in REPAIRS_OF:
            out[cid] = "statement"
        elif cid in steps:
            out[cid] = "proof_step"
        else:
            out[cid] = "fact"
    return out


def _results_in_scope(claims: dict, cid: str, thm: Theorem) -> list:
    return [r for r in claims.get(cid, {}).get("results", []) if in_scope(thm, r["params"])]


def _proved_methods(results) -> list[str]:
    out = []
    for r in results:
        for v in r["verdicts"]:
            if v["kind"] == "PROVED" and v["evidence"]["method"] not in out:
                out.append(v["evidence"]["method"])
    return out


def _folded(results) -> str:
    return fold_claim(r["verdict"] for r in results).value if results else "none"


#: the readings the paper's definitions fix (param -> the value they fix): V = sum_i P_i counts every
#: undirected edge in P_i and in P_j, so the proofs' "sum over (i,j) in E" is over ordered pairs. A printed
#: equation's result under another value is a re-reading's evidence, not charged to the paper.
PAPER_READINGS = {"edge_sum": ("ordered", "n/a")}
#: the theorem whose proof prints each equation (default theorem1: every printed equation but these);
#: its scope (the potential of its hypothesis H3, "P_i a function of e_ij") bounds what the printed form claims
PRINTED_IN = {"V_dot_conn": "theorem2", "potential_constr": "theorem2"}


def not_charged(cid: str, role: str, params: dict) -> str:
    """Why a result of a printed equation is not charged to the paper ('' when it is)."""
    if role != "printed":
        return ""
    for key, fixed in PAPER_READINGS.items():
        if key in params and str(params[key]) not in fixed:
            return f"{key} = {params[key]}: a reading the paper's definitions exclude (they fix {fixed[0]})"
    label = cid[3:].split("~")[0] if cid.startswith("eq:") else cid
    thm = THEOREMS[PRINTED_IN.get(label, "theorem1")]
    pot = dict(thm.scope).get("potential")
    if pot and "potential" in params and not in_scope(thm, {"potential": params["potential"]}):
        return (f"potential {params['potential']}: outside the hypotheses of {thm.location}, whose proof prints "
                f"it (potential {', '.join(pot)})")
    return ""


def _rule_proved(thm, step, claims, charged, ctx):
    if charged:
        return INVALID, "counterexample (finite state, inside the hypotheses)", ""
    methods, missing = [], []
    for cid in step.evidence:
        res = _results_in_scope(claims, cid, thm)
        m = _proved_methods(res)
        if m:
            methods += m
        elif cid in ctx["must_prove"].get(step.id, ()):
            missing.append(cid)
    if methods and not missing:
        return VALID, "; ".join(dict.fromkeys(methods)), ""
    return UNVERIFIED, "no proof among the evidence claims", f"not proved: {missing}" if missing else ""


def _rule_sublevel(thm, step, claims, charged, ctx):
    fails = [c for h in ctx["implicit"] if h["id"] in step.implicit for c in h["checks"] if not c["holds"]]
    if fails:
        return INVALID, "symbolic (sympy): " + fails[0]["method"], "; ".join(f"{c['instance']}: {c['detail']}"
                                                                            for c in fails)
    return UNVERIFIED, "sublevel sets not shown bounded", ""


def _rule_boundedness(thm, step, claims, charged, ctx):
    if charged:
        return INVALID, "counterexample: a trajectory of the theorem's setting that escapes to infinity", ""
    return UNVERIFIED, "boundedness not shown", ""


def _rule_cited(thm, step, claims, charged, ctx):
    return UNVERIFIED, ("cited theorem (LaSalle's invariance principle), not re-checked; it applies when its "
                        "premises hold"), ""


def _rule_case_analysis(thm, step, claims, charged, ctx):
    fails = [c for h in ctx["implicit"] if h["id"] in step.implicit for c in h["checks"] if not c["holds"]]
    note = ("at finite states T1.5 already forces e = 0 in {V' = 0}, so Case 2 is empty there; the inference "
            "'dP/de != 0 implies omega_i != 0' needs a nonsingular Hessian, which fails for: "
            + "; ".join(f"{c['instance']} ({c['detail']})" for c in fails) if fails else "")
    if charged:
        return INVALID, "counterexample (finite state, inside the hypotheses)", note
    return UNVERIFIED, "not reached by any finite-state witness; implicit hypothesis checked", note


def _rule_finite_witness(thm, step, claims, charged, ctx):
    if charged:
        return INVALID, "counterexample (finite state, inside the hypotheses), re-checked at tight tolerances", ""
    return UNVERIFIED, "no counterexample; not proved", ""


def _rule_barrier(thm, step, claims, charged, ctx):
    if charged:
        return INVALID, "counterexample (finite state, inside the hypotheses)", ""
    lim = ctx["barrier_limits"]
    if lim["at_r"] and lim["at_0"]:
        return VALID, "symbolic (sympy limits): p(mu - D*, mu) -> +inf as mu -> r- and as mu -> 0+ for 0 < D* < r", ""
    return UNVERIFIED, "barrier limits not shown", str(lim)


def _rule_elementary(thm, step, claims, charged, ctx):
    if charged:
        return INVALID, "counterexample (finite state, inside the hypotheses)", ""
    return UNVERIFIED, "elementary (graph / set) argument, not machine-checked", ""


def _rule_statement(thm, step, claims, charged, ctx):
    return UNVERIFIED, "follows from its premises when they hold (modus ponens)", ""


STEP_RULES = {"proved_by_claims": _rule_proved, "sublevel_sets": _rule_sublevel, "boundedness": _rule_boundedness,
              "cited": _rule_cited, "case_analysis": _rule_case_analysis, "finite_witness": _rule_finite_witness,
              "barrier_limits": _rule_barrier, "elementary": _rule_elementary, "statement": _rule_statement}

#: evidence claims that must be PROVED for a "proved_by_claims" step to be valid
MUST_PROVE = {"T1.1": ("thm1_V_nonincreasing",), "T1.5": ("K_ij_positive", "H_ij_nonneg", "dPde_zero_iff_e_zero"),
              "T2.1": ("thm1_V_nonincreasing",), "T2.4": ("lambda_condition",),
              "T2.8": ("K_ij_positive", "H_ij_nonneg", "dPde_zero_iff_e_zero")}


def _all_attributions(claims_out) -> list[Attribution]:
    out = []
    for c in claims_out:
        for r in c["results"]:
            for v in r["verdicts"]:
                f = facts_of(c["id"], v, r["params"])
                if f is not None:
                    out += attribute(f)
    return out


def _charged_elsewhere(result: dict, cid: str, tid: str, sid: str, attributions) -> bool:
    """A FALSIFIED result whose witness was charged to another step (it escapes): not this step's evidence."""
    if result["verdict"] != "FALSIFIED":
        return False
    here = [a for a in attributions if a.claim_id == cid and a.params == result["params"]]
    return bool(here) and all((a.theorem, a.step) != (tid, sid) for a in here)


def _premise_chain_broken(thm: Theorem, step: Step, verdicts: dict, seen=None) -> list[str]:
    """Invalid steps among the premises of ``step``, transitively (cross-theorem refs "theorem2:T2.2")."""
    seen = set() if seen is None else seen
    out = []
    for p in step.premises:
        tid, sid = p.split(":") if ":" in p else (thm.id, p)
        if tid not in THEOREMS or sid in seen or not any(s.id == sid for s in THEOREMS[tid].steps):
            continue
        seen.add(sid)
        v = verdicts.get((tid, sid))
        if v is not None and v.verdict == INVALID:
            out.append(f"{tid}:{sid}")
        out += _premise_chain_broken(THEOREMS[tid], THEOREMS[tid].step(sid), verdicts, seen)
    return out


def _witnesses(claims: dict) -> dict:
    """(claim id, params key, checker) -> the FALSIFIED verdict's witness."""
    out = {}
    for cid, c in claims.items():
        for r in c["results"]:
            for v in r["verdicts"]:
                if v["kind"] == "FALSIFIED" and v["evidence"].get("witness"):
                    out.setdefault((cid, json.dumps(r["params"], sort_keys=True, default=str), v["checker"]),
                                   v["evidence"]["witness"])
    return out


def _mechanisms(charged, witnesses: dict) -> tuple:
    """(name, n, detail) per mechanism the witnesses charged to a step exhibit, most frequent first (ties in the
    order of MECHANISMS), each witness checked on its own numbers (root_causes.witness_mechanism)."""
    seen: dict = {}
    for a in charged:
        w = witnesses.get((a.claim_id, json.dumps(a.params, sort_keys=True, default=str), a.checker))
        if w is None:
            continue
        m = witness_mechanism(a.params, w, escapes="escapes" in a.reason)
        n, detail = seen.get(m.name, (0, m.detail))
        seen[m.name] = (n + 1, detail)
    order = list(MECHANISMS)
    return tuple((k, n, d) for k, (n, d) in sorted(seen.items(), key=lambda kv: (-kv[1][0], order.index(kv[0]))))


def _step_verdicts(claims: dict, attributions, ctx) -> dict:
    verdicts: dict = {}
    witnesses = _witnesses(claims)
    for thm in THEOREMS.values():       # trees are ordered: premises come before the steps that use them
        for step in thm.steps:
            charged = [a for a in attributions if a.theorem == thm.id and a.step == step.id]
            kind, method, note = STEP_RULES[step.rule](thm, step, claims, charged, ctx)
            observed = [c for c in step.evidence if c in claims]
            concl = _folded([r for c in observed[:1] for r in _results_in_scope(claims, c, thm)
                             if not _charged_elsewhere(r, c, thm.id, step.id, attributions)]) if observed else ""
            mech = _mechanisms(charged, witnesses) if kind == INVALID else ()
            verdicts[(thm.id, step.id)] = StepVerdict(thm.id, step.id, step.text, step.premises, step.conclusion,
                                                      kind, method, tuple(asdict(a) for a in charged[:3]),
                                                      conclusion_observed=concl, note=note, mechanisms=mech,
                                                      root_cause=mech[0][0] if mech else "")
    for (tid, sid), v in list(verdicts.items()):
        broken = _premise_chain_broken(THEOREMS[tid], THEOREMS[tid].step(sid), verdicts)
        status = f"premise(s) invalid: {broken}" if broken else "no premise shown invalid"
        verdicts[(tid, sid)] = StepVerdict(**{**asdict(v), "premise_status": status,
                                              "broken_premises": tuple(broken), "counterexamples": v.counterexamples})
    return verdicts


def _claim_level(c: dict, role: str, attributions, step_verdicts: dict, readings: dict) -> dict:
    """Claim-level verdict, counts and tier."""
    counts = {k.value: 0 for k in Kind}
    for r in c["results"]:
        counts[r["verdict"]] += 1
    moved_out = [a for a in attributions if a.claim_id == c["id"] and not _charged_to_own_step(a, c["id"])]
    moved_in = [a for a in attributions if a.claim_id != c["id"] and _step_names_claim(a, c["id"])]
    kept, uncharged = [], []   # results the claim's verdict is not charged with: kept as evidence, with why
    for r in c["results"]:
        out_here = [a for a in moved_out if a.params == r["params"]]
        why = not_charged(c["id"], role, r["params"])
        if r["verdict"] == "FALSIFIED" and out_here and role == "proof_step":
            why = "its witness escapes to infinity: charged to " + ", ".join(
                sorted({f"{a.theorem}:{a.step}" for a in out_here}))
        if why:
            uncharged.append({"params": r["params"], "verdict": r["verdict"], "why": why})
        else:
            kept.append(r["verdict"])
    kinds = [Kind(k) for k in kept] + ([Kind.FALSIFIED] if moved_in else [])
    steps = [v for v in step_verdicts.values() if c["id"] in THEOREMS[v.theorem].step(v.step).evidence
             and THEOREMS[v.theorem].step(v.step).evidence[0] == c["id"]]
    # a valid step whose premises are not shown invalid proves its conclusion (the claim) on finite states
    proved_by = [f"{v.theorem}:{v.step}" for v in steps if v.verdict == VALID and not v.broken_premises] \
        if role == "proof_step" else []
    verdict = fold_claim(kinds, proved_whole=bool(proved_by)).value
    broken = [f"{v.theorem}:{v.step}" for v in steps if v.verdict == "invalid"] + \
             [p for v in steps for p in _broken_of(v)]
    reading = readings.get(c["id"])
    origin = claim_origin(c["id"], c["group"])
    if role == "extra" or origin == "reading":
        tier = "n/a"
    elif role == "printed":
        tier = "slip" if verdict == "FALSIFIED" else "none"
    elif role == "statement" and c["group"] == "simulation":
        tier = "not reproduced" if verdict == "FALSIFIED" else ("proof gap" if broken else "none")
    elif role == "statement":
        tier = "fatal" if verdict == "FALSIFIED" else ("proof gap" if broken else "none")
    elif role == "proof_step":
        tier = "proof gap" if (verdict == "FALSIFIED" or broken) else "none"
    else:
        tier = "none" if verdict != "FALSIFIED" else "proof gap"
    note = ""
    if verdict in ("SUPPORTED", "PROVED") and broken:
        note = f"conclusion {verdict.lower()} while the proof is invalid at {sorted(set(broken))}"
    if moved_in:
        note += (f"; {len(moved_in)} witness(es) of other claims charged here (" +
                 ", ".join(sorted({a.claim_id for a in moved_in})) + "): they escape to infinity")
    if moved_out and role == "proof_step":
        note += (f"; {len(moved_out)} witness(es) re-attributed to " +
                 ", ".join(sorted({f'{a.theorem}:{a.step}' for a in moved_out})) + " (they escape to infinity)")
    if reading is not None and reading["depends_on_reading"]:
        note += f"; verdict depends on the reading ({reading['reading']}): " + ", ".join(
            f"{k}: {v}" for k, v in reading["verdicts"].items())
    charged = {k.value: 0 for k in Kind}
    for k in kept:
        charged[k] += 1
    return {"verdict": verdict, "tier": tier, "role": role, "origin": origin,
            "counts": counts, "charged_counts": charged, "not_charged": uncharged[:20],
            "n_not_charged": len(uncharged), "proved_by": proved_by,
            "reattributed_out": len(moved_out), "attributed_in": [asdict(a) for a in moved_in[:3]],
            "n_attributed_in": len(moved_in), "broken_steps": sorted(set(broken)), "note": note.lstrip("; ")}


def _broken_of(v: StepVerdict) -> list[str]:
    return list(v.broken_premises)


def _charged_to_own_step(a: Attribution, cid: str) -> bool:
    return cid in THEOREMS[a.theorem].step(a.step).evidence


def _step_names_claim(a: Attribution, cid: str) -> bool:
    ev = THEOREMS[a.theorem].step(a.step).evidence
    return bool(ev) and ev[0] == cid


def _statement_verdict(thm: Theorem, claims: dict, step_verdicts: dict) -> dict:
    per = {}
    for cid in thm.statement_claims:
        res = _results_in_scope(claims, cid, thm)
        per[cid] = _folded(res)
    verdict = fold_claim(v for v in per.values() if v != "none").value   # the statement: all its claims
    mine = [s for s in step_verdicts.values() if s.theorem == thm.id]
    broken = sorted({f"{thm.id}:{s.step}" for s in mine if s.verdict == INVALID}
                    | {p for s in mine for p in s.broken_premises})
    held = [c for c, v in per.items() if v in ("SUPPORTED", "PROVED")]
    return {"verdict": verdict, "per_claim": per, "broken_steps": broken,
            "note": (f"{held} hold(s) ({', '.join(per[c] for c in held)}) while proof step(s) {broken} are invalid"
                     if held and broken else "")}


def assess(claims_out: list, implicit: list, barrier_limits: dict, readings: dict) -> dict:
    """Trees with step verdicts, statement verdicts, and per-claim verdict/tier (keyed by claim id)."""
    claims = {c["id"]: c for c in claims_out}
    attributions = _all_attributions(claims_out)
    ctx = {"implicit": implicit, "barrier_limits": barrier_limits, "must_prove": MUST_PROVE}
    sv = _step_verdicts(claims, attributions, ctx)
    roles = claim_roles(claims_out)
    per_claim = {c["id"]: _claim_level(c, roles[c["id"]], attributions, sv, readings) for c in claims_out}
    trees = []
    for thm in THEOREMS.values():
        trees.append({"id": thm.id, "location": thm.location, "statement": thm.statement,
                      "hypotheses": [{"id": h, "text": t} for h, t in thm.hypotheses],
                      "statement_verdict": _statement_verdict(thm, claims, sv),
                      "steps": [sv[(thm.id, s.id)].to_dict() | {"role": s.role, "evidence": list(s.evidence),
                                                              "implicit": list(s.implicit)} for s in thm.steps]})
    tiers, by_origin = {}, {"paper": {}, "proposal": {}}
    for v in per_claim.values():
        tiers[v["tier"]] = tiers.get(v["tier"], 0) + 1
        side = by_origin["paper" if v["origin"] == "paper" else "proposal"]
        side[v["tier"]] = side.get(v["tier"], 0) + 1
    return {"theorems": trees, "claim_verdicts": per_claim, "tier_counts": tiers, "tier_counts_by_origin": by_origin,
            "attributions": len(attributions)}
