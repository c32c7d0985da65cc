"""Re-create tests/data/artifacts/*.npz and the ``artifacts`` object of tests/data/synthetic_ledger.json.

The synthetic ledger's report needs saved trajectories like a real ledger run's: the paper's three figure
scenarios (shortened to t_end = 4 so the files stay small) and the fixture's witness scenario, simulated by
:func:`proofs_numeric.artifacts.save_artifacts`. Run from the repository root after a change to the
simulator or the artifact format::

    PYTHONPATH=. python tests/data/make_synthetic_artifacts.py
"""
from __future__ import annotations

import json
import shutil
from pathlib import Path

from flexflock_base.atomic import write_text
from flexflock_ref import load_scenario
from proofs_numeric.artifacts import FIGURE_SCENARIOS, SampleGrid, save_artifacts

HERE = Path(__file__).resolve().parent
LEDGER = HERE / "synthetic_ledger.json"
SHORT = {"t_end": 4.0, "samples": 41}


def main() -> None:
    led = json.loads(LEDGER.read_text())
    led.pop("artifacts", None)
    shutil.rmtree(HERE / "artifacts", ignore_errors=True)
    figs = {role: load_scenario(name).with_overrides(**SHORT) for role, name in FIGURE_SCENARIOS.items()}
    led["artifacts"] = save_artifacts(led, HERE, grid=SampleGrid(early_count=40), figure_scenarios=figs)
    write_text(LEDGER, json.dumps(led, indent=1) + "\n")
    print(json.dumps(led["artifacts"], indent=1))


if __name__ == "__main__":
    main()
