"""One model per (field, policy, potential) and process (kept apart from :mod:`.scenario` so that the
graph helpers can use it without importing the scenario module)."""
from __future__ import annotations

from analysis.lowered import LoweredModel, lowered_model


def model_of(field: str, policy: str, potential: str) -> LoweredModel:
    """The model of (field, policy, potential), once per process: its lowered kernels from the per-user
    cache (:mod:`analysis.lowered`; sympy only derives a model not yet cached). Every layer that needs a
    scenario's model takes it from here instead of rebuilding the field from its string."""
    return lowered_model(field, policy, potential)
