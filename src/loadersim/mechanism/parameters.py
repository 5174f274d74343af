"""The design's parameters below the design: point names, force bound, link masses, friction.

:class:`~loadersim.mechanism.geometry.Mechanism` carries a :class:`Friction` and a
:class:`LinkInertia`, and the dynamics (:mod:`loadersim.mechanism.dynamics`) take them;
both import them from here, so the design does not import the dynamics.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._core._checks import check_array, check_number
from .._core._values import ValueRecord
from ..errors import DesignError

__all__ = [
    "GRAVITY",
    "G_Z",
    "LINK_PARTS",
    "MAX_FORCE_N",
    "POINT_NAMES",
    "ActuatorPartInertia",
    "Friction",
    "LinkInertia",
    "RockerInertia",
]

#: Names of the points a pose reports (``Op`` is the midpoint of B2B3).
POINT_NAMES = ("A1", "A2", "A3", "A4", "B1", "B2", "B3", "C4", "Op", "Ok")
#: Largest actuator force limit [N] (also bounds the friction, N and N s/m): 10 MN.
MAX_FORCE_N = 1e7
#: Gravitational acceleration along z_r [m/s^2] (docs/design.md).
G_Z = -9.81  # m/s^2, gravity along z_r (docs/design.md); the one value every module uses
GRAVITY = np.array([0.0, 0.0, G_Z])


def _number(v, what: str, *, positive: bool = False) -> float:
    return check_number(v, what, positive=positive, error=DesignError)


@dataclass(frozen=True, eq=False)
class RockerInertia(ValueRecord):
    """Mass properties of a rocker (2 or 3), which turns about x_r through A2 (A3).

    Parameters
    ----------
    mass : float [kg]
    centre : array-like, shape (3,) [m]
        Mass centre at the reference pose, base coordinates.
    inertia : array-like, shape (3, 3) [kg m^2]
        Inertia tensor about the mass centre in base axes at the reference pose
        (symmetric, positive semi-definite). Only I_xx enters the actuator forces;
        the whole tensor enters the bearing moments of :mod:`loadersim.mechanism.reactions`.
    """

    mass: float
    centre: np.ndarray
    inertia: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))

    def __post_init__(self):
        object.__setattr__(self, "mass", _number(self.mass, "rocker mass [kg]"))
        try:
            c = np.array(self.centre, dtype=float)
            inertia = np.array(self.inertia, dtype=float)
        except (TypeError, ValueError):
            raise DesignError("rocker centre and inertia must be numeric arrays") from None
        if c.shape != (3,) or not np.all(np.isfinite(c)):
            raise DesignError(
                f"rocker centre must be three finite numbers [m], got {self.centre!r}"
            )
        if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
            raise DesignError(
                f"rocker inertia must be a finite 3x3 array [kg m^2], got shape {inertia.shape}"
            )
        if not np.allclose(
            inertia, inertia.T, rtol=0, atol=1e-12 * max(1.0, np.abs(inertia).max())
        ):
            raise DesignError("rocker inertia must be symmetric")
        tol = 1e-12 * max(1.0, np.abs(inertia).max())
        ev = np.linalg.eigvalsh(inertia)
        if ev.min() < -tol:
            raise DesignError("rocker inertia must be positive semi-definite")
        if ev[0] + ev[1] < ev[2] - tol:
            raise DesignError(
                f"rocker inertia is not that of a rigid body: its principal moments {ev} "
                "break the triangle inequality I1 + I2 >= I3"
            )
        c.setflags(write=False)
        inertia.setflags(write=False)
        object.__setattr__(self, "centre", c)
        object.__setattr__(self, "inertia", inertia)


@dataclass(frozen=True)
class ActuatorPartInertia:
    """Mass properties of a cylinder or a piston: a slender body on the actuator axis.

    Parameters
    ----------
    mass : float [kg]
    distance : float [m]
        Position of the mass centre on the axis: for a cylinder, its distance from
        the frame joint A1 (A4); for a piston, its distance from the far joint B1
        (C4), measured towards A1 (A4).
    inertia : float [kg m^2]
        Moment of inertia about the mass centre, about any axis normal to the
        actuator axis. The moment about the axis itself is neglected (slender
        body; the piston's spin about it is the mechanism's local mobility).
    """

    mass: float
    distance: float
    inertia: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "mass", _number(self.mass, "actuator part mass [kg]"))
        object.__setattr__(self, "distance", _number(self.distance, "actuator part distance [m]"))
        object.__setattr__(self, "inertia", _number(self.inertia, "actuator part inertia [kg m^2]"))


#: The parts of :class:`LinkInertia`, rockers first (the design file's [links.NAME] tables).
LINK_PARTS = ("rocker2", "rocker3", "cylinder1", "piston1", "cylinder4", "piston4")


@dataclass(frozen=True)
class LinkInertia:
    """Masses of the links the paper treats as massless; each None = massless.

    Parameters
    ----------
    rocker2, rocker3 : RockerInertia, optional
    cylinder1, piston1, cylinder4, piston4 : ActuatorPartInertia, optional
    """

    rocker2: RockerInertia | None = None
    rocker3: RockerInertia | None = None
    cylinder1: ActuatorPartInertia | None = None
    piston1: ActuatorPartInertia | None = None
    cylinder4: ActuatorPartInertia | None = None
    piston4: ActuatorPartInertia | None = None

    def __post_init__(self):
        for name in ("rocker2", "rocker3"):
            v = getattr(self, name)
            if v is not None and not isinstance(v, RockerInertia):
                raise DesignError(f"{name} must be a RockerInertia or None, got {type(v).__name__}")
        for name in ("cylinder1", "piston1", "cylinder4", "piston4"):
            v = getattr(self, name)
            if v is not None and not isinstance(v, ActuatorPartInertia):
                raise DesignError(
                    f"{name} must be an ActuatorPartInertia or None, got {type(v).__name__}"
                )

    def parts(self) -> dict:
        """The parts given (not None), by the names of :data:`LINK_PARTS`, in that order."""
        return {n: getattr(self, n) for n in LINK_PARTS if getattr(self, n) is not None}


@dataclass(frozen=True, eq=False)
class Friction(ValueRecord):
    """Viscous and Coulomb friction in the actuators (off unless given).

    F_fric,i = c_i s_dot_i + F_c,i sign(s_dot_i), or with ``velocity_scale`` v_s
    the smooth F_c,i tanh(s_dot_i / v_s) (differentiable, for simulation). The
    actuator must deliver F = F_dyn + F_fric; the joints see only F_dyn.

    Parameters
    ----------
    viscous : array-like, shape (2,) or float [N s/m]
        c for actuators (1, 4).
    coulomb : array-like, shape (2,) or float [N]
        F_c for actuators (1, 4).
    velocity_scale : float, optional [m/s]
        v_s of the tanh law; None (default) uses sign(s_dot), which is 0 at rest.
    """

    viscous: np.ndarray = 0.0
    coulomb: np.ndarray = 0.0
    velocity_scale: float | None = None

    def __post_init__(self):
        for name in ("viscous", "coulomb"):
            try:
                a = np.broadcast_to(np.asarray(getattr(self, name), dtype=float), (2,)).copy()
            except (TypeError, ValueError):
                raise DesignError(
                    f"friction {name} must be a number or two numbers (actuators 1, 4), "
                    f"got {getattr(self, name)!r}"
                ) from None
            if not np.all(np.isfinite(a)) or np.any(a < 0):
                raise DesignError(f"friction {name} must be finite and non-negative, got {a}")
            if np.any(a > MAX_FORCE_N):  # N s/m: MAX_FORCE_N at 1 m/s
                raise DesignError(
                    f"friction {name} {a.max():g} is beyond the plausible {MAX_FORCE_N:g} "
                    f"{'N s/m' if name == 'viscous' else 'N'} (docs/conventions.md, design ranges)"
                )
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        if self.velocity_scale is not None:
            v = _number(self.velocity_scale, "friction velocity_scale [m/s]", positive=True)
            object.__setattr__(self, "velocity_scale", v)

    def as_dict(self) -> dict:
        """Plain-number form, units in the keys (for JSON summaries)."""
        return {
            "viscous_N_s_m": self.viscous.tolist(),
            "coulomb_N": self.coulomb.tolist(),
            "velocity_scale_m_s": self.velocity_scale,
        }

    def force(self, sd) -> np.ndarray:
        """Friction force each actuator must overcome, shape (..., 2) [N].

        Parameters
        ----------
        sd : array-like, shape (..., 2) [m/s]
        """
        sd = check_array(sd, "sd", 2)
        if self.velocity_scale is None:
            law = np.sign(sd)
        else:
            law = np.tanh(sd / self.velocity_scale)
        return self.viscous * sd + self.coulomb * law
