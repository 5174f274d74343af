"""The site's height at a point, compiled (Numba), for the vehicle model's step.

Kept apart so that ``import loadersim`` does not import Numba. The same numbers as the
NumPy reference :meth:`loadersim.site.site.Site.height` (``tests/site/test_site.py``): the
grid bilinear between nodes and clamped to its edge outside, plus every feature
(:mod:`loadersim.site.site_features`, whose docstring gives the table's columns).
No allocation; a coordinate that is not finite gives NaN.
"""

from __future__ import annotations

import math

import numba

_inline = numba.njit(cache=True, nogil=True, inline="always")


@_inline
def _raised(s, length):  # pragma: no cover
    """(1 + cos(2 pi s / L)) / 2 for |s| < L/2, else 0."""
    if abs(s) < 0.5 * length:
        return 0.5 * (1.0 + math.cos(2.0 * math.pi * s / length))
    return 0.0


@_inline
def _step(s, width):  # pragma: no cover
    """0 below -T/2, 1 above T/2, (1 + sin(pi s / T)) / 2 between."""
    t = min(max(s / width, -0.5), 0.5)
    return 0.5 * (1.0 + math.sin(math.pi * t))


@_inline
def _ramp(s, blend):  # pragma: no cover
    """max(s, 0) with its kink rounded over ``blend``."""
    if s >= 0.5 * blend:
        return s
    if s <= -0.5 * blend:
        return 0.0
    t = min(max(s / blend + 0.5, 0.0), 1.0)
    return 0.5 * blend * (t - math.sin(math.pi * t) / math.pi)


@_inline
def _grid(heights, geometry, x, y):  # pragma: no cover
    """Bilinear height of the grid at (x, y), the coordinates clamped to the grid."""
    nx, ny = heights.shape
    u = min(max((x - geometry[0]) / geometry[2], 0.0), nx - 1.0)
    v = min(max((y - geometry[1]) / geometry[3], 0.0), ny - 1.0)
    i = min(int(u), nx - 2)
    j = min(int(v), ny - 2)
    fu = u - i
    fv = v - j
    low = (1.0 - fv) * heights[i, j] + fv * heights[i, j + 1]
    high = (1.0 - fv) * heights[i + 1, j] + fv * heights[i + 1, j + 1]
    return (1.0 - fu) * low + fu * high


@_inline
def _feature(f, x, y):  # pragma: no cover
    """Height of the feature row ``f`` at (x, y)."""
    kind = int(f[0])
    ex = x - f[1]
    ey = y - f[2]
    if kind == 1:  # pothole
        return -f[5] * _raised(math.hypot(ex, ey), f[4])
    ca = math.cos(f[3])
    sa = math.sin(f[3])
    u = ca * ex + sa * ey
    v = ca * ey - sa * ex
    if kind == 0:  # bump
        return f[6] * _raised(u, f[4]) * _raised(v, f[5])
    if kind == 2:  # kerb
        return f[5] * _step(v, f[6]) * _step(0.5 * f[4] - abs(u), f[6])
    length, rise, width, top, down, blend = f[4], f[5], f[6], f[7], f[8], f[9]
    p = rise / length * (_ramp(u, blend) - _ramp(u - length, blend))
    if down > 0.0:
        u_top = u - length - top
        p = p - rise / down * (_ramp(u_top, blend) - _ramp(u_top - down, blend))
    return p * _step(0.5 * width - abs(v), blend)


@_inline
def site_height(heights, geometry, features, x, y):  # pragma: no cover
    """Height [m] of the site at (x, y) [m]: the grid plus every feature.

    ``heights`` (nx, ny) [m], ``geometry`` [x0, y0, dx, dy] (:attr:`Site.geometry`),
    ``features`` (k, FEATURE_WIDTH) (:attr:`Site.features`).
    """
    if not (math.isfinite(x) and math.isfinite(y)):
        return math.nan
    h = _grid(heights, geometry, x, y)
    for r in range(features.shape[0]):
        h += _feature(features[r], x, y)
    return h
