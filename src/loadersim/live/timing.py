"""Timing of the live loop: waiting for a deadline, and the statistics of every cycle.

* :func:`wait_until`: sleep until shortly before a deadline, then spin on the monotonic
  clock (``time.perf_counter_ns``): ``time.sleep`` alone overshoots by tens of
  microseconds to milliseconds on a loaded machine; the spin costs a fraction of a core.
* :class:`Histogram`: a measured quantity [us] per cycle in 1-us bins up to 20 ms (and
  its exact maximum), so that percentiles and the maximum of a run of any length come
  out without keeping every sample.
"""

from __future__ import annotations

import os
import time

import numpy as np

from ..errors import InputError

__all__ = ["Histogram", "realtime_begin", "realtime_end", "spin_time", "wait_until"]

#: SCHED_FIFO priority of the loop's thread with ``realtime`` (of 1-99: above ordinary
#: real-time helpers, below the kernel's own threads at 99).
REALTIME_PRIORITY = 50

#: How long before a deadline the loop stops sleeping and spins [ns]: above the usual
#: oversleep of ``time.sleep`` on an idle Linux machine (50-100 us), below a period.
SPIN_NS = 300_000


def wait_until(deadline_ns: int, ready=None, spin_ns: int = SPIN_NS) -> bool:
    """Wait until ``deadline_ns`` (``time.perf_counter_ns``), or until ``ready(timeout_s)``
    says input has come (then return True at once): sleep (or wait on ``ready``) until
    ``spin_ns`` before the deadline, then spin. Returns whether input came."""
    while True:
        left = deadline_ns - time.perf_counter_ns()
        if left <= 0:
            return False
        if left > spin_ns:
            if ready is not None:
                if ready((left - spin_ns) * 1e-9):
                    return True
            else:
                time.sleep((left - spin_ns) * 1e-9)
        elif ready is not None and ready(0.0):
            return True


#: Of each period, the fraction a spinning real-time loop (``spin`` with ``realtime``)
#: still sleeps: more than the 5 % Linux keeps from real-time threads
#: (sched_rt_runtime_us 950000 of 1000000), so that it is never throttled (a 50 ms stall).
#: Without ``realtime`` a spinning loop does not sleep at all: a CPU woken from even a
#: short sleep runs the next cycle several times slower on a virtual machine.
SPIN_SLEEP_FRACTION = 0.06


def spin_time(period_ns: int, spin: bool, realtime: bool = False) -> int:
    """How long before each deadline the loop spins [ns]: :data:`SPIN_NS`; with ``spin``
    the whole period, or with ``realtime`` too all of it but :data:`SPIN_SLEEP_FRACTION`."""
    if not spin:
        return SPIN_NS
    return int(period_ns * (1.0 - SPIN_SLEEP_FRACTION)) if realtime else 2 * period_ns


def realtime_begin():
    """Run the calling thread under SCHED_FIFO at :data:`REALTIME_PRIORITY` (Linux; root or
    CAP_SYS_NICE); the previous (policy, priority) to give back to :func:`realtime_end`.
    The kernel keeps 5 % of each second for other tasks (sched_rt_runtime_us), and the
    loop sleeps most of each period, so the rest of the machine goes on."""
    if not hasattr(os, "SCHED_FIFO"):
        raise InputError("--realtime: this system has no SCHED_FIFO; run without it")
    before = (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority)
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(REALTIME_PRIORITY))
    except PermissionError:
        raise InputError(
            "--realtime: not permitted (SCHED_FIFO needs root or CAP_SYS_NICE); run as root "
            "or without --realtime"
        ) from None
    return before


def realtime_end(before) -> None:
    """Give the thread back its scheduling policy and priority."""
    os.sched_setscheduler(0, before[0], os.sched_param(before[1]))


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
