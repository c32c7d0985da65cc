"""Theorem 2's claims at scale: the same claims, measures and rules, on the seeded lattice at N = 10 ... 1000.

The checker ``scale`` (listed in the claims' ``checkers`` in :mod:`proofs_numeric.model.claims`) adds one result
per (claim, N) to the existing Theorem-2 claims (connectivity, no edge removed, Lemma 1's collision
avoidance, V across switches and its T2.2 repair, convergence). Each run is one
:func:`flexflock_ref.families.theorem2_lattice` scenario (the paper's log barrier, Theorem 2's hypotheses
checked at t0) and is judged by the robustness function its claim's search already uses
(:data:`proofs_numeric.measures.robustness.MEASURES`, ``Claim.search.measure``) under the one set of rules
(:mod:`proofs_numeric.core.rules`):

* a safety violation is re-simulated at ``REPLAY.tight_factor`` x tighter tolerances and must persist;
* a convergence candidate goes through :func:`proofs_numeric.searches.campaign_tasks.violation_confirmed` (the drift
  rule on a ``confirm_factor`` x longer tight run), else it is "slow" (INCONCLUSIVE);
* no violation: SUPPORTED with the number of runs and the domain (sampling never proves).

A FALSIFIED result carries a replayable witness (scenario TOML, written by the one witness writer), so
:mod:`proofs_numeric.assessment.attribution` charges it to the step whose premises it satisfies as for every other
witness. Runs are tasks (N, seed) executed on Dask like the campaigns (:mod:`proofs_numeric.core.execution`); a
task is a pure function of its fields, so serial and cluster runs agree. Each run records its wall time,
engine, steps, right-hand-side evaluations and events (``details.runs``; ``wall_s`` is a timing, dropped by
:func:`proofs_numeric.ledger.strip_timings`). :func:`scale_section` gathers the per-N table of the ledger.
"""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass

from flexflock_base.errors import InvalidArgument
from flexflock_ref import scenario_to_toml, simulate
from flexflock_ref.families import THEOREM2_LATTICE, theorem2_facts, theorem2_lattice
from proofs_numeric.core.execution import dask_client, execute
from proofs_numeric.core.profiles import ScaleProfile
from proofs_numeric.core.rules import RULES, Rules
from proofs_numeric.core.verdict import Evidence, Kind, Verdict
from proofs_numeric.core.witnesses import write_witness
from proofs_numeric.measures.robustness import MEASURES, confirm_nonconvergence, tightened
from proofs_numeric.model.claims import claim_named

__all__ = ["CHECKER", "SCALE_CLAIMS", "SCALE_SCOPE", "ScaleRun", "ScaleTask", "plan_scale", "run_scale_task",
           "scale_section", "scale_verdicts"]

CHECKER = "scale"
#: the Theorem-2 claims evaluated at scale (each measured by its own search's robustness function)
SCALE_CLAIMS = ("thm2_connectivity", "thm2_edges_never_removed", "lemma1_collision", "thm2_V_nonincreasing_across",
                "repair_thm2_V_join_budget", "thm2_convergence")
#: the ``scope`` parameter that marks a result as "at scale" (the report's scale section selects on it)
SCALE_SCOPE = "at scale: seeded jittered triangular lattice"


@dataclass(frozen=True)
class ScaleTask:
    """One lattice run: N agents, lattice seed, horizon, output samples, the claims to judge."""

    n: int
    seed: int
    t_end: float
    samples: int
    claims: tuple = SCALE_CLAIMS
    potential: str = "log_barrier"   #: the paper's; another one only in planted tests (outside Theorem 2)
    engine: str = "compiled"         #: simulator engine of every run of the task (ScaleProfile.engine)
    rules: Rules = RULES             #: what the worker judges the runs by (the caller's, not a default)


@dataclass(frozen=True)
class ClaimOutcome:
    """One claim on one run: ``status`` "holds", "violated" (confirmed), "not_reproduced", "slow" or "failed"."""

    claim_id: str
    status: str
    robustness: float
    values: dict
    witness_toml: str = ""       #: the scenario that shows the violation (confirmed runs only)
    confirmation: dict | None = None


@dataclass(frozen=True)
class ScaleRun:
    """What one task measured: the run's record (timings, engine, events) and each claim's outcome."""

    task: ScaleTask
    record: dict
    outcomes: tuple


def plan_scale(prof: ScaleProfile, claims: tuple = SCALE_CLAIMS, rules: Rules = RULES) -> list[ScaleTask]:
    """Tasks in (N, seed) order: the lattice seeds 0 .. k-1 for each (N, k) of the profile."""
    return [ScaleTask(int(n), s, prof.t_end, prof.samples, tuple(claims), prof.potential, prof.engine, rules)
            for n, k in prof.runs for s in range(int(k))]


def _engine(requested: str) -> str:
    """The requested engine; "compiled" falls back to "cvodes" on a machine without a C compiler."""
    from flexflock_ref.native.build import native_available
    return "cvodes" if requested == "compiled" and not native_available() else requested


def _record(task: ScaleTask, sc, tr, wall: float) -> dict:
    meta = tr.meta
    kinds = [ev.kind for ev in tr.events]
    return {"n": task.n, "seed": task.seed, "t_end": task.t_end, "status": tr.status, "wall_s": round(wall, 3),
            "engine_requested": task.engine, "engine": meta.get("engine"), "method": meta.get("method_resolved"),
            "linear_algebra": meta.get("linear_algebra"), "steps": meta.get("steps"),
            "rhs_evaluations": meta.get("rhs_evaluations"), "joins": kinds.count("join"),
            "leaves": kinds.count("leave"), "collisions": kinds.count("collision"),
            "initial_edges": int(tr.active[0].sum()), "final_edges": int(tr.active[-1].sum()),
            "rtol": sc.rtol, "atol": sc.atol, "hypotheses_t0": theorem2_facts(sc)}


def run_scale_task(task: ScaleTask) -> ScaleRun:
    """Simulate the lattice, measure every claim, re-check each violation at tight tolerances (pure function
    of the task, judged by ``task.rules``)."""
    rules = task.rules
    sc = theorem2_lattice(task.n, task.seed, task.t_end, task.samples, potential=task.potential)
    engine = _engine(task.engine)
    t0 = time.perf_counter()
    tr = simulate(sc, engine=engine)
    record = _record(task, sc, tr, time.perf_counter() - t0)
    claims = [claim_named(c) for c in task.claims]
    first = {c.id: MEASURES[c.measure](tr, sc, rules) for c in claims}
    safety = [c for c in claims if c.kind != "convergence" and first[c.id].violated]
    tight_sc, tight = None, {}
    if safety:  # one tight run re-checks every safety violation of this run
        tight_sc = tightened(sc, True, 1.0, rules)
        tight_tr = simulate(tight_sc, engine=engine)
        tight = {c.id: MEASURES[c.measure](tight_tr, tight_sc, rules) for c in safety}
    out = []
    for c in claims:
        m = first[c.id]
        if m.status == "failed":
            out.append(ClaimOutcome(c.id, "failed", m.robustness, m.values))
        elif not m.violated:
            out.append(ClaimOutcome(c.id, "holds", m.robustness, m.values))
        elif c.kind == "convergence":
            # the campaigns' confirmation (violation_confirmed) on this run's engine
            conf = confirm_nonconvergence(sc, tight=True, rules=rules, engine=engine)
            ok = conf["status"] == "non_convergent"
            longer = tightened(sc, True, rules.replay.confirm_factor, rules)
            out.append(ClaimOutcome(c.id, "violated" if ok else "slow", m.robustness, m.values,
                                    scenario_to_toml(longer) if ok else "", conf))
        else:
            m2 = tight[c.id]
            ok = m2.violated
            status = "violated" if ok else ("failed" if m2.status == "failed" else "not_reproduced")
            out.append(ClaimOutcome(c.id, status, m2.robustness,
                                    m.values | {"tight": m2.values, "robustness_tight": m2.robustness},
                                    scenario_to_toml(tight_sc) if ok else ""))
    return ScaleRun(task, record, tuple(out))


def _params(n: int, potential: str) -> dict:
    f = THEOREM2_LATTICE
    return {"n": n, "field": "quadratic", "policy": "asp", "potential": potential, "graph": f"radius r={f.r:g}",
            "lambda": f.lam, "scope": SCALE_SCOPE}


def _domain(n: int, runs: list, prof: ScaleProfile) -> str:
    f = THEOREM2_LATTICE
    return (f"{len(runs)} run(s) of the jittered triangular lattice (flexflock_ref.families.theorem2_lattice), N = {n}, "
            f"lattice seeds 0..{len(runs) - 1}, jitter {f.jitter:g} x spacing {f.spacing:g}, quadratic field, "
            f"{prof.potential.replace('_', ' ')} potential, r = {f.r:g}, lambda = {f.lam:g}, d_nom = {f.d_nom:g}, t_end = {prof.t_end:g}, rtol {f.rtol:g}; "
            f"Theorem 2's hypotheses checked at t0 (connected, no pair within {100 * f.r_gap:g} % of r, "
            "lambda <= ln(r/d_nom))")


def _fold(cid: str, n: int, runs: list, prof: ScaleProfile, out_dir, rules: Rules) -> Verdict:
    params = _params(n, prof.potential)
    outs = [next(o for o in r.outcomes if o.claim_id == cid) for r in runs]
    details = {"runs": [r.record for r in runs], "outcomes": [o.status for o in outs],
               "robustness": [o.robustness for o in outs]}
    if any(o.confirmation is not None for o in outs):   # the drift rule's numbers behind "slow" / "violated"
        keys = ("status", "max_abs_e_at_T", "max_abs_e_at_end", "bounded_away", "steady_drift", "horizon")
        details["confirmations"] = [{k: o.confirmation.get(k) for k in keys if k in o.confirmation}
                                    if o.confirmation is not None else None for o in outs]
    tols = {"rtol": THEOREM2_LATTICE.rtol, "atol": THEOREM2_LATTICE.atol, "tight_factor": rules.replay.tight_factor,
            "confirm_factor": rules.replay.confirm_factor, "conv_tol": rules.convergence.conv_tol}
    engines = sorted({str(r.record["engine"]) for r in runs})
    method = f"simulation ({', '.join(engines)}) of the seeded lattice, measure '{claim_named(cid).measure}', Dask"
    dom, k = _domain(n, runs, prof), len(runs)
    bad = [(r, o) for r, o in zip(runs, outs) if o.status == "violated"]
    if bad:
        r, o = min(bad, key=lambda b: b[1].robustness)
        rec = {"check": f"{claim_named(cid).measure} robustness < 0 (re-checked at {rules.replay.tight_factor:g}x "
                        "tighter tolerances" + (f", drift rule on a {rules.replay.confirm_factor:g}x horizon)"
                                                if o.confirmation is not None else ")"),
               "robustness": o.robustness, "values": o.values, "n": n, "lattice_seed": r.task.seed,
               "params": params}
        if o.confirmation is not None:
            rec["confirmation"] = o.confirmation
        paths = write_witness(out_dir, cid, o.witness_toml, {"claim": cid, **rec, "scenario_toml": o.witness_toml},
                              unique=True)
        # the scenario file (scenario_path) and the generator call instead of the inline TOML: a 1000-agent
        # scenario is ~100 kB per witness, and the report draws no N-agent trajectory of it (no artifact)
        witness = {**paths, **rec, "scenario_lattice": {"n": n, "seed": r.task.seed, "t_end": r.task.t_end,
                                                        "potential": r.task.potential, "engine": r.task.engine,
                                                        "tight_factor": rules.replay.tight_factor,
                                                        "horizon_factor": rules.replay.confirm_factor
                                                        if o.confirmation is not None else 1.0}}
        return Verdict(cid, params, Kind.FALSIFIED, Evidence(
            method + f", confirmed at {rules.replay.tight_factor:g}x tighter tolerances",
            f"violated in {len(bad)}/{k} runs at N = {n}; worst (seed {r.task.seed}) robustness {o.robustness:.4g}",
            samples=k, domain=dom, tolerances=tols, witness=witness, details=details), CHECKER)
    undecided = [o for o in outs if o.status in ("slow", "not_reproduced", "failed")]
    if undecided:
        why = {"slow": f"not converged at t_end but not shown non-convergent by the drift rule on the "
                       f"{rules.replay.confirm_factor:g}x tight horizon (slow)",
               "not_reproduced": "the violation vanished at tighter tolerances",
               "failed": "the simulation failed"}
        reason = "; ".join(sorted({why[o.status] for o in undecided}))
        return Verdict(cid, params, Kind.INCONCLUSIVE, Evidence(
            method, f"{len(undecided)}/{k} runs undecided at N = {n}: {reason}", samples=k, domain=dom,
            tolerances=tols, reason=reason, details=details), CHECKER)
    best = min(o.robustness for o in outs)
    return Verdict(cid, params, Kind.SUPPORTED, Evidence(
        method, f"holds in {k}/{k} runs at N = {n} (lowest robustness {best:.4g})", samples=k, domain=dom,
        tolerances=tols, details=details), CHECKER)


def scale_verdicts(settings, *, scheduler: str | None = None, out_dir="out", serial: bool = False,
                   progress: bool = False, rules: Rules = RULES, claims: tuple = SCALE_CLAIMS) -> list[Verdict]:
    """One verdict per (claim, N) of ``settings.scale`` (a :class:`~proofs_numeric.core.profiles.RunProfile`),
    the runs on Dask (``scheduler``, else a local cluster of 2 processes) unless ``serial``; ``claims``: a
    subset of :data:`SCALE_CLAIMS` (tests)."""
    prof = settings.scale
    unknown = set(claims) - set(SCALE_CLAIMS)
    if unknown:
        raise InvalidArgument(f"not evaluated at scale: {', '.join(sorted(unknown))} (known: {', '.join(SCALE_CLAIMS)})")
    tasks = plan_scale(prof, claims, rules)
    if serial:
        runs = execute(run_scale_task, tasks, progress=progress, desc="scale runs")
    else:
        with dask_client(scheduler) as client:
            runs = execute(run_scale_task, tasks, client=client, progress=progress, desc="scale runs")
    out = []
    for cid in claims:
        for n in sorted({t.n for t in tasks}):
            out.append(_fold(cid, n, [r for r in runs if r.task.n == n], prof, out_dir, rules))
    return out


def scale_section(claims_out: list, settings=None) -> dict:
    """The ledger's ``scale`` object: per claim the per-N verdicts and counts, and every run's record."""
    rows, runs = [], {}
    for c in claims_out:
        for r in c["results"]:
            if r["params"].get("scope") != SCALE_SCOPE:
                continue
            v = next((v for v in r["verdicts"] if v["checker"] == CHECKER), None)
            if v is None:
                continue
            det = v["evidence"].get("details", {}) or {}
            outs = det.get("outcomes", [])
            rows.append({"claim_id": c["id"], "n": r["params"]["n"], "verdict": r["verdict"],
                         "runs": v["evidence"].get("samples", 0),
                         "counts": {s: outs.count(s) for s in sorted(set(outs))}, "summary": r["summary"]})
            for rec in det.get("runs", []):
                runs[(rec["n"], rec["seed"])] = rec
    out = {"claims": SCALE_CLAIMS, "scope": SCALE_SCOPE, "results": sorted(rows, key=lambda x: (x["claim_id"], x["n"])),
           "runs": [runs[k] for k in sorted(runs)], "family": asdict(THEOREM2_LATTICE)}
    if settings is not None:
        out["profile"] = asdict(settings.scale)
    return out
