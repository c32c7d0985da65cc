"""What carries a claim's verdict, for the counts cell of its row (issue 27 item 4: a row shows the evidence
that carries its verdict, never counts that contradict it).

A verdict is carried by (read from the ledger's ``claim_verdict``, docs/ledger.md):

* its own charged results of the same kind (``charged_counts``);
* for a PROVED, the valid proof steps whose proof covers every set (``proved_by``), even when the claim's own
  results are only samples (SUPPORTED) or undecided;
* for a FALSIFIED, the witnesses of other claims charged to it (``attributed_in``).

A row whose verdict none of these carries is a defect of the ledger: :func:`uncarried` names it (the report
lists it among its warnings).
"""
from __future__ import annotations

from dataclasses import dataclass

from .ledger import VERDICTS, ClaimRecord
from .text import slug


def step_anchor(theorem: str, step: str) -> str:
    """The anchor of a proof step's details (``theorem1``, ``T1.5`` -> ``step-theorem1-t1-5``)."""
    return f"step-{slug(theorem)}-{slug(step)}"


@dataclass(frozen=True)
class Carrier:
    """The counts cell of a claim: what carries the verdict first, then the claim's charged results.

    ``counts`` lists the verdict's own kind first (then the others in :data:`VERDICTS` order), non-zero only.
    """

    verdict: str
    steps: tuple = ()        #: ((step text, anchor), ...): the valid proof steps behind a PROVED
    witnesses_in: int = 0    #: witnesses of other claims charged to a FALSIFIED
    witness_claims: tuple = ()   #: the claims those witnesses come from
    counts: tuple = ()       #: ((verdict, n), ...) of the charged results
    n_results: int = 0       #: charged results
    n_not_charged: int = 0   #: results kept as evidence, not folded into the verdict

    @property
    def own(self) -> int:
        """The charged results of the verdict's own kind."""
        return dict(self.counts).get(self.verdict, 0)

    @property
    def carried(self) -> bool:
        return bool(self.own or self.steps or self.witnesses_in)

    @property
    def results_carry(self) -> bool:
        """The claim's own results carry the verdict (so they lead the cell); else they are shown after the
        proof steps or witnesses as what was sampled besides."""
        return bool(self.own) and not self.steps

    @property
    def lead(self) -> str:
        """The carrying evidence in words ('' when the claim's own results carry the verdict)."""
        parts = []
        if self.steps:
            parts.append(("proof step " if len(self.steps) == 1 else "proof steps ")
                         + ", ".join(s for s, _ in self.steps))
        if self.witnesses_in:
            parts.append(f"{self.witnesses_in} witness{'es' if self.witnesses_in != 1 else ''} of "
                         + ", ".join(self.witness_claims) + " charged here")
        return "; ".join(parts)

    @property
    def lead_short(self) -> str:
        """:attr:`lead` for a narrow cell: "by T1.5, T2.8", "3 witnesses charged here"."""
        parts = (["by " + ", ".join(s for s, _ in self.steps)] if self.steps else []) + (
            [f"{self.witnesses_in} witness{'es' if self.witnesses_in != 1 else ''} charged here"]
            if self.witnesses_in else [])
        return "; ".join(parts)


def _step_ref(ref: str, known: dict) -> tuple:
    theorem, _, step = ref.partition(":")
    return (step or theorem, step_anchor(theorem, step) if ref in known else "")


def carrier(c: ClaimRecord, known_steps: dict | None = None) -> Carrier:
    """The :class:`Carrier` of claim ``c``; ``known_steps``: the ``theorem:step`` refs the report shows (they get
    an anchor; others are named without a link)."""
    cv, cc = c.claim_verdict, c.charged_counts
    order = (c.verdict,) + tuple(k for k in VERDICTS if k != c.verdict)
    steps = ()
    if c.verdict == "PROVED":
        steps = tuple(_step_ref(str(r), known_steps or {}) for r in cv.get("proved_by") or ())
    n_in, who = 0, ()
    if c.verdict == "FALSIFIED":
        n_in = int(cv.get("n_attributed_in", 0) or 0)
        who = tuple(sorted({str(a.get("claim_id", "")) for a in cv.get("attributed_in") or []
                            if isinstance(a, dict) and a.get("claim_id")}))
    return Carrier(c.verdict, steps, n_in, who, tuple((k, cc[k]) for k in order if cc.get(k)), sum(cc.values()),
                   int(cv.get("n_not_charged", 0) or 0))


def uncarried(claims, known_steps: dict | None = None) -> tuple:
    """One line per claim whose verdict nothing in its row carries (a defect of the ledger)."""
    out = []
    for c in claims:
        k = carrier(c, known_steps)
        if not k.carried and c.results:
            shown = ", ".join(f"{n} {v}" for v, n in k.counts) or "no charged result"
            out.append(f"{c.id}: {c.verdict}, but its row carries no evidence of it ({shown}; no proof step or "
                       "witness charged to it)")
    return tuple(out)


__all__ = ["Carrier", "carrier", "step_anchor", "uncarried"]
