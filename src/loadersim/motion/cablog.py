"""Cab-motion logs: what an IMU on the cab records, read from and written to files.

The home of the log's public names since before issue 11, kept so that existing
imports work: the record and its writer live in :mod:`loadersim.motion.logs`, the
reader in :mod:`loadersim.motion.logread` and the rules a log meets in
:mod:`loadersim.motion.logchecks` (the file format is described in
:mod:`loadersim.motion.logs`).
"""

from __future__ import annotations

from .logchecks import (
    ACC_UNITS,
    GAP_FACTOR,
    JITTER_TOL,
    MAX_BRIDGE,
    MIN_RATE,
    OMEGA_SUSPECT,
    OMEGA_UNITS,
    REQUIRED_COLUMNS,
    TIME_UNITS,
    LogChecks,
    check_file,
    check_record,
    log_read_options,
)
from .logread import (
    csv_columns,
    diagnose_csv,
    open_parquet,
    parquet_columns,
    raise_empty_cell,
    raise_parquet_problem,
    read_log,
    sniff,
)
from .logs import COLUMNS, CabLog, LogWriter, write_log

__all__ = [
    "ACC_UNITS",
    "COLUMNS",
    "GAP_FACTOR",
    "JITTER_TOL",
    "MAX_BRIDGE",
    "MIN_RATE",
    "OMEGA_SUSPECT",
    "OMEGA_UNITS",
    "REQUIRED_COLUMNS",
    "TIME_UNITS",
    "CabLog",
    "LogChecks",
    "LogWriter",
    "check_file",
    "check_record",
    "csv_columns",
    "diagnose_csv",
    "log_read_options",
    "open_parquet",
    "parquet_columns",
    "raise_empty_cell",
    "raise_parquet_problem",
    "read_log",
    "sniff",
    "write_log",
]
