"""The kinematic chain of one block of states, in components (Eqs. 3.1-3.5).

The dynamics kernels (:mod:`loadersim.mechanism.generalized_force`) work on
components, tuples of 1-D arrays, in blocks of samples: :func:`pose_block` is the
configuration (R, the four-bar ratios, the actuator unit vectors and G = ds/dq),
:func:`rates_block` the velocities and accelerations of every body from (s_dot,
s_ddot), :func:`angle_rates_block` the same from (q_dot, q_ddot). This is the one NumPy
form of the chain: :mod:`loadersim.mechanism.differential` (any shape), the dynamics and
the reactions (blocks) all use it; its compiled twin is :mod:`loadersim.mechanism._kernels`.
"""

from __future__ import annotations

from types import SimpleNamespace

from .kinematics import forward_block

__all__ = [
    "add3",
    "angle_rates_block",
    "cross3",
    "dot3",
    "pose_block",
    "q_rates",
    "rates_block",
    "scale3",
]


def cross3(a, b):
    """a x b of two 3-vectors in components (tuples of arrays or floats)."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def dot3(a, b):
    """a . b of two 3-vectors in components."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def add3(a, b):
    """a + b of two 3-vectors in components."""
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def scale3(c, a):
    """c a: a 3-vector in components times a scalar."""
    return (c * a[0], c * a[1], c * a[2])


def pose_block(k, s1, s4, planar=None):
    """Configuration terms of one block of states (1-D arrays), in components.

    Returns a SimpleNamespace with the assembly flag ``ok``, the planar vectors
    (y, z) of the four-bar, the columns of R, r_b = B1 - O_p, r_k = O_k - O_p, the actuator unit
    vectors e1, e4, the four-bar ratios k2 = psi2_dot / roll_dot, k3, and G = ds/dq.
    ``planar``, the direct problem's terms of this block (:meth:`.kinematics.Pose.planar_terms`),
    spares solving it again; default None: solved here (:func:`.kinematics.forward_block`).
    """
    cr, sr, cp, sp, c4y, c4z, b2y, b2z, ok = forward_block(k, s1, s4) if planar is None else planar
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
    p.G01 = dot3(p.e1, p.yp_x_rb)
    p.G10 = p.e4[1] * p.uC4[1] + p.e4[2] * p.uC4[2]
    return p


def q_rates(p, sd1, sd4):
    """(roll_dot, pitch_dot) of actuator rates: q_dot = G^-1 s_dot, exact since d s4 /
    d pitch = 0 (G is triangular)."""
    phd = sd4 / p.G10
    return phd, (sd1 - p.G00 * phd) / p.G01


def _velocity(p, phd, thd):
    """Velocities of the bodies from (roll_dot, pitch_dot), in components."""
    v = SimpleNamespace(phd=phd, thd=thd)
    v.psd = (p.k2 * phd, p.k3 * phd)
    v.omega = (phd, thd * p.cr, thd * p.sr)
    v.vOp = (0.0, phd * p.uOp[1], phd * p.uOp[2])
    v.vB1 = add3(v.vOp, cross3(v.omega, p.rb))
    v.vC4 = (0.0, phd * p.uC4[1], phd * p.uC4[2])
    v.v_Ok = add3(v.vOp, cross3(v.omega, p.rk))
    return v


def _bias(p, v, sd1, sd4):
    """The velocity-product accelerations (at q_ddot = 0) and c = s_ddot - G q_ddot."""
    phd, thd = v.phd, v.thd
    ps2, ps3 = v.psd
    cy, cz = p.c
    # Four-bar accelerations at roll_ddot = 0 (the velocity-product part b2, b3).
    phd2 = phd * phd
    q2 = ps2 * ps2
    q3 = ps3 * ps3
    Wy = -phd2 * cy + q3 * p.r3[0] - q2 * p.r2[0]
    Wz = -phd2 * cz + q3 * p.r3[1] - q2 * p.r2[1]
    # psi_ddot = cross2(r, Wp) / den with Wp = (Wz, -Wy).
    v.b2 = (-p.r3[0] * Wy - p.r3[1] * Wz) / p.den
    v.b3 = (-p.r2[0] * Wy - p.r2[1] * Wz) / p.den
    v.aOp0 = (
        0.0,
        0.5 * (-v.b2 * p.r2[1] - q2 * p.r2[0] - v.b3 * p.r3[1] - q3 * p.r3[0]),
        0.5 * (v.b2 * p.r2[0] - q2 * p.r2[1] + v.b3 * p.r3[0] - q3 * p.r3[1]),
    )
    pt = phd * thd
    v.eps0 = (0.0, -pt * p.sr, pt * p.cr)
    w_rb = cross3(v.omega, p.rb)
    v.aB1_0 = add3(add3(v.aOp0, cross3(v.eps0, p.rb)), cross3(v.omega, w_rb))
    v.aC4_0 = (0.0, -v.b2 * p.r4[1] - q2 * p.r4[0], v.b2 * p.r4[0] - q2 * p.r4[1])
    vB1, vC4 = v.vB1, v.vC4
    v.c1 = (dot3(vB1, vB1) - sd1 * sd1) / p.s1 + dot3(p.e1, v.aB1_0)
    v.c4 = (
        (vC4[1] ** 2 + vC4[2] ** 2 - sd4 * sd4) / p.s4 + p.e4[1] * v.aC4_0[1] + p.e4[2] * v.aC4_0[2]
    )


def _accelerations(p, v, phdd, thdd, legs: bool):
    """Every body's rates, given the velocity terms ``v`` (with its bias) and q_ddot."""
    r = SimpleNamespace()
    omega, eps0 = v.omega, v.eps0
    eps = (phdd, eps0[1] + thdd * p.cr, eps0[2] + thdd * p.sr)
    aOp = (0.0, v.aOp0[1] + phdd * p.uOp[1], v.aOp0[2] + phdd * p.uOp[2])
    r.omega, r.eps, r.v_Ok = omega, eps, v.v_Ok
    r.a_Ok = add3(add3(aOp, cross3(eps, p.rk)), cross3(omega, cross3(omega, p.rk)))
    r.qd = (v.phd, v.thd)
    r.qdd = (phdd, thdd)
    r.psd = v.psd
    r.psdd = (p.k2 * phdd + v.b2, p.k3 * phdd + v.b3)
    if legs:
        r.vB1, r.vC4 = v.vB1, v.vC4
        r.aB1 = add3(
            add3(v.aB1_0, scale3(phdd, p.uOp)), cross3((phdd, thdd * p.cr, thdd * p.sr), p.rb)
        )
        r.aC4 = (0.0, v.aC4_0[1] + phdd * p.uC4[1], v.aC4_0[2] + phdd * p.uC4[2])
        r.a_Op, r.v_Op = aOp, v.vOp
    return r


def rates_block(p, sd1, sd4, sdd1, sdd4, legs: bool):
    """Velocities and accelerations of every body from (s_dot, s_ddot) (Eqs. 3.2-3.5).

    q_dot = G^-1 s_dot, s_ddot = G q_ddot + c(q, q_dot), q_ddot = G^-1 (s_ddot - c);
    G is triangular (d s4 / d pitch = 0), so both solves are exact divisions.

    Returns
    -------
    SimpleNamespace
        ``omega``, ``eps`` (angular velocity and acceleration), ``v_Ok``, ``a_Ok`` (of the
        cab's mass centre), ``qd``, ``qdd``, the rocker rates ``psd``, ``psdd``, and
        with ``legs`` the end points' ``vB1``, ``vC4``, ``aB1``, ``aC4``, ``v_Op``,
        ``a_Op``; each a tuple of components.
    """
    v = _velocity(p, *q_rates(p, sd1, sd4))
    _bias(p, v, sd1, sd4)
    phdd = (sdd4 - v.c4) / p.G10
    thdd = (sdd1 - v.c1 - p.G00 * phdd) / p.G01
    return _accelerations(p, v, phdd, thdd, legs)


def angle_rates_block(p, phd, thd, phdd=None, thdd=None, legs: bool = False):
    """The same chain from (q_dot, q_ddot): s_dot = G q_dot, s_ddot = G q_ddot + c.

    Without ``phdd`` and ``thdd`` (None) only the velocity level: ``sd``, ``qd``,
    ``omega``, ``v_Ok``. Otherwise as :func:`rates_block`, with ``sd`` and ``sdd``.
    """
    sd = (p.G00 * phd + p.G01 * thd, p.G10 * phd)
    v = _velocity(p, phd, thd)
    if phdd is None:
        return SimpleNamespace(sd=sd, qd=(phd, thd), omega=v.omega, v_Ok=v.v_Ok)
    _bias(p, v, *sd)
    r = _accelerations(p, v, phdd, thdd, legs)
    r.sd = sd
    r.sdd = (p.G00 * phdd + p.G01 * thdd + v.c1, p.G10 * phdd + v.c4)
    return r
