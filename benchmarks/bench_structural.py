"""Proof by structure (one generic edge) against the instance comparison (P3 and K3), for the same links.

Both decide the same question for each link of the identities that issue 17 found "numeric only": the
baseline is :func:`analysis.compare.compare` on the two graph instances (numeric screen, sympy on the expanded
instance expression, random points), the candidate :func:`analysis.structural.prove_link`. Prints the seconds
of each and their ratio. ``--potential log_barrier`` adds the barrier (the baseline then takes minutes).

    python benchmarks/bench_structural.py [--potential quadratic|log_barrier]
"""
from __future__ import annotations

import argparse
import time

from analysis.compare import compare
from analysis.instance import standard_instances
from analysis.model import build_model
from analysis.printed import EQUATIONS
from analysis.structural import prove_link

LABELS = ("mu_dot", "e_dot", "v_dot_expres", "V_dot", "V_dot_conn", "X_dot", "term_1_1~agent_sum",
          "V_dot_final~agent_sum", "V_dot_X_part")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--potential", default="quadratic", choices=["quadratic", "log_barrier"])
    pot = ap.parse_args().potential
    model = build_model("cubic", "asp", pot)
    insts = standard_instances(model)
    total_s = total_b = 0.0
    print(f"{'link':44s} {'structure s':>11s} {'P3+K3 s':>9s} {'ratio':>7s}")
    for eq in EQUATIONS:
        if eq.label not in LABELS or pot not in eq.potentials:
            continue
        conv = "ordered" if eq.uses_convention else "n/a"
        for (n0, a), (n1, b) in zip(eq.sides, eq.sides[1:]):
            t = time.perf_counter()
            ok = prove_link(a, b, model, conv).proved
            ts = time.perf_counter() - t
            t = time.perf_counter()
            for inst in insts:
                compare(a(inst, "ordered"), b(inst, "ordered"), inst)
            tb = time.perf_counter() - t
            total_s, total_b = total_s + ts, total_b + tb
            name = f"{eq.label}: {n0} = {n1}"[:44]
            print(f"{name:44s} {ts:11.2f} {tb:9.2f} {tb / max(ts, 1e-9):7.1f}{'' if ok else '  (not proved)'}")
    print(f"{'total':44s} {total_s:11.2f} {total_b:9.2f} {total_b / max(total_s, 1e-9):7.1f}")


if __name__ == "__main__":
    main()
