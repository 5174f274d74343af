"""Rates and loads of the as-built mechanism (issue 17, ``docs/assembly.md``).

With the loop closure Phi(q, s) = 0 of :mod:`loadersim.mechanism.loop_closure` and
its Jacobian Phi_q in the velocity coordinates q_dot = (omega, v_O, psi2_dot,
psi3_dot), Phi_s = -E (E: the rows s1, s4 of the 8x8 identity),

    Phi_q q_dot  = E s_dot,
    Phi_q q_ddot = E s_ddot - gamma,   gamma = (d/dt Phi_q) q_dot,

where gamma is written out per constraint: for a joint pair
omega x (omega x rho) - psi_dot^2 a x (a x r), for a leg of unit vector e and length
l the centripetal term e . a_0 plus (|v|^2 - s_dot^2) / l, v the velocity of its
far end (``docs/assembly.md``).

The loads: rockers, cylinders and pistons are massless, so the constraint forces
are the Lagrange multipliers lambda of the eight equations, one square solve,

    Phi_q^T lambda = Q = (r_k x f + I eps + omega x I omega, f, 0, 0),
    f = m_p (a_Ok - g),  I = R I_p R^T,  r_k = O_k - O,

with lambda = (R_B2, R_B3, F1, F4): rows omega are the platform's moments about O,
rows v_O its forces, rows psi2, psi3 the rockers' moments about their hinge axes.
The forces follow :class:`loadersim.mechanism.reactions.JointReactions`: each is
the force of the joint on the *second* body of its pair (A2 frame on rocker 2,
B2 rocker 2 on the platform, C4 piston 4 on rocker 2, ...), base axes; an actuator
force is positive when it pushes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .dynamics import check_states
from .loop_closure import AssemblyPose, assembly_forward, chain_vectors, constraint_jacobian
from .parameters import GRAVITY

__all__ = ["AssemblyLoads", "AssemblyRates", "assembly_loads", "assembly_rates"]


@dataclass(frozen=True)
class AssemblyRates:
    """Velocities and accelerations of the as-built chain, shape (...).

    Attributes
    ----------
    omega, eps : ndarray, shape (..., 3) [rad/s, rad/s^2]
        Angular velocity and acceleration of the platform, base axes.
    v_origin, a_origin : ndarray, shape (..., 3) [m/s, m/s^2]
        Velocity and acceleration of the platform frame's origin O.
    rocker_rate, rocker_acc : ndarray, shape (..., 2) [rad/s, rad/s^2]
        psi_dot, psi_ddot of rockers 2 and 3 about their hinge axes.
    v_Ok, a_Ok : ndarray, shape (..., 3) [m/s, m/s^2]
        Velocity and acceleration of the cab's mass centre.
    """

    omega: np.ndarray
    eps: np.ndarray
    v_origin: np.ndarray
    a_origin: np.ndarray
    rocker_rate: np.ndarray
    rocker_acc: np.ndarray
    v_Ok: np.ndarray
    a_Ok: np.ndarray


@dataclass(frozen=True)
class AssemblyLoads:
    """Actuator forces and joint forces of the as-built chain, shape (...).

    Attributes
    ----------
    F : ndarray, shape (..., 2) [N]
        Actuator forces (F1, F4), positive when pushing.
    A1, A2, A3, A4, B1, B2, B3, C4 : ndarray, shape (..., 3) [N]
        Force of each joint on the second body of its pair (module docstring).
    moment_A2, moment_A3 : ndarray, shape (..., 3) [N m]
        Bearing moment of the revolute joint on rocker 2 (3) about A2 (A3),
        perpendicular to the hinge axis.
    rates : AssemblyRates
        The motion the loads belong to.
    """

    F: np.ndarray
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
    rates: AssemblyRates

    def magnitudes(self) -> dict[str, np.ndarray]:
        """|R| of each joint, shape (...) [N]."""
        names = ("A1", "A2", "A3", "A4", "B1", "B2", "B3", "C4")
        return {n: np.linalg.norm(getattr(self, n), axis=-1) for n in names}


def _dot(a, b):
    return np.einsum("ni,ni->n", a, b)


def _centripetal(w, r):
    """w x (w x r) of (n, 3) rates and arms."""
    return np.cross(w, np.cross(w, r))


def _state(asm, s, sd, sdd, pose, strict):
    """Flattened states, the solved pose's chain vectors and Phi_q."""
    (s, sd, sdd), shape = check_states((s, "s"), (sd, "sd"), (sdd, "sdd"))
    if pose is None:
        pose = assembly_forward(asm, s)
    elif not isinstance(pose, AssemblyPose):
        raise InputError("pose must be the AssemblyPose of assembly_forward at the same s")
    elif pose.s.size != s.size or not np.array_equal(pose.s.reshape(-1, 2), s):
        raise InputError(f"pose was solved at other lengths (shape {pose.s.shape}) than s")
    if strict:
        pose.raise_unassembled()
    n = s.shape[0]
    ok = pose.converged.reshape(n)
    R = pose.R.reshape(n, 3, 3)
    v = chain_vectors(asm, R, pose.origin.reshape(n, 3), pose.rocker.reshape(n, 2))
    J = constraint_jacobian(v)
    J[~ok] = np.nan  # an unassembled sample's rates and loads are NaN (strict=False)
    return s, sd, sdd, shape[:-1], v, J, R


def _rates(v, J, sd, sdd):
    """(q_dot, q_ddot), each (n, 8), and the flat AssemblyRates fields."""
    rhs = np.zeros((sd.shape[0], 8))
    rhs[:, 6:8] = sd
    qd = np.linalg.solve(J, rhs[..., None])[..., 0]
    w, vO, psd = qd[:, 0:3], qd[:, 3:6], qd[:, 6:8]
    a2, a3 = v.a2, v.a3
    gamma = np.empty_like(rhs)
    gamma[:, 0:3] = _centripetal(w, v.rho_B2) - psd[:, :1] ** 2 * np.cross(a2, np.cross(a2, v.r2))
    gamma[:, 3:6] = _centripetal(w, v.rho_B3) - psd[:, 1:] ** 2 * np.cross(a3, np.cross(a3, v.r3))
    vB1 = vO + np.cross(w, v.rho_B1)
    gamma[:, 6] = _dot(v.e1, _centripetal(w, v.rho_B1)) + (_dot(vB1, vB1) - sd[:, 0] ** 2) / v.l1
    vC4 = psd[:, :1] * np.cross(a2, v.c4)
    aC4_0 = psd[:, :1] ** 2 * np.cross(a2, np.cross(a2, v.c4))
    gamma[:, 7] = _dot(v.e4, aC4_0) + (_dot(vC4, vC4) - sd[:, 1] ** 2) / v.l4
    rhs[:, 6:8] = sdd
    qdd = np.linalg.solve(J, (rhs - gamma)[..., None])[..., 0]
    eps, aO = qdd[:, 0:3], qdd[:, 3:6]
    fields = dict(
        omega=w,
        eps=eps,
        v_origin=vO,
        a_origin=aO,
        rocker_rate=psd,
        rocker_acc=qdd[:, 6:8],
        v_Ok=vO + np.cross(w, v.rho_Ok),
        a_Ok=aO + np.cross(eps, v.rho_Ok) + _centripetal(w, v.rho_Ok),
    )
    return fields


def _shaped(fields, lead):
    return {k: x.reshape((*lead, *x.shape[1:])) for k, x in fields.items()}


def assembly_rates(asm, s, sd, sdd, *, pose=None, strict=True) -> AssemblyRates:
    """Velocities and accelerations of the as-built chain from the actuator motion.

    Phi_q q_dot = E s_dot and Phi_q q_ddot = E s_ddot - gamma (module docstring):
    two solves with the analytic Jacobian, no finite differences.

    Parameters
    ----------
    asm : Assembly
    s, sd, sdd : array-like, shape (..., 2) [m, m/s, m/s^2]
        Actuator lengths, rates and accelerations; they broadcast together.
    pose : AssemblyPose, optional
        :func:`~loadersim.mechanism.loop_closure.assembly_forward` at the same ``s``
        (not solved again); default None: solved here.
    strict : bool, default True
        Raise :class:`WorkspaceError` for the first sample the loop does not close
        at; with False such samples get NaN.

    Returns
    -------
    AssemblyRates
    """
    s, sd, sdd, lead, v, J, _ = _state(asm, s, sd, sdd, pose, strict)
    return AssemblyRates(**_shaped(_rates(v, J, sd, sdd), lead))


def assembly_loads(asm, s, sd, sdd, *, pose=None, strict=True) -> AssemblyLoads:
    """Actuator and joint forces of the as-built chain: Phi_q^T lambda = Q (module docstring).

    The platform (m_p, I_p about O_k, gravity ``G_Z``) carries all the mass, as in
    the paper's model; the links are massless and frictionless.

    Parameters
    ----------
    asm : Assembly
    s, sd, sdd : array-like, shape (..., 2) [m, m/s, m/s^2]
        Actuator lengths, rates and accelerations; they broadcast together.
    pose : AssemblyPose, optional
        The solved position problem at ``s`` (see :func:`assembly_rates`).
    strict : bool, default True
        As :func:`assembly_rates`.

    Returns
    -------
    AssemblyLoads
        Forces in the convention of :class:`loadersim.mechanism.reactions.JointReactions`.
    """
    s, sd, sdd, lead, v, J, R = _state(asm, s, sd, sdd, pose, strict)
    r = _rates(v, J, sd, sdd)
    w, eps = r["omega"], r["eps"]
    f = asm.mass * (r["a_Ok"] - GRAVITY)
    inertia = R @ asm.inertia @ np.swapaxes(R, -1, -2)
    Iw = np.einsum("nij,nj->ni", inertia, w)
    Q = np.zeros((s.shape[0], 8))
    Q[:, 0:3] = np.cross(v.rho_Ok, f) + np.einsum("nij,nj->ni", inertia, eps) + np.cross(w, Iw)
    Q[:, 3:6] = f
    lam = np.linalg.solve(np.swapaxes(J, -1, -2), Q[..., None])[..., 0]
    R_B2, R_B3, F = lam[:, 0:3], lam[:, 3:6], lam[:, 6:8]
    R_B1 = F[:, :1] * v.e1
    R_C4 = F[:, 1:] * v.e4
    out = dict(
        F=F,
        A1=R_B1,  # massless leg: the frame pushes the cylinder as the piston the platform
        A2=R_B2 - R_C4,
        A3=R_B3,
        A4=R_C4,
        B1=R_B1,
        B2=R_B2,
        B3=R_B3,
        C4=R_C4,
        moment_A2=np.cross(v.r2, R_B2) - np.cross(v.c4, R_C4),
        moment_A3=np.cross(v.r3, R_B3),
    )
    return AssemblyLoads(**_shaped(out, lead), rates=AssemblyRates(**_shaped(r, lead)))
