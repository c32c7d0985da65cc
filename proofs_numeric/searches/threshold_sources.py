"""Where a ledger's thresholds come from, for a profile whose thresholds take an hour (the full one): the cases
a committed run of the same code and profile finished (``docs/results/thresholds_PROFILE*.json``, written by
``flexflock thresholds``) are taken from it, the others are computed in this run (on Dask, one task per case,
:mod:`.threshold_run`). Every entry says which (``"provenance"``), and the ledger's ``"thresholds_sources"``
lists every saved run looked at, with the reason it was used or refused: a saved run of other code (another
code hash, :mod:`.threshold_provenance`), another profile or other settings is refused, never merged as if it
were current.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from flexflock_base.errors import InvalidArgument
from proofs_numeric.core.profiles import RunProfile
from proofs_numeric.searches.section import ThresholdProfile
from proofs_numeric.searches.threshold_provenance import assess_saved_run, thresholds_code_hash
from proofs_numeric.searches.threshold_run import THEOREMS, plan_thresholds, run_thresholds

__all__ = ["CLAIM_OF", "RESULTS_DIR", "ThresholdSources", "saved_runs", "sourced_thresholds"]

RESULTS_DIR = Path(__file__).resolve().parents[2] / "docs" / "results"
#: theorem of a task -> the repaired claim its entries carry
CLAIM_OF = {1: "repair_thm1_feasible", 2: "repair_thm2_rational_feasible"}


@dataclass(frozen=True)
class ThresholdSources:
    """The thresholds of one profile and where each came from.

    ``entries``: the ledger's ``"thresholds"`` (each with ``"provenance"``); ``sources``: one object per saved
    run looked at (:meth:`.threshold_provenance.SavedRun.provenance` plus ``used_cases``)."""

    entries: list
    sources: list


def saved_runs(profile: str, folder: Path = RESULTS_DIR) -> list[Path]:
    """The saved runs of ``profile`` in ``folder``: ``thresholds_PROFILE.json`` and ``thresholds_PROFILE_*.json``."""
    return sorted({*folder.glob(f"thresholds_{profile}.json"), *folder.glob(f"thresholds_{profile}_*.json")})


def _read(path: Path) -> dict | None:
    try:
        obj = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return obj if isinstance(obj, dict) and isinstance(obj.get("thresholds"), list) else None


def _key(claim, n, field) -> tuple:
    return (claim, n, field)


def _settings(tp: ThresholdProfile) -> dict:
    return json.loads(json.dumps(tp.to_dict(), default=str))  # tuples -> lists, as the saved file has them


def sourced_thresholds(prof: RunProfile, tp: ThresholdProfile, *, theorems=THEOREMS, files=None,
                       scheduler: str | None = None, n_workers: int = 2, compute: bool = True,
                       run=run_thresholds) -> ThresholdSources:
    """The thresholds of ``tp`` (the cases of ``theorems``) under ``prof``: from the current saved runs among
    ``files`` (default :func:`saved_runs` of ``prof.name``) where one finished the case, else computed by
    ``run`` (``compute`` False: left out, the section says so). ``run(tasks, scheduler=, n_workers=,
    progress=)`` is :func:`.threshold_run.run_thresholds` (a test passes a cheaper one)."""
    if not isinstance(prof, RunProfile) or not isinstance(tp, ThresholdProfile):
        raise InvalidArgument("sourced_thresholds: a RunProfile and a ThresholdProfile")
    files = saved_runs(prof.name) if files is None else [Path(f) for f in files]
    tasks = plan_thresholds(prof, tp, theorems=tuple(t for t in THEOREMS if t in theorems and
                                                     (t == 1 or tp.switching is not None)))
    wanted = {_key(CLAIM_OF[t.theorem], t.n, t.field): t for t in tasks}
    found: dict = {}
    sources = []
    for path in files:
        obj = _read(Path(path))
        if obj is None:
            sources.append({"source": str(path), "status": "unreadable", "reason": "not a thresholds run file",
                            "used_cases": []})
            continue
        saved = assess_saved_run(obj, path=_shown(Path(path)), profile=prof.name, settings=_settings(tp))
        used = []
        if saved.current:
            for e in obj["thresholds"]:
                k = _key(e.get("claim"), e.get("n"), e.get("field")) if isinstance(e, dict) else None
                if k in wanted and k not in found:
                    found[k] = {**e, "provenance": {"source": "saved run", "path": saved.path, "commit": saved.commit,
                                                    "code_hash": saved.code_hash, "status": "current"}}
                    used.append([k[0], k[1], k[2]])
        sources.append({**saved.provenance(), "used_cases": used})
    todo = [t for k, t in wanted.items() if k not in found]
    computed: dict = {}
    if todo and compute:
        for t, e in zip(todo, run(todo, scheduler=scheduler, n_workers=n_workers, progress=False)):
            computed[_key(CLAIM_OF[t.theorem], t.n, t.field)] = {
                **e, "provenance": {"source": "computed in this run", "code_hash": thresholds_code_hash()}}
    if todo and not compute:
        sources.append({"source": "not computed", "status": "missing", "reason": "no current saved run has these "
                        "cases and computing was switched off", "used_cases": [[CLAIM_OF[t.theorem], t.n, t.field]
                                                                               for t in todo]})
    entries = [found.get(k) or computed.get(k) for k in wanted]
    return ThresholdSources([e for e in entries if e is not None], sources)


def _shown(path: Path) -> str:
    """``path`` relative to the repository when inside it (the ledger does not name the checkout)."""
    try:
        return str(path.resolve().relative_to(RESULTS_DIR.parents[1]))
    except ValueError:
        return str(path)
