"""Progress reporting for long runs: a tqdm bar on a TTY, a user callback, or nothing."""
from __future__ import annotations

import sys
from dataclasses import dataclass

from flexflock_base.settings import settings_type


@settings_type("progress")
@dataclass(frozen=True)
class ProgressOptions:
    """``delay_s``: the bar appears only once a run has lasted this long (short runs stay quiet)."""

    delay_s: float = 1.5


PROGRESS = ProgressOptions()


class _Silent:
    def update(self, t: float) -> None:
        pass

    def close(self) -> None:
        pass


class _Callback(_Silent):
    def __init__(self, fn, t_end):
        self.fn, self.t_end = fn, t_end

    def update(self, t: float) -> None:
        self.fn(t, self.t_end)


class _Bar(_Silent):
    def __init__(self, t_end: float, opts: ProgressOptions):
        from tqdm import tqdm  # only when a bar is shown
        self.bar = tqdm(total=t_end, unit="t", delay=opts.delay_s, file=sys.stderr, leave=False,
                        bar_format="{l_bar}{bar}| t = {n:.3g}/{total:.3g} [{elapsed}<{remaining}]")
        self.last = 0.0

    def update(self, t: float) -> None:
        if t > self.last:
            self.bar.update(t - self.last)
            self.last = t

    def close(self) -> None:
        self.bar.close()


def make_progress(progress, t_end: float, opts: ProgressOptions = PROGRESS):
    """None/False: silent; True: tqdm bar if stderr is a TTY; a callable: called as fn(t, t_end)."""
    if callable(progress):
        return _Callback(progress, t_end)
    if progress and sys.stderr.isatty():
        return _Bar(t_end, opts)
    return _Silent()
