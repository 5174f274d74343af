"""Constants of the closed-form kinematics of a design (Knapczyk & Tora 2014, Eqs. 3.1-3.3).

:func:`derive_constants` checks the planar conditions of section 2 (A2, A3, A4,
B2, B3 and C4 in one plane x = const, no zero-length link, no dead point at the
reference pose) and precomputes what :mod:`loadersim.mechanism.kinematics` and the
kernels read: the planar vectors (y, z) of the four-bar, the link lengths of
Eq. 3.2, the branch signs of the circle intersections, and the pitch root sign.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from ..errors import DesignError
from .limits import MIN_LINK_M, PLANAR_TOL_M

__all__ = ["derive_constants"]


def _circle_sign(p0, r0, p1, r1, target) -> float:
    """Branch sign of the circle/circle intersection that reproduces ``target`` (2-D)."""
    d = p1 - p0
    dist = math.hypot(*d)
    e = d / dist
    n = np.array([-e[1], e[0]])
    return 1.0 if float(np.dot(target - p0, n)) >= 0.0 else -1.0


def _cross2(a, b) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def _check_planar(p) -> float:
    """x = const of the four-bar's plane [m]; DesignError if a point leaves it."""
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
    return x0


def _fourbar_constants(p) -> dict:
    """The four-bar's planar points, lengths and branch signs (Eq. 3.2)."""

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

    c = C4 - A2
    r = B2 - A2
    c2 = float(np.linalg.norm(c))
    # Position of B2 on rocker 2 in the frame (c, perp c): B2 - A2 = alpha c + beta perp(c).
    alpha = float(np.dot(r, c)) / c2**2
    beta = _cross2(c, r) / c2**2
    d2 = float(np.linalg.norm(r))
    # Inverse: C4 - A2 = alpha_i r + beta_i perp(r).
    alpha_i = float(np.dot(c, r)) / d2**2
    beta_i = _cross2(r, c) / d2**2
    L24 = float(np.linalg.norm(A4 - A2))
    if abs(_cross2(A4 - A2, c)) < MIN_LINK_M**2:
        raise DesignError(
            "C4 lies on the line A2A4: actuator 4 is at a dead point at the reference pose"
        )
    if abs(_cross2(A3 - B2, B3 - B2)) < MIN_LINK_M**2:
        raise DesignError(
            "rocker 3 and the coupler are collinear at the reference pose (dead point)"
        )
    if abs(_cross2(B2 - A2, B3 - A3)) < MIN_LINK_M**2:
        raise DesignError(
            "rockers 2 and 3 are parallel at the reference pose (roll is undetermined)"
        )
    b23 = float(np.linalg.norm(B3 - B2))
    d3 = float(np.linalg.norm(B3 - A3))
    sig_c = _circle_sign(A2, c2, A4, L24, C4)
    sig_3 = _circle_sign(B2, b23, A3, d3, B3)
    sig_i = _circle_sign(A2, d2, A3 - np.array([b23, 0.0]), d3, B2)
    return dict(
        A2=A2, A3=A3, A4=A4, C4=C4, c2=c2, d2=d2, d3=d3, b23=b23, L24=L24,
        e24=(A4 - A2) / L24, alpha=alpha, beta=beta, alpha_i=alpha_i, beta_i=beta_i,
        sig_c=sig_c, sig_3=sig_3, sig_i=sig_i,
    )  # fmt: skip


def _pitch_constants(p) -> dict:
    """B1 and O_k relative to O_p, A1, and the pitch root sign at the reference pose (Eq. 3.3)."""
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
        raise DesignError("B1 or A1 lies on the pitch axis B2B3: actuator 1 cannot set the pitch")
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
    return dict(b=b, kvec=kvec, A1=A1, sig_1=sig_1, s1_ref=s1_ref)


def derive_constants(points, limits) -> SimpleNamespace:
    """Check the planar conditions and precompute the constants of the closed form.

    Parameters
    ----------
    points : mapping of str to ndarray, shape (3,) [m]
        The design's checked joint centres, ``Op`` included.
    limits : tuple of two ActuatorLimits
        The strokes, against which the reference lengths are checked.

    Returns
    -------
    SimpleNamespace
        ``x0``, the planar points ``A2 A3 A4`` (y, z) and ``A1`` (3-D), the lengths
        ``c2 d2 d3 b23 L24``, ``e24``, ``alpha beta alpha_i beta_i``, the signs
        ``sig_c sig_3 sig_i sig_1``, ``b`` = B1 - O_p, ``kvec`` = O_k - O_p and
        ``s_ref``, the actuator lengths at the reference pose; arrays read-only.
    """
    x0 = _check_planar(points)
    fb = _fourbar_constants(points)
    pc = _pitch_constants(points)
    C4, A4, s1_ref = fb.pop("C4"), fb["A4"], pc.pop("s1_ref")
    s_ref = np.array([s1_ref, float(np.linalg.norm(C4 - A4))])
    for i, (lim, s) in enumerate(zip(limits, s_ref, strict=True)):
        if not lim.stroke_min <= s <= lim.stroke_max:
            raise DesignError(
                f"actuator {(1, 4)[i]} is {s:.6g} m long at the reference pose, outside its "
                f"stroke [{lim.stroke_min:g}, {lim.stroke_max:g}] m"
            )
    k_ = SimpleNamespace(x0=x0, **fb, **pc, s_ref=s_ref)
    for v in vars(k_).values():
        if isinstance(v, np.ndarray):
            v.setflags(write=False)
    return k_
