"""Scratch columns for long records, and exact order statistics over them.

A long log is planned in blocks (:mod:`loadersim.planning.blockplan`); what a later pass needs
again (the log's columns, the filtered demand, the powers) goes to a scratch file
of float64 rows, written and read back with explicit file reads (not ``np.memmap``:
touched pages of a map count in the resident size, pages read into a buffer do not).
:class:`MemoryColumns` has the same interface over arrays in memory, for the
whole-record callers (:func:`loadersim.motion.cablog.read_log`).

:func:`order_statistics` selects the k-th smallest of the values of a scratch
column exactly, without holding them: a radix selection on the 64 bits of the
doubles, 16 bits a pass. Each pass counts the candidates by their next 16 bits
(a histogram of 65536 buckets), keeps the bucket that holds the rank, and, once a
bucket holds at most :data:`COLLECT_LIMIT` values, collects them and takes the
order statistic with ``np.partition``. The values' bit patterns are mapped to
unsigned keys that sort as the doubles do, so the result is the value
``np.partition`` of the whole column would give, bit for bit; at most five passes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

#: Rows per read when a pass streams a scratch column.
READ_ROWS = 1 << 18
#: A bucket of at most this many candidates is collected and partitioned in memory
#: (2 MB of doubles); larger ones are split by the next 16 bits.
COLLECT_LIMIT = 1 << 18

_SIGN = np.uint64(1 << 63)


class ScratchColumns:
    """A temporary file of float64 rows, ``width`` columns, appended and read by rows.

    Parameters
    ----------
    directory : path-like
        Where the file goes (a scratch directory the caller removes).
    name : str
        File name.
    width : int
        Columns per row.
    """

    def __init__(self, directory, name: str, width: int) -> None:
        self.path = Path(directory) / name
        self.width = int(width)
        self.n = 0
        self._f = open(self.path, "w+b", buffering=0)  # closed in close()
        self._row = 8 * self.width

    def append(self, rows) -> None:
        """Append ``rows``, shape (m, width) (or (m,) for one column)."""
        rows = np.ascontiguousarray(rows, dtype=float).reshape(-1, self.width)
        self.write_at(self.n, rows)

    def write_at(self, start: int, rows) -> None:
        """Write ``rows`` (m, width) at row ``start`` (at most the current end)."""
        rows = np.ascontiguousarray(rows, dtype=float).reshape(-1, self.width)
        view = memoryview(rows).cast("B")
        self._f.seek(start * self._row)
        done = 0
        while done < len(view):
            done += self._f.write(view[done:])
        self.n = max(self.n, start + rows.shape[0])

    def read(self, start: int, stop: int) -> np.ndarray:
        """Rows ``start`` to ``stop`` (clipped to the file), shape (m, width)."""
        start, stop = max(0, start), min(self.n, stop)
        out = np.empty((max(0, stop - start), self.width))
        view = memoryview(out).cast("B")
        self._f.seek(start * self._row)
        done = 0
        while done < len(view):
            got = self._f.readinto(view[done:])
            if not got:
                raise OSError(f"{self.path}: scratch file ended early")
            done += got
        return out

    def blocks(self, rows: int = READ_ROWS):
        """Iterate over the rows in blocks of at most ``rows``."""
        for a in range(0, self.n, rows):
            yield self.read(a, a + rows)

    def close(self) -> None:
        """Close and delete the file."""
        self._f.close()
        self.path.unlink(missing_ok=True)


class MemoryColumns:
    """The interface of :class:`ScratchColumns` over arrays held in memory."""

    def __init__(self, width: int) -> None:
        self.width = int(width)
        self._parts: list[np.ndarray] = []
        self._all: np.ndarray | None = None
        self.n = 0

    def append(self, rows) -> None:
        rows = np.asarray(rows, dtype=float).reshape(-1, self.width)
        self._parts.append(rows)
        self._all = None
        self.n += rows.shape[0]

    def array(self) -> np.ndarray:
        """All rows, shape (n, width)."""
        if self._all is None:
            self._all = (
                self._parts[0] if len(self._parts) == 1 else np.concatenate(self._parts, axis=0)
            )
            self._parts = [self._all]
        return self._all

    def read(self, start: int, stop: int) -> np.ndarray:
        return self.array()[max(0, start) : stop]

    def blocks(self, rows: int = READ_ROWS):
        yield self.array()

    def close(self) -> None:
        self._parts, self._all = [], None


def _keys(x: np.ndarray) -> np.ndarray:
    """Unsigned keys that sort as the doubles ``x`` do (-0.0 just below +0.0)."""
    b = np.ascontiguousarray(x, dtype=float).view(np.uint64)
    return np.where(b >> np.uint64(63) != 0, ~b, b | _SIGN)


def _value(key: int) -> float:
    b = np.uint64(key)
    bits = b & ~_SIGN if b & _SIGN else ~b
    return float(np.array([bits], dtype=np.uint64).view(float)[0])


def order_statistics(blocks, n: int, queries, *, limit: int | None = None) -> dict:
    """Exact order statistics of columns read block by block.

    Parameters
    ----------
    blocks : callable
        ``blocks()`` iterates over arrays of shape (m, k), the rows of the record in
        order; it is called once per pass.
    n : int
        Number of rows.
    queries : iterable of (int, int)
        (column, rank) pairs: the value of rank r (0-based, ascending) in column j.
    limit : int, optional
        Collect a bucket once it holds at most this many values (default
        :data:`COLLECT_LIMIT`).

    Returns
    -------
    dict
        {(column, rank): value}; NaN for a column that holds a NaN (as ``np.median``).
    """
    limit = COLLECT_LIMIT if limit is None else limit
    # Each query: [column, rank within the candidates, key prefix, bits fixed, count].
    todo = {q: [q[0], q[1], 0, 0, n] for q in set(queries)}
    done: dict = {}
    nan_cols: set = set()
    first = True
    while todo:
        split = {q: np.zeros(65536, np.int64) for q, s in todo.items() if s[4] > limit}
        # Queries whose candidates are few enough share one bag per (column, prefix).
        bags = {(s[0], s[2], s[3]): [] for q, s in todo.items() if q not in split}
        for x in blocks():
            if first:
                nan_cols.update(np.flatnonzero(np.isnan(x).any(axis=0)).tolist())
            _sort_block(x, todo, split, bags)
        first = False
        for (j, prefix, bits), parts in bags.items():
            mine = [
                q
                for q, s in todo.items()
                if q not in split and (s[0], s[2], s[3]) == (j, prefix, bits)
            ]
            vals = np.partition(np.concatenate(parts), sorted({todo[q][1] for q in mine}))
            for q in mine:
                done[q] = float(vals[todo.pop(q)[1]])
        for q, hist in split.items():
            _narrow(todo, done, q, hist)
    return {q: (np.nan if q[0] in nan_cols else v) for q, v in done.items()}


def _sort_block(x, todo: dict, split: dict, bags: dict) -> None:
    """One block of a pass: count the candidates of the queries in ``split`` by their
    next 16 bits, and collect the candidates of each bag (column, prefix, bits)."""
    keys = {j: _keys(x[:, j]) for j in {s[0] for s in todo.values()}}

    def candidates(j: int, prefix: int, bits: int):
        k = keys[j]
        return slice(None) if not bits else (k >> np.uint64(64 - bits)) == np.uint64(prefix)

    for q, hist in split.items():
        j, _, prefix, bits, _ = todo[q]
        digit = (keys[j][candidates(j, prefix, bits)] >> np.uint64(48 - bits)) & np.uint64(0xFFFF)
        hist += np.bincount(digit.astype(np.intp), minlength=65536)
    for (j, prefix, bits), bag in bags.items():
        bag.append(np.array(x[candidates(j, prefix, bits), j]))


def _narrow(todo: dict, done: dict, q, hist) -> None:
    """Keep the bucket of the histogram ``hist`` that holds the rank of query ``q``."""
    s = todo[q]
    cum = np.cumsum(hist)
    j = int(np.searchsorted(cum, s[1], side="right"))
    s[1] -= int(cum[j - 1]) if j else 0
    s[2], s[3], s[4] = (s[2] << 16) | j, s[3] + 16, int(hist[j])
    if s[3] == 64:  # every candidate has this bit pattern
        done[q] = _value(s[2])
        del todo[q]


def medians(blocks, n: int, columns, *, limit: int | None = None) -> list[float]:
    """Exact medians of the given columns, as ``np.median`` gives them (mean of the two
    middle values for even n), by :func:`order_statistics`."""
    ranks = [(n - 1) // 2, n // 2]
    got = order_statistics(blocks, n, [(j, r) for j in columns for r in ranks], limit=limit)
    return [float(np.mean([got[(j, ranks[0])], got[(j, ranks[1])]])) for j in columns]
