"""Gravity forces over the workspace (``loadersim.mechanism.statics``) and the dynamics commands."""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import random_q
from conftest import run_cli as run
from loadersim.mechanism.dynamics import GRAVITY, inverse_dynamics
from loadersim.mechanism.statics import gravity_forces, statics_map


def _z_Ok(mech, s):
    return mech.forward(s).points["Ok"][..., 2]


def test_holding_forces_are_the_gradient_of_the_potential_energy(mech, rng):
    """At rest, virtual work gives F . ds = dV: F_i = m g dz_Ok/ds_i (an independent path).

    Central differences with h = 1e-6 m: truncation ~ h^2 |z'''| ~ 1e-12 m/m, rounding
    ~ eps |z| / h ~ 2e-10 m/m; times m g = 7848 N that is ~2e-6 N on forces of up to
    ~1e4 N and down to ~1 N near the zero lines, hence atol 1e-5 N and rtol 1e-7.
    """
    q = random_q(mech, rng, 200)
    s = mech.inverse(q)
    h = 1e-6
    grad = np.empty_like(s)
    for i in range(2):
        e = np.zeros(2)
        e[i] = h
        grad[:, i] = (_z_Ok(mech, s + e) - _z_Ok(mech, s - e)) / (2 * h)
    F_fd = mech.mass * -GRAVITY[2] * grad
    np.testing.assert_allclose(gravity_forces(mech, q), F_fd, rtol=1e-7, atol=1e-5)


def test_no_holding_force_in_the_middle_position(mech):
    """Paper, section 2: in the middle position the actuators carry none of the weight.

    Ok is straight above the axes the platform turns about there, so J_v^T g = 0 up to
    rounding of products of metre-sized numbers with m g = 7848 N: ~1e-12 N.
    """
    np.testing.assert_allclose(gravity_forces(mech, [0.0, 0.0]), 0.0, atol=1e-9)


def test_statics_map_matches_pointwise_forces_and_masks_outside(mech):
    sm = statics_map(mech, n=31)
    assert sm.F.shape == (31, 31, 2)
    assert np.all(np.isnan(sm.F[~sm.valid])) and np.all(np.isfinite(sm.F[sm.valid]))
    Q = np.stack(np.meshgrid(sm.roll, sm.pitch), axis=-1)
    np.testing.assert_array_equal(sm.F[sm.valid], gravity_forces(mech, Q[sm.valid]))
    summ = sm.summary()
    assert summ["box_covered"]
    # The box's corners are inside it: its peak is at least that of the corners.
    hr, hp = np.deg2rad(12.6) / 2, np.deg2rad(10.6) / 2
    corners = gravity_forces(mech, [[hr, hp], [-hr, hp], [hr, -hp], [-hr, -hp]])
    assert summ["max_abs_F4_measured_box_N"] >= np.abs(corners[:, 1]).max() - 1e-9


# ---------------------------------------------------------------------- commands


def test_statics_command_writes_png_and_json(capsys, tmp_path):
    png = tmp_path / "st.png"
    code, out, err = run(capsys, "statics", "-o", str(png), "--n", "31", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert d["max_abs_F4_N"] >= d["max_abs_F4_measured_box_N"] > 0


def test_forces_command_converts_angle_rates_and_matches_the_library(capsys, mech):
    """The command's (q, q_dot, q_ddot) -> (s, s_dot, s_ddot) against finite differences.

    s(t) = inverse(q + t qd + t^2/2 qdd): s_dot = s'(0), s_ddot = s''(0) by central
    differences with h = 1e-4 s: truncation ~ h^2 ~ 1e-8 relative, hence rtol 1e-6.
    """
    q, qd, qdd = np.array([0.05, -0.03]), np.array([0.4, -0.3]), np.array([3.0, 2.0])
    qd_, qdd_ = qd.tolist(), qdd.tolist()
    argv = ["forces", *map(repr, q.tolist()), "--roll-rate", repr(qd_[0]), "--pitch-rate"]
    argv += [repr(qd_[1]), "--roll-acc", repr(qdd_[0]), "--pitch-acc", repr(qdd_[1]), "--json"]
    code, out, err = run(capsys, *argv)
    assert code == 0, err
    d = json.loads(out)
    h = 1e-4

    def s_at(t):
        return mech.inverse(q + t * qd + 0.5 * t * t * qdd)

    sd_fd = (s_at(h) - s_at(-h)) / (2 * h)
    sdd_fd = (s_at(h) - 2 * s_at(0.0) + s_at(-h)) / h**2
    np.testing.assert_allclose(d["sd"], sd_fd, rtol=1e-6)
    np.testing.assert_allclose(d["sdd"], sdd_fd, rtol=1e-5)
    F = inverse_dynamics(mech, d["s"], d["sd"], d["sdd"])
    np.testing.assert_allclose(d["F"], F, rtol=1e-15, atol=1e-12)
    parts = np.add(np.add(d["F_gravity"], d["F_inertia"]), d["F_gyroscopic"])
    np.testing.assert_allclose(parts, d["F"], rtol=1e-12)
    np.testing.assert_allclose(d["power"], np.multiply(d["F"], d["sd"]), rtol=1e-15)


def test_forces_at_rest_are_the_holding_forces(capsys, mech):
    code, out, _ = run(capsys, "forces", "--deg", "4", "-2", "--json")
    assert code == 0
    np.testing.assert_allclose(
        json.loads(out)["F"], gravity_forces(mech, np.deg2rad([4.0, -2.0])), rtol=1e-14
    )


@pytest.mark.slow
@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["forces", "nan", "0"], "ROLL"),
        (["forces", "0", "0", "--pitch-acc", "inf"], "--pitch-acc"),
        (["forces", "--deg", "30", "0"], "outside the stroke"),
        (["forces", "x", "0"], "x"),
        (["statics", "-o", "maps.pdf"], ".png"),
    ],
)
def test_dynamics_commands_reject_bad_input(capsys, tmp_path, monkeypatch, argv, needle):
    monkeypatch.chdir(tmp_path)
    code, out, err = run(capsys, *argv)
    assert code == 2 and err.count("\n") == 1 and needle in err
    assert "Traceback" not in out + err
