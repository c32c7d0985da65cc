"""proofs_numeric.artifacts: the ledger run saves the trajectories the report draws (figures and witnesses).

Short scenarios stand in for the paper's figure runs, so these tests take seconds; the saved arrays are
compared with a direct simulation, the content hash catches a changed file, a second run reuses the files
without simulating, and a witness that cannot be replayed becomes a note.
"""
from __future__ import annotations

import numpy as np
import pytest

import flexflock_ref
from flexflock_base.errors import InputError, InvalidArgument
from flexflock_ref import load_scenario, scenario_to_toml, simulate
from proofs_numeric import artifacts as A

SHORT = {"t_end": 2.0, "samples": 21}
GRID = A.SampleGrid(early_count=10)


def _figs(t_end_standard=3.0):
    return {"fig1_flexible": load_scenario("paper_static_asp_cubic").with_overrides(**SHORT),
            "fig1_standard": load_scenario("paper_static_fixed_cubic").with_overrides(t_end=t_end_standard,
                                                                                      samples=31)}


def _ledger(witness_toml: str, verdict="FALSIFIED") -> dict:
    v = {"claim_id": "c", "params": {"n": 3}, "kind": verdict, "checker": "traces",
         "evidence": {"method": "m", "summary": "s", "witness": {"scenario_toml": witness_toml}, "tolerances": {}}}
    return {"claims": [{"id": "c", "results": [{"params": {"n": 3}, "verdict": verdict, "verdicts": [v]}]}]}


@pytest.fixture(scope="module")
def witness_toml():
    return scenario_to_toml(load_scenario("paper_static_asp_quadratic").with_overrides(**SHORT))


@pytest.fixture(scope="module")
def saved(tmp_path_factory, witness_toml):
    d = tmp_path_factory.mktemp("ledger")
    return d, A.save_artifacts(_ledger(witness_toml), d, grid=GRID, figure_scenarios=_figs())


def test_saved_arrays_equal_a_direct_simulation(saved, witness_toml):
    d, art = saved
    assert art["schema"] == A.SCHEMA and art["notes"] == []
    (w,) = art["witnesses"]
    assert w["claim_id"] == "c" and w["params"] == {"n": 3} and w["checker"] == "traces"
    tr = A.load_trajectory(d / w["path"], w["sha256"])
    sc = A._Runner(d / "x", d, GRID).scenario_from_text(witness_toml, "w")
    direct = simulate(sc, t_eval=A._grid(sc, GRID))
    assert np.array_equal(tr.t, direct.t) and np.allclose(tr.x, direct.x, rtol=0, atol=0)
    assert tr.meta["scenario"] == sc.name and tr.params["d_nom"] == sc.d_nom
    assert tr.t[1] < 1e-4     # the log-spaced early samples are there (switches happen early)


def test_compared_laws_share_one_horizon(saved):
    d, art = saved
    f, s = art["figures"]["fig1_flexible"], art["figures"]["fig1_standard"]
    assert f["t_end"] == s["t_end"] == 3.0
    assert A.load_trajectory(d / f["path"], f["sha256"]).t[-1] == 3.0


def test_npz_has_no_pickled_object(saved):
    d, art = saved
    for e in (*art["figures"].values(), *art["witnesses"]):
        with np.load(d / e["path"], allow_pickle=False) as z:
            assert all(z[k].dtype.kind != "O" for k in z.files)
    with pytest.raises(InvalidArgument):
        A.write_npz(d / "bad.npz", {"x": np.array([object()])}, {})


def test_changed_file_is_refused(saved, tmp_path):
    d, art = saved
    e = art["witnesses"][0]
    tr = A.load_trajectory(d / e["path"], e["sha256"])
    A.write_npz(tmp_path / "changed.npz", dict(tr.arrays, x=tr.x + 1e-12), tr.meta)
    with pytest.raises(InputError, match="differs from the hash"):
        A.load_trajectory(tmp_path / "changed.npz", e["sha256"])
    with pytest.raises(InputError, match="artifact missing"):
        A.load_trajectory(tmp_path / "none.npz", e["sha256"])


def test_second_run_reuses_files_and_a_changed_scenario_simulates(saved, witness_toml, monkeypatch):
    d, art = saved

    def no_sim(*a, **k):
        raise AssertionError("simulated although saved")
    monkeypatch.setattr(flexflock_ref, "simulate", no_sim)
    again = A.save_artifacts(_ledger(witness_toml), d, grid=GRID, figure_scenarios=_figs())
    assert again == art
    changed = witness_toml.replace("t_end = 2.0", "t_end = 1.5")
    out = A.save_artifacts(_ledger(changed), d, grid=GRID, figure_scenarios=_figs())
    assert out["witnesses"] == [] and "simulated although saved" in out["notes"][0]


def test_only_falsified_results_and_bad_witnesses_become_notes(tmp_path, witness_toml):
    art = A.save_artifacts(_ledger(witness_toml, verdict="SUPPORTED"), tmp_path, grid=GRID, figure_scenarios={})
    assert art["witnesses"] == [] and art["figures"] == {}
    bad = A.save_artifacts(_ledger("[model\nfield = 1\n"), tmp_path, grid=GRID, figure_scenarios={})
    assert bad["witnesses"] == [] and "not valid TOML" in bad["notes"][0]


def test_standard_companion_from_a_path_beside_the_ledger(tmp_path, witness_toml):
    (tmp_path / "w").mkdir()
    std = load_scenario("paper_static_fixed_quadratic").with_overrides(**SHORT)
    (tmp_path / "w" / "std.toml").write_text(scenario_to_toml(std))
    led = _ledger(witness_toml)
    led["claims"][0]["results"][0]["verdicts"][0]["evidence"]["witness"]["scenario_path_standard"] = "w/std.toml"
    art = A.save_artifacts(led, tmp_path, grid=GRID, figure_scenarios={})
    assert [w["key"] for w in art["witnesses"]] == ["scenario", "standard"] and art["notes"] == []
    assert art["witnesses"][1]["scenario"] == std.name


def test_verify_hook_writes_artifacts_beside_the_ledger(tmp_path, witness_toml, monkeypatch):
    """``flexflock verify --json DIR/ledger.json`` adds the ``artifacts`` object and DIR/artifacts/*.npz."""
    import argparse
    import json

    from proofs_numeric.cli import verify as cli_verify

    tiny = dict(_ledger(witness_toml), schema="flexflock-ledger/1", summary={}, manifest={})
    for c in tiny["claims"]:
        c["results"][0]["summary"] = "s"
    monkeypatch.setattr(cli_verify, "run_ledger", lambda *a, **k: json.loads(json.dumps(tiny)))
    monkeypatch.setattr(cli_verify.cache, "get", lambda *a: None)
    monkeypatch.setattr(cli_verify.cache, "put", lambda *a: None)
    # print_table's default stream is the sys.stdout of its import; under pytest that may be a closed capture
    monkeypatch.setattr(cli_verify, "print_table", lambda *a, **k: None)
    monkeypatch.setattr(cli_verify, "save_artifacts",
                        lambda led, d, **k: A.save_artifacts(led, d, grid=GRID, figure_scenarios=_figs(), **k))
    p = argparse.ArgumentParser()
    cli_verify.add_arguments(p)
    target = tmp_path / "run" / "ledger.json"
    assert cli_verify.run(p.parse_args(["--json", str(target), "--out", str(tmp_path / "w")])) == 0
    art = json.loads(target.read_text())["artifacts"]
    assert set(art["figures"]) == {"fig1_flexible", "fig1_standard"} and len(art["witnesses"]) == 1
    for e in (*art["figures"].values(), *art["witnesses"]):
        A.load_trajectory(target.parent / e["path"], e["sha256"])


def test_figures_simulated_during_the_run_are_not_simulated_again(tmp_path, witness_toml, monkeypatch):
    """``figure_artifacts`` (run by verify while its campaigns work) then ``save_artifacts(done=...)``: only the
    witness is simulated at the end, and the artifacts object is the one a single call gives."""
    done = A.figure_artifacts(tmp_path, grid=GRID, figure_scenarios=_figs())
    stems = []
    real = A._Runner.run
    monkeypatch.setattr(A._Runner, "run", lambda self, sc, stem: stems.append(stem) or real(self, sc, stem))
    art = A.save_artifacts(_ledger(witness_toml), tmp_path, grid=GRID, figure_scenarios=_figs(), done=done)
    assert stems == ["c"]
    monkeypatch.undo()
    assert art == A.save_artifacts(_ledger(witness_toml), tmp_path, grid=GRID, figure_scenarios=_figs())
    assert set(art["figures"]) == {"fig1_flexible", "fig1_standard"}


def test_witnesses_of_verdicts_known_early_are_made_once(tmp_path, witness_toml, monkeypatch):
    """``early_witnesses``: the witness of a FALSIFIED verdict known during the run is simulated then; at the end
    ``save_artifacts`` finds it (no second simulation) and lists it; a SUPPORTED verdict's witness is not made."""
    done = A.figure_artifacts(tmp_path, grid=GRID, figure_scenarios=_figs())
    led = _ledger(witness_toml)
    verdict = led["claims"][0]["results"][0]["verdicts"][0]
    A.early_witnesses(done, [dict(verdict, kind="SUPPORTED")])
    assert len(list((tmp_path / "artifacts").glob("c-*.npz"))) == 0
    A.early_witnesses(done, [verdict])
    assert len(list((tmp_path / "artifacts").glob("c-*.npz"))) == 1
    stems = []
    real = A._Runner.run
    monkeypatch.setattr(A._Runner, "run", lambda self, sc, stem: stems.append(stem) or real(self, sc, stem))
    def again(*a, **k):
        raise AssertionError("simulated a second time")
    monkeypatch.setattr(done.runner, "simulate", again)
    art = A.save_artifacts(led, tmp_path, grid=GRID, figure_scenarios=_figs(), done=done)
    assert stems == ["c"] and len(art["witnesses"]) == 1 and art["notes"] == []
