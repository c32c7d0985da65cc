"""The per-user content cache: one folder shared by every working directory, safe when processes race, and a
corrupt entry is a miss (never an exception, never a wrong value)."""
import json
import multiprocessing as mp
import os
import subprocess
import sys
from pathlib import Path

import pytest

from flexflock_base import cache
from tests.paths import ROOT


def _python(code: str, cwd, env_extra: dict) -> str:
    env = {k: v for k, v in os.environ.items() if k not in ("FLEXFLOCK_CACHE", "XDG_CACHE_HOME")}
    env.update(env_extra)
    env["PYTHONPATH"] = str(ROOT)
    out = subprocess.run([sys.executable, "-c", code], check=False, cwd=cwd, env=env, capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


@pytest.mark.parametrize("var", ["FLEXFLOCK_CACHE", "XDG_CACHE_HOME", "HOME"])
def test_one_cache_shared_by_every_working_directory(tmp_path, var):
    where = tmp_path / "cachehome"
    a, b = tmp_path / "checkout_a", tmp_path / "elsewhere" / "b"
    a.mkdir()
    b.mkdir(parents=True)
    env = {var: str(where)}
    _python("from flexflock_base import cache; cache.put('ns', cache.key('k', 1), {'v': [1, 2]})", a, env)
    value, root = _python("from flexflock_base import cache; import json; "
                          "print(json.dumps(cache.get('ns', cache.key('k', 1)))); print(cache.cache_root())",
                          b, env).splitlines()
    assert json.loads(value) == {"v": [1, 2]}
    expected = {"FLEXFLOCK_CACHE": where, "XDG_CACHE_HOME": where / "flexflock", "HOME": where / ".cache" / "flexflock"}
    assert Path(root) == expected[var].resolve()
    assert not (a / ".flexflock_cache").exists() and not (b / ".flexflock_cache").exists()


def _writer(args):
    root, k, n = args
    os.environ["FLEXFLOCK_CACHE"] = root
    big = {"writer": n, "payload": [n] * 20000}  # large enough that a torn write would be visible
    for _ in range(15):
        cache.put("race", k, big)
        got = cache.get("race", k)  # the entry exists from here on: a torn write would read as a miss (None)
        assert got is not None and got["payload"] == [got["writer"]] * 20000
    return n


def test_racing_writers_never_leave_a_torn_entry(tmp_path, monkeypatch):
    monkeypatch.setenv("FLEXFLOCK_CACHE", str(tmp_path))
    k = cache.key("same key for everyone")
    ctx = mp.get_context("spawn")  # separate processes, not threads
    with ctx.Pool(4) as pool:
        assert sorted(pool.map(_writer, [(str(tmp_path), k, n) for n in range(8)])) == list(range(8))
    final = cache.get("race", k)
    assert final["payload"] == [final["writer"]] * 20000
    leftovers = [p.name for p in (tmp_path / "race").iterdir() if p.name != f"{k}.json"]
    assert leftovers == []  # every temporary file was renamed into place


def test_corrupt_entries_are_misses(tmp_path, monkeypatch):
    monkeypatch.setenv("FLEXFLOCK_CACHE", str(tmp_path))
    k = cache.key("x")
    path = tmp_path / "ns" / f"{k}.json"
    for junk in (b"{\"trunc", b"\xff\xfe\x00garbage", b""):
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(junk)
        assert cache.get("ns", k) is None
    cache.put("ns", k, [1])
    assert cache.get("ns", k) == [1]


def test_a_corrupt_equation_entry_is_recomputed(tmp_path, monkeypatch):
    from analysis import checks
    from analysis.printed import EQUATIONS
    monkeypatch.setenv("FLEXFLOCK_CACHE", str(tmp_path))
    eq = next(e for e in EQUATIONS if e.label == "mu_dot")
    first = checks.check_equation(eq, "quadratic")
    (entry,) = (tmp_path / "equations").iterdir()
    for junk in ('[{"label": "mu_dot"}]', '{"not": "a list"}', "[1, 2]", "[]"):
        entry.write_text(junk)  # valid JSON of the wrong shape
        again = checks.check_equation(eq, "quadratic")
        assert [c.to_dict() for c in again] == [c.to_dict() for c in first]


def test_equation_cache_is_hit_from_another_directory(tmp_path, monkeypatch):
    from analysis import checks
    from analysis.printed import EQUATIONS
    monkeypatch.setenv("FLEXFLOCK_CACHE", str(tmp_path / "c"))
    eq = next(e for e in EQUATIONS if e.label == "e_dot")
    (tmp_path / "one").mkdir()
    (tmp_path / "two").mkdir()
    monkeypatch.chdir(tmp_path / "one")
    first = checks.check_equation(eq, "quadratic")

    def boom(*a, **k):
        raise AssertionError("recomputed although cached")

    monkeypatch.setattr(checks, "_check_equation", boom)
    monkeypatch.chdir(tmp_path / "two")
    assert [c.to_dict() for c in checks.check_equation(eq, "quadratic")] == [c.to_dict() for c in first]


def test_info_and_clear(tmp_path, monkeypatch, capsys):
    from flexflock_base import cli_cache
    monkeypatch.setenv("FLEXFLOCK_CACHE", str(tmp_path))
    cache.put("a", "k1", 1)
    cache.put("a", "k2", 2)
    cache.put("b", "k1", 3)
    info = cache.info()
    assert info["root"] == str(tmp_path.resolve())
    assert {n: s["entries"] for n, s in info["namespaces"].items()} == {"a": 2, "b": 1}

    class Args:
        clear, json = None, "-"   # --json without a path: stdout

    assert cli_cache.run(Args()) == 0
    assert json.loads(capsys.readouterr().out)["namespaces"]["a"]["entries"] == 2
    assert cache.clear("a") == 2 and cache.get("a", "k1") is None and cache.get("b", "k1") == 3
    assert cache.clear() == 1 and cache.info()["namespaces"] == {}
