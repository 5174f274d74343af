"""Compiled (Numba) forces of the links: a leg's force on its far joint, a rocker's moment.

The per-sample twins of :func:`loadersim.mechanism.generalized_force.rocker_moment` and
of the leg force of :func:`~loadersim.mechanism.generalized_force.forces_block`
(docs/dynamics.md, "Link masses"); :func:`loadersim.mechanism._kernels.links_q`
assembles them into the generalized force. The constants are read from the design
vector by name (:mod:`loadersim.mechanism._design_vector`); zero masses give zero force.
"""

from __future__ import annotations

from ._design_vector import inline
from .parameters import G_Z

__all__ = ["leg_force", "rocker_moment_q"]


@inline
def _proj(e, v):
    """Pi v = v - (e . v) e, the part of v normal to the unit vector e."""
    d = e[0] * v[0] + e[1] * v[1] + e[2] * v[2]
    return v[0] - d * e[0], v[1] - d * e[1], v[2] - d * e[2]


@inline
def leg_force(c, i, e, s, sd, sdd, vP, aP, grav):
    """Force f_P (3,) [N] that a leg's inertia and weight put on its far joint P.

    ``c[i:i + 5]`` = (m_c, d_c, m_p, d_p, I_c + I_p) of the leg (design vector names
    ``l1_*`` or ``l4_*``); ``e`` (3,) the unit vector A -> P, ``s`` [m], ``sd`` [m/s],
    ``sdd`` [m/s^2] its length and rates, ``vP``, ``aP`` (3,) the velocity and
    acceleration of P; ``grav`` 1.0 with the weight, 0.0 without. As the NumPy form,
    e_dot = (v_P - s_dot e) / s, e_ddot = (a_P - s_ddot e - 2 s_dot e_dot) / s and

        f_P = m_c d_c / s Pi (d_c e_ddot - g) + m_p (e e^T + (s - d_p) / s Pi)(a_p - g)
              + (I_c + I_p) / s Pi e_ddot,    a_p = s_ddot e + 2 s_dot e_dot + (s - d_p) e_ddot.
    """
    mc, dc, mp, dp, it = c[i], c[i + 1], c[i + 2], c[i + 3], c[i + 4]
    gz = G_Z * grav
    inv = 1.0 / s
    ed = ((vP[0] - sd * e[0]) * inv, (vP[1] - sd * e[1]) * inv, (vP[2] - sd * e[2]) * inv)
    edd = (
        (aP[0] - sdd * e[0] - 2.0 * sd * ed[0]) * inv,
        (aP[1] - sdd * e[1] - 2.0 * sd * ed[1]) * inv,
        (aP[2] - sdd * e[2] - 2.0 * sd * ed[2]) * inv,
    )
    pc = _proj(e, (dc * edd[0], dc * edd[1], dc * edd[2] - gz))
    lever = s - dp
    load = (
        sdd * e[0] + 2.0 * sd * ed[0] + lever * edd[0],
        sdd * e[1] + 2.0 * sd * ed[1] + lever * edd[1],
        sdd * e[2] + 2.0 * sd * ed[2] + lever * edd[2] - gz,
    )
    axial = e[0] * load[0] + e[1] * load[1] + e[2] * load[2]
    pp = _proj(e, load)
    pe = _proj(e, edd)
    kc = mc * dc * inv
    kp = mp * lever * inv
    ki = it * inv
    return (
        kc * pc[0] + mp * axial * e[0] + kp * pp[0] + ki * pe[0],
        kc * pc[1] + mp * axial * e[1] + kp * pp[1] + ki * pe[1],
        kc * pc[2] + mp * axial * e[2] + kp * pp[2] + ki * pe[2],
    )


@inline
def rocker_moment_q(c, i, ry, rz, psdd, grav):
    """x_r moment [N m] a rocker's inertia and weight need: J_A psi_ddot - m (r_c x g)_x.

    ``c[i:i + 4]`` = (a, b, J_A, m) (names ``r2_*`` or ``r3_*``), ``(ry, rz)`` = B - A
    of the rocker [m], ``psdd`` its angular acceleration [rad/s^2]; the mass centre is
    at a r + b perp(r) from the pivot.
    """
    a, b, J, m = c[i], c[i + 1], c[i + 2], c[i + 3]
    return J * psdd - grav * m * G_Z * (a * ry - b * rz)
