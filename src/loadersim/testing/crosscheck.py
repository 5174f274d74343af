"""Independent cross-check of the inverse dynamics with a MuJoCo multibody model.

:func:`mjcf_from_mechanism` writes an MJCF model of any :class:`~loadersim.Mechanism`
as a closed chain; :class:`MujocoPlatform` puts it in a state consistent with the
loop closure and extracts the actuator forces from ``mj_inverse``. Nothing here uses
loadersim's velocity or acceleration kinematics (:mod:`loadersim.mechanism.differential`):
only the joint positions at a given s come from :meth:`Mechanism.forward`, and
MuJoCo's own constraint residual ``efc_pos`` checks them.

The model (``docs/mujoco-crosscheck.md``):

* rocker 2 and rocker 3: hinges about x_r at A2 and A3;
* platform: child of rocker 2 through a ball joint at B2 (the spherical joint B2);
* actuators 1 and 4: a cylinder on two perpendicular hinges through A1 (A4), the
  universal joint, carrying a piston on a slide joint along A1B1 (A4C4), driven by
  a motor with gear 1, so the actuator force is positive when it pushes;
* the spherical joints outside the tree, B3, B1 and C4: site-based ``connect``
  equalities;
* rockers, cylinders and pistons, massless in the paper's model, get a near-zero
  mass, or the real masses of a :class:`~loadersim.mechanism.dynamics.LinkInertia`;
  contacts are disabled and the model has no geoms.

Velocities and accelerations are made consistent with the closed chain from
MuJoCo's own constraint Jacobian: qvel = G alpha with G = null(J_c), J_c =
``efc_J[:ne]``, and B qvel = sdot fixes alpha; J_c qacc = -Jdot_c qvel (``mj_jacDot``
at the anchors of each connect, exact) and B qacc = sddot fix qacc. Then

    u = solve(G^T B^T, G^T qfrc_inverse),

the principle of virtual work on the constraint null space: for every admissible
virtual velocity G alpha the constraint forces J_c^T lambda do no work, so
G^T (M qacc + c) = G^T B^T u. MuJoCo's inverse dynamics subtracts its *soft*
constraint force from ``qfrc_inverse``; that force is J_c^T f and G^T removes it,
so the extraction does not depend on solref/solimp.

The joint forces (:meth:`MujocoPlatform.joint_forces`) come from the same state:
the hard connect forces lambda at B3, B1, C4 from the square system
B^T u + J_c^T lambda = qfrc_inverse + qfrc_constraint (the soft force added back,
~1e-6 N), and the forces in B2, A1..A4 from Newton's law of each body with
MuJoCo's body accelerations.

MuJoCo is a test-only dependency: it is imported when a model is built, never at
``import loadersim``.
"""

from __future__ import annotations

import numpy as np

from .._core._checks import check_array
from ..errors import InputError, LoadersimError
from ..mechanism.geometry import Mechanism
from ..mechanism.parameters import LinkInertia
from .mjcf import CONNECTS, LINK_BODIES, LINK_MASS_KG, mjcf_from_mechanism, unit

__all__ = [
    "LINK_MASS_KG",
    "MujocoMissingError",
    "MujocoPlatform",
    "mjcf_from_mechanism",
]


class MujocoMissingError(LoadersimError, ImportError):
    """MuJoCo, needed only for the cross-check, is not installed."""


def _mujoco():
    try:
        import mujoco
    except ImportError as exc:
        raise MujocoMissingError(
            "the MuJoCo cross-check needs the 'mujoco' package (>= 3.7), a test "
            "dependency of loadersim: install it with pip install -e '.[dev]' "
            f"or pip install 'mujoco>=3.7' ({exc})"
        ) from None
    return mujoco


def _hinge_angle(axis: np.ndarray, r0: np.ndarray, r: np.ndarray) -> float:
    """Angle of the rotation about the unit ``axis`` that takes r0 to r [rad]."""
    return float(np.arctan2(np.dot(axis, np.cross(r0, r)), np.dot(r0, r)))


class MujocoPlatform:
    """MuJoCo model of a :class:`~loadersim.Mechanism` and its inverse dynamics.

    Parameters
    ----------
    mech : Mechanism
    link_mass : float, default :data:`LINK_MASS_KG` [kg]
        Mass of the links that the paper's model treats as massless.
    links : LinkInertia, optional
        Real link masses (see :func:`mjcf_from_mechanism`).

    Attributes
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
    xml : str
        The MJCF the model was compiled from.
    G : ndarray, shape (nv, 2)
        Orthonormal basis of the null space of the equality Jacobian at the last state.
    B : ndarray, shape (2, nv)
        Actuator moment matrix (dense) at the last state.

    Raises
    ------
    MujocoMissingError
        If the ``mujoco`` package is not installed.
    """

    def __init__(
        self, mech: Mechanism, *, link_mass: float = LINK_MASS_KG, links: LinkInertia | None = None
    ):
        mj = self._mj = _mujoco()
        self.mech = mech
        self.links = mech.links if links is None else links
        self.xml = self.model_xml(link_mass, links)
        self.model = m = mj.MjModel.from_xml_string(self.xml)
        self.data = d = mj.MjData(m)
        nv = m.nv

        def jid(name):
            return mj.mj_name2id(m, mj.mjtObj.mjOBJ_JOINT, name)

        def sid(name):
            return mj.mj_name2id(m, mj.mjtObj.mjOBJ_SITE, name)

        self._qadr = {n: int(m.jnt_qposadr[jid(n)]) for n in _JOINTS}
        self._axis = {n: m.jnt_axis[jid(n)].copy() for n in _JOINTS}
        # Reference pose (qpos0) as MuJoCo compiled it: site positions and leg lengths.
        mj.mj_kinematics(m, d)
        site = {n: d.site_xpos[sid(n)].copy() for n in _SITES}
        self._ref = site
        self._s_ref = np.array(
            [
                np.linalg.norm(site["piston1_B1"] - d.xanchor[jid("u1a")]),
                np.linalg.norm(site["piston4_C4"] - d.xanchor[jid("u4a")]),
            ]
        )
        self._connect = [
            (sid(s1), int(m.site_bodyid[sid(s1)]), sid(s2), int(m.site_bodyid[sid(s2)]))
            for _, s1, s2 in CONNECTS
        ]
        self.G = np.zeros((nv, 2))
        self.B = np.zeros((m.nu, nv))
        self._J = np.zeros((3 * len(CONNECTS), nv))
        self._jp = np.zeros((3, nv))
        self._jq = np.zeros((3, nv))

    # ------------------------------------------------------------------ state
    def qpos_from_s(self, s) -> np.ndarray:
        """Joint positions of the model at actuator lengths s, shape (nq,).

        From the joint centres of :meth:`Mechanism.forward` (closed-form loop closure):
        hinge angles from the rocker vectors, the ball's quaternion from R, the
        universal joint's two angles from the actuator direction, slide = s - s_ref.

        Parameters
        ----------
        s : array-like, shape (2,) [m]
        """
        s = check_array(s, "s", 2)
        if s.shape != (2,):
            raise InputError(f"s must have shape (2,) for one state, got {s.shape}")
        pose = self.mech.forward(s)
        ref = self.mech.points
        t2 = _hinge_angle(
            self._axis["rocker2"], ref["B2"] - ref["A2"], pose.points["B2"] - ref["A2"]
        )
        t3 = _hinge_angle(
            self._axis["rocker3"], ref["B3"] - ref["A3"], pose.points["B3"] - ref["A3"]
        )
        return self.qpos_from_pose(pose.points, pose.R, (t2, t3), s)

    def model_xml(self, link_mass: float, links: LinkInertia | None) -> str:
        """The MJCF the model is compiled from (:func:`mjcf_from_mechanism`)."""
        return mjcf_from_mechanism(self.mech, link_mass=link_mass, links=links)

    def qpos_from_pose(self, pts, R, rockers, s) -> np.ndarray:
        """Joint positions of the model at a solved pose, shape (nq,).

        ``pts``: base-frame joint centres (``A1 A4 B1 C4`` used) [m], ``R`` (3, 3) the
        platform's orientation, ``rockers`` the two hinge angles [rad] (zero at qpos0),
        ``s`` (2,) [m] the actuator lengths.
        """
        mj = self._mj
        q = np.zeros(self.model.nq)
        a = self._qadr
        x = self._axis["rocker2"]
        t2, t3 = rockers
        q[a["rocker2"]] = t2
        q[a["rocker3"]] = t3
        # Ball at B2: platform orientation relative to rocker 2, Rx(t2)^T R.
        rot2 = np.empty(4)
        mj.mju_axisAngle2Quat(rot2, x, t2)
        R2 = np.empty(9)
        mj.mju_quat2Mat(R2, rot2)
        quat = np.empty(4)
        mj.mju_mat2Quat(quat, (R2.reshape(3, 3).T @ R).ravel())
        q[a["platform_B2"] : a["platform_B2"] + 4] = quat
        # Universal joints: e = Rot_a(alpha) Rot_b(beta) e0 with (a, b, e0) right-handed,
        # so e = sin(beta) a - cos(beta) sin(alpha) b + cos(beta) cos(alpha) e0.
        for i, (base, tip) in (("1", ("A1", "B1")), ("4", ("A4", "C4"))):
            ua, ub = self._axis[f"u{i}a"], self._axis[f"u{i}b"]
            e0 = np.cross(ua, ub)
            e = unit(pts[tip] - pts[base])
            q[a[f"u{i}a"]] = np.arctan2(-np.dot(e, ub), np.dot(e, e0))
            q[a[f"u{i}b"]] = np.arcsin(np.clip(np.dot(e, ua), -1.0, 1.0))
        q[a["s1"]] = s[0] - self._s_ref[0]
        q[a["s4"]] = s[1] - self._s_ref[1]
        return q

    def _constraint_jacobian(self) -> np.ndarray:
        """Dense equality Jacobian ``efc_J[:ne]``, shape (ne, nv), after the position stage."""
        mj, m, d = self._mj, self.model, self.data
        ne = d.ne
        if mj.mj_isSparse(m):
            J = np.zeros((ne, m.nv))
            mj.mju_sparse2dense(
                J,
                d.efc_J,
                d.efc_J_rownnz[:ne],
                d.efc_J_rowadr[:ne],
                d.efc_J_colind,
            )
            return J
        return d.efc_J[: ne * m.nv].reshape(ne, m.nv).copy()

    def _moment_matrix(self) -> np.ndarray:
        """Dense actuator moment matrix B, shape (nu, nv): qfrc_actuator = B^T ctrl."""
        mj, m, d = self._mj, self.model, self.data
        B = np.zeros((m.nu, m.nv))
        mj.mju_sparse2dense(B, d.actuator_moment, d.moment_rownnz, d.moment_rowadr, d.moment_colind)
        return B

    def set_state(self, s, sd, sdd) -> None:
        """Put the model in the closed-chain state with actuator motion (s, sdot, sddot).

        Sets ``data.qpos`` (:meth:`qpos_from_s`), ``data.qvel`` = G alpha with
        B G alpha = sdot, and ``data.qacc`` from J_c qacc = -Jdot_c qvel, B qacc = sddot,
        where J_c = ``efc_J[:ne]`` and Jdot_c qvel comes from ``mj_jacDot`` at both
        anchors of each connect (exact, no finite differences).

        Parameters
        ----------
        s : array-like, shape (2,) [m]
        sd : array-like, shape (2,) [m/s]
        sdd : array-like, shape (2,) [m/s^2]
        """
        mj, m, d = self._mj, self.model, self.data
        sd = check_array(sd, "sd", 2)
        sdd = check_array(sdd, "sdd", 2)
        d.qpos[:] = self.qpos_from_s(s)
        d.qvel[:] = 0.0
        d.qacc[:] = 0.0
        mj.mj_fwdPosition(m, d)
        J = self._constraint_jacobian()
        B = self._moment_matrix()
        # Null space of J_c (rank nv - 2 away from singular poses): right singular vectors.
        _, sv, vt = np.linalg.svd(J)
        G = vt[m.nv - 2 :].T
        self.G, self.B, self._J, self._sv = G, B, J, sv
        alpha = np.linalg.solve(B @ G, sd)
        d.qvel[:] = G @ alpha
        mj.mj_fwdVelocity(m, d)  # cdof_dot, needed by mj_jacDot
        rhs = np.empty(J.shape[0])
        for k, (s1, b1, s2, b2) in enumerate(self._connect):
            mj.mj_jacDot(m, d, self._jp, None, d.site_xpos[s1], b1)
            mj.mj_jacDot(m, d, self._jq, None, d.site_xpos[s2], b2)
            rhs[3 * k : 3 * k + 3] = -(self._jp - self._jq) @ d.qvel
        # J_c has full row rank, [J_c; B] is square (nv x nv) and regular.
        d.qacc[:] = np.linalg.solve(np.vstack([J, B]), np.concatenate([rhs, sdd]))

    def inverse_forces(self) -> np.ndarray:
        """Actuator forces at the state already set: mj_inverse, then the projection.

        u = solve(G^T B^T, G^T qfrc_inverse). Only the part of ``qfrc_inverse`` in
        the null space of J_c is used: the soft constraint force MuJoCo subtracts
        (J_c^T f) and any other constraint reaction drop out.

        Returns
        -------
        F : ndarray, shape (2,) [N]
            (F1, F4), positive when pushing.
        """
        mj, m, d = self._mj, self.model, self.data
        mj.mj_inverse(m, d)
        G = self.G
        return np.linalg.solve(G.T @ self.B.T, G.T @ d.qfrc_inverse)

    def actuator_forces(self, s, sd, sdd) -> np.ndarray:
        """Actuator forces of one state: :meth:`set_state` then :meth:`inverse_forces`.

        Parameters
        ----------
        s : array-like, shape (2,) [m]
        sd : array-like, shape (2,) [m/s]
        sdd : array-like, shape (2,) [m/s^2]

        Returns
        -------
        F : ndarray, shape (2,) [N]
            (F1, F4), positive when pushing.
        """
        self.set_state(s, sd, sdd)
        return self.inverse_forces()

    def actuator_forces_batch(self, s, sd, sdd) -> np.ndarray:
        """:meth:`actuator_forces` of each of n states (a Python loop).

        Parameters
        ----------
        s, sd, sdd : array-like, shape (n, 2) [m, m/s, m/s^2]

        Returns
        -------
        F : ndarray, shape (n, 2) [N]
        """
        s = check_array(s, "s", 2).reshape(-1, 2)
        sd = check_array(sd, "sd", 2).reshape(-1, 2)
        sdd = check_array(sdd, "sdd", 2).reshape(-1, 2)
        if not s.shape == sd.shape == sdd.shape:
            raise InputError(
                f"s, sd and sdd must have the same shape (n, 2), got "
                f"{s.shape}, {sd.shape}, {sdd.shape}"
            )
        return np.array([self.actuator_forces(*x) for x in zip(s, sd, sdd, strict=True)])

    # ------------------------------------------------------------------ joint forces
    def _site_jacobian(self) -> np.ndarray:
        """J_c built from ``mj_jacSite``: rows J_site1 - J_site2 of each connect, (9, nv).

        The same rows as ``efc_J[:ne]`` up to sign; built here so that the sign of
        the connect forces is fixed by definition: J_c^T lam is the force lam on
        body 1 at site 1 and -lam on body 2 at site 2.
        """
        mj, m, d = self._mj, self.model, self.data
        J = np.zeros((3 * len(CONNECTS), m.nv))
        for k, (s1, _, s2, _) in enumerate(self._connect):
            mj.mj_jacSite(m, d, self._jp, None, s1)
            mj.mj_jacSite(m, d, self._jq, None, s2)
            J[3 * k : 3 * k + 3] = self._jp - self._jq
        return J

    def connect_forces(self) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Actuator and connect forces at the state set: one 11x11 solve after ``mj_inverse``.

        Solves B^T u + J_c^T lam = qfrc_inverse + qfrc_constraint, i.e. the equations
        of motion M qacc + c = B^T u + J_c^T lam with the hard constraint forces lam
        (MuJoCo's inverse dynamics subtracts its soft constraint force
        ``qfrc_constraint``, which is added back). [B^T, J_c^T] is square and regular
        away from singular poses.

        Returns
        -------
        u : ndarray, shape (2,) [N]
            (F1, F4), positive when pushing (equal to :meth:`inverse_forces`).
        lam : dict of str to ndarray, shape (3,) [N]
            ``B3``, ``B1``, ``C4``: force on body 1 of each connect (rocker 3,
            piston 1, piston 4) from body 2 (platform, platform, rocker 2), base axes.
        """
        mj, m, d = self._mj, self.model, self.data
        mj.mj_inverse(m, d)
        J = self._site_jacobian()
        A = np.hstack([self.B.T, J.T])
        x = np.linalg.solve(A, d.qfrc_inverse + d.qfrc_constraint)
        lam = {n: x[2 + 3 * k : 5 + 3 * k] for k, (n, _, _) in enumerate(CONNECTS)}
        return x[:2], lam

    def body_accelerations(self) -> dict[str, np.ndarray]:
        """Acceleration of each body's mass centre at the state set, shape (3,) [m/s^2].

        From ``mj_rnePostConstraint`` and ``mj_objectAcceleration`` (world axes), with
        MuJoCo's gravity-as-base-acceleration added back.
        """
        mj, m, d = self._mj, self.model, self.data
        mj.mj_rnePostConstraint(m, d)
        out = {}
        a6 = np.zeros(6)
        for name in ("platform", *LINK_BODIES):
            bid = mj.mj_name2id(m, mj.mjtObj.mjOBJ_BODY, name)
            mj.mj_objectAcceleration(m, d, mj.mjtObj.mjOBJ_BODY, bid, a6, 0)
            out[name] = a6[3:] + m.opt.gravity
        return out

    def joint_forces(self) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Actuator forces and the forces in all joints at the state set [N].

        B1, B3, C4 from :meth:`connect_forces`; B2, A1..A4 from Newton's law of the
        platform, the rockers and the legs with MuJoCo's masses and accelerations
        (:meth:`body_accelerations`). The sign convention is that of
        :class:`loadersim.mechanism.reactions.JointReactions`: the force on the second body of
        each pair (A1 frame/cylinder 1 ... B1 piston 1/platform).

        Returns
        -------
        u : ndarray, shape (2,) [N]
        forces : dict of str to ndarray, shape (3,) [N]
            ``A1 A2 A3 A4 B1 B2 B3 C4``.
        """
        m = self.model
        u, lam = self.connect_forces()
        acc = self.body_accelerations()
        g = m.opt.gravity

        def inertia(name):
            bid = self._mj.mj_name2id(m, self._mj.mjtObj.mjOBJ_BODY, name)
            return m.body_mass[bid] * (acc[name] - g)

        R = {"B3": -lam["B3"], "B1": -lam["B1"], "C4": -lam["C4"]}
        R["B2"] = inertia("platform") - R["B1"] - R["B3"]
        R["A2"] = inertia("rocker2") - R["C4"] + R["B2"]
        R["A3"] = inertia("rocker3") + R["B3"]
        R["A1"] = inertia("cylinder1") + inertia("piston1") + R["B1"]
        R["A4"] = inertia("cylinder4") + inertia("piston4") + R["C4"]
        return u, {n: R[n] for n in ("A1", "A2", "A3", "A4", "B1", "B2", "B3", "C4")}

    # ------------------------------------------------------------------ diagnostics
    def constraint_residual(self) -> float:
        """Largest |efc_pos| of the connect equalities at the last state [m]."""
        return float(np.abs(self.data.efc_pos[: self.data.ne]).max())

    def velocity_residual(self) -> float:
        """Largest |J_c qvel| at the last state [m/s] (zero for a consistent state)."""
        return float(np.abs(self._J @ self.data.qvel).max())

    def site_positions(self) -> dict[str, np.ndarray]:
        """World positions of the model's sites at the last state, each shape (3,) [m]."""
        mj = self._mj
        return {
            n: self.data.site_xpos[mj.mj_name2id(self.model, mj.mjtObj.mjOBJ_SITE, n)].copy()
            for n in _SITES
        }


_JOINTS = ("rocker2", "rocker3", "platform_B2", "u1a", "u1b", "s1", "u4a", "u4b", "s4")
_SITES = (
    "rocker2_B2",
    "rocker2_C4",
    "platform_B1",
    "platform_B3",
    "rocker3_B3",
    "piston1_B1",
    "piston4_C4",
)
