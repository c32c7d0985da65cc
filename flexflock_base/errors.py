"""Exceptions shared by every flexflock package.

``FlexflockError`` is the root. ``InputError`` carries the file, field and problem so that the
CLI can print one line and exit with code 2 (never a traceback).
"""
from __future__ import annotations


class FlexflockError(Exception):
    """Root of all flexflock errors."""


class InvalidArgument(FlexflockError, ValueError):
    """A caller passed an argument that can never be valid (validated early, Hypothesis-style)."""


class InputError(FlexflockError):
    """Malformed user data (scenario, trace, state, field expression).

    Parameters
    ----------
    problem : str
        What is wrong, in a few words.
    source : str, optional
        File name (or ``"<field>"`` for command-line text).
    field : str, optional
        Key, column or row that is wrong.
    """

    def __init__(self, problem: str, *, source: str | None = None, field: str | None = None):
        self.problem = problem
        self.source = source
        self.field = field
        super().__init__(self.one_line())

    def one_line(self) -> str:
        parts = [p for p in (self.source, self.field) if p]
        where = ": ".join(parts)
        return f"{where}: {self.problem}" if where else self.problem


class WorkerLost(FlexflockError):
    """A cluster gave up on a task: its worker died more often than the scheduler allows (Dask's
    ``KilledWorker``). The run ends with one line and exit code 1; nothing it would have written is written."""
