"""One model per (field, policy, potential) and process (kept apart from :mod:`.scenario` so that the
graph helpers can use it without importing the scenario module)."""
from __future__ import annotations

from functools import lru_cache

from analysis.model import Model, build_model


@lru_cache(maxsize=64)
def model_of(field: str, policy: str, potential: str) -> Model:
    """One :class:`analysis.model.Model` per (field, policy, potential) and process: every layer that needs
    a scenario's model takes it from here instead of rebuilding the field from its string."""
    return build_model(field, policy, potential)
