"""The one claim-level fold (issue 23 item 3): the ledger's assessment and the report fold alike."""
from __future__ import annotations

import itertools

import pytest

from flexflock_base.errors import InvalidArgument
from proofs_numeric.core.verdict import VOCABULARIES, Evidence, Kind, Verdict, as_kind, combine, fold_claim
from reports.ledger import fold_results

P, S, F, I = Kind.PROVED, Kind.SUPPORTED, Kind.FALSIFIED, Kind.INCONCLUSIVE

#: (parameter-set verdicts, claim verdict): written out, not computed
CASES = [
    ([P, I], I),          # one set open: the claim is open (combine would say PROVED)
    ([I, P], I),
    ([P, S], S),          # one set rests on sampling
    ([P, P], P),
    ([P], P),
    ([S, I], I),
    ([S, S], S),
    ([P, F], F),
    ([I, F], F),
    ([S, F, P, I], F),
    ([P, S, I], I),
    ([], I),
]


@pytest.mark.parametrize("kinds, want", CASES)
def test_fold_claim_cases(kinds, want):
    assert fold_claim(kinds) is want
    assert fold_results([k.value for k in kinds]) == want.value   # the report's fold is the same function


def test_fold_differs_from_combine_where_it_must():
    """combine (checkers on one set) lets a proof beat an undecided search; the claim fold does not."""
    v = [Verdict("c", {}, k, Evidence("m", "s"), "x") for k in (P, I)]
    assert combine(v) is P and fold_claim([P, I]) is I


def test_proved_whole_covers_every_set_but_not_a_falsification():
    assert fold_claim([S, I], proved_whole=True) is P
    assert fold_claim([], proved_whole=True) is P
    assert fold_claim([S, F], proved_whole=True) is F


@pytest.mark.parametrize("kinds", list(itertools.product((P, S, F, I), repeat=3)))
def test_fold_laws(kinds):
    got = fold_claim(kinds)
    assert (got is F) == (F in kinds)
    assert (got is P) == all(k is P for k in kinds)
    assert fold_claim(list(reversed(kinds))) is got           # order of the sets does not matter


def test_vocabularies_map_onto_kind():
    assert as_kind("equation", "not_equal") is F
    assert as_kind("step", "valid") is P
    assert as_kind("outcome", "slow") is I
    assert all(isinstance(k, Kind) for vocab in VOCABULARIES.values() for k in vocab.values())
    with pytest.raises(InvalidArgument):
        as_kind("equation", "maybe")
