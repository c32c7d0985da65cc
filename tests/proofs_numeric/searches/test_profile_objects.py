"""Profiles travel as objects (issue 23 item 4): a customised profile reaches the campaign's workers unchanged.

The customised profile keeps the registered profile's name ("quick"), so any name lookup downstream would
silently bring back the registered budgets, reps, methods and horizons; the tests observe what the workers
ran (simulations per run, replicates, methods), serially (the function the workers run, on the same task
objects), after the pickle round trip Dask ships a task with, and on a Dask cluster.
"""
import pickle
from dataclasses import replace

import pytest

from flexflock_base.errors import InvalidArgument
from proofs_numeric.checkers import RunContext
from proofs_numeric.core.profiles import PROFILES, Horizon, profile_named
from proofs_numeric.core.rules import RULES, ReplayRule
from proofs_numeric.core.searchers import OPTIONS
from proofs_numeric.model.claims import claim_named
from proofs_numeric.searches.campaign import plan, run_campaign, run_task, verdicts_of
from proofs_numeric.searches.section import THRESHOLD_PROFILES

QUICK = PROFILES["quick"]
CLAIM = "lemma1_collision"       # radius family; holds, so a search spends its whole budget
BUDGET = 3                       # the registered quick profile: 16 per radius-family run
SHORT = Horizon(4.0, 9)          # the registered quick profile: Horizon(20.0, 41)
CUSTOM = replace(QUICK, campaigns=replace(QUICK.campaigns, budgets=(("static", 2), ("radius", BUDGET), ("compare", 2)),
                                          reps=1, methods=("random",), horizons=(("static", SHORT), ("radius", SHORT),
                                                                                 ("compare", SHORT))))


def _assert_ran_custom(res):
    assert [r.method for r in res.results] == ["random"]          # registered quick: nelder-mead and random
    assert [r.rep for r in res.results] == [0]                     # registered quick: K = 3
    (r,) = res.results
    assert not r.outcome.falsified
    assert r.budget == BUDGET and r.outcome.n_sims == BUDGET       # counted by the search, in the worker
    assert res.stats[CLAIM]["random"]["sims"] == BUDGET
    assert res.campaigns == CUSTOM.campaigns


def test_a_customised_profile_reaches_the_task_function_unchanged():
    res = run_campaign([CLAIM], profile=CUSTOM, seed=5, serial=True, progress=False)
    _assert_ran_custom(res)
    assert res.profile == "quick"
    (ev,) = [v.evidence for v in verdicts_of(res)]
    assert ev.samples == BUDGET and ev.tolerances["t_end"] == SHORT.t_end


def test_tasks_carry_the_profile_rules_and_options_through_pickle():
    """What Dask ships: the task after a pickle round trip holds the customised objects, and the search
    space the worker builds from it has the customised horizon."""
    rules = replace(RULES, replay=ReplayRule(tight_factor=50.0))
    options = replace(OPTIONS, design_fraction=0.5)
    (task,) = plan([CLAIM], CUSTOM.campaigns, 5, rules=rules, options=options)
    shipped = pickle.loads(pickle.dumps(task))
    assert shipped.campaigns == CUSTOM.campaigns and shipped.budget == BUDGET
    assert shipped.rules == rules and shipped.options == options
    assert claim_named(CLAIM).space(shipped.campaigns).base_scenario().t_end == SHORT.t_end
    out = run_task(shipped)
    assert out.outcome.n_sims == BUDGET


def test_a_customised_profile_reaches_dask_workers():
    pytest.importorskip("dask.distributed")
    res = run_campaign([CLAIM], profile=CUSTOM, seed=5, serial=False, progress=False)
    _assert_ran_custom(res)


def test_names_are_decoded_only_at_the_boundary():
    with pytest.raises(InvalidArgument, match="RunProfile"):
        run_campaign([CLAIM], profile="quick", serial=True, progress=False)
    with pytest.raises(InvalidArgument, match="CampaignProfile"):
        claim_named(CLAIM).space("quick")
    with pytest.raises(InvalidArgument, match="RunProfile"):
        RunContext("quick")
    with pytest.raises(InvalidArgument, match="unknown profile"):
        profile_named("bogus")
    ctx = RunContext.named("full", seed=1)
    assert ctx.profile is PROFILES["full"] and ctx.thresholds is THRESHOLD_PROFILES["full"]
