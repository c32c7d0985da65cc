"""The witness a threshold rests on (the hit at lambda_c_lo), shrunk (:mod:`.shrink`) and re-checked by the same
decider: the tight-tolerance replay on [0, replay_factor T] with the trap rule (:func:`.trapped_runs.confirm_trapped`).

For a switching problem a candidate must still satisfy the claim's hypothesis G(t0) connected (rounded positions
can disconnect the initial radius graph); one that does not is "invalid" and not kept.
"""
from __future__ import annotations

import math

import numpy as np

from flexflock_ref.graph import gradient_points, initial_edges, is_connected
from proofs_numeric.core.rules import TrapAssessment
from proofs_numeric.searches.shrink import ShrinkOptions, shrink_witness
from proofs_numeric.searches.trapped_runs import confirm_trapped

__all__ = ["admissible", "lo_witness", "shrink_threshold_witness"]

SHRINK_DEFAULT = ShrinkOptions()


def _lo_step(th: dict) -> dict | None:
    if th.get("lo_source") != "witness":
        return None
    lo = th["lambda_c_lo"]
    hit = th.get("above") if (th.get("above") or {}).get("hit") else None
    step = hit or next((s for s in th.get("steps", []) if s["hit"] and s["lam"] == lo and s.get("witness_u")), None)
    return step if step is not None and step.get("witness_u") else None


def lo_witness(problem, th: dict) -> dict | None:
    """{x, y, theta, lam} of the replayed hit at ``th["lambda_c_lo"]`` (a :meth:`Threshold.to_dict`), or None when
    the lower end is the feasibility theorem's."""
    step = _lo_step(th)
    if step is None:
        return None
    sc = problem.batch.scenario(step["witness_u"], th["lambda_c_lo"])
    return {"x": list(sc.x), "y": list(sc.y), "theta": list(sc.theta), "lam": float(th["lambda_c_lo"])}


def _scenario(problem, w: dict):
    return problem.batch.base.with_overrides(lam=float(w["lam"]), x=list(w["x"]), y=list(w["y"]),
                                             theta=list(w["theta"]))


def _invalid() -> TrapAssessment:
    return TrapAssessment("invalid: initial graph not connected", math.nan, math.nan, math.nan, math.inf,
                          -math.inf, 0.0)


def admissible(sc) -> TrapAssessment | None:
    """None when ``sc`` satisfies the switching claim's hypothesis G(t0) connected (always for other graphs), else
    the "invalid" assessment."""
    if sc.graph == "radius":
        e0 = initial_edges(sc, gradient_points(sc.field, np.asarray(sc.x), np.asarray(sc.y)))
        if not e0 or not is_connected(sc.n, np.asarray(e0)):
            return _invalid()
    return None


def _check(problem):
    def check(w: dict):
        sc = _scenario(problem, w)
        bad = admissible(sc)
        return bad if bad is not None else confirm_trapped(sc, problem.T, problem.rule)
    return check


def shrink_threshold_witness(problem, th: dict, settings: ShrinkOptions = SHRINK_DEFAULT) -> dict | None:
    """The lo witness of ``th`` shrunk (lambda rounded up only below ``lambda_c_hi``); None without one."""
    w = lo_witness(problem, th)
    if w is None:
        return None
    if ((_lo_step(th) or {}).get("witness") or {}).get("confirmed_by") == "class":
        # confirmed by its class on the long replay (.class_confirm): the 30 T trap rule the shrink re-checks with
        # cannot confirm it, and where it does it reads a metastable plateau on the way (seen at N = 5, cubic:
        # m = 0.06 to 28 T, then a fall to e* = 0.0014), so a shrunk start would rest on a weaker decider
        return {"original": w, "shrunk": None, "steps": [], "tried": [], "checks": 0, "assessment": {},
                "reason": "not shrunk: the witness is confirmed by its trapping class on the long replay, which the "
                          "shrink's decider (the trap rule on 30 T) does not apply"}
    out = shrink_witness(w, _check(problem), lam_max=th["lambda_c_hi"], settings=settings)
    return out.to_dict()
