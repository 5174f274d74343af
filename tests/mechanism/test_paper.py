"""The paper's expressions (Eq. 3.2-3.5, as printed) against the project's derivation."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import random_q
from loadersim import DesignError, Mechanism
from loadersim.mechanism.differential import (
    jacobian_omega,
    jacobian_v,
    platform_motion,
    rates_from_omega,
)
from loadersim.mechanism.paper import paper_terms

# Two independent closed forms of the same quantities: they agree to rounding.
# 1e-12 relative leaves room for the paper's reciprocal radii (e.g. 1/r4y near 0).
RTOL = 1e-12


@pytest.fixture
def s(mech, rng):
    return mech.inverse(random_q(mech, rng, 500))


def _rel(a, b):
    return np.abs(a - b).max() / np.abs(b).max()


def test_J_omega_as_printed(mech, s):
    assert _rel(paper_terms(mech, s).J_omega, jacobian_omega(mech, s)) <= RTOL


def test_J_v_as_printed(mech, s):
    assert _rel(paper_terms(mech, s).J_v, jacobian_v(mech, s)) <= RTOL


def test_eq_3_3_as_printed(mech, s, rng):
    w = rng.normal(size=s.shape)
    assert _rel(paper_terms(mech, s).rates_from_omega(w), rates_from_omega(mech, s, w)) <= RTOL


def test_eq_3_4_as_printed(mech, s, rng):
    # v_Ok = (omega_2 x d2o) d2 + omega_p x (b2 y_p + r_pk), omega_2 = s4_dot / r2 x_r.
    sd = rng.normal(size=s.shape)
    pt = paper_terms(mech, s)
    pose = mech.forward(s)
    P = pose.points
    d2vec = P["B2"] - P["A2"]
    omega_p = np.einsum("nij,nj->ni", pt.J_omega, sd)
    omega_2 = (sd[:, 1] / pt.r2)[:, None] * np.array([1.0, 0.0, 0.0])
    v = np.cross(omega_2, d2vec) + np.cross(omega_p, 0.3 * pose.R[:, :, 1] + P["Ok"] - P["Op"])
    assert _rel(v, platform_motion(mech, s, sd).v_Ok) <= RTOL


def test_radii_meaning(mech, s):
    # r1y = b1 (z_p . s1o): d s1/d pitch at fixed s4 (here B1 = Op - b1 x_p); r2 = d s4/d psi2.
    pt = paper_terms(mech, s)
    from loadersim.mechanism.differential import joint_jacobian

    G = joint_jacobian(mech, s)
    np.testing.assert_allclose(pt.r1y, G[:, 0, 1], rtol=1e-13)
    # At the reference pose: r1y = b1 = 0.8 m (z_p = s1o = z_r); r2 = -(x_r x A2C4) . s4o
    # with A2C4 = (0, 0.1, 0.23), s4o = (0, 0.51, -0.22)/s4: r2 = -0.1393/0.5554 m (analytic).
    ref = paper_terms(mech, mech.s_reference)
    assert ref.r1y == pytest.approx(0.8, abs=1e-15)
    assert ref.r2 == pytest.approx(-(0.23 * 0.51 + 0.1 * 0.22) / np.hypot(0.51, 0.22), rel=1e-14)
    # At zero pitch the platform does not turn about z_p: r4z is infinite, h4 finite.
    assert np.isinf(ref.r4z) and np.all(np.isfinite(ref.h4))


def test_layout_is_required(mech):
    d = mech.to_dict()
    d["points_m"]["B1"] = [-0.8, 0.0, 0.40]  # B1 off the x_p axis
    other = Mechanism.from_dict(d)
    with pytest.raises(DesignError, match="-x_p axis"):
        paper_terms(other, other.s_reference)
