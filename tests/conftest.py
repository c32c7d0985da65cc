"""What every test shares: the Hypothesis profiles, a temporary cache of its own for each run, the run's
expensive results computed once per session.

* Hypothesis profiles are chosen by ``HYPOTHESIS_PROFILE`` (ci | dev | thorough); ``make test`` uses ci.
* The cache: a run never reads or writes the user's cache (``flexflock_base.cache.cache_root``), so its
  duration and its paths do not depend on what an earlier run or another checkout left there. The process
  that starts the run makes an empty folder and points ``FLEXFLOCK_CACHE`` at it (inherited by the
  commands the tests start and by pytest-xdist's workers, which share it: entries are written atomically);
  it is removed when the run ends. A test that needs a cache of its own still sets ``FLEXFLOCK_CACHE`` itself.
* Results several test modules read (a report rendered from a fixture ledger, ...) are made once per *run*, not
  once per worker: :func:`shared_once` builds them in the run's shared folder (``FLEXFLOCK_TEST_RUN_SHARED``,
  made and removed like the cache) under a file lock, and every later caller -- any worker -- reads what the
  first one made.
* ``slow`` marks the longest tests; they run in ``make test`` like every other test, and
  ``pytest -m "not slow"`` leaves them out of a quick local run. Under pytest-xdist (``make test`` runs
  ``-n auto --dist loadscope --no-loadscope-reorder``: a module stays on one worker, so its module-scoped
  fixtures are computed once) the modules are handed out longest first, by the seconds each took in a recent
  whole run (``tests/module_seconds.json``), so that no long module starts last and leaves one core idle at the
  end; the readers of one shared render (:data:`SHARED_GROUPS`) are one unit on one worker.
"""
import fcntl
import json
import os
import shutil
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

settings.register_profile("ci", max_examples=15, deadline=None, derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
settings.register_profile("dev", max_examples=40, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("thorough", max_examples=500, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "dev"))

#: the variable that moves the flexflock cache
CACHE_ENV = "FLEXFLOCK_CACHE"
#: the run's cache folder, as the starting process made it (its pytest-xdist workers find it here)
RUN_CACHE_ENV = "FLEXFLOCK_TEST_RUN_CACHE"
#: the run's folder of shared results (:func:`shared_once`), made by the starting process like the cache
RUN_SHARED_ENV = "FLEXFLOCK_TEST_RUN_SHARED"
_OWNED = pytest.StashKey[tuple]()


def pytest_configure(config):
    inherited = os.environ.get(RUN_CACHE_ENV)
    if inherited and os.environ.get("PYTEST_XDIST_WORKER"):  # a worker of this run: the controller made it
        os.environ[CACHE_ENV] = inherited
        return
    root = tempfile.mkdtemp(prefix="flexflock-test-cache-")
    shared = tempfile.mkdtemp(prefix="flexflock-test-shared-")
    os.environ[CACHE_ENV] = os.environ[RUN_CACHE_ENV] = root
    os.environ[RUN_SHARED_ENV] = shared
    config.stash[_OWNED] = (root, shared)


def pytest_unconfigure(config):
    for folder in config.stash.get(_OWNED, ()):
        shutil.rmtree(folder, ignore_errors=True)


def shared_once(name: str, build):
    """What ``build(folder)`` returns (a JSON value), computed once per test run for every worker.

    The first caller of ``name`` in the run holds the lock ``<shared>/<name>.lock`` while ``build`` writes
    into ``<shared>/<name>/`` and records its return value in ``<name>.json``; every other caller (the same
    process or another pytest-xdist worker) waits for the lock and then reads that record. A ``build`` that
    raises records nothing: the next caller tries again (and fails or skips in its own right).
    Callers must treat ``folder`` as read-only (copy before changing anything).
    """
    shared = Path(os.environ[RUN_SHARED_ENV])
    record, folder = shared / f"{name}.json", shared / name
    with open(shared / f"{name}.lock", "a") as lock:
        fcntl.flock(lock.fileno(), fcntl.LOCK_EX)  # released when the file closes (or the process dies)
        if record.exists():
            return json.loads(record.read_text())
        shutil.rmtree(folder, ignore_errors=True)  # the remains of a build that raised
        folder.mkdir()
        value = build(folder)
        tmp = record.with_suffix(".tmp")
        tmp.write_text(json.dumps(value))
        os.replace(tmp, record)
        return value


def pytest_report_header(config):
    return f"flexflock cache of this run: {os.environ.get(CACHE_ENV)}"


#: the seconds of each test module in a recent whole run (benchmarks/suite_timing.py --schedule writes it)
MODULE_SECONDS = Path(__file__).with_name("module_seconds.json")
#: modules that read one result of :func:`shared_once`: each group is one unit of pytest-xdist's work (one worker,
#: one module after the other), so the result is built once and no worker waits on another's build (two of
#: them started side by side, one would sit on the lock while the other renders: an idle core)
SHARED_GROUPS = {
    "synthetic-report": ("tests/reports/test_report_latex.py", "tests/reports/test_report.py",
                         "tests/reports/test_report_browser.py"),
    "real-report": ("tests/reports/test_report_real_ledger.py", "tests/reports/test_erratum_block.py"),
}
_GROUP_OF = {m: g for g, members in SHARED_GROUPS.items() for m in members}
#: the estimate for a module missing from MODULE_SECONDS (new since the table was written): per test, and
#: once more for a module with a ``slow`` test
_NEW_TEST_S, _NEW_SLOW_S = 0.05, 10.0


def _module(nodeid: str) -> str:
    return nodeid.split("::", 1)[0]


def _unit(module: str) -> str:
    """The unit of work ``module`` belongs to: its shared group, or itself."""
    return _GROUP_OF.get(module, module)


def _measured_seconds() -> dict:
    try:
        return json.loads(MODULE_SECONDS.read_text())["seconds"]
    except (OSError, ValueError, KeyError):  # no table: every module is estimated
        return {}


def schedule_order(items, measured: dict) -> dict:
    """{unit: rank}: the units of work (a module, or a group of :data:`SHARED_GROUPS`) longest first.

    Longest first (the classic LPT rule) keeps the last units short, so both workers finish close together; a
    unit's seconds are its modules' recorded seconds, or the estimate for a module the table does not know.
    """
    seconds: dict[str, float] = {}
    counted = set()
    for item in items:
        module = _module(item.nodeid)
        if module in measured:
            add = measured[module] if module not in counted else 0.0
        else:
            add = _NEW_TEST_S + (_NEW_SLOW_S if item.get_closest_marker("slow") and module not in counted else 0.0)
        counted.add(module)
        seconds[_unit(module)] = seconds.get(_unit(module), 0.0) + add
    return {u: k for k, u in enumerate(sorted(seconds, key=lambda u: -seconds[u]))}


def pytest_collection_modifyitems(config, items):
    if not os.environ.get("PYTEST_XDIST_WORKER"):
        return  # in process: the order of the files
    rank = schedule_order(items, _measured_seconds())
    groups = {m: k for members in SHARED_GROUPS.values() for k, m in enumerate(members)}
    # stable: the order of the tests within a module is kept, a group's modules in the order of SHARED_GROUPS
    items.sort(key=lambda item: (rank[_unit(_module(item.nodeid))], groups.get(_module(item.nodeid), 0)))


def pytest_xdist_make_scheduler(config, log):
    """Under ``--dist loadscope``: a group of :data:`SHARED_GROUPS` is one scope (one worker); other scopes are
    modules as usual. The units come in the workers' collection order (``--no-loadscope-reorder``): longest
    first."""
    if config.getvalue("dist") != "loadscope":
        return None
    from xdist.scheduler import LoadScopeScheduling

    class SharedGroupScheduling(LoadScopeScheduling):
        def _split_scope(self, nodeid: str) -> str:
            return _unit(_module(nodeid))

    return SharedGroupScheduling(config, log)
