"""How tests/conftest.py hands the modules to pytest-xdist's workers: longest unit first by the recorded seconds,
the readers of one shared render as one unit (one worker, so the render is built once and nobody waits on it)."""
from types import SimpleNamespace

from tests.conftest import (
    MODULE_SECONDS,
    SHARED_GROUPS,
    _measured_seconds,
    pytest_xdist_make_scheduler,
    schedule_order,
)


class _Item:
    def __init__(self, nodeid: str, slow: bool = False):
        self.nodeid, self._slow = nodeid, slow

    def get_closest_marker(self, name):
        return object() if name == "slow" and self._slow else None


def test_units_go_longest_first_a_group_sums_its_modules_a_new_module_is_estimated():
    latex, report, browser = SHARED_GROUPS["synthetic-report"]
    items = [_Item("tests/a.py::t1"), _Item("tests/a.py::t2"), _Item("tests/b.py::t"),
             _Item(f"{latex}::t"), _Item(f"{report}::t"), _Item(f"{browser}::t"),
             _Item("tests/new_slow.py::t", slow=True), _Item("tests/new_quick.py::t")]
    measured = {"tests/a.py": 20.0, "tests/b.py": 30.0, latex: 10.0, report: 15.0, browser: 12.0}
    rank = schedule_order(items, measured)
    order = sorted(rank, key=rank.get)
    # the group (37 s) before b (30 s) before a (20 s: its seconds counted once, not per test); a new module
    # with a slow test before one without
    assert order == ["synthetic-report", "tests/b.py", "tests/a.py", "tests/new_slow.py", "tests/new_quick.py"]


def test_the_recorded_table_names_modules_that_exist():
    measured = _measured_seconds()
    assert measured, MODULE_SECONDS
    root = MODULE_SECONDS.parent.parent
    assert sum((root / m).exists() for m in measured) >= 0.9 * len(measured)   # a few may be renamed since


def test_a_shared_group_is_one_scope_of_the_scheduler_and_modules_are_scopes_otherwise():
    config = SimpleNamespace(getvalue={"dist": "loadscope", "tx": ["popen"] * 2}.get)
    sched = pytest_xdist_make_scheduler(config, None)
    real, erratum = SHARED_GROUPS["real-report"]
    assert sched._split_scope(f"{real}::test_x") == sched._split_scope(f"{erratum}::test_y[1]") == "real-report"
    assert sched._split_scope("tests/test_layers.py::test_z") == "tests/test_layers.py"
    assert pytest_xdist_make_scheduler(SimpleNamespace(getvalue={"dist": "load"}.get), None) is None
