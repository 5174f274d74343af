"""Metrics of a plan: Pearson coefficients (Fig. 6), power coefficients (Fig. 7), peaks, fidelity.

Pairings (see ``docs/paper-notes.md``): by Eq. 3.2 actuator 1 turns the platform
about y_p (pitch) and actuator 4 mainly rolls it, so the physically dominant pairs
are (omega_x, s4_dot) and (omega_y, s1_dot). The paper's nomenclature names
p1 = corr(omega_x, s1_dot) and p4 = corr(omega_y, s4_dot). Both are reported, with
the full 2x2 matrix.

The Pearson coefficients relate the platform's rates to the actuators' rates, which
the Jacobian links linearly whatever the filter: they stay near 1 at every cut-off.
What a cut-off costs in motion is the **fidelity** (:func:`fidelity`): the platform's
(omega_x, omega_y), after filter, washout and limits, against the log's raw ones. It
is the one computation behind the plan's "RMS error of omega" and the sweep's
fidelity columns and figure (the block planner gathers the same sums in one pass and
finishes them with :func:`fidelity_summary`).
"""

from __future__ import annotations

import numpy as np


def _rows(a) -> np.ndarray:
    """(n, k) samples as k contiguous rows: NumPy reduces skinny (n, 2) arrays along
    axis 0 several times slower than contiguous rows along axis 1."""
    return np.ascontiguousarray(np.asarray(a, dtype=float).T)


__all__ = [
    "delay",
    "fidelity",
    "pearson_matrix",
    "plan_metrics",
    "power_stats",
]


def pearson_matrix(omega_xy, sd) -> np.ndarray:
    """Pearson correlation coefficients P[i, j] = corr(omega_i, sdot_j).

    Parameters
    ----------
    omega_xy : array-like, shape (n, 2) [rad/s]
        (omega_x, omega_y) of the platform.
    sd : array-like, shape (n, 2) [m/s]
        (s1_dot, s4_dot).

    Returns
    -------
    ndarray, shape (2, 2)
        Rows omega_x, omega_y; columns s1_dot, s4_dot. NaN for a constant signal.
    """
    w = _rows(omega_xy)
    v = _rows(sd)
    a = w - w.mean(axis=1, keepdims=True)
    b = v - v.mean(axis=1, keepdims=True)
    return correlation(a @ b.T, (a * a).sum(axis=1), (b * b).sum(axis=1))


def correlation(cross, saa, sbb) -> np.ndarray:
    """Pearson coefficients from centred sums: cross[i, j] = sum a_i b_j, saa = sum a_i^2,
    sbb = sum b_j^2. NaN where a signal is constant."""
    den = np.sqrt(np.outer(saa, sbb))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, cross / den, np.nan)


def power_stats(N) -> dict:
    """Median, mean and RMS of the power of each actuator [W].

    ``median_abs`` is the median of |N_i(t)| (the paper's "median power", not
    defined further there); ``mean_abs`` the mean of |N_i|; ``mean`` the signed mean
    (net energy over time); ``rms`` the root mean square; ``peak`` max |N_i|.
    Each value is a list (actuator 1, actuator 4).
    """
    N = _rows(N)
    a = np.abs(N)
    return power_summary(
        np.median(a, axis=1), a.mean(axis=1), N.mean(axis=1), (N * N).mean(axis=1), a.max(axis=1)
    )


def power_summary(median_abs, mean_abs, mean, mean_square, peak) -> dict:
    """The dict of :func:`power_stats` from its statistics, each (2,) [W, W^2 for the
    mean square]."""
    return {
        "median_abs": np.asarray(median_abs, dtype=float).tolist(),
        "mean_abs": np.asarray(mean_abs, dtype=float).tolist(),
        "mean": np.asarray(mean, dtype=float).tolist(),
        "rms": np.sqrt(mean_square).tolist(),
        "peak": np.asarray(peak, dtype=float).tolist(),
    }


def _nfft(n: int, m: int) -> int:
    from scipy import fft

    # Zero padding of at least m keeps the lags up to +-m free of circular wrap-around.
    return fft.next_fast_len(n + m + 1, real=True)


def delay(x, y, fs: float, max_lag_s: float = 0.5, *, x_spectrum=None) -> float:
    """Delay of y behind x [s] from the peak of their cross-correlation (FFT).

    Positive when y lags x. Resolved to one sample, refined by a parabola through
    the peak and its neighbours. ``x_spectrum``: the FFT of the centred x at the
    length :func:`_nfft` gives, when it is already known (a sweep reuses it).
    """
    from scipy import fft

    y = np.asarray(y, float) - np.mean(y)
    n = y.size
    m = min(int(max_lag_s * fs), n - 1)
    nfft = _nfft(n, m)
    if x_spectrum is None:
        x = np.asarray(x, float) - np.mean(x)
        x_spectrum = fft.rfft(x, nfft)
    c = fft.irfft(fft.rfft(y, nfft) * np.conj(x_spectrum), nfft)
    lags = np.concatenate([np.arange(0, m + 1), np.arange(-m, 0)])
    return peak_lag(lags, np.concatenate([c[: m + 1], c[nfft - m :]]), fs)


def peak_lag(lags, vals, fs: float) -> float:
    """The lag [s] of the largest cross-correlation ``vals`` at integer ``lags`` (in the
    order 0 ... m, -m ... -1), refined by a parabola through it and its neighbours."""
    k = int(np.argmax(vals))
    lag = float(lags[k])
    # Parabolic refinement where both neighbours exist.
    order = np.argsort(lags)
    ls, vs = lags[order], vals[order]
    j = int(np.flatnonzero(ls == lags[k])[0])
    if 0 < j < ls.size - 1:
        y0, y1, y2 = vs[j - 1], vs[j], vs[j + 1]
        den = y0 - 2 * y1 + y2
        if den != 0:
            lag += 0.5 * (y0 - y2) / den
    return lag / fs


#: The spectra of the last demand seen: (the demand array itself, fs, its column sums,
#: spectra). A sweep plans one demand at many cut-offs; its spectrum is computed once.
#: The sums guard against an array changed in place since.
_SPECTRA: tuple | None = None


def _demand_spectra(demand: np.ndarray, fs: float, max_lag_s: float) -> list:
    global _SPECTRA
    sums = demand.sum(axis=0).tolist()
    if _SPECTRA is not None and _SPECTRA[0] is demand and _SPECTRA[1:3] == (fs, sums):
        return _SPECTRA[3]
    from scipy import fft

    n = demand.shape[0]
    nfft = _nfft(n, min(int(max_lag_s * fs), n - 1))
    spectra = [fft.rfft(demand[:, i] - demand[:, i].mean(), nfft) for i in range(2)]
    _SPECTRA = (demand, fs, sums, spectra)
    return spectra


def fidelity(raw, platform, fs: float, max_lag_s: float = 0.5) -> dict:
    """How faithfully the platform performs the log's own angular velocity, per axis.

    With e_i = platform_i - raw_i for i in (x, y):
    ``rms_error`` = sqrt(mean(e_i^2)), ``correlation`` = corr(raw_i, platform_i)
    (Pearson), ``rms_demand`` = sqrt(mean(raw_i^2)) (the error of a platform that
    stays still), ``relative_rms_error`` = rms_error / rms_demand, and ``delay_s`` the
    lag of platform_i behind raw_i at the peak of their cross-correlation (within
    +-``max_lag_s``, refined by a parabola; negative: the platform leads, as the
    washout's phase lead makes it).

    Parameters
    ----------
    raw : array-like, shape (n, 2) [rad/s]
        (omega_x, omega_y) of the log, unfiltered (``Plan.omega_raw``).
    platform : array-like, shape (n, 2) [rad/s]
        (omega_x, omega_y) the platform performs, after the low-pass filter, the
        washout, the scale factor and the limiter (``Plan.omega[:, :2]``).
    fs : float [Hz]
        Sampling rate.
    max_lag_s : float [s]
        Largest lag the delay is looked for at.

    Returns
    -------
    dict
        Lists (x, y): ``rms_error`` [rad/s], ``rms_demand`` [rad/s],
        ``relative_rms_error``, ``correlation``, ``delay_s`` [s]. A constant signal
        gives a NaN correlation.
    """
    raw = np.asarray(raw, dtype=float)
    spectra = _demand_spectra(raw, fs, max_lag_s)
    d = _rows(raw)
    a = _rows(platform)
    err = a - d
    corr = [float(pearson_matrix(d[i][:, None], a[i][:, None])[0, 0]) for i in range(2)]
    return fidelity_summary(
        (err * err).mean(axis=1),
        (d * d).mean(axis=1),
        corr,
        [delay(None, a[i], fs, max_lag_s, x_spectrum=spectra[i]) for i in range(2)],
    )


def fidelity_summary(mean_square_error, mean_square_demand, corr, delays) -> dict:
    """The dict of :func:`fidelity` from its statistics, each for (x, y)."""
    rms_e = np.sqrt(mean_square_error)
    rms_d = np.sqrt(mean_square_demand)
    return {
        "rms_error": rms_e.tolist(),
        "rms_demand": rms_d.tolist(),
        "relative_rms_error": np.divide(
            rms_e, rms_d, out=np.full(2, np.nan), where=rms_d > 0
        ).tolist(),
        "correlation": [float(c) for c in corr],
        "delay_s": [float(x) for x in delays],
    }


def plan_metrics(plan, baseline=None, *, baseline_power: dict | None = None) -> dict:
    """All metrics of a plan, as a JSON-ready dict.

    Parameters
    ----------
    plan : Plan
    baseline : Plan, optional
        The same log planned without the low-pass filter: gives the power
        coefficients eta_i = median|N_i| / median|N_i| without the filter (Fig. 7),
        with the same ratios of the mean and RMS powers beside them.
    baseline_power : dict, optional
        :func:`power_stats` of the baseline's powers, when already known (a sweep
        computes them once).
    """
    if baseline_power is None and baseline is not None:
        baseline_power = power_stats(baseline.N)
    q, s = _rows(plan.q), _rows(plan.s)
    return metrics_summary(
        plan,
        samples=plan.t.size,
        fs=plan.fs,
        duration_s=plan.t[-1] - plan.t[0],
        pearson=pearson_matrix(plan.omega[:, :2], plan.sd),
        power=power_stats(plan.N),
        extremes={
            "speed": np.abs(_rows(plan.sd)).max(axis=1),
            "force": np.abs(_rows(plan.F)).max(axis=1),
            "q_min": q.min(axis=1),
            "q_max": q.max(axis=1),
            "s_min": s.min(axis=1),
            "s_max": s.max(axis=1),
        },
        fidelity=fidelity(plan.omega_raw, plan.omega[:, :2], plan.fs),
        baseline_power=baseline_power,
    )


def metrics_summary(
    plan, *, samples, fs, duration_s, pearson, power, extremes, fidelity, baseline_power
) -> dict:
    """The dict of :func:`plan_metrics` from the statistics of a plan.

    ``plan`` gives the options, source, design, scale and violations; ``fs`` [Hz] is the
    sample rate (the summary's key ``rate_hz``, kept for its readers); ``pearson`` is
    the 2x2 matrix, ``power`` and ``fidelity`` the dicts of :func:`power_summary` and
    :func:`fidelity_summary`, ``extremes`` the largest |s_dot| ("speed") and |F|
    ("force") and the smallest and largest q and s ("q_min" ... "s_max"), each (2,).
    """
    P, pw, ex = np.asarray(pearson), power, extremes
    mech = plan.mech
    out = {
        "options": plan.options.as_dict(),
        "source": plan.source,
        "samples": int(samples),
        "rate_hz": float(fs),
        "duration_s": float(duration_s),
        "scale": plan.scale,
        "pearson": {
            "matrix": P.tolist(),
            "rows": ["omega_x", "omega_y"],
            "columns": ["sd1", "sd4"],
            "p1_paper": float(P[0, 0]),
            "p4_paper": float(P[1, 1]),
            "p_roll_sd4": float(P[0, 1]),
            "p_pitch_sd1": float(P[1, 0]),
            "note": "p1_paper = corr(omega_x, sd1) and p4_paper = corr(omega_y, sd4) are "
            "the paper's pairings; by Eq. 3.2 the dominant pairs are (omega_x, sd4) and "
            "(omega_y, sd1)",
        },
        "power_W": pw,
        "peaks": {
            "speed_m_s": np.asarray(ex["speed"], dtype=float).tolist(),
            "force_N": np.asarray(ex["force"], dtype=float).tolist(),
            "power_W": pw["peak"],
            "roll_range_deg": float(np.rad2deg(ex["q_max"][0] - ex["q_min"][0])),
            "pitch_range_deg": float(np.rad2deg(ex["q_max"][1] - ex["q_min"][1])),
            "stroke_used_m": [
                [float(lo), float(hi)] for lo, hi in zip(ex["s_min"], ex["s_max"], strict=True)
            ],
        },
        "limits": {
            "stroke_m": mech.stroke.tolist(),
            "speed_m_s": mech.speed_max.tolist(),
            "force_N": mech.force_max.tolist(),
        },
        "within_limits": not plan.violations,
        "violations": [v.as_dict() for v in plan.violations],
        "fidelity": fidelity,
    }
    if baseline_power is not None:
        pb = baseline_power
        out["power_coefficients"] = {
            f"eta_{stat}": [
                a / b if b > 0 else np.nan for a, b in zip(pw[stat], pb[stat], strict=True)
            ]
            for stat in ("median_abs", "mean_abs", "rms")
        }
        out["power_coefficients"]["eta"] = out["power_coefficients"]["eta_median_abs"]
    return out
