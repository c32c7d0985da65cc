"""Many traces per ``flexflock check`` call (issue 24), the command line's conventions (flexflock_base.commandline)
and the exit of ``flexflock ... | head`` (issue 23 item 5)."""
from __future__ import annotations

import contextlib
import io
import json
import subprocess
import sys

import pytest

from flexflock.cli import main
from flexflock_base.commandline import Range, distinct_outputs, json_target, not_an_input
from flexflock_base.errors import InputError
from flexflock_ref.oracle.batch import SEVERITY, expand_traces
from tests.planted import scenarios
from tests.planted.correct import Simulator as Correct
from tests.planted.omega_sign import Simulator as OmegaSign


def _cli(*args):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main([str(a) for a in args])
    assert "Traceback" not in err.getvalue()
    return rc, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def robot(tmp_path_factory):
    """The robot scenario and a folder of forward-Euler traces: two correct, one with omega's sign flipped."""
    d = tmp_path_factory.mktemp("batch")
    toml = scenarios.write(d, scenarios.ROBOT_N4, "robot_n4")
    runs = d / "runs"
    runs.mkdir()
    for name, sim in (("a_correct", Correct), ("b_correct", Correct), ("c_omega", OmegaSign)):
        s = sim(toml)
        t, Z = s.simulate_fixed("euler", 0.033)
        s.write_csv(runs / f"{name}.csv", t, Z)
    (runs / "notes.txt").write_text("not a trace")
    return toml, runs


def test_a_folder_of_traces_gives_a_line_each_a_summary_and_the_worst_exit(robot, tmp_path):
    toml, runs = robot
    report = tmp_path / "batch.json"
    rc, out, _ = _cli("check", runs, "--scenario", toml, "--scheme", "euler", "--json", report)
    lines = out.splitlines()
    assert rc == 3  # a known mistake is the worst outcome of the three
    assert "a_correct.csv: MATCH (exit 0): the reference's euler map at dt = 0.033" in lines[0]
    assert "b_correct.csv: MATCH (exit 0)" in lines[1]
    assert "c_omega.csv: KNOWN MISTAKE (exit 3): omega_sign" in lines[2]
    assert "summary: 3 traces" in out and "exit code of the call: 3" in out
    rep = json.loads(report.read_text())
    assert rep["format"] == "flexflock-check-batch" and rep["exit_code"] == 3
    assert [r["exit_code"] for r in rep["records"]] == [0, 0, 3]
    assert [r["fixed_step"]["mistake"] for r in rep["records"]] == [None, None, "omega_sign"]
    assert rep["summary"] == {"match": 2, "incomplete": 0, "known mistake": 1, "mismatch": 0}


def test_a_glob_and_a_file_name_the_same_traces_once(robot):
    toml, runs = robot
    got = expand_traces([str(runs / "a_correct.csv"), str(runs / "*.csv")])
    assert [p.rsplit("/", 1)[1] for p in got] == ["a_correct.csv", "b_correct.csv", "c_omega.csv"]
    rc, out, _ = _cli("check", runs / "*_correct.csv", "--scenario", toml, "--scheme", "euler")
    assert rc == 0 and out.count("MATCH (exit 0)") == 2


def test_without_scheme_the_batch_exits_with_the_mismatch(robot):
    toml, runs = robot
    rc, out, _ = _cli("check", runs, "--scenario", toml)
    assert rc == 1 and out.count("MISMATCH (exit 1)") == 3  # fixed-step traces vs the continuous reference


def test_one_trace_prints_its_full_report_and_json_as_before(robot, tmp_path):
    toml, runs = robot
    report = tmp_path / "one.json"
    rc, out, _ = _cli("check", runs / "a_correct.csv", "--scenario", toml, "--scheme", "euler", "--json", report)
    assert rc == 0 and out.startswith("trace ") and "invariants of the trace itself:" in out
    assert json.loads(report.read_text())["format"] == "flexflock-check"


def test_json_without_a_path_prints_the_records_on_stdout(robot):
    toml, runs = robot
    rc, out, _ = _cli("check", runs / "*_correct.csv", "--scenario", toml, "--scheme", "euler", "--json")
    assert rc == 0 and len(json.loads(out)["records"]) == 2


@pytest.mark.parametrize("spec, problem", [("empty", "is a directory without trace files"),
                                           ("none_*.csv", "pattern matches no trace file")])
def test_a_folder_or_pattern_without_traces_is_malformed_input(robot, tmp_path, spec, problem):
    toml, _ = robot
    (tmp_path / "empty").mkdir()
    rc, _, err = _cli("check", tmp_path / spec, "--scenario", toml)
    assert rc == 2 and problem in err and err.count("\n") == 1


def test_a_malformed_trace_stops_the_call_before_any_check(robot, tmp_path, monkeypatch):
    import flexflock_ref.oracle.cli_check as cli
    toml, runs = robot
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x_0\n0,1\n")
    ran = []
    monkeypatch.setattr(cli, "check_loaded", lambda *a, **k: ran.append(1))
    rc, _, err = _cli("check", runs / "a_correct.csv", bad, "--scenario", toml)
    assert rc == 2 and "bad.csv" in err and not ran


def test_the_worst_outcome_order():
    assert sorted(SEVERITY, key=SEVERITY.get) == [0, 4, 3, 1]


def test_the_output_is_not_an_input(tmp_path):
    src = tmp_path / "in.json"
    src.write_text("{}")
    with pytest.raises(InputError, match="is the STATE input itself"):
        json_target(str(src), inputs={"STATE": [str(src)]})
    assert json_target(str(tmp_path / "out.json"), inputs={"STATE": [str(src)]}) == tmp_path / "out.json"
    assert json_target("-") == "-" and json_target(None) is None
    with pytest.raises(InputError, match="also the output of -o"):
        distinct_outputs({"-o": tmp_path / "a.npz", "--csv": tmp_path / "a.npz"})
    not_an_input("-o", tmp_path / "x.npz", {"SCENARIO": "paper_static_asp_cubic"})  # a built-in name: no file


def test_a_range_refuses_nan_inf_and_the_open_ends():
    r = Range(0.0, 1.0, lo_closed=False)
    assert r.ok(1.0) and r.ok(1e-300) and not r.ok(0.0) and not r.ok(float("nan")) and not r.ok(float("inf"))
    with pytest.raises(InputError, match=r"--dt: must lie in \(0, 1\]"):
        r.check("--dt", 2.0)


def test_a_reader_that_goes_away_is_not_an_error():
    """`flexflock ... | head`: the pipe closes before the command writes; exit 0, nothing on stderr."""
    p = subprocess.Popen([sys.executable, "-m", "flexflock", "scenarios"], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE)
    p.stdout.close()  # before the interpreter has even started: its first write meets a closed pipe
    err = p.stderr.read().decode()
    assert p.wait(timeout=120) == 0, err
    assert err == ""


def test_a_folder_of_ros2_bags_is_a_batch_of_bags(robot, tmp_path):
    """Each bag (a folder with metadata.yaml) is one trace of the batch, replayed on its logged periods."""
    from tests.planted import correct as correct_mod
    from tests.planted import omega_sign, robot_bag
    toml, _ = robot
    bags = tmp_path / "bags"
    bags.mkdir()
    for name, mod in (("a_correct", correct_mod), ("b_omega", omega_sign)):
        sim = mod.Simulator(toml)
        st, Z = robot_bag.jittered_run(sim, t_end=1.0, seed=3)
        robot_bag.write_bag(bags / name, st, Z, 4)
    assert [p.rsplit("/", 1)[1] for p in expand_traces([str(bags)])] == ["a_correct", "b_omega"]
    rc, out, _ = _cli("check", bags, "--scenario", toml, "--topic", "/robot_{i}/odom", "--scheme", "euler")
    assert rc == 3, out
    assert "a_correct: MATCH (exit 0)" in out and "b_omega: KNOWN MISTAKE (exit 3): omega_sign" in out
