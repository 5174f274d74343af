"""The compiled kernel (``loadersim.mechanism._fast``) against the NumPy reference."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import random_q
from loadersim.mechanism import _fast
from loadersim.mechanism.dynamics import inverse_dynamics
from loadersim.planning.planner import _motion

pytestmark = pytest.mark.skipif(not _fast.AVAILABLE, reason="numba is not installed")


def test_kernel_equals_the_numpy_reference(mech, rng):
    """Same formulas, other arithmetic order: rounding only.

    Lengths, rates and accelerations agree to ~1e-15 relative; forces (up to ~1e5 N,
    through a division by the moment arms) to ~1e-14; 1e-12 leaves a margin of 100.
    """
    n = 2000
    q = random_q(mech, rng, n)
    qd = rng.normal(0.0, 0.5, (n, 2))
    qdd = rng.normal(0.0, 5.0, (n, 2))
    s, sd, sdd, omega, v, a, F, ok = _fast.motion_forces_q(mech, q, qd, qdd)
    assert ok.all()
    ref = _motion(mech, q, qd, qdd)  # its forces take the Pose solved from q
    F_s = inverse_dynamics(mech, ref[0], ref[1], ref[2])  # the forces solved again from s
    for x, y in zip((s, sd, sdd, omega, v, a, F, F), (*ref, F_s), strict=True):
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-12 * np.abs(y).max())


def test_kernel_flags_poses_outside_the_strokes(mech):
    q = np.deg2rad([[0.0, 0.0], [30.0, 0.0], [0.0, 40.0], [80.0, 0.0]])
    z = np.zeros_like(q)
    ok = _fast.motion_forces_q(mech, q, z, z)[-1]
    # Inside: the middle; outside the strokes (30 deg roll, 40 deg pitch); 80 deg of
    # roll cannot be assembled at all (workspace.py: the roll range is about +-13 deg).
    assert ok.tolist() == [True, False, False, False]
