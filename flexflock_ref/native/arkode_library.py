"""The ARKODE engine's library: the model's topology kernels and the C glue (:mod:`.arkode_glue`) in one
shared object, built once per machine and model and cached by content; and the cheap probes of the machine.

:func:`sundials_present` looks for gcc and libsundials_arkode without building anything (the engine's
``available``); :func:`library` builds (or loads) the library and raises RuntimeError when gcc, the
SUNDIALS headers or libraries are missing or the build fails.
"""
from __future__ import annotations

import ctypes
import ctypes.util
from functools import lru_cache
from pathlib import Path

from flexflock_base.cache import load_native

from .arkode_glue import FIELDS, GLUE, SUNDIALS_LIBS
from .build import compile_library, content_key, default_cache_dir, native_available
from .simd_kernels import SIMD_FLAGS, chunk_loop
from .topology_kernels import BUILD_LOCK, FLAGS, SIMD, kernel_source, renamed


class RunRecord(ctypes.Structure):
    """The ctypes mirror of the glue's ``ffa_run`` (every field 8 bytes: no padding questions)."""

    _fields_ = [(name, {"i": ctypes.c_longlong, "d": ctypes.c_double, "p": ctypes.c_void_p}[t]) for name, t in FIELDS]


@lru_cache(maxsize=1)
def find_arkode() -> str | None:
    """The loadable name of libsundials_arkode, or None (probed once per process)."""
    # the development link (libsundials-dev, whose headers the glue needs anyway) loads directly;
    # find_library runs ldconfig in a subprocess: only where that link is missing
    try:
        ctypes.CDLL("libsundials_arkode.so")
        return "libsundials_arkode.so"
    except OSError:
        return ctypes.util.find_library("sundials_arkode")


def sundials_present() -> bool:
    """True when gcc and the SUNDIALS ARKODE library are on this machine (the cheap probe)."""
    return native_available() and find_arkode() is not None


def _emet_loop(model) -> str:
    """The pair values (mu, s, D*, e, p) as a vectorised chunk loop ``ff_emet_v`` for V at a switch
    (:mod:`.simd_kernels`, the same rewrite as the right-hand side's); empty when the rewrite declines."""
    from analysis.lowered import kernels_of as kernels

    from ..integrate import slim_kernel
    fn = renamed(slim_kernel(kernels(model).edge, ("mu", "s", "Dstar", "e", "pval")), "ff_emet")
    loop = chunk_loop(fn, "ff_emet_v", (3,))
    return "" if loop is None else loop + "#define FF_HAVE_EMET_V 1\n"


@lru_cache(maxsize=16)
def library(model, cache_dir: str | None = None) -> ctypes.CDLL:
    """The model's kernels and the ARKODE glue in one library (built once per machine and model).

    Raises RuntimeError when gcc, the SUNDIALS headers or libraries are missing or the build fails.
    """
    root = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    src = kernel_source(model, simd=SIMD) if SIMD else kernel_source(model)
    simd = "ff_rhs_active_v" in src
    flags = SIMD_FLAGS if simd else FLAGS
    if simd:
        src += "\n#define FF_HAVE_SIMD 1\n" + _emet_loop(model)
    src += "\n" + GLUE
    path = root / f"arkode_{content_key(src, (*flags, *SUNDIALS_LIBS))}.so"
    with BUILD_LOCK:  # verified before it is loaded (a private copy), rebuilt when missing or damaged
        try:
            lib = load_native(path, build=lambda out: compile_library(src, out, flags, SUNDIALS_LIBS),
                              load=ctypes.CDLL)
        except OSError as exc:
            raise RuntimeError(f"loading {path.name} failed: {exc}") from exc
    ptr = ctypes.POINTER(RunRecord)
    for name in ("ff_ark_new", "ff_ark_run", "ff_ark_restart"):
        getattr(lib, name).restype = ctypes.c_longlong
        getattr(lib, name).argtypes = [ptr]
    lib.ff_ark_free.restype = None
    lib.ff_ark_free.argtypes = [ptr]
    lib.ff_ark_table_id.restype = ctypes.c_longlong
    lib.ff_ark_table_id.argtypes = [ctypes.c_char_p]
    lib.SUNDIALSGetVersion.restype = ctypes.c_int
    lib.SUNDIALSGetVersion.argtypes = [ctypes.c_char_p, ctypes.c_int]
    lib.simd = simd
    return lib


def sundials_version(lib) -> str:
    """The SUNDIALS version the library ``lib`` is linked against."""
    buf = ctypes.create_string_buffer(64)
    lib.SUNDIALSGetVersion(buf, 64)
    return buf.value.decode()
