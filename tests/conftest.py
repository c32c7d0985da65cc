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
  fixtures are computed once) the modules of ``FIRST`` are handed out first, then the other modules with a slow
  test, so that the longest modules do not start last and leave one core idle at the end; the modules of
  ``LAST`` (readers of a shared render) go last.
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


#: modules handed out first under pytest-xdist, in this order: the longest (the native builds of the Verlet
#: tests) and those that build a result other modules read (:func:`shared_once`), so the build is made before
#: its readers start
FIRST = ("tests/flexflock_ref/engines/test_engine_exactness.py",
         "tests/reports/test_report_real_ledger.py",      # builds the real report
         "tests/reports/test_report_latex.py",            # builds the synthetic report
         "tests/flexflock_ref/test_simulate.py")
#: modules handed out last: they read a shared render built by a FIRST module, and would otherwise wait on
#: its lock (an idle core) when started beside it
LAST = ("tests/reports/test_erratum_block.py", "tests/reports/test_report.py", "tests/reports/test_report_browser.py")


def _schedule_rank(module: str, slow_files: set) -> tuple:
    if module in FIRST:
        return (0, FIRST.index(module))
    if module in LAST:
        return (3, LAST.index(module))
    return (1 if module in slow_files else 2, 0)


def pytest_collection_modifyitems(config, items):
    if not os.environ.get("PYTEST_XDIST_WORKER"):
        return  # in process: the order of the files
    slow_files = {item.nodeid.split("::", 1)[0] for item in items if item.get_closest_marker("slow")}
    # stable: the order of the tests within a module is kept
    items.sort(key=lambda item: _schedule_rank(item.nodeid.split("::", 1)[0], slow_files))
