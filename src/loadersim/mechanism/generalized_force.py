"""The generalized force of the platform and the links, and the actuator forces it needs.

:func:`forces_block` solves G^T F = Q (Eqs. 3.6-3.7, principle of virtual work) for
one block of states in components, from :func:`loadersim.mechanism.chain_blocks.pose_block`
and :func:`~loadersim.mechanism.chain_blocks.rates_block`; :class:`DynamicsModel`
holds the constants of one (mechanism, links) pair. The drivers are in
:mod:`loadersim.mechanism.dynamics`.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .chain_blocks import add3, cross3, dot3, scale3
from .geometry import Mechanism
from .parameters import G_Z, LinkInertia, RockerInertia

__all__ = [
    "DynamicsModel",
    "design_links",
    "forces_block",
    "platform_torque",
    "rocker_constants",
    "rocker_moment",
]


def _leg_force(e, s, sd, sdd, vP, aP, cyl, pis, grav: bool, inert: bool):
    """Force f_P that a leg's inertia and weight put on its far joint P, in components.

    For the slender cylinder (centre A + d_c e) and piston (centre P - d_p e), with
    e_dot = (v_P - s_dot e) / s, e_ddot = (a_P - s_ddot e - 2 s_dot e_dot) / s and
    the leg's angular velocity e x e_dot, its virtual power is v_P . f_P with

        f_P = m_c d_c / s Pi (a_c - g) + m_p (e e^T + (s - d_p) / s Pi)(a_p - g)
              + (I_c + I_p) / s Pi e_ddot,        Pi = 1 - e e^T.

    ``grav`` and ``inert`` select the weight and the inertia parts.
    """
    zero = (0.0, 0.0, 0.0)
    g = (0.0, 0.0, G_Z)
    if inert:
        ed = scale3(1.0 / s, add3(vP, scale3(-sd, e)))
        edd = scale3(1.0 / s, add3(add3(aP, scale3(-sdd, e)), scale3(-2.0 * sd, ed)))
    f = zero

    def proj(v):  # Pi v
        return add3(v, scale3(-dot3(e, v), e))

    if cyl is not None:
        acc = scale3(cyl.distance, edd) if inert else zero
        load = add3(acc if inert else zero, scale3(-1.0, g) if grav else zero)
        f = add3(f, scale3(cyl.mass * cyl.distance / s, proj(load)))
    if pis is not None:
        lever = s - pis.distance
        if inert:
            acc = add3(add3(scale3(sdd, e), scale3(2.0 * sd, ed)), scale3(lever, edd))
        load = add3(acc if inert else zero, scale3(-1.0, g) if grav else zero)
        axial = dot3(e, load)
        pl = proj(load)
        f = add3(f, scale3(pis.mass, add3(scale3(axial, e), scale3(lever / s, pl))))
    it = (cyl.inertia if cyl is not None else 0.0) + (pis.inertia if pis is not None else 0.0)
    if inert and it:
        f = add3(f, scale3(it / s, proj(edd)))
    return f


def rocker_constants(mech: Mechanism, rk: RockerInertia, pivot: str, tip: str):
    """(a, b, J_A, m): centre - pivot = a r + b perp(r) in the plane, J_A about x_r."""
    P = mech.points
    r0 = np.array([P[tip][1] - P[pivot][1], P[tip][2] - P[pivot][2]])
    c0 = np.array([rk.centre[1] - P[pivot][1], rk.centre[2] - P[pivot][2]])
    n2 = float(r0 @ r0)
    a = float(c0 @ r0) / n2
    b = float(r0[0] * c0[1] - r0[1] * c0[0]) / n2
    J = float(rk.inertia[0, 0]) + rk.mass * float(c0 @ c0)
    return a, b, J, rk.mass


def rocker_moment(consts, r, psdd, grav: bool, inert: bool):
    """x_r moment that a rocker's inertia and weight need: J_A psi_ddot - m (r_c x g)_x."""
    a, b, J, m = consts
    out = 0.0
    if inert:
        out = J * psdd
    if grav:
        rcy = a * r[0] - b * r[1]
        out = out - m * G_Z * rcy
    return out


def design_links(mech: Mechanism, links: LinkInertia | None = None) -> LinkInertia | None:
    """The link masses to use: ``links`` if given, else the design's (may be None).

    As :func:`loadersim.mechanism.dynamics.design_friction` for friction: an explicit
    ``LinkInertia()`` means massless links whatever the design has.
    """
    if links is None:
        return mech.links
    if not isinstance(links, LinkInertia):
        raise InputError(f"links must be a LinkInertia or None, got {type(links).__name__}")
    return links


class DynamicsModel:
    """The constants of one (mechanism, links) pair that the force kernel needs.

    ``links`` None: the design's (:func:`design_links`).
    """

    def __init__(self, mech: Mechanism, links: LinkInertia | None):
        links = design_links(mech, links)
        self.mech = mech
        self.k = mech._k
        self.m = float(mech.mass)
        Ip = np.asarray(mech.inertia, dtype=float)
        self.Ip = Ip
        self.Ip_diag = bool(np.all(Ip == np.diag(np.diag(Ip))))
        links = links or LinkInertia()
        self.links = links
        self.r2 = rocker_constants(mech, links.rocker2, "A2", "B2") if links.rocker2 else None
        self.r3 = rocker_constants(mech, links.rocker3, "A3", "B3") if links.rocker3 else None
        self.leg1 = links.cylinder1 is not None or links.piston1 is not None
        self.leg4 = links.cylinder4 is not None or links.piston4 is not None

    @property
    def legs(self) -> bool:
        return self.leg1 or self.leg4


def platform_torque(mdl: DynamicsModel, p, omega, eps, inert: bool, gyro: bool):
    """I eps (inert) + omega x I omega (gyro) with I = R I_p R^T, via platform axes."""
    xp, yp, zp = p.xp, p.yp, p.zp

    def to_p(v):  # R^T v
        return (dot3(xp, v), yp[1] * v[1] + yp[2] * v[2], dot3(zp, v))

    Ip = mdl.Ip

    def I_mul(v):
        if mdl.Ip_diag:
            return (Ip[0, 0] * v[0], Ip[1, 1] * v[1], Ip[2, 2] * v[2])
        return tuple(Ip[i, 0] * v[0] + Ip[i, 1] * v[1] + Ip[i, 2] * v[2] for i in range(3))

    t = (0.0, 0.0, 0.0)
    if inert:
        t = I_mul(to_p(eps))
    if gyro:
        wp = to_p(omega)
        t = add3(t, cross3(wp, I_mul(wp)))
    return tuple(xp[i] * t[0] + yp[i] * t[1] + zp[i] * t[2] for i in range(3))


def forces_block(mdl: DynamicsModel, p, r, sd, sdd, grav=True, inert=True, gyro=True):
    """Actuator forces (F1, F4) of one block from G^T F = Q (Eqs. 3.6-3.7)."""
    m = mdl.m
    a = r.a_Ok
    if inert and grav:
        f = (m * a[0], m * a[1], m * (a[2] - G_Z))
    elif inert:
        f = scale3(m, a)
    elif grav:
        f = (0.0, 0.0, -m * G_Z)
    else:
        f = (0.0, 0.0, 0.0)
    M = cross3(p.rk, f)
    if inert or gyro:
        M = add3(M, platform_torque(mdl, p, r.omega, r.eps, inert, gyro))
    Qroll = 0.0
    if mdl.leg1 and (grav or inert):
        lk = mdl.links
        f1 = _leg_force(
            p.e1, p.s1, sd[0], sdd[0], r.vB1, r.aB1, lk.cylinder1, lk.piston1, grav, inert
        )
        f = add3(f, f1)
        M = add3(M, cross3(p.rb, f1))
    if mdl.leg4 and (grav or inert):
        lk = mdl.links
        f4 = _leg_force(
            p.e4, p.s4, sd[1], sdd[1], r.vC4, r.aC4, lk.cylinder4, lk.piston4, grav, inert
        )
        Qroll = Qroll + p.k2 * (p.r4[0] * f4[2] - p.r4[1] * f4[1])
    if mdl.r2 is not None and (grav or inert):
        Qroll = Qroll + p.k2 * rocker_moment(mdl.r2, p.r2, r.psdd[0], grav, inert)
    if mdl.r3 is not None and (grav or inert):
        Qroll = Qroll + p.k3 * rocker_moment(mdl.r3, p.r3, r.psdd[1], grav, inert)
    Qroll = Qroll + p.uOp[1] * f[1] + p.uOp[2] * f[2] + M[0]
    Qpitch = p.cr * M[1] + p.sr * M[2]
    F1 = Qpitch / p.G01
    F4 = (Qroll - p.G00 * F1) / p.G10
    return F1, F4
