"""ISO 8608 tracks: spectrum, coherence, class scaling, streaming, errors."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import coherence, welch

from loadersim.errors import InputError
from loadersim.motion.terrain import (
    ROAD_CLASSES,
    TrackGenerator,
    coherence_iso8608_tracks,
    gd_n0,
    psd_iso8608,
)

DS = 0.05  # [m] distance step of these tests


def test_class_table_is_iso8608():
    # ISO 8608:2016 Table 1 geometric means: A 16e-6 m^3, each class 4 times the last.
    assert gd_n0("A") == pytest.approx(16e-6)
    assert gd_n0("e") == pytest.approx(4096e-6)
    assert gd_n0("H") == pytest.approx(262144e-6)
    assert list(ROAD_CLASSES) == list("ABCDEFGH")


def test_psd_formula():
    # Gd(n) = Gd(n0) (n/n0)^-2: at n0 it is Gd(n0), a decade up 100 times less (analytic).
    assert psd_iso8608(0.1, "C") == pytest.approx(256e-6)
    assert psd_iso8608(1.0, "C") == pytest.approx(2.56e-6)


def test_profile_spectrum_matches_iso8608():
    gen = TrackGenerator("D", DS, 2.2, seed=3)
    z = gen.next(400_000)  # 20 km
    f, p = welch(z, fs=1 / DS, nperseg=8192, axis=1)
    band = (f >= 0.05) & (f <= 2.0)
    ratio = p[:, band] / psd_iso8608(f[band], "D")
    # Band-averaged over ~320 bins x 97 segments: the estimate's scatter is ~1 %; the
    # first-order random walk differs from n^-2 by < 4 % at n >= 5 n_cut = 0.05.
    # 10 % covers both.
    np.testing.assert_allclose(ratio.mean(axis=1), 1.0, rtol=0.10)


def test_track_coherence_follows_the_model():
    track, beta = 2.2, 0.25
    gen = TrackGenerator("D", DS, track, seed=5, beta=beta)
    z = gen.next(400_000)
    f, c = coherence(z[0], z[1], fs=1 / DS, nperseg=4096)
    for n in (0.05, 0.1, 0.2, 0.5):
        k = int(np.argmin(abs(f - n)))
        # Estimated squared coherence of 195 averaged segments scatters by ~0.05.
        assert c[k] == pytest.approx(coherence_iso8608_tracks(n, track, beta), abs=0.08)


def test_classes_scale_by_two_in_amplitude():
    # Same seed, class one step rougher: Gd four times, profile exactly twice (linear).
    a = TrackGenerator("C", DS, 2.2, seed=1).next(5000)
    b = TrackGenerator("D", DS, 2.2, seed=1).next(5000)
    np.testing.assert_allclose(b, 2 * a, rtol=1e-12, atol=1e-15)  # rounding only


def test_streaming_is_chunk_independent_to_the_bit():
    g1 = TrackGenerator("E", DS, 2.2, seed=9)
    g2 = TrackGenerator("E", DS, 2.2, seed=9)
    whole = g1.next(10_000)
    parts = np.concatenate([g2.next(3333), g2.next(1), g2.next(6666)], axis=1)
    assert np.array_equal(whole, parts)


def test_seeded_reproducible_and_seed_matters():
    a = TrackGenerator("E", DS, 2.2, seed=1).next(100)
    b = TrackGenerator("E", DS, 2.2, seed=1).next(100)
    c = TrackGenerator("E", DS, 2.2, seed=2).next(100)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"road_class": "Z"}, "terrain class must be one of"),
        ({"ds": 0.0}, "ds must be > 0"),
        ({"track": -1.0}, "track must be > 0"),
    ],
)
def test_bad_arguments(kwargs, match):
    args = {"road_class": "C", "ds": DS, "track": 2.2} | kwargs
    with pytest.raises(InputError, match=match):
        TrackGenerator(**args)
