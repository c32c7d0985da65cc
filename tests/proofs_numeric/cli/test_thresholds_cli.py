"""``flexflock thresholds``: the thresholds section on its own, its JSON after each case, --into / --from."""
from proofs_numeric.searches.thresholds import DecisionRule


def test_the_thresholds_command_writes_each_case(tmp_path, monkeypatch):
    """``flexflock thresholds`` runs only the thresholds section (a small planted profile, in-process) and
    puts the entries into a ledger with --into."""
    import json

    from flexflock.cli import main
    from proofs_numeric.searches import section

    small = section.ThresholdProfile(((4, "quadratic"),), DecisionRule(n_uniform=6, rel_width=0.3, targeted=None,
                                                                       n_above=6))
    monkeypatch.setitem(section.THRESHOLD_PROFILES, "quick", small)
    ledger = tmp_path / "ledger.json"
    other = {"claim": "repair_thm2_rational_feasible", "graph": "radius", "n": 4, "field": "quadratic",
             "potential": "rational", "lambda_c_lo": 0.1, "lambda_c_hi": 0.2}
    old = {"claim": "repair_thm1_feasible", "graph": "complete", "n": 4, "field": "quadratic",
           "potential": "quadratic", "lambda_c_lo": 0.0, "lambda_c_hi": 1.0}
    ledger.write_text(json.dumps({"claims": [], "manifest": {"profile": "quick"}, "thresholds": [old, other]}))
    out = tmp_path / "th.json"
    assert main(["thresholds", "--serial", "--json", str(out), "--into", str(ledger)]) == 0
    got = json.loads(out.read_text())
    assert got["finished"] == got["cases"] == 1 and got["thresholds"][0]["n"] == 4
    led = json.loads(ledger.read_text())
    assert led["thresholds"][0]["lambda_c_hi"] == got["thresholds"][0]["lambda_c_hi"]
    assert led["thresholds"][1:] == [other]          # the same case replaced, another case kept
    assert led["manifest"]["thresholds_run"]["cases"] == [[4, "quadratic"]]
    assert main(["thresholds", "--cases", "4:quartic"]) == 2
    led2 = tmp_path / "ledger2.json"
    led2.write_text(json.dumps({"claims": []}))
    assert main(["thresholds", "--from", str(out), "--into", str(led2)]) == 0      # a partial run's file, no run
    assert json.loads(led2.read_text())["thresholds"] == got["thresholds"]
    src = json.loads(led2.read_text())["manifest"]["thresholds_run"]["source"]
    assert src["status"] == "current" and src["commit"] == got["commit"]          # same code: its provenance
    assert main(["thresholds", "--from", str(led2), "--into", str(led2)]) == 0    # a ledger has "thresholds" too
    assert json.loads(led2.read_text())["manifest"]["thresholds_run"]["source"]["status"] == "unknown"  # no hash
    assert main(["thresholds", "--from", str(ledger)]) == 2                       # --from needs --into
