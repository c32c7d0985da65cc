"""The thresholds section on its own: every (theorem, N, field) case of a profile as one task, in-process or on Dask.

The ledger computes the quick profile's thresholds in-process during the campaigns' wait
(:func:`.section.threshold_section`); the full profile (K_4 ... K_8, both fields, 0.5 %) is an hour of work, run
by ``flexflock thresholds --profile full`` as one Dask task per case (:func:`run_thresholds`); Theorem 2's
switching cases (``ThresholdProfile.switching``, :mod:`.switching_section`) are tasks of the same kind
(``theorem=2``). Each case's
entry is handed to ``on_entry`` as soon as it is done, so a run stopped before the end keeps every case it
finished. The entries are those of the ledger's ``"thresholds"`` key (docs/ledger.md), each with its seed and
its wall time; :func:`into_ledger` puts them into a ledger file's ``"thresholds"`` key, in place of the entries
of the same cases.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

from flexflock_base.errors import InvalidArgument
from proofs_numeric.core.execution import dask_client, execute
from proofs_numeric.core.profiles import RunProfile
from proofs_numeric.searches.section import ThresholdProfile, threshold_entry
from proofs_numeric.searches.switching_section import switching_entry

__all__ = ["THEOREMS", "ThresholdTask", "into_ledger", "plan_thresholds", "run_threshold_task", "run_thresholds"]

FIELDS = ("quadratic", "cubic")
#: 1: Theorem 1's repair on K_N (static graph); 2: Theorem 2's rational-barrier repair on the switching radius graph
THEOREMS = (1, 2)


@dataclass(frozen=True)
class ThresholdTask:
    """One case of a profile's thresholds, as a worker receives it: the run profile and the thresholds
    profile as objects (they pickle), so a customised profile's budgets reach the worker unchanged.

    ``seed``: the base seed of ``thresholds`` (None: its own); the case's seed is derived from it and
    (N, field) as in the ledger. ``theorem`` 2 runs ``thresholds.switching``'s rule on the switching graph."""

    profile: RunProfile
    thresholds: ThresholdProfile
    n: int
    field: str
    seed: int | None = None
    theorem: int = 1


def _profile_cases(tp: ThresholdProfile, theorem: int) -> tuple:
    if theorem == 2 and tp.switching is None:
        raise InvalidArgument("plan_thresholds: this thresholds profile has no switching (Theorem 2) cases")
    return tuple(tp.cases if theorem == 1 else tp.switching.cases)


def plan_thresholds(prof: RunProfile, tp: ThresholdProfile, cases=None, seed: int | None = None, *,
                    theorems=(1,)) -> list[ThresholdTask]:
    """The tasks of ``tp``'s thresholds under ``prof``, per theorem of ``theorems`` in that order: ``cases``
    ((N, field), ...) or the profile's cases of that theorem (``tp.cases``, ``tp.switching.cases``)."""
    if not isinstance(prof, RunProfile) or not isinstance(tp, ThresholdProfile):
        raise InvalidArgument("plan_thresholds: a RunProfile and a ThresholdProfile (decode a name with "
                              "profile_named and THRESHOLD_PROFILES at the command line)")
    theorems = tuple(theorems)
    if not theorems or any(t not in THEOREMS for t in theorems) or len(set(theorems)) != len(theorems):
        raise InvalidArgument(f"plan_thresholds: theorems {theorems!r}, distinct ones of {THEOREMS}")
    tasks = []
    for thm in theorems:
        got = _profile_cases(tp, thm) if cases is None else tuple(cases)
        for n, f in got:
            if f not in FIELDS or not (isinstance(n, int) and 3 <= n <= 12):
                raise InvalidArgument(f"threshold case ({n!r}, {f!r}): N in 3..12 and a field in {FIELDS}")
        tasks += [ThresholdTask(prof, tp, int(n), f, seed, thm) for n, f in got]
    return tasks


def _theorem1(task: ThresholdTask, tp: ThresholdProfile) -> dict:
    return threshold_entry(task.n, task.field, tp, tp.screening_horizon(task.profile))


def _theorem2(task: ThresholdTask, tp: ThresholdProfile) -> dict:
    stp = tp.switching if task.seed is None else replace(tp.switching, seed=int(task.seed))
    return switching_entry(task.n, task.field, stp, stp.screening_horizon(task.profile))


_RUNNERS = {1: _theorem1, 2: _theorem2}


def run_threshold_task(task: ThresholdTask) -> dict:
    """The ledger entry of one case (pure: its seed is the task's)."""
    tp = task.thresholds if task.seed is None else replace(task.thresholds, seed=int(task.seed))
    return {**_RUNNERS[task.theorem](task, tp), "profile": task.profile.name}


def run_thresholds(tasks: list[ThresholdTask], *, scheduler: str | None = None, serial: bool = False,
                   n_workers: int = 2, on_entry=None, progress: bool = True) -> list[dict]:
    """Run ``tasks`` (in-process with ``serial``, else on Dask: ``scheduler`` or a LocalCluster of ``n_workers``)
    and return their entries in task order; ``on_entry(index, entry)`` as each finishes. The smaller N go first
    on a cluster (they finish soonest: a run stopped early keeps the most cases)."""
    if serial:
        return execute(run_threshold_task, tasks, progress=progress, desc="thresholds", on_result=on_entry)
    with dask_client(scheduler, n_workers) as client:
        return execute(run_threshold_task, tasks, client=client, progress=progress, desc="thresholds",
                       weights=[-t.n for t in tasks], on_result=on_entry)


def _case(e: dict) -> tuple:
    return tuple(e.get(k) for k in ("claim", "graph", "n", "field", "potential"))


def into_ledger(ledger: dict, entries: list[dict], *, command: str) -> dict:
    """A copy of ``ledger`` whose ``"thresholds"`` have ``entries`` in place of the entries of the same case
    (claim, graph, N, field, potential); entries of other cases (e.g. Theorem 2's switching ones) are kept. The
    manifest says by which command and profile, since the rest of the ledger may come from another profile."""
    manifest = dict(ledger.get("manifest") or {})
    manifest["thresholds_run"] = {"command": command,
                                  "profiles": sorted({e.get("profile", "?") for e in entries}),
                                  "cases": [[e.get("n"), e.get("field")] for e in entries]}
    new = {_case(e) for e in entries}
    kept = [e for e in ledger.get("thresholds") or [] if not (isinstance(e, dict) and _case(e) in new)]
    return {**ledger, "thresholds": list(entries) + kept, "manifest": manifest}
