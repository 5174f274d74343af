"""Closed-form position problems of the 2-DOF platform (the paper's Fig. 2, Eq. 3.1).

Direct problem, actuator lengths s = (s1, s4) -> orientation (roll, pitch):

1. s4 fixes rocker 2: C4 is the intersection of the circle about A2 of radius
   c2 = |A2C4| and the circle about A4 of radius s4, in the plane of the four-bar.
   B2 is carried rigidly by rocker 2.
2. The four-bar A2B2B3A3 fixes the coupler: B3 is the intersection of the circle
   about A3 of radius d3 and the circle about B2 of radius b23. The unit vector
   y_p = B2B3 / b23 = (0, cos roll, sin roll) gives the roll angle.
3. s1 fixes the turn of the platform about y_p: B1 = Op + R b with
   R = Rx(roll) Ry(pitch) and |B1 - A1| = s1 reduce to
   A cos(pitch) + B sin(pitch) = C, solved without trigonometry for (cos, sin).

The inverse problem runs the same chain backwards. Every intersection takes the
root continuous with the reference pose (``docs/conventions.md``). All functions
take arrays of shape ``(..., 2)`` and loop over no samples.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from types import SimpleNamespace
from typing import Protocol

import numpy as np

from .._core._blocks import block_slices
from .._core._checks import check_array, check_mechanism
from ..errors import WorkspaceError
from .parameters import POINT_NAMES

__all__ = ["Pose", "forward", "inverse", "pose_from_angles"]


class Design(Protocol):
    """What the position problems read of a design (a
    :class:`loadersim.mechanism.geometry.Mechanism`).

    The design's class imports this module for its ``forward`` and ``inverse``
    methods, so this module does not import it back, not even for annotations (the
    import graph has no cycle, docs/architecture.md): it names the design by the three
    attributes it reads. :func:`loadersim._core._checks.check_mechanism` still refuses
    anything but a design at the public entries.

    Attributes
    ----------
    points : mapping of str to ndarray, shape (3,) [m]
        The joint centres at the reference pose (``POINT_NAMES``).
    stroke : ndarray, shape (2, 2) [m]
        Rows actuators 1 and 4, columns (min, max).
    _k : SimpleNamespace
        The closed form's constants (:func:`loadersim.mechanism.closed_form.derive_constants`).
    """

    points: Mapping[str, np.ndarray]
    _k: SimpleNamespace

    @property
    def stroke(self) -> np.ndarray: ...


@dataclass(frozen=True, eq=False)
class Pose:
    """Configuration of the platform for a batch of samples, shape ``(...)``.

    Attributes
    ----------
    mech : Mechanism
        The design the configuration is of.
    roll, pitch : ndarray, shape (...) [rad]
        R = Rx(roll) @ Ry(pitch).
    s : ndarray, shape (..., 2) [m]
        Actuator lengths (s1, s4).
    valid : ndarray of bool, shape (...)
        True where the lengths can be assembled and lie within the strokes. With
        ``strict=True`` (the default) it is all True; elsewhere the angles are NaN.
    assembled : ndarray of bool, shape (...)
        True where the configuration can be assembled (strokes not considered).
    """

    mech: Design
    roll: np.ndarray
    pitch: np.ndarray
    s: np.ndarray
    valid: np.ndarray
    assembled: np.ndarray
    # Planar intermediates (y, z components in the plane x = x0), shape (...).
    _cr: np.ndarray
    _sr: np.ndarray
    _cp: np.ndarray
    _sp: np.ndarray
    _C4: tuple[np.ndarray, np.ndarray]
    _B2: tuple[np.ndarray, np.ndarray]

    @property
    def shape(self) -> tuple[int, ...]:
        return self.roll.shape

    def planar_terms(self) -> tuple[np.ndarray, ...]:
        """The direct problem's intermediates, as :func:`forward_block` returns them.

        Returns
        -------
        tuple of ndarray, each shape (...)
            ``(cos roll, sin roll, cos pitch, sin pitch, C4_y, C4_z, B2_y, B2_z,
            assembled)``, C4 and B2 in the plane x = x0 [m]: the dynamics take them
            from a Pose instead of solving the position problem again.
        """
        return (self._cr, self._sr, self._cp, self._sp, *self._C4, *self._B2, self.assembled)

    @cached_property
    def q(self) -> np.ndarray:
        """(roll, pitch), shape (..., 2) [rad]."""
        return np.stack([self.roll, self.pitch], axis=-1)

    @cached_property
    def R(self) -> np.ndarray:
        """Orientation of the platform in the base frame, Rx(roll) Ry(pitch), shape (..., 3, 3).

        Its columns are x_p, y_p, z_p in base coordinates (Eq. 3.1).
        """
        return rotation_matrix(self._cr, self._sr, self._cp, self._sp)

    @cached_property
    def points(self) -> dict[str, np.ndarray]:
        """Base-frame positions of ``A1 A2 A3 A4 B1 B2 B3 C4 Op Ok``, each shape (..., 3) [m]."""
        k = self.mech._k
        shape = self.shape
        x0 = np.full(shape, k.x0)

        def planar(y, z):
            return np.stack([x0, y, z], axis=-1)

        b2y, b2z = self._B2
        b3y, b3z = b2y + k.b23 * self._cr, b2z + k.b23 * self._sr
        opy, opz = 0.5 * (b2y + b3y), 0.5 * (b2z + b3z)
        Op = planar(opy, opz)
        R = self.R
        out = {}
        for n in ("A1", "A2", "A3", "A4"):
            out[n] = np.broadcast_to(self.mech.points[n], (*shape, 3)).copy()
        out["B1"] = Op + R @ k.b
        out["B2"] = planar(b2y, b2z)
        out["B3"] = planar(b3y, b3z)
        out["C4"] = planar(*self._C4)
        out["Op"] = Op
        out["Ok"] = Op + R @ k.kvec
        return {n: out[n] for n in POINT_NAMES}


def rotation_matrix(cr, sr, cp, sp) -> np.ndarray:
    """Rx(roll) @ Ry(pitch) from the cosines and sines, shape (..., 3, 3)."""
    cr, sr, cp, sp = np.broadcast_arrays(cr, sr, cp, sp)
    R = np.empty((*cr.shape, 3, 3))
    R[..., 0, 0] = cp
    R[..., 0, 1] = 0.0
    R[..., 0, 2] = sp
    R[..., 1, 0] = sr * sp
    R[..., 1, 1] = cr
    R[..., 1, 2] = -sr * cp
    R[..., 2, 0] = -cr * sp
    R[..., 2, 1] = sr
    R[..., 2, 2] = cr * cp
    return R


def _intersect(p0y, p0z, r0sq, p1y, p1z, r1sq, sign):
    """Intersection of circle (p0, r0) and circle (p1, r1) in the plane; root side ``sign``.

    Returns the point (y, z) and h^2 (negative where the circles do not meet).
    """
    dy = p1y - p0y
    dz = p1z - p0z
    L2 = dy * dy + dz * dz
    L = np.sqrt(L2)
    a = (r0sq - r1sq + L2) / (2.0 * L)
    h2 = r0sq - a * a
    h = sign * np.sqrt(np.maximum(h2, 0.0))
    ey = dy / L
    ez = dz / L
    return p0y + a * ey - h * ez, p0z + a * ez + h * ey, h2


def forward_block(k, s1, s4):
    """Direct position problem on 1-D arrays; returns the planar intermediates."""
    # 1. Rocker 2 from s4: C4 on circle(A2, c2) and circle(A4, s4).
    c4y, c4z, h2c = _intersect(k.A2[0], k.A2[1], k.c2**2, k.A4[0], k.A4[1], s4 * s4, k.sig_c)
    cy = c4y - k.A2[0]
    cz = c4z - k.A2[1]
    b2y = k.A2[0] + k.alpha * cy - k.beta * cz
    b2z = k.A2[1] + k.alpha * cz + k.beta * cy
    # 2. Four-bar: B3 on circle(B2, b23) and circle(A3, d3); y_p = (cos roll, sin roll).
    b3y, b3z, h23 = _intersect(b2y, b2z, k.b23**2, k.A3[0], k.A3[1], k.d3**2, k.sig_3)
    cr = (b3y - b2y) / k.b23
    sr = (b3z - b2z) / k.b23
    # 3. Pitch from s1: A cos + B sin = C with u = Rx(roll)^T (A1 - Op).
    vx = k.A1[0] - k.x0
    vy = k.A1[1] - 0.5 * (b2y + b3y)
    vz = k.A1[2] - 0.5 * (b2z + b3z)
    uy = cr * vy + sr * vz
    uz = cr * vz - sr * vy
    b = k.b
    A = vx * b[0] + uz * b[2]
    B = vx * b[2] - uz * b[0]
    C = 0.5 * (b @ b + vx * vx + vy * vy + vz * vz - s1 * s1) - uy * b[1]
    rho2 = A * A + B * B
    kk2 = rho2 - C * C
    kk = k.sig_1 * np.sqrt(np.maximum(kk2, 0.0))
    cp = (A * C - B * kk) / rho2
    sp = (B * C + A * kk) / rho2
    ok = (h2c >= 0.0) & (h23 >= 0.0) & (kk2 >= 0.0)
    return cr, sr, cp, sp, c4y, c4z, b2y, b2z, ok


def stroke_ok(mech: Design, s: np.ndarray) -> np.ndarray:
    st = mech.stroke
    return np.all((s >= st[:, 0]) & (s <= st[:, 1]), axis=-1)


def _at(where: tuple) -> str:
    return f" at sample {where}" if where else ""


def raise_first(mech, s, assembled, within):
    """Raise WorkspaceError for the first sample not ``assembled & within``.

    A length outside its stroke is named as such (the stroke is what the user can
    check), and where the lengths cannot be assembled either, the message says so too.
    """
    idx = np.argwhere(~(assembled & within))[0]
    where = tuple(int(i) for i in idx)
    si = s[where]
    lengths = f"actuator lengths s1 = {si[0]:.6g} m, s4 = {si[1]:.6g} m"
    loop = "cannot be assembled (a loop of the mechanism does not close)"
    hint = "use strict=False to get a validity mask"
    st = mech.stroke
    for i, name in enumerate(("s1", "s4")):
        if not st[i, 0] <= si[i] <= st[i, 1]:
            with np.errstate(all="ignore"):  # one sample, however far outside
                closes = bool(forward_block(mech._k, si[:1], si[1:])[8][0])
            raise WorkspaceError(
                f"{name} = {si[i]:.6g} m{_at(where)} is outside the stroke "
                f"[{st[i, 0]:g}, {st[i, 1]:g}] m of actuator {(1, 4)[i]}"
                + ("" if closes else f"; the {lengths} {loop} either")
                + f"; {hint}"
            )
    raise WorkspaceError(f"{lengths}{_at(where)} {loop}; {hint}")


def check_strokes(mech: Design, s: np.ndarray) -> np.ndarray:
    """Where ``s`` (..., 2) lies within the strokes; raise WorkspaceError where not.

    Checked before the closed form runs, so that lengths far outside (1e308 m)
    never reach it: they would overflow.
    """
    within = stroke_ok(mech, s)
    if not np.all(within):
        raise_first(mech, s, np.ones(within.shape, dtype=bool), within)
    return within


def forward(mech: Design, s, *, strict: bool = True) -> Pose:
    """Direct position problem in closed form: actuator lengths -> pose (Fig. 2, Eq. 3.1).

    Parameters
    ----------
    mech : Mechanism
    s : array-like, shape (..., 2) [m]
        Actuator lengths (s1, s4).
    strict : bool, default True
        Raise :class:`WorkspaceError` where the lengths cannot be assembled or lie
        outside the strokes. With ``strict=False`` return such samples with
        ``valid`` False (and NaN angles where they cannot be assembled).

    Returns
    -------
    Pose
        ``roll``, ``pitch`` (...) [rad], ``R`` (..., 3, 3), ``points`` (..., 3) [m].

    Raises
    ------
    InputError
        If ``s`` is not numeric, not shaped (..., 2) or not finite.
    WorkspaceError
        With ``strict=True``, naming the first sample outside the workspace.
    """
    check_mechanism(mech)
    # Any magnitude: with strict=True the strokes are checked before computing, and
    # far outside them the closed form's overflow just marks the sample not assembled.
    s = check_array(s, "s", 2, max_abs=np.inf)
    if strict:
        check_strokes(mech, s)
    shape = s.shape[:-1]
    flat = s.reshape(-1, 2)
    n = flat.shape[0]
    out = [np.empty(n) for _ in range(8)]
    ok = np.empty(n, dtype=bool)
    k = mech._k
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        for sl in block_slices(n):
            res = forward_block(k, flat[sl, 0], flat[sl, 1])
            for o, r in zip(out, res[:8], strict=True):
                o[sl] = r
            ok[sl] = res[8]
    cr, sr, cp, sp, c4y, c4z, b2y, b2z = (o.reshape(shape) for o in out)
    assembled = ok.reshape(shape)
    within = stroke_ok(mech, s)
    if strict and not np.all(assembled & within):
        raise_first(mech, s, assembled, within)
    nan = np.where(assembled, 0.0, np.nan)
    roll = np.arctan2(sr, cr) + nan
    pitch = np.arctan2(sp, cp) + nan
    return Pose(
        mech, roll, pitch, s, assembled & within, assembled, cr, sr, cp, sp, (c4y, c4z), (b2y, b2z)
    )


def _inverse_block(k, cr, sr, cp, sp):
    """Inverse position problem on 1-D arrays."""
    # Rocker 2: B2 on circle(A2, d2) and on circle(A3 - b23 y_p, d3).
    b2y, b2z, h2 = _intersect(
        k.A2[0], k.A2[1], k.d2**2, k.A3[0] - k.b23 * cr, k.A3[1] - k.b23 * sr, k.d3**2, k.sig_i
    )
    ry = b2y - k.A2[0]
    rz = b2z - k.A2[1]
    c4y = k.A2[0] + k.alpha_i * ry - k.beta_i * rz
    c4z = k.A2[1] + k.alpha_i * rz + k.beta_i * ry
    s4 = np.hypot(c4y - k.A4[0], c4z - k.A4[1])
    # B1 = Op + Rx(roll) Ry(pitch) b.
    b = k.b
    wx = cp * b[0] + sp * b[2]
    wz = cp * b[2] - sp * b[0]
    opy = b2y + 0.5 * k.b23 * cr
    opz = b2z + 0.5 * k.b23 * sr
    d1x = k.x0 + wx - k.A1[0]
    d1y = opy + cr * b[1] - sr * wz - k.A1[1]
    d1z = opz + sr * b[1] + cr * wz - k.A1[2]
    s1 = np.sqrt(d1x * d1x + d1y * d1y + d1z * d1z)
    # Stay on the assembly branch of the reference pose: each root the direct problem
    # takes (signs sig_c, sig_3, sig_1) must be the one this pose has; a pose on another
    # branch is reachable only through a singular configuration.
    e = k.e24
    h_c = e[0] * (c4z - k.A2[1]) - e[1] * (c4y - k.A2[0])
    h_3 = (k.A3[0] - b2y) * sr - (k.A3[1] - b2z) * cr
    vx = k.A1[0] - k.x0
    vy = k.A1[1] - opy
    vz = k.A1[2] - opz
    uz = cr * vz - sr * vy
    A = vx * b[0] + uz * b[2]
    B = vx * b[2] - uz * b[0]
    h_1 = A * sp - B * cp
    branch = (k.sig_c * h_c > 0) & (k.sig_3 * h_3 > 0) & (k.sig_1 * h_1 > 0)
    return s1, s4, c4y, c4z, b2y, b2z, (h2 >= 0.0) & branch


def pose_from_angles(mech: Design, q, *, strict: bool = True) -> Pose:
    """The pose at given (roll, pitch), with its actuator lengths (inverse position problem).

    Parameters
    ----------
    mech : Mechanism
    q : array-like, shape (..., 2) [rad]
        (roll, pitch), R = Rx(roll) @ Ry(pitch).
    strict : bool, default True
        Raise :class:`WorkspaceError` outside the workspace (see :func:`forward`).

    Returns
    -------
    Pose
    """
    check_mechanism(mech)
    q = check_array(q, "q", 2)
    shape = q.shape[:-1]
    roll = np.array(q[..., 0])
    pitch = np.array(q[..., 1])
    cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    flat = [a.reshape(-1) for a in (cr, sr, cp, sp)]
    n = flat[0].shape[0]
    out = [np.empty(n) for _ in range(6)]
    ok = np.empty(n, dtype=bool)
    k = mech._k
    with np.errstate(invalid="ignore", divide="ignore"):
        for sl in block_slices(n):
            res = _inverse_block(k, *(f[sl] for f in flat))
            for o, r in zip(out, res[:6], strict=True):
                o[sl] = r
            ok[sl] = res[6]
    s1, s4, c4y, c4z, b2y, b2z = (o.reshape(shape) for o in out)
    assembled = ok.reshape(shape)
    s = np.stack([s1, s4], axis=-1)
    s[~assembled] = np.nan
    within = np.zeros(shape, dtype=bool)
    within[assembled] = stroke_ok(mech, s[assembled])
    if strict and not np.all(assembled & within):
        idx = tuple(int(i) for i in np.argwhere(~(assembled & within))[0])
        qi = q[idx]
        if not assembled[idx]:
            raise WorkspaceError(
                f"roll = {qi[0]:.6g} rad, pitch = {qi[1]:.6g} rad{_at(idx)} cannot be "
                "assembled on the branch of the reference pose; "
                "use strict=False for a validity mask"
            )
        raise_first(mech, s, assembled, within)
    return Pose(
        mech,
        roll.copy(),
        pitch.copy(),
        s,
        assembled & within,
        assembled,
        cr,
        sr,
        cp,
        sp,
        (c4y, c4z),
        (b2y, b2z),
    )


def inverse(mech: Design, q, *, strict: bool = True) -> np.ndarray:
    """Inverse position problem in closed form: (roll, pitch) -> actuator lengths.

    Parameters
    ----------
    mech : Mechanism
    q : array-like, shape (..., 2) [rad]
        (roll, pitch), as for :func:`pose_from_angles`.
    strict : bool, default True
        Raise :class:`WorkspaceError` where the pose cannot be assembled or needs
        lengths outside the strokes; with ``strict=False`` return NaN lengths
        where it cannot be assembled and the lengths as they are elsewhere.

    Returns
    -------
    s : ndarray, shape (..., 2) [m]
        (s1, s4).
    """
    return pose_from_angles(mech, q, strict=strict).s
