"""The decision rule of the lambda_c bisection (:mod:`.thresholds`): how one lambda is decided, and the rule in
words that every threshold entry records (``rule``)."""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

from flexflock_base.errors import InvalidArgument
from proofs_numeric.searches.class_confirm import ClassConfirm
from proofs_numeric.searches.class_seeded import ClassSearch
from proofs_numeric.searches.targeted import CrossEntropy
from proofs_numeric.searches.undecided import UndecidedRule

__all__ = ["DecisionRule"]


@dataclass(frozen=True)
class DecisionRule:
    """How one lambda is decided (the method: :mod:`.thresholds`).

    Attributes
    ----------
    n_uniform : int
        Independent uniform starts per lambda.
    rel_width : float
        Stop when (hi - lo) <= rel_width x hi.
    confidence : float
        Of the failure-probability bound.
    max_replays : int
        Candidates replayed at tight tolerances per lambda before giving up on them: the screen's trapped starts,
        then its undecided ones (on the long replay alone), highest score first.
    targeted : CrossEntropy or None
        The targeted search run at each lambda when the uniform starts found no witness (None: none).
    max_steps : int
    n_carried : int
        The latest this many trapped points of lower lambda (witnesses and starts the screen called trapped) are
        run again at each lambda before its uniform starts: a trapping basin shrinks as lambda grows, and a rare
        failure a fresh sample misses is found where it was last seen (without this two seeds bracketed N = 4 at
        [0.2672, 0.2714] and [0.2714, 0.2757]: one cleared the lambda the other had a witness at).
    confirm_factor : float
        A candidate the tight replay on [0, replay_factor T] calls trapped is a witness only if a replay on
        [0, confirm_factor T] does too (the rule's windows on [T, confirm_factor T]); else it counts as
        undecided. 0: no such check. Why 300: an N = 5 witness at
        lambda = 0.3412 passed the rule on 30 T (m = 0.0089 at 28 T), sat at 0.0087 until 72 T and converged by
        116 T (a metastable state); an N = 4 witness at 0.2714 moved from m = 0.0095 to a second plateau at
        0.0075 between 45 T and 72 T and stayed there to 300 T, which the plateau test on [50 T, 100 T] rejects.
    classes : ClassSearch or None
        The class-seeded search (:mod:`.class_seeded`) run at each lambda still without a witness, from the
        trapping classes of the witnesses of lower lambda (each witness classified once, its reference run
        counted) that exist at that lambda (None: none).
    max_undecided : float
        A lambda without a witness is *clear* (hi moves there) only if at most this fraction of its uniform
        starts is undecided; otherwise it is *undecided* and moves neither end.
    undecided : UndecidedRule or None
        Undecided starts classified against the trapping classes (:mod:`.undecided`; classes found from the
        end states of the screen's trapped starts, Newton only): a start near a saddle class ("metastable") or
        past a class's end ("ghost") no longer counts towards ``max_undecided`` (it still counts as a failure
        in every bound); None: no classification.
    by_class : ClassConfirm or None
        A candidate whose long replay the trap rule leaves undecided is still a witness when it stays on a
        certified attracting member of a known class whose max|e*| is at least conv_tol
        (:mod:`.class_confirm`; near a class's end e* is below the rule's margin); such candidates (undecided
        starts near a class that holds runs) are replayed first among the undecided ones. None: the trap rule
        alone.
    n_above : int
        Starts of the final sample above the bracket (lambda uniform in [hi, lam_hi]).
    seed_fraction : float
        The first lambda decided after the upper end is lo + seed_fraction (hi - lo), close to lambda* where
        failures are common; the steps then double while each has a witness (galloping), and bisection
        starts at the first without.
    """

    n_uniform: int = 48
    rel_width: float = 0.02
    confidence: float = 0.95
    max_replays: int = 16
    targeted: CrossEntropy | None = field(default_factory=CrossEntropy)
    max_steps: int = 40
    seed_fraction: float = 0.02
    n_above: int = 48
    max_undecided: float = 0.25
    n_carried: int = 8
    confirm_factor: float = 300.0
    classes: ClassSearch | None = None
    undecided: UndecidedRule | None = None
    by_class: ClassConfirm | None = None

    def __post_init__(self):
        if self.n_uniform < 1 or not (0 < self.rel_width < 1) or not (0 < self.confidence < 1) or self.max_replays < 1:
            raise InvalidArgument(f"DecisionRule: bad settings {asdict(self)}")
        if self.by_class is not None and (self.undecided is None or not self.confirm_factor):
            raise InvalidArgument("DecisionRule: by_class needs undecided (the known classes) and confirm_factor > 0")

    def text(self) -> str:
        t = self.targeted
        long = (f" and a replay on [0, {self.confirm_factor:g} T] passes it too (metastable states)"
                if self.confirm_factor else "")
        return (f"hit: a start not converged at T whose continuation to 10 T and whose replay at 100x tighter "
                f"tolerances on [0, 30 T] both pass the trap rule (decay bound on max|e| at geometrically spaced "
                f"times){long}; up to {self.max_replays} candidates per lambda are replayed, the screen's trapped "
                f"starts first, then its undecided ones; clear (no hit): the latest {self.n_carried} trapped points "
                f"of lower lambda run again, {self.n_uniform} independent uniform starts"
                + (f" and a cross-entropy search of {t.budget} simulations seeded at the trapped starts of lower "
                   "lambda" if t else "")
                + (f" plus {self.classes.budget} starts near the trapping classes of the witnesses of lower lambda "
                   "that exist at lambda" if self.classes else "")
                + f" without a hit, at most {self.max_undecided:.0%} of the uniform starts undecided"
                + (f"; {self.by_class.text()}" if self.by_class else "")
                + (f" (a start whose end lies near a saddle trapping class that escapes by {self.undecided.escape_efolds:g} "
                   "e-folds within the long replay, or past a class's end, is decided as not "
                   "trapped there for this count, and still counted as a failure in the bounds; a start near a class that "
                   "holds runs at lambda makes it undecided; a replay that passes the trap "
                   "rule but ends near such a class is metastable, not a witness)" if self.undecided else "")
                + f" (bisection assumes "
                f"the failure set shrinks as lambda grows); bound: {self.n_above} final starts with lambda uniform in "
                f"[lambda_c_hi, upper end] and uniform states, one-sided Clopper-Pearson at {self.confidence:.0%} "
                "with undecided starts counted as failures (a hit there makes the result inconclusive)")
