"""Writing named columns of float64 to CSV at full precision, fast."""

from __future__ import annotations

from collections import deque
from concurrent.futures import ThreadPoolExecutor

import numpy as np

#: Threads formatting CSV text (Arrow's CSV writer is single-threaded per call).
_WORKERS = 2


def have_arrow() -> bool:
    """Whether pyarrow (the fast CSV path, and Parquet) is installed."""
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        return False
    return True


def _csv_text(tbl) -> bytes:
    """CSV text of an Arrow table, no header."""
    import pyarrow as pa
    import pyarrow.csv as pc

    sink = pa.BufferOutputStream()
    pc.write_csv(tbl, sink, pc.WriteOptions(include_header=False))
    return sink.getvalue().to_pybytes()


class RowWriter:
    """Append rows of named float64 columns to a binary file as CSV text, no header.

    With pyarrow (``arrow=True``), doubles are printed in their shortest round-trip
    form, formatted on worker threads (Arrow releases the GIL) in row slices while the
    caller computes the next chunk, and written in order; without it, ``%.17g``. Either
    way they read back to the same float64. :meth:`close` writes what is pending;
    :meth:`abort` drops it.
    """

    def __init__(self, f, *, arrow: bool | None = None) -> None:
        self._f = f
        self._arrow = have_arrow() if arrow is None else arrow
        self._pending: deque = deque()  # CSV text being formatted, in file order
        self._pool = None

    def write(self, columns: dict[str, np.ndarray]) -> None:
        """Append the rows of ``columns`` (equal-length 1-D arrays, in column order)."""
        if not self._arrow:
            block = np.column_stack([np.asarray(v, dtype=float) for v in columns.values()])
            np.savetxt(self._f, block, fmt="%.17g", delimiter=",")
            return
        import pyarrow as pa

        if self._pool is None:
            self._pool = ThreadPoolExecutor(max_workers=_WORKERS)
        tbl = pa.table({k: np.ascontiguousarray(v, dtype=float) for k, v in columns.items()})
        m = tbl.num_rows
        step = max(1, -(-m // _WORKERS))
        for i in range(0, m, step):
            self._pending.append(self._pool.submit(_csv_text, tbl.slice(i, step)))
        while len(self._pending) > 2 * _WORKERS:
            self._f.write(self._pending.popleft().result())

    def close(self) -> None:
        """Write every pending row and stop the threads (the file stays open)."""
        while self._pending:
            self._f.write(self._pending.popleft().result())
        self._shutdown()

    def abort(self) -> None:
        """Drop the pending rows and stop the threads."""
        for fut in self._pending:
            fut.cancel()
        self._pending.clear()
        self._shutdown()

    def _shutdown(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None


def write_header(f, names, comment: str = "") -> None:
    """The head of a CSV file: an optional ``# comment`` line, then the column names."""
    if comment:
        f.write(f"# {comment}\n".encode())
    f.write((",".join(names) + "\n").encode())


def write_columns(f, columns: dict[str, np.ndarray], *, comment: str = "", chunk: int = 200_000):
    """Write ``columns`` (equal-length 1-D arrays) to the binary file ``f`` as CSV.

    One header line of names (after an optional ``# comment`` line, :func:`write_header`),
    then one row per sample, through :class:`RowWriter` (full precision, exact read-back).
    """
    write_header(f, columns, comment)
    n = len(next(iter(columns.values())))
    rows = RowWriter(f)
    try:
        for i0 in range(0, n, chunk):
            rows.write({k: v[i0 : i0 + chunk] for k, v in columns.items()})
        rows.close()
    except BaseException:
        rows.abort()
        raise


def read_columns(path) -> dict[str, np.ndarray]:
    """Read a CSV written by :func:`write_columns` (or any numeric CSV with one header line,
    optionally after ``#`` comment lines) into named float64 columns."""
    with open(path, "rb") as fh:
        skip = 0
        for line in fh:
            if line.startswith(b"#"):
                skip += 1
                continue
            header = line.decode("utf-8", "replace").strip().split(",")
            break
        else:
            raise ValueError("no header line")
    try:
        import pyarrow.csv as pc

        tbl = pc.read_csv(
            path,
            read_options=pc.ReadOptions(skip_rows=skip + 1, column_names=header),
            convert_options=pc.ConvertOptions(
                column_types={h: __import__("pyarrow").float64() for h in header}
            ),
        )
        return {h: tbl.column(h).to_numpy() for h in header}
    except ImportError:
        data = np.loadtxt(path, delimiter=",", skiprows=skip + 1, ndmin=2)
        return {h: data[:, i].copy() for i, h in enumerate(header)}
