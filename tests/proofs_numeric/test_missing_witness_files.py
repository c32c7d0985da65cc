"""A ledger reused from the cache names witness files its own run wrote; in another checkout they are missing,
and `flexflock verify` must recompute rather than lose the witnesses (found by a fresh clone reusing the
user's cache: the report then showed "scenario not saved" and a module name)."""
from __future__ import annotations

from proofs_numeric.artifacts import missing_witness_files


def _ledger(spec: str) -> dict:
    verdict = {"kind": "FALSIFIED", "checker": "c", "evidence": {"witness": {"scenario_path_standard": spec}}}
    return {"claims": [{"id": "x", "results": [{"verdict": "FALSIFIED", "params": {}, "verdicts": [verdict]}]}]}


def test_missing_witness_files_are_named_and_present_ones_are_not(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert missing_witness_files(_ledger("out/witnesses/w.toml"), tmp_path / "out") == ["out/witnesses/w.toml"]
    (tmp_path / "out" / "witnesses").mkdir(parents=True)
    (tmp_path / "out" / "witnesses" / "w.toml").write_text("")
    assert missing_witness_files(_ledger("out/witnesses/w.toml"), tmp_path / "out") == []
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "elsewhere" / "b.toml").write_text("")   # beside the ledger counts too
    assert missing_witness_files(_ledger("b.toml"), tmp_path / "elsewhere") == []


def test_texts_and_builtin_names_are_not_files(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert missing_witness_files(_ledger("[scenario]\nname = 'w'\n"), tmp_path) == []
    assert missing_witness_files(_ledger("paper_static"), tmp_path) == []
