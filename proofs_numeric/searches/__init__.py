"""Searches that use what they find: thresholds of the repaired claims by bisection on lambda
(:mod:`.thresholds`), batched runs of many initial states on one compiled closed loop (:mod:`.batch`), the
trapped-run decision rule (:mod:`.trapped_runs`) and a cross-entropy search seeded near previous failures
(:mod:`.targeted`)."""
