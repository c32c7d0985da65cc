"""``flexflock replay WITNESS``: re-run one witness and say whether its violation is confirmed.

WITNESS is the JSON record the witness writer saved (``out/witnesses/NAME.json``), or a scenario TOML
with ``--claim``; ``--json [PATH]`` also gives the result as JSON. Prints the claim, the violated quantity, its value against the bound and the verdict.
Exit code 1 when the violation is confirmed (re-run at ``REPLAY.tight_factor`` x tighter tolerances, and
for convergence claims by the drift rule on the longer horizon), 0 when it is not, 2 on bad input.
"""
from __future__ import annotations

from pathlib import Path

from flexflock_base.commandline import SRC, STDOUT, add_json, emit_json, json_target
from flexflock_base.errors import InputError
from flexflock_base.inputs import load_json, read_text
from flexflock_ref import load_scenario, simulate
from proofs_numeric.core.rules import REPLAY
from proofs_numeric.measures.invariants import InvariantResult, check_trace, convergence
from proofs_numeric.measures.robustness import run_claim
from proofs_numeric.model.claims import CLAIMS
from proofs_numeric.searches.campaign_tasks import violation_confirmed

__all__ = ["add_arguments", "replay", "run"]


def add_arguments(p) -> None:
    p.add_argument("witness", help="witness record (JSON written by verify/falsify) or a scenario TOML")
    p.add_argument("--claim", help="claim id (needed for a TOML; overrides the record's claim)")
    add_json(p, "the replay result")


#: optional text fields of a witness record (the invariant a trace witness broke; older records say check)
_TEXT_FIELDS = ("claim", "invariant", "check")


def _record(path: Path) -> dict:
    """The witness record at ``path``: read as data within the limits, its fields checked."""
    src = str(path)
    if not path.exists():
        raise InputError("no such file", source=src)
    if path.is_dir():
        raise InputError("is a directory, expected a witness record (.json) or a scenario (.toml)", source=src)
    if path.suffix == ".toml":
        return {"scenario_path": src}
    if path.suffix != ".json":
        raise InputError("expected a witness record (.json) or a scenario (.toml)", source=src)
    rec = load_json(read_text(path, what="witness record (JSON)"), src)
    if not isinstance(rec, dict):
        raise InputError(f"expected a JSON object, got {type(rec).__name__}", source=src)
    scen = rec.get("scenario_path")
    if scen is None:
        raise InputError("missing (the witness's scenario TOML)", source=src, field="scenario_path")
    if not isinstance(scen, str) or not scen.strip():
        raise InputError(f"expected a file name, got {type(scen).__name__} {scen!r:.40}", source=src,
                         field="scenario_path")
    for key in _TEXT_FIELDS:
        if key in rec and not isinstance(rec[key], str):
            raise InputError(f"expected text, got {type(rec[key]).__name__}", source=src, field=key)
    # a record names its scenario as written (relative to the folder the run was started in); a moved
    # witness folder still works when the scenario sits beside the record
    beside = path.parent / Path(scen).name
    if not Path(scen).is_file() and beside.is_file():
        rec = dict(rec, scenario_path=str(beside))
    elif not Path(scen).is_file():
        raise InputError(f"the scenario {scen!r} is neither a file nor beside the record", source=src,
                         field="scenario_path")
    return rec


def _claim_id(rec: dict, override: str | None, src: str) -> str:
    if override is not None:
        src, cid, field = SRC, override, "--claim"
    else:
        cid, field = rec.get("claim"), "claim"
    if not isinstance(cid, str):
        raise InputError("no claim id: give --claim", source=src, field="claim")
    # trace witnesses of the comparison claim are saved as <claim>_flexible / _standard
    for suffix in ("_flexible", "_standard", "_shrunk"):
        if cid not in CLAIMS and cid.endswith(suffix):
            cid = cid[: -len(suffix)]
    if cid not in CLAIMS:
        raise InputError(f"unknown claim {cid!r:.60}", source=src, field=field)
    return cid


def _not_confirmed(r: InvariantResult) -> InvariantResult:
    """A non-converged run that the drift rule calls slow: not a confirmed violation."""
    return InvariantResult(r.name, True, r.margin, r.detail + " (slow: not confirmed by the drift rule)", r.where)


#: the names :func:`proofs_numeric.measures.invariants.check_trace` returns
#: (tests/proofs_numeric/cli/test_replay.py keeps them in sync), so a record naming none of them is refused
#: before the run
TRACE_CHECKS = ("V_nonincreasing_between", "V_nonincreasing_across", "mu_in_range", "no_edge_lost", "s_in_bounds",
                "converged", "bounded_growth", "positions_settled", "d_settled")


def _trace_check(rec: dict, src: str) -> str:
    check = rec.get("invariant", rec.get("check"))
    if isinstance(check, str) and "drifting" in check:   # records written before "invariant" was stored
        check = "converged"
    if check not in TRACE_CHECKS:
        shown = "missing" if check is None else f"{check!r:.60} is not a trace check"
        raise InputError(f"{shown} (known: {', '.join(TRACE_CHECKS)})", source=src, field="invariant")
    return check


def replay(rec: dict, cid: str, src: str = "<witness>") -> dict:
    """Re-run the witness; returns claim, quantity, value, bound, confirmed."""
    claim = CLAIMS[cid]
    check = _trace_check(rec, src) if claim.search is None else None
    sc = load_scenario(rec["scenario_path"])
    if claim.search is not None:
        m = run_claim(claim, sc, tight=True)
        confirmed, details, _n = violation_confirmed(claim, sc, tight=True) if m.violated else (False, {}, 0)
        return {"claim": cid, "statement": claim.statement, "quantity": f"robustness of {claim.search.measure}",
                "value": m.robustness, "bound": "must be >= 0", "values": m.values, "confirmation": details,
                "confirmed": bool(m.violated and confirmed)}
    tr = simulate(sc, rtol=sc.rtol / REPLAY.tight_factor, atol=sc.atol / REPLAY.tight_factor)
    res = check_trace(tr, sc)
    if check == "converged":   # the file holds the confirmation horizon: the drift rule on [T, 3T]
        res["converged"] = convergence(tr, t0=sc.t_end / REPLAY.confirm_factor)
        res["converged"] = res["converged"] if res["converged"].holds or \
            res["converged"].where.get("kind") == "drift" else _not_confirmed(res["converged"])
    r = res[check]
    return {"claim": cid, "statement": claim.statement, "quantity": f"margin of trace check {check}",
            "value": r.margin, "bound": "must be > 0", "values": {"detail": r.detail}, "confirmation": {},
            "confirmed": not r.holds}


def run(args) -> int:
    path = Path(args.witness)
    target = json_target(args.json)
    rec = _record(path)
    cid = _claim_id(rec, args.claim, str(path))
    out = replay(rec, cid, str(path))
    emit_json(out, target)
    if target == STDOUT:
        return 1 if out["confirmed"] else 0
    print(f"claim      {out['claim']}: {out['statement']}")
    print(f"quantity   {out['quantity']} = {out['value']:.6g} ({out['bound']})")
    for k, v in out["values"].items():
        print(f"           {k} = {v}")
    print(f"verdict    {'violation CONFIRMED' if out['confirmed'] else 'violation not confirmed'} "
          f"(replayed at {REPLAY.tight_factor:g}x tighter tolerances)")
    return 1 if out["confirmed"] else 0
