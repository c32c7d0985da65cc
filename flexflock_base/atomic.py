"""Atomic file output: write to a temporary file in the target directory, then rename.

The temporary files of writes in progress are registered, and each rename is done under
:func:`flexflock_base.interrupts.committing`: once a SIGINT/SIGTERM has arrived nothing is renamed into place
any more, and the interrupt removes the registered temporary files (:func:`remove_pending`) before it exits,
together with the files the command created, and puts back the previous content of the files it replaced.
"""
from __future__ import annotations

import fcntl
import json
import os
import secrets
import shutil
import tempfile
import threading
import time
from contextlib import contextmanager
from pathlib import Path

from .interrupts import active, committing, on_exit, on_interrupt

#: temporary files of the writes in progress in this process (removed by an interrupt)
_PENDING: set[str] = set()
_PENDING_LOCK = threading.Lock()
#: under the command line's interrupt handling: the files this command created (targets that did not exist
#: before their rename) and the top-most folders it created, removed by an interrupt so that an interrupted
#: command leaves nothing of its own
_CREATED: list[str] = []
_CREATED_DIRS: list[str] = []
#: ... and the files it replaced: target -> a hard link to its previous content (``.NAME.*.prev`` beside it),
#: put back by an interrupt and removed when the command ends without one. The first replacement's link is
#: kept, so a file written twice comes back as it was before the command.
_REPLACED: dict[str, str] = {}
#: predicates ``path -> bool`` of what an interrupt keeps (the per-user cache: :mod:`.cache` registers it)
_KEEP: list = []
#: folders in which outputs are assembled before they are renamed into place (:func:`new_staging_folder`),
#: removed with everything in them by an interrupt
_STAGING: set[str] = set()


def keep_on_interrupt(predicate) -> None:
    """Files and folders for which ``predicate(path)`` holds are not removed by an interrupt."""
    _KEEP.append(predicate)


def _kept(path: str) -> bool:
    return any(k(path) for k in _KEEP)


def _mkdir(folder: Path) -> None:
    """``folder.mkdir(parents=True)``, remembering the top-most folder it creates (see :data:`_CREATED_DIRS`)."""
    if folder.is_dir():
        return
    top = folder
    while not top.parent.exists() and top.parent != top:
        top = top.parent
    folder.mkdir(parents=True, exist_ok=True)
    if active() and not _kept(str(top)):
        with _PENDING_LOCK:
            _CREATED_DIRS.append(str(top))


def _temp_beside(path: Path, suffix: str) -> Path:
    """A new empty temporary file beside ``path`` with the mode a plain ``open()`` would give, registered."""
    _mkdir(path.parent)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    with _PENDING_LOCK:
        _PENDING.add(tmp)
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600
    return Path(tmp)


def _discard(tmp: Path) -> None:
    try:
        os.unlink(tmp)
    except FileNotFoundError:
        pass
    with _PENDING_LOCK:
        _PENDING.discard(str(tmp))


def _publish(pairs) -> None:
    """Rename each temporary file onto its target, unless the process is being interrupted (then the
    thread waits for the interrupt to end the process: nothing of this write appears)."""
    with committing() as allowed:
        if allowed:
            record = active()
            for tmp, target in pairs:
                tracked = record and not _kept(str(target))
                new = tracked and not os.path.lexists(target)
                if tracked and not new and str(target) not in _REPLACED:
                    _keep_previous(Path(target))
                os.replace(tmp, target)
                with _PENDING_LOCK:
                    _PENDING.discard(str(tmp))
                    if new:
                        _CREATED.append(str(target))
            return
    while True:  # interrupted: the watchdog removes the temporary files and ends the process
        time.sleep(1.0)


def _keep_previous(target: Path) -> None:
    """Hard-link ``target``'s current content beside it (no copy: the rename then only moves the name)."""
    if not target.is_file():
        return
    prev = str(target.parent / f".{target.name}.{secrets.token_hex(6)}.prev")
    try:
        os.link(target, prev)
    except OSError:  # a file system without hard links: the replaced file keeps its new content
        return
    with _PENDING_LOCK:
        _REPLACED[str(target)] = prev


def new_staging_folder(parent, *, prefix: str) -> Path:
    """A new folder in ``parent`` (``PREFIXxxxxxxxx``, mode 0700) in which to assemble outputs before they are
    renamed into ``parent``; the caller removes it with :func:`remove_staging_folder` (in a ``finally``), and
    an interrupt, which skips ``finally`` blocks, removes it with its content."""
    parent = Path(parent)
    _mkdir(parent)
    folder = tempfile.mkdtemp(prefix=prefix, dir=parent)
    with _PENDING_LOCK:
        _STAGING.add(folder)
    return Path(folder)


def remove_staging_folder(folder) -> None:
    """Remove a folder of :func:`new_staging_folder` with what is left in it."""
    shutil.rmtree(folder, ignore_errors=True)
    with _PENDING_LOCK:
        _STAGING.discard(str(folder))


def drop_previous() -> None:
    """The command ended without an interrupt: its replacements stand; remove the links to the old contents."""
    with _PENDING_LOCK:
        prevs = list(_REPLACED.values())
        _REPLACED.clear()
    for prev in prevs:
        try:
            os.unlink(prev)
        except OSError:
            pass


def remove_pending() -> int:
    """Remove the temporary files of every write in progress and what this command created (files, then the
    folders it made, where empty); returns how many files were removed."""
    with _PENDING_LOCK:
        files = list(_PENDING) + _CREATED
        dirs = list(reversed(_CREATED_DIRS))
        replaced = dict(_REPLACED)
        staging = list(_STAGING)
        _STAGING.clear()
        _PENDING.clear()
        _CREATED.clear()
        _CREATED_DIRS.clear()
        _REPLACED.clear()
    for target, prev in replaced.items():  # the previous contents back in place (one rename each)
        try:
            os.replace(prev, target)
        except OSError:
            pass
    n = 0
    for f in files:
        try:
            os.unlink(f)
            n += 1
        except OSError:
            pass
    for folder in staging:
        shutil.rmtree(folder, ignore_errors=True)
    for d in dirs:  # deepest first; a folder holding anything else (another process's output) stays
        for sub, _dirs, _files in sorted(os.walk(d, topdown=False), key=lambda w: -len(w[0])):
            try:
                os.rmdir(sub)
            except OSError:
                pass
    return n


@contextmanager
def atomic_path(path, suffix: str = ""):
    """Yield a temporary path beside ``path``; rename it onto ``path`` only if the block succeeds."""
    path = Path(path)
    tmp = _temp_beside(path, suffix or path.suffix)
    try:
        yield tmp
        _publish([(tmp, path)])
    except BaseException:
        _discard(tmp)
        raise


@contextmanager
def exclusive(path):
    """Hold an exclusive lock on the file ``path`` (created if missing) for the block, across processes.

    For work that several processes may start at once on the same output (e.g. the same library built by
    two Dask workers): the later ones wait, then find the output made (the block must check for it). The
    lock is released when the block ends or the process dies (``flock`` on an open file), so a crash never
    leaves it held. The lock file is removed at the end of the block: a process still waiting on the removed
    file then holds a lock nobody else sees, which costs at most one duplicate of the work, never a wrong
    output (the block's output is written atomically).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a") as fh:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            path.unlink(missing_ok=True)
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)


def write_text(path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def write_json(path, obj) -> None:
    write_text(path, json.dumps(obj, indent=2, sort_keys=True, default=str) + "\n")


@contextmanager
def staged(*paths):
    """Write a set of files that appears all together or not at all.

    Yields one temporary path per target (beside it, same suffix). When the block succeeds they are
    renamed onto the targets in the order given — put the metadata last, so a reader that sees it sees the
    whole set. On any failure (an exception, KeyboardInterrupt, or SystemExit from a SIGTERM handler) every
    temporary file is removed and no target is touched.
    """
    targets = [Path(p) for p in paths]
    if len({t.resolve() for t in targets}) != len(targets):
        raise ValueError("staged outputs must be distinct files")
    tmps = []
    try:
        for t in targets:
            tmps.append(_temp_beside(t, t.suffix))
        yield list(tmps)
        _publish(list(zip(tmps, targets)))
    except BaseException:
        for tmp in tmps:
            _discard(tmp)
        raise


on_interrupt(remove_pending)
on_exit(drop_previous)
