"""Reading a cab-motion log (CSV or Parquet) into a :class:`~loadersim.motion.logs.CabLog`.

:func:`read_log` finds the columns (:func:`sniff`, the CSV and Parquet parsers and
their cell diagnostics, shared with :mod:`loadersim.motion.logstream`), then checks
and stores the record with :mod:`loadersim.motion.logchecks`.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from .._core._csv import have_arrow as _have_arrow
from .._core._scratch import MemoryColumns
from ..errors import LogError
from .logchecks import LogChecks, check_file, check_record, log_read_options
from .logs import COLUMNS, CabLog

__all__ = [
    "csv_columns",
    "diagnose_csv",
    "open_parquet",
    "parquet_columns",
    "raise_empty_cell",
    "raise_parquet_problem",
    "read_log",
    "sniff",
]


def sniff(path: Path) -> tuple[int, list[str]]:
    """Leading comment lines and the header's column names of a CSV log."""
    try:
        with open(path, "rb") as f:
            head = f.read(65536)
    except OSError as exc:
        raise LogError(f"{path}: cannot read: {exc.strerror}") from None
    if not head.strip():
        raise LogError(f"{path}: the file is empty; give a log with a header and data rows")
    nul = head.find(b"\0")
    if nul >= 0:
        raise LogError(
            f"{path}: binary file (NUL byte at offset {nul}), not a CSV log; give a CSV text "
            "log or a .parquet file"
        )
    try:
        text = head.decode("utf-8")
    except UnicodeDecodeError as exc:
        if exc.start < len(head) - 4:  # not just a character cut at the buffer's end
            raise LogError(
                f"{path}: not UTF-8 text (byte 0x{head[exc.start]:02x} at offset {exc.start}); "
                "give a CSV text log"
            ) from None
        text = head[: exc.start].decode("utf-8")
    lines = text.splitlines()
    skip = 0
    while skip < len(lines) and (lines[skip].startswith("#") or not lines[skip].strip()):
        skip += 1
    if skip == len(lines):
        raise LogError(f"{path}: only comments, no header line; give a header {','.join(COLUMNS)}")
    header = [h.strip().strip('"') for h in next(csv.reader([lines[skip]]))]
    return skip, header


def diagnose_csv(path: Path, skip: int, ncol: int, usecols: list[int], header: list[str]):
    """Find the first cell that is not a number (slow path, only after a failed parse)."""
    with open(path, newline="", encoding="utf-8", errors="replace") as f:
        for _ in range(skip + 1):
            f.readline()
        for i, row in enumerate(csv.reader(f)):
            line = skip + 2 + i
            if not row or (len(row) == 1 and not row[0].strip()):
                raise LogError(f"{path}: line {line} is empty; remove it")
            if len(row) != ncol:
                raise LogError(
                    f"{path}: line {line} has {len(row)} fields, the header has {ncol}; fix "
                    "or remove that row"
                )
            for j in usecols:
                cell = row[j].strip()
                try:
                    float(cell)
                except ValueError:
                    raise LogError(
                        f"{path}: column {header[j]!r}, line {line}: {cell!r} is not a "
                        "number; give numbers only"
                    ) from None
    raise LogError(f"{path}: cannot parse the data rows as numbers")


def _read_csv(path: Path, names: list[str], skip: int, header: list[str]):
    """Columns ``names`` found in a CSV log whose header (after ``skip`` comment lines)
    is ``header``."""
    idx = {}
    for n in names:
        if n in header:
            idx[n] = header.index(n)
    usecols = sorted(idx.values())
    ncol = len(header)
    cols: dict[str, np.ndarray] = {}
    try:
        if _have_arrow():
            import pyarrow as pa
            import pyarrow.csv as pc

            tbl = pc.read_csv(
                path,
                read_options=pc.ReadOptions(skip_rows=skip, column_names=None),
                parse_options=pc.ParseOptions(),
                convert_options=pc.ConvertOptions(
                    include_columns=[header[j] for j in usecols],
                    column_types={header[j]: pa.float64() for j in usecols},
                    null_values=[""],  # "nan" etc. parse as NaN, caught below by name
                ),
            )
            cols, empty = csv_columns(tbl, idx, header)
            raise_empty_cell(path, empty, idx, header, skip)
            del tbl
        else:
            data = np.loadtxt(
                path, delimiter=",", skiprows=skip + 1, usecols=usecols, ndmin=2, comments="#"
            )
            for n, j in idx.items():
                cols[n] = np.ascontiguousarray(data[:, usecols.index(j)])
            del data
    except LogError:
        raise
    except Exception:  # the fast parsers' messages vary; find the bad cell ourselves
        diagnose_csv(path, skip, ncol, usecols, header)
    return cols


def open_parquet(path: Path):
    """The ``pyarrow.parquet.ParquetFile`` of a Parquet log, and its column names."""
    if not _have_arrow():
        raise LogError(f"{path}: reading Parquet needs pyarrow (pip install 'loadersim[parquet]')")
    import pyarrow.parquet as pq

    try:
        pf = pq.ParquetFile(path)
    except Exception as exc:
        raise LogError(
            f"{path}: not a readable Parquet file ({type(exc).__name__}: {exc})"
        ) from None
    return pf, pf.schema_arrow.names


def _read_parquet(path: Path, pf, names: list[str], header):
    """Columns ``names`` found in a Parquet log (``pf``, its column names ``header``)."""
    want = [n for n in names if n in header]
    cols, problems = parquet_columns(pf.read(columns=want), want)
    raise_parquet_problem(path, problems, want)
    return cols


def csv_columns(tbl, idx: dict, header, offset: int = 0):
    """Float columns of an Arrow CSV table or batch, and the first empty cell of each.

    Returns ``cols`` {name: array} and ``empty`` {name: first row with an empty cell,
    counted from ``offset``}.
    """
    cols, empty = {}, {}
    for n, j in idx.items():
        col = tbl.column(header[j])
        if col.null_count:
            empty[n] = offset + int(np.flatnonzero(col.is_null().to_numpy(zero_copy_only=False))[0])
        cols[n] = col.to_numpy(zero_copy_only=False)
    return cols, empty


def raise_empty_cell(path: Path, empty: dict, idx: dict, header, skip: int) -> None:
    """Refuse the first column (in the order of ``idx``) that has an empty cell."""
    for n, j in idx.items():
        if n in empty:
            k = empty[n]
            raise LogError(
                f"{path}: column {header[j]!r}, line {skip + 2 + k}: empty cell; give a number"
            )


def parquet_columns(tbl, want, offset: int = 0):
    """Float columns of a Parquet table or batch, and what is wrong with each.

    Returns ``cols`` and ``problems`` {name: ("type", arrow type) or ("null", row)}.
    """
    cols, problems = {}, {}
    for n in want:
        col = tbl.column(n)
        try:
            a = np.asarray(col.to_numpy(zero_copy_only=False), dtype=float)
        except (TypeError, ValueError):
            problems[n] = ("type", col.type)
            continue
        if col.null_count:
            k = int(np.flatnonzero(col.is_null().to_numpy(zero_copy_only=False))[0])
            problems[n] = ("null", offset + k)
        cols[n] = a
    return cols, problems


def raise_parquet_problem(path: Path, problems: dict, want) -> None:
    """Refuse the first column (in the order of ``want``) that is not numbers or has a gap."""
    for n in want:
        if n in problems:
            kind, what = problems[n]
            if kind == "type":
                raise LogError(
                    f"{path}: column {n!r} has type {what}, not numbers; give a numeric column"
                )
            raise LogError(f"{path}: column {n!r}, row {what + 1}: missing value; give a number")


def read_log(
    path,
    *,
    columns: dict[str, str] | None = None,
    time_unit: str = "s",
    omega_unit: str = "rad/s",
    acc_unit: str = "m/s2",
    resample: bool = False,
    check_units: bool = True,
    option_names: str = "python",
) -> CabLog:
    """Read and validate a cab-motion log (CSV, or Parquet by its suffix).

    Parameters
    ----------
    path : path-like
        The log file.
    columns : dict, optional
        Map from the canonical names (``t, omega_x, omega_y, omega_z, a_x, a_y,
        a_z``) to the names in the file, for those that differ. A canonical name not
        mapped and not in the file is looked for under the names IMU exports use
        (:data:`loadersim.motion.logoptions.ALIASES`: ``time``, ``wx``, ``gyro_x``,
        ``angular_velocity.x``, ``ax``, ``accel_x``, ``linear_acceleration.x``, ...);
        what was recognised is said in ``notes``.
    time_unit : {"s", "ms", "us", "ns"}
    omega_unit : {"rad/s", "deg/s"}
    acc_unit : {"m/s2", "m/s^2", "g"}
        Units of the file's columns; converted to SI (g = 9.80665 m/s^2).
    resample : bool
        Bridge gaps of up to 10 steps by interpolation. A time base that is not
        uniform to 1e-6 of its step is resampled in any case (linear interpolation
        onto the median rate, :mod:`loadersim.motion.timebase`), and said so in
        ``notes`` and ``resampled``; gaps without ``resample`` are an error.
    check_units : bool
        Refuse rates above 30 rad/s (deg/s given as rad/s) and accelerations whose
        mean is gravity in the other unit than ``acc_unit``.
    option_names : {"python", "cli"}
        How messages name the options: ``time_unit='ms'``, or ``--time-unit ms``
        (the command line's).

    Returns
    -------
    CabLog
        ``acc`` is None for a log without accelerometer columns (gyro-only).

    Raises
    ------
    LogError
        One line naming the file, the column and line, the value, and what to change.
    """
    path = Path(path)
    ro = log_read_options(
        columns, time_unit, omega_unit, acc_unit, resample, check_units, option_names
    )
    check_file(path)
    raw, chk = _raw_columns(path, ro)
    stores = (MemoryColumns(1), MemoryColumns(3), MemoryColumns(3))
    t, omega, acc = check_record(chk, [raw], stores, lambda width, _: MemoryColumns(width))
    return _cab_log(path, chk, t.array()[:, 0], omega.array(), acc)


def _raw_columns(path: Path, ro):
    """The file's columns (file names and units) and the :class:`LogChecks` run on them.

    A CSV file missing a required column is refused before its rows are parsed (a
    one-byte file lacks ``t``, its rows are not the problem); a Parquet file's column
    problems come first, as the block-wise reader finds them.
    """
    if path.suffix.lower() == ".parquet":
        pf, header = open_parquet(path)
        chk = LogChecks(path, ro, header, line0=0, row_word="row")
        raw = _read_parquet(path, pf, [chk.ro.mapping[c] for c in COLUMNS], header)
        chk.require()
    else:
        skip, header = sniff(path)
        chk = LogChecks(path, ro, header, line0=skip + 2, row_word="line")
        chk.require()
        raw = _read_csv(path, [chk.ro.mapping[c] for c in COLUMNS], skip, header)
    return raw, chk


def _cab_log(path: Path, chk: LogChecks, t, omega, acc) -> CabLog:
    """The checked record in SI units (rates and accelerations scaled from the file's)."""
    ro = chk.ro
    if acc is not None:
        acc = acc.array()
        acc = acc * ro.acs if ro.acs != 1.0 else acc
    return CabLog(
        t=t,
        omega=omega * ro.ws if ro.ws != 1.0 else omega,
        acc=acc,
        source=str(path),
        has_omega_z=chk.has_z,
        notes=tuple(chk.notes),
        resampled=chk.resampled,
    )
