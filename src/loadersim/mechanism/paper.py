"""The paper's own velocity expressions, exactly as printed (Knapczyk & Tora 2014, Eq. 3.2-3.5).

These are kept beside the project's derivation (:mod:`loadersim.mechanism.differential`)
so that the two can be laid side by side; the tests check that they agree
(see ``docs/paper-notes.md``). They assume the layout of the paper's Fig. 1, which
the reference design follows: B1 on the -x_p axis at distance b1 = |OpB1|, B2 at
-b2 y_p and B3 at +b2 y_p, revolute axes along x_r (e_3 = x_r).

Notation: ``x_p, y_p, z_p`` are the columns of R (Eq. 3.1); ``s1o = A1B1/s1``,
``s4o = A4C4/s4``, ``d2o = A2B2/d2``, ``d3o = A3B3/d3``, ``c2o = A2C4/c2``.

Where the platform does not turn about an axis, the paper's radius for it is
infinite (for example r4z at zero pitch); IEEE arithmetic gives ``inf`` and
``1/inf = 0`` where the paper divides by it, which is the intended limit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DesignError
from .geometry import Mechanism
from .kinematics import Pose, forward

__all__ = ["PaperTerms", "paper_terms"]

_XR = np.array([1.0, 0.0, 0.0])


def _dot(a, b):
    return np.einsum("...i,...i->...", a, b)


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


@dataclass(frozen=True)
class PaperTerms:
    """The paper's named quantities for a batch of poses, shape (...).

    Radii ``r1y r2 r3 r4x r4y r4z`` in metres (Eq. 3.2); ``h1``, ``h4`` (..., 3) in
    rad/m; ``J_omega``, ``J_v`` (..., 3, 2); ``M33`` (..., 2, 2) the matrix Eq. 3.3
    inverts; ``k1``, ``k4`` (..., 3) the columns of J_v (Eq. 3.5).
    """

    r1y: np.ndarray
    r2: np.ndarray
    r3: np.ndarray
    r4x: np.ndarray
    r4y: np.ndarray
    r4z: np.ndarray
    h1: np.ndarray
    h4: np.ndarray
    k1: np.ndarray
    k4: np.ndarray

    @property
    def J_omega(self) -> np.ndarray:
        """[h1 h4] of Eq. 3.2, shape (..., 3, 2)."""
        return np.stack([self.h1, self.h4], axis=-1)

    @property
    def J_v(self) -> np.ndarray:
        """[k1 k4] of Eq. 3.5, shape (..., 3, 2)."""
        return np.stack([self.k1, self.k4], axis=-1)

    @property
    def M33(self) -> np.ndarray:
        """[[h1.x_r, h4.x_r], [h1.y_r, h4.y_r]]: the matrix inverted in Eq. 3.3, (..., 2, 2)."""
        return self.J_omega[..., :2, :]

    def rates_from_omega(self, omega_xy) -> np.ndarray:
        """Eq. 3.3: (s1_dot, s4_dot) = M33^-1 (omega_px, omega_py), shape (..., 2) [m/s]."""
        return np.linalg.solve(self.M33, np.asarray(omega_xy, float)[..., None])[..., 0]


def _check_layout(mech: Mechanism) -> None:
    k = mech._k
    b = k.b
    if abs(b[1]) > 1e-9 or abs(b[2]) > 1e-9 or b[0] >= 0:
        raise DesignError(
            "the paper's expressions assume B1 on the -x_p axis of the platform "
            f"(B1 - Op = (-b1, 0, 0)); this design has B1 - Op = {b.tolist()}"
        )


def paper_terms(mech: Mechanism, s) -> PaperTerms:
    """Evaluate h1, h4, r1y, r2, r3, r4x, r4y, r4z, k1, k4 as printed in the paper (Eq. 3.2, 3.5).

    Parameters
    ----------
    mech : Mechanism
        A design with the paper's layout (see the module docstring).
    s : array-like, shape (..., 2) [m], or a Pose
        Actuator lengths.

    Returns
    -------
    PaperTerms
    """
    _check_layout(mech)
    pose = s if isinstance(s, Pose) else forward(mech, s)
    P = pose.points
    R = pose.R
    xp, yp, zp = R[..., 0], R[..., 1], R[..., 2]
    dims = mech.dimensions
    b1, b2, b23, d2, d3, c2 = (dims[n] for n in ("b1", "b2", "b23", "d2", "d3", "c2"))
    s1o = _unit(P["B1"] - P["A1"])
    s4o = _unit(P["C4"] - P["A4"])
    d2o = _unit(P["B2"] - P["A2"])
    d3o = _unit(P["B3"] - P["A3"])
    c2o = _unit(P["C4"] - P["A2"])
    e3 = _XR
    x_d2 = np.cross(_XR, d2o)
    e3_d3 = np.cross(e3, d3o)
    x_c2 = np.cross(_XR, c2o)
    with np.errstate(divide="ignore", invalid="ignore"):
        r1y = b1 * _dot(zp, s1o)
        r2 = c2 * _dot(x_c2, s4o)
        r3 = (c2 * d3 / d2) * _dot(e3_d3, yp) * _dot(x_c2, s4o) / _dot(x_d2, yp)
        r4x = b23 / _dot((d3 / r3)[..., None] * e3_d3 - (d2 / r2)[..., None] * x_d2, zp)
        r4z = b23 / _dot((d2 / r2)[..., None] * x_d2 - (d3 / r3)[..., None] * e3_d3, xp)
        bracket = (
            (b1 / r4z)[..., None] * yp
            - (d2 / r2)[..., None] * x_d2
            - (b2 / r4x)[..., None] * zp
            + (b2 / r4z)[..., None] * xp
        )
        r4y = r1y / _dot(bracket, s1o)
        h1 = yp / r1y[..., None]
        h4 = xp / r4x[..., None] + yp / r4y[..., None] + zp / r4z[..., None]
    arm = b2 * yp + (P["Ok"] - P["Op"])
    k1 = np.cross(h1, arm)
    k4 = (d2 / r2)[..., None] * x_d2 + np.cross(h4, arm)
    return PaperTerms(r1y=r1y, r2=r2, r3=r3, r4x=r4x, r4y=r4y, r4z=r4z, h1=h1, h4=h4, k1=k1, k4=k4)
