"""The ledger's manifest records every registered settings type (issue 23 item 4): a type declared anywhere
(here: in this test) appears in a real ledger's manifest with no edit of the manifest code."""
import json
from dataclasses import dataclass

import pytest

from flexflock_base import settings as registry
from tests.flexflock_base.test_settings import scratch  # noqa: F401  (the fixture: planted types removed after)


@pytest.mark.usefixtures("scratch")
def test_a_new_settings_type_appears_in_the_ledger_manifest(tmp_path):
    from proofs_numeric.checkers import RunContext
    from proofs_numeric.ledger import run_ledger

    @registry.settings_type("planted_test")
    @dataclass(frozen=True)
    class PlantedOptions:
        threshold: float = 0.25
        rounds: int = 7

    led = run_ledger(RunContext.named("quick", out_dir=tmp_path), ["d_dot_range"], command="test",
                     skip=("certificates",))
    tol = led["manifest"]["tolerances"]
    assert tol["planted_test"] == {"threshold": 0.25, "rounds": 7}
    # the keys of the first schema and those the bounds checker's modules register are there too
    assert {"compare", "codegen", "rules", "trace"} <= set(tol)
    assert list(tol) == sorted(tol)


def test_every_registered_type_is_recorded_as_plain_data():
    import flexflock_ref.simulate  # noqa: F401  (registers the simulator's types)
    import proofs_numeric.ledger  # noqa: F401
    man = registry.manifest()
    assert {"simulate", "graph", "scenario", "rules"} <= set(man)
    assert json.loads(json.dumps(man)).keys() == man.keys()   # plain JSON: numbers, strings, lists, dicts
