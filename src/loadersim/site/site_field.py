"""A 2D ISO 8608 height field with the ride generator's left/right coherence.

Spectral synthesis on the periodic grid of nx x ny nodes, spacing dx, dy [m]: white
Gaussian noise (seeded) is Fourier transformed, shaped by the square root of the
spectrum and transformed back. The spectrum, one-sided in the wavenumber n along x
[cycles/m] and two-sided in the lateral wavenumber m [cycles/m], is

    S(n, m) = Gd(n) L(m; c(n)),    L(m; c) ~ c / (pi (m^2 + c^2)),

with Gd the ISO 8608 PSD (:func:`loadersim.motion.terrain.psd_iso8608`), flat below
n_cut = 0.01 cycles/m as in :class:`~loadersim.motion.terrain.TrackGenerator`, and L
a Lorentzian of half-width

    c(n) = ln(1 + (n track / beta)^2) / (4 pi track),

folded onto the discrete m bins (the sum of its aliases m + p / dy, in closed form,
as sampling a continuous field at dy folds it) and normalised to sum 1 over them. So
every row along x has the ISO PSD Gd(n), and the coherence of two rows dy apart is
the Fourier transform of L, exp(-2 pi c |dy|), whose square at dy = track is
1 / (1 + (n track / beta)^2): the ride generator's coherence of its two tracks
(:func:`~loadersim.motion.terrain.coherence_iso8608_tracks`), the same calibration.
(Cutting the Lorentzian off at the lateral Nyquist wavenumber 1 / (2 dy) instead of
folding it would make rows more coherent: by 0.02 in squared coherence at 0.1
cycles/m for dy = 0.55 m.)

On the periodic grid of width W = ny dy the coherence of rows k dy apart is exactly
cosh(2 pi c (W/2 - k dy)) / cosh(pi c W) (the Lorentzian's periodic images), which is
exp(-2 pi c k dy) to a factor of at most 1 + exp(-2 pi c (W - 2 k dy)): for a 40 m
wide site and 2.2 m within 1 % above n = 0.1 cycles/m; longer waves are a little more
coherent than the model. The mean (n = 0) is removed from every row.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..motion.terrain import gd_n0, psd_iso8608

__all__ = ["N_CUT", "iso8608_field"]

#: Below this wavenumber [cycles/m] the field's spectrum is flat (TrackGenerator's n_cut).
N_CUT = 0.01


def _positive(value, name: str) -> float:
    v = float(value)
    if not (np.isfinite(v) and v > 0):
        raise InputError(f"{name} must be > 0 m, got {value!r}")
    return v


def iso8608_field(
    road_class: str, nx: int, ny: int, dx: float, dy: float,
    *, track: float = 2.2, beta: float = 0.25, seed: int = 0,
) -> np.ndarray:  # fmt: skip
    """A seeded ISO 8608 height field, shape (nx, ny) [m] (module docstring).

    Node (i, j) lies at (i dx, j dy) from the grid's origin. The field is periodic
    with the periods nx dx and ny dy (one spacing beyond the last node).

    Parameters
    ----------
    road_class : str
        ISO 8608 class letter A-H.
    nx, ny : int
        Nodes along x and y, each >= 2.
    dx, dy : float [m]
        Spacing of the nodes along x and y.
    track : float [m]
        Distance at which the squared coherence is the ride generator's (2.2 m, the
        reference machine's track).
    beta : float [-]
        Coherence parameter of :func:`~loadersim.motion.terrain.coherence_iso8608_tracks`.
    seed : int
        Seed of the noise (the same seed gives the same field).

    Returns
    -------
    ndarray, shape (nx, ny), float64, C-contiguous [m]
        Each row (fixed j) has zero mean.
    """
    gd_n0(road_class)  # the class is checked here, with its message
    nx, ny = int(nx), int(ny)
    if nx < 2 or ny < 2:
        raise InputError(f"a field needs at least 2 x 2 nodes, got {nx} x {ny}")
    dx, dy = _positive(dx, "dx"), _positive(dy, "dy")
    track = _positive(track, "track")
    if not (np.isfinite(beta) and beta > 0):
        raise InputError(f"beta must be > 0, got {beta!r}")
    n = np.fft.rfftfreq(nx, dx)  # [cycles/m], (nx // 2 + 1,)
    m = np.fft.fftfreq(ny, dy)  # [cycles/m], (ny,)
    gd = psd_iso8608(np.maximum(n, N_CUT), road_class)
    c = np.log1p((n * track / beta) ** 2) / (4.0 * np.pi * track)
    c[0] = 1.0  # n = 0 (the mean) is removed below; any width avoids 0 / 0
    # The Lorentzian folded onto the m bins (sum over m + p / dy, closed form),
    # sinh(2a) / (cosh(2a) - cos(2 pi m dy)), a = pi c dy, written without cancellation.
    a = np.pi * c[:, None] * dy
    lor = np.sinh(2.0 * a) / (2.0 * np.sinh(a) ** 2 + 2.0 * np.sin(np.pi * m[None, :] * dy) ** 2)
    lor /= lor.sum(axis=1, keepdims=True)
    # E|DFT of a row at n_k|^2 = (nx / ny) sum_m amp^2, and its one-sided periodogram
    # (2 dx / nx) |DFT|^2 is then Gd(n_k) when amp^2 = Gd L ny / (2 dx).
    amp = np.sqrt(gd[:, None] * lor * (ny / (2.0 * dx)))
    amp[0] = 0.0
    noise = np.random.default_rng(seed).standard_normal((nx, ny))
    spec = np.fft.rfftn(noise, axes=(1, 0))
    del noise
    spec *= amp
    return np.ascontiguousarray(np.fft.irfftn(spec, s=(ny, nx), axes=(1, 0)))
