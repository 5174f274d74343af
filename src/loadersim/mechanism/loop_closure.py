"""The as-built position problem: Newton on the loop closure (issue 17, ``docs/assembly.md``).

The configuration q of an :class:`~loadersim.mechanism.assembly.Assembly` is the
platform's orientation R and origin O (the platform frame's origin, the as-built
midpoint of B2B3 at the reference configuration) and the rocker angles psi2, psi3
about the hinge axes a2, a3 (zero at the reference configuration). With the body
vectors of the reference configuration, b_P = P_0 - O_0 on the platform and
r_P = P_0 - A on a rocker, the eight loop-closure equations are

    Phi_B2 = O + R b_B2 - A2 - Rot(a2, psi2) r_B2 = 0           (3)
    Phi_B3 = O + R b_B3 - A3 - Rot(a3, psi3) r_B3 = 0           (3)
    Phi_1  = |O + R b_B1 - A1| - s1 = 0                         (1)
    Phi_4  = |A2 + Rot(a2, psi2) r_C4 - A4| - s4 = 0            (1)

Newton's step uses the analytic Jacobian Phi_q with respect to the velocity
coordinates (omega, v_O, psi2_dot, psi3_dot), omega the angular velocity in base
axes: the orientation is updated by a rotation vector on the left, R <- exp([dtheta]) R,
so R stays a rotation and no angle set meets a singularity. All samples are
solved at once (batched NumPy); a sample that does not converge is flagged, never
raised.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from .._core._checks import check_array
from ..errors import InputError, WorkspaceError
from .parameters import POINT_NAMES

__all__ = [
    "AssemblyPose",
    "assembly_forward",
    "chain_vectors",
    "constraint_jacobian",
    "constraint_residual",
    "euler_from_matrix",
    "rotation_from_vector",
]


def _skew(v):
    """[v]x of vectors (..., 3), shape (..., 3, 3)."""
    z = np.zeros(v.shape[:-1])
    return np.stack(
        [
            np.stack([z, -v[..., 2], v[..., 1]], -1),
            np.stack([v[..., 2], z, -v[..., 0]], -1),
            np.stack([-v[..., 1], v[..., 0], z], -1),
        ],
        -2,
    )


def rotation_from_vector(theta) -> np.ndarray:
    """exp([theta]x), Rodrigues' formula, for rotation vectors (..., 3) [rad], (..., 3, 3)."""
    angle = np.linalg.norm(theta, axis=-1)[..., None, None]
    K = _skew(theta)
    small = angle < 1e-8
    safe = np.where(small, 1.0, angle)
    # Series below 1e-8 rad: sin(x)/x = 1 - x^2/6, (1 - cos x)/x^2 = 1/2 - x^2/24, exact to 1e-17.
    a = np.where(small, 1.0 - angle**2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - angle**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    return np.eye(3) + a * K + b * (K @ K)


def _turn(axis, psi, v):
    """Rot(axis, psi) v for one unit axis (3,), angles (...) and one vector (3,), (..., 3)."""
    c = np.cos(psi)[..., None]
    s = np.sin(psi)[..., None]
    return v * c + np.cross(axis, v) * s + axis * (axis @ v) * (1.0 - c)


def euler_from_matrix(R):
    """(yaw, roll, pitch) of R = Rz(yaw) Rx(roll) Ry(pitch), each shape (...) [rad].

    The project's R = Rx(roll) Ry(pitch) has yaw = 0; its third row,
    (-cos roll sin pitch, sin roll, cos roll cos pitch), is that of any yaw.
    """
    roll = np.arctan2(R[..., 2, 1], np.hypot(R[..., 2, 0], R[..., 2, 2]))
    pitch = np.arctan2(-R[..., 2, 0], R[..., 2, 2])
    yaw = np.arctan2(-R[..., 0, 1], R[..., 1, 1])
    return yaw, roll, pitch


def chain_vectors(asm, R, origin, rocker):
    """Joint positions and lever arms of the configuration (R, O, psi), in base axes.

    Parameters
    ----------
    asm : Assembly
    R : ndarray, shape (n, 3, 3)
    origin : ndarray, shape (n, 3) [m]
    rocker : ndarray, shape (n, 2) [rad]

    Returns
    -------
    SimpleNamespace
        ``rho_P = R b_P`` (P in B1 B2 B3 Ok), the rockers' arms ``r2 = B2 - A2``,
        ``c4 = C4 - A2``, ``r3 = B3 - A3`` (rocker side), ``d1 = B1 - A1``,
        ``d4 = C4 - A4``, their lengths ``l1``, ``l4`` and unit vectors ``e1``, ``e4``,
        and the hinge axes ``a2``, ``a3``; each (n, 3) or (n,).
    """
    p, ax = asm.points, asm.axes
    v = SimpleNamespace(a2=ax["A2"], a3=ax["A3"], origin=origin)
    for n in ("B1", "B2", "B3", "Ok"):
        setattr(v, f"rho_{n}", np.einsum("nij,j->ni", R, p[n] - p["Op"]))
    v.r2 = _turn(v.a2, rocker[:, 0], p["B2"] - p["A2"])
    v.c4 = _turn(v.a2, rocker[:, 0], p["C4"] - p["A2"])
    v.r3 = _turn(v.a3, rocker[:, 1], p["B3"] - p["A3"])
    v.d1 = origin + v.rho_B1 - p["A1"]
    v.d4 = p["A2"] + v.c4 - p["A4"]
    v.l1 = np.linalg.norm(v.d1, axis=-1)
    v.l4 = np.linalg.norm(v.d4, axis=-1)
    v.e1 = v.d1 / v.l1[:, None]
    v.e4 = v.d4 / v.l4[:, None]
    return v


def constraint_residual(asm, v, s) -> np.ndarray:
    """Phi (n, 8) [m] of the chain vectors ``v``: rows B2 (3), B3 (3), s1, s4."""
    p = asm.points
    phi = np.empty((s.shape[0], 8))
    phi[:, 0:3] = v.origin + v.rho_B2 - p["A2"] - v.r2
    phi[:, 3:6] = v.origin + v.rho_B3 - p["A3"] - v.r3
    phi[:, 6] = v.l1 - s[:, 0]
    phi[:, 7] = v.l4 - s[:, 1]
    return phi


def constraint_jacobian(v) -> np.ndarray:
    """Phi_q (n, 8, 8): d Phi / d(omega, v_O, psi2_dot, psi3_dot) of the chain vectors ``v``.

    Rows B2, B3: [-[rho]x, I, -a x r]; row s1: [(rho_B1 x e1)^T, e1^T, 0, 0];
    row s4: [0, 0, e4 . (a2 x c4), 0]. The lengths enter with Phi_s = -I (rows s1, s4).
    """
    n = v.e1.shape[0]
    J = np.zeros((n, 8, 8))
    eye = np.eye(3)
    J[:, 0:3, 0:3] = -_skew(v.rho_B2)
    J[:, 0:3, 3:6] = eye
    J[:, 0:3, 6] = -np.cross(v.a2, v.r2)
    J[:, 3:6, 0:3] = -_skew(v.rho_B3)
    J[:, 3:6, 3:6] = eye
    J[:, 3:6, 7] = -np.cross(v.a3, v.r3)
    J[:, 6, 0:3] = np.cross(v.rho_B1, v.e1)
    J[:, 6, 3:6] = v.e1
    J[:, 7, 6] = np.einsum("ni,ni->n", v.e4, np.cross(v.a2, v.c4))
    return J


def _solve(J, rhs):
    """Batched solve; a singular sample gives NaN instead of failing the batch."""
    try:
        return np.linalg.solve(J, rhs[..., None])[..., 0]
    except np.linalg.LinAlgError:
        out = np.full(rhs.shape, np.nan)
        for i in range(J.shape[0]):
            try:
                out[i] = np.linalg.solve(J[i], rhs[i])
            except np.linalg.LinAlgError:
                pass
        return out


@dataclass(frozen=True, eq=False)
class AssemblyPose:
    """Solution of the as-built position problem for a batch of samples, shape ``(...)``.

    Attributes
    ----------
    R : ndarray, shape (..., 3, 3)
        Orientation of the platform in the base frame, R = Rz(yaw) Rx(roll) Ry(pitch).
    origin : ndarray, shape (..., 3) [m]
        O_p, the platform frame's origin (the as-built midpoint of B2B3 at the
        reference configuration), base frame.
    rocker : ndarray, shape (..., 2) [rad]
        Rocker angles (psi2, psi3) about the hinge axes a2, a3 from the reference
        configuration (right-handed about each axis).
    roll, pitch, yaw : ndarray, shape (...) [rad]
        Angles of R = Rz(yaw) Rx(roll) Ry(pitch); the nominal has yaw = 0 and the
        project's R = Rx(roll) Ry(pitch). yaw in (-pi, pi], roll in [-pi/2, pi/2].
    points : dict of str to ndarray, shape (..., 3) [m]
        Base-frame positions of ``A1 A2 A3 A4 B1 B2 B3 C4 Op Ok``; B2, B3 on the
        platform (they meet the rockers' to within ``residual``), C4 on rocker 2.
    s : ndarray, shape (..., 2) [m]
        The actuator lengths solved for.
    residual : ndarray, shape (...) [m]
        max |Phi| at the solution.
    converged : ndarray of bool, shape (...)
        residual <= tol within max_iter steps (NaN-free). False: the lengths cannot
        be assembled from the start point (out of reach, or another branch).
    condition : ndarray, shape (...)
        Condition number sigma_max / sigma_min of Phi_q (rows [m], columns [m/rad]
        and [1]): near 1/eps it is a singular pose, a "passive constraint" the joints
        cannot take without the actuators losing control of a direction.
    sigma_min : ndarray, shape (...) [m]
        The smallest singular value of Phi_q.
    iterations : int
        Newton steps taken (the most any sample needed).
    """

    R: np.ndarray
    origin: np.ndarray
    rocker: np.ndarray
    roll: np.ndarray
    pitch: np.ndarray
    yaw: np.ndarray
    points: dict
    s: np.ndarray
    residual: np.ndarray
    converged: np.ndarray
    condition: np.ndarray
    sigma_min: np.ndarray
    iterations: int

    @property
    def shape(self) -> tuple[int, ...]:
        return self.residual.shape

    def raise_unassembled(self) -> None:
        """Raise :class:`WorkspaceError` naming the first sample that did not converge."""
        bad = ~self.converged
        if not np.any(bad):
            return
        where = tuple(int(i) for i in np.argwhere(bad)[0])
        si = self.s[where]
        raise WorkspaceError(
            f"actuator lengths s1 = {si[0]:.6g} m, s4 = {si[1]:.6g} m"
            f"{f' at sample {where}' if where else ''} cannot be assembled by the as-built "
            f"mechanism (loop-closure residual {self.residual[where]:.3g} m after "
            f"{self.iterations} Newton steps); use lengths inside the workspace"
        )


def _start(asm, s, guess):
    """Start configuration (R, O, psi) for lengths s (..., 2), flattened to n samples."""
    n = int(np.prod(s.shape[:-1], dtype=int))
    if guess is not None:
        if not isinstance(guess, AssemblyPose):
            raise InputError("guess must be an AssemblyPose (a previous assembly_forward result)")
        shape = s.shape[:-1]
        try:
            R = np.broadcast_to(guess.R, (*shape, 3, 3))
            org = np.broadcast_to(guess.origin, (*shape, 3))
            psi = np.broadcast_to(guess.rocker, (*shape, 2))
        except ValueError:
            raise InputError(f"guess has shape {guess.shape}, s has {shape}") from None
        return R.reshape(n, 3, 3).copy(), org.reshape(n, 3).copy(), psi.reshape(n, 2).copy()
    mech = asm.nominal
    with np.errstate(all="ignore"):
        pose = mech.forward(s, strict=False)
    ok = pose.assembled.reshape(n)
    R = np.where(ok[:, None, None], pose.R.reshape(n, 3, 3), np.eye(3))
    pts = {k: v.reshape(n, 3) for k, v in pose.points.items()}
    org = np.where(ok[:, None], pts["Op"], mech.points["Op"])
    ref = mech.points
    psi = np.zeros((n, 2))
    for j, (a, b) in enumerate((("A2", "B2"), ("A3", "B3"))):
        r0 = ref[b] - ref[a]
        r = pts[b] - ref[a]
        cross = r0[1] * r[:, 2] - r0[2] * r[:, 1]  # x_r . (r0 x r): the nominal axis
        psi[:, j] = np.where(ok, np.arctan2(cross, r[:, 1:] @ r0[1:]), 0.0)
    return R, org, psi


def _newton(asm, s, R, org, psi, tol, max_iter):
    """Newton on the loop closure, in place on the samples not yet converged."""
    n = s.shape[0]
    res = np.full(n, np.inf)
    active = np.arange(n)
    steps = 0
    for it in range(max_iter + 1):
        v = chain_vectors(asm, R[active], org[active], psi[active])
        phi = constraint_residual(asm, v, s[active])
        r = np.abs(phi).max(axis=-1)
        res[active] = np.where(np.isfinite(r), r, np.inf)
        keep = np.isfinite(r) & (r > tol)
        active = active[keep]
        if active.size == 0 or it == max_iter:
            break
        d = _solve(constraint_jacobian(v)[keep], -phi[keep])
        R[active] = rotation_from_vector(d[:, 0:3]) @ R[active]
        org[active] += d[:, 3:6]
        psi[active] += d[:, 6:8]
        steps = it + 1
    return res, steps


def assembly_forward(asm, s, *, guess=None, tol=1e-12, max_iter=30) -> AssemblyPose:
    """Direct position problem of the as-built mechanism: actuator lengths -> pose.

    Newton's method on the eight loop-closure equations Phi(q, s) = 0 (module
    docstring) with the analytic Jacobian Phi_q: Phi_q dq = -Phi, then
    R <- exp([dtheta]x) R, O <- O + dO, psi <- psi + dpsi, for all samples at once.

    Parameters
    ----------
    asm : Assembly
    s : array-like, shape (..., 2) [m]
        Actuator lengths (s1, s4); the strokes are not checked.
    guess : AssemblyPose, optional
        Start configuration, broadcast to ``s.shape[:-1]`` (along a trajectory: the
        previous sample's solution). Default: the nominal design's closed form at
        the same s (:func:`loadersim.mechanism.kinematics.forward`), or the reference
        configuration where the nominal cannot be assembled.
    tol : float, default 1e-12 [m]
        Converged when max |Phi| <= tol.
    max_iter : int, default 30
        Newton steps at most.

    Returns
    -------
    AssemblyPose
        Non-convergence is flagged in ``converged``, never raised
        (:meth:`AssemblyPose.raise_unassembled` raises for the first such sample).

    Raises
    ------
    InputError
        If ``s`` is not numeric, not shaped (..., 2) or not finite, or the options
        are out of range.
    """
    if not getattr(type(asm), "is_assembly", False):
        raise InputError(f"asm must be an Assembly, got {type(asm).__name__}")
    s = check_array(s, "s", 2)
    if not (np.isfinite(tol) and tol > 0) or int(max_iter) != max_iter or max_iter < 0:
        raise InputError(f"tol must be > 0 and max_iter >= 0, got {tol!r}, {max_iter!r}")
    shape = s.shape[:-1]
    flat = s.reshape(-1, 2)
    R, org, psi = _start(asm, s, guess)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        res, steps = _newton(asm, flat, R, org, psi, tol, int(max_iter))
        v = chain_vectors(asm, R, org, psi)
        sv = np.linalg.svd(np.nan_to_num(constraint_jacobian(v)), compute_uv=False)
    converged = np.isfinite(res) & (res <= tol)
    yaw, roll, pitch = euler_from_matrix(R)
    p = asm.points
    pts = {n: np.broadcast_to(p[n], org.shape).copy() for n in ("A1", "A2", "A3", "A4")}
    for n in ("B1", "B2", "B3", "Ok"):
        pts[n] = org + getattr(v, f"rho_{n}")
    pts["C4"] = p["A2"] + v.c4
    pts["Op"] = org.copy()
    with np.errstate(divide="ignore"):
        cond = sv[:, 0] / sv[:, -1]

    def sh(x, *tail):
        return x.reshape((*shape, *tail))

    return AssemblyPose(
        R=sh(R, 3, 3),
        origin=sh(org, 3),
        rocker=sh(psi, 2),
        roll=sh(roll),
        pitch=sh(pitch),
        yaw=sh(yaw),
        points={n: sh(pts[n], 3) for n in POINT_NAMES},
        s=s.copy(),
        residual=sh(res),
        converged=sh(converged),
        condition=sh(cond),
        sigma_min=sh(sv[:, -1]),
        iterations=steps,
    )
