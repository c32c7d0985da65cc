"""Documented limits on the size of every input, checked before anything is allocated.

One frozen object, :data:`LIMITS`; every reader and validator takes its bounds from here, and
``docs/limits.md`` lists them. The bounds are chosen so that an input at the limit still runs in the
memory of a 24 GiB, 2-core machine; anything larger is refused with exit code 2 naming the field.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Limits:
    """The bounds, one field each (documented in docs/limits.md, which a test keeps in sync)."""

    #: bytes of a text input read from disk (scenario TOML, state JSON, CSV trace, ledger)
    max_text_bytes: int = 64 * 2**20
    #: bytes of an NPZ file on disk
    max_npz_bytes: int = 256 * 2**20
    #: bytes of all members of an NPZ after decompression (a zip bomb is refused before inflating)
    max_npz_unpacked_bytes: int = 2 * 2**30
    #: members of an NPZ archive
    max_npz_members: int = 64
    #: nesting depth of a JSON document
    max_json_depth: int = 32
    #: digits of an integer literal in a JSON input (larger ones overflow a float: they cannot be meant)
    max_int_digits: int = 30
    #: agents of a scenario (the largest benchmarked scale)
    max_agents: int = 10_000
    #: output samples of a run
    max_samples: int = 1_000_000
    #: stored values of a run: samples x (3 N + static edges), about 1.6 GB of doubles
    max_output_values: int = 200_000_000
    #: loosest relative tolerance of a run (looser is not a reference computation)
    max_rtol: float = 1e-2
    #: tightest relative tolerance (below double precision CVODES cannot deliver it)
    min_rtol: float = 1e-15
    #: loosest absolute tolerance of a run
    max_atol: float = 1e-2
    #: tightest absolute tolerance (a positive double)
    min_atol: float = 1e-300
    #: simulated time of a run
    max_t_end: float = 1e7
    #: magnitude of any coordinate, parameter or initial d (beyond it gradients overflow)
    max_abs_value: float = 1e12
    #: characters of a field expression
    max_expr_chars: int = 1000
    #: depth of a field expression's syntax tree
    max_expr_depth: int = 32
    #: nodes of a field expression's syntax tree
    max_expr_nodes: int = 300
    #: exponent of any power in a field expression, after sympy combines nested powers
    max_expr_power: int = 64
    #: degree bound of a field expression (exponents multiply along nested powers, add over products)
    max_expr_degree: int = 64
    #: magnitude of a constant in a field expression
    max_expr_constant: float = 1e9
    #: decimal digits of the value of any constant sub-expression of a field expression (numerator and
    #: denominator of an exact fraction, the decimal exponent of any other number), bounded before it is computed
    max_expr_constant_digits: int = 30
    #: smallest spacing of a trace's sample times (seconds): a finer grid is below what finite differences of
    #: double-precision samples resolve (the checker's rates would be rounding noise)
    min_trace_dt: float = 1e-9
    #: smallest spacing of a trace's sample times relative to the time itself (|t| times this; double precision
    #: resolves about 2e-16 |t|, a finite difference needs a few thousand times more)
    min_trace_dt_rel: float = 1e-12
    #: simulations of a falsification campaign
    max_budget: int = 1_000_000
    #: starts of a multistart search (feasibility, stationary points)
    max_starts: int = 100_000
    #: agents of a multistart search (feasibility, stationary points): its NLP has a constraint per pair
    max_search_agents: int = 100
    #: a seed (numpy's generators take non-negative integers)
    max_seed: int = 2**63 - 1
    #: trace files of one ``flexflock check`` call (each is read before any is checked)
    max_traces: int = 10_000


LIMITS = Limits()
