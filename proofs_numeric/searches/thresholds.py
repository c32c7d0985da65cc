"""lambda_c of a repaired claim by bisection on lambda, each side decided by a stated rule.

lambda_c = inf { lambda : no start converges to a trapping state } (some runs fail, i.e. e does not -> 0,
for lambda below it). The search keeps a bracket [lo, hi]:

* **lo** starts at lambda*_N, the closed-form feasibility threshold (below it and at it no configuration with
  e = 0 exists: every start fails; :mod:`proofs_numeric.equilibria.feasibility`); it moves up only to a lambda with a
  **witness**: a start whose screening run (batched, horizon T) is not converged, whose continuation to
  10 T passes the trap rule (:mod:`.trapped_runs`, the rule :class:`proofs_numeric.core.rules.TrapRule`), and whose replay by the reference simulator at 100x tighter
  tolerances on [0, 30 T] passes it again, as does a replay on [0, 300 T] (``confirm_factor``: metastable states
  sat near max|e| = 0.009 past 30 T and converged by 116 T). The candidates of a lambda are the latest trapped
  points of lower lambda (``n_carried``), then its screen's trapped starts, then its undecided ones.
* the search gallops up from lambda* (steps doubling while each lambda has a witness, each step's trapped
  starts seeding the targeted search of the next) and bisects from the first lambda without one;
* **hi** starts at ``lam_hi`` (which must itself be decided "no hit", else the result is INCONCLUSIVE); it
  moves down to a lambda where ``n_uniform`` independent uniform starts (the claim's sampling distribution)
  plus the targeted search (:mod:`.targeted`, seeded with the trapped starts of lower lambda) gave no witness
  and at most ``max_undecided`` of the starts are *undecided* (neither converged nor trapped by 30 T); a lambda
  with more undecided starts moves neither end ("floor": the search goes on above it). Failure probabilities are
  bounded by the one-sided Clopper-Pearson bound at ``confidence`` with the undecided starts counted as
  failures: 1 - 0.05^(1/n) ~ 3/n at 95 % when none is undecided.

Bisection assumes the failure set shrinks as lambda grows (stated in every result's ``rule``). The reported
bound does not: it comes from a final sample of ``n_above`` starts, each with lambda uniform in [hi, lam_hi] and a
uniform initial state (a witness there makes the result inconclusive, with lo moved to it). A statement
"convergence for lambda >= hi" is therefore SUPPORTED with that bound, never PROVED.

The method lives in small modules, re-exported here: :mod:`.threshold_rule` (:class:`DecisionRule` and its
text), :mod:`.threshold_outcome` (:class:`Decision`, :class:`Threshold`, :func:`failure_bound`),
:mod:`.threshold_decide` (one lambda, :func:`decide`), :mod:`.threshold_decider` (the witness decider),
:mod:`.threshold_seeded` (the class-seeded search and :func:`recheck_clear_end`), :mod:`.threshold_ends` (the
end-state wiring, :func:`end_states_of`) and :mod:`.threshold_bisection` (:func:`bisect_threshold`).
"""
from __future__ import annotations

from proofs_numeric.searches.threshold_bisection import bisect_threshold, verify_above
from proofs_numeric.searches.threshold_decide import decide
from proofs_numeric.searches.threshold_ends import end_states_of
from proofs_numeric.searches.threshold_outcome import Decision, Threshold, failure_bound
from proofs_numeric.searches.threshold_rule import DecisionRule
from proofs_numeric.searches.threshold_seeded import recheck_clear_end, seeded_near_classes

__all__ = ["Decision", "DecisionRule", "Threshold", "bisect_threshold", "decide", "end_states_of", "failure_bound",
           "recheck_clear_end", "seeded_near_classes", "verify_above"]
