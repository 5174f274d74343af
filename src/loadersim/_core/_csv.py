"""Writing named columns of float64 to CSV at full precision, compactly.

Every number is written in one form, whichever path writes it: the shortest decimal
that reads back to the same double (the digits of Python's ``repr``), laid out as
Arrow's CSV writer lays it out:

* positional for 1e-6 <= |x| < 1e10, without a trailing ".0": ``0.000015``, ``0.1``,
  ``-2.5``, ``1500``, ``123456789.25``;
* otherwise d.ddd, "e", the exponent's sign and its digits without padding:
  ``1.5e-7``, ``5e-324``, ``1.234567890125e+11``, ``1e+16``;
* ``0``, ``-0``, ``nan``, ``inf``, ``-inf``.

With pyarrow the text is Arrow's own (``pyarrow.csv.write_csv``, formatted on worker
threads, several times faster than NumPy's ``%.17g``); without it,
:func:`format_rows` builds the same bytes from ``repr``, column by column (about 1.5
times the time of ``%.17g``: CPython's shortest ``repr`` costs more than 17 fixed
digits). Either way a value reads back bit for bit (NaN as a NaN); a row takes about
half the bytes of ``%.17g`` where the values are round (a log's time base, flags,
zeros), 4 % fewer where they are not (a plan's forces).
"""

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


#: Rows formatted at a time by :func:`format_rows` (bounds its temporary lists).
_ROWS_PER_PASS = 1 << 14


def _positional(r: str) -> str:
    """repr "[-]1.5e-05" of 1e-6 <= |x| < 1e-4, positionally: "[-]0.000015"."""
    sign = "-" if r[0] == "-" else ""
    mantissa, _, exponent = r.lstrip("-").partition("e")
    return f"{sign}0.{'0' * (-int(exponent) - 1)}{mantissa.replace('.', '')}"


def _exponential(r: str) -> str:
    """repr "[-]15000000000.0" of 1e10 <= |x| < 1e16, in exponent form: "[-]1.5e+10"."""
    sign = "-" if r[0] == "-" else ""
    whole, _, frac = r.lstrip("-").partition(".")
    digits = (whole + frac).rstrip("0")
    mantissa = digits[0] + ("." + digits[1:] if len(digits) > 1 else "")
    return f"{sign}{mantissa}e+{len(whole) - 1}"


#: How a repr string is rewritten where the layouts part, by |x|: the padding of the
#: exponent (1e-9 <= |x| < 1e-6: "1.5e-07" -> "1.5e-7"), positional (1e-6 <= |x| < 1e-4)
#: and exponent form (1e10 <= |x| < 1e16).
_RELAYOUT = (
    (1e-9, 1e-6, lambda r: r.replace("e-0", "e-")),
    (1e-6, 1e-4, _positional),
    (1e10, 1e16, _exponential),
)


def _column_cells(col: np.ndarray) -> list[str]:
    """The cells of one column (n,) in the layout of the module's notes.

    ``repr`` gives the digits (the shortest) and, for most values, the layout; whole
    numbers lose repr's ".0" (a column of whole numbers is written as integers at once),
    and the ranges of :data:`_RELAYOUT` are rewritten cell by cell.
    """
    a = np.abs(col)
    with np.errstate(invalid="ignore"):
        whole = (col == np.trunc(col)) & (a < 1e10)
    negative_zero = np.signbit(col) & (col == 0)
    if whole.all() and not negative_zero.any():
        return list(map(str, col.astype(np.int64).tolist()))
    cells = list(map(float.__repr__, col.tolist()))
    fixes = [(whole, lambda r: r[:-2])]  # "100.0" -> "100", "-0.0" -> "-0"
    fixes += [((a >= lo) & (a < hi), fix) for lo, hi, fix in _RELAYOUT]
    for mask, fix in fixes:
        for i in np.flatnonzero(mask).tolist():
            cells[i] = fix(cells[i])
    return cells


def _row_text(block: np.ndarray) -> str:
    """CSV text of the rows of ``block`` (m, k), column by column (:func:`_column_cells`)."""
    columns = [_column_cells(block[:, j]) for j in range(block.shape[1])]
    return "\n".join(map(",".join, zip(*columns, strict=True))) + "\n"


def format_rows(block) -> bytes:
    """CSV text (no header) of the rows of ``block``, shape (m, k), as float64.

    Every number is the shortest decimal that reads back to the same double, in the
    layout of the module's notes: the bytes Arrow's CSV writer gives, without pyarrow.
    """
    block = np.asarray(block, dtype=float)
    if block.ndim != 2:
        raise ValueError(f"format_rows needs rows of shape (m, k), got {block.shape}")
    return b"".join(
        _row_text(block[i : i + _ROWS_PER_PASS]).encode("ascii")
        for i in range(0, block.shape[0], _ROWS_PER_PASS)
    )


def _csv_text(tbl) -> bytes:
    """CSV text of an Arrow table, no header."""
    import pyarrow as pa
    import pyarrow.csv as pc

    sink = pa.BufferOutputStream()
    pc.write_csv(tbl, sink, pc.WriteOptions(include_header=False))
    return sink.getvalue().to_pybytes()


class RowWriter:
    """Append rows of named float64 columns to a binary file as CSV text, no header.

    Doubles are printed in their shortest round-trip form (the module's notes). With
    pyarrow (``arrow=True``) the text is formatted on worker threads (Arrow releases
    the GIL) in row slices while the caller computes the next chunk, and written in
    order; without it, by :func:`format_rows`: the same bytes. :meth:`close` writes
    what is pending; :meth:`abort` drops it.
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
            self._f.write(format_rows(block))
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
