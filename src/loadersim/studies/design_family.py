"""A parametrised family of designs that keeps the paper's planar conditions.

Nine parameters [m] move the joint centres of a base design (docs/optimise.md):

==================  =========================================================  =========
name                what it sets                                               reference
==================  =========================================================  =========
``A23_half_m``      half-spacing of the frame's hinges: A2 = (., -a, .),       0.45
                    A3 = (., +a, .)
``B23_half_m``      half-spacing of the platform's joints: B2 = (., -b, h),    0.30
                    B3 = (., +b, h)
``B_height_m``      height h of B2B3 (and of B1 and O_p); the cab's mass       0.35
                    centre O_k keeps its height above O_p
``A4_y_m``,         A4 in the plane x = 0 (the frame's end of actuator 4)      -0.86,
``A4_z_m``                                                                     0.45
``C4_y_m``,         C4 in the plane x = 0 (actuator 4 on rocker 2)             -0.35,
``C4_z_m``                                                                     0.23
``x1_m``            fore-aft position of A1 and B1 (actuator 1 stays           -0.80
                    vertical at the reference pose)
``A1_z_m``          height of A1 (with h, actuator 1's length at the           -0.15
                    reference pose)
==================  =========================================================  =========

A4, C4, A2, B2, B3 and A3 stay in the plane of the base design's four-bar and the
hinge axes along x_r, so every member satisfies the conditions of the closed form by
construction; what else a member breaks (a dead point, a zero-length link) the
:class:`~loadersim.mechanism.geometry.Mechanism` refuses, and the optimisation counts
it as an infeasible point. Every other coordinate, the platform's mass and inertia, the
friction, the link masses and (unless given) the actuator limits are the base design's.

A base design is a member when the family can reproduce it exactly: A2 and A3, B2 and
B3 symmetric about y = 0, B1 at the height of B2B3 and A1 at B1's x. The reference
design is one (``tests/studies/test_optimise.py``: the family at its parameters gives
``Mechanism.reference()`` exactly).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._core._values import ValueRecord
from ..errors import InputError
from ..mechanism.geometry import Mechanism

__all__ = ["DEFAULT_HALF_SPANS_M", "PARAMETERS", "DesignFamily", "design_family"]

#: The parameters, in the order of a parameter vector x.
PARAMETERS = (
    "A23_half_m",
    "B23_half_m",
    "B_height_m",
    "A4_y_m",
    "A4_z_m",
    "C4_y_m",
    "C4_z_m",
    "x1_m",
    "A1_z_m",
)
#: Default bounds: the base design's value -+ these [m] (about a third of each
#: dimension of the reference design, so that a family stays a cab platform of its size).
DEFAULT_HALF_SPANS_M = {
    "A23_half_m": 0.15,
    "B23_half_m": 0.10,
    "B_height_m": 0.10,
    "A4_y_m": 0.15,
    "A4_z_m": 0.15,
    "C4_y_m": 0.10,
    "C4_z_m": 0.10,
    "x1_m": 0.25,
    "A1_z_m": 0.15,
}


def _member_values(base: Mechanism) -> tuple[float, ...]:
    """The parameters that reproduce ``base`` exactly; InputError naming what breaks it."""
    p = {n: base.points[n] for n in ("A1", "A2", "A3", "A4", "B1", "B2", "B3", "C4")}
    for what, ok in (
        ("A2 and A3 symmetric about y = 0", p["A2"][1] == -p["A3"][1]),
        ("B2 and B3 symmetric about y = 0", p["B2"][1] == -p["B3"][1]),
        ("B1 at the height of B2B3", p["B1"][2] == p["B2"][2]),
        ("A1 at the x of B1", p["A1"][0] == p["B1"][0]),
    ):
        if not ok:
            raise InputError(
                f"design {base.name!r} is not a member of the design family (it needs {what}); "
                "start the optimisation from a design that is (docs/optimise.md)"
            )
    return (
        float(p["A3"][1]),
        float(p["B3"][1]),
        float(p["B2"][2]),
        float(p["A4"][1]),
        float(p["A4"][2]),
        float(p["C4"][1]),
        float(p["C4"][2]),
        float(p["B1"][0]),
        float(p["A1"][2]),
    )


@dataclass(frozen=True, eq=False)
class DesignFamily(ValueRecord):
    """The designs :func:`design_family` spans around a base design.

    Attributes
    ----------
    base : Mechanism
        The member at :attr:`values`.
    values : ndarray, shape (9,) [m]
        The base design's parameters, in the order of :data:`PARAMETERS`.
    bounds : ndarray, shape (9, 2) [m]
        (low, high) of each parameter; each holds the base value.
    """

    base: Mechanism
    values: np.ndarray
    bounds: np.ndarray

    def __hash__(self) -> int:
        return hash(self.base)  # equal families (ValueRecord's ==) have equal base designs

    @property
    def names(self) -> tuple[str, ...]:
        """The parameters' names, in order (:data:`PARAMETERS`)."""
        return PARAMETERS

    def as_dict(self, x) -> dict[str, float]:
        """``{name: value}`` of a parameter vector x [m]."""
        return {n: float(v) for n, v in zip(PARAMETERS, np.asarray(x, float), strict=True)}

    def design_from(self, x, *, limits=None, name: str | None = None) -> Mechanism:
        """The member at the parameters x, shape (9,) [m].

        Parameters
        ----------
        x : array-like, shape (9,) [m]
        limits : tuple of two ActuatorLimits, optional
            Default the base design's.
        name : str, optional
            Default the base design's name (and its description).

        Raises
        ------
        DesignError
            When the Mechanism refuses the geometry (a dead point, a zero-length link,
            a reference length outside the strokes).
        """
        a, b, h, y4, z4, yc, zc, x1, z1 = (float(v) for v in np.asarray(x, float))
        p = self.base.points
        lift = h - float(p["B2"][2])  # 0.0 exactly at the base value
        points = {
            "A1": [x1, p["A1"][1], z1],
            "A2": [p["A2"][0], -a, p["A2"][2]],
            "A3": [p["A3"][0], a, p["A3"][2]],
            "A4": [p["A4"][0], y4, z4],
            "B1": [x1, p["B1"][1], h],
            "B2": [p["B2"][0], -b, h],
            "B3": [p["B3"][0], b, h],
            "C4": [p["C4"][0], yc, zc],
            "Ok": [p["Ok"][0], p["Ok"][1], p["Ok"][2] + lift],
        }
        base = self.base
        return Mechanism(
            points=points,
            mass=base.mass,
            inertia=base.inertia,
            limits=base.limits if limits is None else limits,
            axes=base.axes,
            name=base.name if name is None else name,
            description=base.description if name is None else "",
            friction=base.friction,
            links=base.links,
        )


def _bound(name: str, given, value: float, shown: str | None) -> tuple[float, float]:
    """One parameter's (low, high) [m], checked: finite, low < high, the base value inside.
    ``shown``: the bound as the messages name it (default ``bound NAME=(LOW, HIGH)``)."""
    shown = shown or f"bound {name}={given!r}"
    try:
        lo, hi = (float(v) for v in given)
    except (TypeError, ValueError):
        raise InputError(f"{shown}: give two numbers LOW:HIGH [m]") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise InputError(f"{shown}: give finite numbers with LOW < HIGH [m]")
    if not lo <= value <= hi:
        raise InputError(
            f"{shown}: the base design's {name} = {value:g} m lies outside; give bounds "
            "that hold it (the search starts from the base design)"
        )
    return lo, hi


def design_family(
    base: Mechanism, bounds: dict | None = None, *, shown: dict | None = None
) -> DesignFamily:
    """The family of designs around ``base`` (module docstring).

    Parameters
    ----------
    base : Mechanism
        A member (A2/A3 and B2/B3 symmetric about y = 0, B1 at the height of B2B3, A1
        at B1's x).
    bounds : dict of str to (float, float), optional [m]
        (low, high) of any parameter by name; the others take the base value -+
        :data:`DEFAULT_HALF_SPANS_M`.
    shown : dict of str to str, optional
        How the messages name each bound (the command line's ``--bound NAME=LOW:HIGH``
        as typed).

    Raises
    ------
    InputError
        When ``base`` is not a member, a name is unknown, or a bound is not finite,
        inverted or leaves out the base value.
    """
    values = np.array(_member_values(base))
    given = dict(bounds or {})
    unknown = sorted(set(given) - set(PARAMETERS))
    if unknown:
        where = (shown or {}).get(unknown[0], f"bound {unknown[0]}")
        raise InputError(f"{where}: no such parameter; the family's are {', '.join(PARAMETERS)}")
    rows = []
    for n, v in zip(PARAMETERS, values, strict=True):
        span = DEFAULT_HALF_SPANS_M[n]
        if n in given:
            rows.append(_bound(n, given[n], v, (shown or {}).get(n)))
        else:
            rows.append((v - span, v + span))
    return DesignFamily(base=base, values=values, bounds=np.array(rows))
