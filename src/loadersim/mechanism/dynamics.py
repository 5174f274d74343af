"""Inverse and forward dynamics of the platform (the paper's Eqs. 3.6-3.7).

The paper's model: the platform (cab) of mass m_p and inertia I_p about O_k
carries all the mass; rockers, cylinders and pistons are massless. The principle
of virtual work with Newton-Euler gives (Eq. 3.7, with R I_p R^T for the paper's
misprinted R I_p R)

    F_s = m_p J_v^T (a_Ok - g) + J_omega^T (I eps + omega x I omega),   I = R I_p R^T.

It is computed through the generalized coordinates q = (roll, pitch): with
s_dot = G q_dot (G = ds/dq, 2x2 with G[1, 1] = 0), v_Ok = V q_dot and
omega = E q_dot (see :mod:`loadersim.mechanism.differential`), the virtual work (Eq. 3.6)
reads G^T F = Q with the generalized force

    Q_roll  = u_Op . f + x_r . M_Op,      Q_pitch = y_p . M_Op,
    f = m_p (a_Ok - g),   M_Op = r_k x f + I eps + omega x I omega,

where u_Op = d v_Op / d roll_dot (the four-bar moves O_p with the roll rate only)
and r_k = O_k - O_p. G is triangular, so no matrix is inverted.

Beyond the paper, each off by default (``docs/dynamics.md``):

* :class:`LinkInertia`: masses and inertias of the rockers (rotating about x_r)
  and of the cylinders and pistons (slender, axisymmetric, on the actuator axis);
* :class:`Friction`: viscous and Coulomb friction in the actuators,
  F_fric = c s_dot + F_c sign(s_dot) (or F_c tanh(s_dot / v_s)).

In actuator space the equations of motion are M(s) s_ddot + h(s, s_dot) + g(s) +
F_fric(s_dot) = F, with M symmetric positive definite. The kernels work on
components (tuples of 1-D arrays) in blocks of samples, one code path for one
sample and for a million.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from .._core._blocks import block_slices
from .._core._checks import check_array, check_mechanism
from ..errors import InputError, WorkspaceError
from .geometry import Mechanism
from .kinematics import check_strokes, forward_block, raise_first, stroke_ok
from .parameters import ActuatorPartInertia, Friction, LinkInertia, RockerInertia

__all__ = [
    "ActuatorPartInertia",
    "ActuatorSpaceDynamics",
    "ForceSplit",
    "Friction",
    "LinkInertia",
    "RockerInertia",
    "actuator_power",
    "actuator_space_dynamics",
    "force_split",
    "forward_dynamics",
    "inverse_dynamics",
    "mass_matrix",
]

#: Gravitational acceleration along z_r [m/s^2] (reference-design.md).
G_Z = -9.81  # m/s^2, gravity along z_r (reference-design.md); the one value every module uses
GRAVITY = np.array([0.0, 0.0, G_Z])


# ---------------------------------------------------------------------- kernels


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def _scale(c, a):
    return (c * a[0], c * a[1], c * a[2])


def pose_block(k, s1, s4):
    """Configuration terms of one block of states (1-D arrays), in components.

    Returns a SimpleNamespace with the assembly flag ``ok``, the planar vectors
    (y, z) of the four-bar, the columns of R, r_b = B1 - O_p, r_k = O_k - O_p, the actuator unit
    vectors e1, e4, the four-bar ratios k2 = psi2_dot / roll_dot, k3, and G = ds/dq.
    """
    cr, sr, cp, sp, c4y, c4z, b2y, b2z, ok = forward_block(k, s1, s4)
    p = SimpleNamespace(ok=ok, cr=cr, sr=sr, s1=s1, s4=s4)
    cy = k.b23 * cr
    cz = k.b23 * sr
    p.c = (cy, cz)
    p.r2 = (b2y - k.A2[0], b2z - k.A2[1])
    p.r3 = (b2y + cy - k.A3[0], b2z + cz - k.A3[1])
    p.r4 = (c4y - k.A2[0], c4z - k.A2[1])
    p.den = p.r2[0] * p.r3[1] - p.r2[1] * p.r3[0]
    p.k2 = (p.r3[0] * cz - p.r3[1] * cy) / p.den
    p.k3 = (p.r2[0] * cz - p.r2[1] * cy) / p.den
    # d v / d roll_dot of O_p (x component 0) and of C4: k perp(r), perp(y, z) = (-z, y).
    p.uOp = (0.0, -0.5 * (p.k2 * p.r2[1] + p.k3 * p.r3[1]), 0.5 * (p.k2 * p.r2[0] + p.k3 * p.r3[0]))
    p.uC4 = (0.0, -p.k2 * p.r4[1], p.k2 * p.r4[0])
    # Columns of R = Rx(roll) Ry(pitch) (Eq. 3.1).
    p.xp = (cp, sr * sp, -cr * sp)
    p.yp = (0.0, cr, sr)
    p.zp = (sp, -sr * cp, cr * cp)
    b, kv = k.b, k.kvec
    p.rb = tuple(b[0] * p.xp[i] + b[1] * p.yp[i] + b[2] * p.zp[i] for i in range(3))
    p.rk = tuple(kv[0] * p.xp[i] + kv[1] * p.yp[i] + kv[2] * p.zp[i] for i in range(3))
    inv1 = 1.0 / s1
    p.e1 = (
        (k.x0 + p.rb[0] - k.A1[0]) * inv1,
        (b2y + 0.5 * cy + p.rb[1] - k.A1[1]) * inv1,
        (b2z + 0.5 * cz + p.rb[2] - k.A1[2]) * inv1,
    )
    p.e4 = (0.0, (c4y - k.A4[0]) / s4, (c4z - k.A4[1]) / s4)
    # G = ds/dq (rows s1, s4; columns roll, pitch): s_dot = e . v_end.
    # v_B1 per roll_dot: u_Op + x_r x r_b; per pitch_dot: y_p x r_b.
    p.yp_x_rb = (cr * p.rb[2] - sr * p.rb[1], sr * p.rb[0], -cr * p.rb[0])
    p.G00 = p.e1[1] * (p.uOp[1] - p.rb[2]) + p.e1[2] * (p.uOp[2] + p.rb[1])
    p.G01 = _dot(p.e1, p.yp_x_rb)
    p.G10 = p.e4[1] * p.uC4[1] + p.e4[2] * p.uC4[2]
    return p


def rates_block(p, sd1, sd4, sdd1, sdd4, legs: bool):
    """Velocities and accelerations of every body from (s_dot, s_ddot) (Eqs. 3.2-3.5).

    The same closed forms as :func:`loadersim.mechanism.differential.chain_rates`, in components:
    q_dot = G^-1 s_dot, s_ddot = G q_ddot + c(q, q_dot), q_ddot = G^-1 (s_ddot - c).
    """
    r = SimpleNamespace()
    phd = sd4 / p.G10
    thd = (sd1 - p.G00 * phd) / p.G01
    ps2 = p.k2 * phd
    ps3 = p.k3 * phd
    cy, cz = p.c
    omega = (phd, thd * p.cr, thd * p.sr)
    vOp = (0.0, phd * p.uOp[1], phd * p.uOp[2])
    vB1 = _add(vOp, _cross(omega, p.rb))
    vC4 = (0.0, phd * p.uC4[1], phd * p.uC4[2])
    # Four-bar accelerations at roll_ddot = 0 (the velocity-product part b2, b3).
    phd2 = phd * phd
    q2 = ps2 * ps2
    q3 = ps3 * ps3
    Wy = -phd2 * cy + q3 * p.r3[0] - q2 * p.r2[0]
    Wz = -phd2 * cz + q3 * p.r3[1] - q2 * p.r2[1]
    # psi_ddot = cross2(r, Wp) / den with Wp = (Wz, -Wy).
    b2 = (-p.r3[0] * Wy - p.r3[1] * Wz) / p.den
    b3 = (-p.r2[0] * Wy - p.r2[1] * Wz) / p.den
    aOp0 = (
        0.0,
        0.5 * (-b2 * p.r2[1] - q2 * p.r2[0] - b3 * p.r3[1] - q3 * p.r3[0]),
        0.5 * (b2 * p.r2[0] - q2 * p.r2[1] + b3 * p.r3[0] - q3 * p.r3[1]),
    )
    pt = phd * thd
    eps0 = (0.0, -pt * p.sr, pt * p.cr)
    w_rb = _cross(omega, p.rb)
    aB1_0 = _add(_add(aOp0, _cross(eps0, p.rb)), _cross(omega, w_rb))
    aC4_0 = (0.0, -b2 * p.r4[1] - q2 * p.r4[0], b2 * p.r4[0] - q2 * p.r4[1])
    c1 = (_dot(vB1, vB1) - sd1 * sd1) / p.s1 + _dot(p.e1, aB1_0)
    c4 = (vC4[1] ** 2 + vC4[2] ** 2 - sd4 * sd4) / p.s4 + p.e4[1] * aC4_0[1] + p.e4[2] * aC4_0[2]
    phdd = (sdd4 - c4) / p.G10
    thdd = (sdd1 - c1 - p.G00 * phdd) / p.G01
    eps = (phdd, eps0[1] + thdd * p.cr, eps0[2] + thdd * p.sr)
    aOp = (0.0, aOp0[1] + phdd * p.uOp[1], aOp0[2] + phdd * p.uOp[2])
    r.omega, r.eps = omega, eps
    r.a_Ok = _add(_add(aOp, _cross(eps, p.rk)), _cross(omega, _cross(omega, p.rk)))
    r.qd = (phd, thd)
    r.qdd = (phdd, thdd)
    r.psd = (ps2, ps3)
    r.psdd = (p.k2 * phdd + b2, p.k3 * phdd + b3)
    if legs:
        r.vB1, r.vC4 = vB1, vC4
        r.aB1 = _add(
            _add(aB1_0, _scale(phdd, p.uOp)), _cross((phdd, thdd * p.cr, thdd * p.sr), p.rb)
        )
        r.aC4 = (0.0, aC4_0[1] + phdd * p.uC4[1], aC4_0[2] + phdd * p.uC4[2])
        r.a_Op, r.v_Op = aOp, vOp
    return r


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
        ed = _scale(1.0 / s, _add(vP, _scale(-sd, e)))
        edd = _scale(1.0 / s, _add(_add(aP, _scale(-sdd, e)), _scale(-2.0 * sd, ed)))
    f = zero

    def proj(v):  # Pi v
        return _add(v, _scale(-_dot(e, v), e))

    if cyl is not None:
        acc = _scale(cyl.distance, edd) if inert else zero
        load = _add(acc if inert else zero, _scale(-1.0, g) if grav else zero)
        f = _add(f, _scale(cyl.mass * cyl.distance / s, proj(load)))
    if pis is not None:
        lever = s - pis.distance
        if inert:
            acc = _add(_add(_scale(sdd, e), _scale(2.0 * sd, ed)), _scale(lever, edd))
        load = _add(acc if inert else zero, _scale(-1.0, g) if grav else zero)
        axial = _dot(e, load)
        pl = proj(load)
        f = _add(f, _scale(pis.mass, _add(_scale(axial, e), _scale(lever / s, pl))))
    it = (cyl.inertia if cyl is not None else 0.0) + (pis.inertia if pis is not None else 0.0)
    if inert and it:
        f = _add(f, _scale(it / s, proj(edd)))
    return f


def _rocker_constants(mech: Mechanism, rk: RockerInertia, pivot: str, tip: str):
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


class DynamicsModel:
    """The constants of one (mechanism, links) pair that the force kernel needs."""

    def __init__(self, mech: Mechanism, links: LinkInertia | None):
        if links is not None and not isinstance(links, LinkInertia):
            raise InputError(f"links must be a LinkInertia or None, got {type(links).__name__}")
        self.mech = mech
        self.k = mech._k
        self.m = float(mech.mass)
        Ip = np.asarray(mech.inertia, dtype=float)
        self.Ip = Ip
        self.Ip_diag = bool(np.all(Ip == np.diag(np.diag(Ip))))
        links = links or LinkInertia()
        self.links = links
        self.r2 = _rocker_constants(mech, links.rocker2, "A2", "B2") if links.rocker2 else None
        self.r3 = _rocker_constants(mech, links.rocker3, "A3", "B3") if links.rocker3 else None
        self.leg1 = links.cylinder1 is not None or links.piston1 is not None
        self.leg4 = links.cylinder4 is not None or links.piston4 is not None

    @property
    def legs(self) -> bool:
        return self.leg1 or self.leg4


def platform_torque(mdl: DynamicsModel, p, omega, eps, inert: bool, gyro: bool):
    """I eps (inert) + omega x I omega (gyro) with I = R I_p R^T, via platform axes."""
    xp, yp, zp = p.xp, p.yp, p.zp

    def to_p(v):  # R^T v
        return (_dot(xp, v), yp[1] * v[1] + yp[2] * v[2], _dot(zp, v))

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
        t = _add(t, _cross(wp, I_mul(wp)))
    return tuple(xp[i] * t[0] + yp[i] * t[1] + zp[i] * t[2] for i in range(3))


def forces_block(mdl: DynamicsModel, p, r, sd, sdd, grav=True, inert=True, gyro=True):
    """Actuator forces (F1, F4) of one block from G^T F = Q (Eqs. 3.6-3.7)."""
    m = mdl.m
    a = r.a_Ok
    if inert and grav:
        f = (m * a[0], m * a[1], m * (a[2] - G_Z))
    elif inert:
        f = _scale(m, a)
    elif grav:
        f = (0.0, 0.0, -m * G_Z)
    else:
        f = (0.0, 0.0, 0.0)
    M = _cross(p.rk, f)
    if inert or gyro:
        M = _add(M, platform_torque(mdl, p, r.omega, r.eps, inert, gyro))
    Qroll = 0.0
    if mdl.leg1 and (grav or inert):
        lk = mdl.links
        f1 = _leg_force(
            p.e1, p.s1, sd[0], sdd[0], r.vB1, r.aB1, lk.cylinder1, lk.piston1, grav, inert
        )
        f = _add(f, f1)
        M = _add(M, _cross(p.rb, f1))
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


# ---------------------------------------------------------------------- drivers


#: Largest |s_dot| [m/s], |s_ddot| [m/s^2] and |F| [N] the dynamics take: far beyond
#: anything physical, and small enough that the squares of the rates, times the
#: mass, the inertia and the Jacobians of any plausible design (geometry.py's
#: ranges), stay far below float64's 1.8e308 even next to a singular pose.
MAX_RATE = 1e100
_UNITS = {"s": "m", "sd": "m/s", "sdd": "m/s^2", "F": "N"}


def check_states(*arrays_names):
    # The lengths take any magnitude: _run checks them against the strokes first.
    arrays = [
        check_array(a, n, 2, max_abs=np.inf if n == "s" else MAX_RATE, unit=_UNITS[n])
        for a, n in arrays_names
    ]
    try:
        shape = np.broadcast_shapes(*(a.shape for a in arrays))
    except ValueError:
        names = ", ".join(n for _, n in arrays_names)
        shapes = ", ".join(str(a.shape) for a in arrays)
        raise InputError(f"{names} must have one shape (..., 2), got {shapes}") from None
    flat = [np.ascontiguousarray(np.broadcast_to(a, shape)).reshape(-1, 2) for a in arrays]
    return flat, shape


def check_workspace(mech, s, ok_all, shape):
    """Raise WorkspaceError outside the workspace, as :func:`.kinematics.forward` does."""
    within = stroke_ok(mech, s)
    if not np.all(ok_all & within):
        lead = shape[:-1]
        raise_first(mech, s.reshape(shape), ok_all.reshape(lead), within.reshape(lead))


def _run(mech, links, s, sd, sdd, outputs, shape, nout=1):
    """Loop over blocks: ``outputs(mdl, p, r, sd, sdd) -> nout (F1, F4) pairs``."""
    check_mechanism(mech)
    check_strokes(mech, s)  # before computing: lengths far outside would overflow
    mdl = DynamicsModel(mech, links)
    n = s.shape[0]
    results = [np.empty((n, 2)) for _ in range(nout)]
    ok = np.empty(n, dtype=bool)
    with np.errstate(invalid="ignore", divide="ignore"):
        for sl in block_slices(n):
            sb, sdb, sddb = s[sl], sd[sl], sdd[sl]
            p = pose_block(mdl.k, sb[:, 0], sb[:, 1])
            ok[sl] = p.ok
            r = rates_block(p, sdb[:, 0], sdb[:, 1], sddb[:, 0], sddb[:, 1], mdl.legs)
            res = outputs(mdl, p, r, (sdb[:, 0], sdb[:, 1]), (sddb[:, 0], sddb[:, 1]))
            for out, (F1, F4) in zip(results, res, strict=True):
                out[sl, 0] = F1
                out[sl, 1] = F4
    check_workspace(mech, s, ok, shape)
    check_finite_results(results, s, shape)
    return results


def check_finite_results(results, s, shape):
    """Raise WorkspaceError at a singular configuration (non-finite forces)."""
    for out in results:
        bad = ~np.all(np.isfinite(out), axis=-1)
        if np.any(bad):
            i = int(np.argmax(bad))
            where = tuple(int(j) for j in np.unravel_index(i, shape[:-1]))
            raise WorkspaceError(
                f"singular configuration at sample {where} (s = {s[i, 0]:.6g}, "
                f"{s[i, 1]:.6g} m): an actuator has no moment arm or the rockers are "
                "parallel, so the forces are unbounded"
            )


def inverse_dynamics(
    mech: Mechanism,
    s,
    sd,
    sdd,
    *,
    links: LinkInertia | None = None,
    friction: Friction | None = None,
) -> np.ndarray:
    """Actuator forces that produce a motion: Eq. 3.7 (principle of virtual work).

    F = G^-T Q(s, s_dot, s_ddot) + F_fric(s_dot), with Q the generalized force of
    the platform's inertia and weight (and of the links', with ``links``).

    Parameters
    ----------
    mech : Mechanism
    s : array-like, shape (..., 2) [m]
        Actuator lengths (s1, s4), inside the workspace.
    sd : array-like, shape (..., 2) [m/s]
        Actuator rates.
    sdd : array-like, shape (..., 2) [m/s^2]
        Actuator accelerations. s, sd and sdd broadcast against each other.
    links : LinkInertia, optional
        Masses of rockers, cylinders and pistons; default None, massless (paper).
    friction : Friction, optional
        Actuator friction; default None: the design's (``mech.friction``), which is
        None, frictionless, for the paper's and the reference design. Give
        ``Friction()`` for a frictionless run of a design that has friction.

    Returns
    -------
    F : ndarray, shape (..., 2) [N]
        (F1, F4), positive when the actuator pushes.

    Raises
    ------
    InputError
        On non-numeric, non-finite or mis-shaped input.
    WorkspaceError
        Where s cannot be assembled or lies outside the strokes.
    """
    (s, sd, sdd), shape = check_states((s, "s"), (sd, "sd"), (sdd, "sdd"))
    (F,) = _run(
        mech, links, s, sd, sdd, lambda mdl, p, r, v, a: (forces_block(mdl, p, r, v, a),), shape
    )
    F = F.reshape(*shape[:-1], 2)
    fr = design_friction(mech, friction)
    if fr is not None:
        F = F + fr.force(sd.reshape(shape))
    return F


def design_friction(mech: Mechanism, friction: Friction | None = None) -> Friction | None:
    """The friction to use: ``friction`` if given, else the design's (may be None)."""
    if friction is None:
        return mech.friction
    if not isinstance(friction, Friction):
        raise InputError(f"friction must be a Friction or None, got {type(friction).__name__}")
    return friction


@dataclass(frozen=True)
class ForceSplit:
    """Actuator forces and their parts, each shape (..., 2) [N] (positive = pushing).

    ``total = gravity + inertia + gyroscopic + friction``: ``gravity`` holds the
    weights (the forces at rest in the same pose), ``inertia`` is
    m_p J_v^T a_Ok + J_omega^T I eps (and the links' m a and I eps, centripetal
    terms included), ``gyroscopic`` is J_omega^T (omega x I omega) (Eq. 3.7), and
    ``friction`` the actuator friction (zero without a :class:`Friction`).
    """

    total: np.ndarray
    gravity: np.ndarray
    inertia: np.ndarray
    gyroscopic: np.ndarray
    friction: np.ndarray


def force_split(
    mech: Mechanism,
    s,
    sd,
    sdd,
    *,
    links: LinkInertia | None = None,
    friction: Friction | None = None,
) -> ForceSplit:
    """Inverse dynamics with the force split into gravity, inertia, gyroscopic and friction parts.

    Each part is computed on its own (not as a difference), from the same
    kinematics. Parameters are those of :func:`inverse_dynamics`.
    """
    (s, sd, sdd), shape = check_states((s, "s"), (sd, "sd"), (sdd, "sdd"))

    def parts(mdl, p, r, v, a):
        return (
            forces_block(mdl, p, r, v, a, grav=True, inert=False, gyro=False),
            forces_block(mdl, p, r, v, a, grav=False, inert=True, gyro=False),
            forces_block(mdl, p, r, v, a, grav=False, inert=False, gyro=True),
        )

    Fg, Fi, Fw = (x.reshape(*shape[:-1], 2) for x in _run(mech, links, s, sd, sdd, parts, shape, 3))
    fr = design_friction(mech, friction)
    Ff = np.zeros_like(Fg) if fr is None else fr.force(sd.reshape(shape))
    return ForceSplit(total=Fg + Fi + Fw + Ff, gravity=Fg, inertia=Fi, gyroscopic=Fw, friction=Ff)


def actuator_power(F, sd) -> np.ndarray:
    """Power each actuator delivers, N_i = F_i s_dot_i, shape (..., 2) [W].

    Parameters
    ----------
    F : array-like, shape (..., 2) [N]
        Actuator forces, positive when pushing.
    sd : array-like, shape (..., 2) [m/s]
        Actuator rates.
    """
    F = check_array(F, "F", 2)
    sd = check_array(sd, "sd", 2)
    try:
        return F * sd
    except ValueError:
        raise InputError(
            f"F and sd must have one shape (..., 2), got {F.shape} and {sd.shape}"
        ) from None


@dataclass(frozen=True)
class ActuatorSpaceDynamics:
    """M(s) s_ddot + h(s, s_dot) + g(s) (+ F_fric(s_dot)) = F in actuator space.

    Attributes
    ----------
    M : ndarray, shape (..., 2, 2) [kg]
        Mass matrix, symmetric positive definite.
    h : ndarray, shape (..., 2) [N]
        Velocity-product (centripetal, Coriolis and gyroscopic) forces.
    g : ndarray, shape (..., 2) [N]
        Gravity forces (the forces that hold the platform at rest).
    """

    M: np.ndarray
    h: np.ndarray
    g: np.ndarray


def _space_blocks(mdl, p, r, v, a):
    """h and g at (s, s_dot, 0) and the columns of M: the forces at s_ddot = e_j, no g, s_dot = 0.

    Inverse dynamics is affine in s_ddot, F = M s_ddot + h + g, so each column of M
    is the pure inertia force of a unit s_ddot at rest: exact, no differences.
    """
    h = forces_block(mdl, p, r, v, a, grav=False, inert=True, gyro=True)
    g = forces_block(mdl, p, r, v, a, grav=True, inert=False, gyro=False)
    zero = np.zeros_like(p.s1)
    one = np.ones_like(p.s1)
    cols = []
    for e in ((one, zero), (zero, one)):
        rj = rates_block(p, zero, zero, e[0], e[1], mdl.legs)
        cols.append(forces_block(mdl, p, rj, (zero, zero), e, grav=False, inert=True, gyro=False))
    return h, g, cols[0], cols[1]


def actuator_space_dynamics(
    mech: Mechanism, s, sd, *, links: LinkInertia | None = None
) -> ActuatorSpaceDynamics:
    """M(s), h(s, s_dot) and g(s) of the equations of motion in actuator space.

    Consistent with :func:`inverse_dynamics` by construction:
    inverse_dynamics(s, s_dot, s_ddot) = M s_ddot + h + g.

    Parameters
    ----------
    mech : Mechanism
    s, sd : array-like, shape (..., 2)
        Actuator lengths [m] and rates [m/s].
    links : LinkInertia, optional
        As in :func:`inverse_dynamics`.
    """
    (s, sd), shape = check_states((s, "s"), (sd, "sd"))
    h, g, m0, m1 = _run(mech, links, s, sd, np.zeros_like(s), _space_blocks, shape, 4)
    M = np.stack([m0, m1], axis=-1)  # M[:, i, j] = F_i of s_ddot = e_j
    # Symmetric in exact arithmetic (G^-T (V^T m V + E^T I E) G^-1); the columns differ
    # from symmetry by rounding only (tested), which this removes.
    M = 0.5 * (M + np.swapaxes(M, -1, -2))
    lead = shape[:-1]
    return ActuatorSpaceDynamics(
        M=M.reshape(*lead, 2, 2), h=h.reshape(*lead, 2), g=g.reshape(*lead, 2)
    )


def mass_matrix(mech: Mechanism, s, *, links: LinkInertia | None = None) -> np.ndarray:
    """Actuator-space mass matrix M(s), shape (..., 2, 2) [kg].

    Parameters
    ----------
    mech : Mechanism
    s : array-like, shape (..., 2) [m]
    links : LinkInertia, optional
    """
    s = check_array(s, "s", 2, max_abs=np.inf)  # the strokes are checked before computing
    return actuator_space_dynamics(mech, s, np.zeros_like(s), links=links).M


def forward_dynamics(
    mech: Mechanism,
    s,
    sd,
    F,
    *,
    links: LinkInertia | None = None,
    friction: Friction | None = None,
) -> np.ndarray:
    """Actuator accelerations under given forces: s_ddot = M^-1 (F - h - g - F_fric).

    Parameters
    ----------
    mech : Mechanism
    s, sd : array-like, shape (..., 2)
        Actuator lengths [m] and rates [m/s].
    F : array-like, shape (..., 2) [N]
        Actuator forces, positive when pushing.
    links, friction : optional
        As in :func:`inverse_dynamics`. Coulomb friction with sign(s_dot) is 0 at
        s_dot = 0 (stiction is not modelled).

    Returns
    -------
    sdd : ndarray, shape (..., 2) [m/s^2]
    """
    (s, sd, F), shape = check_states((s, "s"), (sd, "sd"), (F, "F"))
    d = actuator_space_dynamics(mech, s, sd, links=links)
    rhs = F - d.h - d.g
    fr = design_friction(mech, friction)
    if fr is not None:
        rhs = rhs - fr.force(sd)
    M = d.M
    # 2x2 solve in closed form (Cramer): M is SPD, det > 0.
    det = M[:, 0, 0] * M[:, 1, 1] - M[:, 0, 1] * M[:, 1, 0]
    out = np.stack(
        [
            (M[:, 1, 1] * rhs[:, 0] - M[:, 0, 1] * rhs[:, 1]) / det,
            (M[:, 0, 0] * rhs[:, 1] - M[:, 1, 0] * rhs[:, 0]) / det,
        ],
        axis=-1,
    )
    return out.reshape(shape)
