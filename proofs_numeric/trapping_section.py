"""The ledger's ``trapping_classes``: the trapping states of every non-convergence witness, read from the
trajectories the ledger run already saved (``artifacts/*.npz``: no simulation here).

Which witnesses: those of FALSIFIED results of claims that assert convergence (a search of kind "convergence" or
"dichotomy", or a statement of convergence: :data:`CONVERGENCE_CLAIMS`); a saved run that ends converged or
whose final state does not polish into a critical point is listed in ``notes`` with the reason.
"""
from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

from flexflock_base import cache
from proofs_numeric.artifacts import load_trajectory
from proofs_numeric.equilibria.trapping import TRAP, TrappingOptions, asymptotic_state, classify
from proofs_numeric.model.claims import CLAIMS

__all__ = ["CONVERGENCE_CLAIMS", "trapping_section"]

#: claims without a convergence search whose witnesses are runs that should have converged
CONVERGENCE_CLAIMS = frozenset({"sim_switching_converges"})


def _is_convergence_claim(cid: str) -> bool:
    c = CLAIMS.get(cid)
    if c is None:
        return False
    return cid in CONVERGENCE_CLAIMS or (c.search is not None and c.search.kind in ("convergence", "dichotomy"))


def _params(meta: dict) -> dict:
    p = dict(meta.get("params", {}))
    p.setdefault("graph", p.get("kind", "complete"))
    return p


def trapping_section(ledger: dict, ledger_dir, tol: TrappingOptions = TRAP, *, use_cache: bool = True) -> dict:
    """``{"classes": [...], "notes": [...], "n_witnesses": int}`` from ``ledger["artifacts"]["witnesses"]``;
    cached in the per-user cache by the witnesses' content hashes, the tolerances and this package's source."""
    ledger_dir = Path(ledger_dir)
    wits = [(w.get("claim_id"), w.get("path"), w.get("sha256")) for w in (ledger.get("artifacts") or {}).get("witnesses", [])]
    from_thresholds = [(r.get("id"), r.get("lambda")) for t in ledger.get("thresholds") or []
                       for r in t.get("undecided_classes") or []]
    k = cache.key("trapping", wits, from_thresholds, asdict(tol), cache.source_hash(Path(__file__).parent),
                  cache.source_hash(Path(__file__).parent.parent))
    hit = cache.get("trapping", k) if use_cache else None
    if hit is not None:
        return hit
    out = _section(ledger, ledger_dir, tol)
    cache.put("trapping", k, out)
    return out


def _section(ledger: dict, ledger_dir: Path, tol: TrappingOptions) -> dict:
    states, notes, seen = [], [], set()
    for w in (ledger.get("artifacts") or {}).get("witnesses", []):
        if w.get("key") != "scenario" or not _is_convergence_claim(w.get("claim_id", "")):
            continue
        if w["path"] in seen:
            continue
        seen.add(w["path"])
        try:
            tr = load_trajectory(ledger_dir / w["path"], w.get("sha256"))
        except Exception as exc:  # noqa: BLE001  (a damaged artifact is a note, never a crash)
            notes.append(f"{w['claim_id']} ({w['path']}): not read: {type(exc).__name__}: {exc}")
            continue
        source = {"claim": w["claim_id"], "checker": w.get("checker", ""), "artifact": w["path"]}
        st = asymptotic_state(tr, _params(tr.meta), source, tol)
        if st is None:
            notes.append(f"{w['claim_id']} ({w['path']}): the saved run ends converged or without edges")
            continue
        states.append(st)
    classes, more = classify(states, tol)
    rows = [c.to_dict() for c in classes]
    return {"classes": rows + threshold_classes(ledger.get("thresholds"), {r["id"] for r in rows}),
            "notes": notes + more, "n_witnesses": len(states)}


def threshold_classes(thresholds, known_ids: set) -> list:
    """The classes the threshold bisections found from their own screens (``undecided_classes`` of each
    entry: end states polished into critical points, certified and continued there; no simulation here), those
    not already among the witnesses' classes, each with where it came from and how many undecided starts it
    decided (``undecided_classified``)."""
    out, seen = [], set(known_ids)
    for t in thresholds or []:
        for row in t.get("undecided_classes") or []:
            if row.get("id") in seen or "description" not in row:
                continue
            seen.add(row["id"])
            where = f"{t.get('claim')} N = {t.get('n')}, {t.get('field')}"
            out.append(dict(row, source=f"threshold bisection's screen ({where}): end states of its trapped starts",
                            undecided_decided=(t.get("undecided_classified") or {}).get(row["id"], {})))
    return out
