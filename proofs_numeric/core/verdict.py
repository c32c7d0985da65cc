"""Verdicts and their evidence: the result objects every checker returns.

A verdict is computed by a checker, never configured. The four kinds:

PROVED        a symbolic identity, or a rigorous interval-arithmetic certificate
SUPPORTED     no counterexample found; ``evidence.samples`` and ``evidence.domain`` say how hard we looked
FALSIFIED     a replayable witness, re-verified at tighter tolerances (``evidence.witness``)
INCONCLUSIVE  ``evidence.reason`` says why (solver failed, budget exhausted, undefined there)

Two folds, for two different questions (docs/ledger.md, "Two folds"):

* :func:`combine` -- several *checkers* on one (claim, parameter set): a falsification wins, else a proof
  settles the set (sampling on the same set does not weaken it).
* :func:`fold_claim` -- the *claim* over its parameter sets: a claim of the paper is quantified over them, so it
  is PROVED only when every set is (or one proof covers them all), FALSIFIED when one set is, INCONCLUSIVE
  when one is undecided, else SUPPORTED. [PROVED, INCONCLUSIVE] is INCONCLUSIVE: one set is open.

:data:`VOCABULARIES` maps every other verdict vocabulary of the project onto :class:`Kind`, in this one place.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field
from enum import Enum

from flexflock_base.errors import InvalidArgument


class Kind(str, Enum):
    PROVED = "PROVED"
    SUPPORTED = "SUPPORTED"
    FALSIFIED = "FALSIFIED"
    INCONCLUSIVE = "INCONCLUSIVE"


@dataclass(frozen=True)
class Evidence:
    """What a checker found.

    Attributes
    ----------
    method : str
        e.g. ``"sympy simplification"``, ``"arb branch-and-bound"``, ``"simulation (CVODES)"``.
    summary : str
        One line for the ledger table.
    samples : int
        Points, simulations or boxes examined (0 when not a sampling method).
    domain : str
        Where the samples came from.
    tolerances : dict
    witness : dict
        For FALSIFIED: the failing check, values, and (for simulations) the scenario file and rerun command.
    reason : str
        For INCONCLUSIVE.
    details : dict
        Anything else worth keeping (numbers for the report).
    """

    method: str
    summary: str
    samples: int = 0
    domain: str = ""
    tolerances: dict = field(default_factory=dict)
    witness: dict = field(default_factory=dict)
    reason: str = ""
    details: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Verdict:
    """One checker's verdict on one claim for one parameter set."""

    claim_id: str
    params: dict
    kind: Kind
    evidence: Evidence
    checker: str

    def to_dict(self) -> dict:
        d = asdict(self)
        d["kind"] = self.kind.value
        return d

    @staticmethod
    def from_dict(d: dict) -> Verdict:
        return Verdict(d["claim_id"], d["params"], Kind(d["kind"]), Evidence(**d["evidence"]), d["checker"])


def combine(verdicts: list[Verdict]) -> Kind:
    """Fold several checkers' verdicts on one (claim, params).

    A falsification wins (a contradiction with a proof is then visible in the verdict list); otherwise a
    proof settles the claim (sampling support or an inconclusive search does not weaken a proof); otherwise
    INCONCLUSIVE beats SUPPORTED, so "supported" always means every checker found support.
    """
    if not verdicts:
        return Kind.INCONCLUSIVE
    kinds = {v.kind for v in verdicts}
    for k in (Kind.FALSIFIED, Kind.PROVED, Kind.INCONCLUSIVE):
        if k in kinds:
            return k
    return Kind.SUPPORTED


def fold_claim(kinds, *, proved_whole: bool = False) -> Kind:
    """The claim-level verdict over the claim's parameter sets (one :class:`Kind` or its value per set).

    FALSIFIED when one set is; else PROVED when ``proved_whole`` (one proof covers every set, e.g. a valid proof
    step on every finite state) or every set is PROVED; else INCONCLUSIVE when one set is undecided (or there is
    no set); else SUPPORTED (some set rests on sampling).
    """
    ks = [Kind(k) for k in kinds]
    if Kind.FALSIFIED in ks:
        return Kind.FALSIFIED
    if proved_whole or (ks and all(k is Kind.PROVED for k in ks)):
        return Kind.PROVED
    if not ks or Kind.INCONCLUSIVE in ks:
        return Kind.INCONCLUSIVE
    return Kind.SUPPORTED


#: every other verdict vocabulary of the project, onto Kind (the one mapping; a value not listed is an error)
VOCABULARIES: dict = {
    # analysis.compare / analysis.checks: a printed equation against the derivation
    "equation": {"equal": Kind.PROVED, "not_equal": Kind.FALSIFIED, "undecided": Kind.INCONCLUSIVE},
    # proofs_numeric.assessment.assessment: a proof step
    "step": {"valid": Kind.PROVED, "invalid": Kind.FALSIFIED, "unverified": Kind.INCONCLUSIVE},
    # per-run outcomes of the simulation checks (scale, campaigns): "slow" fails the drift rule's confirmation
    "outcome": {"holds": Kind.SUPPORTED, "violated": Kind.FALSIFIED, "not_reproduced": Kind.INCONCLUSIVE,
                "slow": Kind.INCONCLUSIVE, "failed": Kind.INCONCLUSIVE},
}


def as_kind(vocabulary: str, value) -> Kind:
    """``value`` of ``vocabulary`` (a key of :data:`VOCABULARIES`) as a :class:`Kind`."""
    try:
        return VOCABULARIES[vocabulary][value]
    except KeyError:
        raise InvalidArgument(f"{value!r} is not a verdict of the {vocabulary!r} vocabulary "
                              f"({', '.join(map(str, VOCABULARIES.get(vocabulary, {})))})") from None


#: where a claim comes from: the paper's own claims, or the toolkit's proposals (counted apart everywhere)
ORIGINS = ("paper", "repair", "proposal", "reading", "extra")


def claim_origin(cid: str, group: str) -> str:
    """"paper", or the kind of toolkit proposal: "repair" (ids ``repair_*``), "proposal" (``proposal_*``: the
    strongest statements that survive), "reading" (``eq:X~r``, our re-reading of a printed equation) or "extra"
    (group "extra", comparisons outside the paper)."""
    if group == "extra":
        return "extra"
    if cid.startswith("repair_"):
        return "repair"
    if cid.startswith("proposal_"):
        return "proposal"
    if "~" in cid:
        return "reading"
    return "paper"
