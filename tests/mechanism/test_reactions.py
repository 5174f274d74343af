"""Joint reaction forces by balance laws (the MuJoCo comparison is in test_crosscheck_mujoco).

Expected values: Newton's law of the whole mechanism (the frame joints carry the
weights and the momentum change of every body), of the platform alone, the paper's
statement that A2 and A3 carry the cab's weight at the middle position, and the
directions a massless leg can transmit.
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import random_q
from loadersim import InputError, WorkspaceError
from loadersim.mechanism.differential import platform_motion
from loadersim.mechanism.dynamics import inverse_dynamics
from loadersim.mechanism.kinematics import forward
from loadersim.mechanism.reactions import JOINT_NAMES, joint_reactions
from test_dynamics import LINKS

G = np.array([0.0, 0.0, -9.81])


@pytest.fixture
def states(mech, rng):
    n = 200
    s = mech.inverse(random_q(mech, rng, n))
    return s, rng.normal(0.0, 0.5, (n, 2)), rng.normal(0.0, 5.0, (n, 2))


def _rel(a, b, scale):
    return np.abs(np.asarray(a) - np.asarray(b)).max() / scale


def test_middle_position_at_rest_A2_A3_carry_the_weight(mech):
    """Paper, section 2: no force in the actuators, the weight on A2 and A3.

    Massless legs with F = 0 carry nothing (B1 = C4 = A1 = A4 = 0). By the symmetry
    of the reference design A2 and A3 each carry half of m_p g = 7848 N vertically;
    the rockers lean inwards, A2B2 and A3B3 along (0, +-0.15, 0.35) m, and being
    loaded at two joints only they push along themselves: a lateral force of
    (W / 2) 0.15 / 0.35 = 1681.71... N each, outwards. Rounding: 1e-9 N absolute.
    """
    z = np.zeros(2)
    R = joint_reactions(mech, mech.s_reference, z, z)
    W = mech.mass * 9.81
    for n in ("A1", "A4", "B1", "C4"):
        np.testing.assert_allclose(getattr(R, n), 0.0, atol=1e-9)
    lateral = W / 2 * 0.15 / 0.35
    np.testing.assert_allclose(R.A2, [0.0, lateral, W / 2], atol=1e-9)
    np.testing.assert_allclose(R.A3, [0.0, -lateral, W / 2], atol=1e-9)
    np.testing.assert_allclose(R.B2 + R.B3, [0.0, 0.0, W], atol=1e-9)


@pytest.mark.parametrize("links", [None, LINKS], ids=["platform", "with-links"])
def test_static_balance(mech, rng, links):
    """At rest anywhere: platform sum R_B + m g = 0, and the frame joints carry every weight.

    Rounding of reactions up to ~1e5 N near the stroke ends: 1e-12 relative.
    """
    s = mech.inverse(random_q(mech, rng, 300))
    z = np.zeros_like(s)
    R = joint_reactions(mech, s, z, z, links=links)
    scale = max(np.abs(getattr(R, n)).max() for n in JOINT_NAMES)
    np.testing.assert_allclose(R.B1 + R.B2 + R.B3 + mech.mass * G, 0.0, atol=1e-12 * scale)
    weight = mech.mass
    if links is not None:
        weight += sum(v.mass for v in vars(links).values())
    frame = R.A1 + R.A2 + R.A3 + R.A4
    np.testing.assert_allclose(frame + weight * G, 0.0, atol=1e-12 * scale)


def test_platform_newton_euler_in_motion(mech, states):
    """Platform: sum of joint forces = m (a_Ok - g), their moment about O_k = I eps + w x I w."""
    s, sd, sdd = states
    R = joint_reactions(mech, s, sd, sdd)
    pm = platform_motion(mech, s, sd, sdd)
    pose = forward(mech, s)
    P = pose.points
    f = mech.mass * (pm.a_Ok - G)
    scale = np.abs(f).max()
    np.testing.assert_allclose(R.B1 + R.B2 + R.B3, f, atol=1e-12 * scale)
    I = pose.R @ mech.inertia @ np.swapaxes(pose.R, -1, -2)  # noqa: E741
    Iw = np.einsum("nij,nj->ni", I, pm.omega)
    tau = np.einsum("nij,nj->ni", I, pm.epsilon) + np.cross(pm.omega, Iw)
    moment = sum(np.cross(P[n] - P["Ok"], getattr(R, n)) for n in ("B1", "B2", "B3"))
    np.testing.assert_allclose(moment, tau, atol=1e-12 * scale)


def test_massless_legs_push_along_their_axes(mech, states):
    """R_B1 = F1 e1 = R_A1 and R_C4 = F4 e4 = R_A4 (two-force members)."""
    s, sd, sdd = states
    R = joint_reactions(mech, s, sd, sdd)
    F = inverse_dynamics(mech, s, sd, sdd)
    np.testing.assert_array_equal(R.F, F)
    P = forward(mech, s).points
    for (base, tip), Fi in zip((("A1", "B1"), ("A4", "C4")), F.T, strict=True):
        e = (P[tip] - P[base]) / np.linalg.norm(P[tip] - P[base], axis=-1, keepdims=True)
        scale = np.abs(F).max()
        np.testing.assert_allclose(getattr(R, tip), Fi[:, None] * e, atol=1e-12 * scale)
        np.testing.assert_array_equal(getattr(R, base), getattr(R, tip))


def test_massless_rocker_3_is_a_two_force_member(mech, states):
    """Massless rocker 3 (joints A3, B3 only): R_A3 = R_B3, in-plane part along A3B3.

    The revolute joint A3 carries no moment about x_r, so the plane (y, z) part of
    the force is along the rocker; the x_r part (along the axis) is carried with a
    bearing moment, which a 3-D revolute joint can take.
    """
    s, sd, sdd = states
    R = joint_reactions(mech, s, sd, sdd)
    P = forward(mech, s).points
    r3 = P["B3"] - P["A3"]
    scale = np.abs(R.B3).max()
    np.testing.assert_allclose(np.cross(r3, R.B3)[:, 0], 0.0, atol=1e-12 * scale)
    assert np.abs(R.B3[:, 0]).max() > 1.0  # the axial part is real
    np.testing.assert_allclose(R.A3, R.B3, atol=1e-12 * scale)


@pytest.mark.parametrize("links", [None, LINKS], ids=["platform", "with-links"])
def test_revolute_joints_carry_no_moment_about_their_axis(mech, states, links):
    """The x_r moment at A2, A3 comes out zero: a check of F4 and of the B3 split.

    Bearing moments reach ~1e3 N m; rounding ~1e-12 relative.
    """
    R = joint_reactions(mech, *states, links=links)
    for M in (R.moment_A2, R.moment_A3):
        scale = np.abs(M).max()
        assert scale > 10.0
        np.testing.assert_allclose(M[:, 0], 0.0, atol=1e-12 * scale)


def test_magnitudes_and_shapes(mech, rng):
    s = mech.inverse(random_q(mech, rng, 6)).reshape(2, 3, 2)
    z = np.zeros_like(s)
    R = joint_reactions(mech, s, z, z)
    assert R.A2.shape == (2, 3, 3) and R.F.shape == (2, 3, 2)
    mag = R.magnitudes()
    assert set(mag) == set(JOINT_NAMES)
    np.testing.assert_allclose(mag["B2"], np.linalg.norm(R.B2, axis=-1))
    one = joint_reactions(mech, s[1, 2], z[1, 2], z[1, 2])
    assert one.B3.shape == (3,)
    np.testing.assert_allclose(one.B3, R.B3[1, 2], rtol=1e-15, atol=1e-9)


def test_bad_input(mech):
    z = np.zeros(2)
    with pytest.raises(InputError, match="sd must have shape"):
        joint_reactions(mech, mech.s_reference, [0.0], z)
    with pytest.raises(InputError, match="non-finite"):
        joint_reactions(mech, mech.s_reference, z, [np.nan, 0.0])
    with pytest.raises(WorkspaceError, match="outside the stroke"):
        joint_reactions(mech, [0.2, 0.55], z, z)
    with pytest.raises(InputError, match="links must be a LinkInertia"):
        joint_reactions(mech, mech.s_reference, z, z, links=3)


def test_blocks_do_not_change_the_result(mech, rng):
    """More states than one block (8192): every sample as if computed alone (elementwise)."""
    n = 8192 + 7
    s = mech.inverse(random_q(mech, rng, n))
    sd = rng.normal(0.0, 0.5, (n, 2))
    sdd = rng.normal(0.0, 5.0, (n, 2))
    R = joint_reactions(mech, s, sd, sdd, links=LINKS)
    tail = joint_reactions(mech, s[-9:], sd[-9:], sdd[-9:], links=LINKS)
    for name in (*JOINT_NAMES, "moment_A2", "F"):
        np.testing.assert_array_equal(getattr(R, name)[-9:], getattr(tail, name))
    F = inverse_dynamics(mech, s, sd, sdd, links=LINKS)
    np.testing.assert_array_equal(
        F[-9:], inverse_dynamics(mech, s[-9:], sd[-9:], sdd[-9:], links=LINKS)
    )
    np.testing.assert_array_equal(R.F, F)
    assert joint_reactions(mech, np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2))).B2.shape == (
        0,
        3,
    )
