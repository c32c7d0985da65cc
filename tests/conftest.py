"""What every test shares: the Hypothesis profiles, a temporary cache of its own for each run, the run's
expensive results computed once per session.

* Hypothesis profiles are chosen by ``HYPOTHESIS_PROFILE`` (ci | dev | thorough); ``make test`` uses ci.
* The cache: a run never reads or writes the user's cache (``flexflock_base.cache.cache_root``), so its
  duration and its paths do not depend on what an earlier run or another checkout left there. The process
  that starts the run makes an empty folder and points ``FLEXFLOCK_CACHE`` at it (inherited by the
  commands the tests start and by pytest-xdist's workers, which share it: entries are written atomically);
  it is removed when the run ends. A test that needs a cache of its own still sets ``FLEXFLOCK_CACHE`` itself.
* ``slow`` marks the longest tests; they run in ``make test`` like every other test, and
  ``pytest -m "not slow"`` leaves them out of a quick local run. Under pytest-xdist (``make test`` runs
  ``-n auto --dist loadscope --no-loadscope-reorder``: a module stays on one worker, so its module-scoped
  fixtures are computed once) the modules with a slow test are handed out first, so that the longest
  modules do not start last and leave one core idle at the end.
"""
import os
import shutil
import tempfile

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
_OWNED = pytest.StashKey[str]()


def pytest_configure(config):
    inherited = os.environ.get(RUN_CACHE_ENV)
    if inherited and os.environ.get("PYTEST_XDIST_WORKER"):  # a worker of this run: the controller made it
        os.environ[CACHE_ENV] = inherited
        return
    root = tempfile.mkdtemp(prefix="flexflock-test-cache-")
    os.environ[CACHE_ENV] = os.environ[RUN_CACHE_ENV] = root
    config.stash[_OWNED] = root


def pytest_unconfigure(config):
    root = config.stash.get(_OWNED, None)
    if root is not None:
        shutil.rmtree(root, ignore_errors=True)


def pytest_report_header(config):
    return f"flexflock cache of this run: {os.environ.get(CACHE_ENV)}"


def pytest_collection_modifyitems(config, items):
    if not os.environ.get("PYTEST_XDIST_WORKER"):
        return  # in process: the order of the files
    slow_files = {item.nodeid.split("::", 1)[0] for item in items if item.get_closest_marker("slow")}
    items.sort(key=lambda item: item.nodeid.split("::", 1)[0] not in slow_files)  # stable: order within kept
