"""The natively compiled DAE (flexflock_ref.native.build): same values, same CVODES run, disk cache."""
from __future__ import annotations

import subprocess
import sys
import textwrap

import casadi as ca
import numpy as np
import pytest

from flexflock_ref.native import build as compiled
from flexflock_ref.native.build import cache_key, compiled_dae, native_available

pytestmark = pytest.mark.skipif(not native_available(), reason="gcc not on PATH")

from tests.paths import ROOT


def small_ode(k: float = 1.0) -> ca.Function:
    """A stiff-ish nonlinear ODE (4 states, 3 parameters) using exp, tanh, sqrt."""
    x, p = ca.SX.sym("x", 4), ca.SX.sym("p", 3)
    rhs = ca.vertcat(
        -p[0] * x[0] + ca.exp(-x[1] ** 2) * x[2],
        ca.tanh(x[0] - x[3]) - p[1] * x[1],
        -50.0 * k * (x[2] - ca.sqrt(1 + x[0] ** 2)) + p[2] * x[3],
        x[0] * x[1] - ca.sqrt(1 + x[3] ** 2) * p[2],
    )
    return ca.Function("small", [x, p], [rhs], ["x", "p"], ["ode"])


X0 = [0.5, -0.3, 1.2, 0.1]
P0 = [1.3, 0.7, 0.4]
OPTS = {"abstol": 1e-12, "reltol": 1e-10, "max_num_steps": 100_000}


def test_outputs_match_sx(tmp_path):
    f = small_ode()
    F = compiled_dae(f, cache_dir=tmp_path)
    assert F.class_name() == "External"
    assert list(F.name_in()) == list(ca.dyn_in()) and list(F.name_out()) == list(ca.dyn_out())
    rng = np.random.default_rng(0)
    for _ in range(25):
        x, p = rng.normal(size=4) * 2, rng.uniform(0.1, 3, size=3)
        want = f(x=x, p=p)["ode"].full()
        got = F(x=x, p=p)["ode"].full()
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-300)


def test_cvodes_uses_the_compiled_jacobian(tmp_path):
    f = small_ode()
    F = compiled_dae(f, cache_dir=tmp_path)
    grid = np.linspace(0, 2, 21)[1:].tolist()
    x, p = ca.SX.sym("x", 4), ca.SX.sym("p", 3)
    ref = ca.integrator("ref", "cvodes", {"x": x, "p": p, "ode": f(x, p)}, 0.0, grid, OPTS)
    nat = ca.integrator("nat", "cvodes", F, 0.0, grid, OPTS)
    want = ref(x0=X0, p=P0)["xf"].full()
    got = nat(x0=X0, p=P0)["xf"].full()
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)
    # CVODES evaluates the library's own daeF and jacF (External.factory found them by name) ...
    assert nat.get_function("daeF").class_name() == "External"
    assert nat.get_function("jacF").class_name() == "External"
    # ... ran BDF with Newton iterations on that Jacobian, and took the very same steps as with the
    # exact SX Jacobian (a finite-difference or wrong Jacobian would change the Newton history)
    s, r = nat.stats(), ref.stats()
    assert s["n_call_jacF"] > 0 and s["nlinsetups"] > 0 and s["nniters"] > 0
    for k in ("nsteps", "nniters", "n_call_jacF", "n_call_daeF", "nlinsetups"):
        assert s[k] == r[k], k


def test_no_jacobian_means_an_error_not_finite_differences(tmp_path):
    """Why the library must carry jacF: without any derivative CasADi refuses to build CVODES."""
    dae = compiled.standard_dae(small_ode())
    cg = ca.CodeGenerator("plain", {"with_header": False})
    cg.add(dae)
    so = tmp_path / "plain.so"
    subprocess.run(["gcc", "-shared", "-fPIC", "-O0", "-x", "c", "-", "-o", str(so), "-lm"],
                   input=cg.dump().encode(), check=True)
    with pytest.raises(RuntimeError, match="Jacobian"):
        ca.integrator("i", "cvodes", ca.external(dae.name(), str(so)), 0.0, [1.0], OPTS)


def test_cache_hit_and_key(tmp_path, monkeypatch):
    f = small_ode()
    F1 = compiled_dae(f, cache_dir=tmp_path)
    libs = sorted(tmp_path.glob("*.so"))
    assert [q.name for q in libs] == [f"{cache_key(f)}.so"]
    mtime = libs[0].stat().st_mtime_ns

    def no_compiler(*args, **kwargs):
        raise AssertionError("gcc must not run on a cache hit")

    monkeypatch.setattr(subprocess, "run", no_compiler)
    compiled._LOADED.clear()  # as in a fresh process
    F2 = compiled_dae(f, cache_dir=tmp_path)  # fast path (.idx)
    for idx in tmp_path.glob("*.idx"):
        idx.unlink()
    compiled._LOADED.clear()
    F3 = compiled_dae(f, cache_dir=tmp_path)  # full path: regenerates the C, finds the .so
    assert libs[0].stat().st_mtime_ns == mtime
    x = np.array(X0)
    for F in (F2, F3):
        np.testing.assert_array_equal(F(x=x, p=P0)["ode"].full(), F1(x=x, p=P0)["ode"].full())
    monkeypatch.undo()

    g = small_ode(k=2.0)
    assert cache_key(g) != cache_key(f)
    assert cache_key(f, flags=("-O2",)) != cache_key(f)
    compiled_dae(g, cache_dir=tmp_path)
    assert len(list(tmp_path.glob("*.so"))) == 2
    assert not [q for q in tmp_path.iterdir() if q.suffix not in (".so", ".idx", ".sha256")]


def test_nothing_left_in_cwd_and_default_dir(tmp_path, monkeypatch):
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    monkeypatch.setenv("FLEXFLOCK_CACHE", str(tmp_path / "cache"))
    assert compiled.default_cache_dir() == tmp_path / "cache" / "compiled"
    compiled_dae(small_ode(k=3.0))
    assert list(cwd.iterdir()) == []
    assert len(list((tmp_path / "cache" / "compiled").glob("*.so"))) == 1
    monkeypatch.delenv("FLEXFLOCK_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert compiled.default_cache_dir() == (tmp_path / "xdg" / "flexflock" / "compiled").resolve()


def test_compiler_missing_or_failing(tmp_path, monkeypatch):
    f = small_ode(k=4.0)
    with pytest.raises(RuntimeError, match="gcc failed .*no-such-option"):
        compiled_dae(f, cache_dir=tmp_path, flags=("-fno-such-option",))
    assert list(tmp_path.iterdir()) == []  # the temporary library was removed
    monkeypatch.setattr(compiled, "COMPILER", "no-such-cc-xyz")
    assert not native_available()
    with pytest.raises(RuntimeError, match="no-such-cc-xyz"):
        compiled_dae(f, cache_dir=tmp_path)


def test_two_processes_racing(tmp_path):
    code = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(ROOT)!r})
        from pathlib import Path
        from tests.flexflock_ref.native.test_compiled import small_ode, X0, P0
        from flexflock_ref.native.build import compiled_dae
        F = compiled_dae(small_ode(k=5.0), cache_dir=Path({str(tmp_path)!r}))
        print(float(F(x=X0, p=P0)["ode"][0]))
    """)
    procs = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
             for _ in range(2)]
    outs = [p.communicate(timeout=60) for p in procs]
    assert all(p.returncode == 0 for p in procs), [o[1].decode()[-2000:] for o in outs]
    assert outs[0][0] == outs[1][0]
    assert len(list(tmp_path.glob("*.so"))) == 1
    assert not [q for q in tmp_path.iterdir() if q.suffix not in (".so", ".idx", ".sha256")]


def test_racing_processes_compile_once(tmp_path):
    """Two processes that need the same library at once: one runs the compiler, the other waits for it
    (a compiler made slow so that the two requests overlap; without the lock both would compile)."""
    log = tmp_path / "compiler.log"
    slow = tmp_path / "slow-gcc"
    slow.write_text(f"#!/bin/sh\necho run >> {log}\nsleep 2\nexec gcc \"$@\"\n")
    slow.chmod(0o755)
    cache = tmp_path / "cache"
    code = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(ROOT)!r})
        from pathlib import Path
        from tests.flexflock_ref.native.test_compiled import small_ode, X0, P0
        from flexflock_ref.native import build as compiled
        compiled.COMPILER = {str(slow)!r}
        F = compiled.compiled_dae(small_ode(k=6.0), cache_dir=Path({str(cache)!r}))
        print(float(F(x=X0, p=P0)["ode"][0]))
    """)
    procs = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
             for _ in range(2)]
    outs = [p.communicate(timeout=120) for p in procs]
    assert all(p.returncode == 0 for p in procs), [o[1].decode()[-2000:] for o in outs]
    assert outs[0][0] == outs[1][0]
    assert log.read_text().split() == ["run"]
    assert len(list(cache.glob("*.so"))) == 1
    assert not [q for q in cache.iterdir() if q.suffix not in (".so", ".idx", ".sha256")]  # no lock file left
