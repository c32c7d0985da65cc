"""Documented limits on the size of every input, checked before anything is allocated.

One frozen object, :data:`LIMITS`; every reader and validator takes its bounds from here, and
``docs/limits.md`` lists them. The bounds are chosen so that an input at the limit still runs in the
memory of a 24 GiB, 2-core machine; anything larger is refused with exit code 2 naming the field.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Limits:
    #: bytes of any text input (scenario TOML, state JSON, CSV trace) read from disk
    max_text_bytes: int = 64 * 2**20
    #: bytes of an NPZ trace on disk, and of all its members after decompression
    max_npz_bytes: int = 256 * 2**20
    max_npz_unpacked_bytes: int = 2 * 2**30
    #: members of an NPZ archive
    max_npz_members: int = 64
    #: nesting depth of a JSON document
    max_json_depth: int = 32
    #: digits of an integer literal in any input (larger ones cannot be meant: they overflow a float)
    max_int_digits: int = 30
    #: agents of a scenario (the simulator is benchmarked up to 10 000)
    max_agents: int = 10_000
    #: output samples of a run, and output values (samples x states) of a run
    max_samples: int = 1_000_000
    max_output_values: int = 200_000_000
    #: tolerances of a run: a looser rtol/atol than this is not a reference computation
    max_rtol: float = 1e-2
    min_rtol: float = 1e-15
    max_atol: float = 1e-2
    min_atol: float = 1e-300
    #: simulated time of a run
    max_t_end: float = 1e7
    #: magnitude of any coordinate or parameter (beyond it the field's gradient overflows a double)
    max_abs_value: float = 1e12
    #: field expressions: characters, tree depth, tree size, exponent of a power, the degree bound of the
    #: whole expression (product of the exponents along nested powers, sum over products), magnitude of a
    #: constant
    max_expr_chars: int = 1000
    max_expr_depth: int = 32
    max_expr_nodes: int = 300
    max_expr_power: int = 64
    max_expr_degree: int = 64
    max_expr_constant: float = 1e9
    #: search budgets (simulations of a campaign, starts of a multistart search, seeds)
    max_budget: int = 1_000_000
    max_starts: int = 100_000
    max_seed: int = 2**63 - 1


LIMITS = Limits()
