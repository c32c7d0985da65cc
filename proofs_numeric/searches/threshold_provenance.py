"""Which code a thresholds run ran: a hash over the source of every module of this repository that the run's
entry point imports (transitively, read from the import statements, so the hash does not depend on what else
the process has imported), and the check that a saved run may stand in for a computed one.

A saved run (``flexflock thresholds --json``, e.g. ``docs/results/thresholds_full*.json``) is *current* for a
profile when its ``code_hash`` equals :func:`thresholds_code_hash` and its ``profile`` and ``settings`` equal
that profile's; otherwise it is *stale* (or *unknown*: a run from before the hash was recorded) and is never
merged as if it were current (:func:`assess_saved_run`).
"""
from __future__ import annotations

import ast
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from flexflock_base.cache import files_hash

__all__ = ["ENTRY_MODULES", "SavedRun", "assess_saved_run", "imported_sources", "thresholds_code_hash"]

_ROOT = Path(__file__).resolve().parents[2]
#: top-level packages of this repository (a module outside them is a library, versioned in the manifest)
_PACKAGES = ("flexflock_base", "analysis", "flexflock_ref", "proofs_numeric")
#: the modules a thresholds task starts from
ENTRY_MODULES = ("proofs_numeric.searches.threshold_run",)


def _path(module: str) -> Path | None:
    rel = Path(*module.split("."))
    for cand in (_ROOT / rel.with_suffix(".py"), _ROOT / rel / "__init__.py"):
        if cand.is_file():
            return cand
    return None


def _imports(path: Path, module: str) -> set[str]:
    """Repository modules named by ``path``'s import statements (``from a import b``: ``a.b`` when a module)."""
    pkg = module if path.name == "__init__.py" else module.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                base = ".".join([*parts, base] if base else parts)
            out.add(base)
            out.update(f"{base}.{a.name}" for a in node.names)
    return {m for m in out if m.split(".")[0] in _PACKAGES}


def imported_sources(entries=ENTRY_MODULES) -> list[Path]:
    """The source files of ``entries`` and of every repository module they import, transitively (with the
    ``__init__`` of each package on the way), sorted."""
    seen: dict[str, Path] = {}
    todo = list(entries)
    while todo:
        mod = todo.pop()
        parts = mod.split(".")
        for k in range(1, len(parts) + 1):
            name = ".".join(parts[:k])
            if name in seen:
                continue
            path = _path(name)
            if path is None:
                continue
            seen[name] = path
            todo.extend(_imports(path, name))
    return sorted(set(seen.values()))


@lru_cache(maxsize=1)
def thresholds_code_hash() -> str:
    """Hash of :func:`imported_sources` (contents and relative names)."""
    return files_hash(imported_sources(), root=_ROOT)


@dataclass(frozen=True)
class SavedRun:
    """What a saved run is worth for a profile: ``status`` "current" (same code hash, profile and settings),
    "stale" (any of them differs) or "unknown" (no code hash recorded); ``reason`` says which."""

    path: str
    status: str
    reason: str
    code_hash: str | None
    commit: str | None
    finished: int
    cases: int

    @property
    def current(self) -> bool:
        return self.status == "current"

    def provenance(self) -> dict:
        return {"source": self.path, "status": self.status, "reason": self.reason, "code_hash": self.code_hash,
                "commit": self.commit, "finished": self.finished, "cases": self.cases,
                "expected_code_hash": thresholds_code_hash()}


def assess_saved_run(obj: dict, *, path: str, profile: str, settings: dict) -> SavedRun:
    """Whether the saved run ``obj`` (a ``flexflock thresholds --json`` file read from ``path``) is current for
    ``profile`` with thresholds ``settings`` (``ThresholdProfile.to_dict()``, JSON-normalised by the caller)."""
    got, commit = obj.get("code_hash"), obj.get("commit")
    checks = (
        (got is None, "unknown", "the run recorded no code hash"),
        (obj.get("profile") != profile, "stale", f"profile {obj.get('profile')!r}, not {profile!r}"),
        (got != thresholds_code_hash(), "stale", f"code hash {got} is not this checkout's {thresholds_code_hash()}"),
        (obj.get("settings") != settings, "stale", "its thresholds settings differ from this profile's"),
    )
    status, reason = next(((s, r) for bad, s, r in checks if bad), ("current", "same code hash, profile and settings"))
    return SavedRun(path, status, reason, got, commit, int(obj.get("finished") or 0), int(obj.get("cases") or 0))
