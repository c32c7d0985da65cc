"""``flexflock replay WITNESS``: re-run one witness and say whether its violation is confirmed.

WITNESS is the JSON record the witness writer saved (``out/witnesses/NAME.json``), or a scenario TOML
with ``--claim``. Prints the claim, the violated quantity, its value against the bound and the verdict.
Exit code 1 when the violation is confirmed (re-run at ``REPLAY.tight_factor`` x tighter tolerances, and
for convergence claims by the drift rule on the longer horizon), 0 when it is not, 2 on bad input.
"""
from __future__ import annotations

import json
from pathlib import Path

from flexflock_base.errors import InputError
from flexflock_ref import load_scenario, simulate

from .campaign_tasks import violation_confirmed
from .claims import CLAIMS
from .invariants import InvariantResult, check_trace, convergence
from .robustness import run_claim
from .rules import REPLAY

__all__ = ["add_arguments", "replay", "run"]


def add_arguments(p) -> None:
    p.add_argument("witness", help="witness record (JSON written by verify/falsify) or a scenario TOML")
    p.add_argument("--claim", help="claim id (needed for a TOML; overrides the record's claim)")


def _record(path: Path) -> dict:
    if not path.is_file():
        raise InputError("no such file", source=str(path))
    if path.suffix == ".toml":
        return {"scenario_path": str(path)}
    try:
        rec = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise InputError(f"not valid JSON: {exc.msg}", source=str(path)) from None
    if not isinstance(rec, dict) or not isinstance(rec.get("scenario_path"), str):
        raise InputError("missing text field", source=str(path), field="scenario_path")
    return rec


def _claim_id(rec: dict, override: str | None, src: str) -> str:
    cid = override or rec.get("claim")
    if not isinstance(cid, str):
        raise InputError("no claim id: give --claim", source=src, field="claim")
    # trace witnesses of the comparison claim are saved as <claim>_flexible / _standard
    for suffix in ("_flexible", "_standard", "_shrunk"):
        if cid not in CLAIMS and cid.endswith(suffix):
            cid = cid[: -len(suffix)]
    if cid not in CLAIMS:
        raise InputError(f"unknown claim {cid!r}", source=src, field="claim")
    return cid


def _not_confirmed(r: InvariantResult) -> InvariantResult:
    """A non-converged run that the drift rule calls slow: not a confirmed violation."""
    return InvariantResult(r.name, True, r.margin, r.detail + " (slow: not confirmed by the drift rule)", r.where)


def replay(rec: dict, cid: str) -> dict:
    """Re-run the witness; returns claim, quantity, value, bound, confirmed."""
    sc = load_scenario(rec["scenario_path"])
    claim = CLAIMS[cid]
    if claim.search is not None:
        m = run_claim(claim, sc, tight=True)
        confirmed, details, _n = violation_confirmed(claim, sc, tight=True) if m.violated else (False, {}, 0)
        return {"claim": cid, "statement": claim.statement, "quantity": f"robustness of {claim.search.measure}",
                "value": m.robustness, "bound": "must be >= 0", "values": m.values, "confirmation": details,
                "confirmed": bool(m.violated and confirmed)}
    check = rec.get("invariant", rec.get("check"))
    if isinstance(check, str) and "drifting" in check:   # records written before "invariant" was stored
        check = "converged"
    tr = simulate(sc, rtol=sc.rtol / REPLAY.tight_factor, atol=sc.atol / REPLAY.tight_factor)
    res = check_trace(tr, sc)
    if check == "converged":   # the file holds the confirmation horizon: the drift rule on [T, 3T]
        res["converged"] = convergence(tr, t0=sc.t_end / REPLAY.confirm_factor)
        res["converged"] = res["converged"] if res["converged"].holds or \
            res["converged"].where.get("kind") == "drift" else _not_confirmed(res["converged"])
    if check not in res:
        raise InputError(f"the record names no trace check of this claim ({check!r})", source="<witness>",
                         field="check")
    r = res[check]
    return {"claim": cid, "statement": claim.statement, "quantity": f"margin of trace check {check}",
            "value": r.margin, "bound": "must be > 0", "values": {"detail": r.detail}, "confirmation": {},
            "confirmed": not r.holds}


def run(args) -> int:
    path = Path(args.witness)
    rec = _record(path)
    cid = _claim_id(rec, args.claim, str(path))
    out = replay(rec, cid)
    print(f"claim      {out['claim']}: {out['statement']}")
    print(f"quantity   {out['quantity']} = {out['value']:.6g} ({out['bound']})")
    for k, v in out["values"].items():
        print(f"           {k} = {v}")
    print(f"verdict    {'violation CONFIRMED' if out['confirmed'] else 'violation not confirmed'} "
          f"(replayed at {REPLAY.tight_factor:g}x tighter tolerances)")
    return 1 if out["confirmed"] else 0
