"""Falsification campaigns: optimiser vs uniform random search per claim, on Dask, with replayable witnesses.

The parts: :mod:`proofs_numeric.searches.campaign_tasks` (tasks, seeds, one search run),
:mod:`proofs_numeric.core.execution` (serial or Dask), :mod:`proofs_numeric.searches.witness_check` (shrink, tight replay,
record), :mod:`proofs_numeric.core.witnesses` (the one writer). This module runs a campaign and turns it into
verdicts. Tasks run on a Dask ``LocalCluster`` (2 worker processes, loopback) by default, on an existing
cluster with ``scheduler``, or in-process with ``serial``.

Verdicts: FALSIFIED only with a re-verified witness; INCONCLUSIVE when the only violations were "slow"
finite-horizon candidates or did not reproduce at tight tolerances; SUPPORTED otherwise (no violation in
the stated number of simulations -- sampling never proves anything).
"""
from __future__ import annotations

import statistics
from dataclasses import dataclass
from pathlib import Path

from flexflock_base.atomic import write_json
from flexflock_base.errors import InvalidArgument
from proofs_numeric.core.execution import dask_client, execute
from proofs_numeric.core.profiles import CampaignProfile, RunProfile
from proofs_numeric.core.rules import RULES, Rules
from proofs_numeric.core.searchers import OPTIONS, SearchOptions
from proofs_numeric.core.verdict import Evidence, Kind, Verdict
from proofs_numeric.model.claims import SEARCHABLE, claim_named
from proofs_numeric.searches.campaign_tasks import (
    SearchTask,
    TaskResult,
    plan,
    run_task,
    search_objective,
    violation_confirmed,
)
from proofs_numeric.searches.witness_check import (
    WitnessJob,
    WitnessRecord,
    save_witness,
    verify_witness,
    witness_dict,
)

__all__ = ["CHECKER", "CampaignResult", "SearchTask", "TaskResult", "WitnessRecord", "campaign_summary",
           "campaign_verdicts", "method_statistics", "plan", "run_campaign", "run_task", "search_objective",
           "verdicts_of", "violation_confirmed"]

CHECKER = "proofs_numeric.searches.campaign"


@dataclass(frozen=True)
class CampaignResult:
    profile: str               # the profile's name (recorded); its campaign part is ``campaigns``
    seed: int
    results: tuple             # TaskResult, in task order
    witnesses: dict            # claim id -> WitnessRecord
    paths: dict                # claim id -> written paths
    stats: dict                # claim id -> method -> statistics
    campaigns: CampaignProfile
    rules: Rules = RULES


def method_statistics(results) -> dict:
    """claim -> method -> falsification rate over the K seeds, median sims to falsify, sims spent."""
    out: dict = {}
    budget = {}
    for r in results:
        out.setdefault(r.claim_id, {}).setdefault(r.method, []).append(r.outcome)
        budget[r.claim_id] = r.budget
    stats = {}
    for cid, by_m in out.items():
        stats[cid] = {}
        for meth, outs in by_m.items():
            hits = [o.sims_to_falsify for o in outs if o.falsified]
            stats[cid][meth] = {"K": len(outs), "falsified": len(hits), "rate": len(hits) / len(outs),
                                "median_sims_to_falsify": statistics.median(hits) if hits else None,
                                "sims_to_falsify": [o.sims_to_falsify for o in outs], "budget": budget[cid],
                                "sims": sum(o.n_sims for o in outs), "invalid": sum(o.n_invalid for o in outs),
                                "confirm_sims": sum(o.n_confirm_sims for o in outs),
                                "slow_candidates": sum(o.n_slow for o in outs),
                                "best_robustness": min(o.best_robustness for o in outs)}
    return stats


def run_campaign(claim_ids=None, *, profile: RunProfile, seed: int | None = None, budget: int | None = None,
                 reps: int | None = None, methods: tuple | None = None, scheduler: str | None = None,
                 serial: bool = False, out_dir=None, progress: bool = True, rules: Rules = RULES,
                 options: SearchOptions = OPTIONS) -> CampaignResult:
    """Plan, run (serially or on Dask), then verify and save one witness per falsified claim.

    ``profile`` is the :class:`~proofs_numeric.core.profiles.RunProfile` object: its campaign part, ``rules``
    and ``options`` travel inside every task to the process that runs it (``budget``, ``reps``, ``methods``
    override the profile's, as the command line's flags do)."""
    if not isinstance(profile, RunProfile):
        raise InvalidArgument(f"run_campaign: profile is a RunProfile (decode a name with profile_named), "
                              f"not {type(profile).__name__}")
    name, prof = profile.name, profile.campaigns
    claim_ids = list(claim_ids or SEARCHABLE)
    for c in claim_ids:
        claim_named(c).space(prof)  # unknown claim or one without a search: InvalidArgument
    seed = prof.seed if seed is None else int(seed)
    tasks = plan(claim_ids, prof, seed, budget, reps, methods, rules=rules, options=options)

    def body(client):
        # a search's cost grows with its budget (the convergence claims' 40 simulations, each with a confirmation
        # on a longer horizon, against 16): those go first
        results = execute(run_task, tasks, client=client, progress=progress, desc="searches",
                          weights=[t.budget for t in tasks])
        jobs = []
        for cid in claim_ids:
            first = next((r for r in results if r.claim_id == cid and r.outcome.falsified), None)
            if first is not None:
                jobs.append(WitnessJob(cid, name, first.outcome.witness_u, first.task_id, first.method, first.rep,
                                       first.spawn_key, seed, prof.shrink_sims, prof, rules))
        recs = execute(verify_witness, jobs, client=client, progress=progress, desc="witnesses")
        return results, recs

    if serial:
        results, recs = body(None)
    else:
        with dask_client(scheduler) as client:
            results, recs = body(client)
    witnesses = {r.claim_id: r for r in recs}
    paths = {}
    if out_dir is not None:
        paths = {cid: save_witness(rec, out_dir) for cid, rec in witnesses.items() if rec.status == "verified"}
    stats = method_statistics(results)
    res = CampaignResult(name, seed, tuple(results), witnesses, paths, stats, prof, rules)
    if out_dir is not None:
        write_json(Path(out_dir) / f"campaign_{name}.json", campaign_summary(res))
    return res


def campaign_summary(res: CampaignResult) -> dict:
    return {"profile": res.profile, "seed": res.seed, "statistics": res.stats,
            "witnesses": {c: witness_dict(w) | res.paths.get(c, {}) for c, w in res.witnesses.items()},
            "verdicts": [v.to_dict() for v in verdicts_of(res)]}


def verdicts_of(res: CampaignResult) -> list[Verdict]:
    """One verdict per claim of the campaign (judged by the campaign's rules)."""
    rules = res.rules
    by_claim: dict = {}
    for r in res.results:
        by_claim.setdefault(r.claim_id, []).append(r)
    out = []
    for cid, rs in by_claim.items():
        claim = claim_named(cid)
        space = claim.space(res.campaigns)
        base = space.base_scenario()
        n_sims = sum(r.outcome.n_sims for r in rs)
        tols = {"rtol": base.rtol, "atol": base.atol, "tight_factor": rules.replay.tight_factor,
                "conv_tol": rules.convergence.conv_tol,
                "t_end": base.t_end, "confirm_factor": rules.replay.confirm_factor,
                "settle_band_times_dnom2": rules.settling.band_dnom2, **_drift_tols(rules),
                "collision_mu": base.collision_mu, "join_margin": base.join_margin}
        methods = sorted({r.method for r in rs})
        method = (f"falsification search ({', '.join(methods)}) over {len(rs)} runs, simulation (CVODES), "
                  "Dask")
        details = {"statistics": res.stats.get(cid, {}), "seed": res.seed, "profile": res.profile}
        params = {"profile": res.profile, "budget_per_run": rs[0].budget if rs else 0}
        w = res.witnesses.get(cid)
        n_slow = sum(r.outcome.n_slow for r in rs)
        if w is not None and w.status == "verified":
            witness = {"scenario_toml": w.scenario_toml, "robustness": w.robustness,
                       "robustness_tight": w.robustness_tight, "check": w.check, "values": w.values,
                       "confirmation": w.confirmation, "shrink_log": list(w.shrink_log),
                       "seeds": witness_dict(w)["seeds"], **res.paths.get(cid, {})}
            witness.setdefault("rerun", "flexflock simulate FILE.toml -o OUT.npz (write the TOML to FILE.toml)")
            ev = Evidence(method, f"counterexample (robustness {w.robustness:.4g}, tight {w.robustness_tight:.4g}, "
                                  f"N = {len(w.scenario['initial']['x'])}): "
                                  f"{w.check}"[:400],
                          samples=n_sims, domain=space.domain(), tolerances=tols, witness=witness, details=details)
            out.append(Verdict(cid, params, Kind.FALSIFIED, ev, CHECKER))
            continue
        if w is not None:
            reason = "a violation was found but did not reproduce at tight tolerances"
        elif n_slow:
            reason = (f"slow, not shown non-convergent: {n_slow} finite-horizon violation(s) converging or "
                      f"drifting on the {rules.replay.confirm_factor:g}x horizon")
        else:
            reason = ""
        if reason:
            ev = Evidence(method, reason, samples=n_sims, domain=space.domain(), tolerances=tols, reason=reason,
                          details=details)
            out.append(Verdict(cid, params, Kind.INCONCLUSIVE, ev, CHECKER))
            continue
        best = min(r.outcome.best_robustness for r in rs)
        ev = Evidence(method, f"no violation in {n_sims} simulations (lowest robustness {best:.4g})",
                      samples=n_sims, domain=space.domain(), tolerances=tols, details=details)
        out.append(Verdict(cid, params, Kind.SUPPORTED, ev, CHECKER))
    return out


def _drift_tols(rules: Rules) -> dict:
    d = rules.drift
    return {"drift_fraction": d.fraction, "drift_agree": d.agree, "decay_tol": d.decay_tol}


def campaign_verdicts(profile: RunProfile, *, scheduler: str | None = None, out_dir=None) -> list[Verdict]:
    """Run every claim's campaign of ``profile`` (on Dask) and return one verdict per claim."""
    res = run_campaign(profile=profile, scheduler=scheduler, out_dir=out_dir, progress=True)
    return verdicts_of(res)
