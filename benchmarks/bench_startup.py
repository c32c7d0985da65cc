"""Time to the first answer: whole-process times of the commands a user runs first, beside yardsticks.

Run: ``python benchmarks/bench_startup.py [--repeat 3] [--separate 10] [--traces 100]``. Prints the median
wall time (over ``--repeat`` runs, after one warm-up run so the per-user cache is warm) of

* a malformed scenario refused (``flexflock simulate BAD.toml``, exit 2) against ``python -c "import numpy"``;
* ``flexflock simulate`` of the N = 5 paper scenario and ``flexflock check`` of one Euler trace
  (``--scheme euler``) against ``python -c "import numpy, casadi"``;
* ``flexflock check`` of ``--traces`` traces in one call against as many separate calls (the separate calls
  are measured on ``--separate`` of them and scaled up, stated in the table; ``--separate`` = ``--traces``
  measures them all);

each ratio beside its target (issue 24; judged on the wall times; children run with bytecode caching, as an
installed copy does, whatever ``PYTHONDONTWRITEBYTECODE`` says), with the CPU seconds (user + system of the
child process) beside them: on a machine shared with other work the wall time includes waiting for a core, the
CPU time does not. Then the top entries of ``python -X importtime`` (cumulative) of the simulate and check
commands. Nothing here asserts a time. The traces are the reference's own forward-Euler
map of the scenario (``flexflock_ref.oracle.stepping.reference_rollout``), written as wide CSV.
"""
from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SCENARIO = "paper_static_asp_cubic"
DT, STEPS = 0.05, 60
BAD_TOML = '[model]\nfield = "cubic"\nlambda = "large"\n[initial]\nx = [0.0, 1.0]\ny = [0.0, 1.0]\ntheta = [0.0, 0.0]\n'
#: name -> (target ratio, "within" (time <= ratio x yardstick) or "faster" (speed-up >= ratio))
TARGETS = {"malformed": (2.0, "within"), "simulate": (3.0, "within"), "check1": (3.0, "within"),
           "many": (20.0, "faster")}


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


#: CPU seconds (user + system) of the last :func:`_run`: on a machine shared with other work the wall time
#: waits for a core, the CPU time does not
LAST_CPU = [0.0]


#: the children run as on a user's machine: with bytecode caching (an environment that turns it off makes every
#: process compile the project's sources again, a cost no installed copy pays)
ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def _run(cmd, expect=None, code=None) -> float:
    t0, c0 = time.perf_counter(), _cpu()
    p = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, check=False, env=ENV)
    dt = time.perf_counter() - t0
    LAST_CPU[0] = _cpu() - c0
    if expect is not None and p.returncode not in expect:
        raise SystemExit(f"bench_startup: {' '.join(map(str, cmd[:6]))} ... exited {p.returncode}: "
                         f"{p.stderr.strip()[-400:]}")
    if code is not None:
        code.append(p.returncode)
    return dt


def timed(cmd, repeat, expect=(0,), warm=True) -> tuple[float, float]:
    """Median wall and median CPU seconds of ``repeat`` runs (after one warm-up run)."""
    if warm:
        _run(cmd, expect)
    walls, cpus = [], []
    for _ in range(repeat):
        walls.append(_run(cmd, expect))
        cpus.append(LAST_CPU[0])
    return statistics.median(walls), statistics.median(cpus)


def write_traces(folder: Path, count: int) -> list[Path]:
    """``count`` forward-Euler traces of the scenario (lengths STEPS .. STEPS + 9 steps), as wide CSV."""
    import numpy as np

    from flexflock_ref.oracle.stepping import reference_rollout
    from flexflock_ref.oracle.view import load_view

    view = load_view(SCENARIO)
    roll = reference_rollout(view, "euler", DT, 1, STEPS + 9)
    n = view.n
    cols = ["t"] + [f"{q}_{i}" for q in ("x", "y", "theta") for i in range(n)]
    paths = []
    for k in range(count):
        steps = STEPS + k % 10
        t = DT * np.arange(steps + 1)
        rows = np.hstack([t[:, None], roll.x[:steps + 1], roll.y[:steps + 1], roll.theta[:steps + 1]])
        p = folder / f"trace_{k:03d}.csv"
        p.write_text(",".join(cols) + "\n" + "\n".join(",".join(repr(float(v)) for v in r) for r in rows) + "\n")
        paths.append(p)
    return paths


def _parse_importtime(stderr: str) -> list[tuple[float, int, str]]:
    out = []
    for line in stderr.splitlines():
        if not line.startswith("import time:") or "cumulative" in line:
            continue
        body = line[len("import time:"):]
        _self_us, cum_us, name = body.split("|")
        out.append((int(cum_us) / 1e6, len(name) - len(name.lstrip()), name.strip()))
    return out


def top_imports(cmd, top: int) -> list[str]:
    p = subprocess.run([cmd[0], "-X", "importtime", *cmd[1:]], capture_output=True, text=True, check=False, env=ENV)
    rows = _parse_importtime(p.stderr)
    heavy = [r for r in rows if r[2].split(".")[0] in ("sympy", "scipy", "casadi", "numpy", "analysis",
                                                       "flexflock_ref", "proofs_numeric", "matplotlib")]
    pick = sorted(heavy, key=lambda r: -r[0])[:top]
    total = sum(r[0] for r in rows if r[1] == 1)  # top-level imports (indent 1) add up to the import time
    return [f"    {cum:7.3f} s  {name}" for cum, _, name in pick] + [f"    {total:7.3f} s  (all imports)"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--traces", type=int, default=100)
    ap.add_argument("--separate", type=int, default=10, help="separate check calls actually timed (scaled up)")
    ap.add_argument("--top", type=int, default=8)
    args = ap.parse_args()
    ff = [sys.executable, "-m", "flexflock"]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        bad = tmp / "bad.toml"
        bad.write_text(BAD_TOML)
        traces = write_traces(tmp, args.traces)
        numpy_t = timed([sys.executable, "-c", "import numpy"], args.repeat)
        casadi_t = timed([sys.executable, "-c", "import numpy, casadi"], args.repeat)
        simulate_cmd = [*ff, "simulate", SCENARIO, "-o", str(tmp / "run.npz"), "--no-progress"]
        check1_cmd = [*ff, "check", str(traces[0]), "--scenario", SCENARIO, "--scheme", "euler"]
        rows = {
            "malformed": ("malformed scenario refused", timed([*ff, "simulate", str(bad), "-o", str(tmp / "b.npz")],
                                                                args.repeat, expect=(2,)), numpy_t),
            "simulate": (f"simulate {SCENARIO} (N = 5)", timed(simulate_cmd, args.repeat), casadi_t),
            "check1": ("check of one Euler trace", timed(check1_cmd, args.repeat, expect=(0,)), casadi_t),
        }
        many_cmd = [*ff, "check", *map(str, traces), "--scenario", SCENARIO, "--scheme", "euler"]
        codes: list = []
        many = (_run(many_cmd, expect=(0, 2), code=codes), LAST_CPU[0])  # exit 2: a check of one trace only
        k = max(1, min(args.separate, args.traces))
        sep = [(_run([*ff, "check", str(p), "--scenario", SCENARIO, "--scheme", "euler"], (0,)), LAST_CPU[0])
               for p in traces[:k]]
        separate = tuple(statistics.median(s[i] for s in sep) * args.traces for i in (0, 1))
        print(f"{'command':<40} {'wall s':>8} {'yardstick':>10} {'ratio':>7} | {'CPU s':>7} {'yardstick':>10} "
              f"{'ratio':>7}  target (on the wall ratio)")
        for label, (t, c) in (('python -c "import numpy"', numpy_t), ('python -c "import numpy, casadi"', casadi_t)):
            print(f"{label:<40} {t:8.3f} {'':>10} {'':>7} | {c:7.3f}")
        for key, (label, (t, c), (base, cbase)) in rows.items():
            target, _ = TARGETS[key]
            print(f"{label:<40} {t:8.3f} {base:10.3f} {t / base:6.2f}x | {c:7.3f} {cbase:10.3f} {c / cbase:6.2f}x  "
                  f"<= {target:g}x: {'met' if t <= target * base else 'NOT met'}")
        speed, cspeed = separate[0] / many[0], separate[1] / max(many[1], 1e-9)
        label = f"check of {args.traces} traces in one call"
        print(f"{label:<40} {many[0]:8.3f} {separate[0]:10.3f} {speed:6.1f}x | {many[1]:7.3f} {separate[1]:10.3f} "
              f"{cspeed:6.1f}x  >= {TARGETS['many'][0]:g}x faster than {args.traces} separate calls ({k} timed, "
              f"median x {args.traces}): {'met' if speed >= TARGETS['many'][0] and codes[0] == 0 else 'NOT met'}"
              f"{'' if codes[0] == 0 else f' (the call exited {codes[0]}: many traces per call not supported)'}")
        for label, cmd in (("simulate", simulate_cmd), ("check", check1_cmd)):
            print(f"python -X importtime, {label}: largest cumulative imports")
            print("\n".join(top_imports(cmd, args.top)))


if __name__ == "__main__":
    main()
