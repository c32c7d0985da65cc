"""The logged control periods of a trace: the nominal period, the intervals that span dropped messages.

A robot's loop runs at a nominal rate with jittered periods (a few milliseconds at 30 Hz), and a recorder
drops a message now and then: an interval of the log then spans about k nominal periods. The nominal period
is the median interval (robust to the drops as long as fewer than half of the intervals span one); interval
k spans ``max(1, round(h_k / nominal))`` periods.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PeriodStats:
    """The distribution of a trace's sample intervals.

    Attributes
    ----------
    nominal : float
        Median interval (s).
    periods : ndarray (T-1,) int
        Nominal periods each interval spans (1, or k >= 2 where k - 1 messages were dropped).
    single : tuple of float
        Of the intervals spanning one period: (min, 5th percentile, median, 95th percentile, max, std).
    """

    nominal: float
    periods: np.ndarray
    single: tuple

    @property
    def n_intervals(self) -> int:
        return int(self.periods.size)

    @property
    def n_drops(self) -> int:
        """Intervals that span a dropped message (two or more periods)."""
        return int(np.count_nonzero(self.periods > 1))

    def drop_counts(self) -> dict[int, int]:
        """periods spanned -> number of intervals, for the intervals spanning drops."""
        ks, counts = np.unique(self.periods[self.periods > 1], return_counts=True)
        return {int(k): int(c) for k, c in zip(ks, counts)}

    def line(self) -> str:
        lo, p5, med, p95, hi, sd = self.single
        drops = ", ".join(f"{c} of {k} periods" for k, c in self.drop_counts().items()) or "none"
        return (f"logged periods: {self.n_intervals} intervals, nominal {self.nominal:.6g} s; single periods: min "
                f"{lo:.6g}, 5% {p5:.6g}, median {med:.6g}, 95% {p95:.6g}, max {hi:.6g}, std {sd:.3g} s; "
                f"spanning dropped messages: {self.n_drops} ({drops})")

    def to_json(self) -> dict:
        keys = ("min", "p5", "median", "p95", "max", "std")
        return {"intervals": self.n_intervals, "nominal": self.nominal, "spanning_drops": self.n_drops,
                "drops_by_periods": {str(k): c for k, c in self.drop_counts().items()},
                "single_periods": dict(zip(keys, self.single))}


def period_stats(t) -> PeriodStats:
    """The period statistics of the sample times ``t`` (T,), strictly increasing, T >= 2."""
    h = np.diff(np.asarray(t, dtype=float))
    nominal = float(np.median(h))
    k = np.maximum(1, np.rint(h / nominal)).astype(int)
    one = h[k == 1]
    single = tuple(float(v) for v in (*np.percentile(one, [0, 5, 50, 95, 100]), np.std(one)))
    return PeriodStats(nominal, k, single)
