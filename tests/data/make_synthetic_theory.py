"""Re-create the theorem-level sections of tests/data/synthetic_ledger.json with the real producer.

The fixture's claims carry the registry's ids (thm1_convergence, eq:K_ij, ...), so the ledger's own code
(:func:`proofs_numeric.assessment.theorem_ledger.theorem_sections`, :func:`proofs_numeric.ledger.findings_by_tier`,
:func:`proofs_numeric.assessment.theorem_ledger.add_repairs`) computes ``theorems``, every ``claim_verdict``,
``tier_counts``, ``findings_by_tier``, ``readings``, ``implicit_hypotheses`` and ``root_causes`` from the
fixture's results, exactly as a ledger run does (no reading simulation: ``section_sims = 0``). Claims
the theorem trees cite but the fixture lacks are simply absent, as in a ledger run on a claim subset.
``repairs`` comes from a real ledger (``REAL``, default out/ledger.json) when one is given, because the
fixture has no repaired claims. Run from the repository root::

    PYTHONPATH=. python tests/data/make_synthetic_theory.py [REAL_LEDGER.json]
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from flexflock_base.atomic import write_text
from proofs_numeric.assessment.theorem_ledger import theorem_sections
from proofs_numeric.ledger import findings_by_tier

HERE = Path(__file__).resolve().parent
LEDGER = HERE / "synthetic_ledger.json"
THEORY_KEYS = ("theorems", "tier_counts", "findings_by_tier", "readings", "implicit_hypotheses", "root_causes",
               "repairs")


def main(real: Path | None) -> None:
    led = json.loads(LEDGER.read_text())
    for k in THEORY_KEYS:
        led.pop(k, None)
    for c in led["claims"]:
        c.pop("claim_verdict", None)
    theory = theorem_sections(led["claims"], seed=led["manifest"].get("seed", 0), section_sims=0)
    for c in led["claims"]:
        c["claim_verdict"] = theory["claim_verdicts"][c["id"]]
    for k in ("theorems", "tier_counts", "readings", "implicit_hypotheses", "root_causes"):
        led[k] = theory[k]
    led["findings_by_tier"] = findings_by_tier(led["claims"])
    led["repairs"] = json.loads(real.read_text()).get("repairs", []) if real and real.exists() else []
    write_text(LEDGER, json.dumps(led, indent=1) + "\n")
    print({k: len(led[k]) for k in THEORY_KEYS})


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("out/ledger.json"))
