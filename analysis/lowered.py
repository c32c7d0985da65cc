"""A model as the simulator and the oracle use it, without sympy: its lowered CasADi kernels and a few facts,
loaded from the per-user cache by content hash. sympy runs only to derive a model not yet cached.

The key of an entry hashes the model's names (the field's text, the policy, the potential), a variant name
(a changed model, e.g. a planted mistake of the oracle; "" for the model itself) with the source of the code
that changes it (``salt``), the source of every module of :mod:`analysis` (the equations and their lowering)
and CasADi's version (its serialisation format). So an edited equation, lowering or mistake is a new key, and
the cached functions are the very ones :mod:`.codegen` would build (CasADi's serialisation is exact).

An entry is JSON: the functions in CasADi's own text serialisation (``Function.serialize``; never pickle)
with a SHA-256 of each, checked before it is deserialised; a damaged entry is a miss, derived again and
rewritten. A field text reaches the cache only after the whitelist parser accepted it (:mod:`._parse`).

:class:`LoweredModel` answers what the hot path asks of a :class:`analysis.model.Model` (``name``, ``key``,
``field_name``, ``policy_name``, ``potential_name``, ``needs_r``, ``adaptive``; the kernels through
:func:`kernels_of`); anything symbolic (``field``, ``policy``, ``edge``, ...) is taken from the model derived
on first use (:attr:`LoweredModel.symbolic`).
"""
from __future__ import annotations

import hashlib
import math
from collections.abc import Callable
from dataclasses import dataclass
from dataclasses import field as dc_field
from functools import cached_property, lru_cache
from pathlib import Path

import casadi as ca

from flexflock_base import cache
from flexflock_base.errors import InvalidArgument

from .kernelset import Kernels

NAMESPACE = "lowered"
ENTRY_FORMAT, ENTRY_VERSION = "flexflock-lowered", 1
_FUNCTIONS = ("field", "edge", "agent", "s_limits")
#: attributes of a :class:`analysis.model.Model` a lowered model takes from its derivation when asked
_SYMBOLIC = frozenset({"field", "policy", "potential", "edge", "agent", "simplified", "describe"})


@dataclass(frozen=True)
class LoweredModel:
    """The lowered kernels of one model and the facts the simulator and the oracle need.

    Attributes
    ----------
    field_name, policy_name, potential_name : str
        The names the model was built from (``field_name``: a built-in name or the field's text).
    variant : str
        "" for the model itself, else the name of the change (see :func:`lowered_variant`).
    name, key : str
        As :attr:`analysis.model.Model.name` / ``.key`` of the derived model (the key hashes its
        defining expressions).
    needs_r, adaptive : bool
        The potential has a barrier at mu = r; the policy's D* depends on d.
    ddot_bound : float
        sup |d-dot| of the policy (the larger |limit| of ddot(e) as e -> +-oo).
    kernels : Kernels
    s_limits : casadi.Function
        p[4] -> (lo, hi): the limits of s(d) as d -> -oo and +oo (the paper's (e^-lambda, e^lambda)).
    """

    field_name: str
    policy_name: str
    potential_name: str
    variant: str
    name: str
    key: str
    needs_r: bool
    adaptive: bool
    ddot_bound: float
    kernels: Kernels = dc_field(compare=False, repr=False)
    s_limits: ca.Function = dc_field(compare=False, repr=False)
    entry_key: str = dc_field(compare=False, repr=False, default="")

    @cached_property
    def symbolic(self):
        """The :class:`analysis.model.Model` behind the kernels (derived here: imports sympy)."""
        if self.variant:
            raise InvalidArgument(f"the variant {self.variant!r} of {self.field_name}/{self.policy_name}/"
                                  f"{self.potential_name} has no symbolic model here")
        from .model import build_model
        return build_model(self.field_name, self.policy_name, self.potential_name)

    def __getattr__(self, attr):  # only for attributes not found otherwise: the symbolic ones
        if attr in _SYMBOLIC:
            return getattr(self.symbolic, attr)
        raise AttributeError(f"{type(self).__name__!s} has no attribute {attr!r}")

    def __reduce__(self):  # a worker loads the same entry from its cache (or derives it) by name
        if self.variant:
            return (_variant_from_entry, (self.entry_key,))
        return (lowered_model, (self.field_name, self.policy_name, self.potential_name))


def kernels_of(model) -> Kernels:
    """The generated kernels of a :class:`LoweredModel` (no sympy) or of an :class:`analysis.model.Model`."""
    if isinstance(model, LoweredModel):
        return model.kernels
    from .codegen import kernels  # a symbolic model: lowered here (cached per model by codegen)
    return kernels(model)


@lru_cache(maxsize=1)
def _source_salt() -> str:
    """The analysis package's source and CasADi's version: what an entry was computed by."""
    return f"{cache.source_hash(Path(__file__).parent)}/{ca.__version__}"


def _entry_key(names: tuple, variant: str, salt: str) -> str:
    return cache.key(ENTRY_FORMAT, ENTRY_VERSION, *names, variant, salt, _source_salt())


@lru_cache(maxsize=64)
def lowered_model(field: str, policy: str, potential: str) -> LoweredModel:
    """The model of (field, policy, potential) from the cache, derived (sympy) and stored on a miss.

    Raises what :func:`analysis.model.build_model` raises for names it refuses (:class:`InputError` for
    a field text the whitelist parser refuses, :class:`InvalidArgument` for an unknown policy or potential).
    """
    names = (str(field), str(policy), str(potential))
    k = _entry_key(names, "", "")
    hit = _from_entry(cache.get(NAMESPACE, k), k)
    if hit is not None:
        return hit
    from .model import build_model  # sympy: only to derive a model not yet cached
    return _store(k, build_model(*names), names, "")


_VARIANTS: dict = {}


def lowered_variant(base: LoweredModel, variant: str, change: Callable, *, salt: str) -> LoweredModel | None:
    """``change(base.symbolic)`` (a changed model, or None when the change cannot show for this model),
    lowered, from the cache when an entry exists.

    ``salt`` must change whenever ``change`` does (e.g. the source hash of the module defining it).
    """
    memo = (base, variant, salt)
    if memo in _VARIANTS:
        return _VARIANTS[memo]
    names = (base.field_name, base.policy_name, base.potential_name)
    k = _entry_key(names, variant, salt)
    entry = cache.get(NAMESPACE, k)
    if isinstance(entry, dict) and entry.get("format") == ENTRY_FORMAT and entry.get("none") is True:
        out = None
    else:
        out = _from_entry(entry, k)
        if out is None:
            changed = change(base.symbolic)
            if changed is None:
                cache.put(NAMESPACE, k, {"format": ENTRY_FORMAT, "version": ENTRY_VERSION, "none": True})
            else:
                out = _store(k, changed, names, variant)
    _VARIANTS[memo] = out
    return out


def _variant_from_entry(k: str) -> LoweredModel:
    out = _from_entry(cache.get(NAMESPACE, k), k)
    if out is None:
        raise InvalidArgument(f"the lowered model {k} is no longer in the cache ({cache.cache_root()})")
    return out


def _digest(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


def _from_entry(entry, k: str) -> LoweredModel | None:
    """The lowered model of a cache entry, or None when it is missing, of another format or damaged."""
    try:
        if not isinstance(entry, dict) or entry.get("format") != ENTRY_FORMAT or entry.get("version") != ENTRY_VERSION:
            return None
        texts, sums = entry["functions"], entry["sha256"]
        if any(_digest(texts[f]) != sums[f] for f in _FUNCTIONS):
            return None  # damaged: never handed to the deserialiser
        fn = {f: ca.Function.deserialize(texts[f]) for f in _FUNCTIONS}
        names = entry["names"]
        return LoweredModel(names[0], names[1], names[2], entry["variant"], entry["name"], entry["key"],
                            bool(entry["needs_r"]), bool(entry["adaptive"]),
                            math.inf if entry["ddot_bound"] is None else float(entry["ddot_bound"]),
                            Kernels(fn["field"], fn["edge"], fn["agent"], entry["key"]), fn["s_limits"], k)
    except (KeyError, TypeError, ValueError, IndexError, RuntimeError):
        return None


def spacing_facts(model) -> tuple[ca.Function, float]:
    """(s_limits, ddot_bound) of a lowered or a symbolic model (see :class:`LoweredModel`)."""
    if isinstance(model, LoweredModel):
        return model.s_limits, model.ddot_bound
    return _symbolic_facts_cached(model)


@lru_cache(maxsize=16)
def _symbolic_facts_cached(model) -> tuple[ca.Function, float]:
    return symbolic_facts(model)


def symbolic_facts(model) -> tuple[ca.Function, float]:
    """(s_limits, ddot_bound) of a symbolic model (see :class:`LoweredModel`), by sympy's limits."""
    import sympy as sp

    from . import model as M
    from .codegen import to_casadi
    s = model.edge.s
    p = ca.SX.sym("p", 4)
    syms = {M.D_NOM: p[0], M.LAM: p[1], M.K_F: p[2], M.R: p[3]}
    lo, hi = (to_casadi(sp.limit(s, M.D, lim), syms) for lim in (-sp.oo, sp.oo))
    s_limits = ca.Function("flexflock_s_limits", [p], [lo, hi], ["p"], ["lo", "hi"])
    dd = model.policy.ddot(M.E_ARG)
    bound = float(max(abs(sp.limit(dd, M.E_ARG, sp.oo)), abs(sp.limit(dd, M.E_ARG, -sp.oo))))
    return s_limits, bound


def _store(k: str, model, names: tuple, variant: str) -> LoweredModel:
    """Lower ``model``, write its entry, and return it as a :class:`LoweredModel`."""
    ks = kernels_of(model)
    s_limits, bound = symbolic_facts(model)
    fn = {"field": ks.field, "edge": ks.edge, "agent": ks.agent, "s_limits": s_limits}
    texts = {f: fn[f].serialize() for f in _FUNCTIONS}
    entry = {"format": ENTRY_FORMAT, "version": ENTRY_VERSION, "names": list(names), "variant": variant,
             "name": model.name, "key": model.key, "needs_r": bool(model.potential.needs_r),
             "adaptive": bool(model.policy.adaptive), "ddot_bound": bound if math.isfinite(bound) else None,
             "functions": texts, "sha256": {f: _digest(t) for f, t in texts.items()}}
    try:
        cache.put(NAMESPACE, k, entry)
    except OSError:  # a read-only or full cache: this process still has the model
        pass
    return LoweredModel(*names, variant, model.name, model.key, entry["needs_r"], entry["adaptive"], bound,
                        ks, s_limits, k)
