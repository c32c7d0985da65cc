"""Reading user files as data, within :data:`~flexflock_base.limits.LIMITS`, with one-line errors.

Every function raises :class:`~flexflock_base.errors.InputError` naming the file (and the field where there
is one) for any malformed, oversized or undecodable input, and never executes or unpickles anything.
"""
from __future__ import annotations

import json
import math
import os
import zipfile
import zlib
from pathlib import Path

import numpy as np

from .errors import InputError
from .limits import LIMITS, Limits


def _check_file(p: Path, src: str, what: str, max_bytes: int) -> None:
    """A readable regular file of at most ``max_bytes`` (checked before anything is read)."""
    if p.is_dir():
        raise InputError(f"is a directory, expected {what}", source=src)
    try:
        size = p.stat().st_size
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror or exc}", source=src) from None
    if size > max_bytes:
        raise InputError(f"{size} bytes, larger than the limit of {max_bytes}", source=src)


def read_text(path, *, what: str = "file", limits: Limits = LIMITS) -> str:
    """The UTF-8 text of ``path`` (at most ``limits.max_text_bytes``)."""
    p = Path(path)
    src = str(path)
    _check_file(p, src, f"a {what}", limits.max_text_bytes)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror or exc}", source=src) from None
    return decode_text(data, src)


def decode_text(data: bytes, src: str) -> str:
    if data[:2] in (b"\xff\xfe", b"\xfe\xff"):
        raise InputError("encoded as UTF-16; save it as UTF-8", source=src)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise InputError(f"not UTF-8 text (byte 0x{data[exc.start]:02x} on line {line})", source=src) from None
    if "\x00" in text:
        raise InputError("contains NUL characters: not a text file", source=src)
    return text


def _bounded_int(s: str, src: str, limits: Limits):
    if len(s.lstrip("+-")) > limits.max_int_digits:
        raise InputError(f"integer literal of {len(s)} digits (limit {limits.max_int_digits})", source=src)
    return int(s)


def _no_constant(name, src):
    raise InputError(f"{name} is not a JSON number (use a finite value)", source=src)


def json_depth(text: str) -> int:
    """Largest nesting depth of brackets outside strings (computed without recursion)."""
    depth = best = 0
    in_str = esc = False
    for ch in text:
        if in_str:
            if esc:
                esc = False
            elif ch == "\\":
                esc = True
            elif ch == '"':
                in_str = False
        elif ch == '"':
            in_str = True
        elif ch in "[{":
            depth += 1
            best = max(best, depth)
        elif ch in "]}":
            depth -= 1
    return best


def load_json(text: str, src: str, *, limits: Limits = LIMITS):
    """Parse JSON text: finite numbers only, bounded integers, bounded nesting."""
    depth = json_depth(text)
    if depth > limits.max_json_depth:
        raise InputError(f"JSON nested {depth} deep (limit {limits.max_json_depth})", source=src)
    try:
        return json.loads(text, parse_int=lambda s: _bounded_int(s, src, limits),
                          parse_constant=lambda name: _no_constant(name, src))
    except json.JSONDecodeError as exc:
        raise InputError(f"not valid JSON: {exc.msg} (line {exc.lineno}, column {exc.colno})", source=src) from None


def finite_number(value, src: str, field: str, *, limits: Limits = LIMITS) -> float:
    """``value`` as a finite float of magnitude at most ``limits.max_abs_value``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"expected a number, got {type(value).__name__}", source=src, field=field)
    if isinstance(value, int) and abs(value) > limits.max_abs_value:  # before float(): 10**400 overflows it
        raise InputError(f"magnitude above the limit {limits.max_abs_value:g}", source=src, field=field)
    v = float(value)
    if not math.isfinite(v):
        raise InputError("must be finite", source=src, field=field)
    if abs(v) > limits.max_abs_value:
        raise InputError(f"magnitude {abs(v):.3g} above the limit {limits.max_abs_value:g}", source=src, field=field)
    return v


def read_npz(path, *, limits: Limits = LIMITS) -> dict[str, np.ndarray]:
    """The arrays of an NPZ file, checked before they are allocated.

    Only ``.npy`` members of plain (non-object) dtypes; the archive's size on disk, the number of members,
    each member's declared shape and the total decompressed size are bounded; pickles are never loaded.
    """
    src = str(path)
    p = Path(path)
    _check_file(p, src, "an NPZ file", limits.max_npz_bytes)
    try:
        zf = zipfile.ZipFile(p)
    except (zipfile.BadZipFile, OSError, ValueError, NotImplementedError) as exc:
        raise InputError(f"not an NPZ (zip) archive: {exc}", source=src) from None
    out = {}
    with zf:
        infos = zf.infolist()
        if len(infos) > limits.max_npz_members:
            raise InputError(f"{len(infos)} members (limit {limits.max_npz_members})", source=src)
        total = 0
        for info in infos:
            name = info.filename
            if not name.endswith(".npy") or "/" in name or name.startswith("."):
                raise InputError("member is not a top-level .npy array", source=src, field=name)
            total += info.file_size
            if total > limits.max_npz_unpacked_bytes:
                raise InputError(f"decompressed size above the limit of {limits.max_npz_unpacked_bytes} bytes",
                                 source=src, field=name)
        for info in infos:
            key = info.filename[:-4]
            out[key] = _read_member(zf, info, src, limits)
    return out


def _read_member(zf: zipfile.ZipFile, info: zipfile.ZipInfo, src: str, limits: Limits) -> np.ndarray:
    field = info.filename[:-4]
    try:
        with zf.open(info) as fh:
            version = np.lib.format.read_magic(fh)
            reader = {(1, 0): np.lib.format.read_array_header_1_0, (2, 0): np.lib.format.read_array_header_2_0}
            if version not in reader:
                raise InputError(f"unsupported .npy format version {version}", source=src, field=field)
            shape, fortran, dtype = reader[version](fh)
            if dtype.hasobject:
                raise InputError("object arrays are refused (they would need unpickling)", source=src, field=field)
            n = math.prod(shape)
            if n * max(dtype.itemsize, 1) > info.file_size + 4096 or n * dtype.itemsize > limits.max_npz_unpacked_bytes:
                raise InputError(f"header declares shape {shape} ({n * dtype.itemsize} bytes), more than the "
                                 "member holds", source=src, field=field)
            raw = fh.read(n * dtype.itemsize + 1)
    except InputError:
        raise
    except (zlib.error, zipfile.BadZipFile, EOFError, OSError) as exc:
        raise InputError(f"corrupt archive member: {exc}", source=src, field=field) from None
    except (NotImplementedError, RuntimeError):  # zipfile: an encrypted member, an unknown method or version
        raise InputError("unsupported archive member (encrypted, or a compression method or zip version zipfile "
                         "cannot read)", source=src, field=field) from None
    except ValueError as exc:
        raise InputError(f"not a valid .npy array: {exc}", source=src, field=field) from None
    if len(raw) != n * dtype.itemsize:
        raise InputError(f"truncated array: {len(raw)} bytes for shape {shape}", source=src, field=field)
    arr = np.frombuffer(raw, dtype=dtype)
    arr = arr.reshape(shape, order="F" if fortran else "C")
    return arr.copy()


def check_output(path, *, flag: str, suffix: str | None = None, is_dir: bool = False) -> Path:
    """Validate an output location before any work: the right kind (file or folder), a writable parent.

    Raises :class:`InputError` with ``field = flag`` (``-o``, ``--csv``, ...).
    """
    p = Path(path)
    src = str(path)
    if is_dir:
        if p.exists() and not p.is_dir():
            raise InputError("exists and is not a directory", source=src, field=flag)
    else:
        if p.is_dir() or str(path).endswith(os.sep):
            raise InputError("is a directory; give a file name", source=src, field=flag)
        if suffix and p.suffix.lower() != suffix:
            raise InputError(f"must end in {suffix}", source=src, field=flag)
    parent = p if is_dir and p.exists() else p.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise InputError(f"{parent} is not a directory", source=src, field=flag)
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(f"{parent} is not writable", source=src, field=flag)
    return p

