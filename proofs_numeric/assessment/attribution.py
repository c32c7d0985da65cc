"""Attribution: which proof step a witness falsifies.

A witness falsifies a step only if it satisfies that step's premises: a finite state (every component of
the state finite) inside the theorem's hypotheses. A witness that escapes to infinity -- a stationary
point with s_ij at a bound (d_ij = +-inf), a trajectory whose d_ij drifts at a steady rate -- does not
satisfy the premise "finite state" of the invariant-set step; it falsifies the boundedness step (the
premise of LaSalle's principle that the trajectory stays in a compact set) instead.

:func:`facts_of` reads what a FALSIFIED verdict's witness says about finiteness; :func:`attribute`
charges it to steps of the trees in :mod:`proofs_numeric.core.theorems`.
"""
from __future__ import annotations

from dataclasses import dataclass

from proofs_numeric.core.theorems import THEOREMS, Step, Theorem, theorem_of_claim

__all__ = ["Attribution", "WitnessFacts", "attribute", "facts_of", "in_scope"]


@dataclass(frozen=True)
class WitnessFacts:
    """What a witness says about the state it exhibits.

    Attributes
    ----------
    claim_id, checker : str
    params : dict
        The parameter set of the result the witness belongs to.
    escapes : tuple of str
        The state components that run off to infinity (empty: a finite state).
    """

    claim_id: str
    checker: str
    params: dict
    escapes: tuple

    @property
    def finite(self) -> bool:
        return not self.escapes


@dataclass(frozen=True)
class Attribution:
    """A witness charged to a step, with the reason."""

    theorem: str
    step: str
    claim_id: str
    checker: str
    params: dict
    reason: str


def _escapes(w: dict) -> tuple:
    out = []
    point = w.get("point")
    modes = point.get("modes") if isinstance(point, dict) else None   # stationary-point witnesses
    if modes and any(m != 0 for m in modes):
        k = [i for i, m in enumerate(modes) if m != 0]
        out.append(f"d_ij -> +-inf on edges {k} (s_ij at its bound, K_ij = ds/dd = 0 only in the limit)")
    conf = w.get("confirmation") if isinstance(w.get("confirmation"), dict) else {}
    if conf.get("steady_drift") and conf.get("bounded_away"):
        out.append(f"d of edge {conf.get('worst_edge')} drifts at {conf.get('d_rate_second_half', float('nan')):.4g} "
                   "per unit time (unbounded)")
    if "drifting" in str(w.get("check", "")):
        out.append("d_ij drifts at a steady rate while |e_ij| stays away from 0 (unbounded)")
    return tuple(out)


def facts_of(claim_id: str, verdict: dict, params: dict | None = None) -> WitnessFacts | None:
    """The facts of a FALSIFIED verdict's witness (a ``Verdict.to_dict()``); None without a witness."""
    if verdict.get("kind") != "FALSIFIED" or not verdict.get("evidence", {}).get("witness"):
        return None
    return WitnessFacts(claim_id, verdict.get("checker", ""), dict(params if params is not None else verdict["params"]),
                        _escapes(verdict["evidence"]["witness"]))


def in_scope(theorem: Theorem, params: dict) -> bool:
    """True unless a parameter of the witness lies outside the theorem's hypotheses."""
    for key, allowed in theorem.scope:
        val = params.get(key)
        if val is None:
            continue
        if not any(str(val) == a or str(val).startswith(a + " ") for a in allowed):
            return False
    return True


def _premises_hold(step: Step, facts: WitnessFacts) -> bool:
    """A finite witness satisfies the premises "finite state"; the theorem's hypotheses are the scope."""
    return facts.finite or not any("finite" in p for p in step.premises)


def attribute(facts: WitnessFacts) -> list[Attribution]:
    """The steps this witness falsifies (possibly none: outside every theorem's hypotheses)."""
    out = []
    for thm, step in theorem_of_claim(facts.claim_id):
        if not in_scope(thm, facts.params):
            continue
        if facts.escapes:
            target = thm.boundedness_step
            if target is None:
                continue
            out.append(Attribution(thm.id, target.id, facts.claim_id, facts.checker, facts.params,
                                   "the witness escapes to infinity (" + "; ".join(facts.escapes) + "): it falsifies "
                                   f"the boundedness premise ({target.id}), not {step.id}"))
        elif step.role != "conclusion" and _premises_hold(step, facts):
            out.append(Attribution(thm.id, step.id, facts.claim_id, facts.checker, facts.params,
                                   f"finite-state witness inside the hypotheses of {thm.id}: it satisfies the premises "
                                   f"of {step.id} and violates its conclusion"))
    # one witness, one charge per (theorem, step)
    seen, uniq = set(), []
    for a in out:
        if (a.theorem, a.step) not in seen:
            seen.add((a.theorem, a.step))
            uniq.append(a)
    return uniq


def theorem(tid: str) -> Theorem:
    return THEOREMS[tid]
