"""Falsification campaigns: optimiser vs uniform random search per claim, on Dask, with replayable witnesses.

A campaign is a list of :class:`SearchTask` (claim x method x replicate). Task k gets its own seed, the
k-th child of ``numpy.random.SeedSequence(seed).spawn``, so a task's result depends only on the campaign
seed and its position: serial runs and cluster runs give the same results, which are collected in task
order (never completion order). Tasks run on a Dask ``LocalCluster`` (2 worker processes, loopback) by
default, on an existing cluster with ``scheduler``, or in-process with ``serial``.

Per claim, the first accepted violation (lowest task id) becomes the witness: it is shrunk (fewer agents,
then rounded numbers, each step kept only while the claim still fails and the hypotheses still hold),
replayed at tolerances ``tight_factor`` x tighter (and, for convergence claims, confirmed non-convergent on
the longer horizon at those tolerances), and saved as a scenario TOML beside a JSON record.

Verdicts: FALSIFIED only with a re-verified witness; INCONCLUSIVE when the only violations were "slow"
finite-horizon candidates or did not reproduce at tight tolerances; SUPPORTED otherwise (no violation in
the stated number of simulations -- sampling never proves anything).
"""
from __future__ import annotations

import logging
import math
import statistics
import sys
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from flexflock_base.atomic import write_json, write_text
from flexflock_base.errors import InvalidArgument
from flexflock_ref import Scenario, scenario_to_toml

from .robustness import CLAIMS, TOL, Claim, ClaimTolerances, confirm_nonconvergence, run_claim, standard_of
from .search_space import Invalid, SearchSpace
from .searchers import OPTIONS, SearchOutcome, run_search
from .verdict import Evidence, Kind, Verdict

CHECKER = "proofs_numeric.campaign"


@dataclass(frozen=True)
class Profile:
    """Campaign size: simulations per search run by space family (static runs cost ~0.03 s, radius-graph
    runs with located switches ~0.3 s), replicates (seeds) K, methods, shrink budget."""

    budgets: tuple      # ((space family, simulations per run), ...)
    reps: int
    methods: tuple = ("nelder-mead", "random")
    shrink_sims: int = 12
    seed: int = 20240601

    def budget(self, claim: Claim) -> int:
        return dict(self.budgets)[claim.space_family]


PROFILES = {"quick": Profile((("static", 40), ("radius", 16), ("compare", 16)), reps=3, shrink_sims=8),
            "full": Profile((("static", 300), ("radius", 120), ("compare", 150)), reps=10, shrink_sims=40)}


@dataclass(frozen=True)
class SearchTask:
    task_id: int
    claim_id: str
    method: str
    rep: int
    budget: int
    profile: str
    seed: np.random.SeedSequence
    campaign_seed: int


@dataclass(frozen=True)
class TaskResult:
    task_id: int
    claim_id: str
    method: str
    rep: int
    spawn_key: tuple
    outcome: SearchOutcome
    budget: int = 0


def plan(claim_ids, profile: str, seed: int, budget: int | None = None, reps: int | None = None,
         methods: tuple | None = None) -> list[SearchTask]:
    """The tasks of a campaign, in task-id order (claims x methods x replicates)."""
    prof = _profile(profile)
    methods = methods or prof.methods
    combos = [(c, m, k) for c in claim_ids for m in methods for k in range(reps or prof.reps)]
    children = np.random.SeedSequence(seed).spawn(len(combos))
    return [SearchTask(i, c, m, k, int(budget or prof.budget(_claim(c))), profile, children[i], int(seed))
            for i, (c, m, k) in enumerate(combos)]


def _profile(name: str) -> Profile:
    if name not in PROFILES:
        raise InvalidArgument(f"unknown profile {name!r} (known: {', '.join(PROFILES)})")
    return PROFILES[name]


def _claim(cid: str) -> Claim:
    if cid not in CLAIMS:
        raise InvalidArgument(f"unknown claim {cid!r} (known: {', '.join(CLAIMS)})")
    return CLAIMS[cid]


# ---- one search run (a Dask task) -----------------------------------------------------------------------------

def violation_confirmed(claim: Claim, sc: Scenario, *, tight: bool = False,
                        tol: ClaimTolerances = TOL) -> tuple[bool, dict, int]:
    """Is a finite-horizon violation of ``claim`` at ``sc`` real? Returns (ok, details, simulations used)."""
    if claim.kind == "convergence":
        conf = confirm_nonconvergence(sc, tight=tight, tol=tol)
        return conf["status"] == "non_convergent", conf, 1
    if claim.kind == "comparison":
        m = run_claim(claim, sc, tight=tight, horizon=2.0, tol=tol)
        return m.violated, {"horizon_2x": m.values, "robustness_2x": m.robustness}, 1
    return True, {}, 0


def search_objective(claim: Claim, space: SearchSpace, tol: ClaimTolerances = TOL):
    """(measure, accept) callables of :func:`proofs_numeric.searchers.run_search` for ``claim`` on ``space``."""
    def measure(u):
        sc = space.decode(u)
        if isinstance(sc, Invalid):
            return None, False, False
        m = run_claim(claim, sc, tol=tol)
        return m.search_value, m.violated, m.status == "failed"

    def accept(u):
        ok, _d, n = violation_confirmed(claim, space.decode(u), tol=tol)
        return ok, n
    return measure, accept


def run_task(task: SearchTask) -> TaskResult:
    """Run one search (pure function of the task: same task, same result, in any process)."""
    claim = _claim(task.claim_id)
    space = claim.space(task.profile)
    measure, accept = search_objective(claim, space)
    rng = np.random.default_rng(task.seed)
    out = run_search(task.method, measure, accept, space.dim, task.budget, rng, OPTIONS)
    return TaskResult(task.task_id, task.claim_id, task.method, task.rep, tuple(task.seed.spawn_key), out, task.budget)


# ---- execution ------------------------------------------------------------------------------------------------

@contextmanager
def dask_client(scheduler: str | None = None, n_workers: int = 2):
    """A ``dask.distributed.Client``: to ``scheduler`` if given, else a LocalCluster of ``n_workers``
    single-threaded processes on loopback (closed on exit)."""
    from dask.distributed import Client, LocalCluster
    if scheduler:
        with Client(scheduler) as client:
            yield client
        return
    with LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None, silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
        yield client


def _bar(total: int, desc: str, progress: bool):
    if progress and sys.stderr.isatty():
        from tqdm import tqdm
        return tqdm(total=total, desc=desc, file=sys.stderr, leave=False)
    return None


def execute(fn, items: list, *, client=None, progress: bool = True, desc: str = "tasks") -> list:
    """``[fn(item) for item in items]``, in-process (client None) or on ``client``; result order = item order."""
    bar = _bar(len(items), desc, progress)
    try:
        if client is None:
            out = []
            for it in items:
                out.append(fn(it))
                if bar:
                    bar.update(1)
            return out
        from dask.distributed import as_completed
        futures = client.map(fn, items, pure=False)
        for _f in as_completed(futures):
            if bar:
                bar.update(1)
        return client.gather(futures)
    finally:
        if bar:
            bar.close()


# ---- witnesses: shrink, tight replay, save -------------------------------------------------------------------

@dataclass(frozen=True)
class WitnessJob:
    claim_id: str
    profile: str
    u: list
    task_id: int
    method: str
    rep: int
    spawn_key: tuple
    campaign_seed: int
    shrink_sims: int


@dataclass(frozen=True)
class WitnessRecord:
    """A checked counterexample (``status`` "verified") or why it is not one."""

    claim_id: str
    status: str                 # "verified" | "not_reproduced"
    robustness: float
    robustness_tight: float | None
    values: dict
    confirmation: dict
    scenario: dict              # Scenario.to_dict() of the saved scenario
    scenario_toml: str
    extra_tomls: dict
    shrink_log: tuple
    job: WitnessJob
    check: str
    n_sims: int


def _arrays_without(sc: Scenario, i: int):
    keep = [k for k in range(sc.n) if k != i]
    return ([sc.x[k] for k in keep], [sc.y[k] for k in keep], [sc.theta[k] for k in keep])


def _fails(claim: Claim, space: SearchSpace, sc, tight: bool = False):
    """(failing?, measurement, confirmation details, sims) at ``sc`` (Invalid -> not failing)."""
    if isinstance(sc, Invalid):
        return False, None, {"invalid": sc.reason}, 0
    m = run_claim(claim, sc, tight=tight)
    if not m.violated:
        return False, m, {}, 1
    ok, det, n = violation_confirmed(claim, sc, tight=tight)
    return ok, m, det, 1 + n


def shrink(claim: Claim, space: SearchSpace, sc: Scenario, max_sims: int) -> tuple[Scenario, list, int]:
    """Fewer agents, then rounder numbers, keeping the claim failing; returns (scenario, log, sims)."""
    log, sims = [], 0
    changed = True
    while changed and sc.n > space.min_n and sims < max_sims:
        changed = False
        for i in range(sc.n):
            if sims >= max_sims:
                break
            x, y, th = _arrays_without(sc, i)
            cand = space.build(sc.field, x, y, th, sc.lam)
            ok, _m, _d, n = _fails(claim, space, cand)
            sims += n
            if ok:
                log.append(f"removed agent {i} (N = {cand.n})")
                sc, changed = cand, True
                break
    for digits in (1, 2, 3):
        if sims >= max_sims:
            break
        lam = round(sc.lam, digits)
        if not (space.lam[0] <= lam <= space.lam[1]):
            lam = math.floor(sc.lam * 10 ** digits) / 10 ** digits
        cand = space.build(sc.field, [round(v, digits) for v in sc.x], [round(v, digits) for v in sc.y],
                           [round(v, digits) for v in sc.theta], lam)
        ok, _m, _d, n = _fails(claim, space, cand)
        sims += n
        if ok:
            log.append(f"rounded to {digits} decimal(s)")
            sc = cand
            break
    return sc, log, sims


def _saved_scenario(claim: Claim, sc: Scenario, tol: ClaimTolerances) -> Scenario:
    """What the witness file holds: tight tolerances; convergence claims on the confirmation horizon."""
    kw = {"rtol": sc.rtol / tol.tight_factor, "atol": sc.atol / tol.tight_factor,
          "name": f"falsify_{claim.id}", "description": f"counterexample to {claim.id}: {claim.statement}"[:300]}
    if claim.kind == "convergence":
        kw.update(t_end=sc.t_end * tol.confirm_factor, samples=round((sc.samples - 1) * tol.confirm_factor) + 1)
    return sc.with_overrides(**kw)


def _check_text(claim: Claim, m, conf: dict, tol: ClaimTolerances) -> str:
    if claim.kind == "convergence":
        return (f"final max|e_ij| = {conf.get('max_abs_e_at_end', float('nan')):.4g} >= conv_tol = {tol.conv_tol} "
                f"at t = {conf.get('horizon')}, not decaying from t = T ({conf.get('max_abs_e_at_T', float('nan')):.4g});"
                f" d of edge {conf.get('worst_edge')} drifts at {conf.get('d_rate_second_half', float('nan')):.4g}"
                f" per unit time (tanh(|e|/2) = {conf.get('tanh_e_over_2_min', float('nan')):.4g}), s = "
                f"{conf.get('s_worst_end', float('nan')):.4g} at its bound")
    if claim.kind == "comparison":
        v = m.values
        return (f"2% settling (|E - E(T)| <= {v['settle_width']:.3g}): standard E_s at t = "
                f"{v['T_settle_standard_E_s']:.3g} before flexible E_asp at t = {v['T_settle_flexible_E_asp']:.3g}"
                " (simulate both files)")
    return f"robustness {m.robustness:.6g} < 0: " + ", ".join(f"{k} = {v}" for k, v in m.values.items())


def _feasibility_bound(sc: Scenario) -> dict:
    """Complete graph: the rigorous lower bound on max|e| of every state (proofs_numeric.feasibility)."""
    from .feasibility import REFERENCES, error_lower_bound
    ref = REFERENCES.get(sc.n)
    if ref is None:
        return {}
    bound = error_lower_bound(ref.ratio, sc.lam, sc.d_nom)
    return {"feasibility_lower_bound_max_abs_e": bound, "lambda_star": 0.5 * math.log(ref.ratio),
            "bound_note": "every state has max|e| >= this (> 0 iff lambda < lambda*): e cannot converge"
            if bound > 0 else "lambda >= lambda*: no rigorous bound, the drift evidence stands alone"}


def verify_witness(job: WitnessJob, tol: ClaimTolerances = TOL) -> WitnessRecord:
    """Shrink a witness, replay it at tight tolerances, and build its record (files written by the caller)."""
    claim = _claim(job.claim_id)
    space = claim.space(job.profile)
    sc0 = space.decode(job.u)
    ok0, _m0, _c, sims = _fails(claim, space, sc0)
    small, log, n_shrink = shrink(claim, space, sc0, job.shrink_sims) if ok0 else (sc0, [], 0)
    sims += n_shrink
    status, chosen, mt, conf = "not_reproduced", small, None, {}
    for cand in ([small, sc0] if small is not sc0 else [sc0]):
        ok, mt, conf, n = _fails(claim, space, cand, tight=True)
        sims += n
        if ok:
            status, chosen = "verified", cand
            break
    m = run_claim(claim, chosen)
    sims += 1
    if claim.kind == "convergence" and chosen.graph == "complete":
        conf = dict(conf, **_feasibility_bound(chosen))
    saved = _saved_scenario(claim, chosen, tol)
    extra = {}
    if claim.kind == "comparison":
        extra["standard"] = scenario_to_toml(standard_of(saved).with_overrides(name=f"falsify_{claim.id}_standard"))
    return WitnessRecord(claim.id, status, m.robustness, None if mt is None else mt.robustness, m.values, conf,
                         saved.to_dict(), scenario_to_toml(saved), extra, tuple(log), job,
                         _check_text(claim, mt or m, conf, tol), sims)


def write_witness(rec: WitnessRecord, out_dir: Path) -> dict:
    """Write the TOML(s) and the JSON record; returns the paths and rerun commands."""
    base = Path(out_dir) / "witnesses"
    toml = base / f"{rec.claim_id}.toml"
    write_text(toml, rec.scenario_toml)
    paths = {"scenario_path": str(toml), "rerun": f"flexflock simulate {toml} -o {base / rec.claim_id}.npz"}
    for name, text in rec.extra_tomls.items():
        p = base / f"{rec.claim_id}_{name}.toml"
        write_text(p, text)
        paths[f"scenario_path_{name}"] = str(p)
        paths["rerun"] += f" && flexflock simulate {p} -o {base / (rec.claim_id + '_' + name)}.npz"
    record = witness_dict(rec) | paths
    js = base / f"{rec.claim_id}.json"
    write_json(js, record)
    paths["json_path"] = str(js)
    return paths


def witness_dict(rec: WitnessRecord) -> dict:
    d = asdict(rec)
    job = d.pop("job")
    d["seeds"] = {"campaign_seed": job["campaign_seed"], "task_id": job["task_id"], "spawn_key": list(job["spawn_key"]),
                  "method": job["method"], "rep": job["rep"], "profile": job["profile"], "unit_point": job["u"]}
    d["claim"] = d.pop("claim_id")
    d["statement"] = CLAIMS[rec.claim_id].statement
    d["shrink_log"] = list(rec.shrink_log)
    return d


# ---- campaign -------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class CampaignResult:
    profile: str
    seed: int
    results: tuple             # TaskResult, in task order
    witnesses: dict            # claim id -> WitnessRecord
    paths: dict                # claim id -> written paths
    stats: dict                # claim id -> method -> statistics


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


def run_campaign(claim_ids=None, *, profile: str = "quick", seed: int | None = None, budget: int | None = None,
                 reps: int | None = None, methods: tuple | None = None, scheduler: str | None = None,
                 serial: bool = False, out_dir=None, progress: bool = True) -> CampaignResult:
    """Plan, run (serially or on Dask), then verify and save one witness per falsified claim."""
    prof = _profile(profile)
    claim_ids = list(claim_ids or CLAIMS)
    for c in claim_ids:
        _claim(c)
    seed = prof.seed if seed is None else int(seed)
    tasks = plan(claim_ids, profile, seed, budget, reps, methods)

    def body(client):
        results = execute(run_task, tasks, client=client, progress=progress, desc="searches")
        jobs = []
        for cid in claim_ids:
            first = next((r for r in results if r.claim_id == cid and r.outcome.falsified), None)
            if first is not None:
                jobs.append(WitnessJob(cid, profile, first.outcome.witness_u, first.task_id, first.method, first.rep,
                                       first.spawn_key, seed, prof.shrink_sims))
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
        paths = {cid: write_witness(rec, out_dir) for cid, rec in witnesses.items() if rec.status == "verified"}
    stats = method_statistics(results)
    res = CampaignResult(profile, seed, tuple(results), witnesses, paths, stats)
    if out_dir is not None:
        write_json(Path(out_dir) / f"campaign_{profile}.json", campaign_summary(res))
    return res


def campaign_summary(res: CampaignResult) -> dict:
    return {"profile": res.profile, "seed": res.seed, "statistics": res.stats,
            "witnesses": {c: witness_dict(w) | res.paths.get(c, {}) for c, w in res.witnesses.items()},
            "verdicts": [v.to_dict() for v in verdicts_of(res)]}


def verdicts_of(res: CampaignResult, tol: ClaimTolerances = TOL) -> list[Verdict]:
    """One verdict per claim of the campaign."""
    by_claim: dict = {}
    for r in res.results:
        by_claim.setdefault(r.claim_id, []).append(r)
    out = []
    for cid, rs in by_claim.items():
        claim = CLAIMS[cid]
        space = claim.space(res.profile)
        base = space.base_scenario()
        n_sims = sum(r.outcome.n_sims for r in rs)
        tols = {"rtol": base.rtol, "atol": base.atol, "tight_factor": tol.tight_factor, "conv_tol": tol.conv_tol,
                "t_end": base.t_end, "confirm_factor": tol.confirm_factor, "settle_band_times_dnom2": tol.settle_band,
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
                      f"drifting on the {tol.confirm_factor:g}x horizon")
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


def campaign_verdicts(profile: str = "quick", *, scheduler: str | None = None, out_dir=None) -> list[Verdict]:
    """Run every claim's campaign of ``profile`` (on Dask) and return one verdict per claim."""
    res = run_campaign(profile=profile, scheduler=scheduler, out_dir=out_dir, progress=True)
    return verdicts_of(res)
