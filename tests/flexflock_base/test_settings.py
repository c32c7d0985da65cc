"""Settings types (issue 23 item 4): one suffix and one registry (the ledger's manifest walks it:
tests/proofs_numeric/test_settings_manifest.py).

The registry refuses what the manifest could not record; every settings dataclass of the packages ends in
``Options`` and is registered.
"""
import ast
from dataclasses import dataclass

import pytest

from flexflock_base import settings as registry
from flexflock_base.errors import InvalidArgument
from tests.paths import ROOT

PACKAGES = ("flexflock_base", "analysis", "flexflock_ref", "proofs_numeric", "reports", "flexflock")


@pytest.fixture
def scratch():
    """The registry; the types a test plants (classes of a test module) are removed afterwards, those that
    modules imported during the test registered stay (their modules will not be imported again)."""
    yield registry
    for key, cls in registry.registered().items():
        if cls.__module__.startswith("tests."):
            registry._TYPES.pop(key)
            registry._INSTANCES.pop(key, None)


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
    @dataclass
    class Mutable:
        a: int = 0

    @dataclass(frozen=True)
    class NoDefault:
        a: int

    @dataclass(frozen=True)
    class Taken:
        a: int = 0

    @dataclass(frozen=True)
    class Other:
        a: int = 0

    scratch.settings_type("planted_taken")(Taken)
    scratch.settings_type("planted_taken")(Taken)     # the same type again (a module imported twice): fine

    with pytest.raises(InvalidArgument, match="not a frozen dataclass"):
        scratch.settings_type("planted_mutable")(Mutable)
    with pytest.raises(InvalidArgument, match="without a default: a"):
        scratch.settings_type("planted_nodefault")(NoDefault)
    with pytest.raises(InvalidArgument, match="is taken by"):
        scratch.settings_type("planted_taken")(Other)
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


# ---- the validating base ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class _CheckedOptions(registry.Validated):
    count: int = registry.checked(3, registry.at_least(1))
    share: float = registry.checked(0.5, registry.interval(0, 1))
    step: float = registry.checked(0.1, registry.greater(0))
    mode: str = registry.checked("a", registry.one_of("a", "b"))
    times: tuple = registry.checked((1.0, 2.0), registry.increasing(registry.greater(0)))
    top: int = 10

    def relations(self):
        return (("count <= top", self.count <= self.top, ("count", "top")),)


@pytest.mark.parametrize(("changes", "message"), [
    ({"count": 0}, "_CheckedOptions: count must be >= 1, got 0"),
    ({"share": 1.0}, "_CheckedOptions: share must be in (0, 1), got 1.0"),
    ({"share": float("nan")}, "_CheckedOptions: share must be in (0, 1), got nan"),
    ({"step": "1"}, "_CheckedOptions: step must be > 0, got '1'"),
    ({"mode": "c"}, "_CheckedOptions: mode must be one of 'a', 'b', got 'c'"),
    ({"times": (2.0, 1.0)}, "_CheckedOptions: times must be a non-empty increasing tuple of numbers > 0, got (2.0, 1.0)"),
    ({"count": 11}, "_CheckedOptions: count <= top must hold, got count = 11, top = 10"),
])
def test_a_declared_constraint_names_type_field_and_value(changes, message):
    _CheckedOptions(share=1e-9, mode="b")  # valid values pass
    with pytest.raises(InvalidArgument) as info:
        _CheckedOptions(**changes)
    assert str(info.value) == message


def test_the_packages_options_types_use_the_base():
    """The types that validated by hand now declare their constraints; one bad value each is refused."""
    from flexflock_ref.engines.arkode import ArkodeOptions
    from flexflock_ref.engines.compiled import CompiledOptions
    from flexflock_ref.integrate import IntegratorOptions
    from proofs_numeric.core.rules import TrapRule
    from proofs_numeric.equilibria.stationary_analysis import StationaryAnalysisOptions
    from proofs_numeric.searches.shrink import ShrinkOptions
    from proofs_numeric.searches.targeted import CrossEntropy
    bad = [(ArkodeOptions, {"tight_table": "x"}, "tight_table must be an ARKODE ERK table name"),
           (CompiledOptions, {"method": "euler"}, "method must be one of"),
           (IntegratorOptions, {"native": "x"}, "native must be one of 'auto', 'on', 'off'"),
           (TrapRule, {"q_max": 1.0}, "q_max must be in (0, 1), got 1.0"),
           (TrapRule, {"horizon_factor": 40.0}, "horizon_factor <= replay_factor must hold"),
           (StationaryAnalysisOptions, {"rtol": 0.0}, "rtol must be in (0, 1), got 0.0"),
           (ShrinkOptions, {"max_checks": 0}, "max_checks must be >= 1, got 0"),
           (CrossEntropy, {"budget": 2}, "budget >= population >= elite must hold")]
    for cls, changes, words in bad:
        assert issubclass(cls, registry.Validated)
        cls()
        with pytest.raises(InvalidArgument) as info:
            cls(**changes)
        assert str(info.value).startswith(cls.__name__ + ": ") and words in str(info.value), str(info.value)
