"""The detection grid of the CVODES engine: output times refined into event-check points."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class DetectionGrid:
    """Detection points ``tf`` (K,), t = 0 first, and which of them are output times (``record`` (K,) bool).

    Every output interval is split into ``substeps`` equal pieces; the output times themselves are
    kept exactly (not rounded sums).
    """

    tf: np.ndarray
    record: np.ndarray

    @classmethod
    def of(cls, tout: np.ndarray, substeps: int) -> DetectionGrid:
        starts = np.concatenate([[0.0], tout])
        starts = starts[np.concatenate([[True], np.diff(starts) > 0])]
        frac = np.arange(1, substeps + 1) / substeps
        fine = starts[:-1, None] + (starts[1:] - starts[:-1])[:, None] * frac[None, :]
        fine[:, -1] = starts[1:]
        tf = np.concatenate([[0.0], fine.reshape(-1)])
        return cls(tf, np.isin(tf, tout))

    @property
    def t_end(self) -> float:
        return float(self.tf[-1])

    def at(self, t: float, k: int) -> bool:
        """``t`` is the grid point ``k`` (to rounding of the horizon)."""
        return math.isclose(t, self.tf[k], rel_tol=0, abs_tol=1e-14 * max(1.0, self.t_end))

    def uniform_run(self, k0: int, limit: int) -> int:
        """How many of the (at most ``limit``) steps after point ``k0`` have the length of the first (>= 1).

        Vectorised: the grid can have 10^5 points.
        """
        h = self.tf[k0 + 1] - self.tf[k0]
        steps = np.diff(self.tf[k0:k0 + limit + 1])
        off = np.flatnonzero(np.abs(steps - h) > 1e-9 * h)
        return max(1, int(off[0]) if off.size else len(steps))
