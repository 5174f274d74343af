"""The placeable features of a site (bump, pothole, kerb, ramp): their table and shapes.

A site's features are rows of a float64 table, shape (k, :data:`FEATURE_WIDTH`), SI
units (lengths [m], angles [rad]); column 0 is the kind's code (its index in
:data:`FEATURE_KINDS`), columns 1-3 the reference point x, y [m] and the direction
angle [rad] (0 = along +x, counter-clockwise positive; unused by a pothole), the rest
per kind as :data:`FEATURE_COLUMNS` lists them. Local coordinates of a point relative
to a feature are

    u = (x - x_f) cos a + (y - y_f) sin a    (along the direction),
    v = -(x - x_f) sin a + (y - y_f) cos a   (to its left).

The shapes (docs/site.md, with a figure of each), all added to the ground and to each
other, everywhere (also outside the terrain grid):

* bump: ``height * rc(u, length) * rc(v, width)``, rc(s, L) = (1 + cos(2 pi s / L)) / 2
  for |s| < L/2, else 0 (a raised cosine: C1, zero slope at its edge);
* pothole: ``-depth * rc(r, diameter)``, r the distance from its centre;
* kerb: ``height * step(v, transition) * step(length/2 - |u|, transition)``, step(s, T)
  = (1 + sin(pi s / T)) / 2 for |s| < T/2, 0 below, 1 above: the ground left of the line
  is higher, its ends taper over the same transition;
* ramp: a profile p(u) of straight pieces, the slope rise/length up from the foot, a
  plateau top_m long, then down over down_m (0: it stays up), each kink rounded by
  ``ramp(s, blend)`` (the integral of a cosine step of the slope over ``blend`` centred
  on the kink), times ``step(width/2 - |v|, blend)`` across. Away from the blends the
  slope is exactly rise/length (and -rise/down).

:func:`feature_heights` is the NumPy reference; the compiled kernel
(:mod:`loadersim.site._site_kernel`) computes the same numbers.
"""

from __future__ import annotations

import math
import re

import numpy as np

from ..errors import InputError

__all__ = [
    "FEATURE_COLUMNS",
    "FEATURE_KEYS",
    "FEATURE_KINDS",
    "FEATURE_WIDTH",
    "cosine_step",
    "dict_from_feature",
    "feature_heights",
    "feature_row",
    "raised_cosine",
    "smooth_ramp",
]

#: The kinds of feature; a row's column 0 is the kind's index here.
FEATURE_KINDS = ("bump", "pothole", "kerb", "ramp")

#: Columns of the feature table.
FEATURE_WIDTH = 10

#: Each kind's keys in its TOML table, in the order of the table's columns: ``key``
#: (required), ``key=D`` (optional, default D), then ``>0`` (the value must be > 0) or
#: ``>=0``. The keys after x_m, y_m and angle_deg fill columns 4, 5, ... in this order.
_KEY_SPECS = {
    "bump": "x_m y_m angle_deg=0 length_m>0 width_m>0 height_m>0",
    "pothole": "x_m y_m diameter_m>0 depth_m>0",
    "kerb": "x_m y_m angle_deg=0 length_m>0 height_m>0 transition_m=0.03>0",
    "ramp": "x_m y_m angle_deg=0 length_m>0 rise_m>0 width_m>0 top_m=0>=0 down_m=0>=0 "
    "blend_m=0.5>0",
}


def _parse_keys(spec: str) -> tuple[tuple[str, float | None, float | None, bool], ...]:
    keys = []
    for word in spec.split():
        m = re.fullmatch(r"([a-z_]+)(?:=([0-9.]+))?(>=0|>0)?", word)
        name, default, bound = m.groups()
        keys.append(
            (
                name,
                None if default is None else float(default),
                0.0 if bound else None,
                bound == ">0",
            )
        )
    return tuple(keys)


#: The keys of each kind: (key, default (None: required), smallest value taken (None:
#: any finite number), whether that bound itself is refused).
FEATURE_KEYS = {kind: _parse_keys(spec) for kind, spec in _KEY_SPECS.items()}

#: The keys that place a feature (columns 1-3).
_PLACE = ("x_m", "y_m", "angle_deg")
#: What columns 1.. of a row hold, per kind (SI: [m], angle [rad]).
FEATURE_COLUMNS: dict[str, tuple[str, ...]] = {
    kind: ("x", "y", "angle", *(k.removesuffix("_m") for k, *_ in keys if k not in _PLACE))
    for kind, keys in FEATURE_KEYS.items()
}

#: Pairs (shorter, longer) each kind needs, with what to say.
_ORDER = {
    "kerb": (("transition_m", "length_m", "a transition shorter than the kerb"),),
    "ramp": (
        ("blend_m", "length_m", "a blend shorter than the ramp's length_m"),
        ("blend_m", "width_m", "a blend narrower than the ramp's width_m"),
        ("blend_m", "down_m", "a blend shorter than down_m (or down_m = 0)"),
    ),
}


def _value(table: dict, key: str, default, low, strict: bool, where: str) -> float:
    if key not in table:
        if default is None:
            raise InputError(f"{where}: missing key {key}")
        return float(default)
    v = table[key]
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise InputError(f"{where}: {key} = {v!r}: give a finite number")
    if low is not None and (v <= low if strict else v < low):
        noun = key.removesuffix("_m").replace("_", " ")
        rel = ">" if strict else ">="
        raise InputError(f"{where}: {key} = {v!r}: give a {noun} {rel} {low:g} m")
    return float(v)


def feature_row(kind: str, table: dict, where: str = "") -> np.ndarray:
    """The table row, shape (FEATURE_WIDTH,), of one feature given in file units.

    Parameters
    ----------
    kind : str
        One of :data:`FEATURE_KINDS`.
    table : dict
        Its keys as in the site file (:data:`FEATURE_KEYS`: lengths [m], angle_deg [deg]).
    where : str
        The prefix of a message, e.g. ``"site.toml: [[bump]] 2"``.

    Raises
    ------
    InputError
        An unknown kind or key, a missing key, or a value out of range, in one line.
    """
    where = where or f"[[{kind}]]"
    if kind not in FEATURE_KEYS:
        raise InputError(f"{where}: unknown feature {kind!r}; give one of {FEATURE_KINDS}")
    if not isinstance(table, dict):
        raise InputError(f"{where}: must be a table of keys")
    spec = FEATURE_KEYS[kind]
    names = [k for k, *_ in spec]
    extra = [k for k in table if k not in names]
    if extra:
        raise InputError(f"{where}: unknown key {extra[0]!r}; a {kind} has {', '.join(names)}")
    vals = {k: _value(table, k, d, lo, st, where) for k, d, lo, st in spec}
    for short, long, what in _ORDER.get(kind, ()):
        if short == "blend_m" and long == "down_m" and vals["down_m"] == 0.0:
            continue
        if not vals[short] < vals[long]:
            raise InputError(
                f"{where}: {short} = {vals[short]:g} is not less than {long} = "
                f"{vals[long]:g}: give {what}"
            )
    row = np.zeros(FEATURE_WIDTH)
    row[0] = FEATURE_KINDS.index(kind)
    row[1], row[2] = vals["x_m"], vals["y_m"]
    row[3] = math.radians(vals.get("angle_deg", 0.0))
    rest = [vals[k] for k in names if k not in _PLACE]
    row[4 : 4 + len(rest)] = rest
    return row


def dict_from_feature(row) -> tuple[str, dict]:
    """(kind, table in file units) of a table row: the inverse of :func:`feature_row`."""
    row = np.asarray(row, dtype=float)
    kind = FEATURE_KINDS[int(row[0])]
    names = [k for k, *_ in FEATURE_KEYS[kind]]
    table = {"x_m": float(row[1]), "y_m": float(row[2])}
    if "angle_deg" in names:
        table["angle_deg"] = math.degrees(float(row[3]))
    rest = [k for k in names if k not in _PLACE]
    table.update({k: float(row[4 + i]) for i, k in enumerate(rest)})
    return kind, table


def raised_cosine(s, length):
    """rc(s, L) = (1 + cos(2 pi s / L)) / 2 for |s| < L/2, else 0 [-]; broadcasting."""
    s = np.asarray(s, dtype=float)
    return np.where(np.abs(s) < 0.5 * length, 0.5 * (1.0 + np.cos(2.0 * np.pi * s / length)), 0.0)


def cosine_step(s, width):
    """step(s, T): 0 for s <= -T/2, 1 for s >= T/2, (1 + sin(pi s / T)) / 2 between [-]."""
    t = np.clip(np.asarray(s, dtype=float) / width, -0.5, 0.5)
    return 0.5 * (1.0 + np.sin(np.pi * t))


def smooth_ramp(s, blend):
    """max(s, 0) with its kink rounded over ``blend`` [m]: the integral of cosine_step.

    ramp(s, b) = 0 for s <= -b/2, s for s >= b/2, and b (t - sin(pi t) / pi) / 2 with
    t = s/b + 1/2 between; its slope rises from 0 to 1 as a cosine step (C1).
    """
    s = np.asarray(s, dtype=float)
    t = np.clip(s / blend + 0.5, 0.0, 1.0)
    inner = 0.5 * blend * (t - np.sin(np.pi * t) / np.pi)
    return np.where(s >= 0.5 * blend, s, np.where(s <= -0.5 * blend, 0.0, inner))


def _ramp_profile(f, u, v):
    length, rise, width, top, down, blend = f[4:10]
    p = rise / length * (smooth_ramp(u, blend) - smooth_ramp(u - length, blend))
    if down > 0.0:
        u_top = u - length - top
        p = p - rise / down * (smooth_ramp(u_top, blend) - smooth_ramp(u_top - down, blend))
    return p * cosine_step(0.5 * width - np.abs(v), blend)


def _one(f, x, y):
    """The height [m] of the feature row ``f`` at the points (x, y)."""
    kind = int(f[0])
    ex, ey = x - f[1], y - f[2]
    if kind == 1:  # pothole
        return -f[5] * raised_cosine(np.hypot(ex, ey), f[4])
    ca, sa = math.cos(f[3]), math.sin(f[3])
    u = ca * ex + sa * ey
    v = ca * ey - sa * ex
    if kind == 0:  # bump
        return f[6] * raised_cosine(u, f[4]) * raised_cosine(v, f[5])
    if kind == 2:  # kerb
        return f[5] * cosine_step(v, f[6]) * cosine_step(0.5 * f[4] - np.abs(u), f[6])
    return _ramp_profile(f, u, v)


def feature_heights(features, x, y) -> np.ndarray:
    """Sum of the features' heights at the points (x, y) [m] (the NumPy reference).

    Parameters
    ----------
    features : array-like, shape (k, FEATURE_WIDTH)
        The feature table (module docstring); k may be 0.
    x, y : array-like [m]
        Points, broadcast against each other.

    Returns
    -------
    ndarray, the broadcast shape of x and y [m]
    """
    x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    h = np.zeros(x.shape)
    for f in np.asarray(features, dtype=float).reshape(-1, FEATURE_WIDTH):
        h = h + _one(f, x, y)
    return h
