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


_INTERRUPTED_RUN = """
import os, signal, sys, time
sys.path.insert(0, {root!r})
signal.signal(signal.SIGINT, signal.default_int_handler)  # a pytest-xdist worker passes SIGINT on ignored
from proofs_numeric.cli import thresholds as cli


def run_thresholds(tasks, *, on_entry, **_kw):  # the first case finishes (or not), then a Ctrl-C
    if {finish!r}:
        on_entry(0, {{"claim": "repair_thm1_feasible", "n": 4, "field": "quadratic", "status": "bracketed",
                     "lambda_c_lo": 0.27, "lambda_c_hi": 0.28, "simulations": 5, "wall_s": 1.0}})
    os.kill(os.getpid(), signal.SIGINT)
    time.sleep(20)


cli.run_thresholds = run_thresholds
from flexflock.cli import main
sys.exit(main(["thresholds", "--serial", "--json", {out!r}]))
"""


def _interrupted(tmp_path, out, finish: bool):
    import os
    import subprocess
    import sys

    from tests.paths import ROOT
    env = dict(os.environ, FLEXFLOCK_CACHE=str(tmp_path / "cache"))
    env.pop("PYTHONWARNINGS", None)
    code = _INTERRUPTED_RUN.format(root=str(ROOT), finish=finish, out=str(out))
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=False,
                          env=env, cwd=tmp_path)


def test_ctrl_c_names_the_finished_cases_it_keeps(tmp_path):
    """A Ctrl-C after a finished case: exit 130 and one line that names the --json file it keeps and how many
    cases it holds (it used to say "nothing written" with the file kept)."""
    import json
    out = tmp_path / "th.json"
    res = _interrupted(tmp_path, out, finish=True)
    assert res.returncode == 130, res.stderr
    got = json.loads(out.read_text())
    assert got["finished"] == 1 and len(got["thresholds"]) == 1
    assert res.stderr == (f"flexflock thresholds: interrupted; kept {out} (1 of {got['cases']} cases finished); "
                          "nothing else written\n")


def test_ctrl_c_before_any_case_writes_nothing_and_says_so(tmp_path):
    """A Ctrl-C before any case finished: "nothing written", and an earlier run's file is untouched."""
    out = tmp_path / "th.json"
    out.write_text('{"thresholds": [], "earlier": true}\n')
    res = _interrupted(tmp_path, out, finish=False)
    assert res.returncode == 130, res.stderr
    assert res.stderr == "flexflock thresholds: interrupted; nothing written\n"
    assert out.read_text() == '{"thresholds": [], "earlier": true}\n'
