"""Seed spread of the threshold rule (issue 22 item 6): the quick profile's rule for N = 4 and 5 (quadratic
field) with K seeds, one line per (N, seed) with the bracket, its status, simulations and wall time.

    .venv/bin/python benchmarks/seed_spread_thresholds.py --seeds 20261219,1,2,3,4 --json out/seed_spread.json

Brackets of different seeds that do not overlap mean the rule is wrong (a hit that is not a trapped run, or a
clear lambda that is not). Each entry is also written whole beside the JSON (``..._nN_sS.json``, with its steps).
"""
from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

from flexflock_base.atomic import write_json
from proofs_numeric.core.profiles import profile_named
from proofs_numeric.searches.section import THRESHOLD_PROFILES, threshold_entry


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="20261219,1,2,3,4", help="comma-separated base seeds")
    ap.add_argument("--ns", default="4,5")
    ap.add_argument("--profile", default="quick")
    ap.add_argument("--json", default="out/seed_spread.json")
    args = ap.parse_args()
    prof = profile_named(args.profile)
    tp = THRESHOLD_PROFILES[prof.name]
    hz = tp.screening_horizon(prof)
    out = Path(args.json)
    rows = []
    for n in (int(s) for s in args.ns.split(",")):
        for s in (int(x) for x in args.seeds.split(",")):
            e = threshold_entry(n, "quadratic", replace(tp, seed=s), hz)
            write_json(out.with_name(f"{out.stem}_n{n}_s{s}.json"), e)
            rows.append({"n": n, "seed": s, "lo": e["lambda_c_lo"], "hi": e["lambda_c_hi"], "status": e["status"],
                         "reason": e["reason"], "sims": e["simulations"], "wall_s": e["wall_s"]})
            print(json.dumps(rows[-1]), flush=True)
            write_json(out, rows)
    for n in sorted({r["n"] for r in rows}):
        rs = [r for r in rows if r["n"] == n]
        lo, hi = max(r["lo"] for r in rs), min(r["hi"] for r in rs)
        print(f"N = {n}: {len(rs)} seeds, brackets {'overlap' if lo <= hi else 'DO NOT overlap'} "
              f"(max lo {lo:.5g}, min hi {hi:.5g})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
