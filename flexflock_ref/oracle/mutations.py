"""Candidate implementation mistakes (the usual ones) for the checker's diagnosis.

A mistake is either a changed spacing policy (a different s(d) or d-dot, lowered through the same
generated kernels as the reference) or a change of the control inputs after the reference computed
them (wrong sign, missing 1/N_i). Each mistaken s(d) / d-dot below is the *wrong* formula an
implementation would contain; the right one is the model's (:mod:`analysis.spacing`).
"""
from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from analysis.lowered import LoweredModel, lowered_variant
from flexflock_base.cache import files_hash

if TYPE_CHECKING:
    from analysis.model import Model

#: what a changed model's cache entry depends on besides the model: the mistakes as written here
_SALT = files_hash([Path(__file__)])


# Each mistake is written as a change of the reference's own builders (model.policy.s / .ddot), so the
# reference equation is not typed a second time: e.g. "the /2 is missing" evaluates the reference s at
# d_nom + 2 (d - d_nom), which is exp(lambda tanh(d - d_nom)) for the paper's policy.
def _policy_variant(name: str, s_from_reference) -> Callable[[Model], Model | None]:
    def transform(model: Model) -> Model | None:
        if not model.policy.adaptive:
            return None  # s is constant: the mistake cannot show
        from analysis.model import Model  # sympy: only when a changed model is derived
        pol = dataclasses.replace(model.policy, name=f"{model.policy.name}~{name}",
                                  s=s_from_reference(model.policy.s))
        return Model(model.field, pol, model.potential)
    return transform


def _ddot_variant(name: str, ddot_from_reference) -> Callable[[Model], Model | None]:
    def transform(model: Model) -> Model | None:
        if not model.policy.adaptive:
            return None
        from analysis.model import Model
        pol = dataclasses.replace(model.policy, name=f"{model.policy.name}~{name}",
                                  ddot=ddot_from_reference(model.policy.ddot))
        return Model(model.field, pol, model.potential)
    return transform


def _unchanged(model):
    return model


@dataclass(frozen=True)
class Mutation:
    """A candidate implementation mistake.

    Attributes
    ----------
    name, description : str
    model : callable Model -> Model or None
        Changes the equations (None: the mistake cannot show for this model).
    gains : callable N_i (N,) -> (g_v, g_omega)
        Factors on the control inputs after the reference computed them: v_i -> g_v v_i and
        omega_i -> g_omega omega_i. The unicycle's xdot, ydot are proportional to v_i (motion along the
        heading), so they take the factor g_v too: the kinematics are not written again.
    """

    name: str
    description: str
    model: Callable[[Model], Model | None] = _unchanged
    gains: Callable = lambda ni: (1.0, 1.0)


MUTATIONS: dict[str, Mutation] = {m.name: m for m in (
    Mutation("reference", "the reference equations"),
    Mutation("omega_sign", "omega_i has the wrong sign (o_perp = (-sin, cos) instead of (sin, -cos))",
             gains=lambda ni: (1.0, -1.0)),
    Mutation("v_sign", "v_i has the wrong sign", gains=lambda ni: (-1.0, 1.0)),
    Mutation("no_1_over_N", "the 1/N_i factor of v_i and omega_i is missing",
             gains=lambda ni: (ni, ni)),
    Mutation("s_exponent_no_half", "s_ij = exp(lambda tanh(d - d_nom)) (the /2 is missing)",
             model=_policy_variant("s_no_half", lambda s: lambda d, dn, lam: s(dn + 2 * (d - dn), dn, lam))),
    Mutation("s_exponent_sign", "s_ij = exp(-lambda tanh((d - d_nom)/2)) (exponent sign flipped)",
             model=_policy_variant("s_sign", lambda s: lambda d, dn, lam: s(d, dn, -lam))),
    Mutation("s_exponent_no_lambda", "s_ij = exp(tanh((d - d_nom)/2)) (lambda is missing)",
             model=_policy_variant("s_no_lambda", lambda s: lambda d, dn, lam: s(d, dn, 1))),
    Mutation("ddot_no_half", "d_ij' = tanh(e_ij) (the /2 is missing)",
             model=_ddot_variant("ddot_no_half", lambda dd: lambda e: dd(2 * e))),
)}



def mutated_model(model, name: str):
    """``model`` with the mistake ``name`` (None: it cannot show for this model). A lowered model's changed
    model comes from the per-user cache (:func:`analysis.lowered.lowered_variant`; derived with sympy once)."""
    mut = MUTATIONS[name]
    if mut.model is _unchanged:
        return model
    if isinstance(model, LoweredModel):
        return lowered_variant(model, name, mut.model, salt=_SALT)
    return mut.model(model)
