"""Read and validate a claims ledger (schema ``flexflock-ledger/1``) into frozen result objects.

Bad input never becomes a traceback: every problem is an :class:`analysis.errors.InputError` naming the
file, the field (as a JSON path such as ``claims[3].results[0].verdict``) and the problem.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from flexflock_base.errors import InputError
from proofs_numeric.verdict import Kind

SCHEMA = "flexflock-ledger/1"
VERDICTS = tuple(k.value for k in Kind)
#: the verdicts of analysis.compare (spelled out here: importing it would pull sympy into the report)
EQUATION_VERDICTS = ("equal", "not_equal", "undecided")
GROUPS = ("equations", "bounds", "theorem1", "theorem2", "lemma1", "simulation", "extra")


@dataclass(frozen=True)
class Result:
    """One (claim, parameter set): the folded verdict and each checker's verdict (dicts as in the ledger)."""

    params: dict
    verdict: str
    summary: str
    verdicts: tuple = ()


@dataclass(frozen=True)
class Claim:
    id: str
    location: str
    statement: str
    hypotheses: tuple
    group: str
    results: tuple  #: of :class:`Result`


@dataclass(frozen=True)
class Ledger:
    source: str
    manifest: dict
    summary: dict
    claims: tuple
    equations: tuple  #: dicts as in the ledger
    derivations: dict
    findings: tuple = field(default_factory=tuple)


class _Checker:
    """Type checks that raise one-line InputErrors naming the JSON path."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, where: str, problem: str):
        raise InputError(problem, source=self.source, field=where)

    def get(self, obj: dict, key: str, where: str, typ, default=None, required=True):
        if key not in obj:
            if required:
                self.fail(f"{where}.{key}" if where else key, "missing")
            return default
        val = obj[key]
        if not isinstance(val, typ):
            names = typ.__name__ if isinstance(typ, type) else "/".join(t.__name__ for t in typ)
            self.fail(f"{where}.{key}" if where else key, f"expected {names}, got {type(val).__name__}")
        return val

    def choice(self, val, choices, where: str):
        if val not in choices:
            self.fail(where, f"{val!r} is not one of {', '.join(choices)}")
        return val


def _result(ck: _Checker, r, where: str) -> Result:
    if not isinstance(r, dict):
        ck.fail(where, "expected an object")
    params = ck.get(r, "params", where, dict)
    verdict = ck.choice(ck.get(r, "verdict", where, str), VERDICTS, f"{where}.verdict")
    summary = ck.get(r, "summary", where, str, "", required=False)
    verdicts = ck.get(r, "verdicts", where, list, [], required=False)
    for k, v in enumerate(verdicts):
        w = f"{where}.verdicts[{k}]"
        if not isinstance(v, dict):
            ck.fail(w, "expected an object")
        ck.choice(ck.get(v, "kind", w, str), VERDICTS, f"{w}.kind")
        ev = ck.get(v, "evidence", w, dict)
        for key in ("witness", "details", "tolerances"):
            ck.get(ev, key, f"{w}.evidence", dict, {}, required=False)
    return Result(params, verdict, summary, tuple(verdicts))


def _claim(ck: _Checker, c, where: str) -> Claim:
    if not isinstance(c, dict):
        ck.fail(where, "expected an object")
    cid = ck.get(c, "id", where, str)
    if not cid.strip():
        ck.fail(f"{where}.id", "empty")
    group = ck.choice(ck.get(c, "group", where, str), GROUPS, f"{where}.group")
    hyps = ck.get(c, "hypotheses", where, list, [], required=False)
    results = ck.get(c, "results", where, list)
    return Claim(cid, ck.get(c, "location", where, str, "", required=False), ck.get(c, "statement", where, str),
                 tuple(str(h) for h in hyps), group,
                 tuple(_result(ck, r, f"{where}.results[{k}]") for k, r in enumerate(results)))


def parse_ledger(data, source: str = "<ledger>") -> Ledger:
    """Validate the decoded JSON ``data`` and return a :class:`Ledger`."""
    ck = _Checker(source)
    if not isinstance(data, dict):
        ck.fail("", "top level is not a JSON object")
    schema = ck.get(data, "schema", "", str)
    if schema != SCHEMA:
        ck.fail("schema", f"unsupported schema {schema!r} (expected {SCHEMA!r})")
    manifest = ck.get(data, "manifest", "", dict)
    summary = ck.get(data, "summary", "", dict)
    for k in VERDICTS:
        n = summary.get(k, 0)
        if not isinstance(n, int) or isinstance(n, bool) or n < 0:
            ck.fail(f"summary.{k}", f"expected a non-negative integer, got {n!r}")
    claims = tuple(_claim(ck, c, f"claims[{k}]") for k, c in enumerate(ck.get(data, "claims", "", list)))
    seen = set()
    for k, c in enumerate(claims):
        if c.id in seen:
            ck.fail(f"claims[{k}].id", f"duplicate claim id {c.id!r}")
        seen.add(c.id)
    equations = ck.get(data, "equations", "", list, [], required=False)
    for k, e in enumerate(equations):
        w = f"equations[{k}]"
        if not isinstance(e, dict):
            ck.fail(w, "expected an object")
        ck.get(e, "label", w, str)
        ck.choice(ck.get(e, "verdict", w, str), EQUATION_VERDICTS, f"{w}.verdict")
        for j, chk in enumerate(ck.get(e, "checks", w, list, [], required=False)):
            if not isinstance(chk, dict):
                ck.fail(f"{w}.checks[{j}]", "expected an object")
            ck.choice(ck.get(chk, "verdict", f"{w}.checks[{j}]", str), EQUATION_VERDICTS, f"{w}.checks[{j}].verdict")
    derivations = ck.get(data, "derivations", "", dict, {}, required=False)
    for model, exprs in derivations.items():
        if not isinstance(exprs, dict) or not all(isinstance(v, str) for v in exprs.values()):
            ck.fail(f"derivations.{model}", "expected an object of expression strings")
    findings = ck.get(data, "findings", "", list, [], required=False)
    for k, f in enumerate(findings):
        if not isinstance(f, str):
            ck.fail(f"findings[{k}]", "expected a string")
    return Ledger(source, manifest, summary, claims, tuple(equations), derivations, tuple(findings))


def load_ledger(path) -> Ledger:
    """Read ``path`` (JSON) and validate it."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError("file not found", source=str(path)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read: {exc}", source=str(path)) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"invalid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}",
                         source=str(path)) from None
    return parse_ledger(data, str(path))
