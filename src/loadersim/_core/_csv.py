"""Writing named columns of float64 to CSV at full precision, compactly.

Every number is written in one form, whichever path writes it: the shortest decimal
that reads back to the same double (the digits of Python's ``repr``), laid out as
Arrow's CSV writer lays it out:

* positional for 1e-6 <= |x| < 1e10, without a trailing ".0": ``0.000015``, ``0.1``,
  ``-2.5``, ``1500``, ``123456789.25``;
* otherwise d.ddd, "e", the exponent's sign and its digits without padding:
  ``1.5e-7``, ``5e-324``, ``1.234567890125e+11``, ``1e+16``;
* ``0``, ``-0``, ``nan``, ``inf``, ``-inf``.

With pyarrow the text is Arrow's own (``pyarrow.csv.write_csv``); without it,
:func:`format_rows` writes the same bytes with a compiled kernel
(:mod:`loadersim._core._shortest`, Ryu's shortest digits). Both format on worker
threads and are several times faster than NumPy's ``%.17g``. Either way a value reads
back bit for bit (NaN as a NaN); a row takes about half the bytes of ``%.17g`` where
the values are round (a log's time base, flags, zeros), 4 % fewer where they are not
(a plan's forces).
"""

from __future__ import annotations

from collections import deque
from concurrent.futures import ThreadPoolExecutor

import numpy as np

#: Threads formatting CSV text (Arrow's writer and format_rows are single-threaded per call).
_WORKERS = 2


def have_arrow() -> bool:
    """Whether pyarrow (the fast CSV path, and Parquet) is installed."""
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        return False
    return True


def format_rows(block) -> bytes:
    """CSV text (no header) of the rows of ``block``, shape (m, k), as float64.

    Every number is the shortest decimal that reads back to the same double, in the
    layout of the module's notes: the bytes Arrow's CSV writer gives, without pyarrow
    (compiled: :func:`loadersim._core._shortest.format_block`).
    """
    from ._shortest import format_block

    block = np.asarray(block, dtype=float)
    if block.ndim != 2:
        raise ValueError(f"format_rows needs rows of shape (m, k), got {block.shape}")
    return format_block(block)


def _csv_text(tbl) -> bytes:
    """CSV text of an Arrow table, no header."""
    import pyarrow as pa
    import pyarrow.csv as pc

    sink = pa.BufferOutputStream()
    pc.write_csv(tbl, sink, pc.WriteOptions(include_header=False))
    return sink.getvalue().to_pybytes()


class RowWriter:
    """Append rows of named float64 columns to a binary file as CSV text, no header.

    Doubles are printed in their shortest round-trip form (the module's notes), by
    Arrow's writer (``arrow=True``, the default where pyarrow is installed) or by
    :func:`format_rows` (the same bytes); either releases the GIL, so the text is
    formatted on worker threads in row slices while the caller computes the next
    chunk, and written in order. :meth:`close` writes what is pending; :meth:`abort`
    drops it.
    """

    def __init__(self, f, *, arrow: bool | None = None) -> None:
        self._f = f
        self._arrow = have_arrow() if arrow is None else arrow
        self._pending: deque = deque()  # CSV text being formatted, in file order
        self._pool = None

    def write(self, columns: dict[str, np.ndarray]) -> None:
        """Append the rows of ``columns`` (equal-length 1-D arrays, in column order)."""
        if self._pool is None:
            self._pool = ThreadPoolExecutor(max_workers=_WORKERS)
        if self._arrow:
            import pyarrow as pa

            data = pa.table({k: np.ascontiguousarray(v, dtype=float) for k, v in columns.items()})
            m, text, rows = data.num_rows, _csv_text, data.slice
        else:
            data = np.column_stack([np.asarray(v, dtype=float) for v in columns.values()])
            m, text = data.shape[0], format_rows

            def rows(i, n):
                return data[i : i + n]

        step = max(1, -(-m // _WORKERS))
        for i in range(0, m, step):
            self._pending.append(self._pool.submit(text, rows(i, step)))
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


def write_columns(
    f,
    columns: dict[str, np.ndarray],
    *,
    comment: str = "",
    chunk: int = 200_000,
    arrow: bool | None = None,
):
    """Write ``columns`` (equal-length 1-D arrays) to the binary file ``f`` as CSV.

    One header line of names (after an optional ``# comment`` line, :func:`write_header`),
    then one row per sample, through :class:`RowWriter` (shortest round-trip numbers;
    ``arrow``: its path, default pyarrow where installed).
    """
    write_header(f, columns, comment)
    n = len(next(iter(columns.values())))
    rows = RowWriter(f, arrow=arrow)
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
