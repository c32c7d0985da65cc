"""The pipeline runs one way: flexflock_base < analysis < flexflock_ref < proofs_numeric < reports < flexflock.

Every import of every package module is parsed (statements at any depth, and strings that name a project
module, as an ``importlib`` call would use them). The test fails on an import of a higher layer and on an
import cycle between modules. It checks its own detector on planted sources first, so a detector that
finds nothing cannot pass silently.
"""
from __future__ import annotations

import ast
import functools
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
LAYERS = ("flexflock_base", "analysis", "flexflock_ref", "proofs_numeric", "reports", "flexflock")
RANK = {name: i for i, name in enumerate(LAYERS)}
_MODULE_STRING = re.compile(r"^(" + "|".join(LAYERS) + r")(\.[A-Za-z_]\w*)*$")


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _is_module(dotted: str) -> bool:
    p = ROOT.joinpath(*dotted.split("."))
    return p.with_suffix(".py").is_file() or (p / "__init__.py").is_file()


def _resolve(dotted: str) -> str:
    """The longest prefix of ``dotted`` that is a module file (``pkg.mod.func`` -> ``pkg.mod``)."""
    parts = dotted.split(".")
    while len(parts) > 1 and not _is_module(".".join(parts)):
        parts.pop()
    return ".".join(parts)


_IMPORT_CALLS = {"import_module", "find_spec", "__import__", "import_string"}


def _call_name(node: ast.Call) -> str:
    f = node.func
    return f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")


def imports_of(source: str, module: str, *, is_package: bool = False) -> set[str]:
    """Project modules that ``source`` (the text of ``module``) imports, by statement or by string."""
    tree = ast.parse(source)
    package = module if is_package else module.rpartition(".")[0]
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                stem = ".".join(base + ([node.module] if node.module else []))
            else:
                stem = node.module or ""
            names = [stem] + [f"{stem}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and "." in node.value \
                and _MODULE_STRING.match(node.value) and "." in _resolve(node.value):
            names = [node.value]  # a dotted module path in a string: an import by name (importlib, tables)
        elif isinstance(node, ast.Call) and _call_name(node) in _IMPORT_CALLS and node.args \
                and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str):
            names = [node.args[0].value]
        else:
            continue
        for n in names:
            if n.split(".")[0] in RANK:
                out.add(_resolve(n))
    out.discard(module)
    return out


@functools.cache   # parsed once per run, not once per test; the tree stays put
def graph() -> dict[str, set[str]]:
    g = {}
    for top in LAYERS:
        for path in sorted((ROOT / top).rglob("*.py")):
            mod = _module_name(path)
            g[mod] = imports_of(path.read_text(), mod, is_package=path.name == "__init__.py")
    return g


def upward(g) -> list[str]:
    return sorted(f"{a} -> {b}" for a, deps in g.items() for b in deps
                  if RANK[b.split(".")[0]] > RANK[a.split(".")[0]])


#: the rooms of proofs_numeric, in pipeline order: a subpackage imports only those to its left (and itself);
#: the package's top-level modules (the checkers table, the ledger, the artifacts) sit above every room but
#: the command line
SUBLAYERS = ("core", "equilibria", "model", "measures", "proofs", "sampling", "searches", "assessment", "cli")
SUBRANK = {name: i for i, name in enumerate(SUBLAYERS)}
_TOP = SUBRANK["cli"] - 0.5


def _subrank(mod: str) -> float | None:
    parts = mod.split(".")
    if parts[0] != "proofs_numeric" or len(parts) < 2:
        return None
    return SUBRANK.get(parts[1], _TOP)


def upward_inside(g) -> list[str]:
    """Imports between proofs_numeric's subpackages against :data:`SUBLAYERS`."""
    return sorted(f"{a} -> {b}" for a, deps in g.items() for b in deps
                  if _subrank(a) is not None and _subrank(b) is not None and _subrank(b) > _subrank(a))


def cycles(g) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in g.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(g):
        if v not in index:
            visit(v)
    return out


def test_detector_finds_planted_arrows():
    src = ("def f():\n    from proofs_numeric import ledger\n    importlib.import_module('reports.cli')\n"
           "    importlib.import_module('flexflock')\n    TABLE = {'x': 'proofs_numeric.cli.verify'}\n"
           "    version('flexflock')\n")
    deps = imports_of(src, "analysis.fake")
    assert {"proofs_numeric.ledger", "reports.cli", "flexflock", "proofs_numeric.cli.verify"} <= deps
    assert set(upward({"analysis.fake": deps})) >= {"analysis.fake -> proofs_numeric.ledger",
                                                    "analysis.fake -> reports.cli", "analysis.fake -> flexflock"}
    assert imports_of("version('flexflock')\nx = 'flexflock'\ny = 'flexflock.c'\n", "analysis.fake") == set()
    rel = imports_of("from ..graph import x\nfrom . import checker\n", "flexflock_ref.oracle.golden")
    assert {"flexflock_ref.graph", "flexflock_ref.oracle.checker"} <= rel
    assert cycles({"a.x": {"a.y"}, "a.y": {"a.z"}, "a.z": {"a.x"}, "a.w": {"a.x"}}) == [["a.x", "a.y", "a.z"]]


def test_detector_finds_planted_arrows_inside_proofs_numeric():
    g = {"proofs_numeric.core.verdict": {"proofs_numeric.searches.campaign"},
         "proofs_numeric.model.claims": {"proofs_numeric.ledger", "proofs_numeric.core.rules"},
         "proofs_numeric.cli.verify": {"proofs_numeric.ledger"}}
    assert upward_inside(g) == ["proofs_numeric.core.verdict -> proofs_numeric.searches.campaign",
                                "proofs_numeric.model.claims -> proofs_numeric.ledger"]


def test_proofs_numeric_rooms_in_pipeline_order():
    found = {m.split(".")[1] for m in graph() if m.startswith("proofs_numeric.") and m.count(".") >= 2}
    assert found <= set(SUBLAYERS), f"subpackages missing from SUBLAYERS: {sorted(found - set(SUBLAYERS))}"
    bad = upward_inside(graph())
    assert not bad, "imports of a later room of proofs_numeric:\n" + "\n".join(bad)


def test_no_upward_imports():
    bad = upward(graph())
    assert not bad, "imports of a higher layer:\n" + "\n".join(bad)


def test_no_import_cycles():
    bad = cycles(graph())
    assert not bad, "import cycles:\n" + "\n".join(" <-> ".join(c) for c in bad)


@pytest.mark.parametrize("top", LAYERS)
def test_every_layer_is_parsed(top):
    mods = [m for m in graph() if m.split(".")[0] == top]
    assert mods, f"no modules found for layer {top}"
