"""The oracle's own outcomes on extreme inputs: an incomplete comparison is never a match, --json is refused
before the check runs, non-finite eval values are null with a note, multi-file outputs are all or none."""
from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flexflock.cli import main
from flexflock_ref import load_scenario, simulate
from flexflock_ref.oracle import outputs
from flexflock_ref.oracle.report import CHECK_EXIT
from tests.bad_inputs import BASE, toml


def _run(*argv) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main([str(a) for a in argv])
    return rc, out.getvalue(), err.getvalue()


def _scenario(tmp_path: Path, name: str, **run) -> Path:
    d = json.loads(json.dumps(BASE))
    d["scenario"]["name"] = name
    d["run"].update({"t_end": 5.0, "samples": 51, **run})
    p = tmp_path / f"{name}.toml"
    p.write_bytes(toml(d))
    return p


def _csv(traj, path: Path) -> Path:
    n = traj.x.shape[1]
    head = ["t"] + [f"{q}_{i}" for q in ("x", "y", "theta") for i in range(n)]
    rows = [",".join(repr(float(v)) for v in (traj.t[k], *traj.x[k], *traj.y[k], *traj.theta[k]))
            for k in range(len(traj.t))]
    path.write_text("\n".join([",".join(head), *rows]) + "\n")
    return path


@pytest.fixture(scope="module")
def stopping(tmp_path_factory):
    """A scenario whose reference run stops at t ~ 0.14 (a collision event with on_range_reached = stop) and a
    trace of the same closed loop over [0, 5] (the run without the stopping rule)."""
    tmp = tmp_path_factory.mktemp("stop")
    stop = _scenario(tmp, "stops", collision_mu=2.5, on_range_reached="stop")
    full = _scenario(tmp, "full")
    traj = simulate(load_scenario(str(full)))
    assert traj.status == "ok"
    ref = simulate(load_scenario(str(stop)))
    assert ref.status == "stopped" and ref.t[-1] < 0.2, (ref.status, ref.t[-1])
    return stop, full, _csv(traj, tmp / "full.csv"), traj


def test_trace_beyond_a_stopped_reference_is_incomplete_not_match(stopping, tmp_path):
    stop, full, trace, _ = stopping
    rc, out, err = _run("check", trace, "--scenario", stop, "--json", tmp_path / "r.json")
    assert rc == CHECK_EXIT["incomplete"] == 4, (rc, out, err)
    assert "MATCH" not in out.replace("MISMATCH", "")
    verdict = [ln for ln in out.splitlines() if ln.startswith("comparison:")]
    assert len(verdict) == 1 and verdict[0].startswith("comparison: INCOMPLETE") and "not compared" in verdict[0]
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["verdict"] == "incomplete" and rep["exit_code"] == 4 and rep["compared_samples"] == 2
    assert rep["reference_status"] == "stopped" and "collision" in rep["reference_message"]
    # the same trace against the scenario that does not stop: the whole trace is compared and matches
    rc, out, _ = _run("check", trace, "--scenario", full)
    assert rc == 0 and "comparison: MATCH" in out


def test_a_divergence_before_the_reference_stops_is_still_a_mismatch(stopping, tmp_path):
    stop, _, _, traj = stopping
    bad = type("T", (), {})()
    bad.t, bad.y, bad.theta = traj.t, traj.y, traj.theta
    bad.x = np.array(traj.x, copy=True)
    bad.x[1, 0] += 0.5  # sample 1 (t = 0.1) is compared: the reference is still running
    rc, out, _ = _run("check", _csv(bad, tmp_path / "bad.csv"), "--scenario", stop)
    assert rc == 1 and "comparison: MISMATCH" in out and "(sample 1)" in out


def test_json_output_is_refused_before_the_check_runs(stopping, tmp_path, monkeypatch):
    import flexflock_ref.oracle.cli_check as cli

    _, full, trace, _ = stopping
    ran = []
    monkeypatch.setattr(cli, "check_loaded", lambda *a, **k: ran.append(1))
    monkeypatch.setattr(cli, "load_traces", lambda *a, **k: ran.append(2))
    (tmp_path / "dir").mkdir()
    rc, _, err = _run("check", trace, "--scenario", full, "--json", tmp_path / "dir")
    assert rc == 2 and "--json" in err and not ran


def test_nonfinite_eval_values_are_null_with_a_note(tmp_path):
    """exp(x) overflows the pairwise terms at x ~ 700: the oracle computes inf / nan legitimately there."""
    d = json.loads(json.dumps(BASE))
    d["model"]["field"] = "exp(x) - y**2"
    sc = tmp_path / "exp.toml"
    sc.write_bytes(toml(d))
    st = tmp_path / "s.json"
    st.write_text(json.dumps({"version": 1, "x": [0.0, 500.0, 709.0], "y": [0.0, 1.0, 2.0], "theta": [0, 0, 0]}))
    rc, _, err = _run("eval", "--scenario", sc, "--state", st, "-o", tmp_path / "v.json")
    assert rc == 0 and err == "", err
    text = (tmp_path / "v.json").read_text()
    res = json.loads(text, parse_constant=lambda c: pytest.fail(f"{c} in the output"))
    assert res["V"] is None and res["nonfinite"]["count"] >= 1 and "V" in res["nonfinite"]["fields"]
    assert "null" in res["nonfinite"]["note"]
    # a finite state of the same scenario has no such key
    st.write_text(json.dumps({"version": 1, "x": [0.0, 3.0, 0.5], "y": [0.0, 0.5, 3.0], "theta": [0, 0, 0]}))
    rc, out, _ = _run("eval", "--scenario", sc, "--state", st)
    assert rc == 0 and "nonfinite" not in json.loads(out)


def _fail_on(monkeypatch, nth: int, exc=OSError):
    """Make the ``nth`` write of write_tree fail (disk full, Ctrl-C) after some files were staged."""
    calls = {"n": 0}
    real = Path.write_bytes

    def write(self, data):
        calls["n"] += 1
        if calls["n"] == nth:
            raise exc(28, "No space left on device") if exc is OSError else exc()
        return real(self, data)
    monkeypatch.setattr(Path, "write_bytes", write)


@pytest.mark.parametrize("exc", [OSError, KeyboardInterrupt, SystemExit])
def test_write_tree_is_all_or_nothing(tmp_path, monkeypatch, exc):
    files = {"a.txt": b"a", "sub/b.txt": b"b", "sub/deeper/c.txt": b"c", "MANIFEST.json": b"{}"}
    root = tmp_path / "new" / "suite"
    _fail_on(monkeypatch, 3, exc)
    with pytest.raises(exc):
        outputs.write_tree(root, files, last="MANIFEST.json")
    assert not (tmp_path / "new").exists()  # the folders it created are gone too
    # an existing folder keeps its old files untouched
    root.mkdir(parents=True)
    (root / "a.txt").write_bytes(b"old")
    _fail_on(monkeypatch, 2, exc)
    with pytest.raises(exc):
        outputs.write_tree(root, files, last="MANIFEST.json")
    monkeypatch.undo()
    assert sorted(p.name for p in root.rglob("*")) == ["a.txt"] and (root / "a.txt").read_bytes() == b"old"
    written = outputs.write_tree(root, files, last="MANIFEST.json")
    assert [p.relative_to(root).as_posix() for p in written] == sorted(files)
    assert sorted(p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file()) == sorted(files)


def test_codegen_failure_leaves_nothing(tmp_path, monkeypatch):
    import tempfile

    before = set(Path(tempfile.gettempdir()).glob("flexflock_codegen_*"))
    _fail_on(monkeypatch, 5)
    rc, _, err = _run("codegen", "--c", tmp_path / "c")
    assert rc == 1 and len(err.strip().splitlines()) == 1 and "No space left" in err, err
    assert not (tmp_path / "c").exists()
    assert set(Path(tempfile.gettempdir()).glob("flexflock_codegen_*")) == before


def test_golden_writes_its_files_in_one_set(tmp_path, monkeypatch):
    """write_suite hands the whole suite to write_tree at once (MANIFEST.json last): nothing is written before."""
    from flexflock_ref.oracle import golden

    seen = {}

    def fake_tree(root, files, *, last=None, mode=None):
        seen.update(root=Path(root), names=sorted(files), last=last, mode=mode)
        raise KeyboardInterrupt
    monkeypatch.setattr(golden, "write_tree", fake_tree)
    monkeypatch.setattr(golden, "suite_scenarios", _first_scenario)  # one scenario: a faster test
    with pytest.raises(KeyboardInterrupt):
        golden.write_suite(tmp_path / "g")
    assert not (tmp_path / "g").exists()
    assert seen["last"] == "MANIFEST.json" and "MANIFEST.json" in seen["names"] and seen["mode"] == 0o644
    assert {n.split("/")[0] for n in seen["names"]} >= {"scenarios", "trajectories", "points", "steps", "README.md"}


def _first_scenario(settings):
    from flexflock_ref.oracle import golden
    from flexflock_ref.scenario import Scenario

    spec = {**golden.EXTRA["golden_path_asp_quadratic_barrier"], "run": {"t_end": settings.t_end,
                                                                          "samples": settings.samples}}
    return [Scenario.from_dict(spec, source="golden:test")]


def test_oracle_corpus_size():
    from collections import Counter

    from tests.bad_inputs import CASES
    oracle = [c for c in CASES if c.argv and c.argv[0] in ("check", "eval", "golden", "codegen")]
    counts = Counter(c.category for c in oracle)
    assert len(oracle) >= 150 and set(counts) >= {"trace", "trace_npz", "state", "output", "flag"}, counts


_STATE_KEYS = ["x", "y", "theta", "edges", "d", "version", "format"]
_JUNK = st.one_of(st.text(max_size=8), st.integers(min_value=-10**40, max_value=10**40), st.booleans(), st.none(),
                  st.floats(allow_nan=False, allow_infinity=False),
                  st.lists(st.one_of(st.floats(allow_nan=False, allow_infinity=False),
                                     st.integers(min_value=-10**40, max_value=10**40),
                                     st.lists(st.integers(-3, 7), max_size=3)), max_size=7))


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(key=st.sampled_from(_STATE_KEYS), value=_JUNK)
def test_generated_states_never_crash(key, value, tmp_path_factory):
    """A random value for a random key of a valid state: refused naming the file (and the key, or the agents
    for a domain refusal), or evaluated to strict JSON; never a traceback."""
    from tests.bad_inputs_oracle import EVAL, STATE

    tmp = tmp_path_factory.mktemp("st")
    s = dict(STATE, **{key: value})
    if key == "d":
        s.setdefault("edges", [[0, 1], [1, 2]])
    (tmp / "s.json").write_text(json.dumps(s))
    rc, out, err = _run(*[a.replace("{d}", str(tmp)) for a in EVAL])
    assert "Traceback" not in err
    if rc == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and "s.json" in lines[0], err
        assert key in lines[0] or "agents" in lines[0] or "x, y" in lines[0], lines[0]
    else:
        assert rc == 0, (rc, err)
        json.loads(out, parse_constant=lambda c: pytest.fail(f"{c} in the output"))
