"""Cab motion from a specification: a time history synthesised to meet given figures.

The way random-vibration testing synthesises a drive signal from a test
specification (docs/cab-motion.md, "Motion from a specification"). The record is
a **specification envelope, not a vehicle**: it meets the figures by construction
and obeys no vehicle's mechanics (the paper's figures are out of reach of any
physical ride, docs/cab-motion.md, "What does not match").

For each rate (omega_x, omega_y):

1. **Spectrum shaping.** A power spectral density ``S(f) = (f / f_hi)^alpha`` on
   the band ``[f_lo, f_hi]`` (a ramp of ``3 alpha`` dB per octave) and a linear
   roll-off tail on ``(f_hi, 1.25 f_hi]`` carrying ``1 - CONTENT_FRACTION`` (5 %) of
   the power, so 95 % of the power lies below ``f_hi``: the measure of the paper's
   "content up to 8 Hz" (:func:`loadersim.motion.spectra.content_frequency`).
   Amplitudes ``sqrt(S)``, phases uniform from the seed.
2. **Crest-factor control.** Alternately: the angle (the rate's trapezoidal
   integral) clipped at ``ANGLE_CREST`` times its r.m.s., the band's amplitudes
   restored, the rate clipped at ``crest_factor`` times its r.m.s., the band's
   amplitudes restored (``ITERATIONS`` times; the phases carry what clipping did).
   A final restoration leaves the periodogram exactly the shaped one.
3. **Range control.** The ratio range / peak rate depends on the spectrum's tilt
   ``alpha`` only (both scale with the amplitude): ``alpha`` is solved (a scan over
   ``ALPHA_GRID``, then Brent's method) for the specification's ratio, measured as
   :func:`~loadersim.motion.spectra.cab_stats` measures it.
4. **Peak control.** Scaled to the peak rate; the range follows exactly.

The record starts and ends at rest: the angle is faded in and out over
``RAMP_S`` (a Tukey window) and the rate is its exact trapezoidal derivative, so
the trapezoidal integral of the rates is the angles (to rounding) and the
statistics' zero-phase high-pass sees no step at the record's ends.

The accelerations are the specific force of docs/cab-motion.md: ``a_x = x'' - g
theta``, ``a_y = y'' + g phi``, ``a_z = g`` (small angles; the specification gives no
vertical figure), with ``x''``, ``y''`` random in the band (flat spectrum, the rates'
crest-factor control, independent phases) scaled so that max |a_x|, max |a_y| are
the specification's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq
from scipy.signal.windows import tukey

from ..errors import InputError
from .logs import CabLog
from .ride_params import G
from .spec_file import MotionSpec
from .spectra import CONTENT_FRACTION, angles_from_rates

__all__ = [
    "ALPHA_GRID",
    "ANGLE_CREST",
    "ITERATIONS",
    "RAMP_S",
    "TAIL_WIDTH",
    "SpecMotion",
    "band_psd",
    "check_rate",
    "spec_source",
    "synthesize",
]

#: Upper end of the roll-off tail, as a fraction of the band's top above it.
TAIL_WIDTH = 0.25
#: Largest |angle| / its r.m.s. the crest-factor control allows (half the range).
ANGLE_CREST = 2.5
#: Rounds of clipping and restoring the band.
ITERATIONS = 20
#: Tilts ``alpha`` scanned for the range control (PSD ~ f^alpha in the band).
ALPHA_GRID = tuple(float(a) for a in range(-2, 13, 2))
#: Largest |log(range / peak) - log(target)| the range control leaves (0.01 %).
RATIO_TOL = 1e-4
#: Most steps of the range control's regula falsi (it converges in a few).
MAX_SOLVE_STEPS = 30
#: Fade-in and fade-out of the record [s] (each at most a tenth of it).
RAMP_S = 2.0
#: Highest frequency of the record as a fraction of the sample rate (Nyquist: 0.5).
MAX_FREQUENCY_FRACTION = 0.4
#: Most samples of a record: the synthesis holds it in memory, about 100 bytes a
#: sample at its peak (an hour at 1 kHz is 3.6 million).
MAX_SAMPLES = 5_000_000


def band_psd(freq, band_hz, alpha: float) -> np.ndarray:
    """The shaped power spectral density (relative), ``(f / f_hi)^alpha`` in the band.

    Zero below ``f_lo``; on ``(f_hi, (1 + TAIL_WIDTH) f_hi]`` a linear roll-off
    holding ``(1 - CONTENT_FRACTION) / CONTENT_FRACTION`` of the band's power (summed
    over the bins), so ``CONTENT_FRACTION`` of the total lies at or below ``f_hi``.

    Parameters
    ----------
    freq : ndarray, shape (m,) [Hz]
        Bin frequencies, uniform from 0.
    band_hz : (float, float) [Hz]
    alpha : float
        Tilt: 3 alpha dB per octave.

    Returns
    -------
    ndarray, shape (m,)
    """
    lo, hi = band_hz
    s = np.zeros(freq.shape)
    band = (freq >= lo) & (freq <= hi)
    s[band] = (freq[band] / hi) ** alpha
    top = hi * (1.0 + TAIL_WIDTH)
    tail = (freq > hi) & (freq < top)
    s[tail] = (top - freq[tail]) / (top - hi)
    share = (1.0 - CONTENT_FRACTION) / CONTENT_FRACTION
    s[tail] *= share * s[band].sum() / s[tail].sum()
    return s


def check_rate(
    spec: MotionSpec, fs: float, duration: float, *, rate_name="fs", duration_name="duration"
) -> None:
    """Refuse a sample rate or duration the specification's band cannot live on.

    The roll-off's top must stay below ``MAX_FREQUENCY_FRACTION`` of ``fs``; the
    record must hold four cycles of the band's lowest frequency, four frequency bins
    in the band and in its roll-off, 10 s (the spectra's 8 s segments), and at most
    ``MAX_SAMPLES`` samples. ``rate_name``, ``duration_name``: the names the messages
    use (``--rate-hz`` at the command line).
    """
    lo, hi = spec.band_hz
    top = hi * (1.0 + TAIL_WIDTH)
    need = top / MAX_FREQUENCY_FRACTION
    if not fs >= need:
        raise InputError(
            f"{rate_name} {fs:g}: the specification's band and its roll-off reach "
            f"{top:g} Hz; give a rate of at least {need:g} Hz"
        )
    shortest = max(10.0, 4.0 / lo, 4.0 / (hi - lo), 4.0 / (top - hi))
    if not duration >= shortest:
        raise InputError(
            f"{duration_name} {duration:g}: a record of the band {lo:g}-{hi:g} Hz needs at "
            f"least {shortest:.3g} s (four cycles of its lowest frequency, four frequency "
            "bins in it and in its roll-off, and 10 s)"
        )
    if round(duration * fs) > MAX_SAMPLES:
        raise InputError(
            f"{duration_name} x {rate_name}: {duration * fs:.3g} samples; the synthesis holds "
            f"the record in memory, give at most {MAX_SAMPLES:.3g} (an hour at 1 kHz is 3.6e6)"
        )


def spec_source(spec: MotionSpec, fs: float, seed: int, duration: float) -> str:
    """The log's ``source``: what it is and how to make it again."""
    return (
        f"specification envelope {spec.name}, not a vehicle (seed {seed}, "
        f"{duration:g} s at {fs:g} Hz)"
    )


@dataclass(frozen=True)
class SpecMotion:
    """A synthesised record and how it was made.

    Attributes
    ----------
    log : CabLog
        The record (t, omega (n, 3) [rad/s], acc (n, 3) [m/s^2]), its ``source``
        "specification envelope NAME, not a vehicle (...)".
    angles : ndarray, shape (n, 2) [rad]
        Roll and pitch: the trapezoidal integral of ``omega[:, :2]`` from 0.
    alpha : tuple of float, length 2
        The rates' PSD tilt the range control found (roll, pitch).
    translational : ndarray, shape (n, 2) [m/s^2]
        ``x''``, ``y''``: the accelerations without the tilt terms.
    """

    log: CabLog
    angles: np.ndarray
    alpha: tuple[float, float]
    translational: np.ndarray


class _Grid:
    """The record's time and frequency grid and its exact trapezoidal integrator.

    ``integ[k] = 1 / (2 fs i tan(pi f_k / fs))``: for a periodic rate with spectrum
    W, ``irfft(W integ)`` is its trapezoidal integral up to a constant (zero at DC
    and at Nyquist, where the band has nothing).
    """

    def __init__(self, fs: float, n: int) -> None:
        self.fs, self.n = fs, n
        self.freq = np.fft.rfftfreq(n, 1.0 / fs)
        self.integ = np.zeros(self.freq.size, complex)
        self.deriv = np.zeros(self.freq.size, complex)
        inner = (self.freq > 0) & (self.freq < 0.5 * fs)
        tan = np.tan(np.pi * self.freq[inner] / fs)
        self.integ[inner] = 1.0 / (2j * fs * tan)
        self.deriv[inner] = 2j * fs * tan
        ramp = min(RAMP_S, 0.1 * n / fs)
        self.window = tukey(n, 2.0 * ramp * fs / n)

    def restore(self, x, amp, deriv=False) -> np.ndarray:
        """The spectrum ``amp`` with the phases of ``x`` (of its derivative if ``deriv``)."""
        spec = np.fft.rfft(x)
        if deriv:
            spec = spec * self.deriv
        return amp * np.exp(1j * np.angle(spec))

    def clipped(self, x, crest: float) -> np.ndarray:
        """``x`` clipped at ``crest`` times its r.m.s."""
        lim = crest * np.sqrt(np.mean(x * x))
        return np.clip(x, -lim, lim)


def _controlled_rate(grid: _Grid, amp, phase, crest: float):
    """Steps 2 and the fade: a rate with spectrum ``amp`` and phases from ``phase``,
    its angle and its own peaks clipped. Returns (rate, angle), shape (n,) each, the
    angle faded in and out and the rate its trapezoidal derivative."""
    spec = amp * np.exp(1j * phase)
    for _ in range(ITERATIONS):
        angle = grid.clipped(np.fft.irfft(spec * grid.integ, grid.n), ANGLE_CREST)
        spec = grid.restore(angle, amp, deriv=True)
        spec = grid.restore(grid.clipped(np.fft.irfft(spec, grid.n), crest), amp)
    faded = np.fft.rfft(grid.window * np.fft.irfft(spec * grid.integ, grid.n))
    faded[grid.deriv == 0] = 0.0  # DC and Nyquist: no rate carries them
    angle = np.fft.irfft(faded, grid.n)
    return np.fft.irfft(faded * grid.deriv, grid.n), angle - angle[0]


def _ratio_error(grid, alpha, band_hz, phase, crest, target) -> tuple[float, tuple]:
    """log(range / peak) of the controlled rate at tilt ``alpha`` minus log(target)."""
    amp = np.sqrt(band_psd(grid.freq, band_hz, alpha))
    rate, angle = _controlled_rate(grid, amp, phase, crest)
    measured = np.ptp(angles_from_rates(rate, grid.fs)) / np.abs(rate).max()
    return float(np.log(measured / target)), (rate, angle)


def _bracket(fun, key: str, range_deg: float):
    """Two neighbours of :data:`ALPHA_GRID` around the tilt where ``fun`` changes sign,
    searched from 0 (the ratio falls as the tilt rises); each as (alpha, err, signals)."""
    i = ALPHA_GRID.index(0.0)
    here = (ALPHA_GRID[i], *fun(ALPHA_GRID[i]))
    step = 1 if here[1] > 0 else -1
    while 0 <= i + step < len(ALPHA_GRID):
        i += step
        there = (ALPHA_GRID[i], *fun(ALPHA_GRID[i]))
        if (there[1] > 0) != (here[1] > 0):
            return (here, there) if step > 0 else (there, here)
        here = there
    small = step > 0  # even the steepest tilt gives more range than asked
    raise InputError(
        f"{key} = {range_deg:g} deg is too {'small' if small else 'large'} a range for the "
        f"peak rate in this band (the {'highest' if small else 'lowest'} tilt gives "
        f"{np.exp(here[1]) * range_deg:.3g} deg): give a {'larger' if small else 'smaller'} "
        f"range, a {'smaller' if small else 'larger'} peak rate, or a band reaching "
        f"{'higher' if small else 'lower'}"
    )


def _solve_tilt(grid, spec: MotionSpec, axis: int, phase):
    """Step 3: the tilt whose range / peak ratio is the specification's, within
    ``RATIO_TOL``; returns (alpha, rate, angle).

    A bracket from :func:`_bracket`, then regula falsi (Illinois: the retained end's
    error halved when the same end stays twice), stopping on the error itself.
    """
    peak, range_deg, key = spec.axis(axis)
    target = np.deg2rad(range_deg) / peak

    def fun(alpha):
        return _ratio_error(grid, alpha, spec.band_hz, phase, spec.crest_factor, target)

    (a, fa, sa), (b, fb, sb) = _bracket(fun, key, range_deg)
    best, side = (a, fa, sa) if abs(fa) < abs(fb) else (b, fb, sb), 0
    for _ in range(MAX_SOLVE_STEPS):
        if abs(best[1]) <= RATIO_TOL:
            break
        c = (a * fb - b * fa) / (fb - fa)
        fc, sc = fun(c)
        best = min(best, (c, fc, sc), key=lambda x: abs(x[1]))
        if (fc > 0) == (fa > 0):
            a, fa, fb, side = c, fc, fb / 2 if side < 0 else fb, -1
        else:
            b, fb, fa, side = c, fc, fa / 2 if side > 0 else fa, 1
    return best[0], *best[2]


def _translational(grid, spec, phase, tilt, key: str) -> np.ndarray:
    """``x''`` (or ``y''``) scaled so that max |x'' + tilt| is the peak ``spec.KEY``;
    shape (n,)."""
    peak = getattr(spec, key)
    amp = np.sqrt(band_psd(grid.freq, spec.band_hz, 0.0))
    shaped = amp * np.exp(1j * phase)
    for _ in range(ITERATIONS):
        shaped = grid.restore(grid.clipped(np.fft.irfft(shaped, grid.n), spec.crest_factor), amp)
    u = grid.window * np.fft.irfft(shaped, grid.n)
    if np.abs(tilt).max() >= peak:
        raise InputError(
            f"{key} = {peak:g} is not above g times the peak angle ({np.abs(tilt).max():.3g} "
            "m/s^2), its part of the specific force: give a larger peak or smaller ranges"
        )
    # max |s u + tilt| - peak: negative at s = 0, convex, growing as |s| max|u|.
    s = brentq(lambda s: np.abs(s * u + tilt).max() - peak, 0.0, 2.0 * peak / np.abs(u).max())
    return s * u


def synthesize(
    spec: MotionSpec, *, fs: float = 200.0, seed: int = 2014, duration: float | None = None
) -> SpecMotion:
    """A record meeting ``spec`` (module docstring): the seven figures by construction.

    Parameters
    ----------
    spec : MotionSpec
    fs : float [Hz]
        Sample rate.
    seed : int
        Seed of the phases; the same seed, the same bits.
    duration : float [s], optional
        Default ``spec.duration_s``.

    Returns
    -------
    SpecMotion
    """
    duration = spec.duration_s if duration is None else float(duration)
    check_rate(spec, fs, duration)
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InputError(f"seed must be a whole number >= 0, got {seed!r}")
    n = round(duration * fs)
    grid = _Grid(fs, n)
    phase = np.random.default_rng(seed).uniform(0.0, 2.0 * np.pi, (4, grid.freq.size))
    omega = np.zeros((n, 3))
    angles = np.zeros((n, 2))
    alpha = []
    for axis in range(2):
        a, rate, angle = _solve_tilt(grid, spec, axis, phase[axis])
        scale = spec.axis(axis)[0] / np.abs(rate).max()
        omega[:, axis], angles[:, axis] = scale * rate, scale * angle
        alpha.append(float(a))
    roll, pitch = angles[:, 0], angles[:, 1]
    acc = np.empty((n, 3))
    acc_x = _translational(grid, spec, phase[2], -G * pitch, "peak_a_x_m_s2")
    acc_y = _translational(grid, spec, phase[3], G * roll, "peak_a_y_m_s2")
    acc[:, 0], acc[:, 1], acc[:, 2] = acc_x - G * pitch, acc_y + G * roll, G
    log = CabLog(
        t=np.arange(n) / fs, omega=omega, acc=acc, source=spec_source(spec, fs, seed, duration)
    )
    return SpecMotion(
        log=log, angles=angles, alpha=(alpha[0], alpha[1]), translational=np.c_[acc_x, acc_y]
    )
