"""The shortest round-trip decimal of doubles, compiled: CSV text without pyarrow.

For each double the digits are the shortest decimal that reads back to it, and of
those the closest to it: the digits Python's ``repr`` gives. They are found by Ryu's
method (U. Adams, "Ryu: fast float-to-string conversion", PLDI 2018): the rounding
interval of the double is scaled to a decimal power with 128-bit products of
tabulated powers of 5 (computed here with Python's integers), then digits are
removed while the interval still holds a shorter number. :func:`format_block` lays
them out as Arrow's CSV writer does (see :mod:`loadersim._core._csv`), so both paths
write the same bytes; ``tests/output/test_csv_numbers.py`` checks the digits against ``repr``
and the bytes against Arrow's on seeded random doubles of every kind.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["format_block"]

_jit = numba.njit(cache=True, nogil=True)
_inline = numba.njit(cache=True, nogil=True, inline="always")

_U = np.uint64
_U0, _U1, _U2, _U4, _U5, _U10, _U32, _U64 = (_U(v) for v in (0, 1, 2, 4, 5, 10, 32, 64))
_LOW32 = _U(0xFFFFFFFF)
_MANTISSA = _U((1 << 52) - 1)
_HIDDEN = _U(1 << 52)

#: Bits of the tabulated powers of 5 and of their inverses (Ryu's choice for doubles).
_POW5_BITS = 125
_POW5_INV_BITS = 125


def _tables() -> tuple[np.ndarray, np.ndarray]:
    """5^i scaled to 125 bits (i < 326) and floor(2^j / 5^i) + 1 of 126 bits (i < 342),
    j = floor(log2 5^i) + 125, as (low, high) 64-bit words."""
    pos, inv = np.zeros((326, 2), dtype=np.uint64), np.zeros((342, 2), dtype=np.uint64)
    mask = (1 << 64) - 1
    for i in range(342):
        p = 5**i
        bits = p.bit_length()
        v = (1 << (bits - 1 + _POW5_INV_BITS)) // p + 1
        inv[i] = v & mask, v >> 64
        if i < 326:
            v = p >> (bits - _POW5_BITS) if bits >= _POW5_BITS else p << (_POW5_BITS - bits)
            pos[i] = v & mask, v >> 64
    return pos, inv


_POW5, _POW5_INV = _tables()


@_inline
def _pow5bits(e):
    """ceil(log2(5^e)) for 0 <= e <= 3528 (1 for e = 0)."""
    return ((e * 1217359) >> 19) + 1


@_inline
def _umul128(a, b):
    """The 128-bit product of two uint64 as (low, high) words."""
    a_lo, a_hi, b_lo, b_hi = a & _LOW32, a >> _U32, b & _LOW32, b >> _U32
    b00, b01, b10, b11 = a_lo * b_lo, a_lo * b_hi, a_hi * b_lo, a_hi * b_hi
    mid1 = b10 + (b00 >> _U32)
    mid2 = b01 + (mid1 & _LOW32)
    return (mid2 << _U32) | (b00 & _LOW32), b11 + (mid1 >> _U32) + (mid2 >> _U32)


@_inline
def _mul_shift(m, low, high, j):
    """(m * (high * 2^64 + low)) >> j for 64 < j < 128, m of at most 55 bits."""
    low1, high1 = _umul128(m, high)
    high0 = _umul128(m, low)[1]
    total = high0 + low1
    if total < high0:
        high1 += _U1
    dist = _U(j - 64)
    return (high1 << (_U64 - dist)) | (total >> dist)


@_inline
def _pow5_factor(v):
    """The exponent of the largest power of 5 that divides v > 0."""
    count = 0
    while v % _U5 == _U0:
        v //= _U5
        count += 1
    return count


@_inline
def _interval(m2, e2, mm_shift, accept):
    """Step 3 of Ryu: the double m2 * 2^e2 (e2 with its 2 extra bits) and its rounding
    interval as decimals vr, vp, vm times 10^e10, and whether vm and vr end in zeros."""
    mv = _U4 * m2
    vm_zeros = vr_zeros = False
    if e2 >= 0:
        q = ((e2 * 78913) >> 18) - (1 if e2 > 3 else 0)
        e10 = q
        j = -e2 + q + _POW5_INV_BITS + _pow5bits(q) - 1
        low, high = _POW5_INV[q, 0], _POW5_INV[q, 1]
    else:
        q = ((-e2 * 732923) >> 20) - (1 if -e2 > 1 else 0)
        e10 = q + e2
        i = -e2 - q
        j = q - (_pow5bits(i) - _POW5_BITS)
        low, high = _POW5[i, 0], _POW5[i, 1]
    vr = _mul_shift(mv, low, high, j)
    vp = _mul_shift(mv + _U2, low, high, j)
    vm = _mul_shift(mv - _U1 - mm_shift, low, high, j)
    if e2 >= 0:
        if q <= 21:
            if mv % _U5 == _U0:
                vr_zeros = _pow5_factor(mv) >= q
            elif accept:
                vm_zeros = _pow5_factor(mv - _U1 - mm_shift) >= q
            elif _pow5_factor(mv + _U2) >= q:
                vp -= _U1
    elif q <= 1:
        vr_zeros = True
        if accept:
            vm_zeros = mm_shift == _U1
        else:
            vp -= _U1
    elif q < 63:
        vr_zeros = (mv & ((_U1 << _U(q)) - _U1)) == _U0
    return vr, vp, vm, e10, vm_zeros, vr_zeros


@_inline
def _shortest(vr, vp, vm, vm_zeros, vr_zeros, accept):
    """Step 4 of Ryu: the shortest decimal in (vm, vp) (bounds by ``accept``), rounded as
    the exact vr: (digits, digits removed)."""
    removed, last = 0, _U0
    if vm_zeros or vr_zeros:  # the general case (< 1 % of doubles)
        while vp // _U10 > vm // _U10:
            vm_zeros &= vm % _U10 == _U0
            vr_zeros &= last == _U0
            last = vr % _U10
            vr, vp, vm = vr // _U10, vp // _U10, vm // _U10
            removed += 1
        if vm_zeros:
            while vm % _U10 == _U0:
                vr_zeros &= last == _U0
                last = vr % _U10
                vr, vp, vm = vr // _U10, vp // _U10, vm // _U10
                removed += 1
        if vr_zeros and last == _U5 and vr % _U2 == _U0:
            last = _U4  # round half to even
        up = (vr == vm and (not accept or not vm_zeros)) or last >= _U5
        return vr + (_U1 if up else _U0), removed
    while vp // _U10 > vm // _U10:
        last = vr % _U10
        vr, vp, vm = vr // _U10, vp // _U10, vm // _U10
        removed += 1
    return vr + (_U1 if (vr == vm or last >= _U5) else _U0), removed


@_inline
def _decimal(bits):
    """A finite nonzero double's |value| (its IEEE bits) as digits * 10^exponent."""
    mantissa = bits & _MANTISSA
    biased = np.int64((bits >> _U(52)) & _U(0x7FF))
    if biased == 0:
        e2, m2 = 1 - 1023 - 52 - 2, mantissa
    else:
        e2, m2 = biased - 1023 - 52 - 2, mantissa | _HIDDEN
    accept = (m2 & _U1) == _U0
    mm_shift = _U1 if (mantissa != _U0 or biased <= 1) else _U0
    vr, vp, vm, e10, vm_zeros, vr_zeros = _interval(m2, e2, mm_shift, accept)
    digits, removed = _shortest(vr, vp, vm, vm_zeros, vr_zeros, accept)
    return digits, e10 + removed


_ZERO, _MINUS, _POINT, _E, _PLUS, _COMMA, _NEWLINE = (np.uint8(ord(c)) for c in "0-.e+,\n")
_NAN = np.frombuffer(b"nan", dtype=np.uint8)
_INF = np.frombuffer(b"inf", dtype=np.uint8)
#: Most bytes of one cell and its separator: "-0.00000" and 17 digits, and a comma.
CELL_BYTES = 26


@_inline
def _put(out, pos, text):
    """The bytes ``text`` at out[pos:]; returns the end."""
    for c in text:
        out[pos] = c
        pos += 1
    return pos


@_inline
def _put_digits(out, pos, digits, n):
    """The n decimal digits of ``digits`` at out[pos:pos + n]; returns pos + n."""
    for i in range(n - 1, -1, -1):
        out[pos + i] = _ZERO + np.uint8(digits % _U10)
        digits //= _U10
    return pos + n


@_inline
def _put_zeros(out, pos, n):
    """n zeros at out[pos:]; returns the end."""
    for _ in range(n):
        out[pos] = _ZERO
        pos += 1
    return pos


@_inline
def _put_exponent(out, pos, digits, n, sci):
    """d.ddd, "e", the exponent's sign and its digits (no padding)."""
    first = digits
    for _ in range(n - 1):
        first //= _U10
    out[pos] = _ZERO + np.uint8(first)
    pos += 1
    if n > 1:
        out[pos] = _POINT
        pos = _put_digits(out, pos + 1, digits, n - 1)  # the low n - 1 digits
    out[pos] = _E
    out[pos + 1] = _PLUS if sci >= 0 else _MINUS
    e = abs(sci)
    width = 1 if e < 10 else (2 if e < 100 else 3)
    return _put_digits(out, pos + 2, _U(e), width)


@_inline
def _put_cell(out, pos, x, bits):
    """One double in the layout of :mod:`loadersim._core._csv`; returns the end."""
    if x != x:
        return _put(out, pos, _NAN)
    if bits >> _U(63):
        out[pos] = _MINUS
        pos += 1
    if x == np.inf or x == -np.inf:
        return _put(out, pos, _INF)
    if x == 0:
        out[pos] = _ZERO
        return pos + 1
    digits, exponent = _decimal(bits & ~(_U1 << _U(63)))
    n = 1
    d = digits
    while d >= _U10:
        d //= _U10
        n += 1
    sci = exponent + n - 1
    if sci < -6 or sci >= 10:
        return _put_exponent(out, pos, digits, n, sci)
    if exponent >= 0:  # a whole number: its digits and the zeros
        return _put_zeros(out, _put_digits(out, pos, digits, n), exponent)
    if sci >= 0:  # ddd.ddd: the digits, with the point after sci + 1 of them
        end = _put_digits(out, pos + 1, digits, n)
        for i in range(sci + 1):
            out[pos + i] = out[pos + i + 1]
        out[pos + sci + 1] = _POINT
        return end
    out[pos] = _ZERO
    out[pos + 1] = _POINT
    return _put_digits(out, _put_zeros(out, pos + 2, -sci - 1), digits, n)


@_jit
def _format_kernel(block, bits, out):
    """The rows of ``block`` (m, k), with its IEEE ``bits``, as CSV text into ``out``;
    returns the bytes written."""
    pos = 0
    rows, cols = block.shape
    for i in range(rows):
        for j in range(cols):
            if j:
                out[pos] = _COMMA
                pos += 1
            pos = _put_cell(out, pos, block[i, j], bits[i, j])
        out[pos] = _NEWLINE
        pos += 1
    return pos


def format_block(block: np.ndarray) -> bytes:
    """CSV text (no header) of the rows of ``block`` (m, k) float64, every number in its
    shortest round-trip form laid out as :mod:`loadersim._core._csv` says."""
    block = np.ascontiguousarray(block, dtype=np.float64)
    out = np.empty(block.size * CELL_BYTES + block.shape[0], dtype=np.uint8)
    n = _format_kernel(block, block.view(np.uint64), out)
    return out[:n].tobytes()
