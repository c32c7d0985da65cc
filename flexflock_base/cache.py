"""The per-user content-addressed cache (JSON values, never pickle).

One folder per user, shared by every working directory: ``$FLEXFLOCK_CACHE`` when set, else
``$XDG_CACHE_HOME/flexflock``, else ``~/.cache/flexflock``. Keys hash the inputs *and* the source of the code
that computed the value (:func:`source_hash`), so a change to an equation or a tolerance invalidates exactly
the entries that depend on it. Writes are atomic (a rename), so racing processes never see a torn entry.

Every entry carries its own record, checked before it is used: a JSON entry is wrapped with its file name and
the sha256 of its value (:func:`write_record`, :func:`read_record`); a native library ``NAME.so`` has the
record ``NAME.so.sha256`` (name, size, sha256 of its bytes) and is loaded only through :func:`load_native`,
which verifies the bytes and hands the loader a private copy of exactly those bytes. A damaged, truncated,
empty or foreign entry (another entry's file, a file of an older format, a directory in its place) is a miss:
one line on stderr, the entry removed, the value recomputed. A cache that cannot be written (a full disk, a
read-only home) costs the speed-up, never the run: :func:`put` then says so once and goes on.
"""
from __future__ import annotations

import errno
import hashlib
import json
import os
import re
import shutil
import sys
import threading
from pathlib import Path

from .atomic import exclusive, keep_on_interrupt, write_text
from .errors import InputError
from .tempdirs import private_folder


def _in_cache(path: str) -> bool:
    try:
        return Path(path).resolve().is_relative_to(cache_root())
    except (OSError, ValueError):
        return False


#: the format of an entry's record; an entry without it (or of another format) is foreign
FORMAT = "flexflock-cache/2"
#: suffix of a native library's record file
RECORD_SUFFIX = ".sha256"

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
    """The value stored under ``namespace/k``, or ``None`` (missing, or damaged and then removed)."""
    _check_namespace(namespace)
    return read_record(cache_root() / namespace / f"{k}.json")


def put(namespace: str, k: str, value) -> None:
    """Store ``value`` (JSON) under ``namespace/k``; a cache that cannot be written is reported once, not raised."""
    _check_namespace(namespace)
    try:
        write_record(cache_root() / namespace / f"{k}.json", value)
    except OSError as exc:
        _unwritable(exc)


# ---- records: every entry checked before use -----------------------------------------------------------------
def _canonical(value) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), default=str)


def write_record(path, value) -> None:
    """Write ``value`` to ``path`` (atomically) with its record: the file's name and the sha256 of the value."""
    path = Path(path)
    body = _canonical(value)
    text = json.dumps({"format": FORMAT, "name": path.name, "sha256": hashlib.sha256(body.encode()).hexdigest(),
                       "value": json.loads(body)}, sort_keys=True, separators=(",", ":"))
    _clear_in_the_way(path)
    write_text(path, text + "\n")


def read_record(path, *, quiet: bool = False):
    """The value written by :func:`write_record` at ``path``, or ``None``: missing, or damaged (then removed with
    one line on stderr unless ``quiet``) -- unreadable, not JSON, of another format, another entry's file, or a hash
    that differs."""
    path = Path(path)
    if not os.path.lexists(path):
        return None
    try:
        ident = os.stat(path)
        rec = json.loads(path.read_bytes())
    except IsADirectoryError:
        return _damaged(path, "is a directory", None, quiet)
    except OSError as exc:
        return _damaged(path, f"unreadable ({exc.strerror or exc})", None, quiet)
    except ValueError:
        return _damaged(path, "is not valid JSON (truncated or damaged)", ident, quiet)
    if not isinstance(rec, dict) or rec.get("format") != FORMAT or "value" not in rec:
        return _damaged(path, "is not a flexflock cache record (foreign or older format)", ident, quiet)
    if rec.get("name") != path.name:
        return _damaged(path, f"holds the entry {str(rec.get('name'))[:80]!r} (a foreign file)", ident, quiet)
    if hashlib.sha256(_canonical(rec["value"]).encode()).hexdigest() != rec.get("sha256"):
        return _damaged(path, "does not match its sha256 (damaged)", ident, quiet)
    return rec["value"]


def _damaged(path: Path, reason: str, ident, quiet: bool = False) -> None:
    """Report a damaged entry in one line and remove it (a directory too; a file only if it is still the one
    that was read: a racing writer may have put a good entry there meanwhile)."""
    if not quiet:
        print(f"flexflock: cache entry {path} {reason}; removed, recomputing", file=sys.stderr)
    try:
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path, ignore_errors=True)
        elif ident is None or _same_file(path, ident):
            path.unlink(missing_ok=True)
    except OSError:
        pass


def _same_file(path: Path, ident) -> bool:
    try:
        st = os.stat(path)
    except OSError:
        return False
    return (st.st_ino, st.st_dev, st.st_mtime_ns) == (ident.st_ino, ident.st_dev, ident.st_mtime_ns)


def _clear_in_the_way(path: Path) -> None:
    """A directory where an entry belongs would make the rename fail: it is a damaged entry."""
    if path.is_dir() and not path.is_symlink():
        _damaged(path, "is a directory", None)


_UNWRITABLE: list = []


def _unwritable(exc: Exception) -> None:
    if not _UNWRITABLE:  # once per process: the run goes on without storing
        _UNWRITABLE.append(exc)
        why = getattr(exc, "strerror", None) or next((t for t in _NO_ROOM_TEXT if t in str(exc)), str(exc)[:80])
        print(f"flexflock: the cache {cache_root()} cannot be written ({why}); going on without it", file=sys.stderr)


# ---- native libraries ------------------------------------------------------------------------------------------
#: a counter that keeps the path of every copy this process loads unique for the life of the process (the
#: dynamic loader takes a path it has loaded before for the same library)
_PRIVATE: dict = {"n": 0}
_PRIVATE_LOCK = threading.Lock()


def load_native(path, *, build, load):
    """Load the shared library cached at ``path``, building it first when it is missing or damaged.

    Parameters
    ----------
    path : Path
        The library's place in the cache (its name is its content key).
    build : callable
        ``build(path)`` writes the library to ``path`` (atomically); called under ``path``'s lock, so that
        processes racing on one key build it once.
    load : callable
        ``load(file)`` loads a library file (``ctypes.CDLL``, ``casadi.external``); it is given a private copy
        of the verified bytes, never the cache file, so that nothing done to the cache file after the check (a
        writer cutting it short, which a mapped library answers with SIGBUS) reaches the loaded code.

    The bytes must match the record ``path.sha256`` (name, size, sha256); a library without a record, of other
    bytes or a directory in its place is damaged: one line on stderr, removed, rebuilt.
    """
    path = Path(path)
    with exclusive(path.with_name(path.name + ".lock")):
        data = verified_bytes(path)
        if data is None:
            _remove_quietly(path)
            try:
                build(path)
            except (OSError, RuntimeError) as exc:
                if not _no_room(exc, path.parent):
                    raise
                _unwritable(exc)  # a full or read-only cache: built where this process can, used, not kept
                return _load_private(_private_path(path.name), build, load)
            data = path.read_bytes()
            try:
                write_record(_record_path(path), {"name": path.name, "size": len(data),
                                                  "sha256": hashlib.sha256(data).hexdigest()})
            except OSError as exc:  # the library is used all the same; the next run rebuilds it
                _unwritable(exc)
        try:
            copy = private_copy(data, path.name)
        except OSError:  # no room for the copy: load the file just verified, still under its lock
            return load(str(path))
    return _load_private(copy, None, load)


def _load_private(copy: str, build, load):
    """``load(copy)`` of a file in this process's private folder (built there first when ``build`` is given),
    removed once loaded (the library stays mapped; the name is never used again in this process)."""
    try:
        if build is not None:
            build(Path(copy))
        return load(copy)
    finally:
        Path(copy).unlink(missing_ok=True)


#: errors that say the cache cannot hold a file (rather than that the build itself failed)
_NO_ROOM_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM})
_NO_ROOM_TEXT = ("No space left on device", "Disk quota exceeded", "Read-only file system", "Permission denied")


def _no_room(exc: Exception, folder: Path) -> bool:
    if isinstance(exc, OSError) and exc.errno in _NO_ROOM_ERRNOS:
        return True
    if any(t in str(exc) for t in _NO_ROOM_TEXT):
        return True
    try:
        st = os.statvfs(folder)
    except OSError:
        return True
    return st.f_bavail * st.f_frsize < 2**20


def _record_path(path: Path) -> Path:
    return path.with_name(path.name + RECORD_SUFFIX)


def verified_bytes(path) -> bytes | None:
    """The bytes of the native library at ``path`` if they match its record, else ``None`` (missing; or
    damaged, then the library and its record are removed with one line on stderr)."""
    path = Path(path)
    record = _record_path(path)
    if not os.path.lexists(path):
        if os.path.lexists(record):
            _remove_quietly(record)
        return None
    rec = read_record(record, quiet=True)
    if rec is None:
        return _damaged_library(path, record, "has no valid record (foreign, older or damaged)")
    try:
        data = path.read_bytes()
    except IsADirectoryError:
        return _damaged_library(path, record, "is a directory")
    except OSError as exc:
        return _damaged_library(path, record, f"is unreadable ({exc.strerror or exc})")
    if not isinstance(rec, dict) or rec.get("name") != path.name:
        return _damaged_library(path, record, "has the record of another library")
    if len(data) != rec.get("size"):
        return _damaged_library(path, record, f"has {len(data)} bytes, its record says {rec.get('size')} (truncated)")
    if hashlib.sha256(data).hexdigest() != rec.get("sha256"):
        return _damaged_library(path, record, "does not match its sha256 (damaged)")
    return data


def _damaged_library(path: Path, record: Path, reason: str) -> None:
    print(f"flexflock: cache entry {path} {reason}; removed, rebuilding", file=sys.stderr)
    _remove_quietly(path)
    _remove_quietly(record)


def _remove_quietly(path: Path) -> None:
    try:
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path, ignore_errors=True)
        else:
            path.unlink(missing_ok=True)
    except OSError:
        pass


def _private_path(name: str) -> str:
    """A path in this process's private temporary folder (``flexflock-lib-PID-*``, mode 0700, removed on every
    exit path: :func:`flexflock_base.tempdirs.private_folder`), ``N_name``, never used before here."""
    with _PRIVATE_LOCK:
        _PRIVATE["n"] += 1
        return os.path.join(private_folder("lib"), f"{_PRIVATE['n']}_{name}")


def private_copy(data: bytes, name: str) -> str:
    """A new file of this process's private temporary folder holding ``data`` (see :func:`_private_path`)."""
    target = _private_path(name)
    fd = os.open(target, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o700)
    try:
        view = memoryview(data)
        while view:
            view = view[os.write(fd, view):]
    except OSError:
        os.close(fd)
        os.unlink(target)
        raise
    os.close(fd)
    return target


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


keep_on_interrupt(_in_cache)  # what a run stored in the cache stays useful after an interrupt
