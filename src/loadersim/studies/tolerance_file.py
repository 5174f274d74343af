"""The tolerance specification of an as-built mechanism and its TOML file (``format = 1``).

A specification gives, for each joint centre ``A1 A2 A3 A4 B1 B2 B3 C4`` and each base
axis x, y, z, the largest deviation of the centre from the design's [mm], and for each
hinge axis ``A2``, ``A3`` the largest turn of the axis about y_r and about z_r [deg]
(:meth:`loadersim.mechanism.assembly.Assembly.with_deviations`), each with its
distribution:

* ``"normal"``: the deviation is 3 sigma (a zero-mean normal of sigma = deviation / 3);
* ``"uniform"``: uniform on [-deviation, +deviation].

The file (docs/tolerance.md; :func:`example_text` writes a commented one)::

    format = 1
    distribution = "uniform"      # every deviation not given its own

    [points.A1]
    x_mm = 0.5
    y_mm = 0.5
    z_mm = 0.5
    distribution = "normal"       # optional: A1's three
    z_distribution = "uniform"    # optional: one coordinate

    [axes.A2]
    y_deg = 0.1                   # about y_r
    z_deg = 0.1                   # about z_r

What is not given is exact (deviation 0). Every refusal is one line starting with the
file as the user typed it and naming the key, e.g. ``tol.toml: points.A1.x_mm = -1:
give a deviation >= 0 [mm]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._core._toml import read_toml
from ..errors import InputError

__all__ = [
    "ANGLES",
    "COORDS",
    "DISTRIBUTIONS",
    "HINGES",
    "JOINTS",
    "MAX_AXIS_DEG",
    "MAX_POINT_MM",
    "Tolerance",
    "ToleranceSpec",
    "example_text",
    "load_tolerances",
    "tolerances_from_dict",
]

#: The toleranced joint centres and hinge axes, in the order of the dimensions.
JOINTS = ("A1", "A2", "A3", "A4", "B1", "B2", "B3", "C4")
COORDS = ("x", "y", "z")
HINGES = ("A2", "A3")
#: The directions a hinge axis is turned about: y_r, z_r.
ANGLES = ("y", "z")
DISTRIBUTIONS = ("normal", "uniform")
#: Largest deviation taken: an assembly error of a centre [mm] and of an axis [deg];
#: beyond these it is another design, not a tolerance.
MAX_POINT_MM = 20.0
MAX_AXIS_DEG = 5.0
FORMAT = 1


@dataclass(frozen=True)
class Tolerance:
    """One toleranced dimension.

    Attributes
    ----------
    name : str
        ``"A1.x"`` (a centre's coordinate) or ``"A2.rot_y"`` (a hinge axis' turn about y_r).
    kind : {"point", "axis"}
    joint : str
    component : int
        0-2 (x, y, z) of a point; 0-1 (about y_r, about z_r) of an axis.
    deviation : float [m] or [rad]
        The largest deviation (3 sigma of "normal", the bound of "uniform"), >= 0.
    distribution : {"normal", "uniform"}
    """

    name: str
    kind: str
    joint: str
    component: int
    deviation: float
    distribution: str

    @property
    def unit(self) -> str:
        """The SI unit of the deviation: "m" or "rad"."""
        return "m" if self.kind == "point" else "rad"


def _dimensions():
    """(name, kind, joint, component, file key) of every dimension, in order."""
    out = [(f"{j}.{c}", "point", j, i, f"{c}_mm") for j in JOINTS for i, c in enumerate(COORDS)]
    out += [
        (f"{j}.rot_{a}", "axis", j, i, f"{a}_deg") for j in HINGES for i, a in enumerate(ANGLES)
    ]
    return out


@dataclass(frozen=True)
class ToleranceSpec:
    """Tolerances of every joint centre and hinge axis (:data:`JOINTS`, :data:`HINGES`).

    Attributes
    ----------
    tolerances : tuple of Tolerance
        All 28 dimensions (8 centres x 3, 2 axes x 2) in a fixed order, exact ones with
        deviation 0.
    distribution : str
        The default distribution (the file's ``distribution``).
    name : str
        Where it came from (the file as given), for the study's summary.
    """

    tolerances: tuple[Tolerance, ...]
    distribution: str = "uniform"
    name: str = ""

    @classmethod
    def every(
        cls, point_m: float = 0.0, axis_rad: float = 0.0, distribution: str = "uniform"
    ) -> ToleranceSpec:
        """The same tolerance on every centre coordinate [m] and every axis angle [rad]."""
        return cls.from_values({}, distribution, point_m=point_m, axis_rad=axis_rad)

    @classmethod
    def from_values(
        cls, values: dict, distribution: str = "uniform", *, point_m=0.0, axis_rad=0.0, name=""
    ) -> ToleranceSpec:
        """A specification from ``{name: deviation [m] or [rad]}`` (names as
        :attr:`names`; others ``point_m`` or ``axis_rad``), all of ``distribution``."""
        if distribution not in DISTRIBUTIONS:
            raise InputError(f"distribution {distribution!r}: give one of {DISTRIBUTIONS}")
        known = [d[0] for d in _dimensions()]
        bad = sorted(set(values) - set(known))
        if bad:
            raise InputError(
                f"tolerance of unknown dimension {bad[0]!r}; give one of {' '.join(known)}"
            )
        tol = []
        for name_, kind, joint, i, _ in _dimensions():
            v = values.get(name_, point_m if kind == "point" else axis_rad)
            if not (_number(v) and v >= 0):
                raise InputError(f"tolerance {name_} = {v!r}: give a number >= 0 (SI)")
            tol.append(Tolerance(name_, kind, joint, i, float(v), distribution))
        return cls(tuple(tol), distribution, name)

    @property
    def names(self) -> tuple[str, ...]:
        """The dimensions' names, in order."""
        return tuple(t.name for t in self.tolerances)

    @property
    def deviations(self) -> np.ndarray:
        """The largest deviation of each dimension, shape (28,) [m] or [rad]."""
        return np.array([t.deviation for t in self.tolerances])

    @property
    def active(self) -> np.ndarray:
        """Which dimensions have a tolerance (deviation > 0), shape (28,) bool."""
        return self.deviations > 0

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        """One as-built deviation of every dimension, shape (28,) [m] or [rad].

        Both a standard normal and a uniform on [-1, 1] are drawn for every dimension
        (in this order, whatever the distributions), so a sample's numbers depend on
        ``rng`` alone; an exact dimension is 0.
        """
        n = len(self.tolerances)
        z = rng.standard_normal(n)
        u = rng.uniform(-1.0, 1.0, n)
        normal = np.array([t.distribution == "normal" for t in self.tolerances])
        return self.deviations * np.where(normal, z / 3.0, u)

    def deviation_maps(self, x) -> tuple[dict, dict]:
        """``points`` {joint: (3,) [m]} and ``axes`` {hinge: (2,) [rad]} of a sample ``x``
        (28,), for :meth:`Assembly.with_deviations`; joints without a deviation left out
        (so a zero sample is the nominal assembly, bit for bit)."""
        x = np.asarray(x, dtype=float)
        points: dict = {}
        axes: dict = {}
        for t, v in zip(self.tolerances, x, strict=True):
            if v == 0.0:
                continue
            into, size = (points, 3) if t.kind == "point" else (axes, 2)
            into.setdefault(t.joint, np.zeros(size))[t.component] = v
        return points, axes

    def to_dict(self) -> dict:
        """The file's dictionary form (mm and deg; exact dimensions left out)."""
        out: dict = {"format": FORMAT, "distribution": self.distribution}
        scale = {"point": 1e3, "axis": math.degrees(1.0)}
        for t, (*_, key) in zip(self.tolerances, _dimensions(), strict=True):
            if t.deviation == 0.0:
                continue
            table = out.setdefault("points" if t.kind == "point" else "axes", {})
            entry = table.setdefault(t.joint, {})
            entry[key] = t.deviation * scale[t.kind]
            if t.distribution != self.distribution:
                entry[f"{key.split('_')[0]}_distribution"] = t.distribution
        return out

    def to_toml(self) -> str:
        """The specification as a TOML file that :func:`load_tolerances` reads back."""
        d = self.to_dict()
        lines = [f"format = {d['format']}", f'distribution = "{d["distribution"]}"']
        for section in ("points", "axes"):
            for joint, entry in d.get(section, {}).items():
                lines += ["", f"[{section}.{joint}]"]
                for k, v in entry.items():
                    lines.append(f'{k} = "{v}"' if isinstance(v, str) else f"{k} = {v!r}")
        return "\n".join(lines) + "\n"


def _number(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _distribution(v, where: str, key: str) -> str:
    if v not in DISTRIBUTIONS:
        raise InputError(f"{where}: {key} = {v!r}: give \"normal\" (the deviation is 3 sigma) "
                         "or \"uniform\" (+- the deviation)")  # fmt: skip
    return v


def _section(d: dict, section: str, joints, keys, limit: float, unit: str, where: str):
    """{(joint, key): (value in the file's unit, distribution or None)} of one section."""
    table = d.get(section, {})
    if not isinstance(table, dict):
        raise InputError(f"{where}: {section} must be a table ([{section}.{joints[0]}])")
    out = {}
    for joint, entry in table.items():
        if joint not in joints:
            raise InputError(
                f"{where}: [{section}.{joint}]: unknown joint; give one of {' '.join(joints)}"
            )
        if not isinstance(entry, dict):
            raise InputError(f"{where}: {section}.{joint} must be a table ([{section}.{joint}])")
        allowed = [*keys, "distribution", *(f"{k.split('_')[0]}_distribution" for k in keys)]
        for key, v in entry.items():
            name = f"{section}.{joint}.{key}"
            if key not in allowed:
                raise InputError(f"{where}: unknown key {name}; give {', '.join(allowed)}")
            if key.endswith("distribution"):
                _distribution(v, where, name)
            elif not (_number(v) and 0 <= v <= limit):
                raise InputError(
                    f"{where}: {name} = {v!r}: give a deviation >= 0 and <= {limit:g} [{unit}]"
                )
        for key in keys:
            own = entry.get(f"{key.split('_')[0]}_distribution", entry.get("distribution"))
            out[(joint, key)] = (float(entry.get(key, 0.0)), own)
    return out


def tolerances_from_dict(d: dict, where: str) -> ToleranceSpec:
    """The specification of a file's dictionary form ``d``; ``where`` starts every message."""
    top = ("format", "distribution", "points", "axes")
    extra = [k for k in d if k not in top]
    if extra:
        raise InputError(
            f"{where}: unknown key {extra[0]!r}; a tolerance file has {', '.join(top)}"
        )
    if d.get("format") != FORMAT:
        shown = f"format = {d['format']!r}" if "format" in d else "no format"
        raise InputError(f"{where}: {shown}: give format = {FORMAT} (docs/tolerance.md)")
    default = _distribution(d.get("distribution", "uniform"), where, "distribution")
    given = _section(d, "points", JOINTS, [f"{c}_mm" for c in COORDS], MAX_POINT_MM, "mm", where)
    given |= _section(d, "axes", HINGES, [f"{a}_deg" for a in ANGLES], MAX_AXIS_DEG, "deg", where)
    tol = []
    for name, kind, joint, i, key in _dimensions():
        value, own = given.get((joint, key), (0.0, None))
        si = value * 1e-3 if kind == "point" else math.radians(value)
        tol.append(Tolerance(name, kind, joint, i, si, own or default))
    return ToleranceSpec(tuple(tol), default, where)


def load_tolerances(path: str | Path) -> ToleranceSpec:
    """Read a tolerance file (TOML, ``format = 1``).

    Raises
    ------
    InputError
        One line naming the file as given and the key: no such file, not TOML, a bad
        key or value.
    """
    return tolerances_from_dict(read_toml(path, "a TOML tolerance file"), str(path))


def example_text() -> str:
    """A commented example of the tolerance file (``loadersim tolerance --example``)."""
    return EXAMPLE


EXAMPLE = """\
# Tolerances of an as-built loadersim mechanism (docs/tolerance.md).
# Read by `loadersim tolerance THIS_FILE LOG... -o DIR`.
format = 1

# The distribution of every deviation not given its own:
#   "normal":  the deviation is 3 sigma (a zero-mean normal, sigma = deviation / 3)
#   "uniform": uniform between -deviation and +deviation
distribution = "uniform"

# Joint centres A1 A2 A3 A4 B1 B2 B3 C4: the largest deviation of each base-frame
# coordinate from the design's [mm]. A joint or coordinate not given is exact.
# A deviation moves the joint on both bodies it joins (B2 on the platform and on
# rocker 2, C4 on rocker 2 and on actuator 4's piston).
[points.A1]
x_mm = 1.0
y_mm = 1.0
z_mm = 1.0

[points.A4]
x_mm = 1.0
y_mm = 1.0
z_mm = 1.0

[points.B1]
x_mm = 0.5
y_mm = 0.5
z_mm = 0.5

[points.C4]
x_mm = 0.5
y_mm = 0.5
z_mm = 0.5
distribution = "normal"        # for C4's three coordinates

[points.A2]
x_mm = 0.2
y_mm = 0.2
z_mm = 0.2

[points.A3]
x_mm = 0.2
y_mm = 0.2
z_mm = 0.2

[points.B2]
x_mm = 0.5
y_mm = 0.5
z_mm = 0.5
z_distribution = "normal"      # for one coordinate

[points.B3]
x_mm = 0.5
y_mm = 0.5
z_mm = 0.5

# Hinge axes of the rockers' revolute joints A2 and A3 (nominally along x_r): the
# largest turn of the axis about y_r and about z_r [deg].
[axes.A2]
y_deg = 0.1
z_deg = 0.1

[axes.A3]
y_deg = 0.1
z_deg = 0.1
"""
