"""Golden suite: byte-identical regeneration, internal consistency, and an independent check."""
from __future__ import annotations

import contextlib
import hashlib
import io
import json

import numpy as np
import pytest

from flexflock.cli import main
from flexflock_ref.oracle.golden import GOLDEN_VERSION, SETTINGS, npz_bytes
from tests.planted.paper import PaperFlock


@pytest.fixture(scope="module")
def suite(tmp_path_factory):
    out = tmp_path_factory.mktemp("golden") / "g"
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["golden", "--out", str(out)]) == 0
    return out


def test_regeneration_is_byte_identical(suite, tmp_path):
    again = tmp_path / "g2"
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["golden", "--out", str(again)]) == 0
    a = sorted(p.relative_to(suite) for p in suite.rglob("*") if p.is_file())
    b = sorted(p.relative_to(again) for p in again.rglob("*") if p.is_file())
    assert a == b and len(a) > 20
    for rel in a:
        assert (suite / rel).read_bytes() == (again / rel).read_bytes(), rel


def test_manifest_and_readme(suite):
    man = json.loads((suite / "MANIFEST.json").read_text())
    assert man["version"] == GOLDEN_VERSION
    for rel, sha in man["sha256"].items():
        assert hashlib.sha256((suite / rel).read_bytes()).hexdigest() == sha, rel
    cover = {(s["field"], s["policy"], s["potential"], s["graph"]) for s in man["scenarios"]}
    assert {c[0] for c in cover} == {"cubic", "quadratic"}
    assert {c[1] for c in cover} == {"asp", "fixed"}
    assert {c[2] for c in cover} == {"quadratic", "log_barrier"}
    assert {"complete", "edges", "radius"} <= {c[3] for c in cover}
    assert any(s["events"] > 0 for s in man["scenarios"]), "a switching scenario should switch"
    readme = (suite / "README.md").read_text()
    assert f"version {GOLDEN_VERSION}" in readme and f"{SETTINGS.point_rtol:g}" in readme
    n_points = sum(len(json.loads(p.read_text())["points"]) for p in (suite / "points").glob("*.json"))
    assert n_points >= 200


def test_npz_writer_is_deterministic_and_loadable(tmp_path):
    arrays = {"t": np.linspace(0, 1, 5), "active": np.ones((5, 2), dtype=bool), "edges": np.array([[0, 1], [1, 2]])}
    blob = npz_bytes(arrays)
    assert blob == npz_bytes(dict(reversed(list(arrays.items()))))
    p = tmp_path / "a.npz"
    p.write_bytes(blob)
    with np.load(p, allow_pickle=False) as z:
        for k, v in arrays.items():
            np.testing.assert_array_equal(z[k], v)


def test_points_agree_with_an_independent_implementation(suite):
    """The tolerance documented in the README holds for the independent numpy implementation."""
    worst = 0.0
    for path in sorted((suite / "points").glob("*.json")):
        data = json.loads(path.read_text())
        toml = suite / "scenarios" / f"{data['scenario']}.toml"
        for pt in data["points"]:
            st = pt["state"]
            sim = PaperFlock(toml, edges=[tuple(e) for e in st["edges"]])
            z = np.concatenate([st["x"], st["y"], st["theta"], st["d"]])
            f = np.array(pt["f"])
            err = np.max(np.abs(sim.rhs(0.0, z) - f)) / (1 + np.max(np.abs(f)))
            worst = max(worst, err)
    assert worst <= SETTINGS.point_rtol, worst


@pytest.mark.parametrize("name", ["golden_paper_static_asp_cubic", "golden_paper_switching_asp_cubic"])
def test_golden_trajectories_pass_the_checker(suite, name):
    for ext in ("csv", "npz"):
        with contextlib.redirect_stdout(io.StringIO()):
            rc = main(["check", str(suite / "trajectories" / f"{name}.{ext}"),
                       "--scenario", str(suite / "scenarios" / f"{name}.toml")])
        assert rc == 0, (name, ext)


def test_fixed_step_vectors_agree_with_an_independent_implementation(suite):
    """One Euler / RK4 step of the planted numpy implementation (its own stepping) matches z_next."""
    worst, count, nulls = 0.0, 0, 0
    for path in sorted((suite / "steps").glob("*.json")):
        data = json.loads(path.read_text())
        toml = suite / "scenarios" / f"{data['scenario']}.toml"
        assert set(data["schemes"]) == set(SETTINGS.step_schemes)
        for rec in data["steps"]:
            if rec["z_next"] is None:   # the step leaves the barrier's domain: the planted code gives nan too
                nulls += 1
                continue
            sim = PaperFlock(toml, edges=[tuple(e) for e in rec["state"]["edges"]])
            want = np.array(rec["z_next"])
            got = sim.step(np.array(rec["z"]), rec["dt"], rec["scheme"])
            worst = max(worst, float(np.max(np.abs(got - want)) / (1 + np.max(np.abs(want)))))
            count += 1
    n_scen = len(list((suite / "steps").glob("*.json")))
    assert count + nulls == n_scen * SETTINGS.step_points * len(SETTINGS.step_schemes) * len(SETTINGS.step_dts)
    assert count >= 0.8 * (count + nulls) and worst <= SETTINGS.point_rtol, (worst, count, nulls)


def test_fixed_step_trajectories_are_accepted_under_their_scheme(suite):
    man = json.loads((suite / "MANIFEST.json").read_text())
    checked = 0
    for entry in man["scenarios"]:
        for scheme in SETTINGS.step_schemes:
            rel = entry["files"].get(f"fixed_step_{scheme}")
            if rel is None:
                assert any(s["scheme"] == scheme for s in entry["fixed_step_not_written"])
                continue
            with contextlib.redirect_stdout(io.StringIO()):
                rc = main(["check", str(suite / rel), "--scenario", str(suite / entry["files"]["scenario"]),
                           "--scheme", scheme])
            assert rc == 0, rel
            checked += 1
    assert checked >= 10
