"""Each test run has a cache of its own (tests/conftest.py): a temporary folder, never the user's cache."""
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from flexflock_base import cache
from tests.conftest import CACHE_ENV, RUN_CACHE_ENV
from tests.paths import ROOT


def _users_cache() -> Path:
    """Where the cache would be without the run's folder (cache_root's rule with FLEXFLOCK_CACHE unset)."""
    xdg = os.environ.get("XDG_CACHE_HOME")
    return ((Path(xdg).expanduser() if xdg else Path.home() / ".cache") / "flexflock").resolve()


def test_the_run_cache_is_a_temporary_folder_not_the_users():
    root = cache.cache_root()
    assert root == Path(os.environ[RUN_CACHE_ENV]).resolve() == Path(os.environ[CACHE_ENV]).resolve()
    assert root != _users_cache()
    assert root.is_relative_to(Path(tempfile.gettempdir()).resolve())
    assert root.name.startswith("flexflock-test-cache-")


def test_a_command_started_by_a_test_uses_the_run_cache(tmp_path):
    out = subprocess.run([sys.executable, "-c", "from flexflock_base import cache; print(cache.cache_root())"],
                         capture_output=True, text=True, check=True, cwd=tmp_path,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert Path(out.stdout.strip()) == cache.cache_root()
