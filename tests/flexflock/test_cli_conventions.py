"""One command line (issue 16 item 5): -o/--out for outputs, --json [PATH] meaning the same everywhere, an
example in every --help, the same built-in default field, flags checked by the rules of their TOML keys."""
from __future__ import annotations

import io
import json
from contextlib import redirect_stderr, redirect_stdout

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flexflock.cli import COMMANDS, build_parser, main
from flexflock_base.errors import InputError


def _parse(argv):
    return build_parser(argv).parse_args(argv)


@pytest.mark.parametrize("cmd", list(COMMANDS))
def test_every_help_has_an_example(cmd):
    out = io.StringIO()
    with redirect_stdout(out), pytest.raises(SystemExit) as exc:
        main([cmd, "--help"])
    assert exc.value.code == 0
    assert "example: flexflock " + cmd in " ".join(out.getvalue().split()), out.getvalue()


@pytest.mark.parametrize("argv, dest", [
    (["simulate", "S", "{o}"], "output"), (["codegen", "{o}"], "c"), (["verify", "{o}"], "out"),
    (["stationary", "{o}"], "out"), (["falsify", "{o}"], "out"), (["report", "L.json", "{o}"], "out")])
def test_out_is_spelled_the_same_everywhere(argv, dest):
    """-o and --out everywhere; the old spellings (simulate --output, codegen --c) still work."""
    spellings = ["-o", "--out"] + {"output": ["--output"], "c": ["--c"]}.get(dest, [])
    for flag in spellings:
        args = _parse([a for item in argv for a in ([flag, "target"] if item == "{o}" else [item])])
        assert getattr(args, dest) == "target", flag


@pytest.mark.parametrize("cmd", ["verify", "feasibility", "stationary", "falsify", "derive"])
def test_json_without_a_path_means_stdout(cmd):
    assert _parse([cmd, "--json"]).json == "-"
    assert _parse([cmd, "--json", "-"]).json == "-"
    assert _parse([cmd, "--json", "r.json"]).json == "r.json"
    assert _parse([cmd]).json is None
    assert _parse(["replay", "w.json", "--json"]).json == "-"


def test_default_field_is_cubic_everywhere():
    for cmd in ("derive", "feasibility", "stationary"):
        assert _parse([cmd]).field == "cubic", cmd


@pytest.mark.parametrize("key, value", [("model.lambda", -1.0), ("model.lambda", float("nan")),
                                        ("model.d_nom", 1e300), ("model.r", 0.0),
                                        ("initial.random.seed", -1), ("initial.random.seed", 10**30)])
def test_a_flag_is_refused_with_the_words_of_its_toml_key(key, value):
    """The flag's message is the scenario parser's own problem for that key (one rule, two spellings)."""
    from flexflock_ref.scenario import Scenario
    from proofs_numeric.cli.args import toml_rule
    d = {"initial": {"x": [0.0, 3.0], "y": [0.0, 0.5], "theta": [0.0, 0.0]}}
    if key.startswith("initial.random."):
        d["initial"] = {"random": {"n": 2, "seed": value, "box": [0.0, 5.0]}}
    else:
        d["model"] = {key.split(".")[1]: value}
    with pytest.raises(InputError) as from_toml:
        Scenario.from_dict(d, source="s.toml")
    with pytest.raises(InputError) as from_flag:
        toml_rule("--flag", key, value)
    assert from_flag.value.field == "--flag" and from_toml.value.field == key
    assert from_toml.value.problem in from_flag.value.problem
    assert toml_rule("--flag", key, 2 if key.endswith("seed") else 1.5) in (2, 1.5)  # a good value passes


def test_feasibility_json_to_stdout_and_to_a_file(tmp_path, capsys):
    assert main(["feasibility", "--n", "3", "--starts", "2", "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    target = tmp_path / "f.json"
    assert main(["feasibility", "--n", "3", "--starts", "2", "--json", str(target)]) == 0
    assert "lambda* <=" in capsys.readouterr().out  # with a path the text summary is still printed
    assert json.loads(target.read_text()) == printed


def test_stationary_files_appear_together_or_not_at_all(tmp_path, monkeypatch):
    """A failure in the second problem leaves no file of the first behind."""
    from proofs_numeric.cli import stationary as cli_stationary
    real = cli_stationary.analyse_problem
    calls = []

    def second_fails(prob, *a, **k):
        calls.append(prob.n)
        if len(calls) == 2:
            raise RuntimeError("planted failure")
        return real(prob, *a, **k)
    monkeypatch.setattr(cli_stationary, "analyse_problem", second_fails)
    out = tmp_path / "st"
    with pytest.raises(RuntimeError, match="planted"):
        main(["stationary", "--n", "3", "4", "--starts", "1", "-o", str(out)])
    assert calls == [3, 4]
    assert not out.exists() or not any(out.iterdir())
    monkeypatch.setattr(cli_stationary, "analyse_problem", real)
    assert main(["stationary", "--n", "3", "--starts", "1", "-o", str(out)]) == 0
    assert [p.name for p in out.iterdir()] == ["stationary_cubic_quadratic_asp_complete_n3_lam1.json"]


class _Accepted(Exception):
    """Raised in place of the work: the flags were accepted."""


def _accept(*a, **k):
    raise _Accepted


#: (subcommand, flag, the rest of the command line) whose values Hypothesis draws
_FLAGS = [("feasibility", f, ()) for f in ("--n", "--starts", "--seed", "--d-nom", "--field")] + \
         [("stationary", f, ()) for f in ("--lambda", "--d-nom", "--k-f", "--r", "--radius", "--n", "--starts",
                                          "--seed", "--delta", "--max-points", "--field")] + \
         [("falsify", f, ("--serial",)) for f in ("--budget", "--reps", "--seed")] + \
         [("falsify", "--scheduler", ()), ("verify", "--seed", ()), ("verify", "--claims", ()),
          ("verify", "--scheduler", ())]
_VALUES = st.one_of(st.integers(-10**40, 10**40).map(str), st.floats(allow_nan=True, allow_infinity=True).map(repr),
                    st.text(max_size=12), st.sampled_from(["0", "1", "2", "-0", "1e3", "1e-300", "x*y", "h:1", ","]))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(case=st.sampled_from(_FLAGS), value=_VALUES)
def test_generated_flag_values_are_refused_naming_the_flag_or_accepted(case, value, monkeypatch):
    """Any value of any flag: exit 2 with one line naming the flag, or the work starts; never a traceback."""
    from proofs_numeric.cli import falsify as cli_falsify
    from proofs_numeric.cli import feasibility as cli_feasibility
    from proofs_numeric.cli import stationary as cli_stationary
    from proofs_numeric.cli import verify as cli_verify
    for mod, name in ((cli_feasibility, "min_lambda"), (cli_stationary, "make_problem"),
                      (cli_falsify, "run_campaign"), (cli_verify, "run_ledger")):
        monkeypatch.setattr(mod, name, _accept)
    monkeypatch.setattr(cli_verify.cache, "get", lambda *a: None)
    cmd, flag, rest = case
    err, out = io.StringIO(), io.StringIO()
    with redirect_stderr(err), redirect_stdout(out):
        try:
            rc = main([cmd, *rest, flag, value])
        except _Accepted:
            return
        except SystemExit as exc:
            rc = exc.code
    lines = [ln for ln in err.getvalue().splitlines() if ln.strip()]
    assert rc == 2 and len(lines) == 1 and "Traceback" not in err.getvalue(), (rc, err.getvalue())
    assert flag in lines[0] or "expected one argument" in lines[0] or "unrecognized" in lines[0], lines[0]


def test_verify_json_without_a_path_prints_the_ledger(tmp_path, monkeypatch, capsys):
    """verify --json: the ledger on stdout instead of the table; nothing saved (no folder to save it in)."""
    from proofs_numeric.cli import verify as cli_verify
    tiny = {"schema": "flexflock-ledger/1", "summary": {"PROVED": 1}, "manifest": {},
            "claims": [{"id": "c", "results": [{"params": {}, "verdict": "PROVED", "summary": "s"}]}]}
    monkeypatch.setattr(cli_verify, "run_ledger", lambda *a, **k: json.loads(json.dumps(tiny)))
    monkeypatch.setattr(cli_verify.cache, "get", lambda *a: None)
    monkeypatch.setattr(cli_verify.cache, "put", lambda *a: None)
    monkeypatch.setattr(cli_verify, "save_artifacts", lambda *a, **k: pytest.fail("nothing is saved"))
    monkeypatch.chdir(tmp_path)
    assert main(["verify", "--json", "-o", str(tmp_path / "w")]) == 0
    assert json.loads(capsys.readouterr().out) == tiny
    assert list(tmp_path.iterdir()) == []
