"""Campaign orchestration: seeds, serial == Dask LocalCluster, replayable witnesses, CLI errors."""
import json

import numpy as np
import pytest

from flexflock.cli import main
from flexflock_ref import load_scenario
from proofs_numeric.core.profiles import PROFILES
from proofs_numeric.core.verdict import Kind
from proofs_numeric.measures.robustness import run_claim
from proofs_numeric.model.claims import CLAIMS
from proofs_numeric.searches.campaign import plan, run_campaign, verdicts_of

TINY = {"claim_ids": ["thm1_convergence", "sim_faster_convergence"], "profile": PROFILES["quick"], "seed": 11, "budget": 3, "reps": 1,
            "progress": False}


def test_plan_seeds_are_spawned_and_stable():
    a = plan(["thm1_convergence", "lemma1_collision"], PROFILES["quick"].campaigns, 5)
    b = plan(["thm1_convergence", "lemma1_collision"], PROFILES["quick"].campaigns, 5)
    assert [t.task_id for t in a] == list(range(len(a)))
    assert [t.seed.spawn_key for t in a] == [t.seed.spawn_key for t in b]
    draws = [np.random.default_rng(t.seed).uniform() for t in a]
    assert len(set(draws)) == len(draws)


@pytest.fixture(scope="module")
def serial_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("falsify")
    return run_campaign(serial=True, out_dir=out, **TINY), out


@pytest.mark.slow
def test_serial_equals_local_cluster(serial_run):
    serial, _out = serial_run
    cluster = run_campaign(serial=False, **TINY)  # LocalCluster, 2 worker processes, loopback
    assert [r.task_id for r in cluster.results] == [r.task_id for r in serial.results]
    assert [r.outcome for r in cluster.results] == [r.outcome for r in serial.results]
    assert cluster.stats == serial.stats
    assert {c: w.robustness for c, w in cluster.witnesses.items()} == \
        {c: w.robustness for c, w in serial.witnesses.items()}


def test_falsified_verdicts_carry_replayable_witnesses(serial_run):
    res, out = serial_run
    verdicts = verdicts_of(res)
    assert any(v.kind is Kind.FALSIFIED for v in verdicts)
    assert {v.claim_id for v in verdicts} == set(TINY["claim_ids"])
    assert (out / "campaign_quick.json").is_file()
    for v in verdicts:
        stats = v.evidence.details["statistics"]
        assert set(stats) == {"nelder-mead", "random"}
        if v.kind is not Kind.FALSIFIED:
            continue
        w = v.evidence.witness
        for key in ("scenario_toml", "scenario_path", "rerun", "check", "robustness"):
            assert key in w
        assert w["robustness"] < 0 and w["robustness_tight"] < 0
        # the saved file alone reproduces the violation (convergence claims: on the confirmation horizon)
        assert run_claim(CLAIMS[v.claim_id], load_scenario(w["scenario_path"])).robustness < 0
        rec = json.loads((out / "witnesses" / f"{v.claim_id}.json").read_text())
        assert rec["claim"] == v.claim_id and rec["seeds"]["campaign_seed"] == 11


def test_cli_rejects_unknown_claim(capsys):
    assert main(["falsify", "no_such_claim", "--serial"]) == 2
    assert "no_such_claim" in capsys.readouterr().err
