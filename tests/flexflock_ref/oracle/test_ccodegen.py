"""Generated C: compiled with gcc -O2 -lm, run on point-oracle states, compared with the Python reference."""
from __future__ import annotations

import contextlib
import io
import shutil
import subprocess

import numpy as np
import pytest

from flexflock.cli import main
from flexflock_ref.oracle.pointoracle import PointOracle, load_view, random_states
from flexflock_ref.oracle.schemes import SCHEMES, step_function
from tests.planted import scenarios

RTOL = 1e-12   # the same expression graph evaluated by CasADi's VM and by compiled C

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None or shutil.which("make") is None,
                                reason="needs gcc and make")


def _build(tmp_path, scenario):
    out = tmp_path / "c"
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["codegen", "--c", str(out), "--scenario", str(scenario)]) == 0
    for name in ("flexflock.c", "flexflock.h", "flexflock_scenario.h", "example.c", "Makefile", "state0.txt"):
        assert (out / name).is_file(), name
    subprocess.run(["make", "-s", "CC=gcc", "CFLAGS=-O2"], cwd=out, check=True, capture_output=True, timeout=120)
    return out


def _run(exe_dir, z, p, dt=0.033) -> dict:
    text = (" ".join(repr(float(v)) for v in z) + "\n" + " ".join(repr(float(v)) for v in p) + "\n"
            + repr(float(dt)) + "\n")
    res = subprocess.run(["./example"], cwd=exe_dir, input=text, capture_output=True, text=True, timeout=30,
                         check=True)
    vals: dict = {}
    for line in res.stdout.splitlines():
        kind, idx, val = line.split()
        vals.setdefault(kind, {})[int(idx)] = float(val)
    return {k: np.array([d[i] for i in sorted(d)]) for k, d in vals.items()}


def _close(c, py):
    assert c.shape == py.shape, (c.shape, py.shape)
    scale = np.maximum(np.abs(py), 1e-300)
    return np.all(np.abs(c - py) <= RTOL * scale)


@pytest.mark.parametrize("text, name", [(scenarios.STATIC_N4, "static_n4"), (scenarios.PATH_N3, "path_n3")])
def test_generated_c_matches_python(tmp_path, text, name):
    toml = scenarios.write(tmp_path, text, name)
    exe = _build(tmp_path, toml)
    view = load_view(str(toml))
    orc = PointOracle(view)
    from analysis.system import build_system
    sysm = build_system(view.model, view.n, view.pairs)
    for st in random_states(view, 8, seed=5):
        pv = orc.evaluate(st)
        assert pv.edges == view.pairs  # static graph: the C closed loop uses the same edges
        c = _run(exe, pv.z, view.params)
        f_py = np.asarray(sysm.rhs(pv.z, view.params), dtype=float).reshape(-1)
        assert _close(c["v"], pv.v), (c["v"], pv.v)
        assert _close(c["omega"], pv.omega), (c["omega"], pv.omega)
        assert _close(c["f"], f_py), (c["f"], f_py)
        for scheme in SCHEMES:  # the generated step functions: the same discrete maps as check --scheme replays
            want = np.asarray(step_function(view.model, view.n, view.pairs, "reference", scheme)(
                pv.z, view.params, 0.01), dtype=float).reshape(-1)
            got = _run(exe, pv.z, view.params, 0.01)[f"step_{scheme}"]
            # a stage can leave the log barrier's domain (mu >= r) at a random state: nan in both, same places
            same_nan = np.array_equal(np.isnan(got), np.isnan(want))
            ok = ~np.isnan(want)
            assert same_nan and _close(got[ok], want[ok]), (scheme, got, want)


def test_example_runs_on_the_scenario_initial_state(tmp_path):
    toml = scenarios.write(tmp_path, scenarios.STATIC_N4, "static_n4")
    exe = _build(tmp_path, toml)
    res = subprocess.run(["./example", "state0.txt"], cwd=exe, capture_output=True, text=True, check=True)
    assert res.stdout.count("\nf ") + res.stdout.startswith("f ") == 3 * 4 + 6
    assert res.stdout.count("\nstep_rk4 ") == 3 * 4 + 6
    bad = subprocess.run(["./example"], cwd=exe, input="1 2 3\n", capture_output=True, text=True, check=False)
    assert bad.returncode == 2 and "need" in bad.stderr
