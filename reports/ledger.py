"""Read and validate a claims ledger (schema ``flexflock-ledger/1``) into frozen, read-only views.

The one claim type of the project is :class:`proofs_numeric.model.claims.Claim` (the registry entry). What the
report reads is its record in the ledger JSON, :class:`ClaimRecord`: the registry fields as written plus
the results, and the claim-level verdict (the ledger's own ``verdict`` field when present, else the fold
:func:`fold_results` of its results). The ``artifacts`` object (trajectories saved by the ledger run,
:mod:`proofs_numeric.artifacts`) is read into :class:`ArtifactIndex`; the NPZ files are opened later.

Bad input never becomes a traceback: every problem is an :class:`flexflock_base.errors.InputError` naming
the file, the field (as a JSON path such as ``claims[3].results[0].verdict``) and the problem.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from flexflock_base.errors import InputError
from proofs_numeric.core.verdict import Kind, claim_origin, fold_claim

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
class ClaimRecord:
    """Read-only view of one ``claims[k]`` object of the ledger JSON (not a second Claim type: the registry's
    claim is :class:`proofs_numeric.model.claims.Claim`; this is what the ledger recorded about it)."""

    id: str
    location: str
    statement: str
    hypotheses: tuple
    group: str
    results: tuple                #: of :class:`Result`
    recorded_verdict: str = ""    #: the ledger's claim-level verdict (``claim_verdict.verdict``), '' when none
    tier: str = ""                #: the ledger's tier (``claim_verdict.tier``), '' when it has none
    claim_verdict: dict = field(default_factory=dict)   #: the ledger's ``claim_verdict`` object as written

    @property
    def verdict(self) -> str:
        """The claim-level verdict: the recorded one, else the fold of the results (:func:`fold_results`)."""
        return self.recorded_verdict or fold_results(r.verdict for r in self.results)

    @property
    def computed_verdict(self) -> bool:
        return not self.recorded_verdict

    @property
    def origin(self) -> str:
        """"paper", or the kind of toolkit proposal ("repair", "reading", "extra"): the ledger's, else the rule."""
        return str(self.claim_verdict.get("origin") or claim_origin(self.id, self.group))

    @property
    def proposal(self) -> bool:
        return self.origin != "paper"

    @property
    def charged_counts(self) -> dict:
        """The results the claim-level verdict is folded from (the ledger's ``charged_counts``; else every
        result)."""
        cc = self.claim_verdict.get("charged_counts")
        if isinstance(cc, dict) and cc:
            return {k: int(cc.get(k, 0)) for k in VERDICTS}
        return {k: sum(r.verdict == k for r in self.results) for k in VERDICTS}


def fold_results(verdicts) -> str:
    """The claim-level verdict of result verdicts (strings of :data:`VERDICTS`): the project's one claim-level
    fold, :func:`proofs_numeric.core.verdict.fold_claim` (INCONCLUSIVE when empty)."""
    return fold_claim(verdicts).value


@dataclass(frozen=True)
class ArtifactRef:
    """One saved trajectory: ``path`` resolved against the ledger's folder, its content hash, and context."""

    role: str                     #: figure role (fig1_flexible, ...) or the witness key (scenario, standard)
    path: Path
    sha256: str
    scenario: str = ""
    status: str = ""
    claim_id: str = ""            #: witnesses only
    params: dict = field(default_factory=dict)
    checker: str = ""


@dataclass(frozen=True)
class ArtifactIndex:
    figures: dict = field(default_factory=dict)     #: role -> ArtifactRef
    witnesses: tuple = ()                           #: of ArtifactRef
    notes: tuple = ()                               #: what the ledger run could not save
    present: bool = False                           #: the ledger has an ``artifacts`` object at all


@dataclass(frozen=True)
class Ledger:
    source: str
    manifest: dict
    summary: dict
    claims: tuple
    equations: tuple  #: dicts as in the ledger
    derivations: dict
    findings: tuple = field(default_factory=tuple)
    artifacts: ArtifactIndex = field(default_factory=ArtifactIndex)
    #: the theorem-level sections as written (key -> JSON value); a section the ledger lacks is absent
    theory: dict = field(default_factory=dict)
    #: the ``scale`` object (Theorem 2's claims at scale, proofs_numeric.sampling.scale) as written; {} when absent
    scale: dict = field(default_factory=dict)


#: the theorem-level sections (docs/ledger.md, "Theorem-level verdicts") and their JSON types
THEORY_SECTIONS = {"theorems": list, "tier_counts": dict, "findings_by_tier": dict, "readings": list,
                   "implicit_hypotheses": list, "root_causes": dict, "root_cause_steps": dict, "repairs": list,
                   "tier_counts_by_origin": dict, "proposal_findings_by_tier": dict,
                   # written by the threshold and trapping-state checkers (optional; docs/ledger.md)
                   "thresholds": list, "trapping_classes": list, "thresholds_full_only": list}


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


def _claim(ck: _Checker, c, where: str) -> ClaimRecord:
    if not isinstance(c, dict):
        ck.fail(where, "expected an object")
    cid = ck.get(c, "id", where, str)
    if not cid.strip():
        ck.fail(f"{where}.id", "empty")
    group = ck.choice(ck.get(c, "group", where, str), GROUPS, f"{where}.group")
    hyps = ck.get(c, "hypotheses", where, list, [], required=False)
    results = ck.get(c, "results", where, list)
    cv = ck.get(c, "claim_verdict", where, dict, {}, required=False)
    if cv:   # the theorem-level ledger's claim verdict; older ledgers carry top-level verdict / tier fields
        verdict = ck.choice(ck.get(cv, "verdict", f"{where}.claim_verdict", str), VERDICTS,
                            f"{where}.claim_verdict.verdict")
        tier = ck.get(cv, "tier", f"{where}.claim_verdict", str, "", required=False)
        counts = ck.get(cv, "counts", f"{where}.claim_verdict", dict, {}, required=False)
        for k, n in counts.items():
            if k not in VERDICTS or not isinstance(n, int) or isinstance(n, bool) or n < 0:
                ck.fail(f"{where}.claim_verdict.counts.{k}", f"expected a verdict and a count, got {n!r}")
        ck.get(cv, "broken_steps", f"{where}.claim_verdict", list, [], required=False)
    else:
        verdict = ck.get(c, "verdict", where, str, "", required=False)
        if verdict:
            ck.choice(verdict, VERDICTS, f"{where}.verdict")
        tier = ck.get(c, "tier", where, str, "", required=False)
    return ClaimRecord(cid, ck.get(c, "location", where, str, "", required=False), ck.get(c, "statement", where, str),
                       tuple(str(h) for h in hyps), group,
                       tuple(_result(ck, r, f"{where}.results[{k}]") for k, r in enumerate(results)),
                       verdict, tier, dict(cv))


def _ref(ck: _Checker, e, where: str, role: str, base: Path) -> ArtifactRef:
    if not isinstance(e, dict):
        ck.fail(where, "expected an object")
    rel = ck.get(e, "path", where, str)
    if Path(rel).is_absolute() or ".." in Path(rel).parts:
        ck.fail(f"{where}.path", "must be relative to the ledger's folder, without '..'")
    return ArtifactRef(role, base / rel, ck.get(e, "sha256", where, str), str(e.get("scenario", "")),
                       str(e.get("status", "")), str(e.get("claim_id", "")), dict(e.get("params", {}) or {}),
                       str(e.get("checker", "")))


def _artifacts(ck: _Checker, data: dict, base: Path) -> ArtifactIndex:
    a = ck.get(data, "artifacts", "", dict, None, required=False)
    if a is None:
        return ArtifactIndex()
    figs = ck.get(a, "figures", "artifacts", dict, {}, required=False)
    wits = ck.get(a, "witnesses", "artifacts", list, [], required=False)
    notes = ck.get(a, "notes", "artifacts", list, [], required=False)
    return ArtifactIndex(
        {role: _ref(ck, e, f"artifacts.figures.{role}", role, base) for role, e in figs.items()},
        tuple(_ref(ck, e, f"artifacts.witnesses[{k}]", str(e.get("key", "scenario")) if isinstance(e, dict) else "",
                   base) for k, e in enumerate(wits)),
        tuple(str(n) for n in notes), True)


def parse_ledger(data, source: str = "<ledger>", base: Path | None = None) -> Ledger:
    """Validate the decoded JSON ``data`` and return a :class:`Ledger`.

    ``base``: the folder artifact paths are relative to (the ledger file's folder; default: ``source``'s).
    """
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
    base = Path(source).resolve().parent if base is None else Path(base)
    return Ledger(source, manifest, summary, claims, tuple(equations), derivations, tuple(findings),
                  _artifacts(ck, data, base), _theory(ck, data), _scale(ck, data))


def _scale(ck: _Checker, data: dict) -> dict:
    """The ``scale`` object, type-checked where the report reads it (its per-N rows and run records)."""
    sc = ck.get(data, "scale", "", dict, {}, required=False)
    for key in ("results", "runs"):
        for k, item in enumerate(ck.get(sc, key, "scale", list, [], required=False)):
            if not isinstance(item, dict):
                ck.fail(f"scale.{key}[{k}]", "expected an object")
    ck.get(sc, "family", "scale", dict, {}, required=False)
    return sc


def _theory(ck: _Checker, data: dict) -> dict:
    """The theorem-level sections, type-checked where the report indexes into them."""
    out = {}
    for key, typ in THEORY_SECTIONS.items():
        val = ck.get(data, key, "", typ, None, required=False)
        if val is None:
            continue
        if typ is list:
            for k, item in enumerate(val):
                if not isinstance(item, dict):
                    ck.fail(f"{key}[{k}]", "expected an object")
        out[key] = val
    for k, t in enumerate(out.get("theorems", [])):
        w = f"theorems[{k}]"
        ck.get(t, "id", w, str)
        sv = ck.get(t, "statement_verdict", w, dict)
        ck.choice(ck.get(sv, "verdict", f"{w}.statement_verdict", str), VERDICTS, f"{w}.statement_verdict.verdict")
        for j, st in enumerate(ck.get(t, "steps", w, list, [], required=False)):
            if not isinstance(st, dict):
                ck.fail(f"{w}.steps[{j}]", "expected an object")
            ck.get(st, "step", f"{w}.steps[{j}]", str)
            for key in ("premises", "counterexamples", "evidence", "implicit"):
                ck.get(st, key, f"{w}.steps[{j}]", list, [], required=False)
    for key in ("findings_by_tier", "proposal_findings_by_tier"):
        for tier, items in out.get(key, {}).items():
            if not isinstance(items, list) or not all(isinstance(x, str) for x in items):
                ck.fail(f"{key}.{tier}", "expected a list of strings")
    for k, r in enumerate(out.get("repairs", [])):
        ck.get(r, "repair", f"repairs[{k}]", str)
        ck.choice(ck.get(r, "verdict", f"repairs[{k}]", str), VERDICTS, f"repairs[{k}].verdict")
    return out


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
