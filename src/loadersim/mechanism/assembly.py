"""The as-built mechanism: joint centres and hinge axes with assembly errors (issue 17).

A :class:`~loadersim.mechanism.geometry.Mechanism` holds the paper's planar
conditions (A4, C4, A2, B2, B3, A3 in one plane, hinge axes at A2 and A3 along x_r),
which its closed-form kinematics needs. An :class:`Assembly` is the mechanism as
built: the same chain with every joint centre and both hinge axes where they
really are, which may break those conditions. Its position problem is solved by
:func:`loadersim.mechanism.loop_closure.assembly_forward` (Newton on the loop
closure), its rates and loads by :mod:`loadersim.mechanism.assembly_dynamics`
(``docs/assembly.md``).

The points are given at the as-built *reference configuration*: the platform frame
coincides with the base frame (R = I) and every joint pair coincides, so any set of
points is assembled there by construction. Moving B2 moves it on both bodies it
joins (the platform and rocker 2), moving C4 on both rocker 2 and piston 4, and so
on; the actuators' lengths at that configuration are :attr:`Assembly.reference_lengths`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import ClassVar

import numpy as np

from .._core._checks import check_mechanism
from .._core._values import ValueRecord
from ..errors import DesignError
from .limits import DESIGN_POINTS, MAX_COORD_M, check_vec3
from .parameters import POINT_NAMES

__all__ = ["AXIS_NAMES", "Assembly", "axis_from_deviation"]

#: The revolute joints whose hinge axes an Assembly carries.
AXIS_NAMES = ("A2", "A3")
_X = np.array([1.0, 0.0, 0.0])
#: Largest axis deviation taken [rad]: 0.5 rad (29 deg) is far beyond any assembly
#: error; beyond it the "two small rotations" are no longer small.
MAX_AXIS_DEVIATION_RAD = 0.5


def axis_from_deviation(dev) -> np.ndarray:
    """Unit hinge axis after a deviation from x_r: a = Rz(dz) Ry(dy) x_r, shape (3,).

    Parameters
    ----------
    dev : array-like, shape (2,) [rad]
        (dy, dz): the axis turned by dy about y_r, then by dz about z_r,
        a = (cos dz cos dy, sin dz cos dy, -sin dy).
    """
    try:
        d = np.asarray(dev, dtype=float)
    except (TypeError, ValueError):
        raise DesignError(f"an axis deviation must be two numbers [rad], got {dev!r}") from None
    if d.shape != (2,) or not np.all(np.isfinite(d)):
        raise DesignError(f"an axis deviation must be two finite numbers [rad], got {dev!r}")
    if np.abs(d).max() > MAX_AXIS_DEVIATION_RAD:
        raise DesignError(
            f"axis deviation {d.tolist()} rad is beyond {MAX_AXIS_DEVIATION_RAD:g} rad: "
            "give radians (an assembly error is a fraction of a degree)"
        )
    dy, dz = d
    return np.array([np.cos(dz) * np.cos(dy), np.sin(dz) * np.cos(dy), -np.sin(dy)])


def _checked_points(given) -> MappingProxyType:
    """The as-built points as read-only (3,) arrays; ``Op``, the midpoint of B2B3, added."""
    if not isinstance(given, Mapping):
        raise DesignError("assembly points must map joint names to [x, y, z] [m]")
    names = (*DESIGN_POINTS, "Op")
    unknown = sorted(set(given) - set(names))
    missing = [n for n in DESIGN_POINTS if n not in given]
    if unknown or missing:
        raise DesignError(
            f"assembly points: unknown {', '.join(unknown) or 'none'}, missing "
            f"{', '.join(missing) or 'none'}; give {' '.join(DESIGN_POINTS)}"
        )
    pts = {n: check_vec3(given[n], f"assembly point {n}") for n in DESIGN_POINTS}
    for n, v in pts.items():
        if np.abs(v).max() > MAX_COORD_M:
            raise DesignError(
                f"assembly point {n} = {v.tolist()}: a coordinate beyond +-{MAX_COORD_M:g} m; "
                "give metres"
            )
    op = 0.5 * (pts["B2"] + pts["B3"])  # the platform frame's origin, as Mechanism's Op
    op.setflags(write=False)
    pts["Op"] = op
    return MappingProxyType({n: pts[n] for n in POINT_NAMES})


def _checked_axes(given) -> MappingProxyType:
    """The hinge axes of A2 and A3 as read-only unit (3,) arrays."""
    if not isinstance(given, Mapping) or set(given) != set(AXIS_NAMES):
        raise DesignError("assembly axes must map A2 and A3 (and nothing else) to [x, y, z]")
    out = {}
    for n in AXIS_NAMES:
        a = np.array(check_vec3(given[n], f"hinge axis at {n}"))
        norm = float(np.linalg.norm(a))
        if not 0.5 < norm < 2.0:
            raise DesignError(f"hinge axis at {n} must be a unit vector, got |a| = {norm:g}")
        a /= norm
        a.setflags(write=False)
        out[n] = a
    return MappingProxyType(out)


@dataclass(frozen=True, eq=False)
class Assembly(ValueRecord):
    """The as-built mechanism: a nominal design with its real joint centres and axes.

    Parameters
    ----------
    nominal : Mechanism
        The design the assembly was built to: its mass properties (m_p, I_p about
        Ok in platform axes), strokes and limits are the assembly's. Links are
        massless and frictionless (the paper's model): a design with link masses
        or friction is refused.
    points : mapping of str to array-like, shape (3,) [m]
        As-built joint centres ``A1 A2 A3 A4 B1 B2 B3 C4`` and the cab's mass
        centre ``Ok`` at the as-built reference configuration (platform frame =
        base frame, every joint pair coincident), base axes. ``Op``, the platform
        frame's origin, is the midpoint of B2B3 (given, it is recomputed).
    axes : mapping of str to array-like, shape (3,)
        Hinge axes of the revolute joints ``A2`` and ``A3`` (normalised here).

    Raises
    ------
    DesignError
        One line naming the point, axis or design property to change.
    """

    #: Recognised by :func:`loadersim.mechanism.loop_closure.assembly_forward`.
    is_assembly: ClassVar[bool] = True

    nominal: object
    points: Mapping[str, np.ndarray]
    axes: Mapping[str, np.ndarray]

    def __post_init__(self):
        check_mechanism(self.nominal)
        if self.nominal.links is not None or self.nominal.friction is not None:
            raise DesignError(
                f"design {self.nominal.name!r} has link masses or friction; the as-built "
                "solver models massless, frictionless links: remove [links] and [friction]"
            )
        object.__setattr__(self, "points", _checked_points(self.points))
        object.__setattr__(self, "axes", _checked_axes(self.axes))

    def __hash__(self) -> int:
        return hash(self.nominal)  # equal assemblies (ValueRecord's ==) have equal designs

    @classmethod
    def nominal_of(cls, mech) -> Assembly:
        """The assembly without errors: the design's points, both axes x_r."""
        check_mechanism(mech)
        return cls(mech, {n: mech.points[n] for n in DESIGN_POINTS}, dict.fromkeys(AXIS_NAMES, _X))

    @classmethod
    def with_deviations(cls, mech, points=None, axes=None) -> Assembly:
        """The design assembled with errors.

        Parameters
        ----------
        mech : Mechanism
        points : mapping of str to array-like, shape (3,) [m], optional
            Displacement of each named joint centre (of ``A1 ... C4``, ``Ok``) from
            the design's, base axes; the joint moves on both bodies it joins.
        axes : mapping of str to array-like, shape (2,) [rad], optional
            Deviation (dy, dz) of the hinge axis at ``A2`` or ``A3`` from x_r: the
            axis turned by dy about y_r, then by dz about z_r
            (:func:`axis_from_deviation`).
        """
        check_mechanism(mech)
        points = dict(points or {})
        axes = dict(axes or {})
        bad = sorted(set(points) - set(DESIGN_POINTS)) + sorted(set(axes) - set(AXIS_NAMES))
        if bad:
            raise DesignError(
                f"deviation of unknown joint(s) {', '.join(bad)}; points take "
                f"{' '.join(DESIGN_POINTS)}, axes take A2 A3"
            )
        pts = {
            n: mech.points[n] + check_vec3(points[n], f"deviation of {n}")
            if n in points
            else mech.points[n]
            for n in DESIGN_POINTS
        }
        ax = {n: axis_from_deviation(axes[n]) if n in axes else _X for n in AXIS_NAMES}
        return cls(mech, pts, ax)

    @property
    def mass(self) -> float:
        """Platform mass m_p [kg] (the nominal's)."""
        return self.nominal.mass

    @property
    def inertia(self) -> np.ndarray:
        """Platform inertia I_p about Ok in platform axes, shape (3, 3) [kg m^2]."""
        return self.nominal.inertia

    @property
    def reference_lengths(self) -> np.ndarray:
        """(|A1B1|, |A4C4|) at the as-built reference configuration, shape (2,) [m]."""
        p = self.points
        return np.array([np.linalg.norm(p["B1"] - p["A1"]), np.linalg.norm(p["C4"] - p["A4"])])

    def deviations(self) -> dict[str, np.ndarray]:
        """Displacement of each point from the nominal's, shape (3,) [m] (``Op`` included)."""
        return {n: self.points[n] - self.nominal.points[n] for n in POINT_NAMES}
