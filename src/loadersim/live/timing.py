"""Timing of the live loop: waiting for a deadline, and the statistics of every cycle.

* :func:`wait_until`: sleep until shortly before a deadline, then spin on the monotonic
  clock (``time.perf_counter_ns``): ``time.sleep`` alone overshoots by tens of
  microseconds to milliseconds on a loaded machine; the spin costs a fraction of a core.
* :class:`Histogram`: a measured quantity [us] per cycle in 1-us bins up to 20 ms (and
  its exact maximum), so that percentiles and the maximum of a run of any length come
  out without keeping every sample.
"""

from __future__ import annotations

import time

import numpy as np

__all__ = ["Histogram", "wait_until"]

#: How long before a deadline the loop stops sleeping and spins [ns]: above the usual
#: oversleep of ``time.sleep`` on an idle Linux machine (50-100 us), below a period.
SPIN_NS = 300_000


def wait_until(deadline_ns: int, ready=None) -> bool:
    """Wait until ``deadline_ns`` (``time.perf_counter_ns``), or until ``ready(timeout_s)``
    says input has come (then return True at once). Returns whether input came."""
    while True:
        left = deadline_ns - time.perf_counter_ns()
        if left <= 0:
            return False
        if left > SPIN_NS:
            if ready is not None:
                if ready((left - SPIN_NS) * 1e-9):
                    return True
            else:
                time.sleep((left - SPIN_NS) * 1e-9)
        elif ready is not None and ready(0.0):
            return True


class Histogram:
    """Counts of a per-cycle quantity [us] in 1-us bins from 0 to 20 ms, and its maximum."""

    BINS = 20_000

    def __init__(self) -> None:
        self.counts = np.zeros(self.BINS + 1, dtype=np.int64)  # the last bin: beyond 20 ms
        self.max = 0.0
        self.n = 0

    def add(self, us: float) -> None:
        """Count one value [us] (negative values count as 0)."""
        if us > self.max:
            self.max = us
        i = int(us) if us > 0.0 else 0
        self.counts[i if i < self.BINS else self.BINS] += 1
        self.n += 1

    def quantile(self, p: float) -> float:
        """The p-quantile [us] to the bin (its upper edge); NaN if empty."""
        if self.n == 0:
            return float("nan")
        k = int(np.searchsorted(np.cumsum(self.counts), p * self.n, side="left"))
        return float(min(k + 1, self.max)) if k < self.BINS else self.max

    def beyond(self, us: float) -> int:
        """How many values were at or above ``us`` (to the bin)."""
        return int(self.counts[min(int(us), self.BINS) :].sum())

    def coarse(self, width_us: int = 50, up_to_us: int = 2000) -> list[int]:
        """Counts in bins of ``width_us`` up to ``up_to_us``, and one beyond (for a view)."""
        n = up_to_us // width_us
        bins = self.counts[: n * width_us].reshape(n, width_us).sum(axis=1)
        return [*bins.tolist(), int(self.counts[n * width_us :].sum())]

    def summary(self) -> dict:
        """n, p50, p99, p99.9 and max [us]."""
        return {
            "n": self.n,
            "p50_us": self.quantile(0.5),
            "p99_us": self.quantile(0.99),
            "p999_us": self.quantile(0.999),
            "max_us": self.max if self.n else float("nan"),
        }
