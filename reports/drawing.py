"""Figures drawn side by side: the report's figure builders queued as jobs, run in worker processes, and their
results put where the report expects them, in queue order.

Drawing is most of a report's time (matplotlib's layout and text), and every figure is a pure function of arrays the main process already
loaded, so the jobs run in a process pool. Below :attr:`DrawingOptions.min_jobs` jobs (a test's small
ledger) they run here: starting workers would cost more than it saves. Either way the figures are the same
bytes (each builder is deterministic and sets its own style).
"""
from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field

from flexflock_base.interrupts import spawn_with_sigint_ignored

__all__ = ["DrawingOptions", "FigureQueue"]


@dataclass(frozen=True)
class DrawingOptions:
    """How figures are drawn.

    Attributes
    ----------
    workers : int
        Worker processes (1: draw in this process). Default: the CPUs this process may use, at most 4.
    min_jobs : int
        Fewer queued figures than this are drawn in this process.
    """

    workers: int = field(default_factory=lambda: max(1, min(4, len(os.sched_getaffinity(0)))))
    min_jobs: int = 8


@dataclass
class _Job:
    fn: Callable
    args: tuple
    place: Callable          #: place(result): put the figure (or group) where the report wants it
    on_error: Callable | None  #: on_error(exc): say why it is missing; None: the error propagates


class FigureQueue:
    """Figure jobs in the order the report lists them; :meth:`draw` runs them and places the results."""

    def __init__(self, opts: DrawingOptions = DrawingOptions()):
        self.opts = opts
        self._jobs: list[_Job] = []
        self._pool: ProcessPoolExecutor | None = None

    def warm(self) -> None:
        """Start the worker processes now, for a caller that knows many figures will come: their start and
        imports (matplotlib) then overlap the caller's work before :meth:`draw`."""
        if self.opts.workers > 1 and self._pool is None:
            self._pool = _new_pool(self.opts.workers)
            for _ in range(self.opts.workers):
                self._pool.submit(_warm_up)

    def close(self) -> None:
        """Stop the worker processes (if any); :meth:`draw` does it too."""
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def add(self, fn: Callable, *args, place: Callable, on_error: Callable | None = None) -> None:
        """Queue ``fn(*args)`` (a module-level builder: it is sent to a worker by reference)."""
        self._jobs.append(_Job(fn, args, place, on_error))

    def __len__(self) -> int:
        return len(self._jobs)

    def draw(self) -> None:
        """Run every queued job; place each result (or report its error) in queue order."""
        jobs, self._jobs = self._jobs, []
        try:
            if self._pool is None and self.opts.workers > 1 and len(jobs) >= self.opts.min_jobs:
                self._pool = _new_pool(min(self.opts.workers, len(jobs)))
            if self._pool is not None and jobs:
                futures = [self._pool.submit(j.fn, *j.args) for j in jobs]
                outcomes = [_outcome(f.result) for f in futures]
            else:
                outcomes = [_outcome(lambda j=j: j.fn(*j.args)) for j in jobs]
        finally:
            self.close()
        for job, (ok, value) in zip(jobs, outcomes):
            if ok:
                job.place(value)
            elif job.on_error is not None:
                job.on_error(value)
            else:
                raise value


def _new_pool(workers: int) -> ProcessPoolExecutor:
    # spawn, not fork: the caller may hold threads (a fork would copy their locks mid-use); under the command
    # line the workers start with SIGINT ignored (a Ctrl-C ends the command, which ends them: no traceback each)
    spawn_with_sigint_ignored()
    return ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"))


def _warm_up() -> None:
    """Import what the figure builders use (run once per worker by :meth:`FigureQueue.warm`)."""
    import matplotlib.pyplot  # noqa: F401

    from . import figures, paperfigs, scale, witnessfigs  # noqa: F401


def _outcome(call) -> tuple[bool, object]:
    try:
        return True, call()
    except Exception as exc:  # noqa: BLE001  (handed to the job's on_error, or re-raised there)
        return False, exc
