"""The MPC's linearisation, compiled: J_omega, M, dF/ds, dF/dsd, F, q and G^-1 of one state
(and the live planner's output of an actuator state, :func:`state_kernel`; the MPC's
certificate of a step and its brake, :func:`certified_kernel`, :func:`brake_kernel`).

What :func:`loadersim.planning.mpc.linearise_reference` computes with the NumPy chain
(:func:`~loadersim.mechanism.differential.jacobian_omega`,
:func:`~loadersim.mechanism.dynamics.actuator_space_dynamics`), from the kernels of
:mod:`loadersim.mechanism._kernels` (the planner's and the servo loop's), in one call of
a few microseconds instead of a millisecond: the MPC linearises once per step.
``tests/planning/test_mpc.py`` checks one against the other at seeded random states.
"""

from __future__ import annotations

import math

from ..mechanism._design_vector import C_S1_MAX, C_S1_MIN, C_S4_MAX, C_S4_MIN, jit
from ..mechanism._kernels import forces_kernel, forward_q, pose_ext, sdd_kernel

__all__ = [
    "LIN_SIZE",
    "brake_kernel",
    "certified_kernel",
    "excess_kernel",
    "linearise_kernel",
    "state_kernel",
]

#: Length of the kernel's output: J (4), M (4), K (4), D (4) row-major, F0 (2), ok (1),
#: q0 = (roll, pitch) (2), G^-1 = dq/ds (4) row-major.
LIN_SIZE = 25


@jit
def _inverse_g(P, x1, x4):
    """(roll, pitch) rates of actuator rates (x1, x4): G^-1 x, G = [[G00, G01], [G10, 0]]."""
    a = x4 / P[5]
    return a, (x1 - P[3] * a) / P[4]


@jit
def _force(c, P, sd1, sd4, sdd1, sdd4, grav):
    """Eq. 3.7 (no friction) at the pose P of (s1_dot, s4_dot, s1_ddot, s4_ddot)."""
    phd, thd = _inverse_g(P, sd1, sd4)
    c1, c4 = sdd_kernel(c, P, phd, thd, 0.0, 0.0)  # the bias c of s_ddot = G q_ddot + c
    phdd, thdd = _inverse_g(P, sdd1 - c1, sdd4 - c4)
    return forces_kernel(c, P, phd, thd, phdd, thdd, grav)


@jit
def linearise_kernel(c, f, s1, s4, sd1, sd4, step, out):
    """The linearisation at (s1, s4, sd1, sd4) into ``out`` (:data:`LIN_SIZE`,).

    ``c``: the design vector; ``f``: the forward problem's constants; ``step``: of the
    forward differences [m, m/s]. ok = 0 where the pose cannot be assembled.
    """
    phi, th, ok = forward_q(c, f, s1, s4)
    P = pose_ext(c, phi, th)
    cr = math.cos(phi)
    out[0], out[1] = 0.0, 1.0 / P[5]  # omega_x = roll_dot
    out[2], out[3] = cr / P[4], -cr * P[3] / (P[4] * P[5])  # omega_y = pitch_dot cos(roll)
    F1, F4 = _force(c, P, sd1, sd4, 0.0, 0.0, 1.0)
    m00, m10 = _force(c, P, 0.0, 0.0, 1.0, 0.0, 0.0)  # M e_1: at rest, no weight
    m01, m11 = _force(c, P, 0.0, 0.0, 0.0, 1.0, 0.0)
    out[4], out[5], out[6], out[7] = m00, m01, m10, m11
    for i in range(2):
        e1, e4 = (step, 0.0) if i == 0 else (0.0, step)
        pa, ta, _ = forward_q(c, f, s1 + e1, s4 + e4)
        Fa1, Fa4 = _force(c, pose_ext(c, pa, ta), sd1, sd4, 0.0, 0.0, 1.0)
        Fb1, Fb4 = _force(c, P, sd1 + e1, sd4 + e4, 0.0, 0.0, 1.0)
        out[8 + i], out[10 + i] = (Fa1 - F1) / step, (Fa4 - F4) / step
        out[12 + i], out[14 + i] = (Fb1 - F1) / step, (Fb4 - F4) / step
    out[16], out[17], out[18] = F1, F4, ok
    out[19], out[20] = phi, th
    out[21], out[22] = 0.0, 1.0 / P[5]  # roll_dot = sd4 / G10 (_inverse_g)
    out[23], out[24] = 1.0 / P[4], -P[3] / (P[4] * P[5])


@jit
def state_kernel(c, f, s1, s4, sd1, sd4, sdd1, sdd4, out):
    """The angles, their rates and accelerations and the forces (Eq. 3.7, no friction) of
    the actuator state (s, sd, sdd), into ``out`` in the live planner's layout (15,):
    roll, pitch, roll_d, pitch_d, roll_dd, pitch_dd, s1, s4, sd1, sd4, sdd1, sdd4, F1, F4,
    ok (1.0 where the pose is assembled and within the strokes)."""
    phi, th, ok = forward_q(c, f, s1, s4)
    P = pose_ext(c, phi, th)
    phd, thd = _inverse_g(P, sd1, sd4)
    c1, c4 = sdd_kernel(c, P, phd, thd, 0.0, 0.0)
    phdd, thdd = _inverse_g(P, sdd1 - c1, sdd4 - c4)
    F1, F4 = forces_kernel(c, P, phd, thd, phdd, thdd, 1.0)
    out[0], out[1], out[2], out[3], out[4], out[5] = phi, th, phd, thd, phdd, thdd
    out[6], out[7], out[8], out[9], out[10], out[11] = s1, s4, sd1, sd4, sdd1, sdd4
    inside = (c[C_S1_MIN] <= s1 <= c[C_S1_MAX]) and (c[C_S4_MIN] <= s4 <= c[C_S4_MAX])
    out[12], out[13], out[14] = F1, F4, 1.0 if (ok != 0.0 and inside) else 0.0


@jit
def _end(x, a, T, out):
    """The state one step of length T after x (4,) under a (2,), into out (4,)."""
    for i in range(2):
        out[i] = x[i] + x[2 + i] * T + 0.5 * a[i] * T * T
        out[2 + i] = x[2 + i] + a[i] * T


@jit
def excess_kernel(c, f, lim, x, a, h, m):
    """The MPC's step excess (``MPCCueing.excess``) of a frictionless design: the largest
    fraction beyond a limit of the step of a (2,) from x (4,) over m samples of h.

    ``lim`` (8,): s_min (2), s_max (2), v_max (2), F_max (2). A stroke's excess weighs
    1e3 times (it is the harder limit)."""
    worst = -math.inf
    y = (0.0, 0.0, 0.0, 0.0)
    for i in range(m + 1):  # the m samples, then the step's end (strokes, speeds only)
        tau = h * i
        y = (
            x[0] + x[2] * tau + 0.5 * a[0] * tau * tau,
            x[1] + x[3] * tau + 0.5 * a[1] * tau * tau,
            x[2] + a[0] * tau,
            x[3] + a[1] * tau,
        )
        for j in range(2):
            w = lim[2 + j] - lim[j]
            worst = max(worst, 1e3 * (lim[j] - y[j]) / w, 1e3 * (y[j] - lim[2 + j]) / w)
            worst = max(worst, abs(y[2 + j]) / lim[4 + j] - 1.0)
        if i < m and worst <= 0.0:
            phi, th, ok = forward_q(c, f, y[0], y[1])
            if ok == 0.0:
                return math.inf
            F1, F4 = _force(c, pose_ext(c, phi, th), y[2], y[3], a[0], a[1], 1.0)
            worst = max(worst, abs(F1) / lim[6] - 1.0, abs(F4) / lim[7] - 1.0)
    return worst


@jit
def brake_kernel(c, f, lim, x, h, m, amax, fracs, out):
    """The MPC's brake (``MPCCueing.brake``): into out (2,) the step toward rest at the
    largest fraction of a_max in ``fracs`` that keeps every limit; False if none does."""
    dt = h * m
    for k in range(fracs.shape[0]):
        for i in range(2):
            b = fracs[k] * amax[i]
            out[i] = min(b, max(-b, -x[2 + i] / dt))
        if excess_kernel(c, f, lim, x, out, h, m) <= 0.0:
            return True
    return False


@jit
def certified_kernel(c, f, lim, x, a, h, m, amax, fracs, max_steps):
    """The MPC's certificate (``MPCCueing.certified``): the step of a (2,) from x keeps
    every limit and the brake stops from its end within them, step by step to rest."""
    if excess_kernel(c, f, lim, x, a, h, m) > 0.0:
        return False
    y = x.copy()
    b = a.copy()
    _end(x, a, h * m, y)
    z = y.copy()
    for _ in range(max_steps):
        if y[2] == 0.0 and y[3] == 0.0:
            return True
        if not brake_kernel(c, f, lim, y, h, m, amax, fracs, b):
            return False
        _end(y, b, h * m, z)
        y[:] = z
    return False
