"""Fill the corrected forms of the not_equal ``equations[]`` entries of tests/data/synthetic_ledger.json with
the analysis layer's own output (:func:`analysis.checks.equation_verdicts`: the derived side of the first
failing link, as sympy LaTeX), exactly the keys a ledger run writes, and add the entries of their re-readings
``label~r`` (analysis.printed: the printed form with the slip mended, what the erratum shows) for the same
potential, as the analysis layer computes them. Nothing else is touched. Run from the repository root::

    PYTHONPATH=. python tests/data/make_synthetic_corrections.py
"""
from __future__ import annotations

import json
from pathlib import Path

from analysis.checks import equation_verdicts
from analysis.printed import EQUATION_LABELS
from flexflock_base.atomic import write_text

LEDGER = Path(__file__).resolve().parent / "synthetic_ledger.json"
KEYS = ("corrected_link", "corrected_side", "corrected_latex", "corrected_latex_lines", "corrected_domain")


def main() -> None:
    led = json.loads(LEDGER.read_text())
    bad = [e for e in led["equations"] if e.get("verdict") == "not_equal"]
    readings = {lab for e in bad for lab in EQUATION_LABELS if lab.startswith(e["label"] + "~")}
    real = {(v.label, v.potential, v.convention): v.to_dict()
            for v in equation_verdicts(labels={e["label"] for e in bad} | readings)}
    for e in bad:
        d = real.get((e["label"], e["potential"], e["convention"]))
        if d is None or d.get("verdict") != "not_equal":
            raise SystemExit(f"{e['label']}: the analysis layer does not find this entry not_equal")
        e.update({k: d[k] for k in KEYS})
    have = {(e["label"], e["potential"], e["convention"]) for e in led["equations"]}
    pots = {(e["label"], e["potential"]) for e in bad}
    for (lab, pot, conv), d in sorted(real.items()):
        if lab in readings and (lab.split("~")[0], pot) in pots and (lab, pot, conv) not in have:
            led["equations"].append({k: v for k, v in d.items() if k != "checks"} | {"checks": []})
    write_text(LEDGER, json.dumps(led, indent=1) + "\n")


if __name__ == "__main__":
    main()
