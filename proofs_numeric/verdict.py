"""Verdicts and their evidence: the result objects every checker returns.

A verdict is computed by a checker, never configured. The four kinds:

PROVED        a symbolic identity, or a rigorous interval-arithmetic certificate
SUPPORTED     no counterexample found; ``evidence.samples`` and ``evidence.domain`` say how hard we looked
FALSIFIED     a replayable witness, re-verified at tighter tolerances (``evidence.witness``)
INCONCLUSIVE  ``evidence.reason`` says why (solver failed, budget exhausted, undefined there)
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field
from enum import Enum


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
