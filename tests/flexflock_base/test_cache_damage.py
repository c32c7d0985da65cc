"""A damaged cache entry is a miss: removed, recomputed, one line on stderr -- never a wrong value, a traceback or
a crash. Each kind of damage (truncated, flipped bytes, another entry's file, empty, a directory in its place)
on each namespace: the JSON namespaces (equations, bounds, ledger, lowered) and the compiled libraries (the CasADi DAE
library and its index, the topology kernels, the ARKODE library), plus the end-to-end case of the issue: every
library of a run truncated to half its size (which used to kill `flexflock simulate` with SIGBUS)."""
from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from flexflock_base import cache
from tests.paths import ROOT

KINDS = ("truncated", "flipped", "wrong_file", "empty", "directory")
JSON_NAMESPACES = ("equations", "bounds", "ledger", "lowered")


def damage(path: Path, kind: str, other: Path | None = None) -> None:
    """Damage the file ``path`` in the way ``kind`` names (``other``: the file of another entry)."""
    data = path.read_bytes()
    if kind == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif kind == "flipped":
        mid = len(data) // 2
        path.write_bytes(data[:mid] + bytes([data[mid] ^ 0xFF]) + data[mid + 1:])
    elif kind == "wrong_file":
        shutil.copyfile(other, path)
    elif kind == "empty":
        path.write_bytes(b"")
    elif kind == "directory":
        path.unlink()
        path.mkdir()
        (path / "junk").write_text("x")
    else:
        raise AssertionError(kind)


def _one_removal_line(err: str, path: Path) -> None:
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and str(path) in lines[0] and "removed" in lines[0], err
    assert "Traceback" not in err


@pytest.mark.parametrize("namespace", JSON_NAMESPACES)
@pytest.mark.parametrize("kind", KINDS)
def test_damaged_json_entry_is_a_miss(tmp_path, monkeypatch, capsys, namespace, kind):
    monkeypatch.setenv("FLEXFLOCK_CACHE", str(tmp_path))
    k1, k2 = cache.key(namespace, 1), cache.key(namespace, 2)
    value = {"claims": [{"id": "thm1", "verdict": "PROVED", "x": [0.1, 1e-300, 3]}], "n": 7}
    cache.put(namespace, k1, value)
    cache.put(namespace, k2, {"claims": [], "n": 8})  # a valid entry of the same namespace, another key
    path = tmp_path / namespace / f"{k1}.json"
    assert cache.get(namespace, k1) == value
    damage(path, kind, other=tmp_path / namespace / f"{k2}.json")
    capsys.readouterr()
    assert cache.get(namespace, k1) is None  # a miss, never the other entry's value
    _one_removal_line(capsys.readouterr().err, path)
    assert not path.exists()
    cache.put(namespace, k1, value)  # recomputed and stored again (a directory in the way is gone)
    assert cache.get(namespace, k1) == value
    assert cache.get(namespace, k2) == {"claims": [], "n": 8}


def test_an_entry_of_the_older_format_is_foreign(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("FLEXFLOCK_CACHE", str(tmp_path))
    k = cache.key("old")
    (tmp_path / "ledger").mkdir()
    (tmp_path / "ledger" / f"{k}.json").write_text('{"schema": "flexflock-ledger/1", "claims": []}')
    assert cache.get("ledger", k) is None
    assert "foreign" in capsys.readouterr().err


@pytest.mark.parametrize("kind", KINDS)
def test_damaged_equation_entry_is_recomputed_through_the_checks(tmp_path, monkeypatch, capsys, kind):
    from analysis import checks
    from analysis.printed import EQUATIONS
    monkeypatch.setenv("FLEXFLOCK_CACHE", str(tmp_path))
    eqs = [e for e in EQUATIONS if e.label in ("mu_dot", "e_dot")]
    first = [checks.check_equation(e, "quadratic") for e in eqs]
    entries = sorted((tmp_path / "equations").iterdir())
    assert len(entries) == 2
    damage(entries[0], kind, other=entries[1])
    capsys.readouterr()
    again = [checks.check_equation(e, "quadratic") for e in eqs]
    assert [[c.to_dict() for c in r] for r in again] == [[c.to_dict() for c in r] for r in first]
    _one_removal_line(capsys.readouterr().err, entries[0])


# ---- compiled libraries -----------------------------------------------------------------------------------------
compiled = pytest.importorskip("flexflock_ref.native.build")
needs_gcc = pytest.mark.skipif(not compiled.native_available(), reason="gcc not on PATH")


def _small_ode(k: float):
    import casadi as ca
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p", 1)
    return ca.Function("small", [x, p], [ca.vertcat(-p[0] * x[0] + k * ca.tanh(x[1]), x[0] - x[1] ** 3)],
                       ["x", "p"], ["ode"])


def _value(F) -> np.ndarray:
    return np.asarray(F(x=[0.3, -0.2], p=[1.5])["ode"].full()).ravel()


@needs_gcc
@pytest.mark.parametrize("target", ["library", "record", "index"])
@pytest.mark.parametrize("kind", KINDS)
def test_damaged_compiled_dae_is_rebuilt(tmp_path, capsys, target, kind):
    d = tmp_path / "compiled"
    expected = _value(compiled.compiled_dae(_small_ode(1.0), cache_dir=d))
    other = _value(compiled.compiled_dae(_small_ode(2.0), cache_dir=d))
    assert not np.array_equal(expected, other)
    key, key2 = compiled.cache_key(_small_ode(1.0)), compiled.cache_key(_small_ode(2.0))
    files = {"library": (d / f"{key}.so", d / f"{key2}.so"),
             "record": (d / f"{key}.so.sha256", d / f"{key2}.so.sha256")}
    if target == "index":  # the .idx files name the library to load: another one's would load the wrong code
        idx = sorted(d.glob("*.idx"))
        mine = next(p for p in idx if key in p.read_text())
        files["index"] = (mine, next(p for p in idx if p != mine))
    path, other_path = files[target]
    damage(path, kind, other=other_path)
    compiled._LOADED.clear()  # as in a fresh process
    capsys.readouterr()
    got = _value(compiled.compiled_dae(_small_ode(1.0), cache_dir=d))
    np.testing.assert_array_equal(got, expected)  # the right function, rebuilt or reloaded, never the other one
    err = capsys.readouterr().err
    assert len([line for line in err.splitlines() if line.strip()]) == 1 and "removed" in err, err
    compiled._LOADED.clear()
    capsys.readouterr()
    np.testing.assert_array_equal(_value(compiled.compiled_dae(_small_ode(1.0), cache_dir=d)), expected)
    assert capsys.readouterr().err == ""  # repaired: the next load is a clean hit


@needs_gcc
@pytest.mark.parametrize("kind", KINDS)
def test_damaged_library_of_another_loader_is_rebuilt(tmp_path, capsys, kind):
    """The ctypes-loaded libraries (topology kernels, ARKODE glue) go through the same verified load."""
    built = []

    def build(src):
        def make(out: Path) -> None:
            built.append(out.name)
            compiled.compile_library(src, out, ("-O0",))
        return make

    src_a = "int ff_answer(void) { return 42; }\n"
    src_b = "int ff_answer(void) { return 7; }\n"
    pa, pb = tmp_path / "topology_a.so", tmp_path / "topology_b.so"
    assert cache.load_native(pa, build=build(src_a), load=ctypes.CDLL).ff_answer() == 42
    assert cache.load_native(pb, build=build(src_b), load=ctypes.CDLL).ff_answer() == 7
    assert cache.load_native(pa, build=build(src_a), load=ctypes.CDLL).ff_answer() == 42
    assert built == ["topology_a.so", "topology_b.so"]  # the third load was a verified hit
    damage(pa, kind, other=pb)
    capsys.readouterr()
    assert cache.load_native(pa, build=build(src_a), load=ctypes.CDLL).ff_answer() == 42
    _one_removal_line(capsys.readouterr().err, pa)
    assert built[-1] == "topology_a.so" and len(built) == 3


def test_a_library_is_loaded_from_a_private_copy(tmp_path):
    """What the loader is given is not the cache file: a writer cutting the cache file short after the check
    cannot reach the mapped library."""
    seen = []
    lib = tmp_path / "x.so"

    def build(out: Path) -> None:
        out.write_bytes(b"\x7fELF not really")

    cache.load_native(lib, build=build, load=lambda f: seen.append((f, Path(f).read_bytes())))
    (f, data), = seen
    assert Path(f).resolve().parent != tmp_path.resolve() and data == lib.read_bytes()
    assert not Path(f).exists()  # removed once loaded
    assert oct(os.stat(Path(f).parent).st_mode & 0o777) == "0o700"


def with_lowered_models(cache_dir: Path, *models: tuple[str, str, str]) -> Path:
    """``cache_dir`` made holding the lowered ``models`` ((field, policy, potential), from the run's cache, where
    they are lowered first if missing) and nothing else: a command on them derives nothing with sympy and
    compiles every library itself. Returns ``cache_dir``. (An entry this process lowered into another cache is
    not copied: the command then derives that model, slower and the same.)"""
    from flexflock_ref.models import model_of
    (cache_dir / "lowered").mkdir(parents=True, exist_ok=True)
    for names in models:
        entry = f"{model_of(*names).entry_key}.json"
        if (cache.cache_root() / "lowered" / entry).is_file():
            shutil.copyfile(cache.cache_root() / "lowered" / entry, cache_dir / "lowered" / entry)
    return cache_dir


def _env(cache_dir: Path) -> dict:
    env = dict(os.environ)
    env["FLEXFLOCK_CACHE"] = str(cache_dir)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


@needs_gcc
@pytest.mark.slow
def test_truncated_libraries_of_a_compiled_run_are_rebuilt_not_sigbus(tmp_path):
    """The issue's case: every library in the cache cut to half its size, then a compiled run (a radius
    scenario above compiled_min_n agents: the topology kernels and, with SUNDIALS, the ARKODE library)."""
    from flexflock_ref.families import lattice_scenario
    from flexflock_ref.scenario import scenario_to_toml
    scen = tmp_path / "lattice.toml"
    scen.write_text(scenario_to_toml(lattice_scenario(45, t_end=0.2)))
    with_lowered_models(tmp_path / "c", ("quadratic", "asp", "quadratic"))  # the libraries alone are built here
    cmd = [sys.executable, "-m", "flexflock", "simulate", str(scen), "-o"]
    first = subprocess.run([*cmd, str(tmp_path / "a.npz")], capture_output=True, text=True, env=_env(tmp_path / "c"),
                           timeout=600, check=False)
    assert first.returncode == 0, first.stderr[-2000:]
    libs = sorted((tmp_path / "c" / "compiled").glob("*.so"))
    assert libs
    for lib in libs:
        lib.write_bytes(lib.read_bytes()[: lib.stat().st_size // 2])
    again = subprocess.run([*cmd, str(tmp_path / "b.npz")], capture_output=True, text=True, env=_env(tmp_path / "c"),
                           timeout=600, check=False)
    assert again.returncode == 0, (again.returncode, again.stderr[-2000:])  # was -7 (SIGBUS), exit 135 in a shell
    assert "Traceback" not in again.stderr
    removed = [line for line in again.stderr.splitlines() if "removed, rebuilding" in line]
    assert len(removed) == len(libs) and all("truncated" in line for line in removed), again.stderr
    with np.load(tmp_path / "a.npz") as a, np.load(tmp_path / "b.npz") as b:
        np.testing.assert_array_equal(a["x"], b["x"])


def test_the_ledger_key_covers_library_versions_and_the_machine(monkeypatch):
    """A ledger computed by other numeric libraries, or on another machine (its compiled code), is not reused."""
    from types import SimpleNamespace

    from flexflock_base import provenance
    from proofs_numeric.cli import verify as cli_verify
    args = SimpleNamespace(profile="quick", seed=0, claims=None, no_campaigns=False, scheduler=None, out="out")
    base = cli_verify._run_key(args)
    assert cli_verify._run_key(args) == base
    versions = provenance.versions()
    for lib in ("casadi", "scipy", "numpy", "python-flint", "cvxpy", "clarabel"):
        assert lib in versions
        monkeypatch.setattr(provenance, "versions", lambda lib=lib: dict(versions, **{lib: "0.0-other"}))
        assert cli_verify._run_key(args) != base, lib
        monkeypatch.undo()
    machine = provenance.machine_identity()
    for field in ("node", "machine", "cpu_flags", "compiler"):
        monkeypatch.setattr(provenance, "machine_identity", lambda field=field: dict(machine, **{field: "other"}))
        assert cli_verify._run_key(args) != base, field
        monkeypatch.undo()
