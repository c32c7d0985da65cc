"""Every name the docs give resolves: the dotted names, ``:func:``/``:mod:``/... references and file paths in the
docstrings of the packages and in ``docs/*.md`` and ``README.md`` name modules, functions, classes, members and
files that exist; the flags of the command lines they show are flags of the code; the parameters a function's
"Parameters" section lists are parameters it takes.

Resolved statically (the source parsed, nothing imported, so the whole check takes about a second): a module
is a file; a name is what a module defines or imports at top level (followed through the import), or a member
of a class (its bases included); what lies beyond a value (an attribute of an instance, a key) is not checked.
A reference not qualified by a package is resolved as Sphinx would, in the module of the docstring (and its
package), else it must be defined somewhere in the project or be an importable module (the standard library,
a dependency). In the Markdown files only fully qualified names, names whose first part is a module of the
project (``native.build.compile_library``, ``execution.dask_session``) and paths are checked: the rest of the
backticked text there is code, keys and values.
"""
from __future__ import annotations

import ast
import importlib.util
import inspect
import re
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

import pytest

from tests.paths import ROOT

PACKAGES = ("flexflock_base", "analysis", "flexflock_ref", "proofs_numeric", "reports", "flexflock")
DOCS = (*sorted((ROOT / "docs").glob("*.md")), ROOT / "README.md")

_ROLE = re.compile(r":(?:func|mod|class|meth|attr|data|exc|obj):`~?([^`<>]+?)`")
_QUALIFIED = re.compile(rf"(?<![\w./-])((?:{'|'.join(PACKAGES)})(?:\.[A-Za-z_]\w*)+)(?![\w*])")
_PATH = re.compile(rf"(?<![\w./~$-])((?:{'|'.join(PACKAGES)}|tests|benchmarks|docs)/[\w./*-]*[\w/])")
_BACKTICKED = re.compile(r"`([^`\n]+)`")
_DOTTED = re.compile(r"^([A-Za-z_]\w*(?:\.[A-Za-z_]\w*)+)(?:\(.*\))?$")
#: a last part that makes a dotted name a file name (``flexflock.h``, ``bag.py``)
_FILE_SUFFIXES = {"c", "h", "py", "json", "toml", "so", "md", "npz", "csv", "mcap", "db3", "txt", "html", "pdf", "tex",
                  "png", "svg", "log", "lock", "sha256"}
#: the Markdown files whose relative dotted names are names of the code (elsewhere they are JSON keys, fields)
_CODE_DOCS = {"architecture.md", "README.md"}


@dataclass
class Module:
    name: str
    path: Path
    is_package: bool
    #: top-level name -> ("import", target dotted name) | ("class", ast.ClassDef) | ("value", None)
    names: dict = field(default_factory=dict)
    lazy: bool = False  # a module-level __getattr__: any name may exist
    docstrings: list = field(default_factory=list)  # (line, text)
    #: (line, function, name) of a name a "Parameters" section gives that the function does not take
    stale_parameters: list = field(default_factory=list)


def _checked(refs) -> list[str]:
    """The references worth resolving: whitespace (a line break in a docstring) removed, file names left out."""
    out = []
    for ref in refs:
        ref = re.sub(r"\s+", "", ref).rstrip("()")
        if ref and ref.rsplit(".", 1)[-1] not in _FILE_SUFFIXES and not ref.endswith("_"):
            out.append(ref)
    return out


def _module_name(path: Path) -> tuple[str, bool]:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        return ".".join(parts[:-1]), True
    return ".".join(parts), False


def _bind_import(mod: Module, node) -> None:
    if isinstance(node, ast.Import):
        for a in node.names:
            if a.asname:
                mod.names[a.asname] = ("import", a.name)
            else:
                top = a.name.split(".")[0]
                mod.names[top] = ("import", top)
        return
    base = node.module or ""
    if node.level:
        pkg = mod.name.split(".") if mod.is_package else mod.name.split(".")[:-1]
        pkg = pkg[: len(pkg) - (node.level - 1)]
        base = ".".join(pkg + ([base] if base else []))
    for a in node.names:
        if a.name != "*":
            mod.names[a.asname or a.name] = ("import", f"{base}.{a.name}")


def _docstring(node) -> tuple[int, str] | None:
    body = getattr(node, "body", None)
    if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
            and isinstance(body[0].value.value, str):
        return body[0].lineno, body[0].value.value
    return None


def _documented_parameters(doc: str) -> list[str]:
    """The names of a numpy-style "Parameters" section (``name : type`` or ``a, b : type`` lines)."""
    doc = inspect.cleandoc(doc)
    if "Parameters\n----------\n" not in doc:
        return []
    section = re.split(r"\n\S[^\n]*\n-{3,}\n", doc.split("Parameters\n----------\n", 1)[1])[0]
    names = []
    for line in section.splitlines():
        m = re.match(r"([A-Za-z_*][\w*]*(?:\s*,\s*[A-Za-z_*][\w*]*)*)\s*(?::|$)", line)
        if m:
            names += [n.strip().lstrip("*") for n in m.group(1).split(",")]
    return names


def _stale_parameters(fn, doc: str) -> list[str]:
    a = fn.args
    takes = {x.arg for x in (*a.posonlyargs, *a.args, *a.kwonlyargs, a.vararg, a.kwarg) if x is not None}
    return [n for n in _documented_parameters(doc) if n not in takes]


def _parse(path: Path) -> Module:
    name, is_package = _module_name(path)
    mod = Module(name, path, is_package)
    tree = ast.parse(path.read_text(), filename=str(path))
    stack = [tree]
    while stack:  # the module, its classes and functions, at any depth (not the expressions: cheaper)
        node = stack.pop()
        doc = _docstring(node)
        if doc:
            mod.docstrings.append(doc)
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                mod.stale_parameters += [(node.lineno, node.name, n) for n in _stale_parameters(node, doc[1])]
        for stmt in node.body:
            if isinstance(stmt, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                stack.append(stmt)
            for block in ("body", "orelse", "finalbody"):  # definitions under if / try / with
                if not isinstance(stmt, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                    stack.extend(s for s in getattr(stmt, block, ()) if isinstance(
                        s, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)))
    for node in tree.body:
        for n in ([node.body, node.orelse] if isinstance(node, (ast.If, ast.Try)) else [[node]]):
            for stmt in n:
                _bind(mod, stmt)
        if isinstance(node, ast.Try):
            for h in node.handlers:
                for stmt in h.body:
                    _bind(mod, stmt)
    return mod


def _bind(mod: Module, stmt) -> None:
    if isinstance(stmt, (ast.Import, ast.ImportFrom)):
        _bind_import(mod, stmt)
    elif isinstance(stmt, ast.ClassDef):
        mod.names[stmt.name] = ("class", stmt)
    elif isinstance(stmt, (ast.FunctionDef, ast.AsyncFunctionDef)):
        mod.names[stmt.name] = ("value", None)
        mod.lazy |= stmt.name == "__getattr__"
    elif isinstance(stmt, (ast.Assign, ast.AnnAssign, ast.AugAssign)):
        targets = stmt.targets if isinstance(stmt, ast.Assign) else [stmt.target]
        for t in targets:
            for n in ast.walk(t):
                if isinstance(n, ast.Name):
                    mod.names[n.id] = ("value", None)


@cache
def index() -> dict[str, Module]:
    mods = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            m = _parse(path)
            mods[m.name] = m
            folder = path.parent  # a folder without __init__.py is a namespace package
            while folder != ROOT and ".".join(folder.relative_to(ROOT).parts) not in mods:
                name = ".".join(folder.relative_to(ROOT).parts)
                mods[name] = Module(name, folder, True)
                folder = folder.parent
    return mods


@cache
def _by_last_parts() -> dict[tuple, list[str]]:
    out: dict[tuple, list[str]] = {}
    for name in index():
        parts = tuple(name.split("."))
        for k in range(1, len(parts) + 1):
            out.setdefault(parts[-k:], []).append(name)
    return out


@cache
def _defined_anywhere() -> frozenset[str]:
    names = set()
    for m in index().values():
        names.update(m.names)
        names.add(m.name.rsplit(".", 1)[-1])
        for kind, node in m.names.values():
            if kind == "class":
                names.update(_class_members(node))
    return frozenset(names)


@cache
def _class_members(node: ast.ClassDef) -> set[str]:
    out = set()
    for stmt in node.body:
        if isinstance(stmt, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            out.add(stmt.name)
        elif isinstance(stmt, ast.AnnAssign) and isinstance(stmt.target, ast.Name):
            out.add(stmt.target.id)
        elif isinstance(stmt, ast.Assign):
            out.update(n.id for t in stmt.targets for n in ast.walk(t) if isinstance(n, ast.Name))
    for fn in node.body:  # attributes set in methods (self.x = ...)
        if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for n in ast.walk(fn):
                if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name) and n.value.id == "self":
                    out.add(n.attr)
    return out


def _is_project(dotted: str) -> bool:
    return dotted.split(".")[0] in PACKAGES


def resolve(dotted: str, depth: int = 0) -> bool:
    """True when the fully qualified ``dotted`` names a module, a name in one or a member of a class."""
    if depth > 8:
        return False
    mods = index()
    parts = dotted.split(".")
    if not _is_project(dotted):
        return importlib.util.find_spec(parts[0]) is not None  # outside the project: the module must exist
    k = max((i for i in range(1, len(parts) + 1) if ".".join(parts[:i]) in mods), default=0)
    if k == 0:
        return False
    mod, rest = mods[".".join(parts[:k])], parts[k:]
    if not rest:
        return True
    entry = mod.names.get(rest[0])
    if entry is None:
        return mod.lazy
    kind, what = entry
    if kind == "import":
        return resolve(".".join([what, *rest[1:]]), depth + 1)
    if kind == "class" and len(rest) > 1:
        return _member(mod, what, rest[1], depth)
    return True


def _member(mod: Module, node: ast.ClassDef, name: str, depth: int) -> bool:
    if name in _class_members(node):
        return True
    for base in node.bases:
        b = ast.unparse(base).split("[")[0]
        first = b.split(".")[0]
        entry = mod.names.get(first)
        if entry is None:
            return True  # a builtin base (Exception, ...): its members are not ours to check
        target = entry[1] if entry[0] == "import" else f"{mod.name}.{first}"
        target = ".".join([target, *b.split(".")[1:]])
        if not _is_project(target) or resolve(f"{target}.{name}", depth + 1):
            return True
    return False


def resolve_in(ref: str, context: Module) -> bool:
    """A reference from a docstring of ``context``: relative (``.atomic``), qualified, or looked up as Sphinx
    does (the module, its package), else defined somewhere in the project or an importable module."""
    if ref.startswith("."):
        level = len(ref) - len(ref.lstrip("."))
        pkg = context.name.split(".") if context.is_package else context.name.split(".")[:-1]
        pkg = pkg[: len(pkg) - (level - 1)]
        return resolve(".".join(pkg + [ref.lstrip(".")]))
    if _is_project(ref):
        return resolve(ref)
    first = ref.split(".")[0]
    pkg = context.name if context.is_package else context.name.rsplit(".", 1)[0]
    for scope in (context.name, pkg):
        if first in index()[scope].names if scope in index() else False:
            return resolve(f"{scope}.{ref}")
        if f"{scope}.{first}" in index():
            return resolve(f"{scope}.{ref}")
    if first in _defined_anywhere():
        return True
    return importlib.util.find_spec(first) is not None


def _by_suffix(dotted: str) -> bool | None:
    """A name relative to some package (``native.build.compile_library``): resolved in every module whose dotted
    name ends with its first parts; ``None`` when its first part is no module of the project."""
    parts = dotted.split(".")
    found = None
    for k in range(len(parts), 0, -1):
        for name in _by_last_parts().get(tuple(parts[:k]), ()):
            found = found or resolve(".".join([name, *parts[k:]]))
        if found is not None:
            return found
    return found


@cache
def _classes() -> dict[str, list[tuple[Module, ast.ClassDef]]]:
    out: dict[str, list] = {}
    for m in index().values():
        for kind, node in m.names.values():
            if kind == "class":
                out.setdefault(node.name, []).append((m, node))
    return out


def _class_ref(dotted: str) -> bool | None:
    """``Class.member...`` of a class of the project: the member exists (in one class of that name, bases
    included); ``None`` when the first part is no class of the project."""
    first, _, rest = dotted.partition(".")
    found = _classes().get(first)
    if not found or not rest:
        return None
    return any(_member(m, node, rest.split(".")[0], 0) for m, node in found)


@cache
def _flags() -> frozenset[str]:
    """Every ``--flag`` string the code's argument parsers are given."""
    out = set()
    for m in index().values():
        if m.path.is_file():
            out.update(re.findall(r"[\"'](--[a-z][a-z0-9-]*)[\"']", m.path.read_text()))
    return frozenset(out)


def _path_exists(text: str) -> bool:
    text = re.sub(r"\*+", "*", re.sub(r"[A-Z][A-Z0-9_]+", "*", text.rstrip("/")))  # placeholders: NAME_PROFILE
    if any(c in text for c in "*{"):
        return any(ROOT.glob(text))
    return (ROOT / text).exists()


def docstring_problems() -> list[str]:
    problems = []
    for mod in index().values():
        rel = mod.path.relative_to(ROOT)
        for line, text in mod.docstrings:
            for ref in _checked(_ROLE.findall(text)):
                if not resolve_in(ref, mod):
                    problems.append(f"{rel}:{line}: {ref}")
            for ref in _checked(_QUALIFIED.findall(text)):
                if not resolve(ref):
                    problems.append(f"{rel}:{line}: {ref}")
            for ref in _PATH.findall(text):
                if not _path_exists(ref):
                    problems.append(f"{rel}:{line}: {ref}")
            problems.extend(f"{rel}:{line}: {flag}" for flag in _unknown_flags(text))
            for span in re.findall(r"``([^`]+)``", text):
                m = _DOTTED.match(span.strip())
                if m and _checked([m.group(1)]) and _class_ref(m.group(1)) is False:
                    problems.append(f"{rel}:{line}: {m.group(1)}")
        problems += [f"{rel}:{line}: {fn}() takes no {name!r}" for line, fn, name in mod.stale_parameters]
    return problems


def markdown_problems() -> list[str]:
    problems = []
    for doc in DOCS:
        for n, line in enumerate(doc.read_text().splitlines(), 1):
            for span in _BACKTICKED.findall(line):
                for ref in _checked(_QUALIFIED.findall(span)):
                    if not resolve(ref):
                        problems.append(f"{doc.name}:{n}: {ref}")
                for ref in _PATH.findall(span):
                    if not _path_exists(ref):
                        problems.append(f"{doc.name}:{n}: {ref}")
                m = _DOTTED.match(span.strip())
                if doc.name in _CODE_DOCS and m and _checked([m.group(1)]) and not _is_project(m.group(1)):
                    ref = m.group(1)
                    if _by_suffix(ref) is False or _class_ref(ref) is False:
                        problems.append(f"{doc.name}:{n}: {ref}")
            problems.extend(f"{doc.name}:{n}: {flag}" for flag in _unknown_flags(line))
    return problems


def _unknown_flags(text: str) -> list[str]:
    """The flags of the command lines shown (``flexflock CMD ... --flag``) that no parser of the code has."""
    return [flag for cmd in re.findall(r"\bflexflock [a-z].*", text)
            for flag in re.findall(r"(?<![\w-])--[a-z][a-z0-9-]*", cmd) if flag not in _flags()]


def test_the_checker_finds_planted_stale_names():
    mod = index()["flexflock_base.interrupts"]
    assert resolve_in("finish", mod) and resolve_in(".atomic", mod) and resolve_in("signal.set_wakeup_fd", mod)
    assert resolve("flexflock_base.atomic.exclusive") and resolve("proofs_numeric.core.profiles.RunProfile")
    assert not resolve("flexflock_base.atomic.no_such_function")
    assert not resolve("proofs_numeric.no_such_room.thing")
    assert not resolve_in(".no_such_module", mod)
    assert not resolve_in("no_such_name_anywhere_xyz", mod)
    assert _by_suffix("native.build.compile_library") is True
    assert _by_suffix("native.build.no_such_builder") is False
    assert _by_suffix("manifest_key.not_a_module") is None
    assert not _path_exists("proofs_numeric/no_such_module.py")
    doc = ("x\n\n    Parameters\n    ----------\n    a, b : int\n        the inputs\n    gone : float\n"
           "        renamed since\n    kw : dict\n\n    Returns\n    -------\n    out : int\n    ")
    fn = ast.parse("def f(a, *, b=1, **kw):\n    pass\n").body[0]
    assert _stale_parameters(fn, doc) == ["gone"]
    assert _class_ref("RunProfile.campaigns") is True and _class_ref("RunProfile.no_such_field") is False
    assert _unknown_flags("flexflock verify --profile full --no-such-flag") == ["--no-such-flag"]


@pytest.mark.parametrize("where", ["docstrings", "markdown"])
def test_every_name_the_docs_give_exists(where):
    problems = docstring_problems() if where == "docstrings" else markdown_problems()
    assert not problems, "names in the docs that do not exist:\n" + "\n".join(problems)
