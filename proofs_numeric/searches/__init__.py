"""Searches: the falsification campaigns and their Dask tasks (:mod:`.campaign`, :mod:`.campaign_tasks`), the
re-checks and shrinking of their witnesses (:mod:`.witness_check`, :mod:`.shrink`), the thresholds lambda_c of
the repaired claims by bisection on lambda (:mod:`.thresholds` and the ``threshold_*`` modules; the ledger's
section in :mod:`.section`, the switching runs' in ``switching_*``), the runs they rest on (:mod:`.batch`:
many initial states on one compiled closed loop; :mod:`.trapped_runs`, :mod:`.undecided`,
:mod:`.class_confirm`: what a run that neither converges nor fails is), and the searches that aim at failures
(:mod:`.targeted` cross-entropy, :mod:`.class_seeded`, :mod:`.splitting`). docs/architecture.md, "Where a new
thing goes", says what each module holds."""
