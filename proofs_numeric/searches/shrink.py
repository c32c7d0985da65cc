"""Shrink a non-convergence witness to a simpler one that still fails by the same rule.

A witness of a threshold (or of a repaired claim) is a scenario: N agents' x, y, theta and lambda, found by
uniform sampling or a search, so its numbers have 16 digits and every heading is non-zero. The shrinker tries
simpler scenarios in a fixed order, each kept only when the *same decider* still calls it trapped (the caller's
``check``: for a threshold the tight-tolerance replay on [0, 30 T] with the trap rule,
:func:`.trapped_runs.confirm_trapped`):

1. every coordinate (x, y, theta) rounded to d decimals, d searched on a ladder (1 ... 4) from its middle:
   coarser after a success, finer after a failure (near lambda_c the trapping basin is small);
2. fewer non-zero components: all headings theta_i = 0 (the heading is the unicycle's own state; the positions
   are what a trapping class is made of);
3. lambda rounded **up** to the fewest decimals (1 to 4) within [lambda, ``lam_max``): the smallest lambda-distance
   that makes it round, and never below the original, so a shrunk threshold witness still shows lambda_c >= the
   original lambda (the lower end of the bracket does not move down).

The original is kept alongside the shrunk witness; each step's check is recorded (the checks are simulations,
counted in ``checks``). ``simplicity`` counts the non-zero headings and the significant decimals of all numbers
(lower is simpler).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from flexflock_base.settings import Validated, at_least, checked, increasing, settings_type

__all__ = ["ShrinkOptions", "ShrunkWitness", "shrink_witness", "simplicity"]


@settings_type("shrink")
@dataclass(frozen=True)
class ShrinkOptions(Validated):
    """Budget and steps of the shrinker.

    Attributes
    ----------
    max_checks : int
        At most this many decider calls (each a tight long replay).
    digits : tuple of int
        The ladder of decimals x, y, theta are rounded to (searched from its middle).
    lambda_digits : tuple of int
        Decimals tried for lambda (rounded up; first success wins).
    """

    max_checks: int = checked(6, at_least(1))
    digits: tuple = checked((1, 2, 3, 4), increasing(at_least(0)))
    lambda_digits: tuple = checked((3, 4), increasing(at_least(0)))


@dataclass(frozen=True)
class ShrunkWitness:
    """The original witness, the shrunk one, the steps kept and tried, what it cost."""

    original: dict
    shrunk: dict
    steps: tuple
    tried: tuple
    checks: int
    simplicity_before: int
    simplicity_after: int
    assessment: dict

    def to_dict(self) -> dict:
        return asdict(self)


def _decimals(v: float, cap: int = 12) -> int:
    """Significant decimals of v (0 for an integer, at most ``cap``)."""
    for d in range(cap + 1):
        if abs(v - round(v, d)) <= 1e-12 * max(1.0, abs(v)):
            return d
    return cap


def simplicity(w: dict) -> int:
    """Non-zero headings + decimals of every coordinate and of lambda (``w``: x, y, theta lists, lam)."""
    nums = list(w["x"]) + list(w["y"]) + list(w["theta"]) + [w["lam"]]
    return sum(1 for t in w["theta"] if t != 0.0) + sum(_decimals(float(v)) for v in nums)


def _round_up(v: float, d: int) -> float:
    return math.ceil(v * 10 ** d - 1e-9) / 10 ** d


def shrink_witness(w: dict, check, *, lam_max: float = math.inf,
                   settings: ShrinkOptions = ShrinkOptions()) -> ShrunkWitness:
    """Shrink ``w`` ({x, y, theta: lists (N,), lam: float}) while ``check(w') -> assessment`` (an object with
    ``status`` and ``to_dict()``) says "trapped". ``w`` itself is assumed to be a checked witness (it is not
    re-checked). Candidates with lambda >= ``lam_max`` are not tried."""
    cur = {k: (list(map(float, w[k])) if k != "lam" else float(w[k])) for k in ("x", "y", "theta", "lam")}
    steps, tried, n = [], [], 0
    last = None

    def attempt(name, cand) -> bool:
        nonlocal cur, n, last
        if n >= settings.max_checks or cand == cur or not cand["lam"] < lam_max:
            return False
        n += 1
        a = check(cand)
        ok = a.status == "trapped"
        tried.append({"step": name, "status": a.status})
        if ok:
            cur, last = cand, a
            steps.append(name)
        return ok

    def rounded(d):
        return {**cur, **{k: [round(v, d) + 0.0 for v in cur[k]] for k in ("x", "y", "theta")}}   # no -0.0

    # 1. every coordinate rounded to d decimals: start in the middle of the ladder, go coarser on success and
    # finer on failure (near lambda_c the trapping basin is small: coarse rounding often leaves it)
    ladder = sorted(settings.digits)
    mid = len(ladder) // 2
    if attempt(f"coordinates rounded to {ladder[mid]} decimals", rounded(ladder[mid])):
        for d in ladder[mid - 1::-1] if mid else []:
            if not attempt(f"coordinates rounded to {d} decimals", rounded(d)):
                break
    else:
        for d in ladder[mid + 1:]:
            if attempt(f"coordinates rounded to {d} decimals", rounded(d)):
                break
    # 2. fewer non-zero components: the headings set to 0
    attempt("headings set to 0", {**cur, "theta": [0.0] * len(cur["theta"])})
    # 3. lambda rounded up (never below the original)
    for d in settings.lambda_digits:
        lam = _round_up(cur["lam"], d)
        if lam < lam_max and attempt(f"lambda rounded up to {d} decimals ({lam:g})", {**cur, "lam": lam}):
            break
    return ShrunkWitness(dict(w), cur, tuple(steps), tuple(tried), n, simplicity(w), simplicity(cur),
                         last.to_dict() if last is not None else {})
