"""No module of the packages imports a private name (``_x``) of another module.

Every ``from ... import ...`` of every package module is parsed (statements at any depth). The detector
is checked on planted sources first, so a detector that finds nothing cannot pass silently.
"""
from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("flexflock_base", "analysis", "flexflock_ref", "proofs_numeric", "reports", "flexflock")
#: known exceptions (module path, name): none
KNOWN: set = set()


def private_imports(source: str) -> list[str]:
    """The private names ``source`` imports from other modules (dunder names are not private)."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom):
            out += [a.name for a in node.names if a.name.startswith("_") and not a.name.startswith("__")]
    return out


def test_detector_finds_planted_private_imports():
    planted = "from .a import _x, y\ndef f():\n    from pkg.b import _z as z\nfrom c import __version__\n"
    assert private_imports(planted) == ["_x", "_z"]


def test_no_module_imports_a_private_name():
    found = set()
    for top in PACKAGES:
        for path in sorted((ROOT / top).rglob("*.py")):
            rel = path.relative_to(ROOT).as_posix()
            found |= {(rel, name) for name in private_imports(path.read_text())}
    assert found - KNOWN == set(), sorted(found - KNOWN)
