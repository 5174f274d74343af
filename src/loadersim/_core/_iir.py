"""The filter designs the live loop needs, in NumPy alone: the digital Butterworth low-pass
as second-order sections, their steady-state initial conditions, the bilinear transform.

The same arithmetic, step for step, as ``scipy.signal.butter(N, f, fs=fs, output="sos")``,
``sosfilt_zi`` and ``bilinear`` (SciPy 1.17): importing ``scipy.signal`` takes 2 s of CPU
(its import pulls in ``scipy.stats``, ``interpolate`` and ``optimize``), which was most of
``loadersim live``'s start-up (issue 25, item 7). tests/planning/test_iir.py holds each
function to SciPy's over the orders and cut-offs the planner accepts.
"""

from __future__ import annotations

import numpy as np

__all__ = ["bilinear", "butter_sos", "sosfilt_zi"]


def butter_sos(order: int, f_hz: float, fs: float) -> np.ndarray:
    """The digital Butterworth low-pass of ``order`` with cut-off ``f_hz`` at rate ``fs``
    [Hz], as second-order sections (n_sections, 6): ``scipy.signal.butter(order, f_hz,
    btype="low", fs=fs, output="sos")``.

    Parameters
    ----------
    order : int
        The filter's order (>= 1).
    f_hz : float
        The cut-off [Hz], 0 < f_hz < fs / 2.
    fs : float
        The sample rate [Hz].

    Returns
    -------
    numpy.ndarray
        The sections, shape ``((order + 1) // 2, 6)``: b0, b1, b2, a0 (1), a1, a2.
    """
    n = int(order)
    wn = np.float64(f_hz) / (fs / 2)
    if not (n >= 1 and 0 < wn < 1):
        raise ValueError(f"order {order}, cut-off {f_hz} Hz at {fs} Hz: no such low-pass")
    # The analog prototype (buttap), pre-warped and scaled (lp2lp_zpk), then the bilinear
    # transform at fs = 2 (bilinear_zpk), as iirfilter does it.
    p = -np.exp(1j * np.pi * np.arange(-n + 1, n, 2, dtype=np.float64) / (2 * n))
    warped = 2 * 2.0 * np.tan(np.pi * wn / 2.0)
    p, k = warped * p, 1.0 * warped**n
    fs2 = 2.0 * 2.0
    p_z = (fs2 + p) / (fs2 - p)
    z_z = -np.ones(n)
    k_z = k * np.real(1.0 / np.prod(fs2 - p))  # no analog zeros: prod(fs2 - z) = 1
    return _zpk2sos(z_z, p_z, k_z)


def sosfilt_zi(sos: np.ndarray) -> np.ndarray:
    """Initial conditions (n_sections, 2) of ``sos`` for the step response's steady state:
    ``scipy.signal.sosfilt_zi``.

    Parameters
    ----------
    sos : numpy.ndarray
        Second-order sections, shape (n_sections, 6), each with a0 = 1.

    Returns
    -------
    numpy.ndarray
        The state of each section, shape (n_sections, 2), for a unit input.
    """
    sos = np.asarray(sos, dtype=float)
    zi = np.empty((sos.shape[0], 2))
    scale = 1.0
    for i, row in enumerate(sos):
        b, a = row[:3], row[3:]
        zi[i] = scale * _lfilter_zi(b, a)
        scale *= b.sum() / a.sum()  # the section's gain at DC
    return zi


def bilinear(b, a, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """The digital filter (b, a) of the analog one ``b(s) / a(s)`` by the bilinear
    transform at rate ``fs`` (no pre-warping): ``scipy.signal.bilinear``.

    Parameters
    ----------
    b : array_like
        The analog numerator, highest power first.
    a : array_like
        The analog denominator, highest power first.
    fs : float
        The sample rate [Hz].

    Returns
    -------
    tuple of numpy.ndarray
        The digital numerator and denominator (powers of 1/z), normalised to a[0] = 1.
    """
    b, a = np.atleast_1d(np.asarray(b)), np.atleast_1d(np.asarray(a))
    b, a = np.trim_zeros(b, "f"), np.trim_zeros(a, "f")
    fac = np.sqrt(float(fs) * 2)
    zp1 = np.polynomial.Polynomial((+1, 1)) / fac  # (z + 1) / fac
    zm1 = np.polynomial.Polynomial((-1, 1)) * fac  # (z - 1) * fac
    n = max(len(a), len(b)) - 1
    num = sum(b_ * zp1 ** (n - q) * zm1**q for q, b_ in enumerate(b[::-1]))
    den = sum(a_ * zp1 ** (n - p) * zm1**p for p, a_ in enumerate(a[::-1]))
    num, den = num.coef[::-1].copy(), den.coef[::-1].copy()
    den = np.trim_zeros(den, "f")
    num, den = num / den[0], den / den[0]
    lead = 0
    while lead < num.size - 1 and abs(num[lead]) <= 1e-14:
        lead += 1  # scipy's normalize drops them too (it warns; these designs have none)
    return num[lead:], den


def _lfilter_zi(b: np.ndarray, a: np.ndarray) -> np.ndarray:
    """``scipy.signal.lfilter_zi`` of one section (a[0] = 1, length 3)."""
    if a[0] != 1.0:
        b, a = b / a[0], a / a[0]
    companion = np.zeros((2, 2))
    companion[0] = -a[1:] / a[0]
    companion[1, 0] = 1.0
    return np.linalg.solve(np.eye(2) - companion.T, b[1:] - a[1:] * b[0])


def _cplxreal(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One of each conjugate pair (positive imaginary part) and the real values, sorted
    as ``scipy.signal._filter_design._cplxreal`` sorts them."""
    tol = 100 * np.finfo(np.float64).eps
    z = z[np.lexsort((abs(z.imag), z.real))]
    real = abs(z.imag) <= tol * abs(z)
    zr = z[real].real
    if len(zr) == len(z):
        return np.array([]), zr
    z = z[~real]
    zp, zn = z[z.imag > 0], z[z.imag < 0]
    same_real = np.diff(zp.real) <= tol * abs(zp[:-1])
    diffs = np.diff(np.concatenate(([0], same_real, [0])))
    for start, stop in zip(np.nonzero(diffs > 0)[0], np.nonzero(diffs < 0)[0] + 1, strict=True):
        for chunk in (zp[start:stop], zn[start:stop]):
            chunk[...] = chunk[np.lexsort([abs(chunk.imag)])]
    return (zp + zn.conj()) / 2, zr


def _section(z, p) -> np.ndarray:
    """One section of the zeros ``z`` and poles ``p`` (``_single_zpksos``, k = 1)."""
    row = np.zeros(6)
    b, a = np.poly(z), np.poly(p)
    row[3 - len(b) : 3] = b.real
    row[6 - len(a) : 6] = a.real
    return row


def _nearest(fro: np.ndarray, to, which: str) -> int:
    order = np.argsort(np.abs(fro - to))
    if which == "any":
        return int(order[0])
    mask = np.isreal(fro[order])
    return int(order[np.nonzero(mask if which == "real" else ~mask)[0][0]])


def _zpk2sos(z: np.ndarray, p: np.ndarray, k: float) -> np.ndarray:
    """``scipy.signal.zpk2sos(z, p, k)`` (digital, pairing "nearest") for as many zeros
    as poles; the poles closest to the unit circle in the last section."""
    n_sections = (len(p) + 1) // 2
    if len(p) % 2 == 1:
        p, z = np.concatenate((p, [0.0])), np.concatenate((z, [0.0]))
    z = np.concatenate(_cplxreal(z))
    p = np.concatenate(_cplxreal(p))

    def worst(q):
        return int(np.argmin(np.abs(1 - np.abs(q))))

    sos = np.zeros((n_sections, 6))
    for si in range(n_sections - 1, -1, -1):
        i = worst(p)
        p1 = p[i]
        p = np.delete(p, i)
        if np.isreal(p1) and np.isreal(p).sum() == 0:  # the last real pole
            j = _nearest(z, p1, "real")
            sos[si] = _section([z[j], 0], [p1, 0])
            z = np.delete(z, j)
            continue
        if (
            len(p) + 1 == len(z)
            and not np.isreal(p1)
            and np.isreal(p).sum() == 1
            and np.isreal(z).sum() == 1
        ):  # a complex pole must take a complex zero
            j = _nearest(z, p1, "complex")
            sos[si] = _section([z[j], z[j].conj()], [p1, p1.conj()])
            z = np.delete(z, j)
            continue
        if np.isreal(p1):
            real = np.flatnonzero(np.isreal(p))
            i2 = real[worst(p[real])]
            p2 = p[i2]
            p = np.delete(p, i2)
        else:
            p2 = p1.conj()
        j = _nearest(z, p1, "any")
        z1 = z[j]
        z = np.delete(z, j)
        if not np.isreal(z1):
            sos[si] = _section([z1, z1.conj()], [p1, p2])
        else:
            j2 = _nearest(z, p1, "real")
            sos[si] = _section([z1, z[j2]], [p1, p2])
            z = np.delete(z, j2)
    sos[0][:3] *= k
    return sos
