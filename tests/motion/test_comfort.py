"""ISO 2631-1 weightings against the standards' tables; weighted r.m.s. by property.

Reference values
----------------
* ISO 8041-1:2017 Annex B, Tables B.3 (Wd), B.4 (We) and B.8 (Wk): the design-goal
  weighting factors at the one-third-octave band centres 10^(n/10) Hz, n = -10..26,
  four significant figures. Transcribed from the tables as reproduced in the
  reference data of the phonometry project (jmrplens/phonometry,
  tests/reference_data/vibration.py), which checks them against the printed dB
  column.
* ISO 2631-1:1997 Table 3: the same weightings x 1000 at the nominal band
  frequencies 0.5-80 Hz, three significant figures (as transcribed in several
  public implementations; they agree with each other).
* Tolerances: ISO 8041-1:2017 Tables 4 and 5 (whole-body weightings):
  +12 %/-11 % for 10^-0.2 <= f <= 10^1.8 Hz, +26 %/-21 % between those and
  10^-0.6 or 10^2.2 Hz.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import sosfilt, sosfreqz

from loadersim.errors import InputError
from loadersim.motion.cablog import CabLog
from loadersim.motion.comfort import (
    COMFORT_FACTORS,
    comfort,
    weighted_rms,
    weighting_response,
    weighting_sos,
)

BANDS = np.arange(-10, 27)
F_BANDS = 10.0 ** (BANDS / 10.0)

# ISO 8041-1:2017 Annex B, n = -10 ... 26.
ANNEX_B = {
    "Wd": [
        0.06242, 0.09867, 0.1553, 0.242, 0.3682, 0.533, 0.7097, 0.854, 0.9443, 0.9914,
        1.011, 1.007, 0.9707, 0.8913, 0.7733, 0.6398, 0.5143, 0.4081, 0.3226, 0.255,
        0.2017, 0.1597, 0.1266, 0.1004, 0.07958, 0.06299, 0.04965, 0.03872, 0.02946,
        0.0213, 0.01414, 0.008478, 0.004668, 0.002442, 0.001246, 0.0006293, 0.0003164,
    ],
    "We": [
        0.06252, 0.09893, 0.156, 0.2435, 0.3715, 0.5394, 0.7198, 0.8635, 0.9389, 0.9423,
        0.8798, 0.7683, 0.6372, 0.5127, 0.407, 0.3218, 0.2543, 0.2012, 0.1594, 0.1263,
        0.1002, 0.07954, 0.06314, 0.05011, 0.03975, 0.03147, 0.02481, 0.01935, 0.01473,
        0.01065, 0.007071, 0.004239, 0.002334, 0.001221, 0.0006232, 0.0003147, 0.0001582,
    ],
    "Wk": [
        0.03121, 0.04931, 0.07756, 0.1207, 0.1832, 0.2644, 0.3504, 0.4188, 0.4588, 0.4767,
        0.4825, 0.4846, 0.4935, 0.5308, 0.6335, 0.8071, 0.9648, 1.039, 1.054, 1.037,
        0.9884, 0.8989, 0.7743, 0.6373, 0.5103, 0.4031, 0.316, 0.2451, 0.1857, 0.1339,
        0.08873, 0.05311, 0.02922, 0.01528, 0.007795, 0.003935, 0.001978,
    ],
}  # fmt: skip

# ISO 2631-1:1997 Table 3 (x 1000), nominal frequencies 0.5 ... 80 Hz (n = -3 ... 19).
TABLE3_F = [0.5, 0.63, 0.8, 1, 1.25, 1.6, 2, 2.5, 3.15, 4, 5, 6.3, 8, 10, 12.5, 16, 20, 25,
            31.5, 40, 50, 63, 80]  # fmt: skip
TABLE3 = {
    "Wk": [418, 459, 477, 482, 484, 494, 531, 631, 804, 967, 1039, 1054, 1036, 988, 902, 768,
           636, 513, 405, 314, 246, 186, 132],
    "Wd": [853, 944, 992, 1011, 1008, 968, 890, 776, 642, 512, 409, 323, 253, 212, 161, 125,
           100, 80.0, 63.2, 49.4, 38.8, 29.5, 21.1],
}  # fmt: skip


def tolerance(f: np.ndarray):
    """ISO 8041-1 Table 5 limits (upper, lower) as fractions, whole-body Table 4 bands."""
    ft1, ft2, ft3, ft4 = 10**-0.6, 10**-0.2, 10**1.8, 10**2.2
    inner = (f >= ft2) & (f <= ft3)
    trans = ((f > ft1) & (f < ft2)) | ((f > ft3) & (f < ft4))
    up = np.where(inner, 0.12, 0.26)
    lo = np.where(inner, 0.11, np.where(trans, 0.21, 1.0))
    return up, lo


@pytest.mark.parametrize("name", ["Wd", "We", "Wk"])
def test_analogue_response_matches_iso8041_annex_b(name):
    h = np.abs(weighting_response(F_BANDS, name))
    # Annex B prints 4 significant figures: half a unit in the 4th digit is at most
    # 5e-4 relative (leading digit 1); 6e-4 leaves room for the ratio's own rounding.
    np.testing.assert_allclose(h, ANNEX_B[name], rtol=6e-4)


@pytest.mark.parametrize("name", ["Wd", "Wk"])
def test_analogue_response_matches_iso2631_table3(name):
    # Table 3 is evaluated at the nominal frequencies (at the exact centres 10^(n/10)
    # it would differ by up to 1.4 % from its own entries).
    f = np.asarray(TABLE3_F)
    h = 1000 * np.abs(weighting_response(f, name))
    ref = np.asarray(TABLE3[name], dtype=float)
    if name == "Wd":
        # Table 3 prints 212 for Wd at 10 Hz; the formula, ISO 8041-1 Annex B (0.2017)
        # and the 1/f slope of its neighbours (253, 161) give 202: a misprint.
        k = TABLE3_F.index(10)
        assert h[k] == pytest.approx(201.7, abs=0.1)
        ref[k] = 202
    # Three significant figures: half a unit in the 3rd digit is <= 5e-3 relative.
    np.testing.assert_allclose(h, ref, rtol=5e-3)


@pytest.mark.parametrize("name", ["Wd", "We", "Wk"])
@pytest.mark.parametrize("fs", [1000.0, 2000.0])
def test_digital_filter_within_iso8041_tolerance(name, fs):
    sel = (BANDS >= -3) & (BANDS <= 19)  # 0.5 ... 80 Hz, the whole-body range
    f = F_BANDS[sel]
    _, h = sosfreqz(weighting_sos(name, fs), worN=f, fs=fs)
    ratio = np.abs(h) / np.asarray(ANNEX_B[name])[sel]
    up, lo = tolerance(f)
    assert np.all(ratio - 1 <= up) and np.all(1 - ratio <= lo)
    # Measured: the bilinear transform's warping costs 3.3 % at 80 Hz and 1 kHz (0.9 %
    # at 63 Hz), 0.9 % at 2 kHz; well inside the +-21 % allowed there.
    assert np.max(np.abs(ratio - 1)) < (0.035 if fs == 1000.0 else 0.01)


def test_digital_filter_agrees_with_frequency_domain_weighting():
    rng = np.random.default_rng(11)
    fs = 1000.0
    x = rng.standard_normal(200_000)
    y = sosfilt(weighting_sos("Wk", fs), x)[20_000:]  # drop the filter's start-up
    r_time = float(np.sqrt(np.mean(y * y)))
    r_freq = float(weighted_rms(x, fs, "Wk"))
    # White noise: the digital and exact weighting differ only near 80-500 Hz where
    # the bilinear transform warps; 2 % covers that and the estimate's scatter.
    assert r_time == pytest.approx(r_freq, rel=0.02)


@pytest.mark.parametrize(("name", "f0"), [("Wd", 2.0), ("Wk", 6.25), ("We", 1.0)])
def test_weighted_rms_of_a_sinusoid(name, f0):
    fs, n = 200.0, 200 * 64  # whole number of cycles: no leakage
    t = np.arange(n) / fs
    x = 3.0 * np.sin(2 * math.pi * f0 * t)
    # Analytic: a sinusoid of amplitude A weighted by |H| has r.m.s. |H| A / sqrt 2.
    expect = abs(weighting_response(f0, name)) * 3.0 / math.sqrt(2)
    assert weighted_rms(x, fs, name) == pytest.approx(expect, rel=1e-9)  # rounding only


def test_rotational_weighting_differentiates():
    fs, f0 = 200.0, 4.0
    t = np.arange(200 * 50) / fs
    w = 0.5 * np.cos(2 * math.pi * f0 * t)  # angular velocity [rad/s]
    # Angular acceleration amplitude 2 pi f0 * 0.5 (analytic), then We.
    expect = abs(weighting_response(f0, "We")) * 2 * math.pi * f0 * 0.5 / math.sqrt(2)
    assert weighted_rms(w, fs, "We", derivative=True) == pytest.approx(expect, rel=1e-9)


def test_comfort_total_value_combines_axes():
    rng = np.random.default_rng(2)
    fs, n = 200.0, 12_000
    t = np.arange(n) / fs
    log = CabLog(
        t=t,
        omega=0.1 * rng.standard_normal((n, 3)),
        acc=rng.standard_normal((n, 3)) + np.array([0, 0, 9.81]),
    )
    c = comfort(log)
    comp = {"x": c.a_wx, "y": c.a_wy, "z": c.a_wz, "rx": c.a_wrx, "ry": c.a_wry, "rz": c.a_wrz}
    expect = math.sqrt(sum((COMFORT_FACTORS[k] * v) ** 2 for k, v in comp.items()))
    assert c.a_v == pytest.approx(expect, rel=1e-12)
    # Gravity (constant) is removed by the 0.4 Hz band limit: adding 100 m/s^2 to
    # a_z changes nothing but rounding.
    log2 = CabLog(t=t, omega=log.omega, acc=log.acc + np.array([0, 0, 100.0]))
    assert comfort(log2).a_wz == pytest.approx(c.a_wz, rel=1e-9)


def test_bad_weighting_name():
    with pytest.raises(InputError, match="weighting must be one of"):
        weighting_response(1.0, "Wz")
