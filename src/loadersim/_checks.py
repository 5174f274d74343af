"""Input checks shared by the public functions (convert, check shape and finiteness)."""

from __future__ import annotations

import numpy as np

from .errors import InputError


def check_array(x, name: str, last: int | tuple[int, ...] | None = None) -> np.ndarray:
    """Return ``x`` as a float64 array after checking its trailing shape and finiteness.

    Parameters
    ----------
    x : array-like
        The user's input.
    name : str
        The argument's name, used in error messages.
    last : int or tuple of int, optional
        Required trailing dimensions, e.g. ``2`` for shape ``(..., 2)``.

    Raises
    ------
    InputError
        If ``x`` is not numeric, has the wrong trailing shape, or holds NaN/inf.
    """
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be numeric: {exc}") from None
    if last is not None:
        tail = (last,) if isinstance(last, int) else tuple(last)
        if a.ndim < len(tail) or a.shape[a.ndim - len(tail) :] != tail:
            want = "(..., " + ", ".join(map(str, tail)) + ")"
            raise InputError(f"{name} must have shape {want}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))[0]
        where = tuple(int(i) for i in bad)
        raise InputError(
            f"{name} holds a non-finite value ({a[where]!r}) at index {where}; give finite numbers"
        )
    return a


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
