"""Joint reaction forces: the bearing loads of A1-A4, B1-B3 and C4 (beyond the paper).

The paper notes that in the middle position the actuators carry none of the cab's
weight and that elsewhere it is carried mainly by A2 and A3, and that the planar
design eases the load in C4 (section 2). This module gives those loads for any
motion, from Newton-Euler of each body once the actuator forces are known
(:func:`loadersim.mechanism.dynamics.inverse_dynamics`):

1. Each leg (cylinder + piston, slender, on the axis e = (P - A)/s): its moment
   about the frame joint A fixes the force at the far joint P across the axis,
   the piston's axial balance fixes it along the axis,

       R_P = (F + m_t (g - a_t) . e) e + e x H / s,
       H = sum_parts (c - A) x m (a - g) + (I_c + I_t) eps_leg,

   and Newton's law of the leg gives R_A = R_P + sum m (a - g). With massless legs
   R_P = F e and R_A = R_P: the force acts along the actuator.
2. The platform: with R_B1 known, the moment about B2 fixes R_B3 across the
   coupler B2B3; the component along the coupler (which B2 or B3 could carry alike)
   follows from rocker 3's moment about its axis (the revolute joint A3 carries no
   moment about x_r). Newton's law of the platform then gives R_B2.
3. The rockers: Newton-Euler about A2 (A3) gives the bearing force and the bearing
   moment, whose x_r component is zero (a check of the actuator forces).

Sign convention: each force is the one the joint exerts on the *second* body of
the pair of ``docs/design.md`` ("carried by" column): A1 frame on cylinder 1,
A2 frame on rocker 2, A3 frame on rocker 3, A4 frame on cylinder 4, C4 piston 4 on
rocker 2, B2 rocker 2 on the platform, B3 rocker 3 on the platform, B1 piston 1 on
the platform. All in base axes [N]. Friction in the actuators is internal to
them: the joints see the force without it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._core._blocks import block_slices
from .dynamics import (
    G_Z,
    DynamicsModel,
    LinkInertia,
    check_finite_results,
    check_states,
    check_workspace,
    forces_block,
    platform_torque,
    pose_block,
    rates_block,
    rocker_moment,
)
from .geometry import Mechanism

__all__ = ["JOINT_NAMES", "JointReactions", "joint_reactions"]

#: Joints whose forces :func:`joint_reactions` returns.
JOINT_NAMES = ("A1", "A2", "A3", "A4", "B1", "B2", "B3", "C4")

_G = np.array([0.0, 0.0, G_Z])


@dataclass(frozen=True)
class JointReactions:
    """Forces in the joints for a batch of states, shape (...).

    Attributes
    ----------
    A1, A2, A3, A4, B1, B2, B3, C4 : ndarray, shape (..., 3) [N]
        Force of each joint on the second body of its pair (module docstring),
        base axes.
    moment_A2, moment_A3 : ndarray, shape (..., 3) [N m]
        Bearing moment of the revolute joint on rocker 2 (3) about A2 (A3); its
        x_r component is zero up to rounding.
    F : ndarray, shape (..., 2) [N]
        The actuator forces (F1, F4) the loads belong to (no friction).
    """

    A1: np.ndarray
    A2: np.ndarray
    A3: np.ndarray
    A4: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    B3: np.ndarray
    C4: np.ndarray
    moment_A2: np.ndarray
    moment_A3: np.ndarray
    F: np.ndarray

    def magnitudes(self) -> dict[str, np.ndarray]:
        """|R| of each joint, shape (...) [N]: what a bearing is sized with."""
        return {n: np.linalg.norm(getattr(self, n), axis=-1) for n in JOINT_NAMES}


def _v(t):
    """Stack a component tuple (scalars broadcast) into shape (n, 3)."""
    n = max(np.size(c) for c in t)
    return np.stack([np.broadcast_to(np.asarray(c, float), (n,)) for c in t], axis=-1)


def _leg(e, s, sd, sdd, vP, aP, F, cyl, pis):
    """(R_P, R_A): force of the leg on its far joint's body, and of the frame on the leg."""
    ss = s[:, None]
    ed = (vP - sd[:, None] * e) / ss
    edd = (aP - sdd[:, None] * e - 2.0 * sd[:, None] * ed) / ss
    H = np.zeros_like(e)
    lin = np.zeros_like(e)  # sum m (a - g)
    axial = np.zeros_like(s)  # m_t (g - a_t) . e
    it = 0.0
    if cyl is not None:
        rel = cyl.distance * e
        acc = cyl.distance * edd
        H += np.cross(rel, cyl.mass * (acc - _G))
        lin += cyl.mass * (acc - _G)
        it += cyl.inertia
    if pis is not None:
        lever = (s - pis.distance)[:, None]
        rel = lever * e
        acc = sdd[:, None] * e + 2.0 * sd[:, None] * ed + lever * edd
        H += np.cross(rel, pis.mass * (acc - _G))
        lin += pis.mass * (acc - _G)
        axial = pis.mass * np.einsum("ni,ni->n", _G - acc, e)
        it += pis.inertia
    if it:
        H += it * np.cross(e, edd)
    R_P = (F + axial)[:, None] * e + np.cross(e, H) / ss
    return R_P, R_P + lin


def _rocker_frame(mech, rk, pivot, tip, r_yz):
    """Centre (rel. pivot) and inertia of a rocker at the pose of r = tip - pivot (y, z)."""
    P = mech.points
    r0 = np.array([P[tip][1] - P[pivot][1], P[tip][2] - P[pivot][2]])
    n2 = float(r0 @ r0)
    c = (r0[0] * r_yz[0] + r0[1] * r_yz[1]) / n2
    s = (r0[0] * r_yz[1] - r0[1] * r_yz[0]) / n2
    n = c.shape[0]
    Rx = np.zeros((n, 3, 3))
    Rx[:, 0, 0] = 1.0
    Rx[:, 1, 1] = c
    Rx[:, 1, 2] = -s
    Rx[:, 2, 1] = s
    Rx[:, 2, 2] = c
    rc = Rx @ (rk.centre - P[pivot])
    Ic = Rx @ rk.inertia @ np.swapaxes(Rx, -1, -2)
    return rc, Ic


def _rocker(mech, rk, pivot, tip, r_yz, psd, psdd, loads):
    """Bearing force and moment on a rocker from Newton-Euler about its pivot.

    ``loads``: list of (arm from pivot (n, 3), force on the rocker (n, 3)).
    """
    n = psd.shape[0]
    force = np.zeros((n, 3))
    moment = np.zeros((n, 3))
    for arm, f in loads:
        force -= f
        moment -= np.cross(arm, f)
    if rk is not None:
        rc, Ic = _rocker_frame(mech, rk, pivot, tip, r_yz)
        x = np.array([1.0, 0.0, 0.0])
        omega = psd[:, None] * x
        eps = psdd[:, None] * x
        a = np.cross(eps, rc) + np.cross(omega, np.cross(omega, rc))
        lin = rk.mass * (a - _G)
        force += lin
        Iw = np.einsum("nij,nj->ni", Ic, omega)
        moment += np.cross(rc, lin) + np.einsum("nij,nj->ni", Ic, eps) + np.cross(omega, Iw)
    return force, moment


def joint_reactions(
    mech: Mechanism, s, sd, sdd, *, links: LinkInertia | None = None
) -> JointReactions:
    """Forces in all joints for a motion, from Newton-Euler of each body.

    Parameters
    ----------
    mech : Mechanism
    s, sd, sdd : array-like, shape (..., 2)
        Actuator lengths [m], rates [m/s] and accelerations [m/s^2], inside the
        workspace; they broadcast against each other.
    links : LinkInertia, optional
        Link masses, as in :func:`loadersim.mechanism.dynamics.inverse_dynamics`; default
        massless (the paper's model).

    Returns
    -------
    JointReactions

    Raises
    ------
    InputError, WorkspaceError
        As :func:`loadersim.mechanism.dynamics.inverse_dynamics`.
    """
    (s, sd, sdd), shape = check_states((s, "s"), (sd, "sd"), (sdd, "sdd"))
    mdl = DynamicsModel(mech, links)
    n = s.shape[0]
    names = (*JOINT_NAMES, "moment_A2", "moment_A3")
    out = {k: np.empty((n, 3)) for k in names}
    F = np.empty((n, 2))
    ok = np.empty(n, dtype=bool)
    with np.errstate(invalid="ignore", divide="ignore"):
        for sl in block_slices(n):
            ok[sl], F[sl], res = _reactions_block(mech, mdl, s[sl], sd[sl], sdd[sl])
            for k in names:
                out[k][sl] = res[k]
    check_workspace(mech, s, ok, shape)
    check_finite_results([F, *out.values()], s, shape)
    lead = shape[:-1]
    out = {k: v.reshape(*lead, 3) for k, v in out.items()}
    return JointReactions(**out, F=F.reshape(*lead, 2))


def _reactions_block(mech, mdl, s, sd, sdd):
    """Joint forces of one block of states (1-D batch): (assembled, F, dict of (n, 3))."""
    lk = mdl.links
    p = pose_block(mdl.k, s[:, 0], s[:, 1])
    r = rates_block(p, sd[:, 0], sd[:, 1], sdd[:, 0], sdd[:, 1], legs=True)
    sdt, sddt = (sd[:, 0], sd[:, 1]), (sdd[:, 0], sdd[:, 1])
    F1, F4 = forces_block(mdl, p, r, sdt, sddt)
    F1 = np.broadcast_to(F1, s[:, 0].shape)
    F4 = np.broadcast_to(F4, s[:, 0].shape)
    # 1. Legs.
    e1, e4 = _v(p.e1), _v(p.e4)
    R_B1, R_A1 = _leg(
        e1, p.s1, sd[:, 0], sdd[:, 0], _v(r.vB1), _v(r.aB1), F1, lk.cylinder1, lk.piston1
    )
    R_C4, R_A4 = _leg(
        e4, p.s4, sd[:, 1], sdd[:, 1], _v(r.vC4), _v(r.aC4), F4, lk.cylinder4, lk.piston4
    )
    # 2. Platform: f = R_B1 + R_B2 + R_B3, with f = m (a - g); moments about B2.
    m = mdl.m
    rk, rb = _v(p.rk), _v(p.rb)
    yp = _v(p.yp)
    b23 = mdl.k.b23
    c = b23 * yp  # B3 - B2
    r_Op_B2 = 0.5 * c  # Op - B2
    f = m * (_v(r.a_Ok) - _G)
    tau = _v(platform_torque(mdl, p, r.omega, r.eps, True, True))
    T = np.cross(r_Op_B2 + rk, f) + tau - np.cross(r_Op_B2 + rb, R_B1)
    R_B3 = np.cross(T, c) / b23**2
    # Along the coupler: rocker 3's moment about x_r, cross2(r3, R_B3) = -M3.
    M3 = 0.0
    if mdl.r3 is not None:
        M3 = rocker_moment(mdl.r3, p.r3, r.psdd[1], True, True)
    r3y, r3z = p.r3
    lam = (-M3 - (r3y * R_B3[:, 2] - r3z * R_B3[:, 1])) / (r3y * p.sr - r3z * p.cr)
    R_B3 = R_B3 + lam[:, None] * yp
    R_B2 = f - R_B1 - R_B3
    # 3. Rockers: loads on rocker 2 are R_C4 (at C4) and -R_B2 (at B2); on rocker 3, -R_B3.
    zero = np.zeros_like(p.r2[0])
    arm2 = np.stack([zero, *p.r2], axis=-1)
    arm3 = np.stack([zero, *p.r3], axis=-1)
    arm4 = np.stack([zero, *p.r4], axis=-1)
    R_A2, M_A2 = _rocker(
        mech, lk.rocker2, "A2", "B2", p.r2, r.psd[0], r.psdd[0], [(arm4, R_C4), (arm2, -R_B2)]
    )
    R_A3, M_A3 = _rocker(mech, lk.rocker3, "A3", "B3", p.r3, r.psd[1], r.psdd[1], [(arm3, -R_B3)])
    out = {
        "A1": R_A1,
        "A2": R_A2,
        "A3": R_A3,
        "A4": R_A4,
        "B1": R_B1,
        "B2": R_B2,
        "B3": R_B3,
        "C4": R_C4,
        "moment_A2": M_A2,
        "moment_A3": M_A3,
    }
    return p.ok, np.stack([F1, F4], axis=-1), out
