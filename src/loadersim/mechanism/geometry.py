"""The mechanism description: joint centres, axes, mass properties and actuator limits.

A :class:`Mechanism` is immutable. It is built from the joint centres at the
*reference pose* (the middle position, where the platform frame p coincides with
the base frame r) and checked for the planar conditions the closed-form
kinematics needs (Knapczyk & Tora 2014, section 2): A2, A3, A4, B2, B3 and C4 in
one plane perpendicular to the revolute axes at A2 and A3, which are along x_r.

The design file is TOML (see ``docs/conventions.md`` and the shipped
``loadersim/data/reference.toml``); units are in the key names.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from functools import cache
from importlib import resources
from pathlib import Path
from types import MappingProxyType, SimpleNamespace
from typing import Any, ClassVar

import numpy as np

from ..errors import DesignError
from .parameters import MAX_FORCE_N, POINT_NAMES, Friction

__all__ = ["POINT_NAMES", "ActuatorLimits", "Mechanism"]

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

_X = np.array([1.0, 0.0, 0.0])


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
    """

    stroke_min: float
    stroke_max: float
    speed_max: float
    force_max: float

    def __post_init__(self):
        for key in ("stroke_min", "stroke_max", "speed_max", "force_max"):
            v = getattr(self, key)
            if not (isinstance(v, int | float) and math.isfinite(v)):
                raise DesignError(f"actuator limit {key} must be a finite number, got {v!r}")
            object.__setattr__(self, key, float(v))
        if not 0.0 < self.stroke_min < self.stroke_max:
            raise DesignError(
                f"actuator stroke must satisfy 0 < min < max, got "
                f"[{self.stroke_min}, {self.stroke_max}] m"
            )
        if self.speed_max <= 0 or self.force_max <= 0:
            raise DesignError(
                f"actuator speed and force limits must be positive, got speed "
                f"{self.speed_max} m/s and force {self.force_max} N"
            )
        for key, v, hi, unit in (
            ("stroke_m", self.stroke_max, MAX_STROKE_M, "m"),
            ("speed_m_s", self.speed_max, MAX_SPEED_M_S, "m/s"),
            ("force_N", self.force_max, MAX_FORCE_N, "N"),
        ):
            if v > hi:
                raise DesignError(
                    f"{key} {v:g} {unit} is beyond the plausible {hi:g} {unit} of an actuator "
                    "(docs/conventions.md, design ranges); check the unit"
                )


def _vec3(value: Any, what: str) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise DesignError(f"{what} must be three numbers [x, y, z], got {value!r}") from None
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise DesignError(f"{what} must be three finite numbers [x, y, z], got {value!r}")
    a.setflags(write=False)
    return a


def _check_inertia(inertia: np.ndarray) -> None:
    """Refuse a symmetric 3x3 platform inertia [kg m^2] no rigid body of a cab can have."""
    ev = np.linalg.eigvalsh(inertia)
    if ev.min() <= 0:
        raise DesignError("platform inertia must be positive definite")
    if ev.max() > MAX_INERTIA_KG_M2:
        raise DesignError(
            f"platform inertia ([platform] inertia_kg_m2): principal moment {ev.max():g} "
            f"kg m^2 is beyond the plausible {MAX_INERTIA_KG_M2:g} kg m^2; check the unit"
        )
    if ev[0] + ev[1] < ev[2] * (1 - 1e-9):
        raise DesignError(
            f"platform inertia ([platform] inertia_kg_m2): principal moments {ev.tolist()} "
            "kg m^2 break the triangle inequality I1 + I2 >= I3 of every rigid body"
        )


def _circle_sign(p0, r0, p1, r1, target) -> float:
    """Branch sign of the circle/circle intersection that reproduces ``target`` (2-D)."""
    d = p1 - p0
    dist = math.hypot(*d)
    e = d / dist
    n = np.array([-e[1], e[0]])
    return 1.0 if float(np.dot(target - p0, n)) >= 0.0 else -1.0


#: The top-level keys of design format 1, and those of an [actuator.N] table.
_TOP_KEYS = ("format", "name", "description", "points_m", "revolute_axes", "platform", "actuator")
_ACTUATOR_KEYS = (
    "stroke_m",
    "speed_m_s",
    "force_N",
    "friction_viscous_N_s_m",
    "friction_coulomb_N",
)


@dataclass(frozen=True, eq=False)
class Mechanism:
    """Immutable description of the 2-DOF cab platform.

    Parameters
    ----------
    points : mapping of str to array-like, shape (3,) [m]
        Joint centres at the reference pose in base coordinates: ``A1 A2 A3 A4
        B1 B2 B3 C4`` and the cab mass centre ``Ok``. ``Op`` may be given and
        must then be the midpoint of B2B3.
    mass : float [kg]
        Platform (cab) mass m_p.
    inertia : array-like, shape (3, 3) [kg m^2]
        Inertia tensor I_p about Ok in platform axes.
    limits : tuple of two ActuatorLimits
        Limits of actuator 1 (rear) and actuator 4 (lateral).
    axes : mapping of str to array-like, shape (3,), optional
        Revolute axes at ``A2`` and ``A3``; both must be along x_r.
    name, description : str
        Free text.
    friction : loadersim.mechanism.parameters.Friction, optional
        Friction in the actuators (viscous and Coulomb). None (default, and the
        paper): frictionless. The dynamics, the planner and the servo simulation use
        it whenever they are not given a friction of their own.

    Raises
    ------
    DesignError
        If a point is missing, a link has zero length, a limit is inverted, or the
        geometry breaks the planar conditions of the closed form.
    """

    #: What :func:`loadersim._core._checks.check_mechanism` asks of a design's class.
    is_mechanism: ClassVar[bool] = True

    points: Any
    mass: float
    inertia: Any
    limits: tuple[ActuatorLimits, ActuatorLimits]
    axes: Any = None
    name: str = "unnamed"
    description: str = ""
    friction: Any = None
    _k: SimpleNamespace = field(init=False, repr=False)

    # ------------------------------------------------------------------ building
    def __post_init__(self):
        if not hasattr(self.points, "keys"):
            raise DesignError("points must map joint names to [x, y, z]")
        unknown = sorted(set(self.points) - set(POINT_NAMES))
        if unknown:
            raise DesignError(
                f"unknown point name(s) {', '.join(unknown)}; the design takes "
                f"{' '.join(DESIGN_POINTS)} (and optionally Op)"
            )
        missing = [n for n in DESIGN_POINTS if n not in self.points]
        if missing:
            raise DesignError(f"the design is missing point(s) {', '.join(missing)}")
        pts = {n: _vec3(self.points[n], f"point {n}") for n in DESIGN_POINTS}
        for n, v in pts.items():
            if np.abs(v).max() > MAX_COORD_M:
                raise DesignError(
                    f"point {n} ([points_m] {n}) = {v.tolist()}: a coordinate beyond "
                    f"+-{MAX_COORD_M:g} m of the base origin is not a cab platform; give metres"
                )
        op = 0.5 * (pts["B2"] + pts["B3"])
        op.setflags(write=False)
        if "Op" in self.points:
            given = _vec3(self.points["Op"], "point Op")
            if np.linalg.norm(given - op) > PLANAR_TOL_M:
                raise DesignError(
                    f"point Op {given.tolist()} must be the midpoint of B2B3 {op.tolist()}"
                )
        pts["Op"] = op
        pts = {n: pts[n] for n in POINT_NAMES}
        object.__setattr__(self, "points", MappingProxyType(pts))

        axes = {"A2": _X, "A3": _X} if self.axes is None else dict(self.axes)
        for n in ("A2", "A3"):
            if n not in axes:
                raise DesignError(f"the revolute axis at {n} is missing")
            a = _vec3(axes[n], f"revolute axis at {n}")
            a = a / max(float(np.abs(a).max()), 1e-300)  # any length: 1e308 must not overflow
            norm = float(np.linalg.norm(a))
            if norm < 1e-12 or np.linalg.norm(np.cross(a / norm, _X)) > 1e-9:
                raise DesignError(
                    f"the revolute axis at {n} must be along x_r (the closed form needs the "
                    f"planar four-bar in a plane x = const), got {a.tolist()}"
                )
            axes[n] = _X.copy()
        object.__setattr__(self, "axes", MappingProxyType(axes))

        if self.friction is not None:
            if not isinstance(self.friction, Friction):
                raise DesignError(
                    f"friction must be a Friction or None, got {type(self.friction).__name__}"
                )
        try:
            m = float(self.mass)
        except (TypeError, ValueError):
            raise DesignError(f"platform mass must be a number, got {self.mass!r}") from None
        if not (math.isfinite(m) and 0 < m <= MAX_MASS_KG):
            raise DesignError(
                f"platform mass must be positive and at most {MAX_MASS_KG:g} kg "
                f"([platform] mass_kg), got {self.mass!r} kg"
            )
        object.__setattr__(self, "mass", m)
        try:
            inertia = np.array(self.inertia, dtype=float)
        except (TypeError, ValueError):
            raise DesignError("platform inertia must be a 3x3 matrix of numbers") from None
        if inertia.shape == (3,):
            inertia = np.diag(inertia)
        if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
            raise DesignError(
                f"platform inertia must be 3x3 (or 3 diagonal values), got {inertia.shape}"
            )
        if np.abs(inertia - inertia.T).max() > 1e-9 * np.abs(inertia).max():
            raise DesignError("platform inertia must be symmetric")
        _check_inertia(inertia)
        inertia.setflags(write=False)
        object.__setattr__(self, "inertia", inertia)

        if len(self.limits) != 2 or not all(isinstance(x, ActuatorLimits) for x in self.limits):
            raise DesignError("limits must be two ActuatorLimits (actuator 1, actuator 4)")
        object.__setattr__(self, "limits", tuple(self.limits))
        object.__setattr__(self, "_k", self._derive())

    def _derive(self) -> SimpleNamespace:
        """Check the planar conditions and precompute the constants of the closed form."""
        p = self.points
        x0 = float(p["A2"][0])
        for n in ("A3", "A4", "B2", "B3", "C4"):
            if abs(p[n][0] - x0) > PLANAR_TOL_M:
                raise DesignError(
                    f"planar condition broken: {n} has x = {p[n][0]:g} m but A2 has x = {x0:g} m; "
                    "A2, A3, A4, B2, B3 and C4 must lie in one plane x = const"
                )
        if abs(p["B2"][2] - p["B3"][2]) > PLANAR_TOL_M or p["B3"][1] <= p["B2"][1]:
            raise DesignError(
                "the coupler B2B3 must run along +y_r at the reference pose (same z, "
                "B3 to the left of B2): the platform axis y_p is defined along it"
            )

        def yz(n):
            return np.array([p[n][1], p[n][2]])

        A2, A3, A4, B2, B3, C4 = (yz(n) for n in ("A2", "A3", "A4", "B2", "B3", "C4"))
        lengths = {
            "rocker 2 (A2B2)": np.linalg.norm(B2 - A2),
            "rocker 3 (A3B3)": np.linalg.norm(B3 - A3),
            "crank arm A2C4": np.linalg.norm(C4 - A2),
            "coupler B2B3": np.linalg.norm(B3 - B2),
            "frame link A2A3": np.linalg.norm(A3 - A2),
            "frame link A2A4": np.linalg.norm(A4 - A2),
            "actuator 1 (A1B1)": np.linalg.norm(p["B1"] - p["A1"]),
            "actuator 4 (A4C4)": np.linalg.norm(C4 - A4),
        }
        for what, v in lengths.items():
            if v < MIN_LINK_M:
                raise DesignError(f"zero-length link: {what} is {v:.3g} m long")

        def cross2(a, b):
            return float(a[0] * b[1] - a[1] * b[0])

        c = C4 - A2
        r = B2 - A2
        c2 = float(np.linalg.norm(c))
        # Position of B2 on rocker 2 in the frame (c, perp c): B2 - A2 = alpha c + beta perp(c).
        alpha = float(np.dot(r, c)) / c2**2
        beta = cross2(c, r) / c2**2
        d2 = float(np.linalg.norm(r))
        # Inverse: C4 - A2 = alpha_i r + beta_i perp(r).
        alpha_i = float(np.dot(c, r)) / d2**2
        beta_i = cross2(r, c) / d2**2
        L24 = float(np.linalg.norm(A4 - A2))
        if abs(cross2(A4 - A2, c)) < MIN_LINK_M**2:
            raise DesignError(
                "C4 lies on the line A2A4: actuator 4 is at a dead point at the reference pose"
            )
        if abs(cross2(A3 - B2, B3 - B2)) < MIN_LINK_M**2:
            raise DesignError(
                "rocker 3 and the coupler are collinear at the reference pose (dead point)"
            )
        if abs(cross2(B2 - A2, B3 - A3)) < MIN_LINK_M**2:
            raise DesignError(
                "rockers 2 and 3 are parallel at the reference pose (roll is undetermined)"
            )
        b23 = float(np.linalg.norm(B3 - B2))
        d3 = float(np.linalg.norm(B3 - A3))
        sig_c = _circle_sign(A2, c2, A4, L24, C4)
        sig_3 = _circle_sign(B2, b23, A3, d3, B3)
        sig_i = _circle_sign(A2, d2, A3 - np.array([b23, 0.0]), d3, B2)
        op = p["Op"]
        b = np.array(p["B1"] - op)
        kvec = np.array(p["Ok"] - op)
        A1 = np.array(p["A1"])
        # Pitch: at the reference pose theta = 0, so cos = 1, sin = 0. Which root gives it?
        u = A1 - op
        Acoef = u[0] * b[0] + u[2] * b[2]
        Bcoef = u[0] * b[2] - u[2] * b[0]
        rho2 = Acoef**2 + Bcoef**2
        if rho2 < MIN_LINK_M**4:
            raise DesignError(
                "B1 or A1 lies on the pitch axis B2B3: actuator 1 cannot set the pitch"
            )
        s1_ref = float(np.linalg.norm(p["B1"] - A1))
        C = 0.5 * (b @ b + u @ u - s1_ref**2) - u[1] * b[1]
        k2 = rho2 - C**2
        if k2 < (1e-9 * rho2):
            raise DesignError(
                "actuator 1 is at a dead point at the reference pose (B1 velocity normal to A1B1)"
            )
        # sin(theta) = (B C + sig A k) / rho2 must vanish: sig = -sign(B C / (A k)).
        k = math.sqrt(max(k2, 0.0))
        sin_plus = (Bcoef * C + Acoef * k) / rho2
        sin_minus = (Bcoef * C - Acoef * k) / rho2
        sig_1 = 1.0 if abs(sin_plus) <= abs(sin_minus) else -1.0
        s_ref = np.array([s1_ref, float(np.linalg.norm(C4 - A4))])
        for i, (lim, s) in enumerate(zip(self.limits, s_ref, strict=True)):
            if not lim.stroke_min <= s <= lim.stroke_max:
                raise DesignError(
                    f"actuator {(1, 4)[i]} is {s:.6g} m long at the reference pose, outside its "
                    f"stroke [{lim.stroke_min:g}, {lim.stroke_max:g}] m"
                )
        k_ = SimpleNamespace(
            x0=x0,
            A2=A2,
            A3=A3,
            A4=A4,
            A1=A1,
            c2=c2,
            d2=d2,
            d3=d3,
            b23=b23,
            L24=L24,
            e24=(A4 - A2) / L24,
            alpha=alpha,
            beta=beta,
            alpha_i=alpha_i,
            beta_i=beta_i,
            sig_c=sig_c,
            sig_3=sig_3,
            sig_i=sig_i,
            sig_1=sig_1,
            b=b,
            kvec=kvec,
            s_ref=s_ref,
        )
        for v in vars(k_).values():
            if isinstance(v, np.ndarray):
                v.setflags(write=False)
        return k_

    # ------------------------------------------------------------------ derived
    @property
    def s_reference(self) -> np.ndarray:
        """Actuator lengths (s1, s4) at the reference pose, shape (2,) [m]."""
        return self._k.s_ref

    @property
    def stroke(self) -> np.ndarray:
        """Stroke limits, shape (2, 2): rows actuators 1 and 4, columns (min, max) [m]."""
        return np.array([[lim.stroke_min, lim.stroke_max] for lim in self.limits])

    @property
    def speed_max(self) -> np.ndarray:
        """Speed limits of actuators 1 and 4, shape (2,) [m/s]."""
        return np.array([lim.speed_max for lim in self.limits])

    @property
    def force_max(self) -> np.ndarray:
        """Force limits of actuators 1 and 4, shape (2,) [N]."""
        return np.array([lim.force_max for lim in self.limits])

    @property
    def dimensions(self) -> dict[str, float]:
        """The paper's named dimensions [m]: b1, b2, b23, d2, d3, c2 (Eq. 3.2)."""
        k = self._k
        return {
            "b1": float(np.linalg.norm(k.b)),
            "b2": 0.5 * k.b23,
            "b23": k.b23,
            "d2": k.d2,
            "d3": k.d3,
            "c2": k.c2,
        }

    # ------------------------------------------------------------------ kinematics
    def forward(self, s, *, strict: bool = True):
        """Direct position problem: see :func:`loadersim.mechanism.kinematics.forward`."""
        from .kinematics import forward

        return forward(self, s, strict=strict)

    def inverse(self, q, *, strict: bool = True):
        """Inverse position problem: see :func:`loadersim.mechanism.kinematics.inverse`."""
        from .kinematics import inverse

        return inverse(self, q, strict=strict)

    # ------------------------------------------------------------------ files
    @classmethod
    def reference(cls) -> Mechanism:
        """The project's default design (``shared/reference-design.md``), shipped as TOML."""
        return _reference()

    @classmethod
    def from_toml(cls, path) -> Mechanism:
        """Read a design from a TOML file (the format of :meth:`to_toml`).

        Raises
        ------
        DesignError
            Naming the file and the key when the file is unreadable, malformed or
            incomplete, or when the design it describes is not buildable.
        """
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise DesignError(f"{path}: no such design file") from None
        except (OSError, UnicodeDecodeError) as exc:
            raise DesignError(f"{path}: cannot read the design file ({exc})") from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise DesignError(f"{path}: not valid TOML: {exc}") from None
        try:
            return cls.from_dict(data)
        except DesignError as exc:
            raise DesignError(f"{path}: {exc}") from None

    @classmethod
    def from_dict(cls, data: dict) -> Mechanism:
        """Build a design from the dictionary form of the TOML file."""

        def table(key):
            if key not in data:
                raise DesignError(f"missing table [{key}]")
            if not isinstance(data[key], dict):
                raise DesignError(f"[{key}] must be a table")
            return data[key]

        def num(tab, tname, key):
            if key not in tab:
                raise DesignError(f"missing key {key} in [{tname}]")
            v = tab[key]
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise DesignError(f"[{tname}] {key} must be a number, got {v!r}")
            return float(v)

        def known(tab, tname, keys):
            # A key this format does not read would be ignored: say so instead (a
            # misspelt or hoped-for entry must not leave the numbers silently wrong).
            extra = [k for k in tab if k not in keys]
            if extra:
                where = f"in [{tname}]" if tname else "at the top level"
                raise DesignError(
                    f"unknown key {extra[0]!r} {where}; design format 1 reads "
                    f"{', '.join(keys)} there"
                )

        fmt = data.get("format", 1)
        if fmt != 1:
            raise DesignError(f"unsupported design format {fmt!r}; this loadersim reads format 1")
        known(data, "", _TOP_KEYS)
        points = table("points_m")
        axes = data.get("revolute_axes")
        if isinstance(axes, dict):
            known(axes, "revolute_axes", ("A2", "A3"))
        platform = table("platform")
        known(platform, "platform", ("mass_kg", "inertia_kg_m2"))
        act = table("actuator")
        known(act, "actuator", ("1", "4"))
        limits = []
        viscous, coulomb = [0.0, 0.0], [0.0, 0.0]
        has_friction = False
        for i in ("1", "4"):
            if i not in act or not isinstance(act[i], dict):
                raise DesignError(f"missing table [actuator.{i}]")
            a = act[i]
            known(a, f"actuator.{i}", _ACTUATOR_KEYS)
            j = 0 if i == "1" else 1
            for key, dest in (("friction_viscous_N_s_m", viscous), ("friction_coulomb_N", coulomb)):
                if key in a:
                    dest[j] = num(a, f"actuator.{i}", key)
                    has_friction = True
                    if not 0 <= dest[j] <= MAX_FORCE_N:
                        raise DesignError(
                            f"[actuator.{i}] {key} = {dest[j]:g}: must be finite, non-negative "
                            f"and at most {MAX_FORCE_N:g} (docs/conventions.md, design ranges)"
                        )
            stroke = a.get("stroke_m")
            if (
                not isinstance(stroke, list)
                or len(stroke) != 2
                or not all(isinstance(x, int | float) and not isinstance(x, bool) for x in stroke)
            ):
                raise DesignError(f"[actuator.{i}] stroke_m must be [min, max] in metres")
            try:
                limits.append(
                    ActuatorLimits(
                        float(stroke[0]),
                        float(stroke[1]),
                        num(a, f"actuator.{i}", "speed_m_s"),
                        num(a, f"actuator.{i}", "force_N"),
                    )
                )
            except DesignError as exc:
                raise DesignError(f"[actuator.{i}] {exc}") from None
        if "inertia_kg_m2" not in platform:
            raise DesignError("missing key inertia_kg_m2 in [platform]")
        friction = None
        if has_friction:
            friction = Friction(viscous=viscous, coulomb=coulomb)
        return cls(
            points=points,
            mass=num(platform, "platform", "mass_kg"),
            inertia=platform["inertia_kg_m2"],
            limits=tuple(limits),
            axes=axes,
            name=str(data.get("name", "unnamed")),
            description=str(data.get("description", "")),
            friction=friction,
        )

    def to_dict(self) -> dict:
        """The dictionary form of the TOML file (round-trips through :meth:`from_dict`)."""
        d = {
            "format": 1,
            "name": self.name,
            "description": self.description,
            "points_m": {n: self.points[n].tolist() for n in DESIGN_POINTS},
            "revolute_axes": {n: self.axes[n].tolist() for n in ("A2", "A3")},
            "platform": {"mass_kg": self.mass, "inertia_kg_m2": self.inertia.tolist()},
            "actuator": {
                i: {
                    "stroke_m": [lim.stroke_min, lim.stroke_max],
                    "speed_m_s": lim.speed_max,
                    "force_N": lim.force_max,
                }
                for i, lim in zip(("1", "4"), self.limits, strict=True)
            },
        }
        if self.friction is not None:
            for j, i in enumerate(("1", "4")):
                d["actuator"][i]["friction_viscous_N_s_m"] = float(self.friction.viscous[j])
                d["actuator"][i]["friction_coulomb_N"] = float(self.friction.coulomb[j])
        return d

    def to_toml(self, path) -> None:
        """Write the design to ``path`` as TOML (written to a temporary file, then moved)."""
        import tomli_w

        path = Path(path)
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(tomli_w.dumps(self.to_dict()), encoding="utf-8")
        tmp.replace(path)


@cache
def _reference() -> Mechanism:
    text = resources.files("loadersim").joinpath("data/reference.toml").read_text("utf-8")
    return Mechanism.from_dict(tomllib.loads(text))
