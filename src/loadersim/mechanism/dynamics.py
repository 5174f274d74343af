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

Beyond the paper, each off by default and used from the design (``Mechanism.links``,
``.friction``) unless given (``links=``, ``friction=``; ``docs/dynamics.md``):

* :class:`LinkInertia`: masses and inertias of the rockers (rotating about x_r)
  and of the cylinders and pistons (slender, axisymmetric, on the actuator axis);
* :class:`Friction`: viscous and Coulomb friction in the actuators,
  F_fric = c s_dot + F_c sign(s_dot) (or F_c tanh(s_dot / v_s)).

In actuator space the equations of motion are M(s) s_ddot + h(s, s_dot) + g(s) +
F_fric(s_dot) = F, with M symmetric positive definite. The kernels work on
components (tuples of 1-D arrays) in blocks of samples, one code path for one
sample and for a million: the chain in :mod:`loadersim.mechanism.chain_blocks`, the
generalized force and G^T F = Q in :mod:`loadersim.mechanism.generalized_force`; this
module checks the input and runs them block by block.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._core._blocks import block_slices
from .._core._checks import check_array, check_mechanism
from ..errors import InputError, WorkspaceError
from .chain_blocks import pose_block, rates_block
from .generalized_force import (  # noqa: F401  (re-exported: their home before the split)
    DynamicsModel,
    forces_block,
    platform_torque,
    rocker_moment,
)
from .geometry import Mechanism
from .kinematics import Pose, check_strokes, raise_first, stroke_ok
from .parameters import (  # noqa: F401  (G_Z, GRAVITY re-exported)
    G_Z,
    GRAVITY,
    ActuatorPartInertia,
    Friction,
    LinkInertia,
    RockerInertia,
)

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


# ---------------------------------------------------------------------- drivers


#: Largest |s_dot| [m/s], |s_ddot| [m/s^2] and |F| [N] the dynamics take: far beyond
#: anything physical, and small enough that the squares of the rates, times the
#: mass, the inertia and the Jacobians of any plausible design (geometry.py's
#: ranges), stay far below float64's 1.8e308 even next to a singular pose.
MAX_RATE = 1e100
_UNITS = {"s": "m", "sd": "m/s", "sdd": "m/s^2", "F": "N"}


def split_pose(mech, s):
    """``(s, None)`` for actuator lengths, ``(pose.s, pose.planar_terms())`` for a Pose.

    A :class:`~loadersim.mechanism.kinematics.Pose` (from :func:`.kinematics.forward` or
    :func:`.kinematics.pose_from_angles`) carries the solved position problem; the
    dynamics use its terms instead of solving it again.
    """
    if not isinstance(s, Pose):
        return s, None
    if s.mech is not mech:
        raise InputError("the Pose was solved for another design than mech: pass that design")
    return s.s, s.planar_terms()


def flat_planar(planar, shape):
    """The Pose's terms broadcast to the states' shape[:-1] and flattened, or None."""
    if planar is None:
        return None
    return tuple(np.ascontiguousarray(np.broadcast_to(t, shape[:-1])).reshape(-1) for t in planar)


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


def _run(mech, links, s, sd, sdd, outputs, shape, nout=1, planar=None):
    """Loop over blocks: ``outputs(mdl, p, r, sd, sdd) -> nout (F1, F4) pairs``.

    ``planar``: a Pose's terms (:func:`split_pose`), flattened, or None to solve here.
    """
    check_mechanism(mech)
    check_strokes(mech, s)  # before computing: lengths far outside would overflow
    mdl = DynamicsModel(mech, links)
    n = s.shape[0]
    results = [np.empty((n, 2)) for _ in range(nout)]
    ok = np.empty(n, dtype=bool)
    with np.errstate(invalid="ignore", divide="ignore"):
        for sl in block_slices(n):
            sb, sdb, sddb = s[sl], sd[sl], sdd[sl]
            pl = None if planar is None else tuple(t[sl] for t in planar)
            p = pose_block(mdl.k, sb[:, 0], sb[:, 1], pl)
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
    s : array-like, shape (..., 2) [m], or Pose
        Actuator lengths (s1, s4), inside the workspace; or the
        :class:`~loadersim.mechanism.kinematics.Pose` of ``mech`` that
        :func:`~loadersim.mechanism.kinematics.forward` or ``pose_from_angles``
        returned, whose solved position problem is then used, not solved again.
    sd : array-like, shape (..., 2) [m/s]
        Actuator rates.
    sdd : array-like, shape (..., 2) [m/s^2]
        Actuator accelerations. s, sd and sdd broadcast against each other.
    links : LinkInertia, optional
        Masses of rockers, cylinders and pistons; default None: the design's
        (``mech.links``; None, massless, in the paper's and the reference design).
        ``LinkInertia()`` makes the links massless whatever the design has.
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
    s, planar = split_pose(mech, s)
    (s, sd, sdd), shape = check_states((s, "s"), (sd, "sd"), (sdd, "sdd"))
    (F,) = _run(
        mech,
        links,
        s,
        sd,
        sdd,
        lambda mdl, p, r, v, a: (forces_block(mdl, p, r, v, a),),
        shape,
        planar=flat_planar(planar, shape),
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
    kinematics. Parameters are those of :func:`inverse_dynamics` (``s`` may be a Pose).
    """
    s, planar = split_pose(mech, s)
    (s, sd, sdd), shape = check_states((s, "s"), (sd, "sd"), (sdd, "sdd"))

    def parts(mdl, p, r, v, a):
        return (
            forces_block(mdl, p, r, v, a, grav=True, inert=False, gyro=False),
            forces_block(mdl, p, r, v, a, grav=False, inert=True, gyro=False),
            forces_block(mdl, p, r, v, a, grav=False, inert=False, gyro=True),
        )

    Fg, Fi, Fw = (
        x.reshape(*shape[:-1], 2)
        for x in _run(mech, links, s, sd, sdd, parts, shape, 3, flat_planar(planar, shape))
    )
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
        Actuator lengths [m] (or a Pose, as in :func:`inverse_dynamics`) and rates [m/s].
    links : LinkInertia, optional
        As in :func:`inverse_dynamics`.
    """
    s, planar = split_pose(mech, s)
    (s, sd), shape = check_states((s, "s"), (sd, "sd"))
    planar = flat_planar(planar, shape)
    h, g, m0, m1 = _run(mech, links, s, sd, np.zeros_like(s), _space_blocks, shape, 4, planar)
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
    s : array-like, shape (..., 2) [m], or Pose (as in :func:`inverse_dynamics`)
    links : LinkInertia, optional
    """
    lengths, _ = split_pose(mech, s)
    lengths = check_array(lengths, "s", 2, max_abs=np.inf)  # strokes checked before computing
    return actuator_space_dynamics(mech, s, np.zeros_like(lengths), links=links).M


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
        Actuator lengths [m] (or a Pose, as in :func:`inverse_dynamics`) and rates [m/s].
    F : array-like, shape (..., 2) [N]
        Actuator forces, positive when pushing.
    links, friction : optional
        As in :func:`inverse_dynamics`. Coulomb friction with sign(s_dot) is 0 at
        s_dot = 0 (stiction is not modelled).

    Returns
    -------
    sdd : ndarray, shape (..., 2) [m/s^2]
    """
    lengths, _ = split_pose(mech, s)
    (lengths, sd, F), shape = check_states((lengths, "s"), (sd, "sd"), (F, "F"))
    # s as given (a Pose's terms are broadcast there), sd in the states' shape.
    d = actuator_space_dynamics(mech, s, sd.reshape(shape), links=links)
    rhs = F - d.h.reshape(-1, 2) - d.g.reshape(-1, 2)
    fr = design_friction(mech, friction)
    if fr is not None:
        rhs = rhs - fr.force(sd)
    M = d.M.reshape(-1, 2, 2)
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
