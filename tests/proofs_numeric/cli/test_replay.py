"""flexflock replay: a confirmed witness exits 1, a non-violating scenario exits 0, bad input exits 2."""
import json

from flexflock.cli import main
from flexflock_ref import load_scenario, scenario_to_toml


def test_replay_confirms_a_join_jump_and_rejects_a_quiet_run(tmp_path, capsys):
    sc = load_scenario("paper_switching_asp_cubic").with_overrides(t_end=0.5, samples=6)
    toml = tmp_path / "w.toml"
    toml.write_text(scenario_to_toml(sc))
    rec = tmp_path / "w.json"
    rec.write_text(json.dumps({"claim": "thm2_V_nonincreasing_across", "scenario_path": str(toml)}))
    assert main(["replay", str(rec)]) == 1          # V jumps at the first join: confirmed
    assert "CONFIRMED" in capsys.readouterr().out
    quiet = tmp_path / "q.toml"                      # a static complete graph never switches
    quiet.write_text(scenario_to_toml(load_scenario("paper_static_asp_quadratic").with_overrides(t_end=1.0,
                                                                                                  samples=11)))
    assert main(["replay", str(quiet), "--claim", "thm2_V_nonincreasing_across"]) == 0


def test_replay_bad_input(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    assert main(["replay", str(bad)]) == 2
    assert main(["replay", str(tmp_path / "missing.json")]) == 2
    bad.write_text(json.dumps({"claim": "no_such_claim", "scenario_path": str(bad)}))
    assert main(["replay", str(bad)]) == 2


def test_trace_check_names_are_those_of_check_trace():
    """replay refuses a record naming no trace check before it simulates; its list must be check_trace's."""
    from flexflock_ref import simulate
    from proofs_numeric.cli.replay import TRACE_CHECKS
    from proofs_numeric.measures.invariants import check_trace
    sc = load_scenario("paper_static_asp_quadratic").with_overrides(t_end=0.5, samples=6)
    assert set(check_trace(simulate(sc), sc)) == set(TRACE_CHECKS)


def test_replay_json_and_a_moved_witness_folder(tmp_path, capsys, monkeypatch):
    """--json prints the result as JSON; a record whose scenario path no longer resolves finds it beside itself."""
    sc = load_scenario("paper_static_asp_quadratic").with_overrides(t_end=1.0, samples=11)
    (tmp_path / "w.toml").write_text(scenario_to_toml(sc))
    rec = tmp_path / "w.json"
    rec.write_text(json.dumps({"claim": "thm2_V_nonincreasing_across", "scenario_path": "old/place/w.toml"}))
    monkeypatch.chdir(tmp_path.parent)
    assert main(["replay", str(rec), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["claim"] == "thm2_V_nonincreasing_across" and out["confirmed"] is False
