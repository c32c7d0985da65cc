"""Multi-file outputs of the oracle (``golden --out DIR``, ``codegen --c DIR``): all files or none.

:func:`write_tree` stages every file beside its target (:func:`flexflock_base.atomic.staged`) and renames
them into place at the end, the metadata file last; on any failure (an exception, Ctrl-C, SIGTERM turned
into SystemExit by the CLI) the staged files are removed and so are the folders it created, so nothing
is left behind.
"""
from __future__ import annotations

import os
from pathlib import Path

from flexflock_base.atomic import staged


def _missing_dirs(paths) -> list[Path]:
    """Folders that do not exist yet and would be created for ``paths``, deepest first."""
    out = set()
    for p in paths:
        d = Path(p).parent
        while not d.exists():
            out.add(d)
            d = d.parent
    return sorted(out, key=lambda d: len(d.parts), reverse=True)


def write_tree(root, files: dict, *, last: str | None = None, mode: int | None = None) -> list[Path]:
    """Write ``files`` (path relative to ``root`` -> bytes) so that they appear together or not at all.

    Parameters
    ----------
    root : path-like
        Output folder (created if needed; removed again on failure if this call created it).
    files : dict of str -> bytes
    last : str, optional
        The metadata file (a key of ``files``), renamed into place after every other one.
    mode : int, optional
        File mode of the written files (default: what a plain ``open`` would give).

    Returns
    -------
    list of Path
        The written files, sorted.
    """
    root = Path(root)
    names = sorted(files)
    if last is not None:
        names.remove(last)
        names.append(last)
    targets = [root / n for n in names]
    created = _missing_dirs([*targets, root / "_"])
    try:
        with staged(*targets) as tmps:
            for name, tmp in zip(names, tmps):
                tmp.write_bytes(files[name])
                if mode is not None:
                    os.chmod(tmp, mode)
    except BaseException:
        for d in created:  # deepest first; only folders this call created, and only if empty
            try:
                d.rmdir()
            except OSError:
                pass
        raise
    return sorted(targets)
