"""Small helpers shared by the benchmark suites."""

from __future__ import annotations

import resource
import time
from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class Measurement:
    """One benchmark figure with the baseline it is compared to.

    ``rate`` and ``baseline_rate`` are in ``unit`` (for example "poses/s");
    ``ratio`` is rate / baseline_rate (>1: faster than the baseline). For
    durations (``unit`` "s"), ``ratio`` is baseline / value.
    """

    name: str
    value: float
    unit: str
    baseline: str = ""
    baseline_value: float = float("nan")
    goal: str = ""
    note: str = ""

    @property
    def ratio(self) -> float:
        if self.unit == "s":
            return self.baseline_value / self.value
        return self.value / self.baseline_value

    def as_dict(self) -> dict:
        return {
            "name": self.name,
            "value": self.value,
            "unit": self.unit,
            "baseline": self.baseline,
            "baseline_value": self.baseline_value,
            "ratio": self.ratio,
            "goal": self.goal,
            "note": self.note,
        }


def timed(fn: Callable[[], object], repeat: int = 3) -> float:
    """Best wall-clock time of ``repeat`` calls of ``fn`` [s] (best: least disturbed)."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def proc_status_mb(field: str) -> float:
    """A memory figure of this process from Linux's /proc/self/status [MB] (NaN elsewhere).

    Parameters
    ----------
    field : str
        ``"VmRSS"`` (resident now), ``"VmHWM"`` (its peak) ...

    Returns
    -------
    float
    """
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(field + ":"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float("nan")


def peak_memory_mb() -> float:
    """Peak resident memory of this process so far [MB] (Linux ru_maxrss is in KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def format_table(rows: list[Measurement]) -> str:
    """A plain-text table of measurements: value, baseline and their ratio."""
    lines = [f"{'benchmark':52s} {'value':>22s} {'baseline':>22s} {'ratio':>9s}"]
    for m in rows:
        value = f"{m.value:.4g} {m.unit}"
        base = f"{m.baseline_value:.4g} {m.unit}" if m.baseline else ""
        ratio = f"{m.ratio:.1f}x" if m.baseline else ""
        lines.append(f"{m.name:52s} {value:>22s} {base:>22s} {ratio:>9s}")
        for label, text in (("baseline", m.baseline), ("goal", m.goal), ("note", m.note)):
            if text:
                lines.append(f"    {label}: {text}")
    return "\n".join(lines)
