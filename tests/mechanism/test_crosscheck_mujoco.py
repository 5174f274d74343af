"""Cross-check of the inverse dynamics (Eq. 3.7) with an independent MuJoCo model.

The MuJoCo model (``loadersim.testing.crosscheck``) is a closed multibody chain built from
the joint centres alone; its forces come from ``mj_inverse`` projected onto the
constraint null space. It shares with ``loadersim`` only the joint positions at a
given s (checked here against MuJoCo's own constraint residual), not the velocity
or acceleration kinematics, nor the virtual-work formulation.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import loadersim
from loadersim.errors import LoadersimError
from loadersim.mechanism import dynamics

mujoco = pytest.importorskip("mujoco")

from loadersim.testing.crosscheck import (  # noqa: E402 (after the importorskip guard)
    LINK_MASS_KG,
    MujocoMissingError,
    MujocoPlatform,
    mjcf_from_mechanism,
)

#: Number of random states of the force comparison (issue 3 asks for >= 100).
N_STATES = 120
#: Forces: 1e-9 relative per component, or 1e-6 N absolute (issue 3, item 4). Both
#: sides are exact in exact arithmetic except for the model's link masses; those
#: (LINK_MASS_KG = 1e-10 kg, forces ~ m a ~ 1e-9 N) and rounding (~1e-12 of forces
#: up to ~3e5 N near the stroke ends) are far inside either bound.
RTOL_F = 1e-9
ATOL_F = 1e-6  # N
#: Loop closure [m]: the joint centres are metre-sized and come from a few closed-form
#: steps (square roots, products), each rounding at ~2.2e-16 m; 1e-14 m is ~50 ulps.
TOL_POS_M = 1e-14
#: Velocity-level closure [m/s]: J_c qvel for qvel in the SVD null space of J_c, with
#: |qvel| ~ 1 and |J_c| ~ 1: rounding of a 9x11 SVD, ~1e-15; 1e-13 leaves margin.
TOL_VEL = 1e-13


def _workspace_states(mech, n, seed):
    """n seeded random states: (roll, pitch) uniform in a box covering the workspace.

    Keeps the poses that assemble with lengths inside the strokes (``strict=False``
    and a mask, as the workspace is not a box). Rates sd ~ N(0, 0.5 m/s) and
    accelerations sdd ~ N(0, 5 m/s^2) per actuator: the size of the actuator limits
    (1 m/s) and of the paper's measured accelerations (about 4.5 m/s^2).
    """
    rng = np.random.default_rng(seed)
    # The reference design reaches |roll| < 0.24 rad, -0.21 < pitch < 0.24 rad.
    q = rng.uniform(-0.26, 0.26, size=(8 * n, 2))
    s = mech.inverse(q, strict=False)
    st = mech.stroke
    ok = np.all(np.isfinite(s), axis=-1) & np.all((s >= st[:, 0]) & (s <= st[:, 1]), axis=-1)
    s = s[ok][:n]
    assert s.shape == (n, 2), "the sampling box holds too few valid poses"
    sd = rng.normal(0.0, 0.5, size=(n, 2))
    sdd = rng.normal(0.0, 5.0, size=(n, 2))
    return s, sd, sdd


@pytest.fixture(scope="module")
def mech():
    return loadersim.Mechanism.reference()


@pytest.fixture(scope="module")
def platform(mech):
    return MujocoPlatform(mech)


@pytest.fixture(scope="module")
def states(mech):
    return _workspace_states(mech, N_STATES, seed=20140526)


def _perturbed(mech):
    """A second design: points moved while keeping the planar conditions.

    A2, A3, A4, B2, B3, C4 stay in one plane x = x0 (moved as a whole to x0 = 0.05),
    B2B3 stays along y_r (B2, B3 keep a common z); A1, B1, Ok move freely.
    """
    d = mech.to_dict()
    p = d["points_m"]
    x0 = 0.05
    moves = {
        "A2": (0.0, 0.02, -0.01),
        "A3": (0.0, -0.01, 0.02),
        "A4": (0.0, -0.03, 0.02),
        "C4": (0.0, 0.01, -0.02),
        "B2": (0.0, -0.02, 0.03),
        "B3": (0.0, 0.03, 0.03),
        "A1": (-0.05, 0.04, 0.02),
        "B1": (-0.03, -0.02, 0.04),
        "Ok": (0.06, -0.03, 0.10),
    }
    for n, dv in moves.items():
        p[n] = [a + b for a, b in zip(p[n], dv, strict=True)]
    for n in ("A2", "A3", "A4", "B2", "B3", "C4"):
        p[n][0] = x0
    d["name"] = "perturbed"
    d["platform"]["inertia_kg_m2"] = [[283.0, 12.0, -8.0], [12.0, 301.0, 5.0], [-8.0, 5.0, 243.0]]
    return loadersim.Mechanism.from_dict(d)


# ---------------------------------------------------------------------- the model


def test_import_loadersim_does_not_import_mujoco():
    code = (
        "import sys, loadersim, loadersim.testing.crosscheck; "
        "sys.exit(1 if 'mujoco' in sys.modules else 0)"
    )
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


def test_missing_mujoco_raises_loadersim_error(mech, monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # makes `import mujoco` fail
    with pytest.raises(MujocoMissingError, match="pip install") as info:
        MujocoPlatform(mech)
    assert isinstance(info.value, LoadersimError)


def test_model_has_the_mechanism_mobility(platform):
    m, d = platform.model, platform.data
    # 2 rocker hinges + ball (3) + 2 x (universal 2 + slide 1) = 11 dofs, nq 12 (quaternion).
    assert (m.nq, m.nv, m.nu, m.neq) == (12, 11, 2, 3)
    platform.set_state(platform.mech.s_reference, [0.0, 0.0], [0.0, 0.0])
    # 3 connects x 3 rows, all of rank: mobility nv - rank = 2 (the paper's global
    # mobility; the pistons' spin, its local mobility, is not modelled).
    assert d.ne == 9
    assert np.linalg.matrix_rank(platform._J) == 9
    assert d.ncon == 0  # contacts disabled, no geoms


def test_loop_closure_and_velocity_residuals(mech, platform, states):
    s, sd, sdd = states
    pos, vel = [], []
    for x in zip(s, sd, sdd, strict=True):
        platform.set_state(*x)
        pos.append(platform.constraint_residual())
        vel.append(platform.velocity_residual())
        # The sites sit on loadersim's joint centres (same positions, other chain).
        sites = platform.site_positions()
        pts = mech.forward(x[0]).points
        for site, point in (("platform_B1", "B1"), ("rocker2_C4", "C4"), ("rocker3_B3", "B3")):
            np.testing.assert_allclose(sites[site], pts[point], rtol=0, atol=TOL_POS_M)
        # B qvel = sdot: the slides move at the actuator rates.
        np.testing.assert_allclose(platform.B @ platform.data.qvel, x[1], rtol=0, atol=1e-14)
    assert max(pos) <= TOL_POS_M
    assert max(vel) <= TOL_VEL


def test_jacdot_term_matches_central_differences(platform, states):
    """mj_jacDot gives d/dt(J_c) qvel for the site anchors (what set_state assumes).

    Central differences of J_c(q(t)) qvel along q(t) = q0 + t qvel: truncation error
    ~ h^2 |d3 J| ~ 1e-8 with h = 1e-4 s, rounding ~ eps / h ~ 1e-12; hence rtol 1e-6.
    """
    m, d = platform.model, platform.data
    s, sd, sdd = states
    for i in range(5):
        platform.set_state(s[i], sd[i], sdd[i])
        J = platform._J
        exact = J @ d.qacc  # = -Jdot_c qvel by construction
        q0, v = d.qpos.copy(), d.qvel.copy()
        h = 1e-4
        Jh = []
        for sign in (1.0, -1.0):
            q = q0.copy()
            mujoco.mj_integratePos(m, q, v, sign * h)
            d.qpos[:] = q
            mujoco.mj_fwdPosition(m, d)
            Jh.append(platform._constraint_jacobian())
        jdot_v = (Jh[0] - Jh[1]) @ v / (2 * h)
        np.testing.assert_allclose(-exact, jdot_v, rtol=1e-6, atol=1e-9)


def test_platform_motion_matches_mujoco_kinematics(mech, platform, states):
    """omega, v_Ok, epsilon, a_Ok of loadersim.mechanism.differential vs the MuJoCo state.

    MuJoCo's body acceleration includes -g (gravity enters as a base acceleration);
    it is added back. Both are exact; 1e-10 relative to the largest component covers
    rounding of the 11x11 solves.
    """
    from loadersim.mechanism.differential import platform_motion

    s, sd, sdd = states
    bid = mujoco.mj_name2id(platform.model, mujoco.mjtObj.mjOBJ_BODY, "platform")
    v6, a6 = np.zeros(6), np.zeros(6)
    for i in range(20):
        platform.set_state(s[i], sd[i], sdd[i])
        m, d = platform.model, platform.data
        mujoco.mj_rnePostConstraint(m, d)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, bid, v6, 0)
        mujoco.mj_objectAcceleration(m, d, mujoco.mjtObj.mjOBJ_BODY, bid, a6, 0)
        a6[3:] += m.opt.gravity
        pm = platform_motion(mech, s[i], sd[i], sdd[i])
        ours = np.concatenate([pm.omega, pm.v_Ok, pm.epsilon, pm.a_Ok])
        theirs = np.concatenate([v6, a6])
        np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-10 * np.abs(theirs).max())


# ---------------------------------------------------------------------- the forces


def test_forces_agree_with_inverse_dynamics(mech, platform, states):
    s, sd, sdd = states
    F_mj = platform.actuator_forces_batch(s, sd, sdd)
    F = dynamics.inverse_dynamics(mech, s, sd, sdd)
    np.testing.assert_allclose(F, F_mj, rtol=RTOL_F, atol=ATOL_F)
    # The states are not trivial: forces of hundreds of N and up (the platform's
    # weight is 7848 N) and both signs of each force.
    assert np.median(np.abs(F)) > 100.0
    assert np.all(F.min(axis=0) < 0) and np.all(F.max(axis=0) > 0)


def test_no_actuator_force_at_rest_in_the_middle_position(mech, platform):
    """Paper, section 2: in the middle position the actuators do not carry the weight.

    Both sides give ~0 at rest at the reference pose; MuJoCo's only force there is
    the weight of its near-massless links, ~LINK_MASS_KG * 9.81 N ~ 1e-9 N.
    """
    zero = np.zeros(2)
    F_mj = platform.actuator_forces(mech.s_reference, zero, zero)
    F = dynamics.inverse_dynamics(mech, mech.s_reference, zero, zero)
    np.testing.assert_allclose(F_mj, 0.0, atol=ATOL_F)
    np.testing.assert_allclose(F, 0.0, atol=ATOL_F)


def test_forces_insensitive_to_link_mass(mech, states):
    """The near-zero link masses do not matter: 1e-8 kg vs 1e-10 kg.

    The links' forces are linear in their mass (~m 10 m/s^2 times a lever ratio), so
    100 times the default mass must still lie within the acceptance tolerance, and
    the change must scale with the mass (1e-12 kg changes the forces by ~1/100 as
    much; the bound 0.1 allows for rounding, ~1e-9 N, in the smaller difference).
    """
    s, sd, sdd = (a[:30] for a in states)
    F = {
        m: MujocoPlatform(mech, link_mass=m).actuator_forces_batch(s, sd, sdd)
        for m in (1e-8, LINK_MASS_KG, 1e-12)
    }
    big = F[1e-8] - F[LINK_MASS_KG]
    small = F[LINK_MASS_KG] - F[1e-12]
    np.testing.assert_allclose(F[1e-8], F[LINK_MASS_KG], rtol=RTOL_F, atol=ATOL_F)
    assert np.abs(small).max() < 0.1 * np.abs(big).max()


def test_projection_discards_any_constraint_force(platform, states):
    """G^T removes every force of the form J_c^T lambda from qfrc_inverse.

    At a consistent state MuJoCo's own soft constraint force is small (<= ~3e-6 N
    over these states), so it cannot show this; a random lambda of ~1e4 N,
    the size of the bearing loads, can. Rounding of the projection: ~1e-12 relative.
    """
    rng = np.random.default_rng(3)
    s, sd, sdd = states
    for i in range(10):
        platform.set_state(s[i], sd[i], sdd[i])
        F0 = platform.inverse_forces()
        lam = rng.normal(0.0, 1e4, size=platform._J.shape[0])
        qfrc = platform.data.qfrc_inverse + platform._J.T @ lam
        G, B = platform.G, platform.B
        F1 = np.linalg.solve(G.T @ B.T, G.T @ qfrc)
        np.testing.assert_allclose(F1, F0, rtol=1e-10, atol=1e-8)


def test_forces_insensitive_to_the_soft_constraint_parameters(mech, platform, states):
    """solref/solimp of the equalities only matter for forward simulation."""
    s, sd, sdd = (a[:10] for a in states)
    F0 = platform.actuator_forces_batch(s, sd, sdd)
    soft = MujocoPlatform(mech)
    soft.model.eq_solref[:] = [0.2, 0.3]
    soft.model.eq_solimp[:] = [0.5, 0.6, 0.01, 0.5, 2.0]
    F1 = soft.actuator_forces_batch(s, sd, sdd)
    np.testing.assert_allclose(F1, F0, rtol=1e-11, atol=1e-8)


# ---------------------------------------------------------------------- another design


def test_perturbed_design_compiles_closes_and_agrees():
    mech2 = _perturbed(loadersim.Mechanism.reference())
    xml = mjcf_from_mechanism(mech2)
    assert 'model="loadersim perturbed"' in xml
    platform2 = MujocoPlatform(mech2)
    s, sd, sdd = _workspace_states(mech2, 12, seed=7)
    F_mj = platform2.actuator_forces_batch(s, sd, sdd)
    for x in zip(s, sd, sdd, strict=True):
        platform2.set_state(*x)
        assert platform2.constraint_residual() <= TOL_POS_M
    F = dynamics.inverse_dynamics(mech2, s, sd, sdd)
    np.testing.assert_allclose(F, F_mj, rtol=RTOL_F, atol=ATOL_F)


# ---------------------------------------------------------------------- link masses


def test_link_masses_reach_the_model(mech):
    from test_dynamics import LINKS

    platform = MujocoPlatform(mech, links=LINKS)
    m = platform.model
    for name in ("rocker2", "rocker3", "cylinder1", "piston1", "cylinder4", "piston4"):
        bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
        assert m.body_mass[bid] == getattr(LINKS, name).mass
    # Mass centre of rocker 2 at qpos0: where LinkInertia puts it (compiled, not parsed).
    mujoco.mj_kinematics(m, platform.data)
    bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "rocker2")
    np.testing.assert_allclose(platform.data.xipos[bid], LINKS.rocker2.centre, rtol=0, atol=1e-15)


def test_forces_with_link_masses_agree(mech, states):
    """MuJoCo with real link masses vs inverse_dynamics(links=...), same tolerance as above.

    The only modelling difference left is MuJoCo's axial moment of the cylinders and
    pistons, 1e-12 kg m^2 (the slender model has none): ~1e-11 N, far inside.
    """
    from test_dynamics import LINKS

    s, sd, sdd = states
    F_mj = MujocoPlatform(mech, links=LINKS).actuator_forces_batch(s, sd, sdd)
    F = dynamics.inverse_dynamics(mech, s, sd, sdd, links=LINKS)
    np.testing.assert_allclose(F, F_mj, rtol=RTOL_F, atol=ATOL_F)
    # The links change the forces by far more than the tolerance.
    F0 = dynamics.inverse_dynamics(mech, s, sd, sdd)
    assert np.abs(F - F0).max() > 1e4 * ATOL_F


def test_bad_link_options(mech):
    with pytest.raises(LoadersimError, match="links must be a LinkInertia"):
        mjcf_from_mechanism(mech, links={"rocker2": 1.0})
    with pytest.raises(LoadersimError, match="link_mass"):
        mjcf_from_mechanism(mech, link_mass=0.0)


# ---------------------------------------------------------------------- joint reactions


def test_site_jacobian_spans_the_constraint_rows(platform, states):
    """J_c from mj_jacSite (sign fixed by definition) equals efc_J[:ne] up to row signs."""
    s, sd, sdd = states
    platform.set_state(s[0], sd[0], sdd[0])
    J = platform._site_jacobian()
    E = platform._J
    for i in range(J.shape[0]):
        sign = np.sign(J[i] @ E[i])
        np.testing.assert_allclose(J[i], sign * E[i], rtol=0, atol=1e-14)


def test_connect_solve_gives_the_projected_forces(platform, states):
    """The 11x11 solve for (u, lambda) gives the same u as the null-space projection."""
    s, sd, sdd = states
    for i in range(10):
        platform.set_state(s[i], sd[i], sdd[i])
        u, _ = platform.connect_forces()
        np.testing.assert_allclose(u, platform.inverse_forces(), rtol=1e-10, atol=1e-8)


@pytest.mark.parametrize("with_links", [False, True], ids=["platform", "with-links"])
def test_joint_reactions_agree_with_mujoco(mech, states, with_links):
    """All eight joint forces vs MuJoCo's connect forces and body equilibria.

    B1, B3, C4 are MuJoCo's hard constraint forces lambda (a least-squares-free 11x11
    solve of qfrc_inverse + qfrc_constraint = B^T u + J_c^T lambda); B2 and A1..A4
    follow from Newton's law of each body with MuJoCo's accelerations. Both sides are
    exact up to rounding and the near-zero link masses (1e-10 kg: ~1e-9 N), so the
    force tolerance applies per joint: 1e-9 relative to the largest load at the
    joint, or 1e-6 N.
    """
    from loadersim.mechanism.reactions import JOINT_NAMES, joint_reactions
    from test_dynamics import LINKS

    links = LINKS if with_links else None
    platform = MujocoPlatform(mech, links=links)
    s, sd, sdd = states
    R = joint_reactions(mech, s, sd, sdd, links=links)
    theirs = {n: np.empty((len(s), 3)) for n in JOINT_NAMES}
    for i, x in enumerate(zip(s, sd, sdd, strict=True)):
        platform.set_state(*x)
        _, forces = platform.joint_forces()
        for n in JOINT_NAMES:
            theirs[n][i] = forces[n]
    for n in JOINT_NAMES:
        ours = getattr(R, n)
        scale = np.abs(theirs[n]).max()
        assert scale > 100.0, n  # every joint is loaded
        np.testing.assert_allclose(
            ours, theirs[n], rtol=0, atol=max(RTOL_F * scale, ATOL_F), err_msg=n
        )
