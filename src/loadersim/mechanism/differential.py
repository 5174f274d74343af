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

The expressions are written once, in components, in :mod:`.chain_blocks`
(:func:`~.chain_blocks.pose_block`, :func:`~.chain_blocks.rates_block`,
:func:`~.chain_blocks.angle_rates_block`); this module gives them the array interface.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._core._checks import check_array
from .chain_blocks import angle_rates_block, pose_block, q_rates, rates_block
from .geometry import Mechanism
from .kinematics import Pose, forward, pose_from_angles

__all__ = [
    "PlatformMotion",
    "accelerations_from_epsilon",
    "chain_terms",
    "jacobian_omega",
    "jacobian_v",
    "joint_jacobian",
    "motion_from_angle_rates",
    "platform_motion",
    "rates_from_omega",
]


def _pose(mech: Mechanism, s) -> Pose:
    return forward(mech, s) if not isinstance(s, Pose) else s


def chain_terms(pose: Pose):
    """The chain's configuration terms (:func:`.chain_blocks.pose_block`) of a Pose.

    Its ``G00``, ``G01``, ``G10`` are the entries of G = ds/dq, ``r2``, ``r3``, ``r4``,
    ``c``, ``den``, ``e4`` the four-bar's vectors; see :func:`.chain_blocks.pose_block`.
    """
    return pose_block(pose.mech._k, pose.s[..., 0], pose.s[..., 1], pose.planar_terms())


def _vec(components) -> np.ndarray:
    """Components (arrays or floats of one shape) -> one array, shape (..., n)."""
    return np.stack(np.broadcast_arrays(*components), axis=-1)


def G_of(p) -> np.ndarray:
    """G = ds/dq of configuration terms ``p``, shape (..., 2, 2): rows (s1, s4), columns
    (roll, pitch); its entry d s4 / d pitch is zero."""
    G00, G01, G10 = np.broadcast_arrays(p.G00, p.G01, p.G10)
    return np.stack([_vec((G00, G01)), _vec((G10, np.zeros_like(G10)))], axis=-2)


def joint_jacobian(mech: Mechanism, s) -> np.ndarray:
    """G = ds/dq, the derivative of (s1, s4) by (roll, pitch), shape (..., 2, 2) [m/rad].

    Parameters
    ----------
    mech : Mechanism
    s : array-like, shape (..., 2) [m], or a Pose
        Actuator lengths.
    """
    return G_of(chain_terms(_pose(mech, s)))


def jacobians_of(p) -> tuple[np.ndarray, np.ndarray]:
    """(J_omega, J_v) of Eqs. 3.2 and 3.5 from configuration terms ``p``, each (..., 3, 2)."""
    cols_w, cols_v = [], []
    for e in ((1.0, 0.0), (0.0, 1.0)):
        r = angle_rates_block(p, *q_rates(p, *e))
        cols_w.append(_vec(r.omega))
        cols_v.append(_vec(r.v_Ok))
    return np.stack(cols_w, axis=-1), np.stack(cols_v, axis=-1)


def jacobian_omega(mech: Mechanism, s) -> np.ndarray:
    """J_omega of Eq. 3.2: omega_p = J_omega @ s_dot, shape (..., 3, 2) [rad/m].

    Parameters
    ----------
    mech : Mechanism
    s : array-like, shape (..., 2) [m], or a Pose
        Actuator lengths (s1, s4).
    """
    return jacobians_of(chain_terms(_pose(mech, s)))[0]


def jacobian_v(mech: Mechanism, s) -> np.ndarray:
    """J_v of Eq. 3.5: v_Ok = J_v @ s_dot, shape (..., 3, 2) [m/s per m/s].

    Parameters
    ----------
    mech : Mechanism
    s : array-like, shape (..., 2) [m], or a Pose
        Actuator lengths (s1, s4), as for :func:`jacobian_omega`.
    """
    return jacobians_of(chain_terms(_pose(mech, s)))[1]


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
    return _vec(angle_rates_block(chain_terms(pose), w[..., 0], w[..., 1] / pose._cr).sd)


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
    sd, sdd : ndarray, shape (..., 2) or None
        Actuator rates [m/s] and accelerations [m/s^2]: filled by
        :func:`motion_from_angle_rates`, None from :func:`platform_motion` (they are its input).
    """

    qd: np.ndarray
    omega: np.ndarray
    v_Ok: np.ndarray
    qdd: np.ndarray | None = None
    epsilon: np.ndarray | None = None
    a_Ok: np.ndarray | None = None
    sd: np.ndarray | None = None
    sdd: np.ndarray | None = None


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
    p = chain_terms(_pose(mech, s))
    sd = check_array(sd, "sd", 2)
    if sdd is None:
        r = angle_rates_block(p, *q_rates(p, sd[..., 0], sd[..., 1]))
        return PlatformMotion(qd=_vec(r.qd), omega=_vec(r.omega), v_Ok=_vec(r.v_Ok))
    sdd = check_array(sdd, "sdd", 2)
    r = rates_block(p, sd[..., 0], sd[..., 1], sdd[..., 0], sdd[..., 1], legs=False)
    return _platform(r)


def _platform(r, **actuators) -> PlatformMotion:
    return PlatformMotion(
        qd=_vec(r.qd),
        omega=_vec(r.omega),
        v_Ok=_vec(r.v_Ok),
        qdd=_vec(r.qdd),
        epsilon=_vec(r.eps),
        a_Ok=_vec(r.a_Ok),
        **actuators,
    )


def motion_from_angle_rates(mech: Mechanism, q, qd, qdd) -> PlatformMotion:
    """Actuator and platform motion of angle motion (q, q_dot, q_ddot) (Eqs. 3.2-3.5).

    s_dot = G q_dot and s_ddot = G q_ddot + c(q, q_dot): no system is solved.

    Parameters
    ----------
    mech : Mechanism
    q : Pose, or array-like of shape (..., 2) [rad]
        The configuration: a Pose (its solved position problem is used), or (roll, pitch)
        with R = Rx(roll) Ry(pitch) (solved here with ``pose_from_angles``).
    qd, qdd : array-like, shape (..., 2)
        (roll, pitch) rates [rad/s] and accelerations [rad/s^2].

    Returns
    -------
    PlatformMotion
        With ``sd`` and ``sdd`` filled.
    """
    pose = q if isinstance(q, Pose) else pose_from_angles(mech, q)
    qd = check_array(qd, "qd", 2)
    qdd = check_array(qdd, "qdd", 2)
    r = angle_rates_block(chain_terms(pose), qd[..., 0], qd[..., 1], qdd[..., 0], qdd[..., 1])
    return _platform(r, sd=_vec(r.sd), sdd=_vec(r.sdd))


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
    p = chain_terms(pose)
    phd, thd = q_rates(p, sd[..., 0], sd[..., 1])
    thdd = (e[..., 1] + phd * thd * pose._sr) / pose._cr
    return _vec(angle_rates_block(p, phd, thd, e[..., 0], thdd).sdd)
