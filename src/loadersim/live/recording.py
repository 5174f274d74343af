"""The recording of the live loop: every cycle, one CSV file (``--record FILE``).

:class:`Recorder` writes it block by block (the loop fills a preallocated block of
rows and hands it over; the numbers are formatted on worker threads by the project's
CSV writer, :class:`loadersim._core._csv.RowWriter`, shortest round-trip form), into
a temporary file beside FILE that is renamed onto FILE at :meth:`Recorder.close`
(nothing the user had is lost; an existing FILE is refused unless ``force``). After
a crash, :meth:`Recorder.abort` keeps what was written as ``NAME.partial.csv``.

The layout (comment lines, columns) is that of :mod:`loadersim.output.recording`,
whose :func:`read_recording` reads it back; ``inspect`` and ``plan`` read its input
columns as a cab log, ``simulate`` its setpoint columns as a plan, ``report`` all of
it (``docs/live.md``, "Recording").
"""

from __future__ import annotations

import os
import queue
import shutil
import threading
from pathlib import Path

import numpy as np

from .._core._csv import RowWriter, write_header
from .._core._json import dumps
from ..errors import InputError
from ..output._files import make_parent, open_temp, output_target, remove_created, where
from ..output.recording import (
    FORMAT_LINE,
    META_PREFIX,
    RECORDING_COLUMNS,
    SUMMARY_BYTES,
    SUMMARY_PREFIX,
    Recording,
    read_recording,
)

__all__ = ["RECORDING_COLUMNS", "Recorder", "Recording", "partial_path", "read_recording"]

#: Column indices of what the recorder's own summary counts.
_COL = {name: j for j, name in enumerate(RECORDING_COLUMNS)}
#: Largest meta line [bytes]: the readers look for the header in the first 64 KiB.
META_BYTES = 32768


def partial_path(target: Path) -> Path:
    """Where an aborted recording of ``target`` is kept: ``NAME.partial.csv`` (or
    ``NAME.partial-2.csv``, ... when that exists: nothing is replaced)."""
    stem, suffix = target.stem, target.suffix or ".csv"
    p, i = target.with_name(f"{stem}.partial{suffix}"), 1
    while os.path.lexists(p):
        i += 1
        p = target.with_name(f"{stem}.partial-{i}{suffix}")
    return p


def _summary_line(summary: dict, size: int) -> bytes | None:
    """The summary comment padded to ``size`` bytes (ending in a newline), or None
    when it does not fit."""
    line = (SUMMARY_PREFIX + dumps(summary, separators=(",", ":"))).encode()
    if len(line) + 1 > size:
        return None
    return line + b" " * (size - 1 - len(line)) + b"\n"


class Recorder:
    """Write a live recording, block by block.

    Parameters
    ----------
    path : path-like
        FILE of ``--record FILE``; checked (and its parent created) here.
    fs : float [Hz]
        The loop's rate (``meta["fs_hz"]``).
    meta : dict
        What the run is (source, options, state names as ``"states"``, ...), one
        JSON comment line of at most 32 KiB.
    force : bool, default False
        Replace an existing FILE (at :meth:`close`); without it an existing FILE is
        refused here.
    option : str, optional
        The option that gave ``path``, for the messages (e.g. ``"--record"``).
    extra : sequence of str
        The source's own columns after the 26 (the loader's controls and state:
        ``LoaderSource.record_columns``); readers of recordings keep them.

    Raises
    ------
    InputError
        FILE exists (without ``force``), is a directory, or cannot be written; meta
        too large.
    """

    def __init__(self, path, fs: float, meta: dict, *, force: bool = False, option=None,
                 extra=()):  # fmt: skip
        shown = Path(path)
        target = output_target(shown, option)
        if target.is_dir():
            raise InputError(f"{where(shown, option)}: is a directory; give a file name")
        if os.path.lexists(target) and not (force and target.is_file()):
            raise InputError(
                f"{where(shown, option)}: the file exists; give another name or --force to "
                "replace it"
            )
        meta_line = (META_PREFIX + dumps({"fs_hz": float(fs), **meta})).encode()
        if len(meta_line) > META_BYTES:
            raise InputError(f"the recording's meta is {len(meta_line)} bytes; at most 32 KiB")
        created = make_parent(target, option, shown)
        try:
            fd, self._part = open_temp(target, option, shown)
        except InputError:
            remove_created(created)
            raise
        self.path, self.fs, self.force = target, float(fs), force
        self._f = os.fdopen(fd, "wb")
        self._f.write(f"{FORMAT_LINE}\n".encode() + meta_line + b"\n")
        self._summary_at = self._f.tell()
        self._f.write(_summary_line({"complete": False}, SUMMARY_BYTES))
        self.columns = (*RECORDING_COLUMNS, *extra)  # a source's own after the 26
        write_header(self._f, self.columns)
        self._rows = RowWriter(self._f)
        # The rows go to the file on a thread of the recorder's: write() only copies
        # and queues (the loop's thread never waits for the formatting or the disk).
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._drain, name="loadersim-recorder", daemon=True)
        self._thread.start()
        self._n = 0
        self._kept: list[np.ndarray] = []  # state, rejected and the timing, float32
        self._done = False

    def write(self, rows) -> None:
        """Append ``rows`` (m, 26 + extra) in the order of :attr:`columns`.

        The rows are copied and queued (a few tens of microseconds for 1000 rows);
        the recorder's thread formats and writes them. The caller may refill its
        block at once. An error of the writing thread is raised here or at close.
        """
        rows = np.asarray(rows, dtype=float)
        if rows.ndim != 2 or rows.shape[1] != len(self.columns):
            raise InputError(
                f"Recorder.write takes rows of shape (m, {len(self.columns)}), got {rows.shape}"
            )
        if self._done:
            raise InputError("the recording is closed")
        if self._error is not None:
            raise self._error
        self._queue.put(rows.T.copy())  # one contiguous row of numbers per column
        keep = [_COL[c] for c in ("t", "state", "rejected", "compute_us", "latency_us", "late_us")]
        self._kept.append(rows[:, keep].astype(np.float32))
        self._n += rows.shape[0]

    def _drain(self) -> None:
        """The writing thread: queued blocks to the RowWriter until the None at the end."""
        while (cols := self._queue.get()) is not None:
            if self._error is None:
                try:
                    self._rows.write(dict(zip(self.columns, cols, strict=True)))
                except BaseException as exc:  # kept for the caller's thread
                    self._error = exc

    def summary(self) -> dict:
        """What the recorder counts itself: rows, duration, rejected inputs, the
        states' durations [s], and the timing (p50, p99, max [us]; cycles that
        started more than one period late)."""
        kept = np.concatenate(self._kept) if self._kept else np.zeros((0, 6), np.float32)
        state, rejected = kept[:, 1], kept[:, 2]
        codes, counts = np.unique(state[np.isfinite(state)], return_counts=True)
        timing = {}
        for j, name in ((3, "compute_us"), (4, "latency_us"), (5, "late_us")):
            v = kept[:, j][np.isfinite(kept[:, j])].astype(float)
            p = np.percentile(v, [50, 99]) if v.size else [np.nan, np.nan]
            top = v.max() if v.size else np.nan
            # float32 keeps the timing in 1/4 of the memory; rounded to 1 ns in the summary
            vals = zip(("p50", "p99", "max"), (*p, top), strict=True)
            timing[name] = {k: round(float(x), 3) for k, x in vals}
        late = kept[:, 5][np.isfinite(kept[:, 5])]
        return {
            "complete": True,
            "rows": self._n,
            "duration_s": self._n / self.fs,
            "rejected_inputs": int(np.nansum(rejected)),
            "state_durations_s": {
                str(int(c)): n / self.fs for c, n in zip(codes, counts, strict=True)
            },
            "timing": timing,
            "cycles_late_over_one_period": int(np.sum(late > 1e6 / self.fs)),
        }

    def _finish(self, summary: dict) -> bool:
        """Write the pending rows and the summary (in its block, else by rewriting the
        file with a larger one); close the file. Returns whether it is whole."""
        self._done = True
        self._queue.put(None)
        self._thread.join()
        try:
            if self._error is not None:
                raise OSError(str(self._error))
            self._rows.close()
            block = _summary_line(summary, SUMMARY_BYTES)
            if block is not None:
                self._f.seek(self._summary_at)
                self._f.write(block)
            self._f.close()
            if block is None:
                self._rewrite(summary)
            return True
        except OSError:
            self._rows.abort()
            self._f.close()
            return False

    def _rewrite(self, summary: dict) -> None:
        """Copy the part file with a summary block large enough for ``summary``."""
        line = (SUMMARY_PREFIX + dumps(summary, separators=(",", ":"))).encode()
        fd, tmp = open_temp(self.path)
        with open(self._part, "rb") as src, os.fdopen(fd, "wb") as dst:
            dst.write(src.read(self._summary_at))
            dst.write(_summary_line(summary, len(line) + 1))
            src.seek(self._summary_at + SUMMARY_BYTES)
            shutil.copyfileobj(src, dst, 1 << 20)
        os.replace(tmp, self._part)

    def close(self, summary: dict | None = None) -> Path:
        """Finish the recording: its summary (the recorder's own counts,
        :meth:`summary`, updated with ``summary``, e.g. the loop's counters and
        deadline misses) in the reserved block, the file renamed onto FILE.

        Returns the path of FILE. Raises InputError when FILE appeared meanwhile
        (without ``force``): the recording is then kept as ``NAME.partial.csv``.
        """
        if self._done:
            raise InputError("the recording is closed")
        whole = self._finish({**self.summary(), **(summary or {})})
        if not whole or (os.path.lexists(self.path) and not self.force):
            kept = self._keep_partial()
            raise InputError(
                f"{self.path}: {'could not be finished' if not whole else 'appeared meanwhile'}"
                f"; the recording is kept as {kept}"
            )
        os.replace(self._part, self.path)
        return self.path

    def abort(self, summary: dict | None = None) -> Path:
        """Keep what was recorded as ``NAME.partial.csv`` (after a crash); its path.

        The rows written so far and the summary (``"complete": false``) are kept.
        """
        if self._done:
            return self._part
        self._finish({**self.summary(), **(summary or {}), "complete": False})
        return self._keep_partial()

    def _keep_partial(self) -> Path:
        p = partial_path(self.path)
        os.replace(self._part, p)
        self._part = p
        return p

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            if not self._done:
                self.close()
        else:
            self.abort()
