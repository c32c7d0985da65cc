"""Trace validation: every malformed trace gives one line naming the file, exit code 2, no traceback."""
from __future__ import annotations

import contextlib
import io

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flexflock.cli import main
from flexflock_ref.oracle.trace import expected_header, read_trace
from tests.planted import scenarios

N = 3
EDGES = [(0, 1), (0, 2), (1, 2)]


@pytest.fixture(scope="module")
def scenario(tmp_path_factory):
    # N = 3 complete graph: the same model as STATIC_N4 with one agent fewer
    text = scenarios.STATIC_N4.replace("x = [0.0, 1.0, 2.0, 0.5]", "x = [0.0, 1.0, 2.0]") \
        .replace("y = [0.0, 1.0, -1.0, 2.0]", "y = [0.0, 1.0, -1.0]").replace("theta = [0.0, 0.5, 1.0, -1.0]",
                                                                             "theta = [0.0, 0.5, 1.0]")
    return scenarios.write(tmp_path_factory.mktemp("sc"), text, "n3")


def _rows(T=6, with_d=True, seed=0):
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 0.5, T)
    data = np.column_stack([t, rng.normal(size=(T, 3 * N))] + ([2 + rng.normal(size=(T, 3))] if with_d else []))
    return expected_header(N, EDGES if with_d else ()), [[repr(float(v)) for v in row] for row in data]


def _csv(header, rows) -> str:
    return "\n".join([",".join(header)] + [",".join(r) for r in rows]) + "\n"


def _run_check(path, scenario) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["check", str(path), "--scenario", str(scenario)])
    return rc, out.getvalue(), err.getvalue()


def _assert_input_error(path, scenario, expect=None):
    rc, out, err = _run_check(path, scenario)
    lines = err.strip().splitlines()
    assert rc == 2, (rc, out, err)
    assert len(lines) == 1, err
    assert "Traceback" not in err
    assert lines[0].startswith(f"flexflock check: {path}"), lines[0]
    if expect:
        assert expect in lines[0], lines[0]
    return lines[0]


def test_valid_csv_and_npz_are_read(tmp_path):
    header, rows = _rows()
    p = tmp_path / "ok.csv"
    p.write_text("# a comment line\n" + _csv(header, rows))
    tr = read_trace(p, N, EDGES)
    assert tr.x.shape == (6, N) and tr.d.shape == (6, 3) and tr.d_edges == tuple(EDGES)
    a = np.array([[float(v) for v in r] for r in rows])
    q = tmp_path / "ok.npz"
    np.savez(q, t=a[:, 0], x=a[:, 1:4], y=a[:, 4:7], theta=a[:, 7:10], d=a[:, 10:], edges=np.array(EDGES),
             V=a[:, 0])
    tr2 = read_trace(q, N, EDGES)
    np.testing.assert_array_equal(tr2.theta, tr.theta)
    np.testing.assert_array_equal(tr2.d, tr.d)


# ---- malformed CSV: each strategy produces a trace that cannot be valid ------------------------------
def _cut_mid_row(data, rows, header):
    k = data.draw(st.integers(0, len(rows) - 1))
    drop = data.draw(st.integers(1, len(rows[k]) - 1))
    rows = [list(r) for r in rows]
    rows[k] = rows[k][:-drop]
    return rows, header, "fields"


def _swap_columns(data, rows, header):
    i = data.draw(st.integers(1, len(header) - 1))
    j = data.draw(st.integers(1, len(header) - 1).filter(lambda j: header[j] != header[i]))
    header = list(header)
    header[i], header[j] = header[j], header[i]
    return rows, header, None


def _nan_cell(data, rows, header):
    k = data.draw(st.integers(0, len(rows) - 1))
    c = data.draw(st.integers(0, 3 * N))       # t, x, y, theta: never nan
    rows = [list(r) for r in rows]
    rows[k][c] = data.draw(st.sampled_from(["nan", "NaN", "inf", "-Infinity"]))
    return rows, header, "not finite"


def _text_cell(data, rows, header):
    k = data.draw(st.integers(0, len(rows) - 1))
    c = data.draw(st.integers(0, len(header) - 1))
    bad = data.draw(st.text(alphabet="abcxyz_;:'\" #", min_size=1, max_size=8).filter(
        lambda s: s.strip() and s.strip().lower() not in ("nan", "inf", "infinity")))
    rows = [list(r) for r in rows]
    rows[k][c] = bad
    return rows, header, "not a number"


def _time_not_increasing(data, rows, header):
    k = data.draw(st.integers(1, len(rows) - 1))
    rows = [list(r) for r in rows]
    rows[k][0] = rows[k - 1][0]
    return rows, header, "not increasing"


def _wrong_n(data, rows, header):
    header = expected_header(N + 1)
    rows = [r[:1 + 3 * N] + ["0.0"] * 3 for r in rows]
    return rows, header, "agents"


def _extra_column(data, rows, header):
    name = data.draw(st.sampled_from(["v_0", "foo", "d_0_0", "d_5_7", "omega_1"]))
    return [r + ["1.0"] for r in rows], list(header) + [name], None


MUTATIONS = [_cut_mid_row, _swap_columns, _nan_cell, _text_cell, _time_not_increasing, _wrong_n, _extra_column]


@settings(suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_malformed_csv_is_one_line_exit_2(data, scenario, tmp_path):
    header, rows = _rows(with_d=data.draw(st.booleans()))
    mutate = data.draw(st.sampled_from(MUTATIONS))
    rows, header, expect = mutate(data, rows, header)
    p = tmp_path / "bad.csv"
    p.write_text(_csv(header, rows))
    _assert_input_error(p, scenario, expect)


@settings(suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(blob=st.binary(min_size=1, max_size=400), suffix=st.sampled_from([".csv", ".npz", ".txt"]))
def test_random_bytes_are_one_line_exit_2(blob, suffix, scenario, tmp_path):
    p = tmp_path / f"blob{suffix}"
    p.write_bytes(blob)
    _assert_input_error(p, scenario)


@pytest.mark.parametrize("content, expect", [
    (b"", "empty file"),
    (b"\n\n# only comments\n", "no header"),
    (",".join(expected_header(N)).encode() + b"\n", "no data rows"),
    (b"t,x_0\n0,1\n", "column"),
])
def test_degenerate_csv(tmp_path, scenario, content, expect):
    p = tmp_path / "d.csv"
    p.write_bytes(content)
    _assert_input_error(p, scenario, expect)


def test_missing_file(tmp_path, scenario):
    _assert_input_error(tmp_path / "nope.csv", scenario, "no such file")


def _npz(tmp_path, **arrays):
    p = tmp_path / "t.npz"
    with open(p, "wb") as fh:
        np.savez(fh, **arrays)
    return p


@pytest.mark.parametrize("case, expect", [
    ("missing_theta", "missing array"),
    ("object_array", "object arrays are refused"),
    ("string_array", "not a real number"),
    ("wrong_rows", "rows"),
    ("wrong_n", "agents"),
    ("unknown_array", "unexpected array"),
    ("d_without_edges", "come together"),
    ("bad_edge", "not in the scenario"),
    ("nan_x", "not finite"),
    ("time_back", "not increasing"),
])
def test_malformed_npz(tmp_path, scenario, case, expect):
    T = 5
    t = np.linspace(0, 1, T)
    base = {"t": t, "x": np.zeros((T, N)), "y": np.ones((T, N)), "theta": np.zeros((T, N))}
    if case == "missing_theta":
        base.pop("theta")
    elif case == "object_array":
        base["x"] = np.array([object()] * T, dtype=object)
    elif case == "string_array":
        base["y"] = np.array([["a"] * N] * T)
    elif case == "wrong_rows":
        base["y"] = np.ones((T + 1, N))
    elif case == "wrong_n":
        base.update(x=np.zeros((T, N + 1)))
    elif case == "unknown_array":
        base["secret"] = np.zeros(3)
    elif case == "d_without_edges":
        base["d"] = np.zeros((T, 3))
    elif case == "bad_edge":
        base.update(d=np.zeros((T, 1)), edges=np.array([[0, 7]]))
    elif case == "nan_x":
        base["x"] = np.where(np.eye(T, N) > 0, np.nan, 0.0)
    elif case == "time_back":
        base["t"] = t[::-1].copy()
    p = _npz(tmp_path, **base)
    _assert_input_error(p, scenario, expect)
