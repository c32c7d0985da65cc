"""Many traces per ``flexflock check`` call: which files the arguments name, and the batch's verdicts.

An argument is a trace file, a ROS 2 bag (a folder with ``metadata.yaml``, an ``.mcap`` or ``.db3`` file), a
folder (its trace files and bags, sorted by name, not recursive) or a glob pattern (``runs/*.csv``; sorted); a
folder or pattern that names no trace is malformed input.
Every trace gets one verdict line and the call one summary table; the exit code is the worst outcome of any
trace, in the order of :data:`SEVERITY` (a failure that names a mistake is less bad than one that does not,
and both worse than a comparison cut short by the reference).
"""
from __future__ import annotations

import glob
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from flexflock_base.errors import InputError
from flexflock_base.limits import LIMITS

from .report import CheckReport

#: suffixes of the trace files a folder or a pattern contributes (besides bags: :func:`.bag.is_bag`)
TRACE_SUFFIXES = (".csv", ".npz")
#: exit code -> rank: the batch exits with the highest-ranked code of its traces (2, malformed input, stops a
#: call before any trace is checked)
SEVERITY = {0: 0, 4: 1, 3: 2, 1: 3}
#: exit code -> the word of the summary table (4: the reference stopped early, or under ``--scheme`` a log none of
#: whose intervals could be checked)
OUTCOME_WORD = {0: "match", 4: "incomplete", 3: "known mistake", 1: "mismatch"}
BATCH_FORMAT, BATCH_VERSION = "flexflock-check-batch", 1


def expand_traces(specs) -> list[str]:
    """The trace files named by ``specs`` (files, folders, glob patterns), in order, each once.

    Raises
    ------
    InputError
        A folder or pattern with no trace file, a name that is none of the three, or more files than
        ``LIMITS.max_traces``.
    """
    from .bag import is_bag

    def trace_like(f: Path) -> bool:
        return is_bag(f) or (f.is_file() and f.suffix.lower() in TRACE_SUFFIXES)

    out: list[str] = []
    for spec in specs:
        p = Path(spec)
        if p.is_dir() and not is_bag(p):
            found = sorted(str(f) for f in p.iterdir() if trace_like(f))
            if not found:
                raise InputError(f"is a directory without trace files ({', '.join(TRACE_SUFFIXES)}) or ROS 2 bags",
                                 source=str(spec), field="TRACE")
        elif p.exists() or not glob.has_magic(str(spec)):
            found = [str(spec)]  # a file or a bag (or a missing name: the reader says so, naming it)
        else:
            found = sorted(f for f in glob.glob(str(spec)) if trace_like(Path(f)))
            if not found:
                raise InputError("pattern matches no trace file", source=str(spec), field="TRACE")
        out.extend(f for f in found if f not in out)
        if len(out) > LIMITS.max_traces:
            raise InputError(f"more than {LIMITS.max_traces} trace files", source=str(spec), field="TRACE")
    return out


def verdict_line(report: CheckReport) -> str:
    """One line: the trace, its exit code and outcome, and where it first diverges or what explains it."""
    fs = report.fixed_step
    code = report.exit_code
    if fs is not None:
        what = {"reference_map": f"the reference's {fs.scheme} map at dt = {fs.dt:g}",
                "known_mistake": f"{fs.mistake} ({fs.scheme} at dt = {fs.dt:g})",
                "neither": (f"neither the reference's nor a known mistake's {fs.scheme} map; first miss at "
                            f"t = {fs.divergence.t:.6g}" if fs.divergence is not None else "no map fits"),
                "unchecked": "no logged interval could be checked (every one spans drops)"}.get(fs.outcome, fs.outcome)
    elif report.outcome == "mismatch":
        d = report.first_divergence
        what = f"first divergence at t = {d.t:.6g}: {d.where} {d.quantity}"
        if report.diagnosis is not None:
            what += f"; diagnosis: {report.diagnosis.best}"
    elif report.outcome == "incomplete":
        what = f"the reference stopped ({report.reference_status}); {report.compared} of {report.n_samples} compared"
    else:
        worst = max((v["ratio"] for v in report.max_errors.values()), default=0.0)
        what = f"largest error/tolerance {worst:.3g}"
    failed = [i.name for i in report.invariants if i.status == "fail"]
    tail = f"; invariants failed: {', '.join(failed)}" if failed else ""
    return f"{report.trace}: {OUTCOME_WORD[code].upper()} (exit {code}): {what}{tail}"


@dataclass(frozen=True)
class BatchResult:
    """The reports of one call, in the order of the traces."""

    scenario: str
    reports: tuple

    @property
    def exit_code(self) -> int:
        return max((r.exit_code for r in self.reports), key=SEVERITY.__getitem__, default=0)

    def lines(self) -> list[str]:
        """One verdict line per trace, then the summary table (count per outcome)."""
        counts = Counter(r.exit_code for r in self.reports)
        out = [verdict_line(r) for r in self.reports]
        out.append(f"summary: {len(self.reports)} traces vs scenario {self.scenario!r}")
        out.append(f"  {'outcome':<14} {'exit':>4} {'traces':>7}")
        out.extend(f"  {OUTCOME_WORD[c]:<14} {c:>4} {counts[c]:>7}" for c in sorted(SEVERITY, key=SEVERITY.get)
                   if counts[c])
        out.append(f"  exit code of the call: {self.exit_code} (the worst outcome)")
        return out

    def to_json(self) -> dict:
        """One record per trace (each the single-trace report), the counts and the call's exit code."""
        counts = Counter(r.exit_code for r in self.reports)
        return {"format": BATCH_FORMAT, "version": BATCH_VERSION, "scenario": self.scenario,
                "records": [r.to_json() for r in self.reports],
                "summary": {OUTCOME_WORD[c]: counts[c] for c in SEVERITY}, "exit_code": self.exit_code}
