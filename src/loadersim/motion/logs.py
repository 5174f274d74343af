"""Cab-motion logs: the record (:class:`CabLog`) and its writer (:class:`LogWriter`).

A log holds, on a uniform time grid, the cab's angular velocity ``omega`` [rad/s]
and the specific force ``acc`` [m/s^2] (what an accelerometer reads: acceleration
minus gravity, so about +9.81 m/s^2 on ``a_z`` at rest) at the sensor point, the
paper's Crossbow block at P1 (section 4). Axes: x forward, y left, z up
(`docs/design.md`).

File format (CSV; Parquet with the same column names when pyarrow is installed)::

    # loadersim cab-motion log v1; source: <text>
    t,omega_x,omega_y,omega_z,a_x,a_y,a_z
    0,0.0123,...

Lines starting with ``#`` before the header are comments. Floats are written with
the shortest representation that reads back to the same double, so a log written
and read back gives the same arrays to the last bit. ``omega_z`` is optional on
reading (zero when absent), and so are the three accelerations together (a gyro-only
log: ``acc`` is None). Other column names and units (ms, us, ns, deg/s, g) are
mapped by :func:`read_log`'s options; everything inside is SI.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

import numpy as np

from .._core._csv import RowWriter
from .._core._csv import have_arrow as _have_arrow
from ..errors import InputError
from ..output._files import make_parent, open_temp, output_target, remove_created

__all__ = ["COLUMNS", "CabLog", "LogWriter", "reading_record", "write_log"]

#: Canonical column names, in file order.
COLUMNS = ("t", "omega_x", "omega_y", "omega_z", "a_x", "a_y", "a_z")


@dataclass(frozen=True, eq=False)
class CabLog:
    """A cab-motion record on a uniform time grid (SI units).

    Its figure is the kind of ``PLOT_KINDS`` (:meth:`plot`): the amplitude spectra.

    Attributes
    ----------
    t : ndarray, shape (n,) [s]
        Sample times, uniform steps.
    omega : ndarray, shape (n, 3) [rad/s]
        Angular velocity of the cab in cab axes (roll rate, pitch rate, yaw rate).
    acc : ndarray, shape (n, 3) [m/s^2], or None
        Specific force at the sensor point in cab axes (accelerometer reading); None
        for a gyro-only log (planning needs only ``t`` and ``omega``).
    source : str
        Where the record comes from (file name, or generator settings).
    has_omega_z : bool
        False when the log had no yaw rate (``omega[:, 2]`` is then zero).
    notes : tuple of str
        What was done to the data on reading (columns recognised, unit conversion,
        resampling).
    resampled : dict or None
        How the record was resampled onto its uniform grid (method, reason, fs_hz,
        max_abs_dt_error_s = max |dt - 1/fs| of the file's steps, gaps, ...), or None
        if the file's time base was uniform as is (:mod:`loadersim.motion.timebase`).
    """

    #: The figures :meth:`plot` draws; the first is the default.
    PLOT_KINDS: ClassVar[tuple[str, ...]] = ("spectra",)

    t: np.ndarray
    omega: np.ndarray
    acc: np.ndarray | None
    source: str = ""
    has_omega_z: bool = True
    notes: tuple[str, ...] = field(default=())
    resampled: dict | None = None

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        omega = np.asarray(self.omega, dtype=float)
        acc = None if self.acc is None else np.asarray(self.acc, dtype=float)
        if t.ndim != 1 or t.size < 2:
            raise InputError(f"CabLog.t must have shape (n,) with n >= 2, got {t.shape}")
        for name, a in (("omega", omega), ("acc", acc)):
            if a is not None and a.shape != (t.size, 3):
                raise InputError(f"CabLog.{name} must have shape ({t.size}, 3), got {a.shape}")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "omega", omega)
        object.__setattr__(self, "acc", acc)

    @property
    def has_acc(self) -> bool:
        """Whether the log has accelerations (False: gyro-only)."""
        return self.acc is not None

    @property
    def n(self) -> int:
        """Number of samples."""
        return self.t.size

    @property
    def dt(self) -> float:
        """Sample step [s] (mean over the record)."""
        return float((self.t[-1] - self.t[0]) / (self.n - 1))

    @property
    def fs(self) -> float:
        """Sample rate [Hz], ``1 / dt``."""
        return 1.0 / self.dt

    @property
    def rate(self) -> float:
        """Sample rate [Hz]; deprecated alias of :attr:`fs`."""
        warnings.warn("CabLog.rate is deprecated; use CabLog.fs", DeprecationWarning, stacklevel=2)
        return self.fs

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

    def plot(self, kind: str | None = None, *, ax=None, **options):
        """Figure of the amplitude spectra (the paper's Figs. 4 and 5); returns the Figure.

        ``kind``: "spectra" (the only one, :attr:`PLOT_KINDS`; it draws one axes per
        spectrum, so ``ax`` is refused); ``options``: ``fmax`` [Hz], the upper end of the
        frequency axes (default 20). The old ``plot(fmax)`` works with a DeprecationWarning.
        """
        from ..output.figures import plot_kind
        from .spectra import plot_spectra

        if isinstance(kind, int | float) and not isinstance(kind, bool):
            warnings.warn(
                "CabLog.plot(fmax) is deprecated; give plot(fmax=fmax)",
                DeprecationWarning,
                stacklevel=2,
            )
            kind, options = None, {"fmax": float(kind), **options}
        plot_kind("CabLog", self.PLOT_KINDS, (), kind, ax)
        return plot_spectra(self.spectra(), fmax=options.pop("fmax", 20.0), title=self.source)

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
    extra : sequence of str
        Names of more columns after the seven (a driven log's speed and heading, say);
        every reader of logs ignores them.
    """

    def __init__(
        self, path, *, source: str = "", overwrite: bool = False, fmt=None, extra=()
    ) -> None:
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
        self.columns = (*COLUMNS, *extra)
        if self.fmt == "csv":
            head = f"# loadersim cab-motion log v1; source: {source}\n"
            self._f.write((head + ",".join(self.columns) + "\n").encode())
        else:
            import pyarrow as pa
            import pyarrow.parquet as pq

            schema = pa.schema([(c, pa.float64()) for c in self.columns])
            schema = schema.with_metadata({"loadersim": f"cab-motion log v1; source: {source}"})
            self._writer = pq.ParquetWriter(self._f, schema)

    def write(self, t, omega, acc, extra=None) -> None:
        """Append samples: ``t`` (m,) [s], ``omega`` (m, 3) [rad/s], ``acc`` (m, 3) [m/s^2]
        and, with extra columns, ``extra`` (m, k)."""
        t = np.asarray(t, dtype=float)
        omega = np.asarray(omega, dtype=float)
        acc = np.asarray(acc, dtype=float)
        m, k = t.shape[0], len(self.columns) - len(COLUMNS)
        more = np.zeros((m, 0)) if extra is None and not k else np.asarray(extra, dtype=float)
        if t.ndim != 1 or omega.shape != (m, 3) or acc.shape != (m, 3) or more.shape != (m, k):
            raise InputError(
                f"LogWriter.write needs t (m,), omega (m, 3), acc (m, 3), extra (m, {k}); got "
                f"{t.shape}, {omega.shape}, {acc.shape}, {more.shape}"
            )
        cols = [t, omega[:, 0], omega[:, 1], omega[:, 2], acc[:, 0], acc[:, 1], acc[:, 2]]
        table = dict(zip(self.columns, [*cols, *more.T], strict=True))
        if self.fmt == "parquet":
            import pyarrow as pa

            self._writer.write_table(pa.table(table))
        else:
            self._rows.write(table)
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
    if log.acc is None:
        raise InputError(
            f"{path}: the log has no accelerations (gyro-only); a cab-motion log file holds "
            "all seven columns"
        )
    with LogWriter(path, source=log.source, overwrite=overwrite, fmt=fmt) as w:
        w.write(log.t, log.omega, log.acc)
    return Path(path)


def reading_record(log) -> dict:
    """What reading did to a log, for a result's ``summary.json``.

    ``{"resampled": the log's resampling record or None, "log_notes": [notes]}`` of
    any object with those attributes (a :class:`CabLog`, a streamed log), empty ones
    for others.
    """
    return {
        "resampled": getattr(log, "resampled", None),
        "log_notes": list(getattr(log, "notes", ())),
    }
