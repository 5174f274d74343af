"""Controller, gains and stability check, plan checks, actuator and sensor settings (issue 6)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from loadersim.control.controller import (
    ActuatorModel,
    Controller,
    SensorModel,
    Trajectory,
    check_plan,
    check_stability,
    gains_from_bandwidth,
)
from loadersim.errors import InputError, WorkspaceError
from loadersim.mechanism.dynamics import inverse_dynamics, mass_matrix


def sine_plan(mech, duration=1.0, fs=100.0):
    t = np.arange(round(duration * fs) + 1) / fs
    a, w = np.array([0.05, 0.04]), 2 * np.pi * np.array([0.5, 0.65])
    ph = np.outer(t, w)
    return Trajectory.from_angles(
        mech, t, a * np.sin(ph), a * w * np.cos(ph), -a * w**2 * np.sin(ph)
    )


def test_gains_place_the_poles(mech):
    """Roots of M_ii s^2 + Kd s + Kp: natural frequency 2 pi f, damping zeta (by construction)."""
    kp, kd, ki = gains_from_bandwidth(mech, [3.0, 5.0], [0.7, 0.3], integral_hz=[0.0, 0.5])
    m = np.diag(mass_matrix(mech, mech.s_reference))
    for i, (f, zeta) in enumerate(((3.0, 0.7), (5.0, 0.3))):
        r = np.roots([m[i], kd[i], kp[i]])
        wn = np.sqrt(np.prod(r).real)
        # Rounding of a quadratic's roots: a few ulps relative.
        np.testing.assert_allclose(wn, 2 * np.pi * f, rtol=1e-12)
        np.testing.assert_allclose(-r.real[0] / wn, zeta, rtol=1e-12)
    assert ki[0] == 0.0
    np.testing.assert_allclose(ki[1], kp[1] * 2 * np.pi * 0.5, rtol=1e-15)


def test_pure_p_is_unstable_when_sampled_marginal_in_continuous_time(mech):
    """ZOH on m x'' = u with u = -k x: det of the transition matrix is 1 + k T^2 / (2 m).

    (Phi = [[1, T], [0, 1]], Gamma = [T^2 / 2m, T / m]; the roots are complex, so
    the spectral radius is sqrt(det).)
    """
    kp, _, _ = gains_from_bandwidth(mech, 2.0, 0.0)
    m = np.diag(mass_matrix(mech, mech.s_reference))
    T = 1e-3
    with pytest.raises(InputError, match="spectral radius"):
        check_stability(mech, kp, 0.0, 0.0, 1.0 / T)
    margin = check_stability(mech, kp, 0.0, 0.0, None)
    np.testing.assert_allclose(margin, 0.0, atol=1e-9)  # poles on the imaginary axis
    # The sampled margin equals the closed form (computed with the check disabled).
    from loadersim.control.controller import _loop_matrix

    for i in range(2):
        rho = np.max(np.abs(np.linalg.eigvals(_loop_matrix(m[i], kp[i], 0, 0, None, T)[:2, :2])))
        np.testing.assert_allclose(rho, math.sqrt(1 + kp[i] * T**2 / (2 * m[i])), rtol=1e-12)


@pytest.mark.parametrize("side", ["low", "high"])
def test_pd_stability_boundary_is_the_jury_criterion(mech, side):
    """Sampled PD on a double integrator is stable iff kp T / 2 < kd < 2 m / T.

    Jury's test on z^2 - tr z + det: 1 + tr + det = 4 - 2 kd T / m > 0 and
    det = 1 - kd T / m + kp T^2 / (2 m) < 1. Checked 1 % either side of each edge.
    """
    m = np.diag(mass_matrix(mech, mech.s_reference))
    T = 0.01
    kp = np.full(2, 1e5)
    edge = kp * T / 2 if side == "low" else 2 * m / T
    inside, outside = (1.01, 0.99) if side == "low" else (0.99, 1.01)
    assert np.all(check_stability(mech, kp, edge * inside, 0.0, 1 / T) > 0)
    with pytest.raises(InputError, match="unstable gains for actuator 1"):
        check_stability(mech, kp, edge * outside, 0.0, 1 / T)


def test_force_lag_and_integral_enter_the_check(mech):
    kp, kd, ki = gains_from_bandwidth(mech, 10.0, 0.7, 2.0)
    assert np.all(check_stability(mech, kp, kd, ki, 1000.0) > 0)
    with pytest.raises(InputError, match="3 Hz force lag"):
        check_stability(mech, kp, kd, 0.0, 1000.0, lag_hz=3.0)
    # Continuous PID: m s^3 + kd s^2 + kp s + ki is Hurwitz iff kd kp > m ki (Routh).
    m = np.diag(mass_matrix(mech, mech.s_reference))
    ki_edge = kd * kp / m
    assert np.all(check_stability(mech, kp, kd, 0.99 * ki_edge, None) > 0)
    with pytest.raises(InputError, match="continuous time"):
        check_stability(mech, kp, kd, 1.01 * ki_edge, None)
    with pytest.raises(InputError, match="kd"):
        check_stability(mech, kp, -1.0, 0.0, 1000.0)


def test_step_is_the_control_law(mech, rng):
    """At plan samples, step = F_ff + Kp e + Kd e_dot with F_ff = inverse_dynamics (Eq. 3.7)."""
    p = sine_plan(mech)
    ctl = Controller.from_bandwidth(mech, 5.0, 0.8, plan=p)
    ff = inverse_dynamics(mech, p.s, p.sd, p.sdd)
    for k in rng.integers(0, p.t.size, 10):
        s = p.s[k] + rng.normal(0, 1e-3, 2)
        sd = p.sd[k] + rng.normal(0, 1e-2, 2)
        want = ff[k] + ctl.kp * (p.s[k] - s) + ctl.kd * (p.sd[k] - sd)
        got = ctl.step(p.t[k], tuple(s), tuple(sd))
        assert isinstance(got, tuple) and all(isinstance(x, float) for x in got)
        # Sums of a few O(1e4) N terms: rounding ~1e-11 N.
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
    pd = ctl.copy(feedforward=False)
    np.testing.assert_allclose(
        pd.step(p.t[3], p.s[3], p.sd[3]), 0.0, atol=0.0
    )  # on the plan: zero error, no feed-forward -> no force


def test_desired_interpolates_and_holds_the_ends(mech):
    p = sine_plan(mech)
    ctl = Controller.from_bandwidth(mech, 5.0, plan=p)
    mid = 0.5 * (p.t[10] + p.t[11])
    np.testing.assert_allclose(ctl.desired(mid)[:2], 0.5 * (p.s[10] + p.s[11]), rtol=1e-15)
    np.testing.assert_array_equal(ctl.desired(-5.0)[:2], p.s[0])
    np.testing.assert_array_equal(ctl.desired(p.t[-1] + 5.0)[:2], p.s[-1])
    with pytest.raises(InputError, match="no plan"):
        Controller.from_bandwidth(mech, 5.0).step(0.0, (0.5, 0.55), (0.0, 0.0))


def test_integral_accumulates_and_is_clamped(mech):
    """z_k = k e T (backward rectangle) until |Ki z| reaches the force limit."""
    s0 = mech.s_reference
    plan = Trajectory.hold(s0, 1.0, 100.0)
    ctl = Controller(mech, kp=1.0, kd=0.0, ki=1e5, feedforward=False, plan=plan, fs=100.0)
    e = np.array([0.01, -0.02])
    for _ in range(3):
        F = ctl.step(0.0, tuple(s0 - e), (0.0, 0.0))
    np.testing.assert_allclose(F, 1.0 * e + 1e5 * 3 * e * 0.01, rtol=1e-12)
    for _ in range(10_000):
        F = ctl.step(0.0, tuple(s0 - e), (0.0, 0.0))
    np.testing.assert_allclose(np.array(F) - e, np.sign(e) * mech.force_max, rtol=1e-12)
    ctl.reset()
    np.testing.assert_allclose(ctl.step(0.0, tuple(s0 - e), (0.0, 0.0)), e + 1e5 * e * 0.01)


def test_trajectory_hold_and_plan_checks(mech):
    h = Trajectory.hold(mech.s_reference, 0.5, 200.0)
    assert h.t.shape == (101,) and h.s.shape == (101, 2)
    assert check_plan(mech, h).t is not None
    with pytest.raises(InputError, match="shape"):
        check_plan(mech, Trajectory(h.t, h.s[:-1], h.sd, h.sdd))
    with pytest.raises(InputError, match="non-finite"):
        bad = h.sd.copy()
        bad[4, 0] = np.nan
        check_plan(mech, Trajectory(h.t, h.s, bad, h.sdd))
    with pytest.raises(InputError, match="not uniform"):
        check_plan(mech, Trajectory(h.t[::-1].copy(), h.s, h.sd, h.sdd))
    with pytest.raises(WorkspaceError, match="actuator 1"):
        s = h.s.copy()
        s[0, 0] = 0.2
        check_plan(mech, Trajectory(h.t, s, h.sd, h.sdd))


def test_actuator_and_sensor_settings(mech):
    np.testing.assert_array_equal(ActuatorModel().limits(mech), mech.force_max)
    np.testing.assert_array_equal(ActuatorModel(force_max=[1e3, 2e3]).limits(mech), [1e3, 2e3])
    for bad in ({"lag_hz": -1.0}, {"force_max": 0.0}, {"end_stop_stiffness": -1.0}):
        with pytest.raises(InputError):
            ActuatorModel(**bad)
    a = SensorModel(noise_s=1e-4, noise_sd=[1e-3, 2e-3], seed=5).noise(20_000)
    b = SensorModel(noise_s=1e-4, noise_sd=[1e-3, 2e-3], seed=5).noise(20_000)
    np.testing.assert_array_equal(a, b)
    # Sample standard deviation of 2e4 normals: relative error ~ 1/sqrt(2 n) = 0.5 %; 3 %.
    np.testing.assert_allclose(a.std(axis=0), [1e-4, 1e-4, 1e-3, 2e-3], rtol=0.03)
    assert not np.any(SensorModel().noise(5))
    with pytest.raises(InputError):
        SensorModel(resolution_s=-1e-6)


def test_the_old_name_of_the_control_rate_still_works_and_warns(mech):
    """issue 11, item 6: the control rate is fs; rate_hz= is its deprecated alias."""
    with pytest.warns(DeprecationWarning, match=r"Controller\(rate_hz=...\) is deprecated"):
        old = Controller.from_bandwidth(mech, 5.0, rate_hz=250.0)
    assert old.fs == 250.0 and old.period == 1 / 250.0
    with pytest.warns(DeprecationWarning, match="Controller.rate_hz is deprecated"):
        assert old.rate_hz == 250.0
    with pytest.raises(TypeError, match="both fs and its old name rate_hz"):
        Controller.from_bandwidth(mech, 5.0, fs=250.0, rate_hz=250.0)
    with pytest.warns(DeprecationWarning, match=r"Trajectory.hold\(rate_hz=...\)"):
        held = Trajectory.hold(mech.s_reference, 1.0, rate_hz=50.0)
    np.testing.assert_array_equal(held.t, Trajectory.hold(mech.s_reference, 1.0, 50.0).t)
    assert held.t.size == 51  # 1 s at 50 Hz, both ends
