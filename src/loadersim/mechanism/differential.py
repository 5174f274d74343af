"""Velocity and acceleration level of the platform (the paper's Eqs. 3.2-3.5).

The derivation (``docs/derivation.md``) goes through the generalized coordinates
q = (roll, pitch), for which R = Rx(roll) Ry(pitch):

* angular velocity   omega = roll_dot x_r + pitch_dot y_p                  (E q_dot)
* angular accel.     eps = roll_ddot x_r + pitch_ddot y_p + roll_dot pitch_dot (x_r x y_p)
* the planar four-bar gives the rocker rates from roll_dot in closed form, and
  each actuator's rate from its end point's velocity: s_dot = (w . v) / s,
  s_ddot = (|v|^2 + w . a - s_dot^2) / s, with w the actuator's vector.

So s_dot = G(q) q_dot and s_ddot = G(q) q_ddot + c(q, q_dot), with G = ds/dq
(its entry d s4 / d pitch is zero: the four-bar does not see the pitch). From
these: J_omega = E G^-1 (Eq. 3.2), J_v = V G^-1 (Eq. 3.5), Eq. 3.3, and the
second-order terms, all exact and vectorised over ``(...)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._core._checks import check_array
from .geometry import Mechanism
from .kinematics import Pose, forward

__all__ = [
    "PlatformMotion",
    "accelerations_from_epsilon",
    "jacobian_omega",
    "jacobian_v",
    "joint_jacobian",
    "platform_motion",
    "rates_from_omega",
]


def _cross2(ay, az, by, bz):
    return ay * bz - az * by


def _cross3(a, b):
    return np.cross(a, b)


def _dot(a, b):
    return np.einsum("...i,...i->...", a, b)


@dataclass(frozen=True)
class _Geometry:
    """Vectors of one configuration that the rate expressions need."""

    r2: tuple  # B2 - A2 (y, z)
    r3: tuple  # B3 - A3
    c: tuple  # B3 - B2 = b23 y_p
    r4: tuple  # C4 - A2
    w4: tuple  # C4 - A4
    s4: np.ndarray
    yp: np.ndarray  # (..., 3)
    xr_x_yp: np.ndarray  # x_r x y_p, (..., 3)
    rb: np.ndarray  # B1 - Op = R b, (..., 3)
    rk: np.ndarray  # Ok - Op = R k, (..., 3)
    w1: np.ndarray  # B1 - A1, (..., 3)
    s1: np.ndarray
    den: np.ndarray  # cross(r2, r3): zero where the rockers are parallel


def chain_geometry(pose: Pose) -> _Geometry:
    k = pose.mech._k
    b2y, b2z = pose._B2
    cr, sr = pose._cr, pose._sr
    cy, cz = k.b23 * cr, k.b23 * sr
    b3y, b3z = b2y + cy, b2z + cz
    c4y, c4z = pose._C4
    r2 = (b2y - k.A2[0], b2z - k.A2[1])
    r3 = (b3y - k.A3[0], b3z - k.A3[1])
    r4 = (c4y - k.A2[0], c4z - k.A2[1])
    w4 = (c4y - k.A4[0], c4z - k.A4[1])
    zero = np.zeros_like(cr)
    yp = np.stack([zero, cr, sr], axis=-1)
    R = pose.R
    rb = R @ k.b
    rk = R @ k.kvec
    op = np.stack([np.full_like(cr, k.x0), b2y + 0.5 * cy, b2z + 0.5 * cz], axis=-1)
    w1 = op + rb - k.A1
    return _Geometry(
        r2=r2,
        r3=r3,
        c=(cy, cz),
        r4=r4,
        w4=w4,
        s4=np.hypot(*w4),
        yp=yp,
        xr_x_yp=np.stack([zero, -sr, cr], axis=-1),
        rb=rb,
        rk=rk,
        w1=w1,
        s1=np.sqrt(_dot(w1, w1)),
        den=_cross2(*r2, *r3),
    )


def chain_rates(g: _Geometry, qd: np.ndarray, qdd: np.ndarray | None):
    """Rates of everything from (q_dot, q_ddot); q_ddot None: velocity level only.

    Returns a dict with ``sd`` (..., 2), ``omega``, ``v_Ok`` (..., 3) and, with
    q_ddot, ``sdd`` (..., 2), ``epsilon``, ``a_Ok`` (..., 3).
    """
    phd = qd[..., 0]
    thd = qd[..., 1]
    cy, cz = g.c
    # Four-bar velocities: psi3_dot r3 - psi2_dot r2 = roll_dot c (rotated by -90 deg).
    psd2 = phd * _cross2(*g.r3, cy, cz) / g.den
    psd3 = phd * _cross2(*g.r2, cy, cz) / g.den

    def perp(v):
        return (-v[1], v[0])

    vB2 = tuple(psd2 * p for p in perp(g.r2))
    vB3 = tuple(psd3 * p for p in perp(g.r3))
    vC4 = tuple(psd2 * p for p in perp(g.r4))
    zero = np.zeros_like(phd)
    vOp = np.stack([zero, 0.5 * (vB2[0] + vB3[0]), 0.5 * (vB2[1] + vB3[1])], axis=-1)
    omega = phd[..., None] * np.array([1.0, 0.0, 0.0]) + thd[..., None] * g.yp
    vB1 = vOp + _cross3(omega, g.rb)
    sd1 = _dot(g.w1, vB1) / g.s1
    sd4 = (g.w4[0] * vC4[0] + g.w4[1] * vC4[1]) / g.s4
    out = {
        "sd": np.stack([sd1, sd4], axis=-1),
        "omega": omega,
        "v_Ok": vOp + _cross3(omega, g.rk),
    }
    if qdd is None:
        return out
    phdd = qdd[..., 0]
    thdd = qdd[..., 1]
    # Four-bar accelerations: psi3_ddot perp(r3) - psi2_ddot perp(r2) = W.
    Wy = -phdd * cz - phd**2 * cy + psd3**2 * g.r3[0] - psd2**2 * g.r2[0]
    Wz = phdd * cy - phd**2 * cz + psd3**2 * g.r3[1] - psd2**2 * g.r2[1]
    Wpy, Wpz = Wz, -Wy  # rotated by -90 deg
    psdd2 = _cross2(*g.r3, Wpy, Wpz) / g.den
    psdd3 = _cross2(*g.r2, Wpy, Wpz) / g.den

    def acc(psdd, psd, r):
        pr = perp(r)
        return (psdd * pr[0] - psd**2 * r[0], psdd * pr[1] - psd**2 * r[1])

    aB2 = acc(psdd2, psd2, g.r2)
    aB3 = acc(psdd3, psd3, g.r3)
    aC4 = acc(psdd2, psd2, g.r4)
    aOp = np.stack([zero, 0.5 * (aB2[0] + aB3[0]), 0.5 * (aB2[1] + aB3[1])], axis=-1)
    eps = (
        phdd[..., None] * np.array([1.0, 0.0, 0.0])
        + thdd[..., None] * g.yp
        + (phd * thd)[..., None] * g.xr_x_yp
    )

    def point_acc(r):
        return aOp + _cross3(eps, r) + _cross3(omega, _cross3(omega, r))

    aB1 = point_acc(g.rb)
    sdd1 = (_dot(vB1, vB1) + _dot(g.w1, aB1) - sd1**2) / g.s1
    sdd4 = (vC4[0] ** 2 + vC4[1] ** 2 + g.w4[0] * aC4[0] + g.w4[1] * aC4[1] - sd4**2) / g.s4
    out["sdd"] = np.stack([sdd1, sdd4], axis=-1)
    out["epsilon"] = eps
    out["a_Ok"] = point_acc(g.rk)
    return out


def G_matrix(g: _Geometry) -> np.ndarray:
    """G = ds/dq, shape (..., 2, 2): rows (s1, s4), columns (roll, pitch)."""
    shape = g.s1.shape
    one = np.ones(shape)
    zero = np.zeros(shape)
    dphi = chain_rates(g, np.stack([one, zero], axis=-1), None)["sd"]
    dth = chain_rates(g, np.stack([zero, one], axis=-1), None)["sd"]
    return np.stack([dphi, dth], axis=-1)


def _pose(mech: Mechanism, s) -> Pose:
    return forward(mech, s) if not isinstance(s, Pose) else s


def _solve_q_rates(G: np.ndarray, sd: np.ndarray) -> np.ndarray:
    """q_dot from s_dot = G q_dot, using G[1, 1] = 0 (triangular; exact division)."""
    phd = sd[..., 1] / G[..., 1, 0]
    thd = (sd[..., 0] - G[..., 0, 0] * phd) / G[..., 0, 1]
    return np.stack([phd, thd], axis=-1)


def joint_jacobian(mech: Mechanism, s) -> np.ndarray:
    """G = ds/dq, the derivative of (s1, s4) by (roll, pitch), shape (..., 2, 2) [m/rad].

    Parameters
    ----------
    mech : Mechanism
    s : array-like, shape (..., 2) [m], or a Pose
        Actuator lengths.
    """
    return G_matrix(chain_geometry(_pose(mech, s)))


def omega_and_v(g, G):
    """E G^-1 and V G^-1 (Eqs. 3.2 and 3.5), each shape (..., 3, 2)."""
    shape = g.s1.shape
    cols_w, cols_v = [], []
    for j in range(2):
        e = np.zeros((*shape, 2))
        e[..., j] = 1.0
        qd = _solve_q_rates(G, e)
        r = chain_rates(g, qd, None)
        cols_w.append(r["omega"])
        cols_v.append(r["v_Ok"])
    return np.stack(cols_w, axis=-1), np.stack(cols_v, axis=-1)


def _jacobians(mech: Mechanism, s) -> tuple[np.ndarray, np.ndarray]:
    """(J_omega, J_v) of Eqs. 3.2 and 3.5 at lengths ``s``, each shape (..., 3, 2)."""
    g = chain_geometry(_pose(mech, s))
    return omega_and_v(g, G_matrix(g))


def jacobian_omega(mech: Mechanism, s) -> np.ndarray:
    """J_omega of Eq. 3.2: omega_p = J_omega @ s_dot, shape (..., 3, 2) [rad/m].

    Parameters
    ----------
    mech : Mechanism
    s : array-like, shape (..., 2) [m], or a Pose
        Actuator lengths (s1, s4).
    """
    return _jacobians(mech, s)[0]


def jacobian_v(mech: Mechanism, s) -> np.ndarray:
    """J_v of Eq. 3.5: v_Ok = J_v @ s_dot, shape (..., 3, 2) [m/s per m/s].

    Parameters
    ----------
    mech : Mechanism
    s : array-like, shape (..., 2) [m], or a Pose
        Actuator lengths (s1, s4), as for :func:`jacobian_omega`.
    """
    return _jacobians(mech, s)[1]


def rates_from_omega(mech: Mechanism, s, omega_xy) -> np.ndarray:
    """Inverse velocity problem of Eq. 3.3: (omega_px, omega_py) -> (s1_dot, s4_dot).

    With R = Rx(roll) Ry(pitch), omega_x = roll_dot and omega_y = pitch_dot cos(roll);
    omega_z = pitch_dot sin(roll) follows (Eq. 3.2).

    Parameters
    ----------
    mech : Mechanism
    s : array-like, shape (..., 2) [m], or a Pose
        Actuator lengths.
    omega_xy : array-like, shape (..., 2) [rad/s]
        Demanded x_r and y_r components of the platform's angular velocity.

    Returns
    -------
    sd : ndarray, shape (..., 2) [m/s]
    """
    pose = _pose(mech, s)
    w = check_array(omega_xy, "omega_xy", 2)
    qd = np.stack([w[..., 0], w[..., 1] / pose._cr], axis=-1)
    return np.einsum("...ij,...j->...i", G_matrix(chain_geometry(pose)), qd)


@dataclass(frozen=True)
class PlatformMotion:
    """Velocity (and acceleration) of the platform for a batch of states, shape (...).

    Attributes
    ----------
    qd, qdd : ndarray, shape (..., 2)
        (roll, pitch) rates [rad/s] and accelerations [rad/s^2].
    omega : ndarray, shape (..., 3) [rad/s]
        Angular velocity omega_p in base axes (Eq. 3.2).
    v_Ok : ndarray, shape (..., 3) [m/s]
        Velocity of the cab mass centre (Eq. 3.4).
    epsilon : ndarray, shape (..., 3) [rad/s^2] or None
        Angular acceleration.
    a_Ok : ndarray, shape (..., 3) [m/s^2] or None
        Acceleration of the cab mass centre.
    """

    qd: np.ndarray
    omega: np.ndarray
    v_Ok: np.ndarray
    qdd: np.ndarray | None = None
    epsilon: np.ndarray | None = None
    a_Ok: np.ndarray | None = None


def platform_motion(mech: Mechanism, s, sd, sdd=None) -> PlatformMotion:
    """Forward velocity (and acceleration) problem: actuator motion -> platform motion.

    Parameters
    ----------
    mech : Mechanism
    s : array-like, shape (..., 2) [m], or a Pose
        Actuator lengths.
    sd : array-like, shape (..., 2) [m/s]
        Actuator rates.
    sdd : array-like, shape (..., 2) [m/s^2], optional
        Actuator accelerations; without them only velocities are returned.

    Returns
    -------
    PlatformMotion
    """
    pose = _pose(mech, s)
    sd = check_array(sd, "sd", 2)
    g = chain_geometry(pose)
    G = G_matrix(g)
    qd = _solve_q_rates(G, sd)
    vel = chain_rates(g, qd, None)
    if sdd is None:
        return PlatformMotion(qd=qd, omega=vel["omega"], v_Ok=vel["v_Ok"])
    sdd = check_array(sdd, "sdd", 2)
    bias = chain_rates(g, qd, np.zeros_like(qd))["sdd"]
    qdd = _solve_q_rates(G, sdd - bias)
    acc = chain_rates(g, qd, qdd)
    return PlatformMotion(
        qd=qd,
        omega=acc["omega"],
        v_Ok=acc["v_Ok"],
        qdd=qdd,
        epsilon=acc["epsilon"],
        a_Ok=acc["a_Ok"],
    )


def accelerations_from_epsilon(mech: Mechanism, s, sd, epsilon_xy) -> np.ndarray:
    """Actuator accelerations that give a desired angular acceleration (eps_x, eps_y).

    With R = Rx(roll) Ry(pitch): eps_x = roll_ddot and
    eps_y = pitch_ddot cos(roll) - roll_dot pitch_dot sin(roll).

    Parameters
    ----------
    mech : Mechanism
    s, sd : array-like, shape (..., 2)
        Actuator lengths [m] and rates [m/s].
    epsilon_xy : array-like, shape (..., 2) [rad/s^2]
        Desired x_r and y_r components of the angular acceleration.

    Returns
    -------
    sdd : ndarray, shape (..., 2) [m/s^2]
    """
    pose = _pose(mech, s)
    sd = check_array(sd, "sd", 2)
    e = check_array(epsilon_xy, "epsilon_xy", 2)
    g = chain_geometry(pose)
    G = G_matrix(g)
    qd = _solve_q_rates(G, sd)
    qdd = np.stack(
        [e[..., 0], (e[..., 1] + qd[..., 0] * qd[..., 1] * pose._sr) / pose._cr], axis=-1
    )
    return chain_rates(g, qd, qdd)["sdd"]
