"""Compiled closed loop (Numba) of :func:`loadersim.control.servo.simulate`.

Controller, actuators, plant.

The plant is integrated in the generalized coordinates q = (roll, pitch): its
state is (q, q_dot) and, with a force lag, the actuator forces. The equations of
motion are the virtual work G^T F = Q (Eqs. 3.6-3.7, the formulas of
:mod:`loadersim.mechanism._kernels`, shared with the planner) solved for q_ddot:

    M_q(q) q_ddot = G^T (F_applied + F_stop - F_fric) - Q(q, q_dot, q_ddot = 0),

with M_q = m V^T V + E^T I E the generalized mass matrix (V = d v_Ok / d q_dot,
E = d omega / d q_dot) and Q at q_ddot = 0 the gravity, centripetal, Coriolis and
gyroscopic terms; the 2x2 system is solved by Cramer's rule (M_q is SPD). The
lengths s(q) (closed-form inverse problem) and rates s_dot = G q_dot are what the
sensors see.
The reference implementation in :mod:`loadersim.control.servo` integrates the same loop in
actuator space with :func:`loadersim.mechanism.dynamics.forward_dynamics`; the two are
tested against each other.

Integrator: classical 4th-order Runge-Kutta, ``nsub`` fixed sub-steps per control
period, the command held (zero-order hold) over the period.
"""

from __future__ import annotations

import math

import numpy as np

from ..mechanism._design_vector import (
    C_S1_MAX,
    C_S1_MIN,
    C_S4_MAX,
    C_S4_MIN,
    constants,
    fk_constants,
    jit,
)
from ..mechanism._kernels import (
    forces_kernel,
    forward_q,
    genforces,
    mass_q,
    pose_ext,
    pose_kernel,
    sdd_kernel,
)

__all__ = [
    "constants",
    "control_period",
    "fk_constants",
    "inverse_dynamics_s",
    "plant_accelerations",
    "run_loop",
]

# Indices of the plant parameters ``pp``.
P_KSTOP, P_CSTOP, P_CV1, P_CV4, P_CC1, P_CC4, P_VS, P_LAG = range(8)
P_FMAX1, P_FMAX4, P_SAT, P_CONT, P_FF = range(8, 13)
N_PP = 13


@jit
def _stop(s, sd, lo, hi, k, cdamp):
    """One-sided spring-damper beyond the stroke [lo, hi]; pushes back only."""
    if s > hi:
        return min(-(k * (s - hi) + cdamp * sd), 0.0)
    if s < lo:
        return max(k * (lo - s) - cdamp * sd, 0.0)
    return 0.0


@jit
def _friction(sd, cv, cc, vs):
    if vs > 0.0:
        return cv * sd + cc * math.tanh(sd / vs)
    sg = 0.0
    if sd > 0.0:
        sg = 1.0
    elif sd < 0.0:
        sg = -1.0
    return cv * sd + cc * sg


#: The actuator friction law of the design (Friction.force), compiled: the live planner's.
friction_force = _friction


def friction_vector(friction) -> np.ndarray:
    """The friction of the compiled kernels, (5,): viscous 1, 4 [N s/m], Coulomb 1, 4 [N],
    velocity scale [m/s] (0: the sign law); zeros for None (frictionless)."""
    fr = np.zeros(5)
    if friction is not None:
        fr[0:2], fr[2:4] = friction.viscous, friction.coulomb
        fr[4] = friction.velocity_scale or 0.0
    return fr


@jit
def _desired(rows, t0, inv_dt, t, j):
    """Column j of the plan rows at t, interpolated as Controller.desired does."""
    n = rows.shape[0]
    x = (t - t0) * inv_dt
    if x <= 0.0:
        return rows[0, j]
    if x >= n - 1:
        return rows[n - 1, j]
    i = int(x)
    w = x - i
    return rows[i, j] + w * (rows[i + 1, j] - rows[i, j])


@jit
def _saturate(F, fmax, on):
    if on and F > fmax:
        return fmax, 1.0
    if on and F < -fmax:
        return -fmax, 1.0
    return F, 0.0


@jit
def _law(g, pp, rows, t0, inv_dt, t, s1, s4, v1, v4):
    """PD law on the true state (continuous-time control), with feed-forward if on."""
    F1 = g[0] * (_desired(rows, t0, inv_dt, t, 0) - s1) + g[2] * (
        _desired(rows, t0, inv_dt, t, 2) - v1
    )
    F4 = g[1] * (_desired(rows, t0, inv_dt, t, 1) - s4) + g[3] * (
        _desired(rows, t0, inv_dt, t, 3) - v4
    )
    if pp[P_FF] != 0.0:
        F1 += _desired(rows, t0, inv_dt, t, 4)
        F4 += _desired(rows, t0, inv_dt, t, 5)
    return F1, F4


@jit
def _core(c, pp, phi, th, phd, thd, fa1, fa4, u1, u4):
    """Time derivative of the state (q, q_dot, F_act) under the command u."""
    P = pose_kernel(c, phi, th)
    sd1 = P[3] * phd + P[4] * thd
    sd4 = P[5] * phd
    lag = pp[P_LAG]
    if lag > 0.0:
        F1, F4 = fa1, fa4
        dfa1 = lag * (u1 - fa1)
        dfa4 = lag * (u4 - fa4)
    else:
        F1, F4 = u1, u4
        dfa1 = 0.0
        dfa4 = 0.0
    k, cd = pp[P_KSTOP], pp[P_CSTOP]
    F1 += _stop(P[1], sd1, c[C_S1_MIN], c[C_S1_MAX], k, cd) - _friction(
        sd1, pp[P_CV1], pp[P_CC1], pp[P_VS]
    )
    F4 += _stop(P[2], sd4, c[C_S4_MIN], c[C_S4_MAX], k, cd) - _friction(
        sd4, pp[P_CV4], pp[P_CC4], pp[P_VS]
    )
    # M_q q_ddot = G^T F - Q(q, q_dot, q_ddot = 0)
    b0, b1 = genforces(c, P, phd, thd, 0.0, 0.0, 1.0)
    m00, m01, m11 = mass_q(c, P)
    r0 = P[3] * F1 + P[5] * F4 - b0
    r1 = P[4] * F1 - b1
    idet = 1.0 / (m00 * m11 - m01 * m01)
    phdd = (m11 * r0 - m01 * r1) * idet
    thdd = (m00 * r1 - m01 * r0) * idet
    if P[0] == 0.0:
        phdd = math.nan
    return phd, thd, phdd, thdd, dfa1, dfa4


@jit
def _rhs(c, pp, g, rows, t0, inv_dt, t, phi, th, phd, thd, fa1, fa4, u1, u4):
    """_core under the held command u, or (continuous control) under the law at (t, state)."""
    if pp[P_CONT] != 0.0:
        P = pose_kernel(c, phi, th)
        sd1 = P[3] * phd + P[4] * thd
        sd4 = P[5] * phd
        u1, u4 = _law(g, pp, rows, t0, inv_dt, t, P[1], P[2], sd1, sd4)
        sat = pp[P_SAT] != 0.0
        u1, _ = _saturate(u1, pp[P_FMAX1], sat)
        u4, _ = _saturate(u4, pp[P_FMAX4], sat)
    return _core(c, pp, phi, th, phd, thd, fa1, fa4, u1, u4)


@jit
def inverse_dynamics_s(c, f, s, sd, sdd, fr, out):
    """Actuator forces (Eq. 3.7) of states (s, s_dot, s_ddot), each (n, 2), into out (n, 2).

    Forward problem to q, q_dot = G^-1 s_dot, q_ddot = G^-1 (s_ddot - s_ddot(q_ddot = 0)),
    then F = G^-T Q; plus friction ``fr`` = (c1, c4, Fc1, Fc4, v_s). Returns the
    number of states that could not be assembled (their forces are NaN).
    """
    bad = 0
    for i in range(s.shape[0]):
        phi, th, ok = forward_q(c, f, s[i, 0], s[i, 1])
        P = pose_ext(c, phi, th)
        g10, g11, g40 = P[3], P[4], P[5]
        phd = sd[i, 1] / g40
        thd = (sd[i, 0] - g10 * phd) / g11
        b1, b4 = sdd_kernel(c, P, phd, thd, 0.0, 0.0)
        phdd = (sdd[i, 1] - b4) / g40
        thdd = (sdd[i, 0] - b1 - g10 * phdd) / g11
        F1, F4 = forces_kernel(c, P, phd, thd, phdd, thdd, 1.0)
        out[i, 0] = F1 + _friction(sd[i, 0], fr[0], fr[2], fr[4])
        out[i, 1] = F4 + _friction(sd[i, 1], fr[1], fr[3], fr[4])
        if ok == 0.0:
            out[i, 0] = math.nan
            out[i, 1] = math.nan
            bad += 1
    return bad


@jit
def _quantize(x, r):
    if r > 0.0:
        return math.floor(x / r + 0.5) * r
    return x


@jit
def _reference(rows, t0, inv_dt, t, out):
    """Desired s1, s4 [m] and sd1, sd4 [m/s] at t [s]; also written into ``out`` (4,)."""
    r1 = _desired(rows, t0, inv_dt, t, 0)
    r4 = _desired(rows, t0, inv_dt, t, 1)
    v1 = _desired(rows, t0, inv_dt, t, 2)
    v4 = _desired(rows, t0, inv_dt, t, 3)
    out[0] = r1
    out[1] = r4
    out[2] = v1
    out[3] = v4
    return r1, r4, v1, v4


@jit
def _sampled_law(g, pp, rows, t0, inv_dt, t, noise, res, s1, s4, sd1, sd4, r1, r4, v1, v4):
    """PD (+ feed-forward) law on the quantized, noisy measurements of one sample.

    ``noise`` (4,) and ``res`` (4,) are the sample's sensor noise and the resolutions
    of s1, s4 [m], sd1, sd4 [m/s]. Returns the errors e1, e4 [m] and the forces F1, F4
    [N] before the integral term.
    """
    m1 = _quantize(s1 + noise[0], res[0])
    m4 = _quantize(s4 + noise[1], res[1])
    md1 = _quantize(sd1 + noise[2], res[2])
    md4 = _quantize(sd4 + noise[3], res[3])
    e1 = r1 - m1
    e4 = r4 - m4
    F1 = g[0] * e1 + g[2] * (v1 - md1)
    F4 = g[1] * e4 + g[3] * (v4 - md4)
    if pp[P_FF] != 0.0:
        F1 += _desired(rows, t0, inv_dt, t, 4)
        F4 += _desired(rows, t0, inv_dt, t, 5)
    return e1, e4, F1, F4


@jit
def _rk4_period(c, pp, g, rows, t0, inv_dt, t, h, nsub, phi, th, phd, thd, fa1, fa4, u1, u4):
    """Integrate the plant over one control period from t [s]: ``nsub`` RK4 steps of h [s].

    The commands u1, u4 [N] are held. Returns the new phi, th [rad], phd, thd
    [rad/s], fa1, fa4 [N].
    """
    for j in range(nsub):
        ts = t + j * h
        k1 = _rhs(c, pp, g, rows, t0, inv_dt, ts, phi, th, phd, thd, fa1, fa4, u1, u4)
        hh = 0.5 * h
        k2 = _rhs(
            c, pp, g, rows, t0, inv_dt, ts + hh,
            phi + hh * k1[0], th + hh * k1[1], phd + hh * k1[2], thd + hh * k1[3],
            fa1 + hh * k1[4], fa4 + hh * k1[5], u1, u4,
        )  # fmt: skip
        k3 = _rhs(
            c, pp, g, rows, t0, inv_dt, ts + hh,
            phi + hh * k2[0], th + hh * k2[1], phd + hh * k2[2], thd + hh * k2[3],
            fa1 + hh * k2[4], fa4 + hh * k2[5], u1, u4,
        )  # fmt: skip
        k4 = _rhs(
            c, pp, g, rows, t0, inv_dt, ts + h,
            phi + h * k3[0], th + h * k3[1], phd + h * k3[2], thd + h * k3[3],
            fa1 + h * k3[4], fa4 + h * k3[5], u1, u4,
        )  # fmt: skip
        w = h / 6.0
        phi += w * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
        th += w * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
        phd += w * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
        thd += w * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3])
        fa1 += w * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4])
        fa4 += w * (k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5])
    return phi, th, phd, thd, fa1, fa4


@jit
def control_period(c, pp, g, rows, t0, inv_dt, t, period, nsub, noise, res, y, z, outs, k, last):
    """One control instant t [s] and the period after it: the body of :func:`run_loop`.

    Reads the plant state ``y`` (6,) at t (phi, theta [rad], phi_dot, theta_dot
    [rad/s], F_act1, F_act4 [N]), writes row k of the outputs ``outs`` (the nine
    arrays out_q ... out_sat of :func:`run_loop`), updates the integrals ``z`` (2,)
    [m s] and, unless ``last``, advances ``y`` in place to t + period. ``noise`` (4,)
    is this instant's sensor noise; the other arguments are :func:`run_loop`'s.

    Returns
    -------
    status : int, 0 ok; 1 the plant at t left the assembly region or is non-finite
        (nothing written); 2 it became non-finite over the period.
    """
    out_q, out_qd, out_s, out_sd, out_ref, out_fcmd, out_f, out_stop, out_sat = outs
    phi, th, phd, thd, fa1, fa4 = y[0], y[1], y[2], y[3], y[4], y[5]
    P = pose_kernel(c, phi, th)
    if P[0] == 0.0 or not (math.isfinite(phi) and math.isfinite(th)):
        return 1
    s1, s4 = P[1], P[2]
    sd1 = P[3] * phd + P[4] * thd
    sd4 = P[5] * phd
    out_q[k, 0] = phi
    out_q[k, 1] = th
    out_qd[k, 0] = phd
    out_qd[k, 1] = thd
    out_s[k, 0] = s1
    out_s[k, 1] = s4
    out_sd[k, 0] = sd1
    out_sd[k, 1] = sd4
    r1, r4, v1, v4 = _reference(rows, t0, inv_dt, t, out_ref[k])
    if pp[P_CONT] != 0.0:
        F1, F4 = _law(g, pp, rows, t0, inv_dt, t, s1, s4, sd1, sd4)
    else:
        e1, e4, F1, F4 = _sampled_law(
            g, pp, rows, t0, inv_dt, t, noise, res, s1, s4, sd1, sd4, r1, r4, v1, v4
        )
        if g[4] != 0.0 or g[5] != 0.0:
            z[0] = min(max(z[0] + e1 * period, -g[6]), g[6])
            z[1] = min(max(z[1] + e4 * period, -g[7]), g[7])
            F1 += g[4] * z[0]
            F4 += g[5] * z[1]
    out_fcmd[k, 0] = F1
    out_fcmd[k, 1] = F4
    sat_on = pp[P_SAT] != 0.0
    u1, sa1 = _saturate(F1, pp[P_FMAX1], sat_on)
    u4, sa4 = _saturate(F4, pp[P_FMAX4], sat_on)
    out_sat[k, 0] = sa1
    out_sat[k, 1] = sa4
    lag = pp[P_LAG] > 0.0
    out_f[k, 0] = fa1 if lag else u1
    out_f[k, 1] = fa4 if lag else u4
    out_stop[k, 0] = _stop(s1, sd1, c[C_S1_MIN], c[C_S1_MAX], pp[P_KSTOP], pp[P_CSTOP])
    out_stop[k, 1] = _stop(s4, sd4, c[C_S4_MIN], c[C_S4_MAX], pp[P_KSTOP], pp[P_CSTOP])
    if last:
        return 0
    y[0], y[1], y[2], y[3], y[4], y[5] = _rk4_period(
        c, pp, g, rows, t0, inv_dt, t, period / nsub, nsub, phi, th, phd, thd, fa1, fa4, u1, u4
    )
    if not (math.isfinite(y[2]) and math.isfinite(y[3])):
        return 2
    return 0


@jit
def run_loop(
    c, pp, g, rows, t0, inv_dt, period, n_ctrl, nsub, y0, noise, res,
    out_q, out_qd, out_s, out_sd, out_ref, out_fcmd, out_f, out_stop, out_sat,
):  # fmt: skip
    """Run the closed loop for n_ctrl control periods; fill the outputs at t_k = t0 + k T.

    Parameters (all float64 arrays unless said)
    ----------
    c : design constants of the plant (:func:`constants`, ``DESIGN_LAYOUT``).
    pp : (13,) plant settings (indices P_*).
    g : (8,) kp1, kp4, kd1, kd4, ki1, ki4, zmax1, zmax4 (integral clamps [m s]).
    rows : (n, 6) plan rows s1, s4, sd1, sd4, Fff1, Fff4 on its uniform time base.
    t0, inv_dt : float, the plan's first time [s] and 1 / its step [1/s].
    period : float, control period T [s]; n_ctrl, nsub : int.
    y0 : (6,) initial phi, theta, phi_dot, theta_dot, F_act1, F_act4.
    noise : (n_ctrl + 1, 4) sensor noise; res : (4,) sensor resolutions.
    out_* : (n_ctrl + 1, 2) outputs; out_ref (n_ctrl + 1, 4) desired s, sd.

    Each period is :func:`control_period` (the virtual platform steps the same one).

    Returns
    -------
    status : int, 0 ok, 1 the plant left the assembly region or became non-finite.
    k : int, the control step reached.
    """
    y = y0.copy()
    z = np.zeros(2)
    outs = (out_q, out_qd, out_s, out_sd, out_ref, out_fcmd, out_f, out_stop, out_sat)
    for k in range(n_ctrl + 1):
        t = t0 + k * period
        status = control_period(
            c, pp, g, rows, t0, inv_dt, t, period, nsub, noise[k], res, y, z, outs, k, k == n_ctrl
        )
        if status != 0:
            return 1, k + status - 1
    return 0, n_ctrl


def plant_accelerations(c, pp, q, qd, F):
    """q_ddot of the plant under applied forces (tests): shape (n, 2) each, no controller."""
    n = q.shape[0]
    out = np.empty((n, 2))
    _accel_many(
        c, pp, np.ascontiguousarray(q), np.ascontiguousarray(qd), np.ascontiguousarray(F), out
    )
    return out


@jit
def _accel_many(c, pp, q, qd, F, out):
    g = np.zeros(8)
    rows = np.zeros((2, 6))
    for i in range(q.shape[0]):
        d = _rhs(
            c,
            pp,
            g,
            rows,
            0.0,
            1.0,
            0.0,
            q[i, 0],
            q[i, 1],
            qd[i, 0],
            qd[i, 1],
            0.0,
            0.0,
            F[i, 0],
            F[i, 1],
        )
        out[i, 0] = d[2]
        out[i, 1] = d[3]
