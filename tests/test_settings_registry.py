"""Settings types (issue 23 item 4): one suffix, one registry, and the manifest walks the registry.

A settings type declared anywhere (here: in this test) appears in the ledger's manifest with no edit of the
manifest code; the registry refuses what the manifest could not record; every settings dataclass of the
packages ends in ``Options`` and is registered.
"""
import ast
from dataclasses import dataclass
from pathlib import Path

import pytest

from flexflock_base import settings as registry
from flexflock_base.errors import InvalidArgument

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("flexflock_base", "analysis", "flexflock_ref", "proofs_numeric", "reports", "flexflock")


@pytest.fixture
def scratch():
    """The registry; the types this test module plants are removed afterwards (those that modules imported
    during the test registered stay: their modules will not be imported again)."""
    yield registry
    for key, cls in registry.registered().items():
        if cls.__module__ == __name__:
            registry._TYPES.pop(key)
            registry._INSTANCES.pop(key, None)


def test_a_new_settings_type_appears_in_the_ledger_manifest(scratch, tmp_path):
    from proofs_numeric.checkers import RunContext
    from proofs_numeric.ledger import run_ledger

    @scratch.settings_type("planted_test")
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


def test_a_recorded_instance_replaces_the_defaults(scratch):
    @scratch.settings_type("planted_record")
    @dataclass(frozen=True)
    class PlantedOptions:
        n: int = 1

    assert scratch.manifest()["planted_record"] == {"n": 1}
    inst = scratch.record("planted_record", PlantedOptions(n=5))
    assert inst == PlantedOptions(n=5) and scratch.manifest()["planted_record"] == {"n": 5}
    with pytest.raises(InvalidArgument, match="expected a PlantedOptions"):
        scratch.record("planted_record", object())
    with pytest.raises(InvalidArgument, match="no type registered"):
        scratch.record("no_such_key", PlantedOptions())


def test_the_registry_refuses_what_the_manifest_cannot_record(scratch):
    import proofs_numeric.core.rules  # noqa: F401  (registers "rules")

    @dataclass
    class Mutable:
        a: int = 0

    @dataclass(frozen=True)
    class NoDefault:
        a: int

    @dataclass(frozen=True)
    class Other:
        a: int = 0

    with pytest.raises(InvalidArgument, match="not a frozen dataclass"):
        scratch.settings_type("planted_mutable")(Mutable)
    with pytest.raises(InvalidArgument, match="without a default: a"):
        scratch.settings_type("planted_nodefault")(NoDefault)
    with pytest.raises(InvalidArgument, match="is taken by"):
        scratch.settings_type("rules")(Other)
    with pytest.raises(InvalidArgument, match="non-empty string"):
        scratch.settings_type("")


def _settings_classes():
    """(path, class name, decorated with settings_type?) of every dataclass whose name looks like settings."""
    out = []
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text())):
                if not isinstance(node, ast.ClassDef):
                    continue
                decos = [d.func if isinstance(d, ast.Call) else d for d in node.decorator_list]
                names = {getattr(d, "attr", getattr(d, "id", "")) for d in decos}
                if "dataclass" in names:
                    out.append((path.relative_to(ROOT), node.name, "settings_type" in names))
    return out


def test_one_suffix_and_every_options_type_registered():
    classes = _settings_classes()
    old = [f"{p}: {n}" for p, n, _ in classes if n.endswith(("Tolerances", "Config", "Settings"))]
    assert not old, f"settings types end in Options (docs/architecture.md): {old}"
    options = [(p, n) for p, n, _ in classes if n.endswith("Options")]
    assert len(options) >= 25    # the detector finds them (31 when this test was written)
    unregistered = [f"{p}: {n}" for p, n, reg in classes if n.endswith("Options") and not reg]
    assert not unregistered, f"register these with flexflock_base.settings.settings_type: {unregistered}"


def test_every_registered_type_is_recorded_as_plain_data():
    import json

    import flexflock_ref.simulate  # noqa: F401  (registers the simulator's types)
    import proofs_numeric.ledger  # noqa: F401
    man = registry.manifest()
    assert {"simulate", "graph", "scenario", "rules"} <= set(man)
    assert json.loads(json.dumps(man)).keys() == man.keys()   # plain JSON: numbers, strings, lists, dicts
