"""Validation of the command-line flags of verify, feasibility, stationary and falsify.

Every check runs before any work and raises :class:`flexflock_base.errors.InputError` with
``source = "command line"`` and ``field`` = the flag, so the dispatcher prints one line and exits 2. A flag that
has a scenario-TOML counterpart (``--lambda`` is ``model.lambda``, ``--seed`` is ``initial.random.seed``, ...)
is checked by the scenario's own rule (:func:`toml_rule` builds a two-agent probe scenario holding the value
and parses it), so a value refused in a TOML file is refused on the command line with the same words. Flags
without a counterpart (search budgets, the number of starts) are bounded by :data:`flexflock_base.limits.LIMITS`.

The output conventions (``-o/--out DIR``, ``--json [PATH]``, ranges, the output is not an input) are every
subcommand's, in :mod:`flexflock_base.commandline`, which the subcommands import themselves; this module holds
only the flags of the ledger's subcommands.
"""
from __future__ import annotations

import json
import re

from flexflock_base.commandline import SRC, integer, refuse
from flexflock_base.errors import InputError
from flexflock_base.limits import LIMITS

__all__ = ["claim_list", "field_expr", "scheduler_address", "search_agents", "seed", "toml_rule"]

#: the smallest valid scenario; :func:`toml_rule` puts one value into it and lets the scenario parser judge it
_PROBE = {"initial": {"x": [0.0, 3.0], "y": [0.0, 0.5], "theta": [0.0, 0.0]}}


def toml_rule(flag: str, key: str, value, *, context: dict | None = None):
    """Check ``value`` by the rule of the scenario key ``key`` ("model.lambda", "initial.random.seed", ...).

    ``context`` adds other model keys the rule depends on (a log-barrier potential needs ``model.r``).
    Returns ``value`` unchanged; a refusal names ``flag`` and keeps the scenario's wording.
    """
    from flexflock_ref.scenario import Scenario  # the scenario parser is the one place the TOML rules live

    d = json.loads(json.dumps(_PROBE))
    d["model"] = dict(context or {})
    sec, _, rest = key.partition(".")
    if key.startswith("initial.random."):
        d["initial"] = {"random": {"n": 2, "seed": 0, "box": [0.0, 5.0], rest.split(".", 1)[1]: value}}
    else:
        d.setdefault(sec, {})[rest] = value
    try:
        Scenario.from_dict(d, source=SRC)
    except InputError as exc:
        if exc.field and exc.field.startswith(key):
            raise refuse(flag, f"{exc.problem} (the rule of {key})") from None
        raise
    return value


def field_expr(flag: str, text: str) -> str:
    """A field name or expression, by the rule of ``model.field`` (whitelisted parse, real and finite)."""
    from analysis.field import get_field

    try:
        get_field(text)
    except InputError as exc:
        raise refuse(flag, f"{exc.problem} (the rule of model.field)") from None
    return text


def seed(flag: str, value: int | None) -> int | None:
    """A seed, by the rule of ``initial.random.seed`` (an integer in [0, LIMITS.max_seed])."""
    return None if value is None else toml_rule(flag, "initial.random.seed", value)


def search_agents(flag: str, value: int) -> int:
    """Agents of a multistart search: the rule of ``initial.random.n`` and the tighter search bound."""
    integer(flag, value, 2, LIMITS.max_search_agents,
            why=f"a search builds an NLP over every pair of agents; limit max_search_agents = "
                f"{LIMITS.max_search_agents}")
    return toml_rule(flag, "initial.random.n", value)


def claim_list(flag: str, ids, known) -> list[str]:
    """Claim ids (each known, none twice, at least one when the flag was given)."""
    ids = list(ids)
    if not ids:
        raise refuse(flag, "no claim id given")
    for c in ids:
        if c not in known:
            raise refuse(flag, f"unknown claim id {c!r:.60} ({_known(c, known)})")
    dup = sorted({c for c in ids if ids.count(c) > 1})
    if dup:
        raise refuse(flag, f"claim id(s) listed twice: {', '.join(dup)}")
    return ids


def _known(word: str, known) -> str:
    """The closest known names, or the whole list when it is short (a message stays one readable line)."""
    import difflib

    close = difflib.get_close_matches(word, list(known), n=3)
    if close:
        return f"did you mean {', '.join(close)}?"
    names = sorted(known)
    return f"known: {', '.join(names)}" if len(names) <= 12 else \
        f"{len(names)} known, e.g. {', '.join(names[:6])}"


# tcp://host:port, host:port, tls://..., ws(s)://..., ucx://...; inproc:// addresses are opaque
_ADDRESS = re.compile(r"^(?:(?:tcp|tls|ucx|ws|wss)://)?(?:[A-Za-z0-9](?:[A-Za-z0-9.-]*[A-Za-z0-9])?|\[[0-9A-Fa-f:.]+\])"
                      r":(\d{1,5})$|^inproc://\S+$")


def scheduler_address(flag: str, value: str | None) -> str | None:
    """A Dask scheduler address ``[PROTOCOL://]HOST:PORT`` (well formed; whether it answers is found later)."""
    if value is None:
        return None
    m = _ADDRESS.match(value)
    if not m or (m.group(1) is not None and not 1 <= int(m.group(1)) <= 65535):
        raise refuse(flag, f"not a Dask scheduler address ([tcp://]HOST:PORT with a port in 1..65535), got {value!r}")
    return value
