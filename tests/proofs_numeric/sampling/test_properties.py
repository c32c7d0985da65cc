"""The Hypothesis scenario search finds a planted violation and shrinks it to a small readable TOML."""
import tomllib

from flexflock_ref import load_scenario, scenario_to_toml
from proofs_numeric.sampling.properties import search, static_scenarios


def test_search_finds_and_shrinks_non_convergence_below_the_feasibility_threshold(tmp_path):
    # planted: lambda in [0.01, 0.05] is below lambda*(N=4) = ln(sqrt 2)/2 ~ 0.173, so e cannot reach 0
    strat = static_scenarios(fields=("quadratic",), n_range=(4, 4), lam=(1, 5))
    res = search("converged", strat, max_examples=4, seed=1)
    assert res.found
    sc = res.scenario
    assert sc.n == 4 and sc.lam <= 0.05
    text = scenario_to_toml(sc)
    path = tmp_path / "shrunk.toml"
    path.write_text(text)
    back = load_scenario(str(path))
    assert back.x == sc.x and back.lam == sc.lam
    # readable: one-decimal coordinates after shrinking
    assert all(abs(v * 10 - round(v * 10)) < 1e-9 for v in tomllib.loads(text)["initial"]["x"])


def test_search_reports_nothing_when_the_property_holds():
    strat = static_scenarios(fields=("quadratic",), n_range=(3, 3), lam=(100, 100))  # N = 3: e = 0 reachable
    res = search("converged", strat, max_examples=3, seed=2)
    assert not res.found and res.examples >= 1
