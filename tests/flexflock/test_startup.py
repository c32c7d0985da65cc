"""Start-up (issue 24): with the model in the cache, the hot commands import neither sympy nor the SciPy parts
they do not use; a cold cache derives the model (sympy) and stores it; malformed input is refused before
any numeric library but numpy is imported.

Each command runs in a fresh interpreter (``sys.modules`` is per process) on a cache folder of its own.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

SCENARIO = "paper_static_asp_cubic"
#: runs flexflock's main in this interpreter, then reports its exit code and which heavy modules it imported
_PROBE = """
import json, sys
from flexflock.cli import main
try:
    code = main(sys.argv[1:])
except SystemExit as exc:
    code = exc.code
heavy = ("sympy", "scipy", "scipy.integrate", "scipy.optimize", "scipy.spatial", "scipy.sparse", "scipy.linalg",
         "casadi", "analysis.model", "analysis.codegen")
print(json.dumps({"code": code, "loaded": [m for m in heavy if m in sys.modules]}), file=sys.stderr)
"""


def _run(args, cache: Path) -> dict:
    env = {**os.environ, "FLEXFLOCK_CACHE": str(cache)}
    p = subprocess.run([sys.executable, "-c", _PROBE, *map(str, args)], capture_output=True, text=True, env=env,
                       check=False, timeout=600)
    out = json.loads(p.stderr.strip().splitlines()[-1])
    out["stderr"] = p.stderr
    return out


def _euler_trace(path: Path, steps: int = 20, dt: float = 0.05) -> Path:
    """The reference's own forward-Euler map of the scenario (the trace `check --scheme euler` accepts)."""
    from flexflock_ref.oracle.stepping import reference_rollout
    from flexflock_ref.oracle.view import load_view
    view = load_view(SCENARIO)
    roll = reference_rollout(view, "euler", dt, 1, steps)
    cols = ["t"] + [f"{q}_{i}" for q in ("x", "y", "theta") for i in range(view.n)]
    rows = np.hstack([dt * np.arange(steps + 1)[:, None], roll.x, roll.y, roll.theta])
    path.write_text(",".join(cols) + "\n" + "\n".join(",".join(repr(float(v)) for v in r) for r in rows) + "\n")
    return path


@pytest.fixture(scope="module")
def warm(tmp_path_factory):
    """A cache folder in which a first (cold) simulate derived the model, and that first run's result."""
    cache = tmp_path_factory.mktemp("cache")
    out = tmp_path_factory.mktemp("out")
    first = _run(["simulate", SCENARIO, "-o", out / "cold.npz", "--no-progress"], cache)
    return cache, out, first


def test_a_cold_cache_derives_the_model_and_stores_it(warm):
    cache, out, first = warm
    assert first["code"] == 0, first["stderr"]
    assert "sympy" in first["loaded"]  # derived: the cache was empty
    entries = list((cache / "lowered").glob("*.json"))
    assert len(entries) == 1 and json.loads(entries[0].read_text())["value"]["names"] == ["cubic", "asp", "quadratic"]
    assert (out / "cold.npz").is_file()


def test_simulate_with_the_model_cached_imports_no_sympy_and_no_unused_scipy(warm):
    cache, out, _ = warm
    got = _run(["simulate", SCENARIO, "-o", out / "warm.npz", "--no-progress"], cache)
    assert got["code"] == 0, got["stderr"]
    assert not {"sympy", "analysis.model", "analysis.codegen"} & set(got["loaded"]), got["loaded"]
    # N = 5 on a static graph: no event to locate, no k-d tree, no sparse graph algebra
    assert not {"scipy.integrate", "scipy.optimize", "scipy.spatial", "scipy.sparse"} & set(got["loaded"])
    with np.load(out / "warm.npz") as a, np.load(out / "cold.npz") as b:
        assert np.array_equal(a["x"], b["x"]) and np.array_equal(a["theta"], b["theta"])  # same kernels


def test_check_with_the_model_cached_imports_no_sympy(warm, tmp_path):
    cache, _, _ = warm
    trace = _euler_trace(tmp_path / "euler.csv")
    first = _run(["check", trace, "--scenario", SCENARIO, "--scheme", "euler"], cache)  # the mistakes' models
    assert first["code"] == 0, first["stderr"]
    got = _run(["check", trace, "--scenario", SCENARIO, "--scheme", "euler"], cache)
    assert got["code"] == 0, got["stderr"]
    assert not {"sympy", "analysis.model", "analysis.codegen"} & set(got["loaded"]), got["loaded"]


def test_eval_with_the_model_cached_imports_no_sympy(warm, tmp_path):
    cache, _, _ = warm
    state = tmp_path / "state.json"
    state.write_text(json.dumps({"format": "flexflock-state", "version": 1, "x": [0.0, 1.0, 2.0, 0.5, -1.0], "y": [0.0, 1.0, -1.0, 2.0, 0.5],
                                 "theta": [0.0, 0.5, 1.0, -1.0, 2.0]}))
    got = _run(["eval", "--scenario", SCENARIO, "--state", state, "-o", tmp_path / "q.json"], cache)
    assert got["code"] == 0, got["stderr"]
    assert "sympy" not in got["loaded"], got["loaded"]


def test_a_malformed_scenario_is_refused_before_casadi_scipy_or_sympy(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[model]\nlambda = "large"\n[initial]\nx = [0.0, 1.0]\ny = [0.0, 1.0]\ntheta = [0.0, 0.0]\n')
    got = _run(["simulate", bad, "-o", tmp_path / "o.npz"], tmp_path / "cache")
    assert got["code"] == 2 and "model.lambda" in got["stderr"]
    assert got["loaded"] == [], got["loaded"]


def test_a_damaged_cache_entry_is_derived_again(warm, tmp_path):
    cache, _, _ = warm
    own = tmp_path / "cache"
    own.mkdir()
    (own / "lowered").mkdir()
    entry = next((cache / "lowered").glob("*.json"))
    record = json.loads(entry.read_text())  # the cache's record (flexflock_base.cache) around the entry
    data = record["value"]
    data["functions"]["edge"] = data["functions"]["edge"][:-40]  # torn: its SHA-256 no longer matches
    (own / "lowered" / entry.name).write_text(json.dumps(record))
    got = _run(["simulate", SCENARIO, "-o", tmp_path / "r.npz", "--no-progress"], own)
    assert got["code"] == 0, got["stderr"]
    assert "sympy" in got["loaded"]  # a miss: derived again ...
    assert json.loads((own / "lowered" / entry.name).read_text())["value"]["sha256"] == data["sha256"]  # rewritten


def test_the_catalog_names_the_tables_of_the_equations():
    from analysis import catalog
    from analysis.field import BUILTIN_FIELDS
    from analysis.model import PARAMS
    from analysis.potential import POTENTIALS
    from analysis.spacing import POLICIES
    assert set(catalog.BUILTIN_FIELD_NAMES) == set(BUILTIN_FIELDS)
    assert catalog.POLICY_ADAPTIVE == {k: p.adaptive for k, p in POLICIES.items()}
    assert catalog.POTENTIAL_NEEDS_R == {k: p.needs_r for k, p in POTENTIALS.items()}
    assert catalog.PARAM_NAMES == tuple(str(s) for s in PARAMS)


def test_a_lowered_model_matches_the_derived_one_and_pickles_by_name():
    import pickle

    from analysis.codegen import kernels
    from analysis.model import build_model
    from flexflock_ref.models import model_of
    low, sym = model_of("cubic", "asp", "log_barrier"), build_model("cubic", "asp", "log_barrier")
    assert (low.key, low.name, low.needs_r, low.adaptive) == (sym.key, sym.name, True, True)
    args = ([0.0, 0.0], [1.0, 1.5], 2.2, [2.0, 0.5, 1.0, 8.0])
    assert all(np.array_equal(np.asarray(a), np.asarray(b))
               for a, b in zip(low.kernels.edge(*args), kernels(sym).edge(*args)))
    assert pickle.loads(pickle.dumps(low)) == low
    assert low.field.J == sym.field.J  # the symbolic side is still there when asked for


def test_a_bad_check_flag_is_refused_before_casadi(tmp_path):
    got = _run(["check", tmp_path / "t.csv", "--scenario", SCENARIO, "--dt", "0.1"], tmp_path / "cache")
    assert got["code"] == 2 and "--dt" in got["stderr"]
    assert got["loaded"] == [], got["loaded"]
