"""The per-user content-addressed cache (JSON values, never pickle).

One folder per user, shared by every working directory: ``$FLEXFLOCK_CACHE`` when set, else
``$XDG_CACHE_HOME/flexflock``, else ``~/.cache/flexflock``. Keys hash the inputs *and* the source of the code
that computed the value (:func:`source_hash`), so a change to an equation or a tolerance invalidates exactly
the entries that depend on it. Writes are atomic (a rename), so racing processes never see a torn entry; a
corrupt entry is a miss.
"""
from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
from pathlib import Path

from .atomic import write_json
from .errors import InputError

_NAMESPACE = re.compile(r"[A-Za-z0-9_-]{1,64}")


def cache_root() -> Path:
    """The cache folder (read from the environment at each call, so tests can redirect it)."""
    env = os.environ.get("FLEXFLOCK_CACHE")
    if env:
        return Path(env).expanduser().resolve()
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
    return (base / "flexflock").resolve()


def source_hash(package_dir, *modules: str) -> str:
    """Hash of the named modules' source in ``package_dir`` (every ``*.py`` there when none are named)."""
    pkg = Path(package_dir)
    files = sorted(pkg.glob("*.py")) if not modules else [pkg / f"{m}.py" for m in modules]
    return files_hash(files, root=pkg)


def files_hash(files, *, root=None) -> str:
    """Hash of the contents and (relative) names of ``files``."""
    h = hashlib.sha256()
    for f in files:
        f = Path(f)
        h.update(str(f.relative_to(root) if root else f.name).encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def key(*parts) -> str:
    """A cache key: the hash of ``parts`` rendered as canonical JSON."""
    return hashlib.sha256(json.dumps(parts, sort_keys=True, default=str).encode()).hexdigest()[:24]


def get(namespace: str, k: str):
    """The value stored under ``namespace/k``, or ``None`` (missing or corrupt)."""
    _check_namespace(namespace)
    path = cache_root() / namespace / f"{k}.json"
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def put(namespace: str, k: str, value) -> None:
    _check_namespace(namespace)
    write_json(cache_root() / namespace / f"{k}.json", value)


def info() -> dict:
    """Location, and per namespace the number of entries and their size in bytes."""
    root = cache_root()
    spaces = {}
    if root.is_dir():
        for d in sorted(p for p in root.iterdir() if p.is_dir()):
            files = [f for f in d.rglob("*") if f.is_file()]
            spaces[d.name] = {"entries": len(files), "bytes": sum(f.stat().st_size for f in files)}
    return {"root": str(root), "namespaces": spaces}


def _check_namespace(namespace: str) -> None:
    if not _NAMESPACE.fullmatch(namespace):
        raise InputError(f"not a cache namespace name: {namespace!r} (letters, digits, '_' and '-')",
                         field="namespace")


def clear(namespace: str | None = None) -> int:
    """Remove one namespace (or the whole cache); returns the number of files removed."""
    if namespace is not None:
        _check_namespace(namespace)
    root = cache_root()
    target = root / namespace if namespace else root
    if not target.is_dir():
        return 0
    n = sum(1 for f in target.rglob("*") if f.is_file())
    shutil.rmtree(target, ignore_errors=True)
    return n
