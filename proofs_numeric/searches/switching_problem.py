"""Theorem 2's repaired claim as a threshold problem: the radius graph with the rational barrier.

:class:`SwitchingProblem` is ``repair_thm2_rational_feasible`` for one (N, field): the radius graph r = 10,
d_nom = 2, rational barrier p = r^2 e^2 / (2 mu (r - mu)), joins at mu = r (1 - join_margin) with d = join_d
(the finite join rule of ``proposal_thm2_finite_join``), d(0) = d_nom, x, y uniform in the campaigns' radius
box, theta uniform in [-pi, pi), **conditioned on G(t0) connected** (the theorem's hypothesis): a start whose
initial graph is not connected is "failed" (rejected, neither a witness nor evidence; the count is recorded).
lambda* is that of the complete graph on N agents (every final graph is a subgraph of K_N). Screening and
continuations are batched (:class:`~.switching_batch.SwitchingBatch`); the decider of a witness is the reference
simulator with its own event location at tight tolerances (:func:`.trapped_runs.confirm_trapped`), as for Theorem 1.
Undecided runs are classified against the trapping classes of their final graph (``end_states``,
:mod:`.switching_end_states`) when the decision rule has an ``undecided`` rule.

The planted switching threshold (lambda_c in closed form) of the tests is ``tests/planted/joining_edge.py``.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property

from proofs_numeric.core.search_space import Variant
from proofs_numeric.model.spaces import radius_rational_space
from proofs_numeric.searches.problems import StaticProblem
from proofs_numeric.searches.switching_batch import SwitchingBatch
from proofs_numeric.searches.switching_end_states import SwitchingEnds, switching_ends
from proofs_numeric.searches.trapped_runs import confirm_trapped_end, confirm_trapped_path

__all__ = ["SwitchingProblem"]

#: the box of an N the campaigns' radius space has no variant for
DEFAULT_BOX = ((-3.0, 3.0), (-3.0, 3.0))


@dataclass(frozen=True)
class SwitchingProblem(StaticProblem):
    """Repaired Theorem 2 (``repair_thm2_rational_feasible``) on N agents (see the module docstring)."""

    claim: str = "repair_thm2_rational_feasible"

    @cached_property
    def batch(self) -> SwitchingBatch:
        sp = radius_rational_space(self.horizon)
        box = next((v.box for v in sp.variants if (v.n, v.field) == (self.n, self.field)), DEFAULT_BOX)
        return SwitchingBatch(replace(sp, variants=(Variant(self.n, self.field, box),), lam_above=()))

    @cached_property
    def end_states(self) -> SwitchingEnds:
        """The end-state classifier of the bisection (undecided runs against the classes of their final graph,
        :mod:`.switching_end_states`)."""
        return switching_ends(self.batch)

    def _state_of(self):
        d_nom = self.batch.base.d_nom
        return lambda tr, k: self.end_states.batch_state(tr, d_nom, k)

    def replay_end(self, lam: float, u) -> tuple:
        """(:meth:`replay`'s assessment, the replay's end state in the switching batch's layout (3N + 2M,): x, y,
        theta, d and the 0/1 mask over the pairs of K_N, or None)."""
        return confirm_trapped_end(self.batch.scenario(u, lam), self.T, self.rule, state_of=self._state_of())

    def replay_path(self, lam: float, u, n_path: int) -> tuple:
        """(:meth:`replay`'s assessment, :class:`~.trapped_runs.ReplayPath` of the replay's window's second half in
        the switching batch's layout, each sample with its graph, or None): what the class confirmation of a
        witness reads (``DecisionRule.by_class``, :func:`.class_confirm.confirm_by_class` with
        :meth:`.switching_end_states.SwitchingEnds.pair_states`: the class of the run's final graph)."""
        return confirm_trapped_path(self.batch.scenario(u, lam), self.T, self.rule, n_path, state_of=self._state_of())

    def describe(self) -> dict:
        b = self.batch
        box = b.space.variants[0].box
        sc = b.base
        return {"claim": self.claim, "graph": f"radius r = {sc.r:g} (switching)", "n": self.n, "field": self.field,
                "potential": "rational_barrier",
                "sampling": f"x uniform in {list(box[0])}, y uniform in {list(box[1])}, theta uniform in [-pi, pi), "
                            f"d(0) = d_nom = {sc.d_nom}, independent per agent, conditioned on G(t0) connected "
                            f"(rejection: a disconnected start counts as failed, not as evidence); joins at mu <= "
                            f"{sc.r_join:g} with d = {sc.join_d_value:g}",
                "join_rule": {"r": sc.r, "join_margin": sc.join_margin, "join_d": sc.join_d_value},
                "batch": {"detect_dt": b.detect_dt, "segment_points": b.segment_points,
                          "locate_substeps": b.locate_substeps, "locate_levels": b.locate_levels}}
