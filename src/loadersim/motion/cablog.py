"""Cab-motion logs: what an IMU on the cab records, read from and written to files.

A log holds, on a uniform time grid, the cab's angular velocity ``omega`` [rad/s]
and the specific force ``acc`` [m/s^2] (what an accelerometer reads: acceleration
minus gravity, so about +9.81 m/s^2 on ``a_z`` at rest) at the sensor point, the
paper's Crossbow block at P1 (section 4). Axes: x forward, y left, z up
(``reference-design.md``).

File format (CSV; Parquet with the same column names when pyarrow is installed)::

    # loadersim cab-motion log v1; source: <text>
    t,omega_x,omega_y,omega_z,a_x,a_y,a_z
    0,0.0123,...

Lines starting with ``#`` before the header are comments. Floats are written with
the shortest representation that reads back to the same double, so a log written
and read back gives the same arrays to the last bit. ``omega_z`` is optional on
reading (zero when absent). Other column names and units (ms, deg/s, g) are
mapped by :func:`read_log`'s options; everything inside is SI.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._core._csv import RowWriter
from .._core._csv import have_arrow as _have_arrow
from .._core._scratch import READ_ROWS, MemoryColumns, medians
from ..errors import InputError, LogError
from ..output._files import make_parent, open_temp, output_target, remove_created

__all__ = [
    "COLUMNS",
    "CabLog",
    "LogWriter",
    "read_log",
    "write_log",
]

#: Canonical column names, in file order.
COLUMNS = ("t", "omega_x", "omega_y", "omega_z", "a_x", "a_y", "a_z")
REQUIRED_COLUMNS = ("t", "omega_x", "omega_y", "a_x", "a_y", "a_z")

#: Unit factors to SI, by option value.
TIME_UNITS = {"s": 1.0, "ms": 1e-3}
OMEGA_UNITS = {"rad/s": 1.0, "deg/s": math.pi / 180.0}
ACC_UNITS = {"m/s2": 1.0, "m/s^2": 1.0, "g": 9.80665}

#: Above this |omega| [rad/s] a rad/s column is taken for deg/s given as rad/s: the
#: paper's largest rate is 4.5 rad/s, a cab that turns at 30 rad/s (1700 deg/s) is
#: not riding, it is tumbling.
OMEGA_SUSPECT = 30.0
#: Jitter of the time step (relative to the median step) beyond which the sampling
#: is not uniform: 1 % (a logger's clock is better than 1e-4; timestamps rounded to
#: 0.1 ms at 1 kHz are 10 % steps and must be resampled on purpose).
JITTER_TOL = 0.01
#: A step longer than this many median steps is a gap (dropped samples).
GAP_FACTOR = 1.5
#: With ``resample=True``, gaps up to this many median steps are bridged by
#: interpolation; longer ones stay an error (no invented motion).
MAX_BRIDGE = 10.0
#: Lowest sample rate accepted [Hz]: the paper's content reaches 8 Hz.
MIN_RATE = 16.0


@dataclass(frozen=True, eq=False)
class CabLog:
    """A cab-motion record on a uniform time grid (SI units).

    Attributes
    ----------
    t : ndarray, shape (n,) [s]
        Sample times, uniform steps.
    omega : ndarray, shape (n, 3) [rad/s]
        Angular velocity of the cab in cab axes (roll rate, pitch rate, yaw rate).
    acc : ndarray, shape (n, 3) [m/s^2]
        Specific force at the sensor point in cab axes (accelerometer reading).
    source : str
        Where the record comes from (file name, or generator settings).
    has_omega_z : bool
        False when the log had no yaw rate (``omega[:, 2]`` is then zero).
    notes : tuple of str
        What was done to the data on reading (unit conversion, resampling).
    """

    t: np.ndarray
    omega: np.ndarray
    acc: np.ndarray
    source: str = ""
    has_omega_z: bool = True
    notes: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        omega = np.asarray(self.omega, dtype=float)
        acc = np.asarray(self.acc, dtype=float)
        if t.ndim != 1 or t.size < 2:
            raise InputError(f"CabLog.t must have shape (n,) with n >= 2, got {t.shape}")
        for name, a in (("omega", omega), ("acc", acc)):
            if a.shape != (t.size, 3):
                raise InputError(f"CabLog.{name} must have shape ({t.size}, 3), got {a.shape}")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "omega", omega)
        object.__setattr__(self, "acc", acc)

    @property
    def n(self) -> int:
        """Number of samples."""
        return self.t.size

    @property
    def dt(self) -> float:
        """Sample step [s] (mean over the record)."""
        return float((self.t[-1] - self.t[0]) / (self.n - 1))

    @property
    def rate(self) -> float:
        """Sample rate [Hz]."""
        return 1.0 / self.dt

    @property
    def duration(self) -> float:
        """Length of the record [s], ``t[-1] - t[0]``."""
        return float(self.t[-1] - self.t[0])

    def stats(self):
        """Statistics compared with the paper's figures (:func:`.spectra.cab_stats`)."""
        from .spectra import cab_stats

        return cab_stats(self)

    def spectra(self, **kw):
        """Amplitude spectra of omega and acc (:func:`loadersim.motion.spectra.log_spectra`)."""
        from .spectra import log_spectra

        return log_spectra(self, **kw)

    def plot(self, fmax: float = 20.0):
        """Figure of the amplitude spectra (the paper's Figs. 4 and 5); returns the Figure."""
        from .spectra import plot_spectra

        return plot_spectra(self.spectra(), fmax=fmax, title=self.source)

    def write(self, path, *, overwrite: bool = False) -> Path:
        """Write the log to ``path`` (:func:`write_log`)."""
        return write_log(self, path, overwrite=overwrite)


# ---------------------------------------------------------------------------
# Writing
# ---------------------------------------------------------------------------


def _fmt(path: Path, fmt: str | None) -> str:
    f = (fmt or path.suffix.lstrip(".")).lower()
    if f not in ("csv", "parquet"):
        raise InputError(f"{path}: unknown log format {f!r}; give a .csv or .parquet name")
    return f


class LogWriter:
    """Write a log chunk by chunk, atomically: the file appears only when complete.

    Data go to a temporary file beside ``path``, named
    ``.{name}.loadersim-{pid}-{random}.part{suffix}`` (:func:`loadersim.output._files.temp_path`;
    those a killed run left are removed by the next writer of ``path``); :meth:`close`
    renames it onto ``path``. If anything fails (or the ``with`` block raises), the
    temporary file is removed and whatever was at ``path`` before is untouched. A
    symbolic link at ``path`` is followed: its target is written, the link stays.

    Parameters
    ----------
    path : path-like
        Output file, ``.csv`` or ``.parquet``.
    source : str
        Written into the CSV comment line (Parquet: file metadata).
    overwrite : bool
        Replace an existing ``path``; without it an existing file is an error.
    fmt : {"csv", "parquet"}, optional
        Format; default from the suffix.
    """

    def __init__(self, path, *, source: str = "", overwrite: bool = False, fmt=None) -> None:
        self.path = output_target(path)  # a symbolic link is followed: its target is written
        self.fmt = _fmt(self.path, fmt)
        if self.path.is_dir():
            raise InputError(f"{path} is a directory; give a file name")
        if self.path.exists() and not overwrite:
            raise InputError(f"{path} exists; give another name or --force to replace it")
        if self.fmt == "parquet" and not _have_arrow():
            raise InputError("writing Parquet needs pyarrow (pip install 'loadersim[parquet]')")
        self._created = make_parent(self.path)
        try:
            # .{name}.loadersim-{pid}-{random}.part{suffix}: stale ones of dead runs go first
            fd, self._tmp = open_temp(self.path)
        except BaseException:
            remove_created(self._created)
            raise
        self._f = os.fdopen(fd, "wb")
        self._writer = None
        self._rows = RowWriter(self._f, arrow=_have_arrow())
        self.rows = 0
        if self.fmt == "csv":
            head = f"# loadersim cab-motion log v1; source: {source}\n" + ",".join(COLUMNS) + "\n"
            self._f.write(head.encode())
        else:
            import pyarrow as pa
            import pyarrow.parquet as pq

            schema = pa.schema([(c, pa.float64()) for c in COLUMNS])
            schema = schema.with_metadata({"loadersim": f"cab-motion log v1; source: {source}"})
            self._writer = pq.ParquetWriter(self._f, schema)

    def write(self, t, omega, acc) -> None:
        """Append samples: ``t`` (m,) [s], ``omega`` (m, 3) [rad/s], ``acc`` (m, 3) [m/s^2]."""
        t = np.asarray(t, dtype=float)
        omega = np.asarray(omega, dtype=float)
        acc = np.asarray(acc, dtype=float)
        m = t.shape[0]
        if t.ndim != 1 or omega.shape != (m, 3) or acc.shape != (m, 3):
            raise InputError(
                f"LogWriter.write needs t (m,), omega (m, 3), acc (m, 3); got "
                f"{t.shape}, {omega.shape}, {acc.shape}"
            )
        cols = [t, omega[:, 0], omega[:, 1], omega[:, 2], acc[:, 0], acc[:, 1], acc[:, 2]]
        if self.fmt == "parquet":
            import pyarrow as pa

            self._writer.write_table(pa.table(dict(zip(COLUMNS, cols, strict=True))))
        else:
            self._rows.write(dict(zip(COLUMNS, cols, strict=True)))
        self.rows += m

    def close(self) -> Path:
        """Finish the file and move it onto ``path``; returns ``path``."""
        try:
            self._rows.close()
            if self._writer is not None:
                self._writer.close()
            self._f.close()
            if self.rows == 0:
                raise InputError(f"{self.path}: no samples were written")
            os.replace(self._tmp, self.path)
        except BaseException:
            self.abort()
            raise
        return self.path

    def abort(self) -> None:
        """Drop the partial file; ``path`` stays as it was."""
        try:
            self._rows.abort()
            self._f.close()
        finally:
            self._tmp.unlink(missing_ok=True)
            remove_created(self._created)

    def __enter__(self) -> LogWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def write_log(log: CabLog, path, *, overwrite: bool = False, fmt: str | None = None) -> Path:
    """Write ``log`` to ``path`` (CSV or Parquet by suffix), atomically.

    Raises
    ------
    InputError
        If ``path`` exists and ``overwrite`` is False, or the suffix is unknown.
    """
    with LogWriter(path, source=log.source, overwrite=overwrite, fmt=fmt) as w:
        w.write(log.t, log.omega, log.acc)
    return Path(path)


# ---------------------------------------------------------------------------
# Reading
# ---------------------------------------------------------------------------


def _unit(value: str, table: dict, what: str) -> float:
    try:
        return table[value]
    except KeyError:
        raise InputError(f"{what} must be one of {', '.join(table)}, got {value!r}") from None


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
                raise LogError(f"{path}: line {line} (data row {i}) is empty; remove it")
            if len(row) != ncol:
                raise LogError(
                    f"{path}: line {line} (data row {i}) has {len(row)} fields, the header "
                    f"has {ncol}; fix or remove that row"
                )
            for j in usecols:
                cell = row[j].strip()
                try:
                    float(cell)
                except ValueError:
                    raise LogError(
                        f"{path}: column {header[j]!r}, line {line} (data row {i}): "
                        f"{cell!r} is not a number; give numbers only"
                    ) from None
    raise LogError(f"{path}: cannot parse the data rows as numbers")


def _read_csv(path: Path, names: list[str], required: tuple[str, ...] = ()):
    """Columns ``names`` found in a CSV log; also its comment-line count and header.

    Without a ``required`` column in the header nothing is parsed (the caller names
    the missing column: a one-byte file lacks ``t``, its rows are not the problem).
    """
    skip, header = sniff(path)
    if any(n not in header for n in required):
        return {}, skip, header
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
    return cols, skip, header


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


def _read_parquet(path: Path, names: list[str]):
    """Columns ``names`` found in a Parquet log, and its column names."""
    pf, header = open_parquet(path)
    want = [n for n in names if n in header]
    cols, problems = parquet_columns(pf.read(columns=want), want)
    raise_parquet_problem(path, problems, want)
    return cols, header


@dataclass(frozen=True)
class _ReadOptions:
    """How to read a log: the column names and units of the file, and the checks."""

    mapping: dict
    time_unit: str = "s"
    omega_unit: str = "rad/s"
    acc_unit: str = "m/s2"
    resample: bool = False
    check_units: bool = True

    @property
    def ts(self) -> float:
        return TIME_UNITS[self.time_unit]

    @property
    def ws(self) -> float:
        return OMEGA_UNITS[self.omega_unit]

    @property
    def acs(self) -> float:
        return ACC_UNITS[self.acc_unit]


def log_read_options(
    columns=None,
    time_unit="s",
    omega_unit="rad/s",
    acc_unit="m/s2",
    resample=False,
    check_units=True,
) -> _ReadOptions:
    """Check the reading options of :func:`read_log` (unit names, column mapping)."""
    _unit(time_unit, TIME_UNITS, "time_unit")
    _unit(omega_unit, OMEGA_UNITS, "omega_unit")
    _unit(acc_unit, ACC_UNITS, "acc_unit")
    mapping = dict(zip(COLUMNS, COLUMNS, strict=True))
    for k, v in (columns or {}).items():
        if k not in mapping:
            raise InputError(f"column mapping: unknown name {k!r}; use one of {', '.join(COLUMNS)}")
        mapping[k] = v
    return _ReadOptions(mapping, time_unit, omega_unit, acc_unit, bool(resample), check_units)


def check_file(path: Path) -> None:
    if not path.is_file():
        raise LogError(f"{path}: no such file" if not path.exists() else f"{path}: not a file")


class LogChecks:
    """The rules a cab-motion log meets, checked block by block.

    :func:`read_log` runs them on the whole record as one block, the streaming reader
    of long logs (:mod:`loadersim.motion.logstream`) on the blocks of the file, through
    :func:`check_record`. Each rule records the first row that breaks it, and the
    errors are raised in a fixed order once a pass is through, so a file gives the
    same message however it is split.
    """

    def __init__(self, path: Path, ro: _ReadOptions, header, *, line0: int, row_word: str):
        self.path, self.ro, self.header = path, ro, list(header)
        self.line0, self.row_word = line0, row_word
        self.has_z = ro.mapping["omega_z"] in self.header
        self.n = 0
        self._bad: dict[str, tuple[int, float]] = {}  # column -> first non-finite (row, value)
        self._back = None  # (row, t before, t) of the first time that does not go forward
        self._t_last = None
        self.resampled = False
        self.notes: list[str] = []
        self._peaks()

    def where(self, k: int) -> str:
        if self.resampled:
            return f"sample {k}"
        if self.row_word == "line":
            return f"line {self.line0 + k} (data row {k})"
        return f"row {k}"

    def require(self) -> None:
        """Refuse a log whose header lacks one of the required columns."""
        m = self.ro.mapping
        for c in REQUIRED_COLUMNS:
            if m[c] not in self.header:
                hint = f" (mapped from {c!r})" if m[c] != c else ""
                raise LogError(
                    f"{self.path}: missing column {m[c]!r}{hint}; the file has "
                    f"{', '.join(map(repr, self.header))}; map names with --column {c}=NAME"
                )

    def feed(self, raw: dict, stores) -> None:
        """Check one block of raw columns (file names and units) and store it.

        ``stores``: (t, omega, acc) columns that receive t [s], the raw omega (3, a
        missing omega_z as zeros) and the raw acc (or None: not kept).
        """
        m, n0 = self.ro.mapping, self.n
        for c in COLUMNS:
            a = raw.get(m[c])
            if a is None or c in self._bad:
                continue
            bad = ~np.isfinite(a)
            if bad.any():
                k = int(np.flatnonzero(bad)[0])
                self._bad[c] = (n0 + k, float(a[k]))
        t = raw[m["t"]] * self.ro.ts
        if self._back is None and t.size:
            # With the last time of the block before, step j ends on row n0 + j.
            both = t if self._t_last is None else np.concatenate([self._t_last, t])
            nonpos = np.flatnonzero(np.diff(both) <= 0)
            if nonpos.size:
                j = int(nonpos[0])
                row = n0 + j + (1 if self._t_last is None else 0)
                self._back = (row, float(both[j]), float(both[j + 1]))
        if t.size:
            self._t_last = t[-1:]
        omega = np.zeros((t.size, 3))
        for i, c in enumerate(("omega_x", "omega_y", "omega_z")):
            if m[c] in raw:
                omega[:, i] = raw[m[c]]
        self.track(omega, n0)
        stores[0].append(t)
        stores[1].append(omega)
        if stores[2] is not None:
            stores[2].append(np.stack([raw[m[c]] for c in ("a_x", "a_y", "a_z")], axis=-1))
        self.n += t.size

    def end_values(self) -> None:
        """Raise for too few rows, a non-finite value, or a time that does not go forward."""
        if self.n == 0:
            raise LogError(f"{self.path}: header only, no data rows; give at least two samples")
        if self.n < 2:
            raise LogError(f"{self.path}: only one data row; give at least two samples")
        m = self.ro.mapping
        for c in COLUMNS:
            if c in self._bad:
                k, v = self._bad[c]
                raise LogError(
                    f"{self.path}: column {m[c]!r}, {self.where(k)}: value {v!r}; give finite "
                    "numbers (drop or fill the bad samples)"
                )
        if self.ro.ts != 1.0:
            self.notes.append(f"time converted from {self.ro.time_unit} to s")
        if self._back is not None:
            k, t0, t1 = self._back
            what = "repeats" if t1 - t0 == 0 else "goes backwards"
            ts = self.ro.ts
            raise LogError(
                f"{self.path}: column {m['t']!r}, {self.where(k)}: time {what} "
                f"({float(t1 / ts)!r} after {float(t0 / ts)!r}); give strictly increasing times"
            )

    def check_steps(self, h: float, step_blocks) -> bool:
        """Check the sampling against the median step ``h`` [s]: rate, gaps, jitter.

        ``step_blocks`` iterates over (row of the first step, t) blocks whose
        consecutive differences are the steps (each block overlaps the last by one).
        """
        ro, m, ts, unit = self.ro, self.ro.mapping, self.ro.ts, self.ro.time_unit
        if 1.0 / h < MIN_RATE:
            raise LogError(
                f"{self.path}: column {m['t']!r}: median time step {h / ts:g} {unit} "
                f"({1.0 / h:.3g} Hz) is below {MIN_RATE:g} Hz; if the times are in ms, pass "
                "time_unit='ms' (--time-unit ms)"
            )
        first = {"gap": None, "bridge": None, "jitter": None}
        lo, hi = np.inf, -np.inf
        for k0, t in step_blocks:
            dtv = np.diff(t)
            lo, hi = min(lo, float(dtv.min())), max(hi, float(dtv.max()))
            for name, bad in (
                ("gap", dtv > GAP_FACTOR * h),
                ("bridge", dtv > MAX_BRIDGE * h),
                ("jitter", np.abs(dtv - h) > JITTER_TOL * h),
            ):
                j = np.flatnonzero(bad) if first[name] is None else ()
                if len(j):
                    first[name] = (k0 + int(j[0]), float(dtv[j[0]]), float(t[j[0]]))
        if first["gap"] is not None and (not ro.resample or hi > MAX_BRIDGE * h):
            k, dt, tk = first["bridge" if ro.resample else "gap"]
            raise LogError(
                f"{self.path}: column {m['t']!r}, {self.where(k + 1)}: gap of {dt / ts:g} "
                f"{unit} after t = {float(tk / ts)!r} (median step {h / ts:g} {unit}); "
                + (
                    "too long to bridge; split the log at the gap"
                    if ro.resample
                    else "give a log without gaps, or pass resample=True (--resample) to "
                    "interpolate short ones"
                )
            )
        if first["jitter"] is not None and not ro.resample:
            k, dt, _ = first["jitter"]
            raise LogError(
                f"{self.path}: column {m['t']!r}, {self.where(k + 1)}: time step {dt / ts:g} "
                f"{unit} differs from the median {h / ts:g} {unit} by more than "
                f"{JITTER_TOL:.0%}: sampling not uniform; pass resample=True (--resample) to "
                "resample onto a uniform grid"
            )
        self._steps = (lo, hi)
        return first["jitter"] is not None

    def resampling(self, t0: float, t1: float, h: float) -> int:
        """Start resampling onto t0 + h k; returns the number of samples, notes it."""
        m = math.floor((t1 - t0) / h + 1e-9) + 1
        self.notes.append(
            f"resampled onto a uniform grid: step {h:.6g} s ({1 / h:.6g} Hz), {m} samples "
            f"from {self.n} (steps varied from {self._steps[0]:.6g} to {self._steps[1]:.6g} s), "
            "linear interpolation"
        )
        self.resampled = True
        self._peaks()
        return m

    def _peaks(self) -> None:
        self._peak = np.full(3, -np.inf)  # largest |omega| [rad/s] of each column ...
        self._peak_at = np.zeros(3, dtype=np.int64)  # ... and its first row
        self._peak_val = np.zeros(3)

    def track(self, omega_raw, n0: int) -> None:
        """Follow the largest |omega| in rad/s of each column (for the unit check)."""
        if not self.ro.check_units or omega_raw.shape[0] == 0:
            return
        w = np.ascontiguousarray(omega_raw.T)  # rows: NumPy reduces them fast
        if self.ro.ws != 1.0:
            w *= self.ro.ws
        a = np.abs(w)
        k = np.argmax(a, axis=1)
        big = a[[0, 1, 2], k]
        up = big > self._peak
        self._peak = np.where(up, big, self._peak)
        self._peak_at = np.where(up, n0 + k, self._peak_at)
        self._peak_val = np.where(up, w[[0, 1, 2], k], self._peak_val)

    def end_units(self) -> None:
        """Refuse rates that are deg/s given as rad/s; note the unit conversions."""
        ro = self.ro
        if ro.ws != 1.0:
            self.notes.append(f"angular velocity converted from {ro.omega_unit} to rad/s")
        if ro.acs != 1.0:
            self.notes.append(f"acceleration converted from {ro.acc_unit} to m/s^2 (g = 9.80665)")
        if not ro.check_units:
            return
        i = int(np.argmax(self._peak))
        if self._peak[i] > OMEGA_SUSPECT:
            c = ("omega_x", "omega_y", "omega_z")[i]
            k = int(self._peak_at[i])
            raise LogError(
                f"{self.path}: column {ro.mapping[c]!r}, {self.where(k)}: "
                f"{self._peak_val[i]:.4g} rad/s is above {OMEGA_SUSPECT:g} rad/s and looks "
                "like deg/s; pass omega_unit='deg/s' (--omega-unit deg/s)"
            )


def _step_blocks(t_store, rows: int = READ_ROWS):
    """(row, t) blocks of a stored time column, each overlapping the last by one row."""
    for a in range(0, t_store.n - 1, rows):
        yield a, t_store.read(a, a + rows + 1)[:, 0]


def _median_step(t_store) -> float:
    """The median time step [s], exactly (:func:`loadersim._core._scratch.medians`)."""

    def steps():
        for _, t in _step_blocks(t_store):
            yield np.diff(t)[:, None]

    return medians(steps, t_store.n - 1, [0])[0]


def check_record(chk: LogChecks, raw_blocks, stores, new_columns):
    """Check a log block by block and store it on a uniform time grid.

    Parameters
    ----------
    chk : LogChecks
    raw_blocks : iterable of dict
        The file's columns (file names and units), block after block.
    stores : tuple
        Empty (t, omega, acc) columns (:mod:`loadersim._core._scratch`); acc may be None.
    new_columns : callable
        ``new_columns(width, name)`` makes a column store (for the resampled record).

    Returns
    -------
    tuple
        The (t [s], omega, acc) stores of the record, omega and acc in the file's units
        (resampled if the sampling was not uniform and ``resample`` was asked for).
    """
    for raw in raw_blocks:
        chk.feed(raw, stores)
    chk.end_values()
    h = _median_step(stores[0])
    if chk.check_steps(h, _step_blocks(stores[0])):
        stores = _resampled(chk, stores, h, new_columns)
    chk.end_units()
    return stores


def _resampled(chk: LogChecks, stores, h: float, new_columns, rows: int = READ_ROWS):
    """The record linearly interpolated onto t0 + h k (``np.interp``, window by window:
    every output sample sees the two input samples around it, so it equals the one-shot
    interpolation bit for bit)."""
    t_in = stores[0]
    n = t_in.n
    t0, t1 = float(t_in.read(0, 1)[0, 0]), float(t_in.read(n - 1, n)[0, 0])
    m = chk.resampling(t0, t1, h)
    widths = [1] + [s.width for s in stores[1:] if s is not None]
    out = [new_columns(w, f"resampled{i}") for i, w in enumerate(widths)]
    inputs = [s for s in stores if s is not None]
    buf = [np.empty((0, w)) for w in widths]
    pos = 0
    for a in range(0, m, rows):
        tu = t0 + h * np.arange(a, min(a + rows, m))
        while pos < n and (buf[0].shape[0] == 0 or buf[0][-1, 0] < tu[-1]):
            buf = [
                np.concatenate([b, s.read(pos, pos + rows)])
                for b, s in zip(buf, inputs, strict=True)
            ]
            pos += rows
        lo = max(0, int(np.searchsorted(buf[0][:, 0], tu[0], side="right")) - 1)
        buf = [b[lo:] for b in buf]
        xp = buf[0][:, 0]
        vals = [np.stack([np.interp(tu, xp, c) for c in b.T], axis=-1) for b in buf[1:]]
        for o, v in zip(out, [tu, *vals], strict=True):
            o.append(v)
        chk.track(vals[0], a)
    for s in inputs:
        s.close()
    return (*out, None) if stores[2] is None else tuple(out)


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
                f"{path}: column {header[j]!r}, line {skip + 2 + k} (data row {k}): "
                "empty cell; give a number"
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
            raise LogError(f"{path}: column {n!r}, row {what}: missing value; give a number")


def read_log(
    path,
    *,
    columns: dict[str, str] | None = None,
    time_unit: str = "s",
    omega_unit: str = "rad/s",
    acc_unit: str = "m/s2",
    resample: bool = False,
    check_units: bool = True,
) -> CabLog:
    """Read and validate a cab-motion log (CSV, or Parquet by its suffix).

    Parameters
    ----------
    path : path-like
        The log file.
    columns : dict, optional
        Map from the canonical names (``t, omega_x, omega_y, omega_z, a_x, a_y,
        a_z``) to the names in the file, for those that differ.
    time_unit : {"s", "ms"}
    omega_unit : {"rad/s", "deg/s"}
    acc_unit : {"m/s2", "g"}
        Units of the file's columns; converted to SI (g = 9.80665 m/s^2).
    resample : bool
        If the time step is not uniform (jitter above 1 %, or short gaps up to
        10 steps), interpolate linearly onto a uniform grid at the median step and
        say so in ``notes``. Without it, non-uniform sampling is an error.
    check_units : bool
        Refuse rates above 30 rad/s, which are deg/s given as rad/s.

    Returns
    -------
    CabLog

    Raises
    ------
    LogError
        One line naming the file, the column and row, the value, and what to change.
    """
    path = Path(path)
    ro = log_read_options(columns, time_unit, omega_unit, acc_unit, resample, check_units)
    mapping = ro.mapping
    check_file(path)
    names = [mapping[c] for c in COLUMNS]
    if path.suffix.lower() == ".parquet":
        raw, header = _read_parquet(path, names)
        chk = LogChecks(path, ro, header, line0=0, row_word="row")  # rows counted from 0
    else:
        raw, skip, header = _read_csv(path, names, tuple(mapping[c] for c in REQUIRED_COLUMNS))
        chk = LogChecks(path, ro, header, line0=skip + 2, row_word="line")
    chk.require()
    stores = (MemoryColumns(1), MemoryColumns(3), MemoryColumns(3))
    t, omega, acc = check_record(chk, [raw], stores, lambda width, _: MemoryColumns(width))
    omega, acc = omega.array(), acc.array()
    return CabLog(
        t=t.array()[:, 0],
        omega=omega * ro.ws if ro.ws != 1.0 else omega,
        acc=acc * ro.acs if ro.acs != 1.0 else acc,
        source=str(path),
        has_omega_z=chk.has_z,
        notes=tuple(chk.notes),
    )
