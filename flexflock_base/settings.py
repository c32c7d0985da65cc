"""Settings types and the one registry the run manifest walks.

A settings type is a frozen dataclass whose name ends in ``Options`` (docs/architecture.md, "Settings
types"): the named numbers and choices of one computation, every field with a default. It registers here,
under the key the manifest records it by, with the class decorator :func:`settings_type`::

    @settings_type("lmi")
    @dataclass(frozen=True)
    class LMIOptions:
        zero_tol: float = 1e-9

:func:`manifest` serialises every registered type: the instance registered with :func:`record` (a module's
named constant that differs from the defaults), else its defaults. A module registers its types when it is
imported, so a run's manifest holds every type of every module the run imported, and a new settings type
appears in it without any list to edit.
"""
from __future__ import annotations

from dataclasses import MISSING, asdict, fields, is_dataclass

from flexflock_base.errors import InvalidArgument

__all__ = ["manifest", "record", "registered", "settings_type"]

#: key -> settings type, in registration order
_TYPES: dict[str, type] = {}
#: key -> the instance the manifest records instead of the type's defaults
_INSTANCES: dict[str, object] = {}


def _where(cls: type) -> str:
    return f"{cls.__module__}.{cls.__qualname__}"


def settings_type(key: str):
    """Class decorator: register the frozen dataclass ``cls`` as a settings type under ``key``.

    Raises :class:`~flexflock_base.errors.InvalidArgument` when ``cls`` is not a frozen dataclass, has a
    field without a default, or ``key`` is taken by another type (re-importing the same module is allowed).
    """
    if not isinstance(key, str) or not key:
        raise InvalidArgument(f"settings_type: the key must be a non-empty string, not {key!r}")

    def register(cls: type) -> type:
        if not (is_dataclass(cls) and cls.__dataclass_params__.frozen):
            raise InvalidArgument(f"settings {key!r}: {_where(cls)} is not a frozen dataclass")
        bare = [f.name for f in fields(cls) if f.default is MISSING and f.default_factory is MISSING]
        if bare:
            raise InvalidArgument(f"settings {key!r}: {_where(cls)} has fields without a default: {', '.join(bare)}")
        old = _TYPES.get(key)
        if old is not None and _where(old) != _where(cls):
            raise InvalidArgument(f"settings key {key!r} is taken by {_where(old)} (asked for {_where(cls)})")
        _TYPES[key] = cls
        _INSTANCES.pop(key, None)   # a re-imported module's type replaces the old one, and its instance
        return cls
    return register


def record(key: str, instance):
    """Record ``instance`` (of the type registered under ``key``) in the manifest instead of the defaults;
    returns it, for ``NAME = record("key", MyOptions(...))``."""
    cls = _TYPES.get(key)
    if cls is None:
        raise InvalidArgument(f"settings: no type registered under {key!r}")
    if type(instance) is not cls:
        raise InvalidArgument(f"settings {key!r}: expected a {cls.__name__}, got {type(instance).__name__}")
    _INSTANCES[key] = instance
    return instance


def registered() -> dict[str, type]:
    """key -> settings type, every type registered so far (a copy)."""
    return dict(_TYPES)


def manifest() -> dict:
    """key -> the fields of each registered type's recorded instance (else its defaults), keys sorted."""
    return {key: asdict(_INSTANCES[key] if key in _INSTANCES else _TYPES[key]()) for key in sorted(_TYPES)}
