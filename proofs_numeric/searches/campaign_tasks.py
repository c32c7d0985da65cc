"""The tasks of a falsification campaign and one search run (a pure function of its task).

A campaign is a list of :class:`SearchTask` (claim x method x replicate). Task k gets its own seed, the
k-th child of ``numpy.random.SeedSequence(seed).spawn``, so a task's result depends only on the campaign
seed and its position: serial runs and cluster runs give the same results. A task carries the objects its
search uses (the campaign profile, the rules, the search options), never a name to look up again: what the
caller passed is what the worker runs.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flexflock_base.errors import InvalidArgument
from flexflock_ref import Scenario
from proofs_numeric.core.profiles import CampaignProfile
from proofs_numeric.core.rules import RULES, Rules
from proofs_numeric.core.search_space import Invalid, SearchSpace
from proofs_numeric.core.searchers import OPTIONS, SearchOptions, SearchOutcome, run_search
from proofs_numeric.measures.robustness import confirm_dichotomy, confirm_nonconvergence, run_claim
from proofs_numeric.model.claims import Claim, claim_named

__all__ = ["SearchTask", "TaskResult", "plan", "run_task", "search_objective", "violation_confirmed"]


@dataclass(frozen=True)
class SearchTask:
    """One search run: claim x method x replicate, with everything the worker needs (it pickles)."""

    task_id: int
    claim_id: str
    method: str
    rep: int
    budget: int                  #: simulations of this run
    campaigns: CampaignProfile   #: the run profile's campaign part (the search space's horizon)
    seed: np.random.SeedSequence
    campaign_seed: int
    rules: Rules = RULES
    options: SearchOptions = OPTIONS


@dataclass(frozen=True)
class TaskResult:
    task_id: int
    claim_id: str
    method: str
    rep: int
    spawn_key: tuple
    outcome: SearchOutcome
    budget: int = 0


def plan(claim_ids, prof: CampaignProfile, seed: int, budget: int | None = None, reps: int | None = None,
         methods: tuple | None = None, *, rules: Rules = RULES, options: SearchOptions = OPTIONS) -> list[SearchTask]:
    """The tasks of a campaign under ``prof`` (a run profile's ``campaigns``), in task-id order (claims x
    methods x replicates)."""
    if not isinstance(prof, CampaignProfile):
        raise InvalidArgument(f"plan: the profile is a CampaignProfile, not {type(prof).__name__}")
    # an explicit ``reps`` / ``methods`` is taken as given; otherwise a claim's min_reps raises the profile's K
    # where the profile runs the power study, and its extra_methods join the profile's methods (later claims
    # only: earlier task ids do not move)
    def methods_of(c):
        return methods or tuple(dict.fromkeys(prof.methods + claim_named(c).search.extra_methods))

    def reps_of(c):
        return reps or max(prof.reps, claim_named(c).search.min_reps if prof.power_study else 0)

    combos = [(c, m, k) for c in claim_ids for m in methods_of(c) for k in range(reps_of(c))]
    children = np.random.SeedSequence(seed).spawn(len(combos))
    return [SearchTask(i, c, m, k, int(budget or prof.budget(claim_named(c).search.profile_family)), prof,
                       children[i], int(seed), rules, options)
            for i, (c, m, k) in enumerate(combos)]


def violation_confirmed(claim: Claim, sc: Scenario, *, tight: bool = False,
                        rules: Rules = RULES) -> tuple[bool, dict, int]:
    """Is a finite-horizon violation of ``claim`` at ``sc`` real? Returns (ok, details, simulations used)."""
    if claim.kind == "convergence":
        conf = confirm_nonconvergence(sc, tight=tight, rules=rules)
        return conf["status"] == "non_convergent", conf, 1
    if claim.kind == "dichotomy":   # an edge approaching neither target on [T, 3T]
        conf = confirm_dichotomy(sc, tight=tight, rules=rules)
        return conf["status"] == "non_convergent", conf, 1
    if claim.kind == "comparison":
        m = run_claim(claim, sc, tight=tight, horizon=rules.replay.compare_factor, rules=rules)
        return m.violated, {"horizon_2x": m.values, "robustness_2x": m.robustness}, 1
    return True, {}, 0


def search_objective(claim: Claim, space: SearchSpace, rules: Rules = RULES):
    """(measure, accept) callables of :func:`proofs_numeric.core.searchers.run_search` for ``claim`` on ``space``."""
    def measure(u):
        sc = space.decode(u)
        if isinstance(sc, Invalid):
            return None, False, False
        m = run_claim(claim, sc, rules=rules)
        return m.search_value, m.violated, m.status == "failed"

    def accept(u):
        ok, _d, n = violation_confirmed(claim, space.decode(u), rules=rules)
        return ok, n
    return measure, accept


def run_task(task: SearchTask) -> TaskResult:
    """Run one search (pure function of the task: same task, same result, in any process)."""
    claim = claim_named(task.claim_id)
    space = claim.space(task.campaigns)
    measure, accept = search_objective(claim, space, task.rules)
    rng = np.random.default_rng(task.seed)
    out = run_search(task.method, measure, accept, space.dim, task.budget, rng, task.options)
    return TaskResult(task.task_id, task.claim_id, task.method, task.rep, tuple(task.seed.spawn_key), out, task.budget)
