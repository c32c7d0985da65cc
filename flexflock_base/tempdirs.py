"""Private temporary folders of a process: removed on every exit path; those of dead processes swept.

:func:`private_folder` gives this process its folder of a kind, ``$TMPDIR/flexflock-KIND-PID-XXXXXXXX``
(mode 0700, so no other user can swap a file in it): the private copies of the native libraries it loads
(:mod:`.cache`, kind ``lib``; the compiler's temporary files go there too), the wrapper its spawned workers
start through (:mod:`.interrupts`, kind ``spawn``). The folder is removed

* at the process's normal exit (:mod:`atexit`; only by the process that made it, not by a forked child);
* by an interrupt, which ends the process with ``os._exit`` and so skips atexit:
  :func:`flexflock_base.interrupts.finish` calls :func:`remove_own`, and :func:`sweep` for the folders of the
  descendants it has just killed;
* when its process was killed outright (SIGKILL, a crash, a worker killed by its nanny): by the next process
  that makes a folder of the same kind (:func:`sweep`).

Sweeping never removes a folder a live process uses. Each folder holds ``.owner``, a file its process keeps
open with an exclusive :func:`fcntl.flock` for its whole life; the kernel drops the lock when the process
ends, however it ends (and a forked child, which shares the open file, keeps it while it lives). A folder whose
lock can be taken has no live owner and is removed; one whose lock is held is left alone. ``.owner`` is locked
before it gets its name, so it never exists unlocked while its owner lives. Folders without ``.owner`` (made
by a version before the lock, or being made right now) are removed only when untouched for
:data:`UNLOCKED_AGE_S`: a process of that version writes a file there just before it loads it and
deletes it right after, so an hour-old, unlocked folder is not in use.
"""
from __future__ import annotations

import atexit
import fcntl
import os
import re
import shutil
import stat
import tempfile
import threading
import time

from .errors import InvalidArgument

__all__ = ["KINDS", "UNLOCKED_AGE_S", "folder_pattern", "private_folder", "remove_own", "sweep"]

#: seconds after which a folder without a lock file (an older version's, or a creation cut short) is removed
UNLOCKED_AGE_S = 3600.0
#: the lock file held by the folder's process
OWNER = ".owner"

#: the kinds of private folders: the copies of the native libraries a process loads (:mod:`.cache`), the
#: wrapper its spawned workers start through (:mod:`.interrupts`)
KINDS = ("lib", "spawn")
#: kind -> (folder, owning pid, the open lock file); replaced in a forked child at its first call
_OWN: dict[str, tuple[str, int, int]] = {}
_LOCK = threading.Lock()


def folder_pattern(kind: str) -> re.Pattern:
    """The names of ``kind``'s folders: ``flexflock-KIND-PID-XXXXXXXX`` and, of versions before the pid stamp,
    ``flexflock-KIND-XXXXXXXX`` (group ``pid`` is then ``None``)."""
    _check_kind(kind)
    return re.compile(rf"flexflock-{kind}-(?:(?P<pid>\d+)-)?[A-Za-z0-9_]+")


def private_folder(kind: str) -> str:
    """This process's private folder of ``kind`` (one of :data:`KINDS`), made at the first call in the process
    (after a :func:`sweep` of the dead processes' folders of that kind) and again should it have vanished."""
    _check_kind(kind)
    with _LOCK:
        own = _OWN.get(kind)
        if own is not None and own[1] == os.getpid() and os.path.isdir(own[0]):
            return own[0]
        if own is None or own[1] != os.getpid():
            sweep(kind)  # the first folder of this process (a forked child's included)
        elif own[1] == os.getpid():  # vanished under us: its lock file is gone with it
            _close(own[2])
        folder = tempfile.mkdtemp(prefix=f"flexflock-{kind}-{os.getpid()}-")
        fd = _lock_owner(folder)
        if not _OWN:
            atexit.register(remove_own)
        _OWN[kind] = (folder, os.getpid(), fd)
        return folder


def remove_own() -> None:
    """Remove the folders this process made (not those of the process it was forked from).

    Also called by an interrupt's watchdog while the main thread is held wherever the signal found it, maybe
    inside :func:`private_folder`: it waits for that lock a moment only, then goes on without it."""
    locked = _LOCK.acquire(timeout=0.2)
    try:
        for kind, (folder, pid, fd) in list(_OWN.items()):
            if pid == os.getpid():
                shutil.rmtree(folder, ignore_errors=True)
                _close(fd)
                _OWN.pop(kind, None)
    finally:
        if locked:
            _LOCK.release()


def sweep(kind: str, *, root: str | None = None, owners=None, wait_s: float = 0.0,
          unlocked_age_s: float = UNLOCKED_AGE_S) -> list[str]:
    """Remove the folders of ``kind`` under ``root`` (default: the temporary folder) that no live process uses
    (see the module docstring); returns them.

    Parameters
    ----------
    owners : collection of int, optional
        Only the folders stamped with these pids (the processes an interrupt has just killed).
    wait_s : float
        Seconds to keep retrying a held lock of such a folder (a killed process releases it when it is gone).
    unlocked_age_s : float
        Age (since the last change) after which a folder without a lock file is removed.
    """
    root = tempfile.gettempdir() if root is None else root
    pattern = folder_pattern(kind)
    try:
        names = os.listdir(root)
    except OSError:
        return []
    deadline = time.monotonic() + wait_s
    removed = []
    for name in names:
        m = pattern.fullmatch(name)
        if m is None or (owners is not None and (m["pid"] is None or int(m["pid"]) not in owners)):
            continue
        folder = os.path.join(root, name)
        if _remove_if_unused(folder, unlocked_age_s, deadline):
            removed.append(folder)
    return removed


def _remove_if_unused(folder: str, unlocked_age_s: float, deadline: float) -> bool:
    try:
        st = os.lstat(folder)
    except OSError:
        return False
    # a symlink or another user's folder is never ours to remove
    if not stat.S_ISDIR(st.st_mode) or st.st_uid != os.geteuid():
        return False
    try:
        fd = os.open(os.path.join(folder, OWNER), os.O_RDONLY | os.O_NOFOLLOW)
    except FileNotFoundError:
        if time.time() - st.st_mtime < unlocked_age_s:
            return False
        shutil.rmtree(folder, ignore_errors=True)
        return True
    except OSError:
        return False
    try:
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:  # a live owner (or one still dying)
                if time.monotonic() >= deadline:
                    return False
                time.sleep(0.01)
        shutil.rmtree(folder, ignore_errors=True)  # under the lock: a second sweeper skips it meanwhile
        return True
    finally:
        os.close(fd)


def _lock_owner(folder: str) -> int:
    """Create ``folder/.owner`` already locked: locked under a temporary name, then renamed (the lock belongs
    to the open file, which the rename keeps), so that a sweeper never sees it unlocked."""
    tmp = os.path.join(folder, OWNER + ".new")
    fd = os.open(tmp, os.O_RDONLY | os.O_CREAT | os.O_EXCL, 0o600)
    fcntl.flock(fd, fcntl.LOCK_EX)
    os.rename(tmp, os.path.join(folder, OWNER))
    return fd


def _close(fd: int) -> None:
    try:
        os.close(fd)
    except OSError:
        pass


def _check_kind(kind: str) -> None:
    if kind not in KINDS:
        raise InvalidArgument(f"not a private folder kind: {kind!r} (one of {', '.join(KINDS)})")
