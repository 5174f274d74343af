"""The rules a cab-motion log meets, checked block by block (:class:`LogChecks`).

The reading options (:func:`log_read_options`: column names and units of a file),
the checks of values, times and sampling, and the resampling of a non-uniform
record onto a uniform grid (:func:`check_record`). :func:`loadersim.motion.logread.read_log`
runs them on a whole record, :mod:`loadersim.motion.logstream` on the blocks of a
long file; both give the same messages.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._core._scratch import READ_ROWS, medians
from ..errors import InputError, LogError
from .logs import COLUMNS

__all__ = [
    "REQUIRED_COLUMNS",
    "LogChecks",
    "check_file",
    "check_record",
    "log_read_options",
]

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


def _unit(value: str, table: dict, what: str) -> float:
    try:
        return table[value]
    except KeyError:
        raise InputError(f"{what} must be one of {', '.join(table)}, got {value!r}") from None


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
