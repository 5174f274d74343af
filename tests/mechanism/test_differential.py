"""Velocity and acceleration level against central finite differences of the closed form."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import random_q
from loadersim import InputError
from loadersim.mechanism.differential import (
    accelerations_from_epsilon,
    jacobian_omega,
    jacobian_v,
    joint_jacobian,
    platform_motion,
    rates_from_omega,
)

# Acceptance (issue 2): match central finite differences to <= 1e-7 relative.
# With step H = 1e-6 the truncation error is ~H^2 |f'''| ~ 1e-12 and the rounding
# error ~ eps |f| / H ~ 1e-10, both well below the bound.
H = 1e-6
RTOL = 1e-7


def _rel(a, b):
    return np.abs(a - b).max() / np.abs(b).max()


@pytest.fixture
def states(mech, rng):
    n = 200
    s = mech.inverse(random_q(mech, rng, n))
    sd = rng.normal(0.0, 0.3, (n, 2))
    sdd = rng.normal(0.0, 3.0, (n, 2))
    return s, sd, sdd


def _omega_from_R(R, Rdot):
    W = Rdot @ np.swapaxes(R, -1, -2)  # skew(omega)
    return np.stack([W[..., 2, 1], W[..., 0, 2], W[..., 1, 0]], axis=-1)


def test_J_omega_against_dR_dt(mech, states):
    s, sd, _ = states
    R = mech.forward(s).R
    Rdot = (mech.forward(s + H * sd).R - mech.forward(s - H * sd).R) / (2 * H)
    omega_fd = _omega_from_R(R, Rdot)
    omega = np.einsum("nij,nj->ni", jacobian_omega(mech, s), sd)
    assert _rel(omega, omega_fd) <= RTOL


def test_J_v_against_dOk_dt(mech, states):
    s, sd, _ = states
    Ok = (mech.forward(s + H * sd).points["Ok"] - mech.forward(s - H * sd).points["Ok"]) / (2 * H)
    v = np.einsum("nij,nj->ni", jacobian_v(mech, s), sd)
    assert _rel(v, Ok) <= RTOL


def test_joint_jacobian_against_ds_dq(mech, states):
    s, _, _ = states
    q = mech.forward(s).q
    G = joint_jacobian(mech, s)
    for j in range(2):
        e = np.zeros(2)
        e[j] = H
        fd = (mech.inverse(q + e) - mech.inverse(q - e)) / (2 * H)
        assert _rel(G[..., j], fd) <= RTOL
    # The four-bar does not see the pitch: d s4 / d pitch = 0 exactly.
    assert np.all(G[..., 1, 1] == 0.0)


def test_second_order_against_differentiated_velocities(mech, states):
    # Along s(t) = s + sd t + sdd t^2 / 2, d omega/dt and d v_Ok/dt at t = 0.
    s, sd, sdd = states

    def motion(t):
        return platform_motion(mech, s + sd * t + 0.5 * sdd * t * t, sd + sdd * t)

    m = platform_motion(mech, s, sd, sdd)
    eps_fd = (motion(H).omega - motion(-H).omega) / (2 * H)
    a_fd = (motion(H).v_Ok - motion(-H).v_Ok) / (2 * H)
    assert _rel(m.epsilon, eps_fd) <= RTOL
    assert _rel(m.a_Ok, a_fd) <= RTOL
    qdd_fd = (motion(H).qd - motion(-H).qd) / (2 * H)
    assert _rel(m.qdd, qdd_fd) <= RTOL


def test_velocity_relations(mech, states):
    s, sd, _ = states
    m = platform_motion(mech, s, sd)
    roll = mech.forward(s).roll
    # omega = roll_dot x_r + pitch_dot y_p (analytic for R = Rx Ry).
    np.testing.assert_allclose(m.omega[:, 0], m.qd[:, 0], rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(m.omega[:, 1], m.qd[:, 1] * np.cos(roll), rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(m.omega[:, 2], m.qd[:, 1] * np.sin(roll), rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(
        m.omega, np.einsum("nij,nj->ni", jacobian_omega(mech, s), sd), rtol=1e-13, atol=1e-14
    )


def test_inverse_velocity_eq_3_3_round_trip(mech, states):
    s, sd, _ = states
    omega = platform_motion(mech, s, sd).omega
    # Rounding only (a 2x2 triangular solve): 1e-13 m/s.
    np.testing.assert_allclose(rates_from_omega(mech, s, omega[:, :2]), sd, rtol=0, atol=1e-13)


def test_accelerations_from_epsilon_round_trip(mech, states):
    s, sd, sdd = states
    eps = platform_motion(mech, s, sd, sdd).epsilon
    back = accelerations_from_epsilon(mech, s, sd, eps[:, :2])
    np.testing.assert_allclose(back, sdd, rtol=0, atol=1e-12)  # rounding of ~10 flops on O(10)


def test_J_omega_inverts_eq_3_3(mech, states):
    # J_inv @ J = I: the Eq. 3.3 matrix (rows x_r, y_r of J_omega) inverts rates_from_omega.
    s, _, _ = states
    J = jacobian_omega(mech, s)[:, :2, :]
    A = np.stack([rates_from_omega(mech, s, J[:, :, j]) for j in range(2)], axis=-1)
    np.testing.assert_allclose(A, np.broadcast_to(np.eye(2), A.shape), rtol=0, atol=1e-13)


@pytest.mark.parametrize("shape", [(), (1,), (3, 1)])
def test_shapes(mech, rng, shape):
    n = int(np.prod(shape))
    s = mech.inverse(random_q(mech, rng, n)).reshape(*shape, 2)
    sd = np.ones((*shape, 2)) * 0.1
    assert jacobian_omega(mech, s).shape == (*shape, 3, 2)
    assert jacobian_v(mech, s).shape == (*shape, 3, 2)
    m = platform_motion(mech, s, sd, sd)
    assert m.epsilon.shape == (*shape, 3) and m.qdd.shape == (*shape, 2)
    assert rates_from_omega(mech, s, sd).shape == (*shape, 2)


def test_bad_rates(mech):
    with pytest.raises(InputError, match="sd holds a non-finite"):
        platform_motion(mech, mech.s_reference, [np.nan, 0.0])
    with pytest.raises(InputError, match="omega_xy must have shape"):
        rates_from_omega(mech, mech.s_reference, [1.0, 2.0, 3.0])
