"""Cab-motion logs: what an IMU on the cab records, read from and written to files.

The home of the log's public names since before issue 11, kept so that existing
imports work: the record and its writer live in :mod:`loadersim.motion.logs` (which
also describes the file format), the reader in :mod:`loadersim.motion.logread` and
the rules a log meets in :mod:`loadersim.motion.logchecks` (with the reading options
of :mod:`loadersim.motion.logoptions`); the reader's other public names (``sniff``,
``LogChecks``, ``check_record``, the unit tables, ...) are found in those two modules
through this one too.
"""

from __future__ import annotations

from . import logchecks, logread
from .logread import read_log
from .logs import COLUMNS, CabLog, LogWriter, write_log

__all__ = [
    "COLUMNS",
    "CabLog",
    "LogWriter",
    "read_log",
    "write_log",
]


def __getattr__(name: str):
    """A public name of the reader's modules, looked up where it lives now."""
    for module in (logchecks, logread):
        if not name.startswith("_") and name in module.__dict__:
            return module.__dict__[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
