"""The generated CasADi functions of one model, as a value (no sympy: loaded from the cache or lowered
by :mod:`.codegen`)."""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca


@dataclass(frozen=True)
class Kernels:
    """The generated CasADi functions of one model (signatures in :mod:`.codegen`)."""

    field: ca.Function
    edge: ca.Function
    agent: ca.Function
    model_key: str
