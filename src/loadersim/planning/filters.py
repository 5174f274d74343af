"""The planner's filters: the low-pass on the demand and the washout to the angles.

* :func:`lowpass`: Butterworth of cut-off f_gr, zero-phase (``sosfiltfilt``, offline)
  or causal (``sosfilt``, as a real-time controller must);
* :func:`washout`: angle = H(s) rate with H(s) = s / (s^2 + 2 zeta w s + w^2), a
  second-order high-pass on the rate that keeps the platform in its workspace (1/s
  without it), discretised by the trapezoidal rule (Tustin);
* :func:`angle_rates`: roll and pitch through the washouts, roll_dot = omega_x,
  pitch_dot = omega_y / cos(roll) (R = Rx(roll) Ry(pitch));
* :func:`angle_accelerations`: q_ddot of q_dot, central differences offline, backward
  differences in a causal plan (what the live loop computes, one sample at a time).
"""

from __future__ import annotations

import numpy as np

from .._core._checks import check_cutoff
from .._core._iir import bilinear
from ..errors import InputError
from .options import PlanOptions

__all__ = ["angle_accelerations", "angle_rates", "angle_run", "lowpass", "washout"]


def lowpass(
    x, fs: float, f_gr: float | None, *, order: int = 4, zero_phase: bool = True, padlen=None
):
    """Butterworth low-pass of each column of x, cut-off f_gr.

    Parameters
    ----------
    x : array-like, shape (n, ...)
        Signals sampled at fs, along axis 0.
    fs : float [Hz]
    f_gr : float or None [Hz]
        Cut-off, 0 < f_gr < fs / 2 and at least ``_checks.min_cutoff_hz(fs, order)``
        (1e-5 of the Nyquist frequency from order 2 on, where the designed filter's
        gain is still right to 1e-6); None returns x unchanged.
    order : int
        Butterworth order (zero-phase filtering applies it twice).
    zero_phase : bool
        Forward-backward (``scipy.signal.sosfiltfilt``) or causal (``sosfilt``,
        started in the steady state of the first sample).
    padlen : int, optional
        Zero-phase only: samples of the odd extension at each end (``sosfiltfilt``'s;
        None: its default, a few samples). A low cut-off needs several of its periods,
        or the filter's start-up shows at the ends.

    Returns
    -------
    ndarray, shape of x
    """
    x = np.asarray(x, dtype=float)
    if f_gr is None:
        return x.copy()
    check_cutoff(f_gr, fs, order)  # within (0, Nyquist) and realisable at this order
    from scipy import signal  # here: the live loop imports this module, not SciPy's filters

    sos = signal.butter(int(order), f_gr, btype="low", fs=fs, output="sos")
    if zero_phase:
        return signal.sosfiltfilt(sos, x, axis=0, padlen=padlen)
    zi = signal.sosfilt_zi(sos)[:, :, None] * x[0]
    zi = zi.reshape(zi.shape[0], 2, *x.shape[1:])
    return signal.sosfilt(sos, x, axis=0, zi=zi)[0]


def washout(rate, fs: float, corner_hz: float | None, damping: float = 1.0):
    """Angle and rate of the platform from a demanded rate, through the washout.

    angle = H(s) rate, H(s) = s / (s^2 + 2 zeta w s + w^2), w = 2 pi corner_hz;
    with ``corner_hz`` None, H(s) = 1/s (plain integration from zero). Both are
    discretised by the trapezoidal rule (Tustin), from rest before the first
    sample; the returned rate is s H(s) applied to the demand, so
    angle[k] - angle[k-1] = (rate[k] + rate[k-1]) / (2 fs) holds exactly.

    Parameters
    ----------
    rate : ndarray, shape (n,) [rad/s]
    fs : float [Hz]
    corner_hz : float or None [Hz]
    damping : float

    Returns
    -------
    angle : ndarray, shape (n,) [rad]
    angle_rate : ndarray, shape (n,) [rad/s]
    """
    rate = np.asarray(rate, dtype=float)
    angle, angle_rate, _ = washout_run(rate, fs, washout_design(fs, corner_hz, damping))
    return angle, angle_rate


def washout_design(fs: float, corner_hz: float | None, damping: float):
    """The washout's Tustin filters ((b, a) of the angle, (b, a) of the rate); None
    without a corner (plain trapezoidal integration)."""
    if corner_hz is None:
        return None
    if not (np.isfinite(corner_hz) and 0.0 < corner_hz < 0.5 * fs):
        raise InputError(
            f"washout corner {corner_hz:g} Hz (--washout-hz): give a frequency in "
            f"(0, {fs / 2:g}) Hz"
        )
    if not (np.isfinite(damping) and damping > 0):
        raise InputError(f"washout damping {damping:g}: give a positive damping ratio")
    w = 2.0 * np.pi * corner_hz
    den = [1.0, 2.0 * damping * w, w * w]
    return (  # scipy.signal.bilinear's arithmetic (loadersim._core._iir)
        bilinear([1.0, 0.0], den, fs=fs),
        bilinear([1.0, 0.0, 0.0], den, fs=fs),
    )


def washout_run(rate, fs: float, design, state=None, commit: int | None = None):
    """Angle and rate of the washout ``design`` for ``rate`` (m,), from ``state``.

    ``state`` None: at rest before the first sample. Returns the angle, its rate and
    the state after the first ``commit`` samples (default: all; the samples after it
    are a look-ahead). Block after block, with the state carried, the result equals
    the one-shot call bit for bit: the filters run sample by sample (``lfilter`` with
    its ``zi``), the integral is a cumulative sum that starts from the last angle.
    """
    m = rate.size if commit is None else commit
    if design is None:  # trapezoidal rule, as scipy's cumulative_trapezoid(initial=0)
        last_rate, last_angle = (None, 0.0) if state is None else state
        ext = rate if last_rate is None else np.concatenate([[last_rate], rate])
        steps = (1.0 / fs) * (ext[1:] + ext[:-1]) / 2.0
        angle = np.cumsum(np.concatenate([[last_angle], steps]))[ext.size - rate.size :]
        after = (rate[m - 1], angle[m - 1]) if m else state
        return angle, rate.copy(), after
    from scipy import signal

    zi = [np.zeros(len(a) - 1) for _, a in design] if state is None else state
    out, after = [], []
    for (b, a), z in zip(design, zi, strict=True):
        y, z = signal.lfilter(b, a, rate[:m], zi=z)
        after.append(z)
        if m < rate.size:
            y = np.concatenate([y, signal.lfilter(b, a, rate[m:], zi=z)[0]])
        out.append(y)
    return out[0], out[1], after


def angle_rates(w, fs, opts: PlanOptions, state=None, commit: int | None = None):
    """(q, q_dot) from the demand w (m, 2) through the washouts of roll and pitch,
    from ``state`` (None: at rest); also the state after ``commit`` samples
    (:func:`washout_run`)."""
    design = washout_design(fs, opts.washout_hz if opts.washout else None, opts.washout_damping)
    return angle_run(w, fs, design, state, commit)


def angle_run(w, fs, design, state=None, commit: int | None = None):
    """:func:`angle_rates` with the washout's ``design`` (:func:`washout_design`) given:
    (q, q_dot, state after ``commit`` samples)."""
    s_roll, s_pitch = (None, None) if state is None else state
    roll, roll_d, s_roll = washout_run(w[:, 0], fs, design, s_roll, commit)
    pitch_rate = w[:, 1] / np.cos(roll)
    pitch, pitch_d, s_pitch = washout_run(pitch_rate, fs, design, s_pitch, commit)
    q = np.stack([roll, pitch], axis=-1)
    qd = np.stack([roll_d, pitch_d], axis=-1)
    return q, qd, (s_roll, s_pitch)


def angle_accelerations(qd, fs: float, causal: bool, history=None):
    """q_ddot (m, 2) [rad/s^2] of the rates q_dot (m, 2) [rad/s] sampled at fs [Hz].

    Zero-phase plans (``causal`` False): ``np.gradient`` (second-order central
    differences, one-sided of second order at the ends) of the whole record. Causal
    plans: the second-order backward difference

        q_ddot[k] = (3 q_dot[k] - 4 q_dot[k-1] + q_dot[k-2]) fs / 2,

    which needs no later sample (the live loop's formula, :mod:`loadersim.live.online`),
    with the rates before the first sample held at its value. ``history``: the two rows
    of q_dot before this block (None: the first block). Returns q_ddot and, for a causal
    plan, the history after the block (None otherwise).
    """
    qd = np.asarray(qd, dtype=float)
    if not causal:
        return np.gradient(qd, 1.0 / fs, axis=0, edge_order=2), None
    if history is None:
        history = np.repeat(qd[:1], 2, axis=0)
    win = np.concatenate([history, qd])
    qdd = (3.0 * win[2:] - 4.0 * win[1:-1] + win[:-2]) * (0.5 * fs)
    return qdd, win[-2:].copy()
