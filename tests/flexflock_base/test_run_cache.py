"""Each test run has a cache of its own (tests/conftest.py): a temporary folder, never the user's cache."""
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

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


def test_a_shared_result_is_built_once_per_run_and_a_failed_build_records_nothing(tmp_path, monkeypatch):
    from tests.conftest import RUN_SHARED_ENV, shared_once
    monkeypatch.setenv(RUN_SHARED_ENV, str(tmp_path))
    calls = []

    def build(folder):
        calls.append(folder)
        (folder / "made.txt").write_text("x")
        return {"file": str(folder / "made.txt")}

    def broken(folder):
        calls.append(folder)
        raise RuntimeError("no")

    with pytest.raises(RuntimeError):
        shared_once("thing", broken)
    first = shared_once("thing", build)
    assert shared_once("thing", build) == first and len(calls) == 2      # built once after the failure
    assert Path(first["file"]).read_text() == "x" and Path(first["file"]).parent == tmp_path / "thing"
