"""Input checks shared by the public functions (convert, check shape and finiteness)."""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError

#: Largest magnitude :func:`check_array` takes by default: beyond it a square overflows
#: float64 (1.8e308), so no physical quantity in SI units comes near it.
MAX_ABS = 1e150


def check_array(
    x,
    name: str,
    last: int | tuple[int, ...] | None = None,
    *,
    max_abs: float = MAX_ABS,
    unit: str = "",
) -> np.ndarray:
    """Return ``x`` as a float64 array after checking its type, trailing shape and values.

    Parameters
    ----------
    x : array-like
        The user's input: real numbers (not complex, not a masked array).
    name : str
        The argument's name, used in error messages.
    last : int or tuple of int, optional
        Required trailing dimensions, e.g. ``2`` for shape ``(..., 2)``.
    max_abs : float
        Largest magnitude taken (default :data:`MAX_ABS`), in SI units.
    unit : str
        Unit of ``x``, for the message about ``max_abs``.

    Raises
    ------
    InputError
        If ``x`` is not real and numeric, is a masked array, has the wrong trailing
        shape, or holds NaN, inf or a value beyond ``max_abs``.
    """
    if isinstance(x, np.ma.MaskedArray):
        raise InputError(
            f"{name} is a masked array; its mask would be ignored: give a plain array "
            "(fill or drop the masked values first)"
        )
    try:
        raw = np.asarray(x)
        is_complex = np.iscomplexobj(raw)
        a = raw if is_complex else np.asarray(raw, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be numeric: {exc}") from None
    if is_complex:
        raise InputError(f"{name} is complex ({a.dtype}); give real numbers")
    if last is not None:
        tail = (last,) if isinstance(last, int) else tuple(last)
        if a.ndim < len(tail) or a.shape[a.ndim - len(tail) :] != tail:
            want = "(..., " + ", ".join(map(str, tail)) + ")"
            raise InputError(f"{name} must have shape {want}, got {a.shape}")
    # max and min propagate NaN and need no temporary: the fast path is two passes.
    if a.size:
        lo, hi = a.min(), a.max()
        if not (math.isfinite(lo) and math.isfinite(hi) and -max_abs <= lo and hi <= max_abs):
            _refuse_values(a, name, max_abs, unit)
    return a


def _refuse_values(a: np.ndarray, name: str, max_abs: float, unit: str):
    """Raise the InputError that names the first non-finite or too large value of ``a``."""
    bad = ~np.isfinite(a)
    if bad.any():
        where = tuple(int(i) for i in np.argwhere(bad)[0])
        raise InputError(
            f"{name} holds a non-finite value ({float(a[where])!r}) at index {where}; give finite "
            "numbers"
        )
    where = tuple(int(i) for i in np.argwhere(np.abs(a) > max_abs)[0])
    raise InputError(
        f"{name} holds {a[where]:.6g} at index {where}: magnitudes beyond {max_abs:g}"
        f"{' ' + unit if unit else ''} are not physical; give values in SI units"
    )


def check_mechanism(mech, name: str = "mech"):
    """Refuse a ``mech`` that is not a :class:`~loadersim.mechanism.geometry.Mechanism`.

    Asks the class for its ``is_mechanism`` flag instead of importing it: this module
    sits below the design, which the stages above it import (docs/architecture.md).
    """
    if getattr(type(mech), "is_mechanism", False) is not True:
        raise InputError(
            f"{name} must be a Mechanism (e.g. Mechanism.reference() or "
            f"Mechanism.from_toml(path)), got {type(mech).__name__}"
        )
    return mech


#: Smallest cut-off f_gr / (fs / 2) a Butterworth low-pass of each order realises:
#: below it the designed second-order sections' poles lie so close to z = 1 that
#: their DC gain is off by more than 1e-6 (and further down sosfilt_zi meets a
#: singular matrix). Measured with scipy.signal.butter(..., output="sos") over
#: 1e-12 ... 1e-1: the gain error first exceeds 1e-6 below 3e-11 (order 1) and
#: 5e-6 (orders 2 to 12); the bounds keep a factor of 2 to 3 above those
#: (tests/cli/test_robustness.py checks them).
MIN_CUTOFF_NYQUIST = {1: 1e-10, **{order: 1e-5 for order in range(2, 13)}}


def min_cutoff_hz(fs: float, order: int) -> float:
    """Smallest usable cut-off [Hz] of a Butterworth low-pass of ``order`` at ``fs`` [Hz]."""
    return MIN_CUTOFF_NYQUIST[int(order)] * 0.5 * fs


def check_cutoff(f_gr: float, fs: float, order: int) -> None:
    """Refuse a cut-off outside (0, fs / 2) or below :func:`min_cutoff_hz`.

    Parameters
    ----------
    f_gr : float [Hz]
    fs : float [Hz]
        Sampling rate of the log.
    order : int
        Butterworth order, 1 to 12.
    """
    nyq = 0.5 * fs
    if not (np.isfinite(f_gr) and 0.0 < f_gr < nyq):
        raise InputError(
            f"f_gr = {f_gr:g} Hz (--fgr-hz): the cut-off must lie between 0 and the Nyquist "
            f"frequency {nyq:g} Hz of the log's {fs:g} Hz sampling"
        )
    if not (isinstance(order, int | np.integer) and int(order) in MIN_CUTOFF_NYQUIST):
        raise InputError(f"filter order {order!r}: give an integer from 1 to 12")
    low = min_cutoff_hz(fs, order)
    if f_gr < low * (1 - 1e-9):  # a log's rate carries rounding (199.99999999 Hz)
        step = 10.0 ** (math.floor(math.log10(low)) - 2)
        low = math.ceil(low / step - 1e-6) * step  # rounded up: the value shown is accepted
        raise InputError(
            f"f_gr = {f_gr:g} Hz (--fgr-hz): below {low:.3g} Hz, the smallest cut-off a "
            f"Butterworth filter of order {int(order)} realises at the log's {fs:g} Hz "
            f"sampling ({MIN_CUTOFF_NYQUIST[int(order)]:g} of its Nyquist frequency); give "
            f"--fgr-hz {low:.3g} or more"
        )


def check_number(v, what: str, *, positive: bool = False, error=InputError) -> float:
    """A finite number >= 0 (> 0 with ``positive``) as a float, else ``error`` naming ``what``."""
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise error(f"{what} must be a number, got {v!r}") from None
    if not math.isfinite(x) or x < 0 or (positive and x == 0):
        bound = "positive" if positive else "non-negative"
        raise error(f"{what} must be a finite {bound} number, got {v!r}")
    return x


def check_seed(seed, name: str = "seed") -> None:
    """Refuse a random seed NumPy's generators do not take (a negative or fractional one)."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InputError(f"{name} must be a whole number >= 0, got {seed!r}")


def check_record_length(n: int, minimum: int, source: str, purpose: str) -> None:
    """Refuse a record of ``n`` samples shorter than ``minimum``, naming its ``source``."""
    if n < minimum:
        raise InputError(
            f"{source or 'the log'}: {n} samples are too few {purpose}; give a record of "
            f"at least {minimum}"
        )


def renamed_keyword(caller: str, new: str, value, old: str, old_value, default):
    """The value of the keyword ``new``, or of its deprecated old name ``old``.

    For a keyword argument renamed with a deprecated alias (``rate_hz=`` -> ``fs=``):
    both default to None in the signature. ``old`` given: a ``DeprecationWarning``
    (naming ``caller``) and its value; both given: ``TypeError``; neither: ``default``.
    """
    if old_value is None:
        return default if value is None else value
    if value is not None:
        raise TypeError(f"{caller}() got both {new} and its old name {old}; give {new} only")
    import warnings

    warnings.warn(
        f"{caller}({old}=...) is deprecated; use {new}=", DeprecationWarning, stacklevel=3
    )
    return old_value
