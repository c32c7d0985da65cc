"""Every malformed input ends in exit 2 with one line naming the file or flag and the field; no traceback,
no output left behind, within a time bound. The corpus is ``tests/bad_inputs.py``; Hypothesis adds
generated scenarios. The last tests check that the harness itself catches a traceback and a leftover file."""
from __future__ import annotations

import io
import time
from collections import Counter
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flexflock.cli import main
from flexflock_ref.scenario import toml_value
from tests.bad_inputs import BASE, CASES, Case, toml
from tests.paths import ROOT


def _files(root: Path) -> set:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


def run_case(case: Case, tmp: Path) -> tuple[int, str, float]:
    for name, data in case.files.items():
        path = tmp / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
    argv = [a.replace("{d}", str(tmp)) for a in case.argv]
    err, out = io.StringIO(), io.StringIO()
    t0 = time.perf_counter()
    with redirect_stderr(err), redirect_stdout(out):
        try:
            rc = main(argv)
        except SystemExit as exc:  # argparse's own refusals
            rc = exc.code
    return rc, err.getvalue(), time.perf_counter() - t0


def assert_refused(case: Case, tmp: Path) -> None:
    before = {name for name in case.files} | {str(Path(n).parent) for n in case.files if "/" in n}
    rc, err, dt = run_case(case, tmp)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2, f"{case.id}: exit {rc}, stderr {err!r}"
    assert len(lines) == 1, f"{case.id}: expected one line, got {lines!r}"
    assert "Traceback" not in err
    for name in case.names:
        assert name in lines[0], f"{case.id}: {name!r} not named in {lines[0]!r}"
    left = _files(tmp) - before
    assert not left, f"{case.id}: left behind {sorted(left)}"
    assert dt < case.timeout, f"{case.id}: took {dt:.1f} s"


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input(case, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert_refused(case, tmp_path)


def test_corpus_size_and_categories():
    counts = Counter(c.category for c in CASES)
    assert sum(counts.values()) >= 300, counts
    assert set(counts) >= {"scenario", "field", "flag", "output"}, counts


_KEYS = [(s, k) for s, body in BASE.items() for k in body]
_JUNK = st.one_of(st.text(max_size=12), st.integers(min_value=-10**30, max_value=10**30),
                  st.floats(allow_nan=True, allow_infinity=True), st.booleans(),
                  st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=5))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(key=st.sampled_from(_KEYS), value=_JUNK)
def test_generated_scenarios_never_crash(key, value, tmp_path_factory):
    """A random value for a random key: refused with the key named, or accepted; never a traceback."""
    import json
    tmp = tmp_path_factory.mktemp("gen")
    d = json.loads(json.dumps(BASE))
    d[key[0]][key[1]] = value
    try:
        content = toml(d, {f"{key[0]}.{key[1]}": toml_value(value)})
    except TypeError:
        return
    # the file's values are validated on load; the flags then cap the work of a scenario that is accepted
    case = Case("generated", "scenario", ("simulate", "{d}/s.toml", "-o", "{d}/o.npz", "--no-progress",
                                          "--t-end", "0.5", "--samples", "6"), {"s.toml": content}, ())
    rc, err, _ = run_case(case, tmp)
    assert "Traceback" not in err
    if rc == 2:
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert len(lines) == 1 and "s.toml" in lines[0]
        assert f"{key[0]}.{key[1]}" in lines[0] or key[0] in lines[0] or "initial" in lines[0], lines[0]
        assert _files(tmp) == {"s.toml"}
    else:
        assert rc in (0, 1), (rc, err)


def test_harness_catches_a_traceback(tmp_path, monkeypatch):
    """A planted crash (an exception that is not an InputError) must fail the harness, not pass it."""
    import flexflock_ref.cli_scenarios as mod
    monkeypatch.setattr(mod, "run", lambda args: 1 / 0)
    with pytest.raises(ZeroDivisionError):
        assert_refused(Case("planted", "flag", ("scenarios",), {}, ()), tmp_path)


def test_harness_catches_a_leftover(tmp_path, monkeypatch):
    import flexflock_ref.cli_scenarios as mod
    from flexflock_base.errors import InputError

    def leave_file(args):
        (tmp_path / "partial.out").write_text("x")
        raise InputError("planted", source="x", field="y")
    monkeypatch.setattr(mod, "run", leave_file)
    with pytest.raises(AssertionError, match="left behind"):
        assert_refused(Case("planted", "flag", ("scenarios",), {}, ("x",)), tmp_path)


def test_limits_are_documented():
    """docs/limits.md lists every field of flexflock_base.limits.Limits with its current value."""
    import dataclasses

    from flexflock_base.limits import LIMITS, Limits
    doc = (ROOT / "docs" / "limits.md").read_text()
    for f in dataclasses.fields(Limits):
        assert f"| `{f.name}` | {getattr(LIMITS, f.name)!r} |" in doc, f"docs/limits.md: {f.name} missing or stale"
