"""Rows of a live run, kept on disk while it runs: binary appends, never a CSV in the loop.

Formatting a block of CSV takes milliseconds, far too long inside a 1 kHz cycle; a
block of doubles written as it is (``ndarray.tofile``) takes a few microseconds per row.
The spool writes the rows of each cycle in blocks of :data:`BLOCK` to a scratch file
beside the recording and gives them back, block by block, after the platform is parked,
when the recording (:mod:`loadersim.live.recording`) formats them.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

__all__ = ["RowSpool"]

#: Rows per write (1024 cycles, about 1 s at 1 kHz: at most that much is lost to a crash).
BLOCK = 1024


class RowSpool:
    """Append rows of ``width`` doubles to a scratch file in ``directory``."""

    def __init__(self, directory, width: int, name: str = "live"):
        self.path = Path(directory) / f".{name}.loadersim-{os.getpid()}.rows"
        self.width = width
        self._f = open(self.path, "wb")
        self._block = np.empty((BLOCK, width))
        self._n = 0
        self.rows = 0

    def add(self, row) -> None:
        """One row (width,), copied."""
        self._block[self._n] = row
        self._n += 1
        if self._n == BLOCK:
            self._flush()

    def _flush(self) -> None:
        self._block[: self._n].tofile(self._f)
        self.rows += self._n
        self._n = 0

    def blocks(self, size: int = 1 << 15):
        """The rows written, in blocks of at most ``size`` rows (after :meth:`finish`)."""
        data = np.memmap(self.path, dtype=float, mode="r") if self.rows else np.empty(0)
        data = data.reshape(-1, self.width)
        for a in range(0, data.shape[0], size):
            yield np.array(data[a : a + size])

    def finish(self) -> None:
        """Write what is left of the last block and close the file for writing."""
        if not self._f.closed:
            self._flush()
            self._f.close()

    def remove(self) -> None:
        self.finish()
        self.path.unlink(missing_ok=True)
