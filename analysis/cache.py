"""Content-addressed JSON cache for derivation and check results.

The key hashes the inputs *and the source code of the analysis package*, so a change to an equation,
a printed form or a tolerance invalidates exactly the entries that depend on it. Values are JSON
(never pickle); a corrupt entry is treated as a miss.
"""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

CACHE_DIR = Path(os.environ.get("FLEXFLOCK_CACHE", ".flexflock_cache"))
_PKG = Path(__file__).resolve().parent


def source_hash(*modules: str) -> str:
    """Hash of the named analysis modules' source (all of analysis/ when none are named)."""
    files = sorted(_PKG.glob("*.py")) if not modules else [_PKG / f"{m}.py" for m in modules]
    h = hashlib.sha256()
    for f in files:
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def key(*parts) -> str:
    return hashlib.sha256(json.dumps(parts, sort_keys=True, default=str).encode()).hexdigest()[:24]


def get(namespace: str, k: str):
    path = CACHE_DIR / namespace / f"{k}.json"
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def put(namespace: str, k: str, value) -> None:
    from flexflock_ref.atomic import write_json  # local import: analysis must not need the simulator at import
    write_json(CACHE_DIR / namespace / f"{k}.json", value)
