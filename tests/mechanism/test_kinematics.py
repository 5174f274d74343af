"""Closed-form position problems: loop closure, round trips, shapes, errors."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import random_q
from loadersim import InputError, WorkspaceError
from loadersim.mechanism.kinematics import pose_from_angles

# Loop-closure and round-trip tolerance of the acceptance (issue 2): 1e-12 m / rad.
# The closed form is a few dozen flops from metre-sized inputs, so rounding is ~1e-15.
TOL = 1e-12


def _dist(a, b):
    return np.linalg.norm(a - b, axis=-1)


def test_loop_closure_at_1e5_random_poses(mech, rng):
    q = random_q(mech, rng, 100_000)
    s = mech.inverse(q)
    pose = mech.forward(s)
    P, P0 = pose.points, mech.points
    # Every distance a joint or a rigid body imposes, against the reference pose.
    pairs = [
        ("A2", "B2"),
        ("A2", "C4"),
        ("B2", "C4"),  # rocker 2 (rigid)
        ("A3", "B3"),  # rocker 3
        ("B1", "B2"),
        ("B1", "B3"),
        ("B2", "B3"),
        ("B1", "Ok"),
        ("B2", "Ok"),
        ("B3", "Ok"),
        ("Op", "Ok"),
        ("Op", "B1"),  # platform (rigid)
    ]
    for a, b in pairs:
        err = np.abs(_dist(P[a], P[b]) - np.linalg.norm(P0[a] - P0[b]))
        assert err.max() <= TOL, (a, b, err.max())
    # Actuator lengths.
    assert np.abs(_dist(P["A1"], P["B1"]) - s[:, 0]).max() <= TOL
    assert np.abs(_dist(P["A4"], P["C4"]) - s[:, 1]).max() <= TOL
    # Revolute axes along x_r: rocker points stay in the plane x = x0 of A2, A3.
    for n in ("B2", "B3", "C4"):
        assert np.abs(P[n][:, 0] - P0["A2"][0]).max() <= TOL
    # Op is the midpoint of B2B3; R is a rotation; B1, Ok are carried by R.
    assert np.abs(P["Op"] - 0.5 * (P["B2"] + P["B3"])).max() <= TOL
    R = pose.R
    assert np.abs(R @ np.swapaxes(R, -1, -2) - np.eye(3)).max() <= TOL
    assert np.abs(np.linalg.det(R) - 1).max() <= TOL
    np.testing.assert_allclose(R[:, :, 1], (P["B3"] - P["B2"]) / 0.6, rtol=0, atol=TOL)
    # Round trips.
    assert np.abs(pose.q - q).max() <= TOL
    assert np.abs(mech.inverse(pose.q) - s).max() <= TOL


def test_R_is_rx_ry(mech, rng):
    # R = Rx(roll) @ Ry(pitch), composed from elementary rotations (analytic).
    q = random_q(mech, rng, 50)
    R = pose_from_angles(mech, q).R
    for (r, p), Ri in zip(q, R, strict=True):
        c, s = np.cos(r), np.sin(r)
        Rx = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
        c, s = np.cos(p), np.sin(p)
        Ry = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
        np.testing.assert_allclose(Ri, Rx @ Ry, rtol=0, atol=1e-15)


def test_reference_pose(mech):
    pose = mech.forward(mech.s_reference)
    assert abs(pose.roll) < 1e-15 and abs(pose.pitch) < 1e-15
    for n, p in mech.points.items():
        np.testing.assert_allclose(pose.points[n], p, rtol=0, atol=1e-15)


def test_signs(mech):
    # docs/conventions.md: positive roll raises the left side (+y); positive pitch
    # (about +y_p) lowers the front, i.e. raises the rear point B1 and lengthens s1.
    s_roll = mech.inverse([0.05, 0.0])
    s_pitch = mech.inverse([0.0, 0.05])
    assert s_roll[1] > mech.s_reference[1]
    assert s_pitch[0] > mech.s_reference[0]
    pts = pose_from_angles(mech, [0.05, 0.0]).points
    assert pts["B3"][2] > pts["B2"][2]


@pytest.mark.parametrize("shape", [(), (1,), (3, 1), (2, 3)])
def test_batch_shapes(mech, rng, shape):
    n = int(np.prod(shape))
    q = random_q(mech, rng, n).reshape(*shape, 2)
    s = mech.inverse(q)
    assert s.shape == (*shape, 2)
    pose = mech.forward(s)
    assert pose.roll.shape == shape and pose.R.shape == (*shape, 3, 3)
    assert all(v.shape == (*shape, 3) for v in pose.points.values())
    # Each sample equals its own unbatched evaluation, bit for bit.
    flat = s.reshape(-1, 2)
    for i in range(n):
        one = mech.forward(flat[i])
        assert one.roll == pose.roll.reshape(-1)[i]


def test_out_of_stroke_raises_or_masks(mech):
    s = np.array([[0.5, 0.55], [0.70, 0.55], [0.5, 0.46]])
    with pytest.raises(WorkspaceError, match=r"s1 = 0\.7 m at sample \(1,\) is outside the stroke"):
        mech.forward(s)
    pose = mech.forward(s, strict=False)
    np.testing.assert_array_equal(pose.valid, [True, False, False])
    np.testing.assert_array_equal(pose.assembled, [True, True, True])
    assert np.all(np.isfinite(pose.roll))


def test_unassemblable_raises_or_masks(mech):
    # s4 = 2 m: actuator 4 cannot reach rocker 2 (c2 + |A2A4| = 0.96 m).
    s = np.array([[0.5, 2.0], [0.5, 0.55]])
    with pytest.raises(WorkspaceError, match="cannot be assembled"):
        mech.forward(s)
    pose = mech.forward(s, strict=False)
    np.testing.assert_array_equal(pose.assembled, [False, True])
    np.testing.assert_array_equal(pose.valid, [False, True])
    assert np.isnan(pose.roll[0]) and np.isfinite(pose.roll[1])
    # s1 too long to reach the platform at any pitch.
    with pytest.raises(WorkspaceError, match="cannot be assembled"):
        mech.forward([3.0, 0.55])
    with pytest.raises(WorkspaceError, match="cannot be assembled"):
        mech.inverse([1.2, 0.0])


def test_inverse_out_of_stroke(mech):
    with pytest.raises(WorkspaceError, match="outside the stroke"):
        mech.inverse([0.0, np.deg2rad(15)])
    s = mech.inverse([0.0, np.deg2rad(15)], strict=False)
    assert s[0] > mech.stroke[0, 1]


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ([0.5, np.nan], "non-finite"),
        ([0.5, np.inf], "non-finite"),
        (["a", 0.5], "must be numeric"),
        ([0.5, 0.5, 0.5], r"shape \(\.\.\., 2\)"),
        (0.5, r"shape \(\.\.\., 2\)"),
    ],
)
def test_bad_input(mech, value, message):
    with pytest.raises(InputError, match=message):
        mech.forward(value)
    with pytest.raises(InputError, match=message):
        mech.inverse(value)


def test_near_the_stroke_ends(mech):
    # A hair inside and outside the stroke limits (explicit tests near the boundary).
    lo, hi = mech.stroke[1]
    for x, ok in ((lo + 1e-12, True), (lo - 1e-12, False), (hi - 1e-12, True), (hi + 1e-12, False)):
        assert bool(mech.forward([0.5, x], strict=False).valid) is ok
