"""How long this process has run: the start-up time that ``loadersim live`` prints."""

from __future__ import annotations

import os
import sys
import time

__all__ = ["print_started", "since_launch"]

_IMPORTED = time.monotonic()


def since_launch() -> float:
    """Seconds since this process was started.

    On Linux from the process's start time (``/proc/self/stat``, in clock ticks since
    boot) against ``CLOCK_BOOTTIME``: the interpreter's own start-up and every import
    counted; elsewhere since this module was imported.
    """
    try:
        with open("/proc/self/stat") as f:
            stat = f.read()
        ticks = int(stat[stat.rindex(")") + 2 :].split()[19])  # field 22, starttime
        return time.clock_gettime(time.CLOCK_BOOTTIME) - ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError, AttributeError):
        return time.monotonic() - _IMPORTED


def print_started(what: str = "live") -> None:
    """The start-up line on standard error: ``live: started in 1.23 s`` (launch to now)."""
    print(f"{what}: started in {since_launch():.2f} s", file=sys.stderr, flush=True)
