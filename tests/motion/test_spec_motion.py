"""Motion from a specification (issue 16, item 3): the figures met by construction.

The expected figures are the paper's (section 4, :data:`PAPER_STATS`, which the
built-in specification transcribes); the statistics are those of
:func:`loadersim.motion.spectra.cab_stats`, the measure the ride's tests use.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from loadersim.cli import main
from loadersim.errors import InputError
from loadersim.motion.cablog import read_log
from loadersim.motion.ride_params import G
from loadersim.motion.spec_file import MotionSpec, load_spec
from loadersim.motion.spec_motion import (
    RATIO_TOL,
    TAIL_WIDTH,
    band_psd,
    synthesize,
)
from loadersim.motion.spectra import CONTENT_FRACTION, PAPER_STATS, angles_from_rates, cab_stats

PAPER = load_spec("paper")
SEEDS = range(5)


def run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def paper_motions():
    """The built-in specification at its default length (180 s at 200 Hz), seeds 0-4."""
    return {seed: synthesize(PAPER, seed=seed) for seed in SEEDS}


def test_the_built_in_specification_is_the_papers_figures():
    # spec_paper.toml transcribes section 4 of the paper, as PAPER_STATS does.
    assert PAPER.targets() == PAPER_STATS
    assert PAPER.name == "paper" and PAPER.duration_s == 180.0


@pytest.mark.slow
@pytest.mark.parametrize("seed", SEEDS)
def test_all_seven_figures_within_5_percent_of_the_paper(paper_motions, seed):
    # Acceptance of issue 16, item 3: every figure within +-5 % of the paper's.
    stats = cab_stats(paper_motions[seed].log)
    assert stats.duration == pytest.approx(180.0, abs=0.005) and stats.rate == 200.0
    for key, paper in PAPER_STATS.items():
        assert getattr(stats, key) == pytest.approx(paper, rel=0.05), key


@pytest.mark.slow
@pytest.mark.parametrize("seed", SEEDS)
def test_figures_are_met_by_construction(paper_motions, seed):
    """Tighter than the acceptance: what each step of the construction guarantees."""
    stats = cab_stats(paper_motions[seed].log)
    # Peaks: the last step is a scaling to them (rounding of one multiplication).
    for key in ("max_abs_omega_x", "max_abs_omega_y", "max_abs_a_x", "max_abs_a_y"):
        assert getattr(stats, key) == pytest.approx(PAPER_STATS[key], rel=1e-9), key
    # Ranges: the range control stops within RATIO_TOL of log(range / peak), and the
    # peak is exact.
    for key in ("roll_range_deg", "pitch_range_deg"):
        assert getattr(stats, key) == pytest.approx(PAPER_STATS[key], rel=1.5 * RATIO_TOL), key
    # Content: the periodogram puts exactly 95 % below 8 Hz; cab_stats' Welch estimate
    # (8 s Hann segments) spreads the band's edge over its 0.125 Hz bins and two of
    # the window's: measured within 0.16 %, bound 0.25 Hz (3 %).
    assert stats.content_hz == pytest.approx(8.0, abs=0.25)


def _power(x, fs):
    """Periodogram (one-sided, unnormalised) of the columns of x, and the frequencies."""
    spec = np.abs(np.fft.rfft(x, axis=0)) ** 2
    return np.fft.rfftfreq(x.shape[0], 1 / fs), spec.sum(axis=1)


@pytest.mark.slow
def test_the_rates_lie_in_the_band(paper_motions):
    log = paper_motions[0].log
    f, p = _power(log.omega[:, :2], log.fs)
    lo, hi = PAPER.band_hz
    # The shaped spectrum has nothing below f_lo and above the tail; what is there
    # comes from the 2 s fade-in and fade-out (a Tukey window: its sidelobes fall as
    # 1/f^3): measured 1e-6 to 6e-6 of the power (seeds 0-4), bound 1e-4.
    outside = (f < lo) | (f > hi * (1 + TAIL_WIDTH))
    assert p[outside].sum() < 1e-4 * p.sum()
    # 95 % (CONTENT_FRACTION) of the power below f_hi, up to what the fade moves
    # across f_hi: measured 0.9492-0.9502 (seeds 0-4), bound +-2e-3.
    assert p[f <= hi].sum() / p.sum() == pytest.approx(CONTENT_FRACTION, abs=2e-3)
    # No yaw in the specification.
    assert np.all(log.omega[:, 2] == 0)


def test_band_psd_holds_the_content_fraction_for_any_tilt():
    # Property over seeded tilts and bands: the tail carries 5 % of the bins' power.
    rng = np.random.default_rng(16)
    f = np.fft.rfftfreq(36000, 1 / 200.0)
    for _ in range(20):
        lo = rng.uniform(0.1, 2.0)
        band = (lo, rng.uniform(lo + 1.0, 20.0))
        s = band_psd(f, band, rng.uniform(-2.0, 12.0))
        assert s[f <= band[1]].sum() / s.sum() == pytest.approx(CONTENT_FRACTION, rel=1e-12)
        assert np.all(s[(f < band[0]) | (f >= band[1] * (1 + TAIL_WIDTH))] == 0)


@pytest.mark.slow
def test_reproducible_from_the_seed(paper_motions):
    again = synthesize(PAPER, seed=1)
    a = paper_motions[1].log
    assert np.array_equal(a.omega, again.log.omega) and np.array_equal(a.acc, again.log.acc)
    assert not np.array_equal(a.omega, paper_motions[2].log.omega)
    assert a.source == "specification envelope paper, not a vehicle (seed 1, 180 s at 200 Hz)"


@pytest.mark.slow
def test_angles_are_the_integral_of_the_rates(paper_motions):
    m = paper_motions[3]
    w, fs = m.log.omega[:, :2], m.log.fs
    trapz = np.zeros_like(w)
    trapz[1:] = np.cumsum(0.5 * (w[1:] + w[:-1]), axis=0) / fs
    # The rate is the exact trapezoidal derivative of the faded angle: rounding of
    # FFTs and a cumulative sum over 36000 samples, measured 1e-15 rad; bound 1e-12.
    np.testing.assert_allclose(trapz, m.angles, rtol=0, atol=1e-12)
    # The record starts and ends at rest, so the statistics' zero-phase high-pass
    # (0.05 Hz) takes off only the angles' mean and slowest wander (the band starts
    # at 0.5 Hz): measured 3e-4 to 1.1e-3 of the range (seeds 0-4), bound 5e-3.
    hp = angles_from_rates(w, fs)
    assert np.abs(hp - m.angles).max() < 5e-3 * np.ptp(m.angles, axis=0).min()
    # The specific force carries the tilt of these angles (docs/cab-motion.md, the
    # log format): a_x = x'' - g theta, a_y = y'' + g phi, a_z = g.
    acc = m.log.acc
    np.testing.assert_allclose(acc[:, 0] + G * m.angles[:, 1], m.translational[:, 0], atol=1e-12)
    np.testing.assert_allclose(acc[:, 1] - G * m.angles[:, 0], m.translational[:, 1], atol=1e-12)
    assert np.all(acc[:, 2] == G)


def _random_spec(rng) -> MotionSpec:
    """A specification near the paper's, its figures drawn at random (seeded): the
    range/peak ratio each axis asks for is the paper's times 0.8-1.6 (inside what a
    band reaching 6-12 Hz carries), at 60 s."""
    lo = rng.uniform(0.3, 1.0)
    peak = rng.uniform(1.0, 5.0, 2)
    ratio = rng.uniform(0.8, 1.6, 2)
    return MotionSpec(
        name="random",
        band_hz=(lo, rng.uniform(6.0, 12.0)),
        peak_omega_x_rad_s=peak[0],
        peak_omega_y_rad_s=peak[1],
        roll_range_deg=12.6 / 4.5 * peak[0] * ratio[0],
        pitch_range_deg=10.6 / 3.0 * peak[1] * ratio[1],
        peak_a_x_m_s2=rng.uniform(3.0, 8.0),
        peak_a_y_m_s2=rng.uniform(3.0, 8.0),
        duration_s=60.0,
        crest_factor=rng.uniform(3.0, 4.0),
    )


@pytest.mark.slow
def test_range_control_holds_for_other_specifications():
    """Seeded random specifications at another rate: every figure met as the
    construction says."""
    rng = np.random.default_rng(2016)
    for _ in range(3):
        spec = _random_spec(rng)
        stats = cab_stats(synthesize(spec, fs=250.0, seed=int(rng.integers(100))).log)
        for key, target in spec.targets().items():
            # Peaks exact, ranges within the range control's tolerance, content within
            # a Welch bin and the window's spread (as above) of the band's top.
            tol = {"content_hz": 0.25 / 6.0}.get(key, 1.5 * RATIO_TOL)
            assert getattr(stats, key) == pytest.approx(target, rel=tol), (key, spec)


def test_a_range_the_band_cannot_carry_is_refused():
    # 1 deg of roll with a peak rate of 4.5 rad/s: a ratio no tilt of a 0.5-8 Hz band
    # reaches (the steepest puts all the power near 8 Hz: 4.5 / (2 pi 8) rad, 10 deg
    # of range at least); and 29 deg with a peak rate of 0.2 rad/s the other way.
    small = MotionSpec(**(PAPER.__dict__ | {"roll_range_deg": 1.0, "duration_s": 20.0}))
    with pytest.raises(InputError, match=r"roll_range_deg = 1 deg is too small a range"):
        synthesize(small)
    large = MotionSpec(
        **(
            PAPER.__dict__
            | {"pitch_range_deg": 29.0, "peak_omega_y_rad_s": 0.2, "duration_s": 20.0}
        )
    )
    with pytest.raises(InputError, match=r"pitch_range_deg = 29 deg is too large a range"):
        synthesize(large)


def test_a_peak_acceleration_below_the_tilt_term_is_refused():
    # 12.6 deg of roll puts g x 0.11 rad = 1.08 m/s^2 into a_y by itself.
    low = MotionSpec(**(PAPER.__dict__ | {"peak_a_y_m_s2": 0.5, "duration_s": 20.0}))
    with pytest.raises(InputError, match=r"peak_a_y_m_s2 = 0.5 is not above g times the peak"):
        synthesize(low)


@pytest.mark.slow
def test_generate_spec_writes_the_log(tmp_path, capsys):
    out = tmp_path / "spec.csv"
    argv = ["generate", "--spec", "paper", "--duration-s", 60, "--seed", 3, "-o", out]
    code, stdout, err = run(argv, capsys)
    assert code == 0, err
    ref = synthesize(PAPER, seed=3, duration=60.0).log
    back = read_log(out)
    # Shortest round-trip floats: the same bits.
    assert np.array_equal(back.omega, ref.omega) and np.array_equal(back.acc, ref.acc)
    assert "specification envelope paper, not a vehicle (seed 3, 60 s at 200 Hz)" in stdout
    assert "roll range" in stdout and "(specification 12.6, " in stdout
    code, stdout, err = run([*argv, "--force", "--json"], capsys)
    summary = json.loads(stdout)
    assert code == 0 and summary["spec"] == "paper" and summary["samples"] == 12000
    rows = {r["key"]: r for r in summary["figures"]}
    assert rows["max_abs_omega_x"]["log"] == pytest.approx(4.5, rel=1e-9)


def test_generate_spec_from_a_file(tmp_path, capsys):
    spec_file = tmp_path / "gentle.toml"
    spec_file.write_text(
        "band_hz = [0.5, 5.0]\npeak_omega_x_rad_s = 1.0\npeak_omega_y_rad_s = 0.8\n"
        "roll_range_deg = 6.0\npitch_range_deg = 5.0\npeak_a_x_m_s2 = 3.0\n"
        "peak_a_y_m_s2 = 3.0\nduration_s = 30.0\n"
    )
    out = tmp_path / "gentle.csv"
    code, stdout, err = run(["generate", "--spec", spec_file, "--rate-hz", 100, "-o", out], capsys)
    assert code == 0, err
    log = read_log(out)
    # The file's stem names it; its duration is the file's; its figures are met.
    assert "specification envelope gentle, not a vehicle (seed 2014, 30 s at 100 Hz)" in stdout
    assert log.n == 3000
    assert cab_stats(log).roll_range_deg == pytest.approx(6.0, rel=1.5 * RATIO_TOL)


_GOOD = {
    "band_hz": "[0.5, 8.0]",
    "peak_omega_x_rad_s": "4.5",
    "peak_omega_y_rad_s": "3.0",
    "roll_range_deg": "12.6",
    "pitch_range_deg": "10.6",
    "peak_a_x_m_s2": "4.5",
    "peak_a_y_m_s2": "4.5",
}


@pytest.mark.slow
@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"roll_rang_deg": "3"}, "spec.toml: unknown key 'roll_rang_deg'; a specification has"),
        ({"peak_a_y_m_s2": None}, "spec.toml: missing key 'peak_a_y_m_s2'"),
        ({"band_hz": "[8.0, 0.5]"}, "spec.toml: band_hz = [8.0, 0.5]: give [f_lo, f_hi]"),
        ({"band_hz": "8.0"}, "spec.toml: band_hz = 8.0: give [f_lo, f_hi]"),
        ({"roll_range_deg": "-1"}, "spec.toml: roll_range_deg = -1: give a number > 0"),
        ({"pitch_range_deg": "40"}, "spec.toml: pitch_range_deg = 40: give at most 30 deg"),
        ({"peak_omega_x_rad_s": '"fast"'}, "spec.toml: peak_omega_x_rad_s = 'fast': give a"),
        ({"crest_factor": "9"}, "spec.toml: crest_factor = 9: give a number from 2 to 6"),
        ({"duration_s": "nan"}, "spec.toml: duration_s = nan: give a number > 0"),
        ({"name": '""'}, "spec.toml: name = '': give a non-empty text"),
        ({"band_hz": "[0.5, 8.0"}, "spec.toml: not valid TOML"),
    ],
)
def test_bad_specification_files(tmp_path, capsys, monkeypatch, change, message):
    monkeypatch.chdir(tmp_path)
    keys = _GOOD | change
    (tmp_path / "spec.toml").write_text(
        "".join(f"{k} = {v}\n" for k, v in keys.items() if v is not None)
    )
    code, stdout, err = run(["generate", "--spec", "spec.toml", "-o", "out.csv"], capsys)
    assert code == 2 and stdout == "" and err.count("\n") == 1 and "Traceback" not in err
    assert message in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["spec.toml"]  # nothing written


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--spec", "papre"], "--spec papre: no such file, and not a built-in specification"),
        (["--spec", "paper", "--speed-m-s", "3"], "--speed-m-s and --spec: a specification"),
        (["--spec", "paper", "--terrain-class", "C"], "--terrain-class and --spec"),
        (["--spec", "paper", "--rate-hz", "21"], "--rate-hz 21: the specification's band"),
        (["--spec", "paper", "--duration-s", "3"], "--duration-s 3: a record of the band 0.5-8 Hz"),
        (
            ["--spec", "paper", "--duration-s", "3600", "--rate-hz", "2000"],
            "--duration-s x --rate-hz: 7.2e+06 samples; the synthesis holds the record in memory",
        ),
        (["--spec", "."], ".: cannot be read"),
    ],
)
def test_bad_spec_options(tmp_path, capsys, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)
    code, stdout, err = run(["generate", *argv, "-o", "out.csv"], capsys)
    assert code == 2 and stdout == "" and err.count("\n") == 1 and "Traceback" not in err
    assert message in err
    assert list(tmp_path.iterdir()) == []
