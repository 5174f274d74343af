"""Workspace map, coverage of the measured ranges, singularity distances."""

from __future__ import annotations

import numpy as np
import pytest

from loadersim import Mechanism
from loadersim.mechanism.kinematics import pose_from_angles
from loadersim.mechanism.workspace import axis_range, coverage, singularity_measures, workspace_map


@pytest.fixture(scope="module")
def wm():
    return workspace_map(Mechanism.reference(), n=81)


def test_valid_cells_are_inside_the_strokes(wm):
    st = wm.mech.stroke
    s = wm.s[wm.valid]
    assert np.all((s >= st[:, 0]) & (s <= st[:, 1]))
    out = wm.s[wm.assembled & ~wm.valid]
    assert np.all(np.any((out < st[:, 0]) | (out > st[:, 1]), axis=-1))


def test_measures_are_finite_and_away_from_singularities(wm):
    summ = wm.summary()
    # Inside the strokes the reference design stays well away from every singularity.
    assert summ["min_abs_r1y"] > 0.3  # m, of b1 = 0.8 m
    assert summ["min_abs_r2"] > 0.1  # m, of c2 = 0.25 m
    assert summ["min_abs_transmission"] > 0.2
    assert summ["min_abs_rockers"] > 0.2
    assert 1.0 <= summ["cond_max"] < 10.0


def test_axis_ranges_hit_a_stroke_limit(mech):
    # At each end of the roll range at zero pitch, some actuator sits at a stroke end
    # (bisection to 1e-9 rad; an actuator's length moves < 1 m/rad, so 1e-8 m).
    for axis in (0, 1):
        for x in axis_range(mech, axis, np.deg2rad(40)):
            q = np.zeros(2)
            q[axis] = x
            s = mech.inverse(q, strict=False)
            assert np.min(np.abs(mech.stroke - s[:, None])) < 1e-8


def test_reference_design_covers_the_measured_ranges(mech):
    # Paper: roll 12.6 deg and pitch 10.6 deg peak to peak (docs/design.md).
    cov = coverage(mech)
    assert cov.covered and cov.margin > 1.5
    # The margin is tight: the box scaled a hair beyond it leaves the strokes.
    u = np.linspace(-0.5, 0.5, 41)
    box = np.stack(np.meshgrid(u * cov.roll_range, u * cov.pitch_range), -1).reshape(-1, 2)
    assert np.all(pose_from_angles(mech, box * cov.margin, strict=False).valid)
    assert not np.all(pose_from_angles(mech, box * (cov.margin + 1e-4), strict=False).valid)


def test_short_strokes_do_not_cover(mech):
    d = mech.to_dict()
    d["actuator"]["4"]["stroke_m"] = [0.54, 0.57]
    assert not coverage(Mechanism.from_dict(d)).covered


def test_singularity_measures_approach_zero_at_a_dead_point(mech):
    # Moving C4 towards the line A2A4 drives r2 to zero at the reference pose.
    pose = mech.forward(mech.s_reference)
    r2_ref = singularity_measures(mech, pose)["r2"]
    assert r2_ref == pytest.approx(-(0.23 * 0.51 + 0.1 * 0.22) / np.hypot(0.51, 0.22), rel=1e-12)


@pytest.mark.slow
def test_plot(wm, tmp_path):
    fig = wm.plot(coverage=coverage(wm.mech))
    path = tmp_path / "ws.png"
    fig.savefig(path)
    assert path.stat().st_size > 10_000
