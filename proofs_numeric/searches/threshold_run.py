"""The thresholds section on its own: every (N, field) case of a profile as one task, in-process or on Dask.

The ledger computes the quick profile's thresholds in-process during the campaigns' wait
(:func:`.section.threshold_section`); the full profile (K_4 ... K_8, both fields, 0.5 %) is an hour of work, run
by ``flexflock thresholds --profile full`` as one Dask task per case (:func:`run_thresholds`). Each case's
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

__all__ = ["ThresholdTask", "into_ledger", "plan_thresholds", "run_threshold_task", "run_thresholds"]

FIELDS = ("quadratic", "cubic")


@dataclass(frozen=True)
class ThresholdTask:
    """One case of a profile's thresholds, as a worker receives it: the run profile and the thresholds
    profile as objects (they pickle), so a customised profile's budgets reach the worker unchanged.

    ``seed``: the base seed of ``thresholds`` (None: its own); the case's seed is derived from it and
    (N, field) as in the ledger."""

    profile: RunProfile
    thresholds: ThresholdProfile
    n: int
    field: str
    seed: int | None = None


def plan_thresholds(prof: RunProfile, tp: ThresholdProfile, cases=None,
                    seed: int | None = None) -> list[ThresholdTask]:
    """The tasks of ``tp``'s thresholds under ``prof``: ``cases`` ((N, field), ...) or ``tp``'s, in that order."""
    if not isinstance(prof, RunProfile) or not isinstance(tp, ThresholdProfile):
        raise InvalidArgument("plan_thresholds: a RunProfile and a ThresholdProfile (decode a name with "
                              "profile_named and THRESHOLD_PROFILES at the command line)")
    cases = tuple(tp.cases if cases is None else cases)
    for n, f in cases:
        if f not in FIELDS or not (isinstance(n, int) and 3 <= n <= 12):
            raise InvalidArgument(f"threshold case ({n!r}, {f!r}): N in 3..12 and a field in {FIELDS}")
    return [ThresholdTask(prof, tp, int(n), f, seed) for n, f in cases]


def run_threshold_task(task: ThresholdTask) -> dict:
    """The ledger entry of one case (pure: its seed is the task's)."""
    prof, tp = task.profile, task.thresholds
    if task.seed is not None:
        tp = replace(tp, seed=int(task.seed))
    return {**threshold_entry(task.n, task.field, tp, tp.screening_horizon(prof)), "profile": prof.name}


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
