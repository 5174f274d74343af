"""The rules a cab-motion log meets, checked block by block (:class:`LogChecks`).

The checks of values, times, sampling and units, and the resampling of a record
whose time base is not uniform onto a uniform grid (:func:`check_record`), by the
one rule of :mod:`loadersim.motion.timebase`. The reading options (column names
and units of a file) are :mod:`loadersim.motion.logoptions`'s.
:func:`loadersim.motion.logread.read_log` runs the checks on a whole record,
:mod:`loadersim.motion.logstream` on the blocks of a long file; both give the same
messages. Every message names a place in the file as an editor shows it: the
1-based line of a CSV file (comment and header lines counted), the 1-based row of
a Parquet file.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._core._scratch import READ_ROWS, medians
from ..errors import LogError
from ..output.recording import recording_note
from .logoptions import (
    ACC_COLUMNS,
    ACC_UNITS,
    OMEGA_UNITS,
    REQUIRED_COLUMNS,
    TIME_UNITS,
    ReadOptions,
    log_read_options,
)
from .logs import COLUMNS
from .timebase import (
    GAP_FACTOR,
    MAX_BRIDGE,
    MIN_RATE,
    UNIFORM_RTOL,
    is_uniform,
    keeps_origin,
    step_count,
)

__all__ = [
    "ACC_UNITS",
    "GAP_FACTOR",
    "MAX_BRIDGE",
    "MIN_RATE",
    "OMEGA_UNITS",
    "REQUIRED_COLUMNS",
    "TIME_UNITS",
    "LogChecks",
    "check_file",
    "check_record",
    "log_read_options",
]

#: Above this |omega| [rad/s] a rad/s column is taken for deg/s given as rad/s: the
#: paper's largest rate is 4.5 rad/s, a cab that turns at 30 rad/s (1700 deg/s) is
#: not riding, it is tumbling.
OMEGA_SUSPECT = 30.0
#: Standard gravity [m/s^2] (the factor of ``acc_unit="g"``).
G = ACC_UNITS["g"]
#: An accelerometer reads specific force: its mean over a ride is gravity, 1 g, in
#: whatever orientation (or about 0 where an export removed gravity). A mean of
#: |(a_x, a_y, a_z)| within this range of g, in the numbers of the file, is gravity
#: in the other unit than the one given: 1 in a log said to be in m/s^2, 9.8 in one
#: said to be in g.
GRAVITY_LIKE = (0.8, 1.25)


def check_file(path: Path) -> None:
    """Refuse ``path`` (:class:`LogError`, one line) unless it is a file.

    Parameters
    ----------
    path : Path
        The log's path.
    """
    if not path.is_file():
        raise LogError(f"{path}: no such file" if not path.exists() else f"{path}: not a file")


class LogChecks:
    """The rules a cab-motion log meets, checked block by block.

    :func:`read_log` runs them on the whole record as one block, the streaming reader
    of long logs (:mod:`loadersim.motion.logstream`) on the blocks of the file, through
    :func:`check_record`. Each rule records the first row that breaks it, and the
    errors are raised in a fixed order once a pass is through, so a file gives the
    same message however it is split.

    ``ro`` is resolved against the file's ``header`` here
    (:meth:`loadersim.motion.logoptions.ReadOptions.resolved`); ``line0`` is the file
    line of the first data row of a CSV file (``row_word="line"``), 0 for Parquet.
    """

    def __init__(self, path: Path, ro: ReadOptions, header, *, line0: int, row_word: str):
        self.path, self.header = path, list(header)
        self.ro = ro = ro.resolved(self.header, path)
        self.line0, self.row_word = line0, row_word
        self.has_z = ro.mapping["omega_z"] in self.header
        self.has_acc = all(ro.mapping[c] in self.header for c in ACC_COLUMNS)
        self.n = 0
        self._bad: dict[str, tuple[int, float]] = {}  # column -> first non-finite (row, value)
        self._back = None  # (row, t before, t) of the first time that does not go forward
        self._t_first = self._t_last = None
        self._acc_sum = np.zeros(3)  # sums of the accelerations, file units
        self.resampled: dict | None = None
        self.notes: list[str] = list(ro.notes)
        if (note := recording_note(path, self.header)) is not None:
            self.notes.append(note)
        self._peak = np.full(3, -np.inf)  # largest |omega| [rad/s] of each column ...
        self._peak_at = np.zeros(3, dtype=np.int64)  # ... and its first row
        self._peak_val = np.zeros(3)

    def where(self, k: int) -> str:
        """Data row ``k`` (from 0) as an editor shows it: the file's line, or row from 1."""
        if self.row_word == "line":
            return f"line {self.line0 + k}"
        return f"row {k + 1}"

    def require(self) -> None:
        """Refuse a log whose header lacks a required column, or part of the accelerations.

        Time and the roll and pitch rates are required; ``omega_z`` and the three
        accelerations (all or none: a gyro-only log) are optional, but a column the
        caller mapped must be there.
        """
        ro, m = self.ro, self.ro.mapping
        some_acc = [c for c in ACC_COLUMNS if m[c] in self.header]
        needed = [*REQUIRED_COLUMNS, *ro.explicit, *(ACC_COLUMNS if some_acc else ())]
        for c in dict.fromkeys(needed):
            if m[c] not in self.header:
                hint = f" (mapped from {c!r})" if m[c] != c else ""
                part = (
                    " (a log has all three accelerations or none)"
                    if c in ACC_COLUMNS and c not in ro.explicit
                    else ""
                )
                raise LogError(
                    f"{self.path}: missing column {m[c]!r}{hint}{part}; the file has "
                    f"{', '.join(map(repr, self.header))}; map names with {ro.map_hint(c)}"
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
            self._t_first = t[:1] if self._t_first is None else self._t_first
            self._t_last = t[-1:]
        omega = np.zeros((t.size, 3))
        for i, c in enumerate(("omega_x", "omega_y", "omega_z")):
            if m[c] in raw:
                omega[:, i] = raw[m[c]]
        self.track(omega, n0)
        stores[0].append(t)
        stores[1].append(omega)
        if self.has_acc:
            acc = np.stack([raw[m[c]] for c in ACC_COLUMNS], axis=-1)
            self._acc_sum += acc.sum(axis=0)
            if stores[2] is not None:
                stores[2].append(acc)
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

    def _too_slow(self, h: float) -> LogError:
        """The error of a grid step ``h`` [s] slower than MIN_RATE, with the unit to try."""
        ro, ts, unit = self.ro, self.ro.ts, self.ro.time_unit
        finer = [u for u, f in TIME_UNITS.items() if f < ts and 1.0 / (h / ts * f) >= MIN_RATE]
        advice = (
            f"if the times are in {finer[0]}, {ro.hint('time_unit', finer[0])}"
            if finer
            else f"give a log sampled at {MIN_RATE:g} Hz or more"
        )
        return LogError(
            f"{self.path}: column {ro.mapping['t']!r}: median time step {h / ts:g} {unit} "
            f"({1.0 / h:.3g} Hz) is below {MIN_RATE:g} Hz; {advice}"
        )

    def check_steps(self, h_median: float, step_blocks) -> float | None:
        """Check the sampling by the rule of :mod:`loadersim.motion.timebase`.

        ``step_blocks`` iterates over (row of the first step, t) blocks whose
        consecutive differences are the steps (each block overlaps the last by one).
        Returns None if the time base is uniform as is, else the grid step [s] to
        resample onto (:meth:`resampling` then says how).
        """
        ro, m, ts, unit = self.ro, self.ro.mapping, self.ro.ts, self.ro.time_unit
        if 1.0 / h_median < MIN_RATE:
            raise self._too_slow(h_median)
        first, long, gaps = None, None, [0, 0.0]  # first gap, first too long, (count, longest)
        lo, hi, steps = np.inf, -np.inf, 0
        jit = [np.inf, -np.inf]  # shortest and longest step that is not a gap
        for k0, t in step_blocks:
            dtv = np.diff(t)
            lo, hi = min(lo, float(dtv.min())), max(hi, float(dtv.max()))
            steps += step_count(dtv, h_median)
            gap = dtv > GAP_FACTOR * h_median
            if not gap.all():
                jit = [min(jit[0], float(dtv[~gap].min())), max(jit[1], float(dtv[~gap].max()))]
            if gap.any():
                j = np.flatnonzero(gap)
                gaps = [gaps[0] + j.size, max(gaps[1], float(dtv[j].max()))]
                first = first or (k0 + int(j[0]), float(dtv[j[0]]), float(t[j[0]]))
                jl = np.flatnonzero(dtv > MAX_BRIDGE * h_median)
                if long is None and jl.size:
                    long = (k0 + int(jl[0]), float(dtv[jl[0]]), float(t[jl[0]]))
        h = (float(self._t_last[0]) - float(self._t_first[0])) / steps
        if first is not None and (not ro.resample or long is not None):
            k, dt, tk = long or first
            raise LogError(
                f"{self.path}: column {m['t']!r}, {self.where(k + 1)}: gap of {dt / ts:g} "
                f"{unit} after t = {float(tk / ts)!r} (step {h / ts:g} {unit}); "
                + (
                    f"too long to bridge (more than {MAX_BRIDGE:g} steps); split the log at the gap"
                    if ro.resample
                    else f"give a log without gaps, or {ro.hint('resample', True)} to "
                    f"interpolate gaps of up to {MAX_BRIDGE:g} steps"
                )
            )
        if is_uniform(lo, hi, h):
            return None
        self._steps = (steps, lo, hi, max(jit[1] - h, h - jit[0], 0.0), *gaps)
        return h

    def resampling(self, t0: float, t1: float, h: float) -> tuple[int, bool]:
        """Start resampling onto t0 + h k: the number of samples, and whether the times
        keep their origin (else they count from the first sample). Records it all."""
        steps, lo, hi, jitter, gaps, longest = self._steps
        m = steps + 1  # t1 = t0 + h steps, up to rounding
        keep = keeps_origin(t0, t1, h)
        why = []
        if jitter > UNIFORM_RTOL * h:
            why.append(f"steps jitter by up to {jitter:.3g} s ({100 * jitter / h:.3g} % of a step)")
        if gaps:
            why.append(f"{gaps} gap(s) bridged, the longest {longest:.6g} s")
        self.resampled = {
            "method": "linear interpolation",
            "reason": "; ".join(why),
            "fs_hz": 1.0 / h,
            "step_s": h,
            "samples_in": self.n,
            "samples_out": m,
            "min_dt_s": lo,
            "max_dt_s": hi,
            "max_abs_dt_error_s": max(hi - h, h - lo),
            "max_jitter_s": jitter,
            "gaps": gaps,
            "longest_gap_s": longest if gaps else None,
            "time_origin_s": None if keep else t0,
        }
        self.notes.append(
            f"resampled onto a uniform grid by linear interpolation: {1 / h:.6g} Hz (step "
            f"{h:.6g} s), {m} samples from {self.n}; {'; '.join(why)}; max |dt - 1/fs| = "
            f"{max(hi - h, h - lo):.3g} s"
            + (
                ""
                if keep
                else f"; times counted from the first sample (t0 = {t0!r} s), as floats "
                "that large cannot hold a uniform step"
            )
        )
        return m, keep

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
        """Refuse rates that are deg/s given as rad/s and accelerations in the other unit
        than given; note the unit conversions."""
        ro = self.ro
        if ro.ws != 1.0:
            self.notes.append(f"angular velocity converted from {ro.omega_unit} to rad/s")
        if ro.acs != 1.0 and self.has_acc:
            self.notes.append(f"acceleration converted from {ro.acc_unit} to m/s^2 (g = 9.80665)")
        if not self.has_acc:
            self.notes.append("no accelerations (a gyro-only log): t and the rates are read")
        if not ro.check_units:
            return
        i = int(np.argmax(self._peak))
        if self._peak[i] > OMEGA_SUSPECT:
            c = ("omega_x", "omega_y", "omega_z")[i]
            k = int(self._peak_at[i])
            raise LogError(
                f"{self.path}: column {ro.mapping[c]!r}, {self.where(k)}: "
                f"{self._peak_val[i]:.4g} rad/s is above {OMEGA_SUSPECT:g} rad/s and looks "
                f"like deg/s; {ro.hint('omega_unit', 'deg/s')}"
            )
        if self.has_acc:
            self._check_gravity()

    def _check_gravity(self) -> None:
        """Refuse accelerations whose mean is gravity in the other unit than given."""
        ro = self.ro
        mean = self._acc_sum / self.n
        size = float(np.linalg.norm(mean))
        in_g = ro.acs == G
        lo, hi = (G * x for x in GRAVITY_LIKE) if in_g else GRAVITY_LIKE
        if lo <= size <= hi:
            names = ", ".join(ro.mapping[c] for c in ACC_COLUMNS)
            raise LogError(
                f"{self.path}: columns {names}: the mean specific force is {size:.4g} "
                f"{ro.acc_unit} (gravity: 1 g = {G} m/s^2), which looks like "
                f"{'m/s^2' if in_g else 'g'}; {ro.hint('acc_unit', 'm/s2' if in_g else 'g')}"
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
        (acc None if not kept or not in the file), resampled if the time base is not
        uniform as is (:mod:`loadersim.motion.timebase`).
    """
    for raw in raw_blocks:
        chk.feed(raw, stores)
    if not chk.has_acc and stores[2] is not None:
        stores[2].close()
        stores = (*stores[:2], None)
    chk.end_values()
    h = chk.check_steps(_median_step(stores[0]), _step_blocks(stores[0]))
    if h is not None:
        stores = _resampled(chk, stores, h, new_columns)
    chk.end_units()
    return stores


def _resampled(chk: LogChecks, stores, h: float, new_columns, rows: int = READ_ROWS):
    """The record linearly interpolated onto t0 + h k (``np.interp``, window by window:
    every output sample sees the two input samples around it, so it equals the one-shot
    interpolation bit for bit).

    The interpolation runs on times counted from t0 (exact differences of nearby
    floats), so epoch times lose nothing to their size; the output keeps the origin
    where its floats can hold the step (:func:`loadersim.motion.timebase.keeps_origin`).
    """
    t_in = stores[0]
    n = t_in.n
    t0, t1 = float(t_in.read(0, 1)[0, 0]), float(t_in.read(n - 1, n)[0, 0])
    m, keep = chk.resampling(t0, t1, h)
    widths = [1] + [s.width for s in stores[1:] if s is not None]
    out = [new_columns(w, f"resampled{i}") for i, w in enumerate(widths)]
    inputs = [s for s in stores if s is not None]
    buf = [np.empty((0, w)) for w in widths]
    pos = 0
    for a in range(0, m, rows):
        tu = h * np.arange(a, min(a + rows, m))
        while pos < n and (buf[0].shape[0] == 0 or buf[0][-1, 0] < tu[-1]):
            new = [s.read(pos, pos + rows) for s in inputs]
            new[0] = new[0] - t0
            buf = [np.concatenate([b, x]) for b, x in zip(buf, new, strict=True)]
            pos += rows
        lo = max(0, int(np.searchsorted(buf[0][:, 0], tu[0], side="right")) - 1)
        buf = [b[lo:] for b in buf]
        xp = buf[0][:, 0]
        vals = [np.stack([np.interp(tu, xp, c) for c in b.T], axis=-1) for b in buf[1:]]
        for o, v in zip(out, [tu + t0 if keep else tu, *vals], strict=True):
            o.append(v)
    for s in inputs:
        s.close()
    return (*out, None) if stores[2] is None else tuple(out)
