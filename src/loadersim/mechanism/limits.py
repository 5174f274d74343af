"""Design points, tolerances, plausibility ranges and actuator limits of a design.

The constants the checks of :class:`loadersim.mechanism.geometry.Mechanism` use
(docs/conventions.md, "Design ranges") and :class:`ActuatorLimits`, the stroke,
speed and force limits of one actuator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import DesignError
from .parameters import MAX_FORCE_N, LinkInertia, RockerInertia

__all__ = ["DESIGN_POINTS", "ActuatorLimits", "check_links", "check_vec3"]

#: Names of the joint centres (and platform points) a design gives, in base coordinates.
DESIGN_POINTS = ("A1", "A2", "A3", "A4", "B1", "B2", "B3", "C4", "Ok")

#: Geometric tolerance of the planar conditions and of derived-point checks [m]:
#: far below any manufacturing tolerance, far above rounding of metre-sized inputs.
PLANAR_TOL_M = 1e-9
#: Shortest link the model accepts [m]: anything shorter is a typo, not a design.
MIN_LINK_M = 1e-6

#: Plausibility ranges of a design's numbers (docs/conventions.md, "Design ranges").
#: Wide enough for any cab platform (the reference design is about 1 m across,
#: 800 kg, 300 kg m^2, 1 m/s and 25 kN), narrow enough that a unit slip (mm given
#: as m, g as kg) or a placeholder such as 1e308 is refused before it reaches the
#: dynamics, where it would overflow into inf and NaN.
#: Every joint centre lies within this distance of the base origin, per axis [m].
MAX_COORD_M = 10.0
#: Longest actuator stroke [m]: two joint centres within MAX_COORD_M are closer.
MAX_STROKE_M = 20.0
#: Heaviest platform (cab) [kg]: 100 t.
MAX_MASS_KG = 1e5
#: Largest principal moment of inertia of the platform [kg m^2]: MAX_MASS_KG at 10 m.
MAX_INERTIA_KG_M2 = 1e7
#: Largest actuator speed limit [m/s]: hydraulic cylinders move below 1-2 m/s.
MAX_SPEED_M_S = 10.0
#: Largest actuator acceleration limit [m/s^2]: 100 g, beyond any cab platform.
MAX_ACCEL_M_S2 = 1000.0
#: Acceleration limit of a design that gives none [m/s^2]: 2 g. The reference ride,
#: planned at f_gr = 7 Hz, needs at most 8.3 m/s^2 (causal) and 7.9 m/s^2 (zero-phase),
#: 8.5 m/s^2 unfiltered (60 s, seed 1); 20 m/s^2 leaves it untouched and bounds what the
#: live supervisor commands (docs/live.md).
DEFAULT_ACCEL_M_S2 = 20.0


@dataclass(frozen=True)
class ActuatorLimits:
    """Stroke, speed and force limits of one linear actuator.

    Parameters
    ----------
    stroke_min, stroke_max : float [m]
        Shortest and longest admissible length between the joint centres.
    speed_max : float [m/s]
        Largest admissible |sdot|.
    force_max : float [N]
        Largest admissible |F|.
    accel_max : float [m/s^2]
        Largest admissible |sddot|: what the live supervisor commands at most
        (default :data:`DEFAULT_ACCEL_M_S2`).
    """

    stroke_min: float
    stroke_max: float
    speed_max: float
    force_max: float
    accel_max: float = DEFAULT_ACCEL_M_S2

    def __post_init__(self):
        for key in ("stroke_min", "stroke_max", "speed_max", "force_max", "accel_max"):
            v = getattr(self, key)
            if not (isinstance(v, int | float) and math.isfinite(v)):
                raise DesignError(f"actuator limit {key} must be a finite number, got {v!r}")
            object.__setattr__(self, key, float(v))
        if not 0.0 < self.stroke_min < self.stroke_max:
            raise DesignError(
                f"actuator stroke must satisfy 0 < min < max, got "
                f"[{self.stroke_min}, {self.stroke_max}] m"
            )
        if self.speed_max <= 0 or self.force_max <= 0 or self.accel_max <= 0:
            raise DesignError(
                f"actuator speed, force and acceleration limits must be positive, got speed "
                f"{self.speed_max} m/s, force {self.force_max} N and acceleration "
                f"{self.accel_max} m/s^2"
            )
        for key, v, hi, unit in (
            ("stroke_m", self.stroke_max, MAX_STROKE_M, "m"),
            ("speed_m_s", self.speed_max, MAX_SPEED_M_S, "m/s"),
            ("force_N", self.force_max, MAX_FORCE_N, "N"),
            ("accel_m_s2", self.accel_max, MAX_ACCEL_M_S2, "m/s^2"),
        ):
            if v > hi:
                raise DesignError(
                    f"{key} {v:g} {unit} is beyond the plausible {hi:g} {unit} of an actuator "
                    "(docs/conventions.md, design ranges); check the unit"
                )


def check_vec3(value: Any, what: str) -> np.ndarray:
    """``value`` as a read-only float array of shape (3,) [m]; DesignError naming ``what``."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise DesignError(f"{what} must be three numbers [x, y, z], got {value!r}") from None
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise DesignError(f"{what} must be three finite numbers [x, y, z], got {value!r}")
    a.setflags(write=False)
    return a


def check_links(links: LinkInertia) -> None:
    """Refuse link masses beyond the design ranges, naming the design file's key.

    Each part's mass is at most :data:`MAX_MASS_KG`, its inertia (a rocker's principal
    moments) at most :data:`MAX_INERTIA_KG_M2`, a rocker's centre within
    :data:`MAX_COORD_M` of the base origin, a cylinder's or piston's distance at most
    :data:`MAX_STROKE_M` (docs/conventions.md, "Design ranges").
    """
    for name, part in links.parts().items():
        if isinstance(part, RockerInertia):
            inertia = float(np.linalg.eigvalsh(part.inertia).max())
            size = ("centre_m", float(np.abs(part.centre).max()), MAX_COORD_M, "m")
        else:
            inertia = part.inertia
            size = ("distance_m", part.distance, MAX_STROKE_M, "m")
        for key, v, hi, unit in (
            ("mass_kg", part.mass, MAX_MASS_KG, "kg"),
            ("inertia_kg_m2", inertia, MAX_INERTIA_KG_M2, "kg m^2"),
            size,
        ):
            if v > hi:
                raise DesignError(
                    f"[links.{name}] {key}: {v:g} {unit} is beyond the plausible {hi:g} "
                    f"{unit} (docs/conventions.md, design ranges); check the unit"
                )
