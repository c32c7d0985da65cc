"""Scenario loading and validation: every malformed input is one InputError naming the key."""
from __future__ import annotations

import copy
import math
import tomllib

import numpy as np
import pytest

from flexflock.cli import main as cli_main
from flexflock_base.errors import InputError
from flexflock_ref import BUILTIN_SCENARIOS, Scenario, load_scenario, scenario_to_toml
from flexflock_ref.graph import gradient_points, initial_edges
from flexflock_ref.scenario import scenario_equal
from flexflock_ref.simulate import hypothesis_facts

BASE = {
    "model": {"field": "quadratic", "policy": "asp", "potential": "quadratic", "d_nom": 2.0, "lambda": 1.0},
    "graph": {"kind": "complete"},
    "initial": {"x": [0.0, 1.0, 0.0], "y": [0.0, 0.0, 1.0], "theta": [0.0, 1.0, 2.0]},
    "run": {"t_end": 1.0, "samples": 3},
}


def with_(path: str, value):
    d = copy.deepcopy(BASE)
    sec, key = path.split(".")
    if value is _DEL:
        d[sec].pop(key)
    else:
        d.setdefault(sec, {})[key] = value
    return d


_DEL = object()

BAD = [
    ("model.colour", "red", "model.colour"),
    ("model.d_nom", "2", "model.d_nom"),
    ("model.d_nom", 0.0, "model.d_nom"),
    ("model.lambda", -1.0, "model.lambda"),
    ("model.k_f", 0, "model.k_f"),
    ("model.r", -3.0, "model.r"),
    ("model.policy", "magic", "model.policy"),
    ("model.potential", "log_barrier", "model.r"),          # r missing where needed
    ("model.field", "x**2 + __import__('os')", "model.field"),
    ("graph.kind", "radius", "model.r"),
    ("graph.kind", "star", "graph.kind"),
    ("graph.edges", [[0, 1]], "graph.edges"),              # edges with kind = complete
    ("initial.y", [0.0, 1.0], "initial.y"),
    ("initial.theta", [0.0, "a", 1.0], "initial.theta"),
    ("initial.x", _DEL, "initial.x"),
    ("initial.d", [1.0, 2.0], "initial.d"),                 # 3 edges, 2 values
    ("run.t_end", 0.0, "run.t_end"),
    ("run.samples", 1, "run.samples"),
    ("run.samples", 2.5, "run.samples"),
    ("run.join_d", "zero", "run.join_d"),
    ("run.on_range_reached", "explode", "run.on_range_reached"),
    ("run.join_margin", 1.5, "run.join_margin"),
    ("run.method", "euler", "run.method"),
]


@pytest.mark.parametrize("path,value,key", BAD)
def test_malformed_input_names_the_key(path, value, key):
    with pytest.raises(InputError) as exc:
        Scenario.from_dict(with_(path, value), source="bad.toml")
    assert exc.value.field == key
    assert exc.value.source == "bad.toml"
    assert "\n" not in str(exc.value)


def test_unknown_section():
    d = copy.deepcopy(BASE)
    d["extra"] = {}
    with pytest.raises(InputError) as exc:
        Scenario.from_dict(d)
    assert exc.value.field == "extra"


@pytest.mark.parametrize("edges", [[[0, 0]], [[0, 3]], [[0, 1], [1, 0]], [[0, 1.5]], []])
def test_bad_edges(edges):
    d = with_("graph.kind", "edges")
    d["graph"]["edges"] = edges
    with pytest.raises(InputError) as exc:
        Scenario.from_dict(d)
    assert exc.value.field.startswith("graph.edges")


def test_coinciding_gradients_refused():
    # cubic field: (x, y) and (x, -y) have the same gradient (-4x, -3y^2 - 2), so mu = 0
    d = with_("model.field", "cubic")
    d["initial"]["y"] = [0.5, 0.0, -0.5]
    d["initial"]["x"] = [0.3, 1.0, 0.3]
    with pytest.raises(InputError) as exc:
        Scenario.from_dict(d)
    assert exc.value.field == "initial" and "coinciding" in exc.value.problem


def test_log_barrier_initial_edge_beyond_r_refused():
    d = with_("model.potential", "log_barrier")
    d["model"]["r"] = 1.5  # mu of the (0,1) pair is 2 in the quadratic field
    with pytest.raises(InputError) as exc:
        Scenario.from_dict(d)
    assert exc.value.field == "model.r"


def test_random_initial_is_seeded_and_round_trips(tmp_path):
    d = copy.deepcopy(BASE)
    d["initial"] = {"random": {"n": 6, "seed": 3, "box": [[-2.0, 2.0], [0.5, 1.5]]}}
    a, b = Scenario.from_dict(d), Scenario.from_dict(d)
    assert a.x == b.x and a.n == 6 and all(0.5 <= v <= 1.5 for v in a.y)
    p = tmp_path / "r.toml"
    p.write_text(scenario_to_toml(a))
    assert scenario_equal(load_scenario(p), a)
    d["initial"]["random"]["seed"] = 4
    assert Scenario.from_dict(d).x != a.x


@pytest.mark.parametrize("name", BUILTIN_SCENARIOS)
def test_builtins_round_trip(name, tmp_path):
    sc = load_scenario(name)
    p = tmp_path / f"{name}.toml"
    p.write_text(scenario_to_toml(sc))
    assert scenario_equal(load_scenario(p), sc)


def test_builtin_paper_facts():
    sw = load_scenario("paper_switching_asp_cubic")
    X = gradient_points(sw.field, np.array(sw.x), np.array(sw.y))
    e0 = initial_edges(sw, X)
    facts = hypothesis_facts(sw, np.array(e0))
    assert facts["initial_graph_connected"] and 0 < len(e0) < 10  # connected but incomplete
    assert facts["lambda_le_ln_r_over_dnom"] and sw.lam <= math.log(sw.r / sw.d_nom)
    assert load_scenario("paper_static_asp_cubic").d0 == 0.0  # Fig. 1 caption: d_ij(t0) = 0
    for name in BUILTIN_SCENARIOS:
        sc = load_scenario(name)
        assert sc.n == 5 and sc.d_nom == 2.0 and sc.k_f == 1.0
        if sc.field == "cubic":
            assert min(sc.y) > 0.3


def test_with_overrides_validates():
    sc = Scenario.from_dict(BASE)
    sc2 = sc.with_overrides(lam=0.1, t_end=2.0)
    assert sc2.lam == 0.1 and sc2.t_end == 2.0 and sc.lam == 1.0
    with pytest.raises(InputError):
        sc.with_overrides(lam=-1.0)
    with pytest.raises(InputError):
        sc.with_overrides(x=[0.0, 1.0])  # y and theta keep 3 values
    with pytest.raises(InputError):
        sc.with_overrides(nonsense=1)


def test_voided_hypotheses_are_recorded_not_refused():
    d = with_("graph.kind", "edges")
    d["graph"]["edges"] = [[0, 1]]  # agent 2 isolated
    sc = Scenario.from_dict(d)
    assert not hypothesis_facts(sc, np.array(sc.edges))["initial_graph_connected"]
    d = with_("graph.kind", "radius")
    d["model"]["r"] = 10.0
    d["model"]["lambda"] = 2.0  # > ln(10 / 2)
    sc = Scenario.from_dict(d)
    assert hypothesis_facts(sc, np.array([[0, 1]]))["lambda_le_ln_r_over_dnom"] is False


def test_cli_bad_scenario_exit_code_2(tmp_path, capsys):
    p = tmp_path / "bad.toml"
    p.write_text('[model]\nd_nom = -1.0\n')
    rc = cli_main(["simulate", str(p), "-o", str(tmp_path / "o.npz")])
    err = capsys.readouterr().err
    assert rc == 2
    assert "model.d_nom" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    p.write_text("not = [toml")
    assert cli_main(["simulate", str(p), "-o", str(tmp_path / "o.npz")]) == 2


def test_toml_round_trip_of_text_with_control_characters():
    """scenario_to_toml escapes control characters, quotes and backslashes: the text reloads equal (a witness
    TOML whose description held a newline could not be read back before)."""
    sc = load_scenario("paper_static_asp_cubic").with_overrides(description='two\nlines \x01 "q" back\\slash é')
    again = Scenario.from_dict(tomllib.loads(scenario_to_toml(sc)), source=sc.source)
    assert again.description == sc.description
