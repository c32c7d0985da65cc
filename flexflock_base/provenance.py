"""Provenance of a run: package versions, git revision, platform, the command that reruns it."""
from __future__ import annotations

import shlex
import sys
from functools import cache, lru_cache
from pathlib import Path

# importlib.metadata, subprocess and platform are imported where they are used: every command imports this
# module, few of them record a manifest

#: distributions whose versions every manifest records
PACKAGES = ("flexflock", "sympy", "casadi", "cvxpy", "clarabel", "numpy", "scipy", "hypothesis", "python-flint",
            "distributed", "matplotlib")

_ROOT = Path(__file__).resolve().parent.parent


#: distributions whose imported module's ``__version__`` is their installed version (read from the
#: module when it is imported: ``metadata.version`` scans the path for every package)
_MODULE_VERSIONS = ("numpy", "scipy", "casadi", "sympy")


@cache
def _versions(packages: tuple) -> tuple:
    from importlib import metadata
    out = [("python", sys.version.split()[0])]
    for p in packages:
        v = getattr(sys.modules.get(p), "__version__", None) if p in _MODULE_VERSIONS else None
        if isinstance(v, str):
            out.append((p, v))
            continue
        try:
            out.append((p, metadata.version(p)))
        except metadata.PackageNotFoundError:
            out.append((p, "not installed"))
    return tuple(out)


def versions(packages=PACKAGES) -> dict:
    """``{distribution: version}`` plus ``python`` (looked up once per process)."""
    return dict(_versions(tuple(packages)))


@lru_cache(maxsize=1)
def git_revision() -> str:
    """Short hash of the checkout's HEAD (``-dirty`` when the tree has changes), or ``"unknown"``."""
    import subprocess
    try:
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, timeout=5, check=False,
                             cwd=_ROOT).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True,
                               text=True, timeout=5, cwd=_ROOT, check=False).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return (rev + ("-dirty" if dirty else "")) if rev else "unknown"


@lru_cache(maxsize=1)
def machine_identity() -> dict:
    """What compiled code depends on besides its source: the machine (host name, architecture, the CPU's
    feature flags, which decide the SIMD kernels), the system and its C library, and the C compiler."""
    import platform
    import subprocess
    flags = ""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as fh:
            flags = next((line.split(":", 1)[1].strip() for line in fh if line.startswith(("flags", "Features"))), "")
    except OSError:
        pass
    try:
        cc = subprocess.run(["gcc", "--version"], capture_output=True, text=True, timeout=10,
                            check=False).stdout.splitlines()[:1]
    except (OSError, subprocess.SubprocessError):
        cc = []
    return {"node": platform.node(), "machine": platform.machine(), "system": platform.system(),
            "release": platform.release(), "libc": " ".join(platform.libc_ver()), "cpu_flags": flags,
            "compiler": cc[0] if cc else "none"}


def platform_info() -> dict:
    import platform
    return {"platform": platform.platform(), "machine": platform.machine(), "python": sys.version.split()[0]}


def rerun_command(argv, program: str = "flexflock") -> str:
    """The shell command that reruns ``program argv``."""
    return " ".join([program, *(shlex.quote(str(a)) for a in argv)])
