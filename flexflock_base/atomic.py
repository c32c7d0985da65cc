"""Atomic file output: write to a temporary file in the target directory, then rename."""
from __future__ import annotations

import fcntl
import json
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def atomic_path(path, suffix: str = ""):
    """Yield a temporary path beside ``path``; rename it onto ``path`` only if the block succeeds."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix or path.suffix, dir=path.parent)
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600; give the file the mode a plain open() would
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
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
            t.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=f".{t.name}.", suffix=t.suffix, dir=t.parent)
            os.close(fd)
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)
            tmps.append(Path(tmp))
        yield list(tmps)
        for tmp, t in zip(tmps, targets):
            os.replace(tmp, t)
    except BaseException:
        for tmp in tmps:
            try:
                os.unlink(tmp)
            except FileNotFoundError:
                pass
        raise
