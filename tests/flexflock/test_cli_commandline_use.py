"""Every subcommand takes its command-line conventions from :mod:`flexflock_base.commandline` itself (issue 23
item 5): ``cache --json [PATH]`` means what it means elsewhere, ``report -o`` is checked by the same rule, and
no module gets those names second-hand through ``proofs_numeric.cli.args``."""
from __future__ import annotations

import ast
import json

import pytest

from flexflock.cli import build_parser, main
from flexflock_base import commandline
from tests.paths import ROOT

PACKAGES = ("flexflock_base", "analysis", "flexflock_ref", "proofs_numeric", "reports", "flexflock")


def _public(module) -> set:
    return {n for n in vars(module) if not n.startswith("_")} - {"annotations"}


def second_hand(source: str) -> list[str]:
    """Names of :mod:`flexflock_base.commandline` that ``source`` imports from ``proofs_numeric.cli.args``."""
    names = _public(commandline)
    return [a.name for node in ast.walk(ast.parse(source)) if isinstance(node, ast.ImportFrom)
            and node.module == "proofs_numeric.cli.args" for a in node.names if a.name in names]


def test_the_detector_finds_a_planted_second_hand_import():
    assert second_hand("from proofs_numeric.cli.args import seed, emit_json, STDOUT\n") == ["emit_json", "STDOUT"]


def test_no_module_imports_the_conventions_second_hand():
    from proofs_numeric.cli import args
    assert not set(args.__all__) & _public(commandline), "cli/args re-exports flexflock_base.commandline"
    found = [(p.relative_to(ROOT).as_posix(), n) for top in PACKAGES for p in sorted((ROOT / top).rglob("*.py"))
             for n in second_hand(p.read_text())]
    assert found == []


def test_cache_json_means_what_it_means_elsewhere(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("FLEXFLOCK_CACHE", str(tmp_path / "cache"))
    assert build_parser(["cache", "--json"]).parse_args(["cache", "--json"]).json == commandline.STDOUT
    assert main(["cache", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["namespaces"] == {}
    out = tmp_path / "info.json"
    assert main(["cache", "--json", str(out)]) == 0
    assert json.loads(out.read_text())["root"] == str((tmp_path / "cache").resolve())


@pytest.mark.parametrize("argv, words", [(["cache", "--clear", "--json"], "--json"),
                                         (["cache", "--json", "info.txt"], ".json"),
                                         (["report", "ledger.json", "-o", "{file}"], "not a directory")])
def test_refusals_are_one_line_and_exit_2(argv, words, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("FLEXFLOCK_CACHE", str(tmp_path / "cache"))
    monkeypatch.chdir(tmp_path)
    (tmp_path / "a_file").write_text("x")
    assert main([a.replace("{file}", "a_file") for a in argv]) == 2
    err = capsys.readouterr().err
    assert words in err and len(err.strip().splitlines()) == 1, err
