"""The dynamics take a Pose in place of the actuator lengths s (issue 11).

A caller that has solved the position problem (``forward`` or ``pose_from_angles``)
passes its Pose; the dynamics then use the Pose's solved terms instead of solving
the problem again. From ``forward`` those terms are the very numbers the dynamics
would compute from s, so every result is identical bit for bit.
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import random_q
from loadersim import InputError, Mechanism
from loadersim.mechanism.dynamics import (
    actuator_space_dynamics,
    force_split,
    forward_dynamics,
    inverse_dynamics,
    mass_matrix,
)
from loadersim.mechanism.kinematics import forward, pose_from_angles
from test_dynamics import LINKS


@pytest.fixture
def motion(mech, rng):
    """60 seeded states inside the workspace, rates and accelerations and forces of a ride."""
    n = 60
    s = mech.inverse(random_q(mech, rng, n))
    return s, rng.normal(0.0, 0.5, (n, 2)), rng.normal(0.0, 5.0, (n, 2)), rng.normal(0, 5e3, (n, 2))


def _all(mech, s, sd, sdd, F, links):
    split = force_split(mech, s, sd, sdd, links=links)
    asd = actuator_space_dynamics(mech, s, sd, links=links)
    return [
        inverse_dynamics(mech, s, sd, sdd, links=links),
        *(getattr(split, n) for n in ("total", "gravity", "inertia", "gyroscopic", "friction")),
        asd.M,
        asd.h,
        asd.g,
        mass_matrix(mech, s, links=links),
        forward_dynamics(mech, s, sd, F, links=links),
    ]


@pytest.mark.parametrize("links", [None, LINKS])
def test_pose_from_forward_gives_identical_results(mech, motion, links):
    s, sd, sdd, F = motion
    by_s = _all(mech, s, sd, sdd, F, links)
    by_pose = _all(mech, forward(mech, s), sd, sdd, F, links)
    for a, b in zip(by_pose, by_s, strict=True):
        assert a.shape == b.shape
        np.testing.assert_array_equal(a, b)


def test_pose_broadcasts_like_s(mech, motion):
    s, sd, sdd, F = motion
    sd3 = np.stack([sd, 2 * sd, -sd])  # (3, n, 2) against a Pose of shape (n,)
    a = inverse_dynamics(mech, forward(mech, s), sd3, sdd)
    np.testing.assert_array_equal(a, inverse_dynamics(mech, s, sd3, sdd))
    b = forward_dynamics(mech, forward(mech, s), sd3, F)
    np.testing.assert_array_equal(b, forward_dynamics(mech, s, sd3, F))


def test_pose_from_angles_agrees_with_its_lengths(mech, rng, motion):
    _, sd, sdd, _ = motion
    pose = pose_from_angles(mech, random_q(mech, rng, sd.shape[0]))
    a = inverse_dynamics(mech, pose, sd, sdd, links=LINKS)
    b = inverse_dynamics(mech, pose.s, sd, sdd, links=LINKS)
    # The Pose's cosines come from the angles, the lengths' from the closed form: they
    # differ by rounding (~1e-16), which the Jacobians' inverses amplify by far less than 1e3.
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * np.abs(b).max())


def test_pose_of_another_design_is_refused(mech, motion):
    other = Mechanism.from_dict({**mech.to_dict(), "name": "copy"})
    with pytest.raises(InputError, match="another design"):
        inverse_dynamics(other, forward(mech, motion[0]), motion[1], motion[2])
