"""The combined statements "convergence for lambda >= lambda_c(N)" as ledger claims (toolkit proposals, issue 22
item 4), their verdicts computed from the ``"thresholds"`` entries of the same run (docs/ledger.md), and the
relation of each bracket to the trapping classes (``"trapping_classes"``).

Per threshold entry (one N, field, graph):

* ``proposal_thm{1,2}_threshold``: "from every (sampled) initial state, e -> 0 for lambda >= lambda_c_hi(N)".
  SUPPORTED by the final sample above the bracket (``above``: starts with lambda uniform in [lambda_c_hi, upper
  end] and uniform states), with its count, domain and one-sided Clopper-Pearson bound on the failure
  probability (undecided starts counted as failures); FALSIFIED by a replayed witness in that sample; never
  PROVED (sampling). INCONCLUSIVE when the entry has no final sample.
* ``proposal_thm{1,2}_threshold_lowered``: the same statement with the threshold lowered to the bracket's lower
  end, lambda >= lambda_c_lo(N): FALSIFIED by the witness at lambda_c_lo (replayed at tight tolerances on
  [0, 30 T] and trapped by the decay bound; its shrunk form beside it), i.e. the "fails below" part of the
  combined statement; INCONCLUSIVE when the lower end is the feasibility theorem's (no witness above lambda*;
  below lambda* the failure is ``proposal_thm1_saturation_below_threshold``'s).

:func:`relate_classes` adds to each entry the trapping classes of the same N and potential (computed later, from
the ledger's saved witness runs) and where each ends relative to the bracket: inside it (the class explains
lambda_c), below it, or above lambda_c_hi (the class exists above the clear end: its basin was not hit by the
sampled starts, or it does not attract the unicycle).
"""
from __future__ import annotations

from proofs_numeric.core.verdict import Evidence, Kind, Verdict

__all__ = ["THRESHOLD_CLAIMS", "relate_classes", "threshold_verdicts"]

CHECKER = "proofs_numeric.proofs.threshold_claims"

#: repaired claim of a threshold entry -> (claim above the bracket, claim with the lowered threshold)
THRESHOLD_CLAIMS = {"repair_thm1_feasible": ("proposal_thm1_threshold", "proposal_thm1_threshold_lowered"),
                    "repair_thm2_rational_feasible": ("proposal_thm2_threshold", "proposal_thm2_threshold_lowered")}


def _params(t: dict, lam: str) -> dict:
    return {"n": t.get("n"), "field": t.get("field"), "graph": t.get("graph"), "potential": t.get("potential"),
            "lambda": lam}


def _upper_end(t: dict) -> float | None:
    steps = t.get("steps") or []
    return steps[0]["lam"] if steps else None


def _above(t: dict) -> Verdict:
    cid = THRESHOLD_CLAIMS[t["claim"]][0]
    hi, up, a = t.get("lambda_c_hi"), _upper_end(t), t.get("above")
    params = _params(t, f"[{hi:.6g}, {up:.6g}]" if hi is not None and up is not None else "?")
    if not a:
        return Verdict(cid, params, Kind.INCONCLUSIVE,
                       Evidence("threshold bisection", "no final sample above the bracket",
                                reason=t.get("reason") or "the threshold entry has no final sample"), CHECKER)
    n_eff = a["n_uniform"] - a["n_failed"]
    domain = (f"{a['n_uniform']} starts, lambda uniform in [{hi:.6g}, {up:.6g}], states: {t.get('sampling', '?')}"
              f" ({a['n_failed']} failed or outside the hypotheses, not counted)")
    if a["hit"]:
        return Verdict(cid, params, Kind.FALSIFIED,
                       Evidence("threshold bisection, final sample above the bracket (replayed witness)",
                                f"a start at lambda = {a['lam']:.6g} >= lambda_c_hi = {hi:.6g} is trapped (tight "
                                "replay, decay bound)", samples=a["n_uniform"], domain=domain,
                                witness={"lambda": a["lam"], "u": a.get("witness_u"), "replay": a.get("witness")}),
                       CHECKER)
    fb, conf = t["failure_bound"], t["confidence"]
    # an unsettled bracket's upper end is where the sampling stopped seeing failures, not a located lambda_c:
    # the bound still holds for the sample, and the summary says the bracket is not settled
    unsettled = (f"; the bracket itself is {t['status']} ({t.get('reason') or 'see the threshold entry'})"
                 if t.get("status") not in (None, "bracketed") else "")
    return Verdict(cid, params, Kind.SUPPORTED,
                   Evidence("threshold bisection, final sample above the bracket (sampling: never a proof)",
                            f"no witness in {n_eff} counted starts with lambda in [{hi:.6g}, {up:.6g}] "
                            f"({a['n_undecided']} undecided, counted as failures): failure probability <= "
                            f"{fb:.3g} at {conf:.0%} (one-sided Clopper-Pearson) under that sampling{unsettled}",
                            samples=n_eff, domain=domain,
                            details={"failure_bound": fb, "confidence": conf, "lambda_c_lo": t["lambda_c_lo"],
                                     "lambda_c_hi": hi, "bracket_status": t.get("status"),
                                     "threshold_simulations": t.get("simulations"), "rule": t.get("rule")}), CHECKER)


def _lowered(t: dict) -> Verdict:
    cid = THRESHOLD_CLAIMS[t["claim"]][1]
    lo = t.get("lambda_c_lo")
    params = _params(t, f">= {lo:.6g}" if lo is not None else "?")
    src = t.get("lo_source", "")
    if not src.startswith("witness"):
        return Verdict(cid, params, Kind.INCONCLUSIVE,
                       Evidence("threshold bisection", "no witness above lambda*",
                                reason=f"the lower end lambda_c_lo = {lo} is the feasibility theorem's, not a witness"),
                       CHECKER)
    step = t["above"] if src == "witness above the bracket" else next(
        (s for s in t.get("steps", []) if s["hit"] and s["lam"] == lo), None)
    shrunk = t.get("witness_shrunk") or {}
    w = (step or {}).get("witness") or {}
    if w.get("confirmed_by") == "class":       # proofs_numeric.searches.class_confirm
        cert = ((w.get("class_evidence") or {}).get("certificate") or {}).get("margins") or {}
        method = ("threshold bisection: the hit at lambda_c_lo (replay at tight tolerances on the long horizon, "
                  "staying on a certified attracting trapping class)")
        why = (f"trapped on the class {w.get('class_id')}: certified (arb) and attracting at lambda, max|e*| >= "
               f"{cert.get('sat_e_max_lower', float('nan')):.3g}; the replay stays on it")
    else:
        method = ("threshold bisection: the hit at lambda_c_lo (replay at tight tolerances on [0, 30 T], decay bound "
                  "on max|e|)")
        why = f"limit bound {w.get('limit_bound', float('nan')):.3g}"
    return Verdict(cid, params, Kind.FALSIFIED,
                   Evidence(method, f"a start at lambda = {lo:.6g} is trapped: e does not -> 0 ({why})",
                            samples=1, domain=t.get("sampling", ""),
                            witness={"lambda": lo, "u": (step or {}).get("witness_u"),
                                     "replay": (step or {}).get("witness"), "shrunk": shrunk.get("shrunk"),
                                     "shrunk_replay": shrunk.get("assessment"),
                                     "shrink_steps": shrunk.get("steps")}), CHECKER)


def threshold_verdicts(thresholds: list) -> list[Verdict]:
    """The verdicts of the combined statements, one pair per threshold entry of a repaired claim."""
    out = []
    for t in thresholds or []:
        if t.get("claim") in THRESHOLD_CLAIMS and t.get("n") is not None:
            out += [_above(t), _lowered(t)]
    return out


def _relation(v: float, lo: float, hi: float, saddle: bool = False) -> str:
    if lo <= v <= hi and saddle:
        return ("ends inside the bracket, but it is a saddle of the holonomic reduction that runs leave within the "
                "long replay: they are metastable, so it does not by itself explain lambda_c")
    if lo <= v <= hi:
        return "ends inside the bracket: the class explains lambda_c"
    if v > hi and saddle:
        return ("ends above lambda_c_hi, but it is a saddle of the holonomic reduction that runs leave within the "
                "long replay (metastable; the bisection classifies them, they are not witnesses)")
    if v < lo:
        return "ends below the bracket: other failures carry lambda_c above it"
    return ("ends above lambda_c_hi: the class exists there (certified critical point) but no sampled start was "
            "trapped in it (a small basin, or it does not attract the unicycle)")


def _saddle(c: dict, t: dict) -> bool:
    """A saddle that escapes within the bisection's long replay by ``escape_efolds`` e-folds (the threshold
    entry's rule, :class:`proofs_numeric.searches.undecided.UndecidedRule`); a slower saddle holds runs there."""
    lin = (c.get("linearisation") or {}).get("at_lambda") or {}
    if not lin.get("n_positive"):
        return False
    dec = t.get("decision") or {}
    efolds = (dec.get("undecided") or {}).get("escape_efolds")
    horizon = float(dec.get("confirm_factor") or 0) * float(t.get("horizon") or 0)
    return efolds is None or not horizon or float(lin.get("max_real_nonzero") or 0) * horizon >= float(efolds)


def relate_classes(thresholds: list, classes: list) -> None:
    """Add ``classes`` to each threshold entry (in place): the trapping classes with the same N and potential (and
    field), with where each ends relative to the bracket."""
    for t in thresholds or []:
        if t.get("n") is None or t.get("lambda_c_lo") is None:
            continue
        rows = []
        for c in classes or []:
            fields = c.get("field") if isinstance(c.get("field"), list) else [c.get("field")]
            if c.get("n") != t["n"] or c.get("potential") != t.get("potential") or t.get("field") not in fields:
                continue
            lv = (c.get("lambda_vanish") or {}).get("lambda_vanish_hi")
            if lv is None:
                continue
            rows.append({"id": c.get("id"), "description": c.get("description", ""), "lambda_vanish": lv,
                         "certified_at": (c.get("certificate") or {}).get("lambda"),
                         "relation": _relation(lv, t["lambda_c_lo"], t["lambda_c_hi"], _saddle(c, t))})
        t["classes"] = rows
