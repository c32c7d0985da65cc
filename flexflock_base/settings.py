"""Settings types and the one registry the run manifest walks.

A settings type is a frozen dataclass whose name ends in ``Options`` (docs/architecture.md, "Settings,
profiles, rules"): the named numbers and choices of one computation, every field with a default. It registers
here, under the key the manifest records it by, with the class decorator :func:`settings_type`::

    @settings_type("lmi")
    @dataclass(frozen=True)
    class LMIOptions:
        zero_tol: float = 1e-9

:func:`manifest` serialises every registered type: the instance registered with :func:`record` (a module's
named constant that differs from the defaults), else its defaults. A module registers its types when it is
imported, so a run's manifest holds every type of every module the run imported, and a new settings type
appears in it without any list to edit.

A settings type validates itself by deriving from :class:`Validated` and declaring each field's constraints
beside the field with :func:`checked` (constraints: :func:`greater`, :func:`at_least`, :func:`interval`,
:func:`one_of`, :func:`increasing`); relations between fields go in :meth:`Validated.relations`. A violation is
an :class:`~flexflock_base.errors.InvalidArgument` naming the type, the field, what it must be and the value::

    @settings_type("shrink")
    @dataclass(frozen=True)
    class ShrinkOptions(Validated):
        max_checks: int = checked(6, at_least(1))   # ShrinkOptions: max_checks must be >= 1, got 0
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import MISSING, asdict, dataclass, field, fields, is_dataclass
from itertools import pairwise

from flexflock_base.errors import InvalidArgument

__all__ = ["Constraint", "Validated", "at_least", "checked", "greater", "increasing", "interval", "manifest",
           "one_of", "record", "registered", "settings_type"]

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


# ---- validated settings -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Constraint:
    """A field's constraint: ``test(value)`` is True for a valid value; ``wants`` completes "must be ..."."""

    test: Callable
    wants: str

    def holds(self, value) -> bool:
        try:
            return bool(self.test(value))
        except TypeError:  # e.g. a string compared with a number
            return False


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and not math.isnan(v)


def greater(lo: float) -> Constraint:
    """A number > ``lo``."""
    return Constraint(lambda v: _number(v) and v > lo, f"> {lo:g}")


def at_least(lo: float) -> Constraint:
    """A number >= ``lo``."""
    return Constraint(lambda v: _number(v) and v >= lo, f">= {lo:g}")


def interval(lo: float, hi: float, *, closed: str = "") -> Constraint:
    """A number in the interval from ``lo`` to ``hi``, open unless ``closed`` has "lo" and/or "hi"."""
    lo_in, hi_in = "lo" in closed, "hi" in closed
    text = f"in {'[' if lo_in else '('}{lo:g}, {hi:g}{']' if hi_in else ')'}"
    return Constraint(lambda v: _number(v) and (lo <= v if lo_in else lo < v) and (v <= hi if hi_in else v < hi), text)


def one_of(*choices, wants: str | None = None) -> Constraint:
    """One of ``choices`` (``wants`` replaces the listed choices in the message, for long lists)."""
    allowed = frozenset(choices)
    return Constraint(lambda v: v in allowed, wants or "one of " + ", ".join(map(repr, choices)))


def increasing(item: Constraint | None = None) -> Constraint:
    """A non-empty tuple, strictly increasing, each item satisfying ``item``."""
    def test(v):
        return (isinstance(v, tuple) and len(v) > 0 and all(a < b for a, b in pairwise(v))
                and (item is None or all(item.holds(x) for x in v)))
    return Constraint(test, "a non-empty increasing tuple" + (f" of numbers {item.wants}" if item else ""))


def checked(default, *constraints: Constraint, **kwargs):
    """A dataclass field with ``default`` and the constraints :class:`Validated` checks (``kwargs``: as for
    :func:`dataclasses.field`)."""
    return field(default=default, metadata={"constraints": constraints}, **kwargs)


class Validated:
    """Base of the settings types that check their fields in ``__post_init__`` (a subclass that defines its own
    calls ``super().__post_init__()``).

    Every field declared with :func:`checked` is checked against its constraints, then :meth:`relations`.
    """

    def __post_init__(self):
        name = type(self).__name__
        for f in fields(self):
            value = getattr(self, f.name)
            for c in f.metadata.get("constraints", ()):
                if not c.holds(value):
                    raise InvalidArgument(f"{name}: {f.name} must be {c.wants}, got {value!r}")
        for text, ok, names in self.relations():
            if not ok:
                got = ", ".join(f"{n} = {getattr(self, n)!r}" for n in names)
                raise InvalidArgument(f"{name}: {text} must hold, got {got}")

    def relations(self) -> tuple:
        """(text, holds, field names) of each relation between fields, e.g.
        ``("horizon_factor <= replay_factor", self.horizon_factor <= self.replay_factor, ("horizon_factor",
        "replay_factor"))``."""
        return ()
