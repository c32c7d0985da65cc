"""Start-up time of the command line: ``flexflock --help`` and ``flexflock CMD --help``.

Prints the median wall time over repeated runs, next to a bare ``python -c pass`` measured in the same run
(the interpreter's own start-up: the floor no command line can go below), and the ratio. Also lists which
project modules each ``CMD --help`` imported, so an import that leaks into the wrong subcommand shows.
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time

from flexflock.cli import COMMANDS

PROJECT = ("flexflock_base", "analysis", "flexflock_ref", "proofs_numeric", "reports", "flexflock")
_PROBE = ("import sys, json; from flexflock.cli import main\n"
          "try:\n    main(sys.argv[1:])\nexcept SystemExit:\n    pass\n"
          f"mods = sorted(m for m in sys.modules if m.split('.')[0] in {PROJECT!r})\n"
          "print(json.dumps(mods), file=sys.stderr)\n")


def timed(cmd, repeat):
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False)
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    floor = timed([sys.executable, "-c", "pass"], args.repeat)
    rows = [("flexflock --help", [sys.executable, "-m", "flexflock", "--help"], [])]
    rows += [(f"flexflock {c} --help", [sys.executable, "-m", "flexflock", c, "--help"], [c]) for c in COMMANDS]
    print(f"{'command':<32} {'median s':>9} {'vs python -c pass':>18}  project modules imported")
    print(f"{'python -c pass':<32} {floor:9.3f} {1.0:17.1f}x")
    for label, cmd, sub in rows:
        t = timed(cmd, args.repeat)
        probe = subprocess.run([sys.executable, "-c", _PROBE, *sub, "--help"], capture_output=True, text=True,
                               check=False)
        mods = json.loads(probe.stderr.strip().splitlines()[-1]) if probe.stderr.strip() else []
        owners = sorted({m.split(".")[0] + ("." + m.split(".")[1] if m.count(".") else "") for m in mods
                         if not m.startswith("flexflock.") and m != "flexflock"})
        print(f"{label:<32} {t:9.3f} {t / floor:17.1f}x  {len(mods)}: {', '.join(owners)[:90]}")
    print("target: flexflock --help within 0.3 s")


if __name__ == "__main__":
    main()
