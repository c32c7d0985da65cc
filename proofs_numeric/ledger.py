"""Run the checkers, fold their verdicts per (claim, parameters), write the JSON ledger and its manifest.

Which checkers run, where and in which order comes from the rows of
:data:`proofs_numeric.checkers.CHECKERS` (:func:`needed_checkers`, :func:`run_checkers`). JSON schema
``flexflock-ledger/1`` (every key documented in docs/ledger.md): manifest, summary, claims[].results[],
claims[].claim_verdict, equations[], derivations, findings, the theorem-level sections (theorems,
tier_counts, findings_by_tier, readings, implicit_hypotheses, root_causes, ...;
:mod:`proofs_numeric.assessment.theorem_ledger`), repairs, proposals, and where their checkers ran
thresholds and scale. Two runs with the same seed and profile give identical JSON apart from the fields
:func:`strip_timings` drops (the manifest's ``started``, ``elapsed_s``, ``checker_seconds``, ``git`` and
every ``wall_s``).
"""
from __future__ import annotations

import json
import platform
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from datetime import UTC, datetime
from pathlib import Path

import analysis.model
from analysis.model import build_model
from flexflock_base import provenance
from flexflock_base import settings as settings_registry
from flexflock_base.cache import source_hash
from proofs_numeric.assessment.theorem_ledger import add_repairs, theorem_sections, verdict_free_sections
from proofs_numeric.checkers import CHECKERS, RunContext
from proofs_numeric.core.execution import dask_client, dask_session
from proofs_numeric.core.verdict import Evidence, Kind, Verdict, combine
from proofs_numeric.model.claims import CLAIMS

SCHEMA = "flexflock-ledger/1"
_ANALYSIS_DIR = Path(analysis.model.__file__).resolve().parent


def needed_checkers(claim_ids=None) -> list[str]:
    """The rows of :data:`~proofs_numeric.checkers.CHECKERS` the claims ``claim_ids`` (default: all) name, each
    after the checkers it needs, in the order the claims name them; the compositions last, in table order."""
    ids = CLAIMS if claim_ids is None else claim_ids
    names: list = []

    def add(name: str) -> None:
        if name not in names:
            for dep in CHECKERS[name].needs:
                add(dep)
            names.append(name)

    for cid in ids:
        for ch in CLAIMS[cid].checkers:
            add(ch)
    return [n for n in names if not CHECKERS[n].composes] + [n for n in CHECKERS if n in names and CHECKERS[n].composes]


def run_checkers(ctx: RunContext, names: list, progress=None, meanwhile=()) -> tuple[list[Verdict], dict]:
    """Run the rows ``names`` of :data:`~proofs_numeric.checkers.CHECKERS`; return their verdicts in the order
    of ``names`` and the seconds each took.

    The rows marked ``background`` do their work in other processes (Dask workers) and only wait in this
    one: they start first, side by side on threads of their own and sharing one cluster (a
    :func:`~proofs_numeric.core.execution.dask_session` opened on one thread), and the others run here meanwhile,
    so both cores stay busy. The compositions (rows that take ``"verdicts"``) run last, each on the verdicts of
    the rows before it in ``names``. A checker that raises gives an INCONCLUSIVE verdict on ``checker:NAME``
    with the exception, never a silent gap.

    ``meanwhile``: callables ``fn(verdicts)`` of the verdicts so far (those of the checkers run here), run after
    these checkers while the background ones still work (this process would only wait there). The caller keeps their results; one that raises is skipped here, for its caller to redo where
    the error belongs.
    """
    timings = {}

    def run_one(name: str, verdicts: tuple = ()) -> list[Verdict]:
        t = time.perf_counter()
        try:
            return CHECKERS[name].run(ctx, verdicts)
        except Exception as exc:  # noqa: BLE001  (a crashing checker is reported, never silently dropped)
            return [Verdict(f"checker:{name}", {}, Kind.INCONCLUSIVE,
                            Evidence(method=name, summary="checker raised an exception",
                                     reason=f"{type(exc).__name__}: {exc}"), name)]
        finally:
            timings[name] = round(time.perf_counter() - t, 2)

    def run_background(names_bg: list) -> dict:
        # the cluster is opened and closed on this thread (a Dask client is bound to the context that entered
        # it); the background checkers then submit their tasks at the same time, each from a thread of its own,
        # so that one's tasks fill the workers the other leaves idle (the end of the campaigns' searches waits on
        # their longest task, with one worker idle while the other finishes it)
        with dask_session():
            if len(names_bg) < 2:
                return {name: run_one(name) for name in names_bg}
            with dask_client(ctx.scheduler), ThreadPoolExecutor(max_workers=len(names_bg)) as bg:
                futures = {name: bg.submit(run_one, name) for name in names_bg}
                return {name: f.result() for name, f in futures.items()}

    out: dict = {}
    background = [n for n in names if CHECKERS[n].background]
    composed = [n for n in names if CHECKERS[n].composes]
    with ThreadPoolExecutor(max_workers=1) as pool:
        pending = pool.submit(run_background, background) if background else None
        for name in names:
            if name in background or name in composed:
                continue
            if progress:
                progress(f"checker {name} ...")
            out[name] = run_one(name)
        so_far = [v for name in names if name in out for v in out[name]]
        for fn in meanwhile:
            try:
                fn(so_far)
            except Exception:  # noqa: BLE001,S110  (redone by the caller, which reports the error in its place)
                pass
        if pending is not None:
            if progress:
                progress(f"checker {', '.join(background)} ... (running since the start)")
            out.update(pending.result())
    for name in composed:
        if progress:
            progress(f"checker {name} ...")
        out[name] = run_one(name, [v for before in names if before in out for v in out[before]])
    return [v for name in names for v in out[name]], {name: timings[name] for name in names}


def run_ledger(ctx: RunContext, claim_ids=None, *, command: str = "", progress=None, skip=(), meanwhile=()) -> dict:
    """Run every checker the selected claims need (except those in ``skip``) and build the ledger dict.

    ``meanwhile``: more work for the wait on the background checkers, each ``fn(verdicts so far)`` (see
    :func:`run_checkers`); the derivations and the verdict-free theorem sections (sympy, seconds) are done
    there too."""
    started = datetime.now(UTC).isoformat(timespec="seconds")
    t0 = time.perf_counter()
    names = [n for n in needed_checkers(claim_ids) if n not in skip]
    derived: dict = {}
    ahead: dict = {}
    thresholds: list = []
    sources: list = []
    # lambda_c of the repaired Theorems 1 and 2 (issue 22): quick, batched runs in this process during the
    # campaigns' wait; full, from a committed run of the same code or on Dask after the campaigns (_thresholds)
    want_thresholds = ctx.thresholds is not None and "campaigns" in names and (
        claim_ids is None or bool(set(claim_ids) & _THRESHOLD_IDS))
    saved = ctx.profile.name in _SAVED_THRESHOLDS
    verdicts, timings = run_checkers(ctx, names, progress, meanwhile=(lambda _vs: derived.update(_derivations()),
                                                                      lambda _vs: ahead.update(verdict_free_sections()),
                                                                      lambda _vs: want_thresholds and not saved and
                                                                      thresholds.extend(_thresholds(ctx, sources)),
                                                                      *meanwhile))
    if want_thresholds and not thresholds:
        thresholds.extend(_thresholds(ctx, sources))
    verdicts += _threshold_verdicts(thresholds)
    claims_out, summary = [], {k.value: 0 for k in Kind}
    selected = CLAIMS if claim_ids is None else {c: CLAIMS[c] for c in claim_ids}
    checker_errors = [v for v in verdicts if v.claim_id.startswith("checker:")]
    for cid, claim in selected.items():
        results = _results([v for v in verdicts if v.claim_id == cid])
        if not results:
            reason = "; ".join(f"{v.checker}: {v.evidence.reason}" for v in checker_errors) or "no checker produced a verdict"
            results.append({"params": {}, "verdict": Kind.INCONCLUSIVE.value, "summary": "no verdict",
                            "verdicts": [Verdict(cid, {}, Kind.INCONCLUSIVE, Evidence("ledger", "no verdict",
                                                                                       reason=reason), "ledger").to_dict()]})
        for r in results:
            summary[r["verdict"]] += 1
        claims_out.append({"id": cid, "location": claim.location, "statement": claim.statement,
                           "hypotheses": list(claim.hypotheses), "group": claim.group, "results": results})
    extras = sorted({v.claim_id for v in verdicts} - set(CLAIMS) - {v.claim_id for v in checker_errors})
    for cid in extras:  # verdicts on claims outside the registry (e.g. comparisons) are kept, marked as extra
        results = _results([v for v in verdicts if v.claim_id == cid])
        claims_out.append({"id": cid, "location": "not a claim of the paper (comparison)", "statement": cid,
                           "hypotheses": [], "group": "extra", "results": results})
    theory = theorem_sections(claims_out, seed=ctx.seed, section_sims=ctx.budget("section_sims"), ahead=ahead or None)
    for c in claims_out:
        c["claim_verdict"] = theory["claim_verdicts"][c["id"]]
    ledger = {
        "schema": SCHEMA,
        "manifest": {},    # written last: the settings types of every module the run imported (below)
        "summary": summary,
        "claims": claims_out,
        "equations": _equations() if "equations" in timings else [],
        "derivations": derived or _derivations(),
        "findings": findings(claims_out),
        "theorems": theory["theorems"],
        "tier_counts": theory["tier_counts"],
        "tier_counts_by_origin": theory["tier_counts_by_origin"],
        "findings_by_tier": findings_by_tier(claims_out),
        "proposal_findings_by_tier": findings_by_tier(claims_out, origin="proposal"),
        "readings": theory["readings"],
        "implicit_hypotheses": theory["implicit_hypotheses"],
        "root_causes": theory["root_causes"],
        "root_cause_steps": theory["root_cause_steps"],
    }
    if want_thresholds:
        ledger["thresholds"] = thresholds
        if saved:
            ledger["thresholds_sources"] = sources
        ledger["thresholds_full_only"] = _full_only(ctx)
        ledger["witnesses_shrunk"] = _shrunk_repair_witnesses(claims_out, ctx)
    if "scale" in timings:
        from proofs_numeric.sampling.scale import scale_section
        ledger["scale"] = scale_section(claims_out, ctx.profile)
    add_repairs(ledger)
    from proofs_numeric.proofs.surviving import proposal_section
    ledger["proposals"] = proposal_section(ledger["claims"])
    ledger["manifest"] = _manifest(ctx, command, started, time.perf_counter() - t0, timings)
    return ledger


def _threshold_verdicts(thresholds: list) -> list[Verdict]:
    """The combined statements "convergence for lambda >= lambda_c(N)" (proofs_numeric.proofs.threshold_claims)."""
    from proofs_numeric.proofs.threshold_claims import threshold_verdicts
    return threshold_verdicts(thresholds)


def _full_only(ctx) -> list:
    """The threshold cases of the full profile that ``ctx``'s thresholds profile does not run (docs/ledger.md)."""
    from proofs_numeric.searches.section import full_only_cases
    return full_only_cases(ctx.thresholds)


def _shrunk_repair_witnesses(claims_out: list, ctx) -> list:
    """The repaired claims' witnesses re-checked by the trap rule and shrunk (docs/ledger.md); an error is one
    entry saying so."""
    try:
        from proofs_numeric.searches.repair_witnesses import shrink_repair_witnesses
        return shrink_repair_witnesses(claims_out, ctx.profile)
    except Exception as exc:  # noqa: BLE001  (reported in the section, as a crashing checker is)
        return [{"claim": "", "reason": f"{type(exc).__name__}: {exc}"}]


#: claims whose verdicts need the "thresholds" section
_THRESHOLD_IDS = frozenset({"repair_thm1_feasible", "repair_thm2_rational_feasible", "proposal_thm1_threshold",
                            "proposal_thm1_threshold_lowered", "proposal_thm2_threshold",
                            "proposal_thm2_threshold_lowered"})


#: profiles whose thresholds come from a committed run of the same code where one exists, else are computed
#: on Dask after the campaigns (an hour of work: :mod:`proofs_numeric.searches.threshold_sources`)
_SAVED_THRESHOLDS = frozenset({"full"})


def _thresholds(ctx, sources: list) -> list:
    """The ``"thresholds"`` section (docs/ledger.md); where each saved run's entries came from is appended to
    ``sources`` (``"thresholds_sources"``). An error becomes one entry saying so, never a lost ledger."""
    try:
        if ctx.profile.name in _SAVED_THRESHOLDS:
            from proofs_numeric.searches.threshold_sources import sourced_thresholds
            got = sourced_thresholds(ctx.profile, ctx.thresholds, scheduler=ctx.scheduler)
            sources.extend(got.sources)
            return got.entries
        from proofs_numeric.searches.section import threshold_section
        return threshold_section(ctx.profile, ctx.thresholds)
    except Exception as exc:  # noqa: BLE001  (reported in the section, as a crashing checker is)
        return [{"status": "inconclusive", "reason": f"{type(exc).__name__}: {exc}"}]


def _results(verdicts: list[Verdict]) -> list[dict]:
    """One result per parameter set: the folded verdict, the summary of a verdict of that kind, all verdicts."""
    groups: dict = {}
    for v in verdicts:
        groups.setdefault(json.dumps(v.params, sort_keys=True, default=str), []).append(v)
    results = []
    for pkey, vs in sorted(groups.items()):
        kind = combine(vs)
        lead = next(v for v in sorted(vs, key=lambda v: v.kind != kind))
        results.append({"params": json.loads(pkey), "verdict": kind.value, "summary": lead.evidence.summary,
                        "verdicts": [v.to_dict() for v in vs]})
    return results


def tolerance_manifest() -> dict:
    """Every named tolerance a verdict depends on: each settings type registered so far
    (:mod:`flexflock_base.settings`; every module the run imported has registered its types), by its key
    ("compare", "codegen", "trace" as in schema 1, "rules", then each computation's options)."""
    return settings_registry.manifest()


def _manifest(ctx, command, started, elapsed, timings) -> dict:
    hashes = {}
    for f in ("quadratic", "cubic"):
        for pol in ("asp", "fixed"):
            for pot in ("quadratic", "log_barrier"):
                m = build_model(f, pol, pot)
                hashes[m.name] = m.key
    return {"versions": provenance.versions(), "platform": platform.platform(), "python": sys.version.split()[0],
            "seed": ctx.seed, "profile": ctx.profile.name, "budgets": ctx.budgets,
            "profile_settings": ctx.profile.to_dict(), "tolerances": tolerance_manifest(),
            "expression_hashes": hashes, "analysis_source_hash": source_hash(_ANALYSIS_DIR), "command": command,
            "started": started, "elapsed_s": round(elapsed, 1), "checker_seconds": timings, "git": provenance.git_revision()}


def _equations() -> list:
    from analysis.checks import equation_verdicts
    return [v.to_dict() for v in equation_verdicts()]


def _derivations() -> dict:
    out = {}
    for f in ("quadratic", "cubic"):
        for pot in ("quadratic", "log_barrier"):
            m = build_model(f, "asp", pot)
            out[m.name] = m.describe()
    return out


def findings(claims_out) -> list[str]:
    """Short sentences for the report's summary, computed from the FALSIFIED results."""
    out = []
    for c in claims_out:
        for r in c["results"]:
            if r["verdict"] == "FALSIFIED":
                p = ", ".join(f"{k}={v}" for k, v in r["params"].items())
                out.append(f"{c['id']} ({c['location']}) is FALSIFIED for {p}: {r['summary']}")
    return out


#: the tiers findings are listed under, most severe first
FINDING_TIERS = ("fatal", "proof gap", "slip", "not reproduced")


_KIND_ORDER = ("FALSIFIED", "PROVED", "SUPPORTED", "INCONCLUSIVE")


def _carriers(cv: dict) -> list[str]:
    """What carries the claim's verdict, first: the proof steps behind a PROVED, the witnesses charged to a
    FALSIFIED (its own and those of other claims); then its own charged results, and what was not charged."""
    n = cv.get("charged_counts") or cv["counts"]
    v = cv["verdict"]
    parts = []
    if v == "PROVED" and cv.get("proved_by"):
        parts.append("proved by the valid proof step(s) " + ", ".join(cv["proved_by"]))
    if v == "FALSIFIED":
        if n.get("FALSIFIED"):
            parts.append(f"{n['FALSIFIED']} of its {sum(n.values())} charged results falsified")
        if cv.get("n_attributed_in"):
            parts.append(f"{cv['n_attributed_in']} witness(es) of other claims charged here")
    own = ", ".join(f"{n[k]} {k}" for k in _KIND_ORDER if n.get(k))
    if own and not (v == "FALSIFIED" and n.get("FALSIFIED") and not parts[1:]):
        parts.append(f"its own charged results: {own}")
    if cv.get("n_not_charged"):
        parts.append(f"{cv['n_not_charged']} not charged")
    return parts


def _finding(c: dict) -> str:
    """One sentence: the claim's verdict and the evidence that carries it (:func:`_carriers`)."""
    cv = c["claim_verdict"]
    return (f"{c['id']} ({c['location']}): {cv['verdict']} [{'; '.join(_carriers(cv))}]"
            + (f"; {cv['note']}" if cv.get("note") else ""))


def findings_by_tier(claims_out, *, origin: str = "paper") -> dict:
    """tier -> one sentence per claim of that tier (fatal, proof gap, slip, not reproduced), from the
    claim-level verdicts; ``origin`` "paper": the paper's claims only, "proposal": the toolkit's proposals."""
    out: dict = {t: [] for t in FINDING_TIERS}
    for c in claims_out:
        cv = c.get("claim_verdict", {})
        mine = (cv.get("origin", "paper") == "paper") == (origin == "paper")
        if mine and cv.get("tier") in out:
            out[cv["tier"]].append(_finding(c))
    return out


#: per-run timings recorded inside results (the scale runs' ``details.runs[].wall_s``, ``scale.runs[].wall_s``)
TIMING_KEYS = ("wall_s",)


def _drop_keys(obj, keys):
    if isinstance(obj, dict):
        return {k: _drop_keys(v, keys) for k, v in obj.items() if k not in keys}
    if isinstance(obj, list):
        return [_drop_keys(v, keys) for v in obj]
    return obj


def strip_timings(ledger: dict) -> dict:
    """The ledger without the fields that legitimately differ between identical runs (the manifest's timing
    fields and every ``wall_s``)."""
    led = json.loads(json.dumps(ledger, default=str))
    for k in ("started", "elapsed_s", "checker_seconds", "git"):
        led["manifest"].pop(k, None)
    return _drop_keys(led, TIMING_KEYS)
