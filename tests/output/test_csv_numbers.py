"""Issue 12, point 15: CSV numbers in their shortest round-trip form, the same bytes
with and without pyarrow, read back bit for bit.

The expected texts follow from the rules in :mod:`loadersim._core._csv` (shortest
digits, as Python's ``repr`` finds them; positional for 1e-6 <= |x| < 1e10, exponent
form otherwise), written out plainly in :func:`_reference_cell`; the compiled writer
(:mod:`loadersim._core._shortest`) is checked against it, and against Arrow's writer;
read-back is checked against the doubles' bits.
"""

from __future__ import annotations

import io
import math

import numpy as np
import pytest

from loadersim._core._csv import RowWriter, format_rows, read_columns, write_columns

#: Doubles where the layout changes or the digits are hard: zeros, the smallest
#: subnormal, the largest finite, the boundaries of the positional range and their
#: neighbours, powers of ten that doubles miss (1e23), integers past 2**53.
EDGES = np.array(
    [0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 1.7976931348623157e308,
     -1.7976931348623157e308, 1e-4, 1e-6, 1e-9, 1e-10, 1e10, 1e16, 0.1, 1 / 3,
     2.0**53, 2.0**53 + 2, 2.0**63, 1e22, 1e23, 123456789012345678.0, 12345.678,
     9999999999.999998, 1.5e-5, -1.5e-7]
)  # fmt: skip


def _doubles(seed: int, n: int) -> np.ndarray:
    """Seeded doubles of every kind: random bit patterns (subnormals, huge, NaN payloads
    included), normal values over 30 decades, whole numbers, and EDGES with their
    neighbours one ulp away."""
    rng = np.random.default_rng(seed)
    bits = rng.integers(0, 2**64, size=n, dtype=np.uint64).view(np.float64)
    scaled = rng.standard_normal(n) * 10.0 ** rng.uniform(-12, 18, n)
    whole = rng.integers(-(10**12), 10**12, n).astype(float)
    finite = EDGES[np.abs(EDGES) < np.inf]
    with np.errstate(over="ignore"):
        near = np.concatenate([np.nextafter(finite, np.inf), np.nextafter(finite, -np.inf)])
    return np.concatenate([bits, scaled, whole, EDGES, near, [np.inf, -np.inf, np.nan]])


def _bits_equal(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Bit for bit, NaN for NaN (a NaN's sign and payload are not kept by "nan")."""
    return (a.view(np.int64) == b.view(np.int64)) | (np.isnan(a) & np.isnan(b))


def _reference_cell(x: float) -> str:
    """One number in the layout of :mod:`loadersim._core._csv`, from repr's digits."""
    if math.isnan(x):
        return "nan"
    sign = "-" if math.copysign(1.0, x) < 0 else ""
    if math.isinf(x) or x == 0:
        return sign + ("inf" if x else "0")
    mantissa, _, exponent = repr(abs(x)).partition("e")
    whole, _, frac = mantissa.partition(".")
    every = whole + frac
    first = len(every) - len(every.lstrip("0"))
    sci = len(whole) + int(exponent or 0) - first - 1  # the first digit's power of ten
    digits = every[first:].rstrip("0")
    n = len(digits)
    if -6 <= sci < 10:
        if sci >= n - 1:
            return sign + digits + "0" * (sci - n + 1)
        if sci >= 0:
            return sign + digits[: sci + 1] + "." + digits[sci + 1 :]
        return sign + "0." + "0" * (-sci - 1) + digits
    tail = "." + digits[1:] if n > 1 else ""
    return f"{sign}{digits[0]}{tail}e{'+' if sci >= 0 else '-'}{abs(sci)}"


def test_the_layout_on_examples():
    x = [0.1, 1e-5, 1.5e-7, 1e20, -0.0, 0.0, 100.0, 5e-324, 1.5e10, 123456789.25, -2.5]
    text = format_rows(np.array(x)[None, :]).decode()
    assert text == ("0.1,0.00001,1.5e-7,1e+20,-0,0,100,5e-324,1.5e+10,123456789.25,-2.5\n")
    assert format_rows(np.array([[np.nan, np.inf, -np.inf]])) == b"nan,inf,-inf\n"


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_compiled_writer_follows_the_rules_and_round_trips(seed):
    """Without pyarrow: every cell is the reference layout of repr's digits (the shortest
    that read back, Python's own), and reads back bit for bit."""
    x = _doubles(seed, 20_000)
    x = x[: x.size // 5 * 5].reshape(-1, 5)
    text = format_rows(x).decode("ascii")
    expected = "".join(",".join(map(_reference_cell, row)) + "\n" for row in x.tolist())
    assert text == expected
    back = np.array([[float(c) for c in line.split(",")] for line in text.splitlines()])
    assert _bits_equal(back, x).all()


@pytest.mark.parametrize("seed", [4, 5])
def test_both_paths_write_the_same_bytes_and_read_back_bit_for_bit(tmp_path, seed):
    pytest.importorskip("pyarrow")
    x = _doubles(seed, 30_000)
    cols = {f"c{i}": x[i::4][: x.size // 4] for i in range(4)}
    texts = []
    for arrow in (True, False):
        buf = io.BytesIO()
        write_columns(buf, cols, comment="numbers", chunk=7_777, arrow=arrow)
        texts.append(buf.getvalue())
    assert texts[0] == texts[1]
    path = tmp_path / "x.csv"
    path.write_bytes(texts[1])
    back = read_columns(path)  # Arrow's reader
    for name, col in cols.items():
        assert _bits_equal(back[name], col).all(), name


def test_row_writer_paths_agree_across_chunks():
    """RowWriter called block by block (as the block planner does) writes one text."""
    pytest.importorskip("pyarrow")
    x = _doubles(6, 5_000)
    x = x[: x.size // 4 * 4].reshape(-1, 4)
    out = []
    for arrow in (True, False):
        buf = io.BytesIO()
        w = RowWriter(buf, arrow=arrow)
        for a in range(0, x.shape[0], 333):
            w.write({f"c{j}": x[a : a + 333, j] for j in range(4)})
        w.close()
        out.append(buf.getvalue())
    assert out[0] == out[1] == format_rows(x)


def test_round_numbers_take_fewer_bytes_than_17_digits():
    """A 200 Hz time base and 0/1 flags: shortest form against numpy's %.17g."""
    t = np.arange(36_001) / 200.0
    flags = (np.arange(t.size) % 7 == 0).astype(float)
    block = np.column_stack([t, flags])
    buf = io.BytesIO()
    np.savetxt(buf, block, fmt="%.17g", delimiter=",")
    assert len(format_rows(block)) < 0.6 * len(buf.getvalue())
