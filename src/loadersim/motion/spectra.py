"""Spectra and summary statistics of a cab-motion log (the paper's section 4).

* :func:`amplitude_spectrum`: averaged (Welch, Hann window) amplitude spectrum, scaled
  so that a sinusoid of amplitude A shows a peak of A: the quantity of the paper's
  Figs. 4 (angular velocity) and 5 (acceleration at P1) against frequency.
* :func:`angles_from_rates`: roll and pitch angles by integrating the rates, with a
  zero-phase high-pass that removes the integration drift (the paper "recorded and
  filtered" its data to obtain the ranges).
* :func:`cab_stats`: the figures the paper reports (peak rates, peak horizontal
  accelerations, angle ranges, frequency content), as a :class:`CabStats`, and
  :func:`compare_with_paper` for the table of paper vs this log.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import butter, sosfiltfilt, welch

from .._core._checks import check_array, check_record_length
from .._core._records import AsDictMixin
from ..errors import InputError

__all__ = [
    "ANGLE_HIGHPASS_HZ",
    "CONTENT_FRACTION",
    "PAPER_STATS",
    "CabStats",
    "Spectrum",
    "amplitude_spectrum",
    "angles_from_rates",
    "cab_stats",
    "compare_with_paper",
    "content_frequency",
    "format_comparison",
    "log_spectra",
    "plot_spectra",
]

#: Corner of the 2nd-order Butterworth high-pass applied (forwards and backwards)
#: to the integrated rates [Hz]: removes gyro bias drift and terrain slopes longer
#: than the ride (at 3 m/s, waves over 60 m), keeps the machine's and the cab's
#: modes (above 1 Hz).
ANGLE_HIGHPASS_HZ = 0.05
#: Fraction of the angular-velocity power below the "content" frequency.
CONTENT_FRACTION = 0.95


@dataclass(frozen=True)
class Spectrum:
    """Amplitude spectra of several channels.

    Attributes
    ----------
    freq : ndarray, shape (m,) [Hz]
    amplitude : ndarray, shape (k, m) [unit of the signal]
        Amplitude a sinusoid at that frequency would have.
    names : tuple of str, length k
    unit : str
    """

    freq: np.ndarray
    amplitude: np.ndarray
    names: tuple[str, ...]
    unit: str


def amplitude_spectrum(x, fs: float, *, segment: float = 8.0, names=None, unit="") -> Spectrum:
    """Averaged amplitude spectrum (Welch, Hann window, 50 % overlap, mean removed).

    A = sqrt(2 P), with P the Welch power spectrum (``scaling="spectrum"``): a
    sinusoid of amplitude A centred on a bin reads A.

    Parameters
    ----------
    x : array-like, shape (n,) or (n, k)
        Signals, one per column.
    fs : float [Hz]
        Sample rate.
    segment : float [s]
        Segment length (resolution 1 / segment Hz); shortened to the record.
    names : sequence of str, optional
    unit : str

    Returns
    -------
    Spectrum
    """
    x = check_array(x, "x")
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[0] < 8:
        raise InputError(f"x must have shape (n,) or (n, k) with n >= 8, got {x.shape}")
    if not (np.isfinite(fs) and fs > 0):
        raise InputError(f"fs must be > 0 Hz, got {fs!r}")
    nper = int(min(x.shape[0], max(8, round(segment * fs))))
    f, p = welch(
        x, fs=fs, window="hann", nperseg=nper, detrend="constant", axis=0, scaling="spectrum"
    )
    names = tuple(names) if names is not None else tuple(f"x{i}" for i in range(x.shape[1]))
    return Spectrum(freq=f, amplitude=np.sqrt(2.0 * p).T, names=names, unit=unit)


def log_spectra(log, *, segment: float = 8.0) -> tuple[Spectrum, ...]:
    """Spectra of a :class:`~loadersim.motion.logs.CabLog`: (omega_x, omega_y), (a_x, a_y).

    A gyro-only log (``acc`` None) gives the first only.
    """
    fs = log.fs
    s_w = amplitude_spectrum(
        log.omega[:, :2], fs, segment=segment, names=("omega_x", "omega_y"), unit="rad/s"
    )
    if log.acc is None:
        return (s_w,)
    s_a = amplitude_spectrum(
        log.acc[:, :2], fs, segment=segment, names=("a_x", "a_y"), unit="m/s^2"
    )
    return s_w, s_a


#: Fewest samples :func:`cab_stats` works on: ``sosfiltfilt`` pads a 2nd-order
#: section by 9 samples at each end and needs more than that.
MIN_STATS_SAMPLES = 10


def angles_from_rates(omega, fs: float, *, highpass: float = ANGLE_HIGHPASS_HZ) -> np.ndarray:
    """Angles from angular rates: trapezoidal integral, then zero-phase high-pass.

    theta[k] = sum_{j<k} (w[j] + w[j+1]) / (2 fs), high-passed by a 2nd-order
    Butterworth at ``highpass`` Hz run forwards and backwards (``sosfiltfilt``:
    offline analysis, no phase shift). Small-angle: the rates are taken as the
    derivatives of roll and pitch.

    Parameters
    ----------
    omega : array-like, shape (n,) or (n, k) [rad/s]
    fs : float [Hz]
    highpass : float [Hz]

    Returns
    -------
    ndarray, shape of ``omega`` [rad]
    """
    w = check_array(omega, "omega")
    ang = np.zeros_like(w)
    ang[1:] = np.cumsum(0.5 * (w[1:] + w[:-1]), axis=0) / fs
    if highpass > 0:
        sos = butter(2, highpass, btype="highpass", fs=fs, output="sos")
        ang = sosfiltfilt(sos, ang, axis=0)
    return ang


def content_frequency(x, fs: float, fraction: float = CONTENT_FRACTION) -> float:
    """Frequency below which ``fraction`` of the power of ``x`` lies [Hz].

    Power summed over the columns of ``x`` (shape (n,) or (n, k)); Welch PSD with
    8 s segments, interpolated linearly in the cumulative sum.
    """
    x = check_array(x, "x")
    if x.ndim == 1:
        x = x[:, None]
    nper = int(min(x.shape[0], round(8.0 * fs)))
    f, p = welch(x, fs=fs, nperseg=nper, detrend="constant", axis=0)
    c = np.cumsum(p.sum(axis=1))
    c /= c[-1]
    return float(np.interp(fraction, c, f))


@dataclass(frozen=True)
class CabStats(AsDictMixin):
    """The paper's figures (section 4), computed from a log (SI, angles in degrees).

    Attributes
    ----------
    max_abs_omega_x, max_abs_omega_y : float [rad/s]
        Largest |roll rate| and |pitch rate|.
    max_abs_a_x, max_abs_a_y : float [m/s^2] or None
        Largest |longitudinal| and |lateral| specific force at the sensor (None for a
        gyro-only log, as are ``rms_a_x``, ``rms_a_y``).
    roll_range_deg, pitch_range_deg : float [deg]
        Peak-to-peak roll and pitch angle (:func:`angles_from_rates`).
    content_hz : float [Hz]
        Frequency below which 95 % of the angular-velocity power lies.
    rms_omega_x, rms_omega_y, rms_a_x, rms_a_y : float
        RMS values (mean removed) [rad/s, m/s^2], for reference.
    duration : float [s]
    rate : float [Hz]
    """

    max_abs_omega_x: float
    max_abs_omega_y: float
    max_abs_a_x: float | None
    max_abs_a_y: float | None
    roll_range_deg: float
    pitch_range_deg: float
    content_hz: float
    rms_omega_x: float
    rms_omega_y: float
    rms_a_x: float | None
    rms_a_y: float | None
    duration: float
    rate: float


#: The paper's measured figures (Knapczyk & Tora 2014, section 4; YTO ZL50D-11,
#: Crossbow block at P1; reproduced in docs/design.md). "About 4.5 m/s^2" for
#: both horizontal accelerations, "up to 8 Hz" for the important excitation range.
PAPER_STATS = {
    "max_abs_omega_x": 4.5,
    "max_abs_omega_y": 3.0,
    "max_abs_a_x": 4.5,
    "max_abs_a_y": 4.5,
    "roll_range_deg": 12.6,
    "pitch_range_deg": 10.6,
    "content_hz": 8.0,
}

_LABELS = {
    "max_abs_omega_x": ("max |omega_x|", "rad/s"),
    "max_abs_omega_y": ("max |omega_y|", "rad/s"),
    "max_abs_a_x": ("max |a_x|", "m/s^2"),
    "max_abs_a_y": ("max |a_y|", "m/s^2"),
    "roll_range_deg": ("roll range", "deg"),
    "pitch_range_deg": ("pitch range", "deg"),
    "content_hz": ("95 % content", "Hz"),
}


def cab_stats(log) -> CabStats:
    """Statistics of a :class:`~loadersim.motion.logs.CabLog` (see :class:`CabStats`)."""
    fs = log.fs
    w, a = log.omega, log.acc
    check_record_length(
        w.shape[0],
        MIN_STATS_SAMPLES,
        log.source,
        "for its statistics (the angle ranges' zero-phase high-pass pads 9 at each end)",
    )
    ang = np.rad2deg(angles_from_rates(w[:, :2], fs))

    def acc(f, i):  # None without accelerations: no number stands in for them
        return None if a is None else float(f(a[:, i]))

    return CabStats(
        max_abs_omega_x=float(np.abs(w[:, 0]).max()),
        max_abs_omega_y=float(np.abs(w[:, 1]).max()),
        max_abs_a_x=acc(lambda x: np.abs(x).max(), 0),
        max_abs_a_y=acc(lambda x: np.abs(x).max(), 1),
        roll_range_deg=float(np.ptp(ang[:, 0])),
        pitch_range_deg=float(np.ptp(ang[:, 1])),
        content_hz=content_frequency(w[:, :2], fs),
        rms_omega_x=float(np.std(w[:, 0])),
        rms_omega_y=float(np.std(w[:, 1])),
        rms_a_x=acc(np.std, 0),
        rms_a_y=acc(np.std, 1),
        duration=log.duration,
        rate=fs,
    )


def compare_with_paper(stats: CabStats) -> list[dict]:
    """Rows ``{quantity, unit, paper, log, diff_pct}`` of the paper's figures vs ``stats``.

    A figure the log cannot give (the accelerations of a gyro-only log) has no row.
    """
    rows = []
    for key, paper in PAPER_STATS.items():
        label, unit = _LABELS[key]
        v = getattr(stats, key)
        if v is None:
            continue
        rows.append(
            {
                "key": key,
                "quantity": label,
                "unit": unit,
                "paper": paper,
                "log": v,
                "diff_pct": 100.0 * (v - paper) / paper,
            }
        )
    return rows


def format_comparison(rows: list[dict]) -> str:
    """Plain-text table of :func:`compare_with_paper` rows."""
    out = [f"{'quantity':16s} {'unit':6s} {'paper':>8s} {'this log':>9s} {'diff':>8s}"]
    for r in rows:
        out.append(
            f"{r['quantity']:16s} {r['unit']:6s} {r['paper']:8.2f} {r['log']:9.3f} "
            f"{r['diff_pct']:+7.1f}%"
        )
    return "\n".join(out)


def plot_spectra(spectra: tuple[Spectrum, ...], *, fmax: float = 20.0, title: str = ""):
    """Figure with one axes per spectrum (angular velocity, acceleration); returns it
    (drawn by :func:`loadersim.output.map_plots.plot_spectra`)."""
    from ..output.map_plots import plot_spectra as draw

    return draw(spectra, fmax=fmax, title=title)
