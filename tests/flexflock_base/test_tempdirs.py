"""Private temporary folders (``flexflock-lib-*``, ``flexflock-spawn-*``) are removed on every exit path: at a
normal exit, by an interrupt (which ends the process with ``os._exit``: no atexit), for the descendants an
interrupt killed, and, for a process killed outright, by the next process that makes one; never one that a live
process holds.

Every case runs real processes on a temporary folder of their own (``TMPDIR``), so that nothing here depends
on, or touches, what other runs left in the machine's ``/tmp``.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from flexflock_base import tempdirs
from flexflock_base.errors import InvalidArgument
from tests.paths import ROOT


def _env(tmp) -> dict:
    env = dict(os.environ)
    env["TMPDIR"] = str(tmp)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env.pop("PYTHONWARNINGS", None)
    return env


def _folders(tmp) -> list[str]:
    return sorted(p.name for p in tmp.iterdir() if p.name.startswith("flexflock-"))


#: a process that makes its private library folder (through the cache's loader, with a copy in it), prints it,
#: and waits to be killed
_HOLDER = """
import os, sys, time
from flexflock_base.cache import private_copy
print(os.path.dirname(private_copy(b"library bytes", "holder.so")), flush=True)
time.sleep(120)
"""


def _start_holder(tmp) -> tuple[subprocess.Popen, str]:
    proc = subprocess.Popen([sys.executable, "-c", _HOLDER], stdout=subprocess.PIPE, text=True, env=_env(tmp))
    return proc, proc.stdout.readline().strip()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["sigint", "sigterm"])
def test_an_interrupt_mid_load_removes_the_private_folders(tmp_path, sig):
    """The signal arrives while a native library is being loaded from its private copy, with the spawn
    wrapper's folder made and a descendant holding a private folder of its own: the command ends with its one
    line and code, and no ``flexflock-*`` folder is left, neither its own nor the killed descendant's."""
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    code = f"""
import os, signal, subprocess, sys, time
from pathlib import Path
from flexflock_base.cache import load_native
from flexflock_base.interrupts import handling, spawn_with_sigint_ignored
child = subprocess.Popen([sys.executable, "-c", {_HOLDER!r}], stdout=subprocess.PIPE, text=True)
assert child.stdout.readline().startswith({str(tmp)!r})

def load(copy):  # the controllable point: inside the load, the copy in the private folder
    assert os.path.exists(copy)
    os.kill(os.getpid(), {int(sig)})
    time.sleep(10)

with handling("flexflock test"):
    spawn_with_sigint_ignored()
    load_native(Path({str(tmp_path / "cache" / "lib.so")!r}), build=lambda p: p.write_bytes(b"bytes"), load=load)
print("not reached")
"""
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=False,
                         env=_env(tmp))
    assert res.returncode == 128 + sig, res.stderr
    assert res.stderr == "flexflock test: interrupted; nothing written\n" and res.stdout == ""
    assert _folders(tmp) == []


def test_a_killed_process_s_folder_is_swept_by_the_next_one_and_a_live_one_is_kept(tmp_path):
    """SIGKILL leaves the folder; the next process that makes one removes it, and the folders of older versions
    (no lock file) untouched for an hour. It keeps the folder of a live process, a fresh unlocked one (maybe
    being made), another user's and a symlink (not followed)."""
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    dead, dead_folder = _start_holder(tmp)
    live, live_folder = _start_holder(tmp)
    try:
        dead.kill()
        dead.wait()
        assert os.path.isdir(dead_folder)  # SIGKILL: nothing could remove it
        old, fresh = tmp / "flexflock-lib-0ld_v3rs", tmp / "flexflock-lib-fr3sh_01"
        for folder in (old, fresh):
            folder.mkdir()
            (folder / "1_left.so").write_bytes(b"x")
        hour_ago = time.time() - tempdirs.UNLOCKED_AGE_S - 60
        os.utime(old, (hour_ago, hour_ago))
        target = tmp_path / "not_ours"
        target.mkdir()
        (target / "keep.txt").write_text("kept")
        (tmp / "flexflock-lib-999999999-symlink").symlink_to(target, target_is_directory=True)
        sweeper = "from flexflock_base.tempdirs import private_folder; print(private_folder('lib'))"
        res = subprocess.run([sys.executable, "-c", sweeper], capture_output=True, text=True, timeout=60,
                             check=True, env=_env(tmp))
        assert not os.path.exists(dead_folder) and not old.exists()
        assert sorted(os.listdir(live_folder)) == [".owner", "1_holder.so"]  # untouched
        assert fresh.is_dir() and (target / "keep.txt").read_text() == "kept"
        assert (tmp / "flexflock-lib-999999999-symlink").is_symlink()
        assert not os.path.exists(res.stdout.strip())  # the sweeper's own, removed at its normal exit
    finally:
        live.kill()
        live.wait()
    assert tempdirs.sweep("lib", root=str(tmp)) == [live_folder]  # its owner gone, the lock is free


def test_a_forked_child_makes_its_own_folder_and_leaves_its_parent_s(tmp_path):
    """A forked child shares the parent's lock (so its sweep spares the parent's folder), makes a folder of its
    own, and its normal exit removes only that one."""
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    code = """
import os
from flexflock_base.tempdirs import private_folder
mine = private_folder("lib")
pid = os.fork()
if pid == 0:
    theirs = private_folder("lib")
    assert theirs != mine and os.path.isdir(mine)
    print(theirs, flush=True)
else:
    assert os.waitpid(pid, 0)[1] == 0
    assert os.path.isdir(mine), "the child's exit removed its parent's folder"
    print(mine, flush=True)
"""
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=False,
                         env=_env(tmp))
    assert res.returncode == 0, res.stderr
    assert len(set(res.stdout.split())) == 2
    assert _folders(tmp) == []  # both removed at their normal exits


def test_unknown_kinds_are_refused():
    with pytest.raises(InvalidArgument, match="not a private folder kind"):
        tempdirs.private_folder("../x")


def test_an_interrupt_removes_the_staging_folders_in_the_output_folder(tmp_path):
    """The folders in which a report or a bag is assembled beside its target (``.report-*``, ``.NAME.*``) go with
    an interrupt, content and all; a folder the command created for them goes too, one that existed stays as it
    was."""
    old, new = tmp_path / "old_out", tmp_path / "new_out"
    old.mkdir()
    (old / "report.html").write_text("the previous report")
    code = f"""
import os, signal, time
from flexflock_base.atomic import new_staging_folder
from flexflock_base.interrupts import handling
with handling("flexflock test"):
    for parent in ({str(old)!r}, {str(new)!r}):
        stage = new_staging_folder(parent, prefix=".report-")
        (stage / "figures").mkdir()
        (stage / "figures" / "fig.pdf").write_bytes(b"half a figure")
    os.kill(os.getpid(), signal.SIGTERM)
    time.sleep(10)
"""
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=False,
                         env=_env(tmp_path))
    assert res.returncode == 143, res.stderr
    assert res.stderr == "flexflock test: interrupted; nothing written\n"
    assert sorted(p.name for p in old.iterdir()) == ["report.html"] and not new.exists()
